"""The road transmissibility of the linearised closed loop, beside the measured one.

Needs the ``control`` extra. :func:`linearised_response` joins the scenario's plant and
controller with python-control (:mod:`..adapters.python_control`), finds the flat-road
equilibrium, linearises there (``valve="local"``: a spool resting in its dead band gives
the controller no small-signal authority, and a note says so) and evaluates the response
to the road height. A controller without a continuous-time form raises
:class:`NoContinuousForm` (a ``ValueError``): only its measured response exists.

:func:`discrepancies` compares a :class:`~.stepped_sines.MeasuredResponse` with it, per
frequency and output: ``|H_sim - H_lin| / max(|H_lin|, NOTCH_FLOOR * peak)``, ``peak``
the largest ``|H_lin|`` of that output over the measured frequencies (so a notch, where
the response itself is small, does not count relative to nearly nothing), and at least
``UNEXCITED_FLOOR`` times the largest peak of all outputs (an output the input does not
excite: the roll under a symmetric input).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from .stepped_sines import OUTPUTS, MeasuredResponse, transmissibilities

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .road_input import RoadInput

__all__ = [
    "DEFAULT_TOLERANCE",
    "NOTCH_FLOOR",
    "UNEXCITED_FLOOR",
    "Discrepancy",
    "LinearisedResponse",
    "NoContinuousForm",
    "discrepancies",
    "linearised_response",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

#: The largest relative discrepancy between the measured and the linearised response
#: that counts as agreement (``frequency-response --tolerance``).
DEFAULT_TOLERANCE = 0.05
#: A discrepancy is relative to at least this share of the output's peak response.
NOTCH_FLOOR = 0.01
#: ... and to at least this share of the largest peak of all outputs: an output the
#: input does not excite (the roll of a symmetric car under both tracks, 1e-13 of the
#: pitch in the linearised response by round-off, exactly 0 simulated) is compared
#: against the response the input does make, not against its own round-off.
UNEXCITED_FLOOR = 1e-9


class NoContinuousForm(ValueError):
    """The controller has no continuous-time form: no linearised response."""


@dataclasses.dataclass(frozen=True)
class LinearisedResponse:
    """The linearised closed loop of ``system`` (its controller's name) at its flat-road
    equilibrium: ``poles`` (1/s), the equilibrium (``equilibrium_time`` s, ``plant_state``
    by name, ``valve_voltage`` V) and ``notes``; :meth:`response` evaluates the
    road-height transmissibility at any frequencies."""

    system: str
    poles: npt.NDArray[np.complex128]
    equilibrium_time: float
    plant_state: dict[str, float]
    valve_voltage: float
    notes: tuple[str, ...]
    _lin: Any = dataclasses.field(repr=False, compare=False)
    outputs: tuple[str, ...] = OUTPUTS
    #: driven wheel -> delay (s) on a car with several wheels; None: the quarter car's road
    wheels: dict[str, float] | None = None

    @property
    def stable(self) -> bool:
        return bool(np.all(self.poles.real < 1e-9))

    @property
    def decay_rate(self) -> float:
        """The slowest decay rate of its modes (1/s; modes at rest, ``|Re| < 1e-9``, the
        road does not excite, are left out); NaN if unstable or none decays."""
        decaying = -self.poles.real[self.poles.real < -1e-9]
        return float(decaying.min()) if self.stable and decaying.size else math.nan

    def response(self, frequencies: Sequence[float] | FloatArray) -> dict[str, ComplexArray]:
        """``output / z_r`` at ``frequencies`` (Hz), per output of ``outputs`` (the
        road height under the driven ``wheels``, each delayed)."""
        from ..adapters import python_control as pc

        f = np.atleast_1d(np.asarray(frequencies, dtype=np.float64))
        resp = pc.road_frequency_response(
            self._lin, f, outputs=list(self.outputs), wheels=self.wheels
        )
        h = np.asarray(resp.complex).reshape(len(self.outputs), f.size)
        return {o: h[i] for i, o in enumerate(self.outputs)}


def linearised_response(
    scenario: Scenario, road_input: RoadInput | None = None
) -> LinearisedResponse:
    """Linearise ``scenario``'s closed loop (no disturbances) at its flat-road equilibrium.

    On a car with several corners (the passive car only has a continuous form there) the
    response is from the road under the wheels ``road_input`` drives (default: every
    wheel, the rear ones delayed; :mod:`.road_input`) to the body motions.

    Raises :class:`NoContinuousForm` for a controller without a continuous-time form,
    ``ModuleNotFoundError`` (name ``control``) without python-control, and
    ``ValueError`` when no equilibrium is found or the scenario has what a continuous
    system cannot hold (faults, sensor delay, bias, resolution or noise)."""
    from ..adapters import python_control as pc

    try:
        system, _ = pc.closed_loop_system(scenario, disturbances=False)
    except pc.NoContinuousForm:
        raise NoContinuousForm(
            f"{scenario.controller.name} has no continuous-time form (it is sampled-only; "
            f"python-control has {', '.join(pc.CONTINUOUS_CONTROLLERS)})"
        ) from None
    eq = pc.equilibrium(scenario, disturbances=False)
    lin = pc.linearize(system, eq)
    notes = []
    quarter = len(scenario.vehicle.corners) == 1
    spool = eq.plant_state[5] if quarter and eq.plant_state.size > 5 else math.nan
    name = scenario.controller.name
    wheels = None
    if not quarter:
        from .road_input import road_input as resolve

        wheels = (road_input if road_input is not None else resolve(scenario)).wheel_delays
    if name != "passive" and eq.dead_band > 0.0 and abs(spool) <= eq.dead_band:
        notes.append(
            f"the valve's spool rests inside its dead band (|s| = {abs(spool):.3g} <= "
            f"{eq.dead_band:g}): the small-signal valve gain is zero, so the linearised "
            f"{name} loop does not act (docs/python-control.md)"
        )
    return LinearisedResponse(
        system=name,
        poles=np.linalg.eigvals(np.asarray(lin.A)).astype(np.complex128),
        equilibrium_time=float(eq.t),
        plant_state=dict(zip(eq.state_names, map(float, eq.plant_state), strict=False)),
        valve_voltage=float(eq.valve_voltage),
        notes=tuple(notes),
        _lin=lin,
        outputs=tuple(o for o, _, _ in transmissibilities(scenario)),
        wheels=wheels,
    )


@dataclasses.dataclass(frozen=True)
class Discrepancy:
    """The measured (``simulated``) and ``linear`` ``output / z_r`` at ``frequency``
    (Hz) and their relative difference ``relative`` (-, see the module's docstring)."""

    frequency: float
    output: str
    simulated: complex
    linear: complex
    relative: float


def discrepancies(measured: MeasuredResponse, linear: LinearisedResponse) -> list[Discrepancy]:
    """Per measured frequency (that ran) and output: the relative discrepancy; NaN
    where the run stopped. The linearised loop must be stable (a ``ValueError``
    otherwise: it has no steady-state response to compare)."""
    if not linear.stable:
        raise ValueError(f"the linearised {linear.system} loop is unstable: no response")
    f = measured.frequencies
    lin = linear.response(f)
    out = []
    peaks = {o: float(np.max(np.abs(lin[o]))) if f.size else 0.0 for o in measured.outputs}
    largest = max(peaks.values(), default=0.0)
    for o in measured.outputs:
        sim = measured.response(o)
        scale = np.maximum(np.abs(lin[o]), max(NOTCH_FLOOR * peaks[o], UNEXCITED_FLOOR * largest))
        rel = np.abs(sim - lin[o]) / scale
        out += [
            Discrepancy(float(fi), o, complex(s), complex(h), float(r))
            for fi, s, h, r in zip(f, sim, lin[o], rel, strict=True)
        ]
    return out
