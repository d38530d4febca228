"""The one entry function: :func:`simulate`.

The parts meet here. Each builds its own compiled piece from its own table: the roads
their signal under each wheel (:func:`.roads.wheel_signals`), the actuator its compiled
laws at each corner (``ActuatorConfig.compiled``), the vehicle its compiled model
(``VehicleModel.compiled``), the sensors and faults their tables
(``Sensors.build``), the controller its packed steps (:mod:`.controllers.runtime`),
the recording and the online metrics theirs (:mod:`.recording`,
:mod:`.online_metrics`); :func:`run_scenario` assembles them and runs the compiled
loop of :mod:`._core`, and the result reads its columns from the vehicle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core
from ._compiling import compile_in_helper, ensure_compiled, entry_point, first_class, needs_compile
from .actuators import IdealActuator
from .controllers.interface import (
    STEP_SIGNATURE,
    VEHICLE_STEP_SIGNATURE,
    ControllerConfig,
    controller_from_dict,
)
from .controllers.plain import Preview, Samples
from .controllers.runtime import (
    ControllerRun,
    compile_controller,
    idle_corner_step,
    idle_vehicle_step,
    jit_step,
)
from .faults import sensor_fault_table
from .interrupts import interruptible, new_abort_flag, wind_down
from .online_metrics import build_online_metrics, online_metrics
from .recording import available_signals, build_recording, recorded_signals, signals
from .result import SimulationResult
from .roads import wheel_signals
from .scenario import Scenario, load_scenario
from .status import CONTROLLER, INTERRUPTED, OK, describe
from .vehicles import compiled as vehicle_compiled
from .vehicles.interface import CornerParameters

__all__ = [
    "SimulationError",
    "build_model",
    "check_scenario",
    "initial_measurement",
    "initial_plant_state",
    "interruptible",
    "new_abort_flag",
    "nominal_corner",
    "plant_state_names",
    "run_scenario",
    "simulate",
    "wind_down",
]


class SimulationError(RuntimeError):
    """A run left its valid region. ``result`` keeps what was computed up to then."""

    def __init__(self, message: str, result: SimulationResult) -> None:
        super().__init__(message)
        self.result = result


def build_model(scenario: Scenario) -> Any:
    """The compiled vehicle of a scenario: the road under each wheel, the actuator (with
    its faults) at each corner, the vehicle's own parameters and disturbances."""
    vehicle = scenario.vehicle
    sim = scenario.simulation
    roads = wheel_signals(scenario.road, vehicle.wheels(scenario), sim.duration, sim.dt)
    actuators = tuple(
        scenario.actuator.compiled(vehicle.corner_gas(scenario, c), scenario.faults)
        for c in range(len(vehicle.corners))
    )
    return vehicle.compiled(scenario, roads, actuators)


def initial_plant_state(scenario: Scenario) -> npt.NDArray[np.float64]:
    """The plant's state at t = 0 (the vehicle's ``initial_state``, and the actuators'
    states: for the valve the spool at rest, closed)."""
    return scenario.vehicle.initial_state(scenario)


def plant_state_names(scenario: Scenario) -> tuple[str, ...]:
    """The names of the plant's state for ``scenario``: the vehicle's, then the
    actuators' (``spool`` for the valve)."""
    return tuple(s.name for s in scenario.vehicle.states(scenario.actuator))


def nominal_corner(scenario: Scenario, c: int = 0) -> CornerParameters:
    """What a per-corner controller may know of corner ``c``: its nominal quarter car for
    the controller's ``nominal_sprung_mass``, without the bellow stiffness k_ap (eq. 10,
    unknown to every design); the mass variation and the disturbances are not in it."""
    vehicle = scenario.vehicle
    nominal = vehicle.nominal_mass(scenario, scenario.controller.nominal_sprung_mass)
    return vehicle.corner(scenario, c, nominal)


def require_ideal_plant(scenario: Scenario, where: str) -> None:
    """ValueError unless ``scenario`` runs the paper's ideal actuator with ideal sensors
    and no faults: what the continuous-time adapters (``where``) without an actuator of
    their own cover (:func:`require_ideal_sensors_and_no_faults` for the others)."""
    if not isinstance(scenario.actuator, IdealActuator):
        raise ValueError(
            f"{where}: actuator.model = {scenario.actuator.model!r} is not supported here "
            "(only the ideal actuator); run it with simulate"
        )
    require_ideal_sensors_and_no_faults(scenario, where)


def require_ideal_sensors_and_no_faults(scenario: Scenario, where: str) -> None:
    """ValueError if ``scenario`` has faults or sensor delay, bias or resolution: the
    sampled loop applies them, a continuous-time system (``where``) has no room for
    them. Every actuator passes."""
    if scenario.faults:
        raise ValueError(f"{where}: faults are not supported here; run them with simulate")
    s = scenario.sensors
    if s.delay != 0 or np.any(s.table()[1:] != 0.0):
        raise ValueError(
            f"{where}: sensor delay, bias and resolution are not supported here (set them "
            "to 0); run them with simulate"
        )


def measurement_buffers(model: Any, scenario: Scenario) -> tuple[Any, Any]:
    """``(y, w)``: the measurement (one entry per channel) and the road (n_wheels, 2)."""
    return np.empty(len(scenario.vehicle.channels())), np.empty((len(model.roads), 2))


def initial_measurement(scenario: Scenario, model: Any, key: Any = None) -> npt.NDArray[np.float64]:
    """The noise-free measurement (every channel of the vehicle) at t = 0, for the
    controllers' initial states (``key``: the model's ``_core.model_key`` if known)."""
    y, w = measurement_buffers(model, scenario)
    x = np.ascontiguousarray(initial_plant_state(scenario))
    key = _core.model_key(model) if key is None else key
    measure = vehicle_compiled._measurement.for_class(key[0])
    ensure_compiled(measure, _core.measurement_signature(key), "the plant's measurement")
    measure(model, 0.0, x, y, w)
    return y


def check_scenario(scenario: Scenario) -> None:
    """Everything short of running ``scenario``: its fields (already, as a
    :class:`Scenario`), the compiled road and disturbance signals, the controller's
    build (e.g. the initial error inside the prescribed-performance funnel) and the
    recorded signal names. Raises ``ValueError`` / ``ScenarioError`` naming the
    field. (Here, not in :mod:`.scenario`: it compiles the model, a higher layer.)"""
    model = build_model(scenario)
    run = compile_controller(scenario, initial_measurement(scenario, model))
    recorded_signals(scenario, available_signals(scenario, run.diagnostic_names))


def simulate(
    scenario: Scenario | Mapping[str, Any] | str,
    *,
    controller: str | ControllerConfig | Mapping[str, Any] | None = None,
    duration: float | None = None,
    dt: float | None = None,
    sample_period: float | None = None,
    initial_state: Sequence[float] | None = None,
    record_every: int | None = None,
    record_signals: Sequence[str] | None = None,
    on_error: Literal["raise", "return"] = "raise",
    abort: npt.NDArray[np.float64] | None = None,
) -> SimulationResult:
    """Simulate one closed-loop run.

    Args:
        scenario: a :class:`Scenario`, a dict of one, or a TOML path.
        controller: overrides ``scenario.controller`` (a name, a config or a dict).
        duration, dt, sample_period: override ``scenario.simulation`` (s).
        initial_state: overrides ``scenario.initial_state``: the vehicle's own states
            in order (the quarter car's: z_s, z_s_dot, z_u, z_u_dot, p_as in m, m/s, m,
            m/s, Pa).
        record_every: record every n-th RK4 step (0: metrics only).
        record_signals: record only these signals (``t`` always); overrides
            ``scenario.simulation.record_signals``. The metrics are not affected.
        abort: a :func:`new_abort_flag`; setting it from another thread stops the run
            (``KeyboardInterrupt``), as :func:`interruptible` does on Ctrl-C.
        on_error: ``"raise"`` a :class:`SimulationError` (its ``result`` keeps the
            signals computed so far) when the run leaves its valid region, or
            ``"return"`` the partial result with ``status`` set.

    Returns:
        A :class:`SimulationResult`; its ``scenario`` is the full scenario that ran.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sim_updates: dict[str, Any] = {}
    if duration is not None:
        sim_updates["duration"] = duration
    if dt is not None:
        sim_updates["dt"] = dt
    if sample_period is not None:
        sim_updates["sample_period"] = sample_period
    if record_every is not None:
        sim_updates["record_every"] = record_every
    if record_signals is not None:
        sim_updates["record_signals"] = tuple(record_signals)
    changes: dict[str, Any] = {}
    if sim_updates:
        changes["simulation"] = {**sc.simulation.model_dump(), **sim_updates}
    if controller is not None:
        changes["controller"] = controller_from_dict(controller)
    if initial_state is not None:
        names = [s.name for s in sc.vehicle.vehicle_states()]
        values = list(initial_state)
        if len(values) != len(names):
            raise ValueError(
                f"initial_state: expected {len(names)} values ({', '.join(names)}), "
                f"got {len(values)}"
            )
        changes["initial_state"] = dict(zip(names, map(float, values), strict=True))
    if changes:
        sc = load_scenario({**sc.model_dump(), **changes})
    return run_scenario(sc, on_error=on_error, abort=abort)


def _steps(run: ControllerRun, loop_compiled: bool) -> tuple[Any, Any, Any]:
    """``(corner step, vehicle step, python)``: the steps the loop is given (one of
    them a placeholder; first-class function values when the loop is compiled), and
    the plain-Python step (None: the compiled one runs inside the loop)."""
    step, compiled = jit_step(run.compiled[0])
    corner = run.scope == "corner"
    python = None if compiled else step
    if not compiled:  # the loop gets placeholders; the caller runs the step (plain.py)
        step = idle_corner_step if corner else idle_vehicle_step
    idle: Any = idle_vehicle_step if corner else idle_corner_step
    if not loop_compiled:  # NUMBA_DISABLE_JIT: the loop in Python, the steps as they are
        return (step, idle, python) if corner else (idle, step, python)
    ensure_compiled(idle_corner_step, STEP_SIGNATURE, "the idle step")
    ensure_compiled(idle_vehicle_step, VEHICLE_STEP_SIGNATURE, "the idle step")
    corner_step, vehicle_step = (step, idle) if corner else (idle, step)
    return (
        first_class(corner_step, STEP_SIGNATURE),
        first_class(vehicle_step, VEHICLE_STEP_SIGNATURE),
        python,
    )


def run_scenario(
    sc: Scenario,
    *,
    on_error: Literal["raise", "return"] = "raise",
    record: bool = True,
    abort: npt.NDArray[np.float64] | None = None,
) -> SimulationResult:
    """Run a validated scenario (``record=False``: online metrics only; ``abort``: a
    :func:`new_abort_flag` that stops the run from another thread)."""
    sim = sc.simulation
    vehicle = sc.vehicle
    model = build_model(sc)
    channels = vehicle.channels()
    faults = sensor_fault_table(sc.faults, [ch.name for ch in channels])
    sensing = sc.sensors.build(channels, faults)
    key = _core.model_key(model)
    signature = _core.loop_signature(key, sensing is None)
    loop = _core.loop_dispatcher(key, sensing is None)
    if needs_compile(loop, signature):
        # a cold start: the controller's step compiles in a helper process, on the other
        # core, while this one compiles the loop (they are independent)
        vehicle_scope = type(sc.controller).scope == "vehicle"
        compile_in_helper(
            type(sc.controller).step, "pneumatic_suspension.controllers.interface",
            "VEHICLE_STEP_SIGNATURE" if vehicle_scope else "STEP_SIGNATURE",
        )  # fmt: skip
    run = compile_controller(sc, initial_measurement(sc, model, key))
    # a controller in plain Python runs the loop that stops at its samples
    samples = run.compiled[0].python is not None
    loop = _core.compiled_loop(key, sensing is None, samples)
    available = available_signals(sc, run.diagnostic_names)
    recording, kept = build_recording(sc, available, record)
    layout = vehicle.metric_layout()
    n_u = len(vehicle.corners)
    metrics = build_online_metrics(sc, layout, n_u)
    control = run.control
    work = _core.new_workspace(
        len(channels),
        len(vehicle.record_columns(sc.actuator)),
        n_u,
        control.delay,
        0 if sensing is None else sensing.delay,
        metrics,
    )
    x = np.ascontiguousarray(initial_plant_state(sc), dtype=np.float64)
    loop_compiled = hasattr(loop, "overloads")
    corner_step, vehicle_step, python = _steps(run, loop_compiled)
    sample = None
    if python is not None and not samples:  # a step numba could not compile
        samples = True
        loop = _core.compiled_loop(key, sensing is None, samples)
    if samples:
        control = control._replace(external=1)
        preview = Preview(
            model.roads,
            getattr(sc.road, "speed", None),
            sc.sensors.preview_noise,
            seed=sc.sensors.seed + 1,
        )
        sample = Samples(run.compiled, [python], control, work, sim.dt, preview)
    # compiled: called with exactly its argument types (no type resolution per call)
    if not loop_compiled:
        loop = _core._run_samples if samples else _core._run
    elif not samples:
        loop = entry_point(loop, signature)
    args = (
        corner_step,
        vehicle_step,
        control,
        model,
        sensing,
        x,
        float(sim.dt),
        int(sim.n_steps),
        work,
        recording,
        metrics,
        new_abort_flag() if abort is None else abort,
    )
    status, k_stop, n_rows = _core.run_loop(loop, args, sample)
    run.check_guard()
    if status == INTERRUPTED:
        raise KeyboardInterrupt(f"simulation interrupted at t = {k_stop * sim.dt:.6g} s")
    result = SimulationResult(
        scenario=sc,
        signals=signals(recording, kept, n_rows),
        online_metrics=online_metrics(metrics.acc, layout, n_u, sim.dt),
        stop_time=k_stop * sim.dt,
    )
    if status != OK:
        _stopped(result, run, int(status), k_stop, x, on_error)
    return result


def _stopped(
    result: SimulationResult,
    run: ControllerRun,
    status: int,
    k_stop: int,
    x: npt.NDArray[np.float64],
    on_error: Literal["raise", "return"],
) -> None:
    """Set the status and the message of a run that stopped early (raise it if asked)."""
    sc = result.scenario
    t = k_stop * sc.simulation.dt
    short, text = describe(status, run.status_messages)
    state = ", ".join(f"{n}={v:.6g}" for n, v in zip(plant_state_names(sc), x, strict=True))
    result.status = short
    result.message = f"simulation stopped at t = {t:.6g} s: {text}; state: {state}"
    shown = run.compiled[0].status_diagnostics
    if status >= CONTROLLER and shown:
        names = run.compiled[0].diagnostic_names
        values = run.diagnostics()
        parts = []
        for c in range(len(run.compiled)):
            prefix = "" if len(run.compiled) == 1 else f"{sc.vehicle.corners[c]}."
            parts += [f"{prefix}{n}={values[c, names.index(n)]:.6g} m" for n in shown]
        result.message += "; " + ", ".join(parts)
    if on_error == "raise":
        raise SimulationError(result.message, result)
