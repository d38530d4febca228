"""Wall time per simulated second: this simulator vs scipy solve_ivp vs python-control.

    .venv/bin/python benchmarks/bench_simulate.py [--duration 10] [--dt 1e-4] [--repeat 3]
    .venv/bin/python benchmarks/bench_simulate.py --step-costs    # the controller steps only

Runs, side by side, on the paper's section 4.1 scenario (sine road, mass variation,
disturbances):

* passive: ``run_scenario(sc, record=False)`` (online metrics only) and with recording;
  ``solve_ivp`` (RK45, rtol 1e-6, atol 1e-9, ``max_step`` not limited) on
  ``adapters.scipy_ivp.passive_rhs``; python-control ``input_output_response`` on
  ``adapters.python_control.passive_system`` (same tolerances, output grid 1 ms);
* proposed: ours (the discrete controller sampled at dt, ZOH); ``solve_ivp`` and
  python-control on the continuous closed loop of ``adapters.scipy_ivp``;
* a breakdown of our loop (plant RK4 alone, the controller step alone, metrics, the
  recording and its Python post-processing);
* every registered controller's step alone (skyhook, groundhook, hybrid, lqr, the
  backstepping laws and any added since) against the proposed one's, ns per call: a new
  controller's budget is 2x the proposed's (``--step-costs`` prints only this);
* the real valve (``actuator.model = "valve"``) against the ideal actuator on
  ``examples/scenarios/real_valve.toml`` (the ``"valve"`` entry of the JSON line: s/s of
  both and their ratio);
* JIT time: first call in a fresh process with an empty numba cache ("cold") and again
  with that cache filled ("warm"): import of the package through the first completed
  0.1 s simulation, minus the steady-state time of that same run;
* the command line's first ``simulate examples/scenarios/paper.toml`` and first
  ``reproduce``, each in a fresh process on an empty cache (then ``simulate`` warm):
  wall and CPU seconds (user + sys of the child; less sensitive to other load) and the
  load average (``scripts/compile_profile.py`` lists the compile per function).

The last line is one JSON object with the per-simulated-second times (s/s) and the
cold times (``simulate_cold_s``, ``simulate_cold_cpu_s``, ``reproduce_cold_s``, ...).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit
from pneumatic_suspension.plant import N_MEASUREMENTS, PlantModel, advance, exogenous

import pneumatic_suspension as ps
from pneumatic_suspension import _core
from pneumatic_suspension._signals import zero_signal
from pneumatic_suspension.adapters.scipy_ivp import passive_rhs, proposed_closed_loop
from pneumatic_suspension.controllers import CompiledController, controller_from_dict
from pneumatic_suspension.controllers.interface import controller_names
from pneumatic_suspension.controllers.proposed import proposed_step
from pneumatic_suspension.simulator import (
    build_model,
    compile_controller,
    metric_windows,
    nominal_plant,
    weighting_filters,
)

C_LOOP_NS = 625.0  # "a hand-written C loop of this size: ~1.6 million RK4 steps/s"
PC_MAX_SECONDS = 60.0  # python-control runs projected longer than this use a short horizon
PC_SHORT_HORIZON = 0.5  # s


def best_of(repeat: int, fn: Callable[[], Any], *, budget: float = 30.0) -> tuple[float, Any]:
    """Fastest wall time of ``repeat`` calls (fewer if one call exceeds ``budget`` s)."""
    best = math.inf
    out = None
    for _ in range(max(repeat, 1)):
        t0 = time.perf_counter()
        out = fn()
        elapsed = time.perf_counter() - t0
        best = min(best, elapsed)
        if elapsed > budget:
            break
    return best, out


def scenario(controller: str, duration: float, dt: float) -> ps.Scenario:
    return ps.paper_scenario(controller, simulation__duration=duration, simulation__dt=dt)


# --------------------------------------------------------------------------- runs


def run_ours(sc: ps.Scenario, record: bool, repeat: int) -> float:
    ps.run_scenario(sc.with_updates({"simulation.duration": 10 * sc.simulation.dt}))  # JIT
    t, res = best_of(repeat, lambda: ps.run_scenario(sc, record=record))
    assert res.completed, res.message
    return t


def run_solve_ivp(
    rhs: Callable[[float, Any], Any], x0: npt.NDArray[np.float64], duration: float, repeat: int
) -> tuple[float, int, Any]:
    from scipy.integrate import solve_ivp

    rhs(0.0, x0)  # JIT
    t, sol = best_of(
        repeat, lambda: solve_ivp(rhs, (0.0, duration), x0, method="RK45", rtol=1e-6, atol=1e-9)
    )
    assert sol.success, sol.message
    return t, int(sol.nfev), sol


def run_python_control(
    make: Callable[[ps.Scenario], tuple[Any, npt.NDArray[np.float64]]],
    sc: ps.Scenario,
    repeat: int,
) -> tuple[float, float, str]:
    """``(seconds per simulated second, horizon, note)``."""
    import control

    kw = {"rtol": 1e-6, "atol": 1e-9}

    def once(horizon: float) -> float:
        sys_, x0 = make(sc.with_updates({"simulation.duration": horizon}))
        grid = np.linspace(0.0, horizon, int(round(horizon / 1e-3)) + 1)
        t, _ = best_of(
            repeat,
            lambda: control.input_output_response(sys_, grid, 0.0, x0, solve_ivp_kwargs=kw),
        )
        return t

    duration = sc.simulation.duration
    probe_horizon = min(PC_SHORT_HORIZON, duration)
    probe = once(probe_horizon)
    projected = probe / probe_horizon * duration
    if projected > PC_MAX_SECONDS and duration > probe_horizon:
        note = (
            f"python-control: {probe_horizon:g} s horizon only (projected {projected:.0f} s "
            f"for {duration:g} s), reported per simulated second"
        )
        return probe / probe_horizon, probe_horizon, note
    if duration == probe_horizon:
        return probe / duration, duration, ""
    return once(duration) / duration, duration, ""


def passive_system_x0(sc: ps.Scenario) -> tuple[Any, npt.NDArray[np.float64]]:
    from pneumatic_suspension.adapters.python_control import passive_system

    return passive_system(sc), sc.initial_state.as_array()


def proposed_system_x0(sc: ps.Scenario) -> tuple[Any, npt.NDArray[np.float64]]:
    from pneumatic_suspension.adapters.python_control import proposed_closed_loop_system

    system, x0 = proposed_closed_loop_system(sc)
    return system, x0


# ---------------------------------------------------------------------- breakdown


@njit(cache=True)
def _plant_loop(model: Any, x: npt.NDArray[np.float64], dt: float, n: int) -> int:
    """The plant part of ``_core._loop``: ``plant.advance`` (exogenous inputs, RK4,
    finite/volume checks) over ``n`` steps. Returns the steps done."""
    kbuf = np.empty((4, 5))
    xs = np.empty(5)
    _, done, _ = advance(x, 0.0, model, 0, dt, n, exogenous(0.0, model), kbuf, xs)
    return done


@njit(cache=True)
def _metrics_loop(
    a: npt.NDArray[np.float64],
    windows: npt.NDArray[np.float64],
    sos_paper: npt.NDArray[np.float64],
    sos_wk: npt.NDArray[np.float64],
    acc: npt.NDArray[np.float64],
    dt: float,
) -> None:
    """The per-step metrics of ``_core._loop``: two SOS filters and two windows."""
    zi_p = np.zeros((sos_paper.shape[0], 2))
    zi_k = np.zeros((sos_wk.shape[0], 2))
    for k in range(a.shape[0]):
        t = k * dt
        aw = _core.sos_step(sos_paper, zi_p, a[k])
        awk = _core.sos_step(sos_wk, zi_k, a[k])
        _core._accumulate(acc, windows, t, a[k], aw, awk, 0.1, 0.1, 1.0, a[k], 0.003, 1.0)


@njit(cache=True)
def _controller_loop(
    step: Any,
    p: npt.NDArray[np.float64],
    state: npt.NDArray[np.float64],
    diag: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
    dt: float,
    n: int,
) -> float:
    acc = 0.0
    for k in range(n):
        u, _ = step(k * dt, y, state, p, dt, diag)
        acc += u
    return acc


def breakdown(sc: ps.Scenario, repeat: int, n_steps: int) -> list[tuple[str, float]]:
    """ns per RK4 step of the pieces of our loop for one scenario (ms for fixed costs)."""
    model = build_model(sc)
    dt = sc.simulation.dt
    per = 1e9 / n_steps
    out: list[tuple[str, float]] = []

    def plant(m: Any) -> Callable[[], None]:
        return lambda: (_plant_loop(m, sc.initial_state.as_array(), dt, n_steps), None)[1]

    z = zero_signal()
    bare = PlantModel(model.params, model.road, z, z, z)
    plant(model)()
    plant(bare)()
    t_plant, _ = best_of(repeat, plant(model))
    t_bare, _ = best_of(repeat, plant(bare))

    ctrl = compile_controller(sc, model)
    p = np.ascontiguousarray(ctrl.params, dtype=np.float64)
    diag = np.zeros(max(len(ctrl.diagnostic_names), 1))
    y0 = np.zeros(N_MEASUREMENTS)  # the equilibrium: stays inside the funnel for the whole run
    step = proposed_step if ctrl.name == "proposed" else ctrl.step

    # the controller's initial state for a start at the equilibrium y0
    state0 = sc.controller.build(nominal_plant(sc), dt, y0).initial_state

    def controller() -> None:
        state = np.ascontiguousarray(state0, dtype=np.float64).copy()
        _controller_loop(step, p, state, diag, y0, dt, n_steps)

    controller()
    t_ctrl, _ = best_of(repeat, controller)
    variants: list[tuple[str, float]] = []
    if ctrl.name == "proposed":
        for label, changes in (
            ("      same with a 1-node network (n_nodes = 1)", {"controller.network.n_nodes": 1}),
            ("      eso_backstepping step (same law, no network)", {"controller": "eso"}),
        ):
            if "controller" in changes:
                var_sc = sc.replace(controller=ps.paper_scenario("eso_backstepping").controller)
            else:
                var_sc = sc.with_updates(changes)
            var = compile_controller(var_sc, model)
            var_p = np.ascontiguousarray(var.params, dtype=np.float64)
            var_diag = np.zeros(max(len(var.diagnostic_names), 1))

            var_state0 = var_sc.controller.build(nominal_plant(var_sc), dt, y0).initial_state

            def run_var(
                v: CompiledController = var,
                vp: Any = var_p,
                vd: Any = var_diag,
                vs: Any = var_state0,
            ) -> None:
                state = np.ascontiguousarray(vs, dtype=np.float64).copy()
                _controller_loop(v.step, vp, state, vd, y0, dt, n_steps)

            run_var()
            variants.append((label, best_of(repeat, run_var)[0] * per))

    sos_paper, sos_wk = weighting_filters(dt)
    windows = metric_windows(sc)
    acc_a = np.random.default_rng(0).standard_normal(n_steps + 1)

    def metrics() -> None:
        acc = np.zeros((windows.shape[0], _core.N_ACC))
        _metrics_loop(acc_a, windows, sos_paper, sos_wk, acc, dt)

    metrics()
    t_metrics, _ = best_of(repeat, metrics)

    short = sc.with_updates({"simulation.duration": 10 * dt})
    t_fixed, _ = best_of(repeat, lambda: ps.run_scenario(short, record=False))
    t_loop, _ = best_of(repeat, lambda: ps.run_scenario(sc, record=False))
    t_loop -= t_fixed
    out.append(("whole loop, record=False (run_scenario minus its fixed cost)", t_loop * per))
    out.append(("  plant RK4 + checks, paper exogenous signals (4 sines)", t_plant * per))
    out.append(("    same with only the road signal (mass/disturbances zero)", t_bare * per))
    out.append((f"  controller step '{ctrl.name}' alone (called as in the loop)", t_ctrl * per))
    out.extend(variants)
    out.append(("  online metrics: 2 SOS filters + 2 windows", t_metrics * per))
    rest = t_loop - t_plant - t_ctrl - t_metrics
    out.append(("  rest: forces/measurement each step, first-class call, misc", rest * per))

    # recording: the loop writes one contiguous row per signal; run_scenario takes views
    n_cols = _core.N_RECORD + len(ctrl.diagnostic_names)
    n_rec = n_steps + 1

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


# ---------------------------------------------------------------------------- JIT

_JIT_SCRIPT = textwrap.dedent(
    """
    import json, time
    t0 = time.perf_counter()
    import pneumatic_suspension as ps
    t_import = time.perf_counter() - t0
    sc = ps.paper_scenario("proposed", simulation__duration=0.1, simulation__dt={dt!r})
    ps.run_scenario(sc)
    t1 = time.perf_counter()
    ps.run_scenario(sc)
    t2 = time.perf_counter()
    sc_p = ps.paper_scenario("passive", simulation__duration=0.1, simulation__dt={dt!r})
    t3 = time.perf_counter()
    ps.run_scenario(sc_p, record=False)
    t4 = time.perf_counter()
    ps.run_scenario(sc_p, record=False)
    t5 = time.perf_counter()
    print(json.dumps({{"first": t1 - t0, "steady": t2 - t1, "import": t_import,
                       "passive_first": t4 - t3, "passive_steady": t5 - t4}}))
    """
)


def jit_times(dt: float) -> dict[str, dict[str, float]]:
    script = _JIT_SCRIPT.format(dt=dt)
    out: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "warm"):
            proc = subprocess.run(
                [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=False
            )
            if proc.returncode != 0:
                raise RuntimeError(f"JIT subprocess ({label}) failed:\n{proc.stderr[-2000:]}")
            out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


def cold_commands() -> dict[str, dict[str, float]]:
    """Wall and CPU (user + sys of the child) seconds of the first ``simulate`` of the
    paper scenario and the first ``reproduce``, each in a fresh process on an empty numba
    cache (``NUMBA_CACHE_DIR`` a new temporary folder), then ``simulate`` again warm."""
    root = Path(__file__).resolve().parents[1]
    paper = root / "examples" / "scenarios" / "paper.toml"
    cli = [sys.executable, "-m", "pneumatic_suspension.cli"]
    runs = {
        "simulate_cold": ("simulate", [*cli, "simulate", str(paper), "--out"]),
        "simulate_warm": ("simulate", [*cli, "simulate", str(paper), "--out"]),
        "reproduce_cold": ("reproduce", [*cli, "reproduce", "--out"]),
    }
    out: dict[str, dict[str, float]] = {}
    caches: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="bench-cold-") as tmp:
        for label, (command, argv) in runs.items():
            if label.endswith("_cold"):
                caches[command] = tempfile.mkdtemp(prefix=f"cache-{command}-", dir=tmp)
            env = dict(os.environ, NUMBA_CACHE_DIR=caches[command])
            folder = Path(tmp) / label
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            proc = subprocess.run(
                [*argv, str(folder)], env=env, capture_output=True, text=True, check=False
            )
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if proc.returncode != 0:
                raise RuntimeError(f"{label} failed:\n{proc.stderr[-2000:]}")
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            out[label] = {"wall": wall, "cpu": cpu, "load": os.getloadavg()[0]}
    return out


# --------------------------------------------------------------------------- main


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def step_costs(sc: ps.Scenario, repeat: int, n_steps: int) -> dict[str, float]:
    """ns per call of each registered controller's step alone (the proposed one first,
    then the others: the baselines, and any controller added since), in the same
    compiled loop as the breakdown, at the equilibrium measurement."""
    model = build_model(sc)
    dt = sc.simulation.dt
    y0 = np.zeros(N_MEASUREMENTS)
    out: dict[str, float] = {}
    others = [n for n in controller_names() if n not in ("proposed", "passive")]
    for name in ("proposed", *others):
        var_sc = sc.replace(controller=controller_from_dict(name))
        ctrl = compile_controller(var_sc, model)
        p = np.ascontiguousarray(ctrl.params, dtype=np.float64)
        diag = np.zeros(max(len(ctrl.diagnostic_names), 1))
        state0 = var_sc.controller.build(nominal_plant(var_sc), dt, y0).initial_state

        def run(
            c: CompiledController = ctrl, cp: Any = p, cd: Any = diag, s0: Any = state0
        ) -> None:
            state = np.ascontiguousarray(s0, dtype=np.float64).copy()
            _controller_loop(c.step, cp, state, cd, y0, dt, n_steps)

        run()
        out[name] = best_of(repeat, run)[0] * 1e9 / n_steps
    return out


def print_step_costs(costs: dict[str, float]) -> None:
    print("\ncontroller step alone (ns per call; budget for a new controller: 2x proposed):")
    for name, value in costs.items():
        ratio = value / costs["proposed"]
        flag = "" if ratio <= 2.0 else "   OVER the 2x budget"
        print(f"  {name:18s} {value:8.1f}   {ratio:.2f}x proposed{flag}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    ap.add_argument("--dt", type=float, default=1e-4, help="RK4 step = sample period (s)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs")
    ap.add_argument("--skip-jit", action="store_true", help="skip the cold/warm JIT runs")
    ap.add_argument(
        "--step-costs", action="store_true",
        help="only the controller step alone, every controller against the proposed one",
    )  # fmt: skip
    args = ap.parse_args(argv)
    duration, dt, repeat = args.duration, args.dt, args.repeat
    n_steps = int(round(duration / dt))
    if args.step_costs:
        print_step_costs(step_costs(scenario("proposed", duration, dt), max(repeat, 5), n_steps))
        return 0
    import control
    import numba
    import scipy

    print(
        f"pneumatic-suspension {ps.__version__} | numba {numba.__version__} | scipy "
        f"{scipy.__version__} | python-control {control.__version__} | Python "
        f"{platform.python_version()} | {cpu_name()} ({os.cpu_count()} CPUs)"
    )
    print(
        f"paper scenario (sine road, mass variation, disturbances), {duration:g} s, "
        f"dt = {dt:g} s ({n_steps} RK4 steps), best of {repeat} (ours: of {max(repeat, 7)})"
    )
    print("times are wall seconds per simulated second (s/s)\n")

    notes: list[str] = []
    summary: dict[str, Any] = {}
    rows: list[tuple[str, str, float, str]] = []
    for ctrl in ("passive", "proposed"):
        sc = scenario(ctrl, duration, dt)
        # ours costs well under a second per run: best of more runs, to see past the
        # noise of a shared machine (the slower tools keep --repeat)
        t_norec = run_ours(sc, False, max(repeat, 7))
        t_rec = run_ours(sc, True, max(repeat, 7))
        if ctrl == "passive":
            rhs = passive_rhs(sc)
            x0 = sc.initial_state.as_array()
            t_ivp, nfev, sol = run_solve_ivp(rhs, x0, duration, repeat)
            pc, pc_h, note = run_python_control(passive_system_x0, sc, repeat)
            # accuracy context: solve_ivp (rtol 1e-6) against our RK4 at its own steps
            ours = ps.run_scenario(sc)
            zs = np.interp(sol.t, ours.signals["t"], ours.signals["z_s"])
            dev = np.max(np.abs(sol.y[0] - zs)) / np.ptp(ours.signals["z_s"])
            notes.append(
                f"passive solve_ivp (rtol 1e-6): {sol.t.size - 1} steps, max |z_s - ours| = "
                f"{dev:.1e} of the z_s range (our RK4 at dt = {dt:g} is ~1e-11 from an "
                "rtol-1e-10 reference)"
            )
        else:
            rhs_p, z0 = proposed_closed_loop(sc)
            t_ivp, nfev, sol = run_solve_ivp(rhs_p, z0, duration, repeat)
            pc, pc_h, note = run_python_control(proposed_system_x0, sc, repeat)
        if note:
            notes.append(note)
        ns_norec = t_norec / n_steps * 1e9
        ns_rec = t_rec / n_steps * 1e9
        ratio = f"{ns_norec / C_LOOP_NS:.2f}x C"
        rows.append((ctrl, "simulator, record=False", t_norec / duration,
                     f"{ns_norec:7.0f} ns/RK4 step = {ratio}"))  # fmt: skip
        rows.append((ctrl, "simulator, record=True", t_rec / duration,
                     f"{ns_rec:7.0f} ns/RK4 step = {ns_rec / C_LOOP_NS:.2f}x C"))  # fmt: skip
        rows.append((ctrl, "solve_ivp RK45 1e-6/1e-9", t_ivp / duration,
                     f"{nfev} rhs calls, {t_ivp / nfev * 1e6:.1f} us/call"))  # fmt: skip
        rows.append((ctrl, "python-control i/o resp.", pc,
                     f"horizon {pc_h:g} s, outputs on a 1 ms grid"))  # fmt: skip
        summary[ctrl] = {
            "simulator": t_norec / duration,
            "solve_ivp": t_ivp / duration,
            "python_control": pc,
        }
        summary[f"{ctrl}_recorded"] = t_rec / duration

    print(f"{'loop':9s} {'method':28s} {'s/sim-s':>10s}   detail")
    for ctrl, method, value, detail in rows:
        print(f"{ctrl:9s} {method:28s} {value:10.5f}   {detail}")
    print(
        f"\nreference: a hand-written C loop of this size does ~1.6 million RK4 steps/s "
        f"on this machine class = {C_LOOP_NS:.0f} ns/step; 'x C' = ours / {C_LOOP_NS:.0f} ns"
    )
    print("notes:")
    print("  - solve_ivp: max_step not limited (the solver picks steps of ms, not dt)")
    print("  - ours integrates the discrete controller (sampled at dt, ZOH); solve_ivp and")
    print("    python-control integrate the continuous closed loop (adapters.scipy_ivp)")
    for note in notes:
        print(f"  - {note}")

    print(
        "\nbreakdown (best of >= 5; each piece timed alone in its own compiled loop over the same"
        "\nnumber of steps; inside the real loop they overlap in the CPU pipeline, so they do not"
        "\nadd up exactly and 'rest' can be negative)"
    )
    for ctrl in ("passive", "proposed"):
        sc = scenario(ctrl, duration, dt)
        print(f"\nbreakdown of our loop, {ctrl} (ns per RK4 step):")
        for name, value in breakdown(sc, max(repeat, 5), n_steps):
            print(f"  {name:68s} {value:8.0f}" if "ms" not in name else
                  f"  {name:68s} {value:8.2f}")  # fmt: skip

    costs = step_costs(scenario("proposed", duration, dt), max(repeat, 5), n_steps)
    print_step_costs(costs)

    if not args.skip_jit:
        jt = jit_times(dt)
        cold = jt["cold"]["first"] - jt["cold"]["steady"]
        warm = jt["warm"]["first"] - jt["warm"]["steady"]
        print("\nJIT (fresh process; import through the first 0.1 s proposed run, minus its")
        print("steady-state time):")
        for label, v in jt.items():
            print(
                f"  {label}: {v['first'] - v['steady']:7.2f} s  (import {v['import']:.2f} s, "
                f"first run {v['first'] - v['import']:.2f} s, steady run {v['steady'] * 1e3:.1f} "
                f"ms; then passive first call {v['passive_first']:.2f} s)"
            )
        summary["jit_cold_s"] = cold
        summary["jit_warm_s"] = warm
        commands = cold_commands()
        print("\ncommand line, fresh process (wall s / CPU s = user + sys of the child; load):")
        for label, v in commands.items():
            print(f"  {label:15s} {v['wall']:7.2f} s wall  {v['cpu']:7.2f} s CPU  "
                  f"(load average {v['load']:.2f})")  # fmt: skip
        for label, v in commands.items():
            summary[f"{label}_s"] = v["wall"]
            summary[f"{label}_cpu_s"] = v["cpu"]
    else:
        summary["jit_cold_s"] = None
        summary["jit_warm_s"] = None
    # the real valve (actuator.model = "valve") against the ideal actuator on the same
    # scenario: examples/scenarios/real_valve.toml (proposed, ISO 8608 class C, noisy
    # sensors), ours with record=False
    valve_file = os.path.join(os.path.dirname(__file__), "..", "examples", "scenarios",
                              "real_valve.toml")  # fmt: skip
    sc_valve = ps.load_scenario(valve_file).with_updates(
        {"simulation.duration": duration, "simulation.dt": dt, "metrics.steady_start": 0.0}
    )
    sc_ideal = sc_valve.with_updates({"actuator.model": "ideal"})
    t_valve = run_ours(sc_valve, False, max(repeat, 7))
    t_ideal = run_ours(sc_ideal, False, max(repeat, 7))
    print(
        f"\nreal valve (examples/scenarios/real_valve.toml, proposed, record=False): "
        f"{t_valve / n_steps * 1e9:.0f} ns/RK4 step; the same scenario on the ideal "
        f"actuator {t_ideal / n_steps * 1e9:.0f} ns/step; ratio {t_valve / t_ideal:.2f}"
    )
    summary["valve"] = {
        "simulator": t_valve / duration,
        "ideal_same_scenario": t_ideal / duration,
        "ratio": t_valve / t_ideal,
    }
    final = {
        "passive": summary["passive"],
        "proposed": summary["proposed"],
        "valve": summary["valve"],
        "jit_cold_s": summary["jit_cold_s"],
        "jit_warm_s": summary["jit_warm_s"],
        "controller_step_ns": costs,
        **{k: v for k, v in summary.items() if k.startswith(("simulate_", "reproduce_"))},
    }
    print(json.dumps(final))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
