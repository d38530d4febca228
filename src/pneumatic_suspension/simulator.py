"""The one entry function: :func:`simulate`.

The parts meet here: the plant (with its road and disturbances), the controller, the
solver settings and what to record. All the numerical work happens in the compiled
loop of :mod:`._core`; this module validates, packs and unpacks.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, wait
from typing import Any, Literal, TypeVar

import numpy as np
import numpy.typing as npt
from numba import njit
from numba.core.errors import NumbaError

from . import _core
from ._compiling import compile_in_helper, ensure_compiled, entry_point, first_class, needs_compile
from .controllers.interface import (
    MEASUREMENTS,
    STEP_SIGNATURE,
    CompiledController,
    ControllerConfig,
    ControllerContractError,
    controller_from_dict,
)
from .faults import plant_fault_times, sensor_fault_table
from .metric_registry import MIN_WINDOW_SAMPLES, ONLINE_METRIC_KEYS, WINDOW_NAMES
from .parameters import QuarterCarParameters
from .plant import N_MEASUREMENTS, STATE_NAMES, VALVE_STATE_NAMES, PlantModel, measure
from .result import SimulationResult
from .scenario import Scenario, load_scenario
from .status import CONTROLLER, INTERRUPTED, OK, describe
from .weighting import weighting_sos


class SimulationError(RuntimeError):
    """A run left its valid region. ``result`` keeps what was computed up to then."""

    def __init__(self, message: str, result: SimulationResult) -> None:
        super().__init__(message)
        self.result = result


def build_model(scenario: Scenario) -> PlantModel:
    """The compiled plant of a scenario (parameters, actuator and its faults, road,
    disturbances)."""
    sim = scenario.simulation
    dist = scenario.disturbances
    plant = scenario.plant
    valve = scenario.actuator.compiled(
        plant.valve_gain, plant.gas_temperature, **plant_fault_times(scenario.faults)
    )
    return PlantModel(
        plant.compiled(valve),
        scenario.road.build(sim.duration, sim.dt),
        dist.mass_variation.build(sim.duration, sim.dt),
        dist.body.build(sim.duration, sim.dt),
        dist.pressure.build(sim.duration, sim.dt),
    )


def initial_plant_state(scenario: Scenario) -> npt.NDArray[np.float64]:
    """The plant's state at t = 0: ``initial_state``, and for the valve actuator the spool
    at rest (closed, 0) appended."""
    x = scenario.initial_state.as_array()
    if scenario.actuator.model == "valve":
        x = np.append(x, 0.0)
    return np.ascontiguousarray(x)


def plant_state_names(scenario: Scenario) -> tuple[str, ...]:
    """The names of the plant's state for ``scenario``: :data:`.plant.STATE_NAMES`, and
    ``spool`` after them for the valve actuator (:data:`.plant.VALVE_STATE_NAMES`)."""
    return VALVE_STATE_NAMES if scenario.actuator.model == "valve" else STATE_NAMES


def require_ideal_plant(scenario: Scenario, where: str) -> None:
    """ValueError unless ``scenario`` runs the paper's ideal actuator with ideal sensors
    and no faults: what the continuous-time adapters (``where``) without the valve model
    cover (:func:`require_ideal_sensors_and_no_faults` for the others)."""
    if scenario.actuator.model != "ideal":
        raise ValueError(
            f"{where}: actuator.model = {scenario.actuator.model!r} is not supported here "
            "(only the ideal actuator); run it with simulate"
        )
    require_ideal_sensors_and_no_faults(scenario, where)


def require_ideal_sensors_and_no_faults(scenario: Scenario, where: str) -> None:
    """ValueError if ``scenario`` has faults or sensor delay, bias or resolution: the
    sampled loop applies them, a continuous-time system (``where``) has no room for
    them. Both actuator models pass."""
    if scenario.faults:
        raise ValueError(f"{where}: faults are not supported here; run them with simulate")
    s = scenario.sensors
    if s.delay != 0 or np.any(s.table()[1:] != 0.0):
        raise ValueError(
            f"{where}: sensor delay, bias and resolution are not supported here (set them "
            "to 0); run them with simulate"
        )


def initial_measurement(scenario: Scenario, model: PlantModel) -> npt.NDArray[np.float64]:
    """The noise-free measurement vector at t = 0 (for controllers' initial states)."""
    ensure_compiled(measure, _core.MEASURE_SIGNATURE, "the plant's measurement")
    y0 = np.empty(N_MEASUREMENTS)
    measure(0.0, scenario.initial_state.as_array(), model, y0)
    return y0


def compile_controller(scenario: Scenario, model: PlantModel) -> CompiledController:
    """Validate the initial condition for the controller and pack it; the controller sees
    the first measurement with its undeclared channels NaN, as at every sample."""
    y0 = initial_measurement(scenario, model)
    cfg = scenario.controller.for_actuator(scenario.actuator)
    declared = type(cfg).measures or ()
    measures = cfg.measurements()
    if not set(measures) <= set(declared):
        raise ControllerContractError(
            f"controller {cfg.name!r}: measurements() {measures} is not within its "
            f"declared measures {tuple(declared)}"
        )
    have = scenario.sensors.channels
    missing = [] if have is None else [m for m in measures if m not in have]
    if missing:
        raise ValueError(
            f"controller {cfg.name!r} measures {', '.join(map(repr, missing))}, which the "
            f"car has no sensor for (sensors.channels = {list(have or ())}); add it or "
            "choose a controller that measures only those"
        )
    y0 = np.where([n in measures for n in MEASUREMENTS], y0, math.nan)
    cfg.check_initial(y0)
    ts = scenario.simulation.dt * scenario.simulation.steps_per_sample
    limit = scenario.actuator.voltage_limit
    ctrl = cfg.build(
        nominal_plant(scenario), ts, y0, voltage_limit=math.inf if limit is None else float(limit)
    )
    if ctrl.measures != measures:
        raise ControllerContractError(
            f"controller {cfg.name!r}: built with measures {ctrl.measures}, but its "
            f"measurements() are {measures}"
        )
    return ctrl


def nominal_plant(scenario: Scenario) -> QuarterCarParameters:
    """What a controller may know of the plant: the scenario's parameters with the
    controller's ``nominal_sprung_mass`` and without the bellow stiffness k_ap (eq. 10,
    unknown to every design); the mass variation and the disturbances are not in it."""
    return dataclasses.replace(
        scenario.plant,
        sprung_mass=scenario.controller.nominal_sprung_mass,
        bellow_stiffness=0.0,
    )


def metric_windows(scenario: Scenario) -> npt.NDArray[np.float64]:
    """Rows (t_start, t_end) of the windows in :data:`WINDOW_NAMES`."""
    return np.array([[0.0, math.inf], [scenario.metrics.steady_start, math.inf]])


_SOS_CACHE: dict[float, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = {}


def weighting_filters(dt: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Discrete SOS of the paper's W(s) and of ISO 2631-1 Wk at the step rate 1/dt."""
    if dt not in _SOS_CACHE:
        fs = 1.0 / dt
        _SOS_CACHE[dt] = (
            np.ascontiguousarray(weighting_sos("paper", fs), dtype=np.float64),
            np.ascontiguousarray(weighting_sos("wk", fs), dtype=np.float64),
        )
    return _SOS_CACHE[dt]


DIAG_GUARD = 8
"""Entries past a step's declared diagnostics, held at GUARD_VALUE to catch writes."""
GUARD_VALUE = -7.3786976294838206e19  # -2**66: a value no diagnostic is likely to write


def _jit_step(ctrl: CompiledController) -> tuple[Any, bool]:
    """The controller step as a compiled function, or the plain one (slow path)."""
    step = ctrl.step
    if hasattr(step, "py_func"):
        if not getattr(step, "signatures", True):  # a lazy dispatcher: compile on first use
            ensure_compiled(step, STEP_SIGNATURE, f"controller {ctrl.name!r}")
        return step, True
    try:
        compiled = njit(STEP_SIGNATURE)(step)
        return compiled, True
    except NumbaError as exc:
        warnings.warn(
            f"controller {ctrl.name!r}: its step does not compile with numba ({exc!s:.200}); "
            "running the closed loop in plain Python (slow)",
            RuntimeWarning,
            stacklevel=3,
        )
        return step, False


def _online_metrics(acc: npt.NDArray[np.float64], dt: float) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for w, name in enumerate(WINDOW_NAMES[: acc.shape[0]]):
        r = acc[w]
        n = r[_core.ACC_COUNT]
        if n < MIN_WINDOW_SAMPLES:  # nothing to average: no numbers, only the count
            out[name] = {"n_samples": n}
            continue
        settling = (
            math.nan
            if r[_core.ACC_LAST_VIOLATED]
            else (
                r[_core.ACC_FIRST_T]
                if r[_core.ACC_LAST_VIOLATION] < r[_core.ACC_FIRST_T]
                else r[_core.ACC_LAST_VIOLATION] + dt
            )
        )
        values = {
            "rms_acc": math.sqrt(r[_core.ACC_SUM_A2] / n),
            "peak_acc": r[_core.ACC_MAX_A],
            "rms_acc_weighted": math.sqrt(r[_core.ACC_SUM_AW2] / n),
            "rms_acc_wk": math.sqrt(r[_core.ACC_SUM_AWK2] / n),
            "vdv": (r[_core.ACC_SUM_AWK4] * dt) ** 0.25,
            "max_abs_rsd": r[_core.ACC_MAX_RSD],
            "rsd_within_limit": float(r[_core.ACC_MAX_RSD] < 1.0),
            "max_abs_rtf": r[_core.ACC_MAX_RTF],
            "rtf_within_limit": float(r[_core.ACC_MAX_RTF] < 1.0),
            "rms_u": math.sqrt(r[_core.ACC_SUM_U2] / n),
            "max_abs_u": r[_core.ACC_MAX_U],
            "settling_time": settling,
            "ppf_min_margin": r[_core.ACC_MIN_MARGIN],
            "window_start": r[_core.ACC_FIRST_T],
            "window_end": r[_core.ACC_LAST_T],
            "n_samples": n,
        }
        out[name] = {key: values[key] for key in ONLINE_METRIC_KEYS}  # the registry's order
    return out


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
        initial_state: overrides ``scenario.initial_state``: (z_s, z_s_dot, z_u,
            z_u_dot, p_as) in m, m/s, m, m/s, Pa.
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
        initial_state = list(initial_state)
        if len(initial_state) != len(STATE_NAMES):
            raise ValueError(
                f"initial_state: expected {len(STATE_NAMES)} values ({', '.join(STATE_NAMES)}),"
                f" got {len(initial_state)}"
            )
        changes["initial_state"] = dict(zip(STATE_NAMES, map(float, initial_state), strict=True))
    if changes:
        sc = load_scenario({**sc.model_dump(), **changes})
    return run_scenario(sc, on_error=on_error, abort=abort)


T = TypeVar("T")


def new_abort_flag() -> npt.NDArray[np.float64]:
    """A fresh abort flag for :func:`run_scenario`: set ``flag[0] = 1`` (from any
    thread) to stop the runs given it within 1024 RK4 steps (they raise
    ``KeyboardInterrupt``). Each caller owns its flag, so nothing is left set for others."""
    return np.zeros(1)


def interruptible(run: Callable[[npt.NDArray[np.float64]], T]) -> T:
    """``run(flag)`` on a worker thread, so that Ctrl-C in the main thread stops a long
    compiled run at once (``flag``, a :func:`new_abort_flag`, is passed on to
    :func:`simulate` / :func:`run_scenario` as ``abort=``) instead of after it ends; the
    ``KeyboardInterrupt`` is re-raised. A further Ctrl-C while the run winds down is
    absorbed. For command lines and notebooks."""
    flag = new_abort_flag()
    futures: list[Future[T]] = []
    with ThreadPoolExecutor(1, thread_name_prefix="simulate") as pool:
        try:  # a Ctrl-C even while the run is being submitted sets the flag
            futures.append(pool.submit(run, flag))
            return futures[0].result()
        except KeyboardInterrupt:
            wind_down(flag, futures)
            raise


def wind_down(
    flag: npt.NDArray[np.float64],
    futures: Iterable[Future[Any]],
    executor: ThreadPoolExecutor | None = None,
) -> None:
    """The Ctrl-C wind-down: set ``flag`` (the :func:`new_abort_flag` the runs were
    given: they stop within 1024 RK4 steps), cancel what waits in ``executor``'s queue,
    and wait for the ``futures`` still running; a further Ctrl-C meanwhile is absorbed."""
    flag[0] = 1.0
    if executor is not None:  # a future cancelled in the queue counts as done
        executor.shutdown(wait=False, cancel_futures=True)
    running = [f for f in futures if not f.done()]
    while running:
        with contextlib.suppress(KeyboardInterrupt):
            wait(running)
        running = [f for f in running if not f.done()]


def recorded_signals(scenario: Scenario, available: Sequence[str]) -> tuple[str, ...]:
    """The signals a run of ``scenario`` records, in ``available`` order (``t`` first).

    ``available``: the recorded columns then the controller's diagnostics. Raises
    ValueError naming an unknown entry of ``simulation.record_signals`` and the valid ones.
    """
    wanted = scenario.simulation.record_signals
    if wanted is None:
        return tuple(available)
    unknown = [n for n in wanted if n not in available]
    if unknown:
        raise ValueError(
            f"simulation.record_signals: {', '.join(map(repr, unknown))} not recorded by "
            f"this run (controller {scenario.controller.name!r}); valid: {', '.join(available)}"
        )
    chosen = {"t", *wanted}
    return tuple(n for n in available if n in chosen)


def check_scenario(scenario: Scenario) -> None:
    """Everything short of running ``scenario``: its fields (already, as a
    :class:`Scenario`), the compiled road and disturbance signals, the controller's
    build (e.g. the initial error inside the prescribed-performance funnel) and the
    recorded signal names. Raises ``ValueError`` / :class:`ScenarioError` naming the
    field. (Here, not in :mod:`.scenario`: it compiles the model, a higher layer.)"""
    ctrl = compile_controller(scenario, build_model(scenario))
    recorded_signals(scenario, available_signals(scenario, ctrl))


def available_signals(scenario: Scenario, ctrl: CompiledController) -> tuple[str, ...]:
    """The signals a run can record: the plant's columns (the valve's only for the valve
    actuator), then the controller's diagnostics."""
    plant = _core.PLANT_COLUMNS if scenario.actuator.model == "valve" else _core.RECORD_COLUMNS
    return plant + tuple(ctrl.diagnostic_names)


def _check_recording_fits(n_signals: int, n_rows: int, n_steps: int) -> None:
    """Refuse (ValueError) a recording larger than half of this machine's memory."""
    need = 8.0 * n_signals * n_rows
    try:
        memory = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        memory = 16.0 * 2**30
    if need > 0.5 * memory:
        every = math.ceil(need / (0.1 * memory))
        raise ValueError(
            f"simulation: recording {n_signals} signals at {n_rows} time steps needs "
            f"{need / 2**30:.1f} GiB, more than half of this machine's "
            f"{memory / 2**30:.1f} GiB; record every n-th step (simulation.record_every = "
            f"{every} or more) or metrics only (record_every = 0); {n_steps} RK4 steps"
        )


def loop_specialisation(sc: Scenario) -> tuple[bool, bool]:
    """``(ideal_sensors, ideal_actuator)``: whether ``sc`` runs without the sensor models
    (no noise, bias, resolution, delay or sensor fault) and on the ideal actuator; each
    selects the loop's specialisation without that model (:func:`._core.compiled_loop`)."""
    ideal_sensors = sc.sensors.ideal and sensor_fault_table(sc.faults).shape[0] == 0
    return ideal_sensors, sc.actuator.model == "ideal"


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
    sensor_faults = sensor_fault_table(sc.faults)
    ideal_sensors, ideal_actuator = loop_specialisation(sc)
    loop_signature = _core.loop_signature(ideal_sensors, ideal_actuator)
    if needs_compile(_core.LOOPS[ideal_sensors, ideal_actuator], loop_signature):
        # a cold start: the controller's step compiles in a helper process, on the other
        # core, while this one compiles the loop (they are independent)
        compile_in_helper(
            type(sc.controller).step, "pneumatic_suspension.controllers.interface",
            "STEP_SIGNATURE",
        )  # fmt: skip
    # first, so that a cold compile is announced at once
    loop = _core.compiled_loop(ideal_sensors, ideal_actuator)
    model = build_model(sc)
    ctrl = compile_controller(sc, model)
    step, compiled = _jit_step(ctrl)
    n_steps = sim.n_steps
    every = sim.record_every if record else 0
    # every every-th step, plus room for a stopping sample between two of them
    n_rec = n_steps // every + 2 if every > 0 else 0
    names = _core.PLANT_COLUMNS + tuple(ctrl.diagnostic_names)
    kept = recorded_signals(sc, available_signals(sc, ctrl))
    rows = np.full(len(names), -1, dtype=np.int64)
    for row, name in enumerate(kept):
        rows[names.index(name)] = row
    _check_recording_fits(len(kept), n_rec, n_steps)
    rec = np.zeros((len(kept), n_rec))  # one row per recorded signal
    x = initial_plant_state(sc)
    windows = metric_windows(sc)
    acc = np.zeros((windows.shape[0], _core.N_ACC))
    acc[:, _core.ACC_MIN_MARGIN] = math.inf
    acc[:, _core.ACC_LAST_VIOLATION] = -math.inf
    sos_paper, sos_wk = weighting_filters(sim.dt)
    limit = sc.actuator.voltage_limit
    u_max = math.inf if limit is None else float(limit)
    if compiled:  # called with exactly the loop's argument types: no type resolution
        loop = entry_point(loop, loop_signature)
        step = first_class(step, STEP_SIGNATURE)
    else:
        loop = _core._loop
    n_diag = len(ctrl.diagnostic_names)
    diag = np.zeros(n_diag + DIAG_GUARD)  # a guard: writes past the declared ones show
    diag[n_diag:] = GUARD_VALUE
    status, k_stop, n_rows = loop(
        step,
        np.ascontiguousarray(ctrl.params, dtype=np.float64),
        np.ascontiguousarray(ctrl.initial_state, dtype=np.float64).copy(),
        diag,
        model,
        None if ideal_actuator else model.params.valve,
        x,
        float(sim.dt),
        int(n_steps),
        int(sim.steps_per_sample),
        int(every),
        rec,
        rows,
        -u_max,
        u_max,
        None if ideal_sensors else sc.sensors.table(),
        int(sc.sensors.delay),
        sensor_faults,
        ctrl.measured_mask(),
        int(sc.sensors.seed),
        windows,
        float(sc.metrics.settling_band),
        int(ctrl.margin_index),
        sos_paper,
        sos_wk,
        acc,
        new_abort_flag() if abort is None else abort,
    )
    if np.any(diag[n_diag:] != GUARD_VALUE):
        raise ControllerContractError(
            f"controller {ctrl.name!r} wrote diagnostics past its {n_diag} declared ones "
            f"({', '.join(ctrl.diagnostic_names) or 'none'}); check_controller names them"
        )
    if status == INTERRUPTED:
        raise KeyboardInterrupt(f"simulation interrupted at t = {k_stop * sim.dt:.6g} s")
    signals = {name: rec[i, :n_rows] for i, name in enumerate(kept)}
    result = SimulationResult(
        scenario=sc,
        signals=signals,
        online_metrics=_online_metrics(acc, sim.dt),
        stop_time=k_stop * sim.dt,
    )
    if status != OK:
        short, text = describe(int(status), ctrl.status_messages)
        state = ", ".join(f"{n}={v:.6g}" for n, v in zip(plant_state_names(sc), x, strict=True))
        result.status = short
        result.message = (
            f"simulation stopped at t = {k_stop * sim.dt:.6g} s: {text}; state: {state}"
        )
        shown = [n for n in ("e1", "ppf_lower", "ppf_upper", "ppf_margin") if n in names]
        if status >= CONTROLLER and shown:
            idx = {n: i for i, n in enumerate(ctrl.diagnostic_names)}
            result.message += "; " + ", ".join(f"{n}={diag[idx[n]]:.6g} m" for n in shown)
        if on_error == "raise":
            raise SimulationError(result.message, result)
    return result
