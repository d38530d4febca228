"""The pieces of the closed loop timed alone, for ``bench_simulate.py``.

Each piece runs in a compiled loop of its own over the same number of steps as the
run it is a part of, on the compiled objects the simulator itself builds
(``simulator.build_model``, ``controllers.runtime.compile_controller``,
``online_metrics.build_online_metrics``) and the functions the loop calls
(``vehicles.compiled.advance``: exogenous inputs, RK4, finite and model checks;
``_core.sos_step`` / ``_core._accumulate``: the online metrics; a controller step as
the first-class function value the loop is given, ``_compiling.first_class``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit, types

import pneumatic_suspension as ps
from pneumatic_suspension import _core
from pneumatic_suspension._compiling import first_class
from pneumatic_suspension._signals import zero_signal
from pneumatic_suspension.controllers.interface import (
    STEP_SIGNATURE,
    STEP_TYPE,
    VEHICLE_STEP_SIGNATURE,
    VEHICLE_STEP_TYPE,
    controller_from_dict,
    controller_names,
)
from pneumatic_suspension.controllers.runtime import ControllerRun, compile_controller, jit_step
from pneumatic_suspension.online_metrics import build_online_metrics
from pneumatic_suspension.recording import available_signals
from pneumatic_suspension.simulator import build_model, initial_measurement, initial_plant_state
from pneumatic_suspension.vehicles.compiled import advance, exogenous_at

FloatArray = npt.NDArray[np.float64]
_A1 = types.float64[::1]


#: The clock of :func:`best_of`: this thread's CPU time (``time.thread_time``: on a shared
#: machine other processes' load hardly moves it) or, ``bench_simulate.py --clock wall``,
#: ``time.perf_counter``. Every timed piece runs on the calling thread.
CLOCKS: dict[str, Callable[[], float]] = {"cpu": time.thread_time, "wall": time.perf_counter}
clock: list[Callable[[], float]] = [time.thread_time]


def best_of(repeat: int, fn: Callable[[], Any], *, budget: float = 30.0) -> tuple[float, Any]:
    """Fastest time (:data:`clock`) of ``repeat`` calls (fewer if one exceeds ``budget`` s)."""
    best = math.inf
    out = None
    now = clock[0]
    for _ in range(max(repeat, 1)):
        t0 = now()
        out = fn()
        elapsed = now() - t0
        best = min(best, elapsed)
        if elapsed > budget:
            break
    return best, out


@njit(cache=True)
def _plant_loop(model: Any, x: FloatArray, dt: float, n: int) -> int:
    """The plant part of ``_core._run``: ``vehicles.compiled.advance`` (the exogenous
    inputs twice per step, RK4, the finite and the model's checks) over ``n`` steps with
    the commands held at 0. Returns the steps done."""
    n_x = x.shape[0]
    kbuf = np.empty((4, n_x))
    xs = np.empty(n_x)
    w = np.empty((len(model.roads), 2))
    u = np.zeros(len(model.actuators))
    exo = exogenous_at(model, 0.0, w)
    _, done, _ = advance(model, x, u, 0, dt, n, exo, kbuf, xs, w)
    return done


@njit(cache=True)
def _metrics_loop(metrics: Any, m_rows: FloatArray, u: FloatArray, dt: float) -> None:
    """The per-step online metrics of ``_core._run``: each comfort acceleration through
    the paper's W(s) and the ISO 2631-1 filter (``sos_step``), then every window
    (``_accumulate``); ``m_rows`` (n_steps, n_inputs) the metric inputs of each step."""
    n_acc = metrics.sos_paper.shape[0]
    zi_p = np.zeros((n_acc, metrics.sos_paper.shape[1], 2))
    zi_k = np.zeros((n_acc, metrics.sos_weighted.shape[1], 2))
    weighted = np.empty((n_acc, 2))
    for k in range(m_rows.shape[0]):
        m = m_rows[k]
        for i in range(n_acc):
            weighted[i, 0] = _core.sos_step(metrics.sos_paper[i], zi_p[i], m[i])
            weighted[i, 1] = _core.sos_step(metrics.sos_weighted[i], zi_k[i], m[i])
        _core._accumulate(metrics, k * dt, m, weighted, u, 0.1)


@njit(types.float64(STEP_TYPE, _A1, _A1, _A1, _A1, types.float64, types.int64), cache=True)
def _corner_step_loop(step, y, state, p, diag, dt, n):
    """``n`` calls of a per-corner step, called as the loop calls it (a first-class
    function of ``STEP_SIGNATURE``), on the measurement ``y``."""
    acc = 0.0
    for k in range(n):
        u, _ = step(k * dt, y, state, p, dt, diag)
        acc += u
    return acc


@njit(
    types.float64(VEHICLE_STEP_TYPE, _A1, _A1, _A1, _A1, types.float64, types.int64, _A1),
    cache=True,
)
def _vehicle_step_loop(step, y, state, p, diag, dt, n, u):
    """``n`` calls of a whole-vehicle step (``VEHICLE_STEP_SIGNATURE``), the commands in ``u``."""
    acc = 0.0
    for k in range(n):
        step(k * dt, y, state, p, dt, diag, u)
        acc += u[0]
    return acc


def equilibrium_run(sc: ps.Scenario) -> tuple[ControllerRun, FloatArray]:
    """The scenario's controller packed as ``run_scenario`` packs it, and the measurement
    each step is timed on: the noise-free first measurement of the vehicle at its static
    equilibrium (``initial_state`` zeros: the states are measured from it), so that the
    PPF controllers stay inside their funnel for the whole timing."""
    fields = type(sc.initial_state).model_fields  # coordinates from the equilibrium: zeros
    at_rest = sc.with_updates({f"initial_state.{name}": 0.0 for name in fields})
    model = build_model(at_rest)
    y0 = initial_measurement(at_rest, model)
    return compile_controller(at_rest, y0), y0


def time_step(run: ControllerRun, y_full: FloatArray, dt: float, n: int, repeat: int) -> float:
    """ns per call of the step of ``run`` (its first corner's for a per-corner one) on
    ``y_full``, best of ``repeat``; NaN for a controller in plain Python."""
    ctrl = run.compiled[0]
    step, compiled = jit_step(ctrl)
    if not compiled:
        return math.nan
    control = run.control
    p = control.params[0].copy()
    diag = control.diag[0].copy()
    if run.scope == "corner":
        fc = first_class(step, STEP_SIGNATURE)
        y = np.where(control.measured != 0.0, y_full[control.channel_index[0]], math.nan)

        def once() -> None:
            _corner_step_loop(fc, y, control.state[0].copy(), p, diag, dt, n)

    else:
        fv = first_class(step, VEHICLE_STEP_SIGNATURE)
        y = np.where(control.measured != 0.0, y_full, math.nan)
        u = np.zeros(len(run.corners))

        def once() -> None:
            _vehicle_step_loop(fv, y, control.state[0].copy(), p, diag, dt, n, u)

    once()
    return best_of(repeat, once)[0] * 1e9 / n


def breakdown(sc: ps.Scenario, repeat: int, n_steps: int) -> list[tuple[str, float]]:
    """ns per RK4 step of the pieces of our loop for one scenario (ms for fixed costs)."""
    model = build_model(sc)
    dt = sc.simulation.dt
    per = 1e9 / n_steps
    out: list[tuple[str, float]] = []
    x0 = np.ascontiguousarray(initial_plant_state(sc), dtype=np.float64)

    def plant(m: Any) -> Callable[[], None]:
        return lambda: (_plant_loop(m, x0.copy(), dt, n_steps), None)[1]

    z = zero_signal()  # the quarter car's model: the road only, no mass/disturbance signal
    bare = model._replace(mass_variation=z, body_disturbance=z, pressure_disturbance=z)
    plant(model)()
    plant(bare)()
    t_plant, _ = best_of(repeat, plant(model))
    t_bare, _ = best_of(repeat, plant(bare))

    run, y_eq = equilibrium_run(sc)
    t_ctrl = time_step(run, y_eq, dt, n_steps, repeat) / per
    variants: list[tuple[str, float]] = []
    if run.name == "proposed":
        for label, var_sc in (
            ("      same with a 1-node network (n_nodes = 1)",
             sc.with_updates({"controller.network.n_nodes": 1})),
            ("      eso_backstepping step (same law, no network)",
             sc.replace(controller=ps.paper_scenario("eso_backstepping").controller)),
        ):  # fmt: skip
            var_run, var_y = equilibrium_run(var_sc)
            variants.append((label, time_step(var_run, var_y, dt, n_steps, repeat)))

    layout = sc.vehicle.metric_layout()
    n_u = len(sc.vehicle.corners)
    rng = np.random.default_rng(0)
    m_rows = np.ascontiguousarray(rng.standard_normal((n_steps + 1, layout.n_inputs)))
    u = np.zeros(n_u)

    def metrics() -> None:
        _metrics_loop(build_online_metrics(sc, layout, n_u), m_rows, u, dt)

    metrics()
    t_metrics, _ = best_of(repeat, metrics)

    short = sc.with_updates({"simulation.duration": 10 * dt})
    t_fixed, _ = best_of(repeat, lambda: ps.run_scenario(short, record=False))
    t_loop, _ = best_of(repeat, lambda: ps.run_scenario(sc, record=False))
    t_loop -= t_fixed
    out.append(("whole loop, record=False (run_scenario minus its fixed cost)", t_loop * per))
    out.append(("  plant RK4 + checks, paper exogenous signals (4 sines)", t_plant * per))
    out.append(("    same with only the road signal (mass/disturbances zero)", t_bare * per))
    out.append((f"  controller step '{run.name}' alone (called as in the loop)", t_ctrl * per))
    out.extend(variants)
    out.append(("  online metrics: 2 SOS filters + 2 windows", t_metrics * per))
    rest = t_loop - t_plant - t_ctrl - t_metrics
    out.append(("  rest: measurement, metric inputs, sampling, first-class call", rest * per))

    # recording: the loop writes one contiguous row per signal; run_scenario takes views
    n_cols = len(available_signals(sc, run.diagnostic_names))
    n_rec = n_steps + 2

    def allocate_only() -> None:
        rec = np.zeros((n_cols, n_rec))
        rec[:, ::512] = 1.0  # first touch of the pages, as the loop does

    t_alloc, _ = best_of(repeat, allocate_only)
    t_rec, _ = best_of(repeat, lambda: ps.run_scenario(sc, record=True))
    t_norec = t_loop + t_fixed
    out.append((f"recording every step ({n_cols} signals): record=True - record=False",
                (t_rec - t_norec) * per))  # fmt: skip
    out.append(("  of which np.zeros + first touch of its pages", t_alloc * per))
    out.append(("  rest: the loop's writes, SimulationResult", (t_rec - t_norec - t_alloc) * per))
    out.append(("fixed cost per run_scenario call (ms, not per step)", t_fixed * 1e3))
    return out


def step_costs(
    sc: ps.Scenario, vehicle_sc: ps.Scenario, repeat: int, n_steps: int
) -> tuple[dict[str, float], dict[str, str]]:
    """ns per call of each registered controller's step alone, at the equilibrium
    measurement, in the compiled loops above: ``(costs, notes)``. The per-corner
    controllers on ``sc`` (the proposed one first), the whole-vehicle ones on
    ``vehicle_sc`` (a car with several corners: one call commands every corner); a
    controller in plain Python (mpc) has no compiled step and is only noted."""
    dt = sc.simulation.dt
    costs: dict[str, float] = {}
    notes: dict[str, str] = {}
    others = [n for n in controller_names() if n not in ("proposed", "passive")]
    for name in ("proposed", *others):
        cfg = controller_from_dict(name)
        on = vehicle_sc if type(cfg).scope == "vehicle" else sc
        try:
            run, y_eq = equilibrium_run(on.replace(controller=cfg))
        except ImportError as exc:  # an optional extra (e.g. osqp for mpc) not installed
            notes[name] = f"not timed: {exc}"
            continue
        value = time_step(run, y_eq, dt, n_steps, repeat)
        if math.isnan(value):
            notes[name] = "plain Python (no compiled step): benchmarks/bench_mpc.py"
            continue
        costs[name] = value
        if run.scope == "vehicle":
            notes[name] = f"whole vehicle, {len(run.corners)} corners per call ({on.vehicle.model})"
    return costs, notes
