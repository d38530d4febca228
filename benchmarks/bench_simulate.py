"""Wall time per simulated second: this simulator vs scipy solve_ivp vs python-control.

    .venv/bin/python benchmarks/bench_simulate.py [--duration 10] [--dt 1e-4] [--repeat 3]
    .venv/bin/python benchmarks/bench_simulate.py --quick     # no reproduce, fewer repeats
    .venv/bin/python benchmarks/bench_simulate.py --step-costs    # the controller steps only

Runs, side by side, on the paper's section 4.1 scenario (sine road, mass variation,
disturbances; the quarter car):

* passive: ``run_scenario(sc, record=False)`` (online metrics only) and with recording;
  ``solve_ivp`` (RK45, rtol 1e-6, atol 1e-9, ``max_step`` not limited) on
  ``adapters.scipy_ivp.passive_rhs``; python-control ``input_output_response`` on
  ``adapters.python_control.passive_system`` (same tolerances, output grid 1 ms);
* proposed: ours (the discrete controller sampled at dt, ZOH); ``solve_ivp`` and
  python-control on the continuous closed loop of ``adapters.scipy_ivp``;
* a breakdown of our loop (the plant's ``vehicles.compiled.advance`` alone, the
  controller step alone as the loop calls it, the online metrics' ``_core.sos_step`` and
  ``_core._accumulate``, the recording and its Python post-processing;
  ``simulate_parts.py``);
* every registered controller's step alone against the proposed one's, ns per call: the
  per-corner ones (skyhook, groundhook, hybrid, lqr, the backstepping laws,
  saturation_aware and any added since) on the quarter car, the whole-vehicle ones
  (modal_skyhook, full_lqr) on the full car of ``examples/scenarios/full_car_iso_c.toml``
  (one call commands its four corners, so their budget is 4 x 2x the proposed's); a
  new per-corner controller's budget is 2x the proposed's (``--step-costs`` prints only
  this); mpc, in plain Python, is timed by ``benchmarks/bench_mpc.py``;
* the real valve (``actuator.model = "valve"``) against the ideal actuator on
  ``examples/scenarios/real_valve.toml`` (the ``"valve"`` entry of the JSON line: s/s of
  both and their ratio);
* the half and the full car (``examples/scenarios/full_car_iso_c.toml``: the passenger
  car, a real valve at each corner, noisy sensors, ISO 8608 class C; the half car is its
  side view, ``vehicle.model = "half_car"``), passive and saturation_aware, record=False
  (the ``"half_car"`` and ``"full_car"`` entries: s/s and the ratio to the quarter car on
  the same valve and road);
* JIT time: first call in a fresh process with an empty numba cache ("cold") and again
  with that cache filled ("warm"): import of the package through the first completed
  0.1 s simulation, minus the steady-state time of that same run;
* the command line's first ``simulate examples/scenarios/paper.toml`` and first
  ``reproduce`` (not with ``--quick``), each in a fresh process on an empty cache (then
  ``simulate`` warm): wall and CPU seconds (user + sys of the child; less sensitive to
  other load) and the load average (``scripts/compile_profile.py`` lists the compile per
  function).

Every in-process figure is the best of N wall times of one thread; on a shared machine
compare them with ``benchmarks/bench_compare.py`` (CPU seconds, both sides alternated).
The last line is one JSON object with the per-simulated-second times (s/s) and the
cold times (``simulate_cold_s``, ``simulate_cold_cpu_s``, ``reproduce_cold_s``, ...).
"""

from __future__ import annotations

import argparse
import json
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

import pneumatic_suspension as ps
import simulate_parts
from pneumatic_suspension.adapters.scipy_ivp import passive_rhs, proposed_closed_loop
from simulate_parts import best_of, breakdown, step_costs

C_LOOP_NS = 625.0  # "a hand-written C loop of this size: ~1.6 million RK4 steps/s"
PC_MAX_SECONDS = 60.0  # python-control runs projected longer than this use a short horizon
PC_SHORT_HORIZON = 0.5  # s
SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"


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
    """The JIT script's wall times in a fresh process, cold then warm, and ``cpu``: the
    CPU seconds (user + sys) of that whole process and its children (a cold run's
    compile helper)."""
    script = _JIT_SCRIPT.format(dt=dt)
    out: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "warm"):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            proc = subprocess.run(
                [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=False
            )
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if proc.returncode != 0:
                raise RuntimeError(f"JIT subprocess ({label}) failed:\n{proc.stderr[-2000:]}")
            out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
            out[label]["cpu"] = (after.ru_utime - before.ru_utime) + (
                after.ru_stime - before.ru_stime
            )
    return out


def cold_commands(reproduce: bool = True) -> dict[str, dict[str, float]]:
    """Wall and CPU (user + sys of the child) seconds of the first ``simulate`` of the
    paper scenario and the first ``reproduce`` (if ``reproduce``), each in a fresh process
    on an empty numba cache (``NUMBA_CACHE_DIR`` a new temporary folder), then
    ``simulate`` again warm."""
    root = Path(__file__).resolve().parents[1]
    paper = root / "examples" / "scenarios" / "paper.toml"
    cli = [sys.executable, "-m", "pneumatic_suspension.cli"]
    runs = {
        "simulate_cold": ("simulate", [*cli, "simulate", str(paper), "--out"]),
        "simulate_warm": ("simulate", [*cli, "simulate", str(paper), "--out"]),
        "reproduce_cold": ("reproduce", [*cli, "reproduce", "--out"]),
    }
    if not reproduce:
        del runs["reproduce_cold"]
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


# ------------------------------------------------------------------- vehicles


def valve_lines(duration: float, dt: float, repeat: int) -> dict[str, Any]:
    """The real valve against the ideal actuator on the same scenario, and the half and
    the full car on real valves (passive and saturation_aware), record=False: s/s."""
    over = {"simulation.duration": duration, "simulation.dt": dt, "metrics.steady_start": 0.0}
    # examples/scenarios/real_valve.toml: proposed, ISO 8608 class C, noisy sensors
    sc_valve = ps.load_scenario(SCENARIOS / "real_valve.toml").with_updates(over)
    limit = sc_valve.actuator.voltage_limit  # the ideal actuator has no valve fields
    sc_ideal = sc_valve.replace(actuator=ps.load_scenario(
        {"actuator": {"model": "ideal", "voltage_limit": limit}}).actuator)  # fmt: skip
    out: dict[str, Any] = {
        "valve": {
            "simulator": run_ours(sc_valve, False, repeat) / duration,
            "ideal_same_scenario": run_ours(sc_ideal, False, repeat) / duration,
        }
    }
    out["valve"]["ratio"] = out["valve"]["simulator"] / out["valve"]["ideal_same_scenario"]
    full = ps.load_scenario(SCENARIOS / "full_car_iso_c.toml").with_updates(over)
    data = full.model_dump()
    data["vehicle"] = {"model": "half_car", "preset": full.vehicle.preset}
    half = ps.load_scenario(data)
    quarter = {k: v for k, v in data.items() if k != "vehicle"}  # the same valve and road
    cars = {"quarter_car": ps.load_scenario(quarter), "half_car": half, "full_car": full}
    for label, car in cars.items():
        row: dict[str, float] = {}
        for ctrl in ("passive", "saturation_aware"):
            row[ctrl] = run_ours(car.with_updates({"controller": {"name": ctrl}}), False,
                                 repeat) / duration  # fmt: skip
        out[label] = row
    for label in ("half_car", "full_car"):
        for ctrl in ("passive", "saturation_aware"):
            out[label][f"{ctrl}_vs_quarter"] = out[label][ctrl] / out["quarter_car"][ctrl]
    return out


def print_valve_lines(lines: dict[str, Any], dt: float) -> None:
    v = lines["valve"]
    print(
        f"\nreal valve (examples/scenarios/real_valve.toml, proposed, record=False): "
        f"{v['simulator'] * dt * 1e9:.0f} ns/RK4 step; the same scenario on the ideal "
        f"actuator {v['ideal_same_scenario'] * dt * 1e9:.0f} ns/step; ratio {v['ratio']:.2f}"
    )
    print(
        "\nvehicles on real valves (examples/scenarios/full_car_iso_c.toml: passenger car,"
        "\nISO 8608 C at 20 m/s, noisy sensors; the half car its side view, the quarter car"
        "\nthe same valve, road and sensors on the paper's corner), record=False, s/sim-s:"
    )
    print(f"  {'vehicle':12s} {'passive':>10s} {'saturation_aware':>17s}   vs quarter car")
    for label in ("quarter_car", "half_car", "full_car"):
        row = lines[label]
        rel = ""
        if label != "quarter_car":
            rel = (f"{row['passive_vs_quarter']:.2f}x / "
                   f"{row['saturation_aware_vs_quarter']:.2f}x")  # fmt: skip
        print(f"  {label:12s} {row['passive']:10.5f} {row['saturation_aware']:17.5f}   {rel}")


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


def all_step_costs(
    duration: float, dt: float, repeat: int
) -> tuple[dict[str, float], dict[str, str]]:
    """Every registered controller's step (``simulate_parts.step_costs``): per-corner ones
    on the paper's quarter car, whole-vehicle ones on the full car."""
    full = ps.load_scenario(SCENARIOS / "full_car_iso_c.toml").with_updates(
        {"simulation.duration": duration, "simulation.dt": dt}
    )
    n_steps = int(round(duration / dt))
    return step_costs(scenario("proposed", duration, dt), full, repeat, n_steps)


def print_step_costs(costs: dict[str, float], notes: dict[str, str]) -> None:
    print("\ncontroller step alone (ns per call; budget for a new controller: 2x proposed,")
    print("a whole-vehicle one: 2x proposed per corner it commands):")
    for name, value in costs.items():
        ratio = value / costs["proposed"]
        corners = 4 if name in notes and notes[name].startswith("whole vehicle, 4") else 1
        flag = "" if ratio <= 2.0 * corners else "   OVER the 2x budget"
        note = f"   ({notes[name]})" if name in notes else ""
        print(f"  {name:18s} {value:8.1f}   {ratio:.2f}x proposed{flag}{note}")
    for name, note in notes.items():
        if name not in costs:
            print(f"  {name:18s} {'-':>8s}   {note}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    ap.add_argument("--dt", type=float, default=1e-4, help="RK4 step = sample period (s)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs")
    ap.add_argument(
        "--clock", choices=sorted(simulate_parts.CLOCKS), default="cpu",
        help="in-process timings: this thread's CPU time (default) or wall time",
    )  # fmt: skip
    ap.add_argument("--skip-jit", action="store_true", help="skip the cold/warm JIT runs")
    ap.add_argument(
        "--quick", action="store_true",
        help="best of --repeat everywhere (not >= 5 / 7) and no cold reproduce (minutes)",
    )  # fmt: skip
    ap.add_argument(
        "--step-costs", action="store_true",
        help="only the controller step alone, every controller against the proposed one",
    )  # fmt: skip
    args = ap.parse_args(argv)
    duration, dt, repeat = args.duration, args.dt, args.repeat
    if duration <= 0.0 or dt <= 0.0 or duration < 10 * dt:
        ap.error(f"--duration {duration:g} and --dt {dt:g}: both > 0 and duration >= 10 dt")
    if repeat < 1:
        ap.error(f"--repeat {repeat}: at least 1")
    n_steps = int(round(duration / dt))
    simulate_parts.clock[0] = simulate_parts.CLOCKS[args.clock]
    many = repeat if args.quick else max(repeat, 5)  # the breakdown, the steps
    most = repeat if args.quick else max(repeat, 7)  # ours: well under a second per run
    if args.step_costs:
        print_step_costs(*all_step_costs(duration, dt, many))
        return 0
    import control
    import numba
    import scipy

    print(
        f"pneumatic-suspension {ps.__version__} | numba {numba.__version__} | scipy "
        f"{scipy.__version__} | python-control {control.__version__} | Python "
        f"{platform.python_version()} | {cpu_name()} ({os.cpu_count()} CPUs) | load "
        f"average {os.getloadavg()[0]:.2f}"
    )
    print(
        f"paper scenario (sine road, mass variation, disturbances), {duration:g} s, "
        f"dt = {dt:g} s ({n_steps} RK4 steps), best of {repeat} (ours: of {most})"
    )
    print(
        f"times are {'CPU' if args.clock == 'cpu' else 'wall'} seconds of this thread per "
        "simulated second (s/s); JIT and command line: wall and CPU\n"
    )

    notes: list[str] = []
    summary: dict[str, Any] = {}
    rows: list[tuple[str, str, float, str]] = []
    for ctrl in ("passive", "proposed"):
        sc = scenario(ctrl, duration, dt)
        # ours costs well under a second per run: best of more runs, to see past the
        # noise of a shared machine (the slower tools keep --repeat)
        t_norec = run_ours(sc, False, most)
        t_rec = run_ours(sc, True, most)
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
        rows.append((ctrl, "simulator, record=False", t_norec / duration,
                     f"{ns_norec:7.0f} ns/RK4 step = {ns_norec / C_LOOP_NS:.2f}x C"))  # fmt: skip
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
        f"\nbreakdown (best of {many}; each piece timed alone in its own compiled loop over the"
        "\nsame number of steps; inside the real loop they overlap in the CPU pipeline, so they"
        "\ndo not add up exactly and 'rest' can be negative)"
    )
    for ctrl in ("passive", "proposed"):
        sc = scenario(ctrl, duration, dt)
        print(f"\nbreakdown of our loop, {ctrl} (ns per RK4 step):")
        for name, value in breakdown(sc, many, n_steps):
            print(f"  {name:68s} {value:8.0f}" if "ms" not in name else
                  f"  {name:68s} {value:8.2f}")  # fmt: skip

    costs, cost_notes = all_step_costs(duration, dt, many)
    print_step_costs(costs, cost_notes)

    lines = valve_lines(duration, dt, most)
    print_valve_lines(lines, dt)
    summary["jit_cold_s"] = None
    summary["jit_warm_s"] = None
    if not args.skip_jit:
        jt = jit_times(dt)
        print("\nJIT (fresh process; import through the first 0.1 s proposed run, minus its")
        print("steady-state time; wall s, and the CPU s of the whole process and its helper):")
        for label, v in jt.items():
            print(
                f"  {label}: {v['first'] - v['steady']:7.2f} s  (import {v['import']:.2f} s, "
                f"first run {v['first'] - v['import']:.2f} s, steady run {v['steady'] * 1e3:.1f} "
                f"ms; then passive first call {v['passive_first']:.2f} s; {v['cpu']:.2f} s CPU)"
            )
        summary["jit_cold_s"] = jt["cold"]["first"] - jt["cold"]["steady"]
        summary["jit_warm_s"] = jt["warm"]["first"] - jt["warm"]["steady"]
        summary["jit_cold_process_cpu_s"] = jt["cold"]["cpu"]
        summary["jit_warm_process_cpu_s"] = jt["warm"]["cpu"]
        commands = cold_commands(reproduce=not args.quick)
        print("\ncommand line, fresh process (wall s / CPU s = user + sys of the child; load):")
        for label, v in commands.items():
            print(f"  {label:15s} {v['wall']:7.2f} s wall  {v['cpu']:7.2f} s CPU  "
                  f"(load average {v['load']:.2f})")  # fmt: skip
        for label, v in commands.items():
            summary[f"{label}_s"] = v["wall"]
            summary[f"{label}_cpu_s"] = v["cpu"]
    final = {
        "passive": summary["passive"],
        "proposed": summary["proposed"],
        "passive_recorded": summary["passive_recorded"],
        "proposed_recorded": summary["proposed_recorded"],
        **lines,
        "jit_cold_s": summary["jit_cold_s"],
        "jit_warm_s": summary["jit_warm_s"],
        **{k: v for k, v in summary.items() if k.startswith("jit_") and k.endswith("_cpu_s")},
        "controller_step_ns": costs,
        **{k: v for k, v in summary.items() if k.startswith(("simulate_", "reproduce_"))},
        "load_average": os.getloadavg()[0],
    }
    print(json.dumps(final))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
