"""Two checkouts side by side: is one slower than the other?

    .venv/bin/python benchmarks/bench_compare.py --baseline /path/to/other/checkout
        [--candidate PATH (default: this checkout)] [--rounds 6] [--repeat 10]
        [--batch-repeat 2] [--workers 2] [--only single|batch]
        [--candidate-python PY [--candidate-pythonpath SRC]] [--baseline-python PY]

Each side is a checkout with its own ``.venv`` (``python3 -m venv CHECKOUT/.venv &&
CHECKOUT/.venv/bin/pip install -e CHECKOUT``); every measurement runs in a fresh
subprocess of that side's ``.venv/bin/python`` started in its checkout (``PYTHONPATH``
cleared, so each side imports its own package). A side without its own ``.venv`` (a git
worktree sharing another checkout's environment) names an interpreter with
``--candidate-python`` / ``--baseline-python``; its ``PYTHONPATH`` is then set to
``CHECKOUT/src`` (or ``--candidate-pythonpath`` / ``--baseline-pythonpath``), and the
child checks that the package it imported is under that folder. Each side runs with a
warm numba cache: one untimed process per side first fills it.

Each round starts one process per side. Both stay alive and take turns, one workload at
a time (A B, B A, ...), so that the two runs of a pair are close in time: on a shared
machine (a virtual machine whose host is busy) the speed drifts by up to 2x over a
second or two, and both runs of a pair see about the same speed. Each pair gives one
ratio; the figure is the median of every pair's ratio. The workloads use only what both
versions have (``paper_scenario``, ``run_scenario``, ``sweeps.run_sweep`` with a sweep as
a dict):

* ``single`` - one 10 s run of the paper's section 4.1 scenario with the proposed
  controller at dt = 1e-4 s, ``run_scenario(sc, record=False)`` (online metrics only)
  and ``run_scenario(sc)`` (every signal recorded), ``--repeat`` pairs of each per
  round (0.1 s apart): the wall and the CPU seconds of a run;
* ``batch`` - ``run_sweep`` on ``--workers`` threads of 56 runs of 10 s like the realistic
  study's (examples/sweeps/robustness_real.toml: its 7 controllers on the ISO 6358 valve
  with noisy sensors, 400 and 700 kg, classes A and D, 10 and 30 m/s), ``--batch-repeat``
  pairs per round (a few seconds apart): scenario-seconds simulated per wall second, and
  per CPU second of the process (all threads).

Printed: per metric the median of each side, its spread (min - max), the ratio
candidate / baseline (for seconds > 1 is slower, for throughputs < 1 is slower) and its
95% bootstrap interval, the rounds resampled, then the pairs within each: a process is
also one draw of where its memory lies, and code that runs the same instructions can
run at another speed with another layout of its memory. The last line is one JSON
object with the same figures. Run it with the same checkout on both sides to see the
noise level of the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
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


# The measurement, served by each side's own interpreter (python -c SERVE ARGS_JSON): it
# answers each line "nonrec", "rec" (one single run: wall s, CPU s) or "batch" (one
# batch: scenario-s per wall s and per CPU s) on its stdin with the line "VALUE [a, b]".
SERVE = r"""
import json, math, sys, tempfile, time
from pathlib import Path
import pneumatic_suspension as ps
from pneumatic_suspension.sweeps import run_sweep

args = json.loads(sys.argv[1])
sc = ps.paper_scenario("proposed", simulation__duration=10.0, simulation__dt=1.0e-4)

def sweep(data):
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        df = run_sweep(data, Path(tmp) / "out", workers=args["workers"], progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    runs = math.prod(len(v) for v in data["grid"].values())
    if len(df) != runs:  # (runs that stop early, e.g. a funnel crossed, count their time)
        raise SystemExit(f"the sweep {data['name']} ran {len(df)} of {runs} runs")
    simulated = float(df["stop_time_s"].sum())
    return simulated / wall, simulated / cpu

# untimed: the cache load, the first dispatch, every controller loaded once
if "single" in args["workloads"]:
    ps.run_scenario(sc, record=False)
    ps.run_scenario(sc)
if "batch" in args["workloads"]:
    sweep(args["warm_sweep"])
print("READY " + json.dumps({"package": str(Path(ps.__file__).resolve().parent)}), flush=True)
for line in sys.stdin:
    what = line.strip()
    if what == "quit":
        break
    if what == "batch":
        value = sweep(args["sweep"])
    else:
        t0, c0 = time.perf_counter(), time.process_time()
        ps.run_scenario(sc, record=what == "rec")
        value = (time.perf_counter() - t0, time.process_time() - c0)
    print("VALUE " + json.dumps(value), flush=True)
"""

#: the server's command -> its two metrics (name, label, unit, lower is better)
WORKLOADS: dict[str, tuple[tuple[str, str, str, bool], ...]] = {
    "nonrec": (
        ("single_nonrec_s", "single 10 s run, record=False", "wall s", True),
        ("single_nonrec_cpu_s", "single 10 s run, record=False", "CPU s", True),
    ),
    "rec": (
        ("single_rec_s", "single 10 s run, recorded", "wall s", True),
        ("single_rec_cpu_s", "single 10 s run, recorded", "CPU s", True),
    ),
    "batch": (
        ("batch_rate", "batch, 56 runs x 10 s", "scenario-s / wall-s", False),
        ("batch_rate_cpu", "batch, 56 runs x 10 s", "scenario-s / CPU-s", False),
    ),
}
SINGLE = [m[0] for w in ("nonrec", "rec") for m in WORKLOADS[w]]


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


def child_env(side: Side) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONWARNINGS"] = "ignore"
    if side.pythonpath is not None:
        env["PYTHONPATH"] = str(side.pythonpath)
    return env


def check_package(side: Side, package: str) -> None:
    """Stop unless the child imported the package of ``side``."""
    expected = side.pythonpath if side.pythonpath is not None else side.checkout
    if not Path(package).is_relative_to(expected):
        raise SystemExit(
            f"{side.checkout}: the child imported {package}, not the package under "
            f"{expected} (an editable install of another checkout in {side.python}?)"
        )


class Server:
    """A process of ``side`` running :data:`SERVE` (``args``: its workloads and the
    batch's sweeps): one timed workload per :meth:`run`."""

    def __init__(self, side: Side, args: dict[str, Any]) -> None:
        self.side = side
        # its stderr (a pipe could fill up), closed by close()
        self.log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [str(side.python), "-c", SERVE, json.dumps(args)],
            cwd=side.checkout,
            env=child_env(side),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.log,
            text=True,
            bufsize=1,
        )
        self.package = json.loads(self._answer("READY "))["package"]
        check_package(side, self.package)

    def _answer(self, tag: str) -> str:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith(tag):
                return line[len(tag) :]
        self.log.seek(0)
        raise SystemExit(
            f"{self.side.checkout}: the benchmark process stopped:\n{self.log.read()[-3000:]}"
        )

    def run(self, what: str) -> tuple[float, float]:
        """One workload of :data:`WORKLOADS`: its two figures."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(what + "\n")
        self.proc.stdin.flush()
        a, b = json.loads(self._answer("VALUE "))
        return float(a), float(b)

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.write("quit\n")
            self.proc.stdin.close()
            self.proc.wait(timeout=60)
        self.log.close()


def serve_round(
    sides: dict[str, Side], args: dict[str, Any], repeat: dict[str, int], k: int
) -> dict[str, list[tuple[float, float]]]:
    """One round: a server per side, ``repeat[w]`` pairs of each workload ``w``, the side
    that runs first alternated. Per metric the (candidate, baseline) pairs."""
    servers: dict[str, Server] = {}
    try:
        for name, side in sides.items():
            servers[name] = Server(side, args)
        pairs: dict[str, list[tuple[float, float]]] = {
            m[0]: [] for w in repeat for m in WORKLOADS[w]
        }
        for i in range(max(repeat.values())):
            for what, n in repeat.items():
                if i >= n:
                    continue
                order = list(servers) if (k + i) % 2 == 0 else list(reversed(servers))
                values = {name: servers[name].run(what) for name in order}
                for j, metric in enumerate(WORKLOADS[what]):
                    pairs[metric[0]].append((values["candidate"][j], values["baseline"][j]))
    finally:
        for server in servers.values():
            server.close()
    return pairs


def median_ratio(pairs: list[tuple[float, float]]) -> float:
    """The median of candidate / baseline over ``pairs``."""
    return statistics.median(c / b for c, b in pairs)


def bootstrap_pairs(
    rounds: list[list[tuple[float, float]]], n: int = 4000, seed: int = 0
) -> tuple[float, float]:
    """The 95% percentile-bootstrap interval of the median pair ratio: the rounds
    resampled, then the pairs within each."""
    rng = random.Random(seed)
    stats = []
    for _ in range(n):
        ratios = [
            c / b
            for pairs in rng.choices(rounds, k=len(rounds))
            for c, b in rng.choices(pairs, k=len(pairs))
        ]
        stats.append(statistics.median(ratios))
    stats.sort()
    return stats[int(0.025 * n)], stats[int(0.975 * n) - 1]


def load_average() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover - no load average on this system
        return float("nan")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", type=Path, required=True, help="checkout B (with .venv)")
    p.add_argument("--candidate", type=Path, default=HERE, help="checkout A (default: this)")
    p.add_argument("--rounds", type=int, default=6, help="rounds: processes per side (default 6)")
    p.add_argument(
        "--repeat", type=int, default=10,
        help="pairs of single runs per workload and round (default 10)",
    )  # fmt: skip
    p.add_argument(
        "--batch-repeat", type=int, default=2, help="pairs of batches per round (default 2)"
    )
    p.add_argument("--workers", type=int, default=2, help="threads of the batch (default 2)")
    p.add_argument("--only", choices=["single", "batch"], help="one workload only")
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
    for field in ("rounds", "repeat", "batch_repeat", "workers"):
        if getattr(args, field) < 1:
            flag = field.replace("_", "-")
            raise SystemExit(f"--{flag} = {getattr(args, field)}: must be 1 or more")
    sides = {
        "candidate": make_side(args.candidate, args.candidate_python, args.candidate_pythonpath),
        "baseline": make_side(args.baseline, args.baseline_python, args.baseline_pythonpath),
    }
    workloads = [args.only] if args.only else ["single", "batch"]
    repeat: dict[str, int] = {}
    if "single" in workloads:
        repeat.update(nonrec=args.repeat, rec=args.repeat)
    if "batch" in workloads:
        repeat["batch"] = args.batch_repeat
    sweep = batch_sweep("bench-compare", 10.0, BATCH_GRID)
    serve_args = {
        "workloads": workloads,
        "workers": args.workers,
        "sweep": sweep,
        "warm_sweep": batch_sweep("bench-compare-warm", 0.2, {"controller": CONTROLLERS}),
    }
    for name, side in sides.items():
        shown = f" with PYTHONPATH={side.pythonpath}" if side.pythonpath else ""
        print(f"{name}: {side.checkout} ({side.python}{shown})", file=sys.stderr)
    # warm-up: fill each side's numba cache (a cold compile takes minutes), untimed
    for name, side in sides.items():
        t0 = time.perf_counter()
        Server(side, serve_args).close()
        print(f"warm-up {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    metrics = {m[0]: m for w in repeat for m in WORKLOADS[w]}
    rounds: dict[str, list[list[tuple[float, float]]]] = {m: [] for m in metrics}
    loads = []
    for k in range(args.rounds):
        loads.append(load_average())
        pairs = serve_round(sides, serve_args, repeat, k)
        shown = ", ".join(f"{m} {median_ratio(pairs[m]):.3f}" for m in metrics)
        print(f"round {k + 1}/{args.rounds}, pair ratios: {shown}", file=sys.stderr)
        for m in metrics:
            rounds[m].append(pairs[m])
    summary: dict[str, Any] = {}
    print(
        f"\n{'metric':<34} {'unit':<20} {'candidate':>22} {'baseline':>22} {'ratio':>7}"
        f" {'95% interval':>13}"
    )
    for metric, (_, label, unit, lower_better) in metrics.items():
        every = [pair for pairs in rounds[metric] for pair in pairs]
        cand, base = [c for c, _ in every], [b for _, b in every]
        ratio = median_ratio(every)
        low, high = bootstrap_pairs(rounds[metric])
        summary[metric] = {
            "candidate": statistics.median(cand),
            "baseline": statistics.median(base),
            "ratio": ratio,
            "ratio_ci95": [low, high],
            "candidate_range": [min(cand), max(cand)],
            "baseline_range": [min(base), max(base)],
            "lower_is_better": lower_better,
        }
        text = [f"{statistics.median(v):.4g} ({min(v):.3g}-{max(v):.3g})" for v in (cand, base)]
        print(
            f"{label:<34} {unit:<20} {text[0]:>22} {text[1]:>22} {ratio:>7.3f}"
            f" {low:>6.3f}-{high:.3f}"
        )
    print(
        "(median of each side, min-max in brackets; ratio = candidate / baseline, the median "
        "of the pairs' ratios, and its 95% bootstrap interval over the rounds; seconds: > 1 "
        "is slower, rates: < 1 is slower)"
    )
    summary["rounds"] = args.rounds
    summary["repeat"] = dict(repeat)
    summary["load_average"] = [min(loads), max(loads)] if loads else []
    for name, side in sides.items():
        summary[f"{name}_path"] = str(side.checkout)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
