"""What a whole car costs: a 10 s full-car run against a 10 s quarter-car run.

    .venv/bin/python benchmarks/bench_full_car.py [--repeat 5] [--duration 10]
        [--controllers saturation_aware,passive,skyhook,modal_skyhook,full_lqr]

Both cars as the realistic studies run them, at dt = 1e-4 s with the controller sampled
every step: the full car (the passenger-car preset) with an ISO 6358 valve at each of its
four corners and the whole-car study's noisy sensors
(``pneumatic_suspension/data/robustness_real_full_car.toml``'s base scenario), the
quarter car on the same valve with the quarter-car study's sensors (``robustness_real
.toml``'s); both on an ISO 8608 class C road at 20 m/s, recording no signals (the online
metrics only, as a sweep's runs). For each controller the two runs alternate,
quarter / full, ``--repeat`` times in this one process, after one untimed call of each
(the numba cache loaded, the road synthesised), so a drift of a shared machine's speed
reaches both; each run is timed by its wall seconds (``time.perf_counter``) and by the
CPU seconds of the thread (``time.thread_time``: the run is one thread, so other load on
the machine hardly moves it). A run includes what a sweep's run includes: building the
scenario's model and the controller's design (full_lqr's Riccati equations and Kalman
filter), the loop and its metrics.

Printed: per controller the median over the repeats of each car's wall and CPU seconds
and the ratio full / quarter (the target for ``saturation_aware``: at most 5), the
machine's load average, and a last line with one JSON object of the same figures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import pneumatic_suspension as ps
from pneumatic_suspension.commands.sweep import robustness_sweep_path
from pneumatic_suspension.sweeps import load_sweep

TARGET = 5.0  # the issue's: a full-car run costs at most 5 quarter-car runs
#: The quarter-car twin of each whole-vehicle controller (the one it is compared with).
QUARTER_OF = {"modal_skyhook": "skyhook", "full_lqr": "lqr"}


def scenarios(duration: float) -> tuple[ps.Scenario, ps.Scenario]:
    """(quarter car, full car): the realistic studies' base scenarios on class C at
    20 m/s, ``duration`` s, no signals recorded."""
    common = {
        "road": {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 11},
        "simulation.duration": duration,
        "simulation.record_every": 0,
        # the controller at every step on both cars (the quarter-car study samples at
        # 1 kHz with a one-sample delay; the whole-car study at every step)
        "simulation.sample_period": None,
        "simulation.command_delay": 0,
    }
    out = []
    for vehicle in ("quarter_car", "full_car"):
        base = load_sweep(robustness_sweep_path(True, vehicle)).base_dict()
        out.append(ps.load_scenario(base).with_updates(common))
    return out[0], out[1]


def timed(sc: ps.Scenario, controller: str) -> tuple[float, float, str]:
    """(wall s, thread CPU s, how it ended) of one run: ``ok``, or the stop reason and
    time of a run that stopped early (then its time is not a whole run's)."""
    w0, c0 = time.perf_counter(), time.thread_time()
    run = ps.simulate(sc, controller=controller, on_error="return")
    wall, cpu = time.perf_counter() - w0, time.thread_time() - c0
    status = "ok" if run.status == "ok" else f"{run.status} at {run.stop_time:.3g} s"
    return wall, cpu, status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per car and controller")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    ap.add_argument(
        "--controllers", default="saturation_aware",
        help="comma-separated (default saturation_aware; the whole-vehicle ones are "
        "compared with their quarter-car twins: modal_skyhook with skyhook, full_lqr with "
        "lqr)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    quarter, full = scenarios(args.duration)
    out: dict[str, Any] = {
        "duration_s": args.duration,
        "dt_s": full.simulation.dt,
        "repeat": args.repeat,
        "target_ratio": TARGET,
    }
    rows = []
    for name in args.controllers.split(","):
        q_name = QUARTER_OF.get(name, name)
        timed(quarter, q_name)  # untimed: cache load, road synthesis, first dispatch
        timed(full, name)
        q_runs, f_runs = [], []
        for _ in range(args.repeat):
            q_runs.append(timed(quarter, q_name))
            f_runs.append(timed(full, name))
        entry: dict[str, Any] = {
            "quarter_controller": q_name,
            "quarter_wall_s": statistics.median(r[0] for r in q_runs),
            "quarter_cpu_s": statistics.median(r[1] for r in q_runs),
            "full_wall_s": statistics.median(r[0] for r in f_runs),
            "full_cpu_s": statistics.median(r[1] for r in f_runs),
            "quarter_status": q_runs[-1][2],
            "full_status": f_runs[-1][2],
        }
        entry["ratio_wall"] = entry["full_wall_s"] / entry["quarter_wall_s"]
        entry["ratio_cpu"] = entry["full_cpu_s"] / entry["quarter_cpu_s"]
        out[name] = entry
        rows.append((name, entry))
    out["load_average"] = os.getloadavg()[0]
    print(
        f"{args.duration:g} s runs at dt = {full.simulation.dt:g} s, ISO 8608 class C at "
        f"20 m/s, real valves, noisy sensors; median of {args.repeat} "
        f"(load average {out['load_average']:.2f})"
    )
    print(f"{'full car controller':<20}{'quarter car':<18}{'quarter wall':>13}{'CPU':>8}"
          f"{'full wall':>11}{'CPU':>8}{'ratio wall':>12}{'CPU':>7}")  # fmt: skip
    for name, e in rows:
        print(
            f"{name:<20}{e['quarter_controller']:<18}{e['quarter_wall_s']:>12.3f}s"
            f"{e['quarter_cpu_s']:>7.3f}s{e['full_wall_s']:>10.3f}s{e['full_cpu_s']:>7.3f}s"
            f"{e['ratio_wall']:>11.2f}x{e['ratio_cpu']:>6.2f}x"
        )
        for car in ("quarter", "full"):
            if e[f"{car}_status"] != "ok":
                print(f"  warning: the {car} car's run stopped early ({e[f'{car}_status']}): "
                      "not a whole run's cost")  # fmt: skip
    if "saturation_aware" in out:
        r = out["saturation_aware"]["ratio_cpu"]
        verdict = "met" if r <= TARGET else "NOT met"
        print(f"target: saturation_aware full / quarter <= {TARGET:g}x (CPU): {r:.2f}x, {verdict}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
