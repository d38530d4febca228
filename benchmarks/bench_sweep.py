"""Throughput of sweeps: scenario-seconds simulated per wall second.

The proposed controller on robustness-style scenarios (constant sprung masses 500-600 kg,
ISO 8608 classes A-C, Latin-hypercube speeds 10-30 m/s, 10 s at dt = 1e-4 s), run

(a) by the batch runner (``run_sweep``, threads, all cores; also with 1 thread for the
    scaling),
(b) by a plain serial loop over ``simulate()`` with recording on, as a user would,
(d) by the batch runner on 2 s runs (as many scenario-seconds as (a): the per-run
    overhead, road synthesis included, against the simulation); (a) on all cores and
    (d) alternate for ``--repeat`` rounds, each round measured in the order a, d, d, a
    (a drift of the machine's speed during the round cancels in its ratio, the sum of
    the rates of its two (d) over those of its two (a)), and the medians are reported,
(c) by the batch runner on a Dask ``LocalCluster`` (2 worker processes, 1 thread each;
    the cluster start-up is reported separately and not timed).

Then the peak resident memory (``resource.getrusage``, a fresh process per point) as the
batch grows, for the batch runner (no recording) and for the serial loop keeping its
results. The last line is one JSON object::

    {"batch": X, "batch_short": X, "short_over_long": R, "short_over_long_cpu": R,
     "serial": X, "dask_local": X, "peak_rss_mb": M}

(scenario-s per s, medians over the rounds; ``short_over_long`` = the median of the
rounds' batch_short / batch, ``short_over_long_cpu`` the same per CPU second of this
process, which other processes on the machine hardly change; ``peak_rss_mb`` of the
batch runner at the largest batch).
``--quick`` stops after (a) and (d).

    .venv/bin/python benchmarks/bench_sweep.py [--scenarios 108] [--serial 6] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

DURATION = 10.0  # s
SHORT = 2.0  # s, the short runs of (d)
DT = 1.0e-4  # s


def sweep_dict(n: int, duration: float = DURATION) -> dict[str, Any]:
    """``n`` robustness-style scenarios of the proposed controller: 3 masses x 3 classes
    x n/9 speeds if 9 divides ``n``, else ``n`` speeds at 550 kg on class B."""
    grid: dict[str, list[Any]] = {"plant.sprung_mass": [550.0], "road.road_class": ["B"]}
    samples = n
    if n % 9 == 0:
        grid = {"plant.sprung_mass": [500.0, 550.0, 600.0], "road.road_class": ["A", "B", "C"]}
        samples = n // 9
    return {
        "name": f"bench-{n}",
        "base": "paper:proposed",
        "seed": 2024,
        "chunk_size": 8,
        "grid": grid,
        "random": {"samples": samples, "road.speed": {"uniform": [10.0, 30.0]}},
        "fixed": {
            "disturbances.mass_variation": {"type": "zero"},
            "road": {"type": "iso8608", "road_class": "B", "speed": 20.0},
            "simulation.duration": duration,
            "simulation.dt": DT,
        },
    }


def peak_rss_mb() -> float:
    """Peak resident set size of this process over its life (MB, ``getrusage``)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def current_rss_mb() -> float:
    """Current resident set size (MB; ``/proc/self/statm``, else the lifetime peak)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return peak_rss_mb()
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class RssSampler:
    """The highest current RSS (MB) seen every ``period`` s while in the ``with`` block."""

    def __init__(self, period: float = 0.005) -> None:
        self.period = period
        self.peak = current_rss_mb()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.peak = max(self.peak, current_rss_mb())

    def __enter__(self) -> RssSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, current_rss_mb())


def simulated_seconds(df: Any) -> float:
    return float(df["stop_time_s"].sum())


def run_batch(
    n: int, workers: int | None, scheduler: Any = None, duration: float = DURATION
) -> tuple[float, float]:
    """(scenario-seconds simulated, wall seconds) of ``run_sweep`` on ``n`` scenarios."""
    sim, wall, _ = run_batch_cpu(n, workers, scheduler, duration)
    return sim, wall


def run_batch_cpu(
    n: int, workers: int | None, scheduler: Any = None, duration: float = DURATION
) -> tuple[float, float, float]:
    """(scenario-seconds, wall seconds, CPU seconds of this process) of ``run_sweep``."""
    from pneumatic_suspension.sweeps import load_sweep, run_sweep

    spec = load_sweep(sweep_dict(n, duration))
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        df = run_sweep(spec, Path(tmp) / "out", workers=workers, scheduler=scheduler,
                       progress=False)  # fmt: skip
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return simulated_seconds(df), wall, cpu


def run_serial(n: int, keep: bool = False) -> tuple[float, float, list[Any]]:
    """(scenario-seconds, wall seconds, results) of ``simulate()`` (recording on)."""
    from pneumatic_suspension import simulate
    from pneumatic_suspension.sweeps import expand_sweep, load_sweep

    plan = expand_sweep(load_sweep(sweep_dict(n)))
    dicts = [plan.scenario_dict(i) for i in range(n)]
    kept = []
    total = 0.0
    t0 = time.perf_counter()
    for data in dicts:
        result = simulate(data, on_error="return")
        total += float(result.stop_time)
        if keep:
            kept.append(result)
    return total, time.perf_counter() - t0, kept


def child(mode: str, n: int) -> None:
    """Measure one memory point in this (fresh) process and print it as JSON."""
    if mode == "batch":
        run_batch(1, 1)
    else:
        run_serial(1)
    base = current_rss_mb()
    with RssSampler() as sampler:
        if mode == "batch":
            run_batch(n, None)
        else:
            _, _, kept = run_serial(n, keep=True)
            assert len(kept) == n
    print(json.dumps({"mode": mode, "n": n, "base_mb": base, "peak_mb": sampler.peak,
                      "ru_maxrss_mb": peak_rss_mb()}))  # fmt: skip


def memory_point(mode: str, n: int) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, __file__, "--child", mode, str(n)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=108, help="batch / Dask scenarios")
    parser.add_argument("--serial", type=int, default=6, help="serial simulate() scenarios")
    parser.add_argument("--quick", action="store_true", help="only (a) and (d)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="rounds of (a) and (d), back to back; medians reported")  # fmt: skip
    parser.add_argument("--child", nargs=2, metavar=("MODE", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]))
        return

    cores = len(os.sched_getaffinity(0))
    n = args.scenarios
    print(f"proposed controller, {DURATION:g} s scenarios at dt = {DT:g} s, {cores} cores, "
          f"load average {os.getloadavg()[0]:.2f} (other processes skew the numbers)")  # fmt: skip
    run_batch(2, 2)  # warm-up: numba cache, weighting filters

    sim_1, wall_1 = run_batch(n, 1)
    print(f"(a) batch runner, 1 thread : {n:4d} scenarios {wall_1:7.2f} s "
          f"{sim_1 / wall_1:8.1f} scenario-s/s")  # fmt: skip

    # (a) and (d) alternate, `--repeat` rounds: each round's ratio compares two
    # measurements taken back to back (other processes' load drifts between rounds)
    n_short = n * int(DURATION / SHORT)  # the same scenario-seconds in 2 s runs
    run_batch(2, None, duration=SHORT)  # warm-up of the 2 s runs
    rounds: list[tuple[float, float, float, float, float]] = []
    for r in range(args.repeat):
        # a, d, d, a: a linear drift of the machine's speed over the round cancels
        first = run_batch_cpu(n, None)
        shorts = [run_batch_cpu(n_short, None, duration=SHORT) for _ in range(2)]
        longs = [first, run_batch_cpu(n, None)]
        sim_b, wall_b, cpu_b = (sum(m[i] for m in longs) for i in range(3))
        sim_sh, wall_sh, cpu_sh = (sum(m[i] for m in shorts) for i in range(3))
        # wall: the rates' ratio; CPU: the same from this process's CPU time (what the
        # runs cost, whatever else the machine runs meanwhile)
        ratio_wall = (sim_sh / wall_sh) / (sim_b / wall_b)
        ratio_cpu = (sim_sh / cpu_sh) / (sim_b / cpu_b)
        wall_b, wall_sh = wall_b / 2, wall_sh / 2  # per batch
        rounds.append((wall_b, sim_b / 2 / wall_b, wall_sh, sim_sh / 2 / wall_sh, ratio_cpu))
        print(f"    round {r + 1}: {DURATION:g} s runs {rounds[-1][1]:7.1f}, {SHORT:g} s runs "
              f"{rounds[-1][3]:7.1f} scenario-s/s, ratio {ratio_wall:.3f} "
              f"(CPU time: {ratio_cpu:.3f})")  # fmt: skip
    wall_b = statistics.median(r[0] for r in rounds)
    batch = statistics.median(r[1] for r in rounds)
    wall_sh = statistics.median(r[2] for r in rounds)
    short = statistics.median(r[3] for r in rounds)
    ratio = statistics.median(r[3] / r[1] for r in rounds)
    ratio_cpu = statistics.median(r[4] for r in rounds)
    median = f"median of {len(rounds)}" if len(rounds) > 1 else "1 round"
    print(f"(a) batch runner, {cores} threads: {n:4d} scenarios {wall_b:7.2f} s "
          f"{batch:8.1f} scenario-s/s  (x{wall_1 / wall_b:.2f} vs 1 thread; {median})")  # fmt: skip
    print(f"(d) batch runner, {SHORT:g} s runs: {n_short:4d} scenarios {wall_sh:7.2f} s "
          f"{short:8.1f} scenario-s/s  ({median})")  # fmt: skip
    print(f"    short / long: {ratio:.1%} of the {DURATION:g} s runs' rate (median of the "
          f"rounds' ratios; per CPU second {ratio_cpu:.1%})")  # fmt: skip

    if args.quick:
        print(json.dumps({"batch": round(batch, 1), "batch_short": round(short, 1),
                          "short_over_long": round(ratio, 3),
                          "short_over_long_cpu": round(ratio_cpu, 3)}))  # fmt: skip
        return

    run_serial(1)
    sim_s, wall_s, _ = run_serial(args.serial)
    serial = sim_s / wall_s
    print(f"(b) serial simulate()      : {args.serial:4d} scenarios {wall_s:7.2f} s "
          f"{serial:8.1f} scenario-s/s  (recording every step)")  # fmt: skip

    dask_rate = float("nan")
    try:
        from distributed import LocalCluster
    except ImportError:
        print("(c) dask: not installed")
    else:
        t0 = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          host="127.0.0.1", dashboard_address=None) as cluster:  # fmt: skip
            start = time.perf_counter() - t0
            run_batch(2, None, cluster.scheduler_address)  # warm-up of the workers
            sim_d, wall_d = run_batch(n, None, cluster.scheduler_address)
        dask_rate = sim_d / wall_d
        print(f"(c) dask LocalCluster (2x1): {n:4d} scenarios {wall_d:7.2f} s "
              f"{dask_rate:8.1f} scenario-s/s  (start-up {start:.1f} s, untimed)")  # fmt: skip

    print("\npeak RSS vs batch size (fresh process each, after a warm-up run; MB):")
    print(f"{'runner':<28}{'batch':>6}{'base':>9}{'peak':>9}{'per scenario':>14}"
          f"{'ru_maxrss':>11}")  # fmt: skip
    peak_batch = 0.0
    for mode, sizes in (("batch", (2, 9, 36, 144)), ("serial", (1, 2, 4))):
        for size in sizes:
            p = memory_point(mode, size)
            per = (p["peak_mb"] - p["base_mb"]) / size
            label = (
                "batch runner (no recording)" if mode == "batch" else "simulate() keeping results"
            )
            print(f"{label:<28}{size:>6}{p['base_mb']:>9.1f}{p['peak_mb']:>9.1f}{per:>14.2f}"
                  f"{p['ru_maxrss_mb']:>11.1f}")  # fmt: skip
            if mode == "batch":
                peak_batch = max(peak_batch, p["peak_mb"])
    summary = {
        "batch": round(batch, 1),
        "batch_short": round(short, 1),
        "short_over_long": round(ratio, 3),
        "short_over_long_cpu": round(ratio_cpu, 3),
        "serial": round(serial, 1),
        "dask_local": round(dask_rate, 1),
        "peak_rss_mb": round(peak_batch, 1),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
