"""Two checkouts side by side: is one slower than the other?

    .venv/bin/python benchmarks/bench_compare.py --baseline /path/to/other/checkout
        [--candidate PATH (default: this checkout)] [--rounds 6] [--repeat 10]
        [--record-repeat 5] [--workers 2] [--only single|batch]
        [--candidate-python PY [--candidate-pythonpath SRC]] [--baseline-python PY]

Each side is a checkout with its own ``.venv`` (``python3 -m venv CHECKOUT/.venv &&
CHECKOUT/.venv/bin/pip install -e CHECKOUT``); every measurement runs in a fresh
subprocess of that side's ``.venv/bin/python`` started in its checkout (``PYTHONPATH``
cleared, so each side imports its own package). A side without its own ``.venv`` (a git
worktree sharing another checkout's environment) names an interpreter with
``--candidate-python`` / ``--baseline-python``; its ``PYTHONPATH`` is then set to
``CHECKOUT/src`` (or ``--candidate-pythonpath`` / ``--baseline-pythonpath``), and the
child checks that the package it imported is under that folder. Each side runs with a
warm numba cache: one untimed
process per side first fills it, and every timed process makes one untimed call of each
workload before timing it (the cache load, the first call's dispatch). The two sides
alternate, A B A B ..., for ``--rounds`` rounds, so a drift of the machine's speed (other
load on a shared machine) reaches both. The workloads use only what both versions have
(``paper_scenario``, ``run_scenario``, ``sweeps.run_sweep`` with a sweep as a dict):

* ``single`` - one 10 s run of the paper's section 4.1 scenario with the proposed
  controller at dt = 1e-4 s, ``run_scenario(sc, record=False)`` (online metrics only)
  and ``run_scenario(sc)`` (every signal recorded): the median over ``--repeat`` calls
  of the wall and the CPU seconds of a run (the CPU time of the process: the run is one
  thread, so other load on the machine hardly moves it);
* ``batch`` - ``run_sweep`` on ``--workers`` threads of 56 runs of 10 s like the realistic
  study's (examples/sweeps/robustness_real.toml: its 7 controllers on the ISO 6358 valve
  with noisy sensors, 400 and 700 kg, classes A and D, 10 and 30 m/s): scenario-seconds
  simulated per wall second, and per CPU second of the process (all threads).

Printed: per metric the median over the rounds of each side, its spread (min - max),
and the ratio candidate / baseline (for seconds > 1 is slower, for throughputs < 1 is
slower); the last line is one JSON object with the same figures. Run it with the same
checkout on both sides to see the noise level of the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parents[1]

#: The realistic study's base scenario (examples/sweeps/robustness_real.toml at d78617d),
#: written out here so that both sides run the same workload whatever their files hold.
REAL_BASE: dict[str, Any] = {
    "name": "bench_compare_real",
    "controller": {"name": "proposed"},
    "road": {"type": "iso8608", "road_class": "C", "speed": 20.0},
    "actuator": {
        "model": "valve",
        "voltage_limit": 10.0,
        "static_pressure": 4.0e5,
        "supply_pressure": 8.0e5,
        "dead_band": 0.03,
    },
    "sensors": {
        "z_s": 2.0e-4,
        "z_s_dot": 5.0e-3,
        "z_u": 2.0e-4,
        "z_u_dot": 5.0e-3,
        "p_as": 100.0,
        "z_u_ddot": 0.05,
        "z_s_ddot": 0.05,
        "deflection": 2.0e-4,
        "seed": 3,
        "resolution": {"z_s": 1.0e-4, "z_u": 1.0e-4, "p_as": 250.0, "deflection": 1.0e-4},
    },
    "simulation": {"duration": 10.0, "dt": 1.0e-4},
    "metrics": {"steady_start": 2.0},
}
CONTROLLERS = ["passive", "skyhook", "groundhook", "hybrid", "lqr", "proposed", "saturation_aware"]


BATCH_GRID: dict[str, list[Any]] = {
    "controller": CONTROLLERS,
    "plant.sprung_mass": [400.0, 700.0],
    "road.road_class": ["A", "D"],
    "road.speed": [10.0, 30.0],
}


def batch_sweep(name: str, duration: float, grid: dict[str, list[Any]]) -> dict[str, Any]:
    """A sweep dict of the realistic study's runs over ``grid``, ``duration`` s each (the
    batch: :data:`BATCH_GRID`, 7 controllers x 2 masses x 2 classes x 2 speeds = 56)."""
    base = json.loads(json.dumps(REAL_BASE))
    base["simulation"]["duration"] = duration
    base["metrics"]["steady_start"] = min(2.0, duration / 2.0)
    return {"name": name, "seed": 2027, "chunk_size": 12, "base_scenario": base, "grid": grid}


# The measurement, run by each side's own interpreter (python -c CHILD ARGS_JSON).
CHILD = r"""
import json, statistics, sys, tempfile, time
from pathlib import Path

args = json.loads(sys.argv[1])
import pneumatic_suspension as ps
from pneumatic_suspension.sweeps import run_sweep

out = {"package": str(Path(ps.__file__).resolve().parent)}
sc = ps.paper_scenario("proposed", simulation__duration=10.0, simulation__dt=1.0e-4)

def timed(fn, n):
    walls, cpus = [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)

def sweep(data):
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        df = run_sweep(data, Path(tmp) / "out", workers=args["workers"], progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    simulated = float(df["stop_time_s"].sum())
    return simulated, wall, cpu, int(df["failed"].sum()), len(df)

if "single" in args["workloads"]:
    ps.run_scenario(sc, record=False)  # untimed: the cache load, the first dispatch
    ps.run_scenario(sc)
    out["single_nonrec_s"], out["single_nonrec_cpu_s"] = timed(
        lambda: ps.run_scenario(sc, record=False), args["repeat"])
    out["single_rec_s"], out["single_rec_cpu_s"] = timed(
        lambda: ps.run_scenario(sc), args["record_repeat"])
if "batch" in args["workloads"]:
    sweep(args["warm_sweep"])  # untimed: every controller loaded once
    simulated, wall, cpu, failed, n = sweep(args["sweep"])
    out["batch_rate"] = simulated / wall
    out["batch_rate_cpu"] = simulated / cpu
    out["batch_runs"], out["batch_failed"] = n, failed
print("RESULT " + json.dumps(out))
"""

#: metric -> (label, unit, lower is better)
METRICS = {
    "single_nonrec_s": ("single 10 s run, record=False", "wall s", True),
    "single_nonrec_cpu_s": ("single 10 s run, record=False", "CPU s", True),
    "single_rec_s": ("single 10 s run, recorded", "wall s", True),
    "single_rec_cpu_s": ("single 10 s run, recorded", "CPU s", True),
    "batch_rate": ("batch, 56 runs x 10 s", "scenario-s / wall-s", False),
    "batch_rate_cpu": ("batch, 56 runs x 10 s", "scenario-s / CPU-s", False),
}


@dataclass(frozen=True)
class Side:
    """One side of the comparison: its checkout, the interpreter that runs it and the
    ``PYTHONPATH`` it gets (``None``: cleared, the interpreter's own install)."""

    checkout: Path
    python: Path
    pythonpath: Path | None


def make_side(checkout: Path, python: Path | None, pythonpath: Path | None) -> Side:
    """The side of ``checkout``: its own ``.venv/bin/python`` unless ``python`` is given
    (then ``PYTHONPATH`` = ``pythonpath``, default ``checkout/src``)."""
    checkout = checkout.resolve()
    if python is None:
        if pythonpath is not None:
            raise SystemExit(f"{checkout}: a pythonpath ({pythonpath}) needs a python as well")
        py = checkout / ".venv" / "bin" / "python"
        if not py.is_file():
            raise SystemExit(
                f"{checkout}: no .venv/bin/python (python3 -m venv {checkout}/.venv && "
                f"{checkout}/.venv/bin/pip install -e {checkout}), or name an interpreter "
                "with --candidate-python / --baseline-python"
            )
        return Side(checkout, py, None)
    if not python.is_file():
        raise SystemExit(f"python = {python}: no such file (an interpreter path)")
    src = (pythonpath or checkout / "src").resolve()
    if not (src / "pneumatic_suspension").is_dir():
        raise SystemExit(f"pythonpath = {src}: has no pneumatic_suspension package")
    return Side(checkout, python, src)


def run_child(side: Side, args: dict[str, Any], timeout: float) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONWARNINGS"] = "ignore"
    if side.pythonpath is not None:
        env["PYTHONPATH"] = str(side.pythonpath)
    proc = subprocess.run(
        [str(side.python), "-c", CHILD, json.dumps(args)],
        cwd=side.checkout,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"{side.checkout}: the benchmark process failed:\n{proc.stderr[-3000:]}")
    out = dict(json.loads(lines[-1][len("RESULT ") :]))
    expected = side.pythonpath if side.pythonpath is not None else side.checkout
    if not Path(out["package"]).is_relative_to(expected):
        raise SystemExit(
            f"{side.checkout}: the child imported {out['package']}, not the package under "
            f"{expected} (an editable install of another checkout in {side.python}?)"
        )
    return out


def load_average() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover - no load average on this system
        return float("nan")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", type=Path, required=True, help="checkout B (with .venv)")
    p.add_argument("--candidate", type=Path, default=HERE, help="checkout A (default: this)")
    p.add_argument("--rounds", type=int, default=6, help="A B rounds (default 6)")
    p.add_argument("--repeat", type=int, default=10, help="record=False runs per process")
    p.add_argument("--record-repeat", type=int, default=5, help="recorded runs per process")
    p.add_argument("--workers", type=int, default=2, help="threads of the batch (default 2)")
    p.add_argument("--only", choices=["single", "batch"], help="one workload only")
    p.add_argument("--timeout", type=float, default=1800.0, help="per process (s)")
    for name in ("candidate", "baseline"):
        p.add_argument(
            f"--{name}-python", type=Path,
            help=f"interpreter of the {name} side (default: its checkout's .venv/bin/python)",
        )  # fmt: skip
        p.add_argument(
            f"--{name}-pythonpath", type=Path,
            help=f"PYTHONPATH of the {name} side with --{name}-python (default: CHECKOUT/src)",
        )  # fmt: skip
    args = p.parse_args(argv)
    sides = {
        "candidate": make_side(args.candidate, args.candidate_python, args.candidate_pythonpath),
        "baseline": make_side(args.baseline, args.baseline_python, args.baseline_pythonpath),
    }
    workloads = [args.only] if args.only else ["single", "batch"]
    child_args = {
        "workloads": workloads,
        "repeat": args.repeat,
        "record_repeat": args.record_repeat,
        "workers": args.workers,
        "sweep": batch_sweep("bench-compare", 10.0, BATCH_GRID),
        "warm_sweep": batch_sweep("bench-compare-warm", 0.2, {"controller": CONTROLLERS}),
    }
    for name, side in sides.items():
        shown = f" with PYTHONPATH={side.pythonpath}" if side.pythonpath else ""
        print(f"{name}: {side.checkout} ({side.python}{shown})", file=sys.stderr)
    # warm-up: fill each side's numba cache (a cold compile takes minutes), untimed
    for name, side in sides.items():
        t0 = time.perf_counter()
        info = run_child(side, {**child_args, "repeat": 1, "record_repeat": 1}, 3600.0)
        print(
            f"warm-up {name} ({info['package']}): {time.perf_counter() - t0:.0f} s", file=sys.stderr
        )
    results: dict[str, list[dict[str, Any]]] = {name: [] for name in sides}
    loads = []
    for k in range(args.rounds):
        for name, side in sides.items():  # A B A B ...
            loads.append(load_average())
            r = run_child(side, child_args, args.timeout)
            results[name].append(r)
            shown = ", ".join(f"{m} {r[m]:.4g}" for m in METRICS if m in r)
            print(f"round {k + 1}/{args.rounds} {name}: {shown}", file=sys.stderr)
    summary: dict[str, Any] = {}
    print(f"\n{'metric':<34} {'unit':<20} {'candidate':>22} {'baseline':>22} {'ratio':>7}")
    for metric, (label, unit, lower_better) in METRICS.items():
        if metric not in results["candidate"][0]:
            continue
        cols = {}
        for name in sides:
            values = [r[metric] for r in results[name]]
            cols[name] = (statistics.median(values), min(values), max(values))
        ratio = cols["candidate"][0] / cols["baseline"][0]
        summary[metric] = {
            "candidate": cols["candidate"][0],
            "baseline": cols["baseline"][0],
            "ratio": ratio,
            "candidate_range": list(cols["candidate"][1:]),
            "baseline_range": list(cols["baseline"][1:]),
            "lower_is_better": lower_better,
        }
        text = [f"{c[0]:.4g} ({c[1]:.3g}-{c[2]:.3g})" for c in cols.values()]
        print(f"{label:<34} {unit:<20} {text[0]:>22} {text[1]:>22} {ratio:>7.3f}")
    print(
        "(median over the rounds, min-max in brackets; ratio = candidate / baseline; "
        "seconds: > 1 is slower, rates: < 1 is slower)"
    )
    summary["rounds"] = args.rounds
    summary["load_average"] = [min(loads), max(loads)] if loads else []
    for name, side in sides.items():
        summary[f"{name}_path"] = str(side.checkout)
        summary[f"{name}_package"] = results[name][0]["package"]
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
