"""``mpc``'s solve time per sample against the 1 ms of a 1 kHz ECU.

    .venv/bin/python benchmarks/bench_mpc.py [--duration 5] [--road-class C] [--speed 20]

The realistic study's car (examples/sweeps/robustness_real.toml: the ISO 6358 valve with
its 3% overlap, noisy and quantised sensors) on an ISO 8608 road, the controller at
1 kHz with a one-sample computation delay, the look-ahead sensor with 2 mm of noise.
``mpc`` runs twice in closed loop, with and without preview; at every sample the
benchmark times:

* ``step``: the whole controller call (the state estimate, reading the road ahead,
  the QP's update and solve, the hard limits): the wall time (``time.perf_counter``)
  and the CPU time of the thread (``time.thread_time``, which other load on a shared
  machine hardly moves);
* ``osqp``: OSQP's own solve time (``info.solve_time``, wall) and its iterations.

Beside it, what a user would write without this controller's structure: **the same QP
solved cold at each sample** (``osqp.OSQP().setup(...)`` then ``solve()`` with OSQP's
defaults: a fresh factorisation, adaptive rho, no warm start), replayed on the QPs the
warm run solved (every ``--cold-every``-th sample). This isolates what the
factorisation once and the warm start buy with the same solver and the same problem;
a modelling layer such as cvxpy would add its canonicalisation (milliseconds per solve)
on top of this, so cold OSQP is the lower bound of the alternatives. Its first move is
compared with the warm solve's (``max |dv|``, V).

Printed: a table (median, 99th percentile, max in microseconds, the share of samples
over the 1 ms budget; the first sample apart, which loads the road's compiled code), the
machine's load average (on a shared machine the wall-clock tail is other processes'
preemption: the CPU figures are the controller's own), and a last line with one JSON
object of the same figures.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any, Literal

import numpy as np

import pneumatic_suspension as ps
from pneumatic_suspension.controllers.mpc import MpcConfig, MpcController

BUDGET = 1.0e-3  # s: the sample period of a 1 kHz ECU
RUNS: list[dict[str, Any]] = []  # what the timed controllers recorded, one per run


class TimedMpcConfig(MpcConfig):
    """``mpc`` with each step timed (the benchmark's; registered as ``mpc_timed``)."""

    name: Literal["mpc_timed"] = "mpc_timed"  # type: ignore[assignment, unused-ignore]

    def controller(self, plant: Any, sample_period: float, y0: Any) -> Any:
        ctrl = super().controller(plant, sample_period, y0)
        inner: MpcController = getattr(ctrl, "inner", ctrl)
        inner.record_times = True
        rec: dict[str, Any] = {"wall": [], "cpu": [], "iter": [], "qp": [], "v": [], "mpc": inner}
        RUNS.append(rec)
        step = inner.step

        def timed(t: float, y: Any, preview: Any = None) -> Any:
            w0, c0 = time.perf_counter(), time.thread_time()
            out = step(t, y, preview)
            rec["cpu"].append(time.thread_time() - c0)
            rec["wall"].append(time.perf_counter() - w0)
            rec["iter"].append(out[1][1])
            rec["v"].append(out[1][0])
            rec["qp"].append(inner.last_qp)
            return out

        setattr(inner, "step", timed)  # noqa: B010 (the instance's step, timed)
        return ctrl


ps.register_controller(TimedMpcConfig)


def scenario(road_class: str, speed: float, duration: float) -> ps.Scenario:
    """The realistic study's car at 1 kHz with the ECU's delay."""
    return ps.load_scenario({
        "road": {"type": "iso8608", "road_class": road_class, "speed": speed, "seed": 11},
        "actuator": {"model": "valve", "voltage_limit": 10.0, "static_pressure": 4.0e5,
                     "supply_pressure": 8.0e5, "dead_band": 0.03},
        "sensors": {"z_s": 2e-4, "z_s_dot": 5e-3, "z_u": 2e-4, "z_u_dot": 5e-3,
                    "p_as": 100.0, "z_u_ddot": 0.05, "z_s_ddot": 0.05, "deflection": 2e-4,
                    "seed": 3, "preview_noise": 0.002,
                    "resolution": {"z_s": 1e-4, "z_u": 1e-4, "p_as": 250.0,
                                   "deflection": 1e-4}},
        "simulation": {"duration": duration, "sample_period": 1e-3, "command_delay": 1,
                       "record_every": 0},
    })  # fmt: skip


def figures(seconds: Any) -> dict[str, float]:
    """Median, 99th percentile and max (us) and the share over the budget."""
    s = np.asarray(seconds, dtype=np.float64)
    return {
        "median_us": float(np.median(s) * 1e6),
        "p99_us": float(np.percentile(s, 99) * 1e6),
        "max_us": float(np.max(s) * 1e6),
        "over_budget": float(np.mean(s > BUDGET)),
    }


def cold(rec: dict[str, Any], every: int) -> tuple[dict[str, float], dict[str, float], float]:
    """The recorded QPs solved cold (setup and solve each, OSQP's defaults): wall and CPU
    figures per sample, and the largest first-move difference to the warm run (V)."""
    import osqp
    import scipy.sparse as sp

    qp = rec["mpc"].design.qp
    p = sp.triu(sp.csc_matrix(qp.p), format="csc")
    a = sp.csc_matrix(qp.a)
    wall, cpu, dv = [], [], 0.0
    for n in range(0, len(rec["qp"]), every):
        q, lo, hi = rec["qp"][n]
        w0, c0 = time.perf_counter(), time.thread_time()
        solver = osqp.OSQP()
        solver.setup(p, q, a, lo, hi, verbose=False)
        res = solver.solve(raise_error=False)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
        mpc = rec["mpc"].design
        v = min(max(float(res.x[0]), -mpc.v_max), mpc.v_max)
        dv = max(dv, abs(v - float(rec["v"][n])))
    return figures(wall), figures(cpu), dv


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="run length (s)")
    ap.add_argument("--road-class", default="C", help="ISO 8608 class A-H")
    ap.add_argument("--speed", type=float, default=20.0, help="m/s")
    ap.add_argument("--cold-every", type=int, default=5, help="replay every n-th QP cold")
    args = ap.parse_args(argv)
    sc = scenario(args.road_class, args.speed, args.duration)
    steady = sc.metrics.steady_start
    if args.duration <= steady:  # the ride metric is of the steady window
        ap.error(
            f"--duration {args.duration:g}: must be > {steady:g} s (the ride metric is of "
            f"the steady window, from metrics.steady_start = {steady:g} s)"
        )
    ps.simulate(sc.with_updates({"simulation.duration": 0.05}), controller="passive")  # compile
    out: dict[str, Any] = {
        "scenario": f"real valve, ISO 8608 class {args.road_class}, {args.speed:g} m/s, "
        f"{args.duration:g} s at 1 kHz, command_delay 1",
        "budget_us": BUDGET * 1e6,
        "load_average": os.getloadavg()[0],
    }
    rows: list[tuple[str, dict[str, float]]] = []
    for label, preview in (("preview", True), ("no preview", False)):
        RUNS.clear()
        run = ps.simulate(sc, controller={"name": "mpc_timed", "preview": preview})
        rec = RUNS[0]
        osqp_times = rec["mpc"].solve_times
        entry: dict[str, Any] = {  # the first sample apart: it loads the road's code
            "step_wall": figures(rec["wall"][1:]),
            "step_cpu": figures(rec["cpu"][1:]),
            "osqp_solve": figures(osqp_times[1:]),
            "first_sample_wall_us": float(rec["wall"][0] * 1e6),
            "iterations_median": float(np.median(rec["iter"])),
            "iterations_p99": float(np.percentile(rec["iter"], 99)),
            "rms_acc_weighted": float(run.online_metrics["steady"]["rms_acc_weighted"]),
        }
        out[label] = entry
        rows += [
            (f"mpc, {label}: step (wall)", entry["step_wall"]),
            (f"mpc, {label}: step (CPU)", entry["step_cpu"]),
            (f"mpc, {label}: OSQP solve", entry["osqp_solve"]),
        ]
        if preview:
            c_wall, c_cpu, dv = cold(rec, max(1, args.cold_every))
            out["cold_osqp"] = {"wall": c_wall, "cpu": c_cpu, "max_first_move_difference_V": dv}
            rows += [("same QP cold each sample (wall)", c_wall),
                     ("same QP cold each sample (CPU)", c_cpu)]  # fmt: skip
    print(out["scenario"], f"(load average {out['load_average']:.2f})")
    print(f"{'per sample':<36} {'median':>9} {'p99':>9} {'max':>9} {'> 1 ms':>7}   (us)")
    for name, f in rows:
        print(f"{name:<36} {f['median_us']:9.1f} {f['p99_us']:9.1f} {f['max_us']:9.1f} "
              f"{100 * f['over_budget']:6.2f}%")  # fmt: skip
    for label in ("preview", "no preview"):
        e = out[label]
        first = e["first_sample_wall_us"]
        print(f"OSQP iterations ({label}): median {e['iterations_median']:.0f}, "
              f"p99 {e['iterations_p99']:.0f}; the first sample {first:.0f} us")  # fmt: skip
    dv = out["cold_osqp"]["max_first_move_difference_V"]
    print(f"cold vs warm first move: max |dv| = {dv:.3g} V")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
