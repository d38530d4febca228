"""A frequency-response study: the scenario's controller and the passive car, each
measured by stepped sines on the nonlinear model (:mod:`.stepped_sines`) and, where the
controller has a continuous-time form, linearised beside it (:mod:`.linearised`); the
two compared within a tolerance.

:func:`frequency_response` runs it; :meth:`FrequencyResponseStudy.problems` says, one
line each, where the two disagree (beyond the tolerance, or the linearised loop is
unstable while the simulated one settles) and which runs did not finish: what
``frequency-response`` exits non-zero for.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .linearised import (
    DEFAULT_TOLERANCE,
    Discrepancy,
    LinearisedResponse,
    NoContinuousForm,
    discrepancies,
    linearised_response,
)
from .road_input import RoadInput, road_input
from .stepped_sines import (
    BODY_TRANSMISSIBILITIES,
    SETTLE_E_FOLDS,
    TRANSMISSIBILITIES,
    MeasuredResponse,
    funnel_settle_time,
    quiet_scenario,
    settle_time,
    stepped_sines,
    transmissibilities,
)

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = [
    "DEFAULT_AMPLITUDE",
    "DEFAULT_FREQUENCIES",
    "MAX_SETTLE",
    "FrequencyResponseStudy",
    "SystemResponse",
    "frequency_response",
]

FloatArray = npt.NDArray[np.float64]

#: The stepped sines' frequencies (Hz): 0.5-20 Hz, about three a decade and more
#: around the body (~1 Hz) and wheel-hop (~8 Hz) modes.
DEFAULT_FREQUENCIES: tuple[float, ...] = (0.5, 0.8, 1.2, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
#: The road amplitude of the stepped sines (m).
DEFAULT_AMPLITUDE = 2.0e-4
#: The longest transient waited out before a fit (s): a slower mode is left to the
#: half-window check (``settled``).
MAX_SETTLE = 60.0
_LABEL = {o: label for o, label, _ in (*TRANSMISSIBILITIES, *BODY_TRANSMISSIBILITIES)}


@dataclasses.dataclass(frozen=True)
class SystemResponse:
    """One closed loop: its ``measured`` response, its ``linear`` one (``None``, and
    ``no_linear`` says why, when it has none) and their ``discrepancies``."""

    name: str
    measured: MeasuredResponse
    linear: LinearisedResponse | None
    no_linear: str
    discrepancies: tuple[Discrepancy, ...]

    def mismatches(self, tolerance: float) -> list[Discrepancy]:
        """The discrepancies beyond ``tolerance`` (a NaN one, a run that stopped, is not)."""
        return [d for d in self.discrepancies if d.relative > tolerance]

    @property
    def max_discrepancy(self) -> float:
        values = [d.relative for d in self.discrepancies if math.isfinite(d.relative)]
        return max(values, default=math.nan)


@dataclasses.dataclass(frozen=True)
class FrequencyResponseStudy:
    """What :func:`frequency_response` found (``notes``: what was switched off or
    assumed; ``curve_frequencies`` and ``curves`` the linearised responses on a fine
    grid, per system and output; ``input`` where the road entered and
    ``transmissibilities`` the outputs)."""

    scenario: str
    controller: str
    amplitude: float
    tolerance: float
    notes: tuple[str, ...]
    systems: tuple[SystemResponse, ...]
    curve_frequencies: FloatArray
    curves: dict[str, dict[str, npt.NDArray[np.complex128]]]
    #: where the road entered (``frequency-response --input``; :mod:`.road_input`)
    input: str = "road"
    #: (output, label, unit) of the responses (:func:`.stepped_sines.transmissibilities`)
    transmissibilities: tuple[tuple[str, str, str], ...] = TRANSMISSIBILITIES

    def problems(self) -> list[str]:
        """One line per disagreement (``mismatch: ...``) or run that stopped (``stopped:
        ...``); empty: the study agrees."""
        lines = []
        for s in self.systems:
            for p in s.measured.failed:
                why = p.message.split("; state:")[0]
                lines.append(f"stopped: {s.name}: the run at {p.frequency:g} Hz ({why})")
            if s.linear is not None and not s.linear.stable:
                pole = s.linear.poles[np.argmax(s.linear.poles.real)]
                lines.append(
                    f"mismatch: {s.name}: the linearised loop is unstable (pole {pole:.4g} "
                    "1/s): it has no steady-state response, the simulated loop "
                    + ("has one" if not s.measured.unsettled else "does not settle either")
                )
            worst: dict[str, Discrepancy] = {}
            for d in s.mismatches(self.tolerance):
                if d.output not in worst or d.relative > worst[d.output].relative:
                    worst[d.output] = d
            for o, d in worst.items():
                n = sum(1 for m in s.mismatches(self.tolerance) if m.output == o)
                lines.append(
                    f"mismatch: {s.name}: the simulated {_LABEL[o]} response differs from the "
                    f"linearised one by up to {d.relative:.3g} at {d.frequency:g} Hz (|H_sim| = "
                    f"{abs(d.simulated):.4g}, |H_lin| = {abs(d.linear):.4g}; {n} of "
                    f"{len(s.measured.points)} frequencies beyond the tolerance {self.tolerance:g})"
                )
        return lines


def _settle(
    scenario: Scenario, linear: LinearisedResponse | None, settle: float | None
) -> tuple[float, str]:
    """The wait before the fits (s; ``settle`` if given), and a note if it was cut at
    :data:`MAX_SETTLE`."""
    if settle is not None:
        return float(settle), ""
    if linear is not None and math.isfinite(linear.decay_rate):
        wait = funnel_settle_time(scenario) + SETTLE_E_FOLDS / linear.decay_rate
    else:
        wait = settle_time(scenario)
    if wait > MAX_SETTLE:
        return MAX_SETTLE, (
            f"{scenario.controller.name}: the transient wait is cut from {wait:.3g} s to "
            f"{MAX_SETTLE:g} s (a slow mode); the half-window check shows what is left of it"
        )
    return wait, ""


def _system(
    scenario: Scenario,
    measured_on: Scenario,
    frequencies: Sequence[float],
    amplitude: float,
    linearise: bool,
    settle: float | None,
    notes: list[str],
    spec: RoadInput,
) -> SystemResponse:
    linear: LinearisedResponse | None = None
    why = "not asked for"
    if linearise:
        try:
            linear = linearised_response(scenario, spec)
            why = ""
        except NoContinuousForm as exc:
            why = str(exc)
        except ModuleNotFoundError as exc:
            if exc.name != "control":
                raise
            why = (
                f"{scenario.controller.name}: no linearised response without python-control "
                "(pip install 'pneumatic-suspension[control]')"
            )
    if linear is not None:
        notes.extend(linear.notes)
    wait, note = _settle(measured_on, linear, settle)
    if note:
        notes.append(note)
    measured = stepped_sines(measured_on, frequencies, amplitude, settle=wait, road_input=spec)
    found: tuple[Discrepancy, ...] = ()
    if linear is not None and linear.stable:
        found = tuple(discrepancies(measured, linear))
    return SystemResponse(scenario.controller.name, measured, linear, why, found)


def frequency_response(
    scenario: Scenario,
    *,
    frequencies: Sequence[float] = DEFAULT_FREQUENCIES,
    amplitude: float = DEFAULT_AMPLITUDE,
    tolerance: float = DEFAULT_TOLERANCE,
    curve_frequencies: Sequence[float] | FloatArray | None = None,
    sensors: str = "ideal",
    linearise: bool = True,
    reference: str | None = "passive",
    settle: float | None = None,
    input: str = "road",
    speed: float | None = None,
) -> FrequencyResponseStudy:
    """The road transmissibility of ``scenario``'s controller (and of the ``reference``
    controller, passive by default, with its default settings, first), measured by
    stepped sines at ``frequencies`` (Hz) and road ``amplitude`` (m) on the scenario
    at rest (:func:`.stepped_sines.quiet_scenario`; ``sensors="scenario"`` keeps the
    sensor models in the measured runs), with the linearised response beside it where
    the controller has a continuous-time form (``linearise``; evaluated at the measured
    frequencies and on ``curve_frequencies``, default 300 from 0.1 to 100 Hz).

    ``input`` (:mod:`.road_input`): where the road enters a car with several wheels
    (``road``, ``track:left``, ``track:right``, ``wheel:NAME``), ``speed`` (m/s) the one
    that delays its rear wheels (default: the scenario road's, else 20 m/s); the
    responses are then the body's motions (heave, pitch and roll accelerations)."""
    from ..controllers import controller_from_dict

    if not (math.isfinite(tolerance) and tolerance > 0.0):
        raise ValueError(f"tolerance = {tolerance}: must be a positive relative discrepancy")
    spec = road_input(scenario, input, speed)
    quiet, notes = quiet_scenario(scenario, sensors="ideal")
    if spec.note:
        notes.append(spec.note)
    measured_on, _ = quiet_scenario(scenario, sensors=sensors)
    if sensors == "scenario" and measured_on.sensors != quiet.sensors:
        notes = [n for n in notes if not n.startswith("sensor")]
        notes.append(
            "the simulated runs keep the scenario's sensors; the linearised loop has ideal ones"
        )
    curve_f = (
        np.logspace(-1.0, 2.0, 300)
        if curve_frequencies is None
        else np.asarray(curve_frequencies, dtype=np.float64)
    )
    loops: list[tuple[Scenario, Scenario]] = []
    name = scenario.controller.name
    if reference is not None and reference != name:
        ref = controller_from_dict(reference)
        loops.append(
            (quiet.model_copy(update={"controller": ref}),
             measured_on.model_copy(update={"controller": ref}))
        )  # fmt: skip
    loops.append((quiet, measured_on))
    systems = []
    for lin_sc, sim_sc in loops:
        systems.append(
            _system(lin_sc, sim_sc, frequencies, amplitude, linearise, settle, notes, spec)
        )
    curves = {
        s.name: s.linear.response(curve_f)
        for s in systems
        if s.linear is not None and s.linear.stable
    }
    for s in systems:
        if s.linear is None and s.no_linear != "not asked for":
            notes.append(f"{s.no_linear}: only its simulated response is shown")
    return FrequencyResponseStudy(
        scenario=scenario.name,
        controller=name,
        amplitude=float(amplitude),
        tolerance=float(tolerance),
        notes=tuple(dict.fromkeys(notes)),
        systems=tuple(systems),
        curve_frequencies=curve_f,
        curves=curves,
        input=spec.spec,
        transmissibilities=transmissibilities(scenario),
    )
