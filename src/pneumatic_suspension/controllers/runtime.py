"""A scenario's controller packed for the closed loop: one
:class:`~.interface.CompiledController` per corner (a per-corner controller) or one
for the vehicle, and the loop's :class:`Control` tuple.

A per-corner controller is built at each corner from that corner's nominal quarter car
(``VehicleModel.corner``: its share of the controller's ``nominal_sprung_mass``, its
springs and actuator) and its first measurement; the loop gathers each corner's
channels (``vehicles.corner_channel_index``) into the step's ``y``. A whole-vehicle
controller is built once from :class:`~.interface.VehicleDesign` and sees every channel.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit
from numba.core.errors import NumbaError

from .._compiling import ensure_compiled
from ..vehicles.interface import ChannelSpec, corner_channel_index
from .interface import (
    MEASUREMENTS,
    STEP_SIGNATURE,
    VEHICLE_STEP_SIGNATURE,
    CompiledController,
    ControllerConfig,
    ControllerContractError,
    VehicleDesign,
)
from .plain import FULL, step_form

if TYPE_CHECKING:
    from ..scenario import Scenario

FloatArray = npt.NDArray[np.float64]

DIAG_GUARD = 8
"""Entries past a step's declared diagnostics, held at GUARD_VALUE to catch writes."""
GUARD_VALUE = -7.3786976294838206e19  # -2**66: a value no diagnostic is likely to write


class Control(NamedTuple):
    """The controller as the loop runs it.

    ``external`` 1: the step is plain Python, run by the caller at each sample (the loop
    stops there, ``_core.SAMPLE``, and goes on when resumed). ``per_corner`` 1:
    the corner step runs at each corner on that corner's channels
    (``channel_index`` (n_corners, n_kinds): where in ``y`` each corner's channel of
    each kind is; ``measured`` (n_kinds,) 1 for a channel it reads), with row ``c`` of
    ``params``, ``state``, ``diag`` (its diagnostics, then a guard); 0: the vehicle step
    runs once on every channel (``measured`` (n_channels,)), with row 0. ``n_sub``: RK4
    steps per sample; ``delay``: the samples a command waits before it is applied (a
    computation delay, 0: at once); every command is clipped to ``[u_min, u_max]`` (V);
    ``margin_index``: the diagnostic holding a funnel margin (-1: none).
    """

    per_corner: int
    external: int
    params: FloatArray
    state: FloatArray
    diag: FloatArray
    channel_index: npt.NDArray[np.int64]
    measured: FloatArray
    n_sub: int
    delay: int
    u_min: float
    u_max: float
    margin_index: int


@njit(STEP_SIGNATURE, cache=True)
def idle_corner_step(t, y, state, params, sample_period, diagnostics):
    """The placeholder per-corner step the loop is given beside a vehicle step."""
    return 0.0, 0


@njit(VEHICLE_STEP_SIGNATURE, cache=True)
def idle_vehicle_step(t, y, state, params, sample_period, diagnostics, u):
    """The placeholder vehicle step the loop is given beside a per-corner step."""
    return 0


@dataclasses.dataclass(frozen=True)
class ControllerRun:
    """A controller packed for one run: ``compiled`` (one per corner, or one for the
    vehicle), ``channels`` the vehicle's channel table, ``control`` the loop's tuple,
    ``corners`` the vehicle's corner names."""

    config: ControllerConfig
    compiled: tuple[CompiledController, ...]
    channels: tuple[ChannelSpec, ...]
    control: Control
    corners: tuple[str, ...]

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def scope(self) -> str:
        return self.compiled[0].scope

    @property
    def diagnostic_names(self) -> tuple[str, ...]:
        """The recorded diagnostics: each corner's (``CORNER.name`` on a car with several
        corners), or the vehicle controller's."""
        names = self.compiled[0].diagnostic_names
        if len(self.compiled) == 1:
            return names
        return tuple(f"{corner}.{n}" for corner in self.corners for n in names)

    @property
    def status_messages(self) -> dict[int, str]:
        return dict(self.compiled[0].status_messages)

    def diagnostics(self) -> FloatArray:
        """The diagnostics each corner wrote last, without the guards: ``(rows, n_d)``."""
        n_d = len(self.compiled[0].diagnostic_names)
        return self.control.diag[:, :n_d]

    def check_guard(self) -> None:
        """ControllerContractError if a step wrote past its declared diagnostics."""
        n_d = len(self.compiled[0].diagnostic_names)
        if np.any(self.control.diag[:, n_d:] != GUARD_VALUE):
            names = ", ".join(self.compiled[0].diagnostic_names) or "none"
            raise ControllerContractError(
                f"controller {self.name!r} wrote diagnostics past its {n_d} declared ones "
                f"({names}); check_controller names them"
            )


_COMPILED: dict[Any, Any] = {}  # a plain function -> its compiled step or None (bounded
# by the functions registered as steps)


def jit_step(ctrl: CompiledController) -> tuple[Any, bool]:
    """``(step, compiled)``: the controller's step as a compiled function of its
    signature, or (``compiled`` False) as it is, a step in plain Python the simulator
    calls at each sample (:mod:`.plain`): a controller object, a ``step(t, y)``
    function, or a step numba cannot compile (warned once, RuntimeWarning)."""
    if ctrl.python is not None:
        return None, False
    signature = VEHICLE_STEP_SIGNATURE if ctrl.scope == "vehicle" else STEP_SIGNATURE
    step = ctrl.step
    if step is None:
        raise ControllerContractError(f"controller {ctrl.name!r}: no step")
    if hasattr(step, "py_func"):
        if not getattr(step, "signatures", True):  # a lazy dispatcher: compile on first use
            ensure_compiled(step, signature, f"controller {ctrl.name!r}")
        return step, True
    if step_form(step) != FULL:  # step(t, y) or step(t, y, preview)
        return step, False
    if step not in _COMPILED:
        try:
            _COMPILED[step] = njit(signature)(step)
        except NumbaError as exc:
            warnings.warn(  # once per step: a compiled step is ~100x faster
                f"controller {ctrl.name!r}: its step does not compile with numba "
                f"({str(exc)[:200]}); it runs as plain Python at each sample (slow)",
                RuntimeWarning,
                stacklevel=2,
            )
            _COMPILED[step] = None
    compiled = _COMPILED[step]
    return (step, False) if compiled is None else (compiled, True)


def _declared(cfg: ControllerConfig, valid: Sequence[str], vehicle: Any = None) -> tuple[str, ...]:
    """The channels ``cfg`` reads (a whole-vehicle controller's on ``vehicle``), checked
    against its declared ``measures`` and the ``valid`` channel names."""
    declared = type(cfg).measures or ()
    if vehicle is None:
        measures, what = cfg.measurements(), "measurements()"
    else:
        measures, what = cfg.vehicle_measurements(vehicle), "vehicle_measurements()"
    if not set(measures) <= set(declared):
        raise ControllerContractError(
            f"controller {cfg.name!r}: {what} {measures} is not within its "
            f"declared measures {tuple(declared)}"
        )
    unknown = [m for m in measures if m not in valid]
    if unknown:
        raise ControllerContractError(
            f"controller {cfg.name!r} measures {', '.join(map(repr, unknown))}, which this "
            f"vehicle has no channel for; valid: {', '.join(valid)}"
        )
    return measures


def _check_sensors(cfg: ControllerConfig, measures: Sequence[str], have: Any) -> None:
    missing = [] if have is None else [m for m in measures if m not in have]
    if missing:
        raise ValueError(
            f"controller {cfg.name!r} measures {', '.join(map(repr, missing))}, which the "
            f"car has no sensor for (sensors.channels = {list(have or ())}); add it or "
            "choose a controller that measures only those"
        )


def _built(cfg: ControllerConfig, ctrl: CompiledController, measures: Sequence[str]) -> None:
    if ctrl.measures != tuple(measures):
        raise ControllerContractError(
            f"controller {cfg.name!r}: built with measures {ctrl.measures}, but its "
            f"measurements() are {tuple(measures)}"
        )


def compile_controller(scenario: Scenario, y0: FloatArray) -> ControllerRun:
    """Validate the initial condition for the scenario's controller and pack it for the
    loop; ``y0`` the vehicle's noise-free first measurement (every channel). Each step
    sees its first measurement with the undeclared channels NaN, as at every sample."""
    vehicle = scenario.vehicle
    channels = vehicle.channels()
    sim = scenario.simulation
    cfg = scenario.controller.for_actuator(scenario.actuator).for_simulation(sim)
    ts = sim.dt * sim.steps_per_sample
    limit = scenario.actuator.limit
    nominal = vehicle.nominal_mass(scenario, cfg.nominal_sprung_mass)
    names = [ch.name for ch in channels]
    if type(cfg).scope == "vehicle":
        measures = _declared(cfg, names, vehicle)
        have = scenario.sensors.channels
        _check_sensors(cfg, [channels[names.index(m)].kind for m in measures], have)
        y = np.where([n in measures for n in names], y0, math.nan)
        cfg.check_initial(y)
        corners = tuple(vehicle.corner(scenario, c, nominal) for c in range(len(vehicle.corners)))
        design = VehicleDesign(vehicle, corners, channels)
        built: tuple[CompiledController, ...] = (cfg.build(design, ts, y, voltage_limit=limit),)
        _built(cfg, built[0], measures)
        measured = built[0].measured_mask(names)
        index = np.zeros((1, len(MEASUREMENTS)), dtype=np.int64)
        per_corner = 0
    else:
        measures = _declared(cfg, MEASUREMENTS)
        _check_sensors(cfg, measures, scenario.sensors.channels)
        index = corner_channel_index(vehicle)
        out = []
        for c in range(len(vehicle.corners)):
            y = np.where([n in measures for n in MEASUREMENTS], y0[index[c]], math.nan)
            cfg.check_initial(y)
            ctrl = cfg.build(vehicle.corner(scenario, c, nominal), ts, y, voltage_limit=limit)
            _built(cfg, ctrl, measures)
            out.append(dataclasses.replace(ctrl, name=cfg.name))
        built = tuple(out)
        measured = built[0].measured_mask()
        per_corner = 1
    control = Control(
        per_corner=per_corner,
        external=0,
        params=_rows([b.params for b in built], "params", cfg.name),
        state=_rows([b.initial_state for b in built], "initial_state", cfg.name),
        diag=_guarded(len(built), len(built[0].diagnostic_names)),
        channel_index=np.array(index, dtype=np.int64),  # a writeable copy
        measured=np.ascontiguousarray(measured, dtype=np.float64),
        n_sub=int(sim.steps_per_sample),
        delay=int(sim.command_delay),
        u_min=-limit,
        u_max=limit,
        margin_index=int(built[0].margin_index),
    )
    return ControllerRun(cfg, built, channels, control, tuple(vehicle.corners))


def _rows(arrays: Sequence[FloatArray], what: str, name: str) -> FloatArray:
    sizes = {np.asarray(a).shape for a in arrays}
    if len(sizes) != 1:
        raise ControllerContractError(
            f"controller {name!r}: its {what} differ in shape between corners ({sorted(sizes)})"
        )
    return np.ascontiguousarray(np.stack([np.asarray(a, dtype=np.float64) for a in arrays]))


def _guarded(rows: int, n_d: int) -> FloatArray:
    diag = np.zeros((rows, n_d + DIAG_GUARD))
    diag[:, n_d:] = GUARD_VALUE  # a guard: writes past the declared ones show
    return diag
