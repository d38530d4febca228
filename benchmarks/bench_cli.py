"""The first seconds at the prompt: importing the package, a warm ``simulate``, saving.

    .venv/bin/python benchmarks/bench_cli.py [--repeat 5] [--baseline CHECKOUT] [--cold]

Measures, each in fresh processes, for this checkout and (``--baseline``) another one
with its own ``.venv`` (e.g. the code before a change: ``git worktree add /tmp/before
HEAD~1``, then ``python3 -m venv /tmp/before/.venv && /tmp/before/.venv/bin/pip install
-e /tmp/before``), the runs of the two in alternation so that both see the same load:

* ``import``: ``import pneumatic_suspension`` inside a fresh interpreter (wall and CPU
  seconds of the import statement; the target is 0.5 s);
* ``simulate``: the console script ``pneumatic-suspension simulate
  examples/scenarios/paper.toml --out DIR`` on a warm numba cache, wall and CPU (user +
  sys) seconds of the whole process, start to exit (the target is 1.5 s);
* ``save``: saving that 10 s run at dt = 1e-4 s (100 001 samples of 37 signals), in
  process (``SimulationResult.save`` and ``report.write_simulate_report``): what
  ``simulate`` writes by default (``save_s``; this checkout: ``timeseries.parquet``,
  ``metrics.json``, ``scenario.toml``; before: ``timeseries.csv``, the figures and
  ``report.html``), the time series as CSV without figures (``save_csv_s``), and with
  the figures and ``report.html`` (``save_report_s``, ``simulate --report``);
* ``--cold``: one ``simulate`` each on an empty numba cache (a fresh ``NUMBA_CACHE_DIR``;
  the target is 15 s).

Every figure is printed as min / median / max over ``--repeat`` runs, with the load
average (other work on the machine slows both checkouts alike; CPU seconds are less
sensitive to it than wall seconds). ``PYTHONDONTWRITEBYTECODE`` is removed from the
children's environment, so that they import from ``.pyc`` files as on a user's machine.
The last line is one JSON object with every figure.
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
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "scenarios" / "paper.toml"
TARGETS = {"import_s": 0.5, "simulate_s": 1.5, "save_s": 0.5, "simulate_cold_s": 15.0}

_IMPORT = textwrap.dedent(
    """
    import time
    t0, c0 = time.perf_counter(), time.process_time()
    import pneumatic_suspension
    print(time.perf_counter() - t0, time.process_time() - c0)
    """
)

# in process: one run, then each way of saving it, timed: what simulate writes by default
# (an older checkout: the CSV, the figures and report.html), the time series as CSV without
# figures, and with the figures and report.html
_SAVE = textwrap.dedent(
    """
    import inspect, json, sys, tempfile, time
    from pathlib import Path
    import pneumatic_suspension as ps
    from pneumatic_suspension.report import write_simulate_report

    result = ps.simulate(ps.load_scenario(sys.argv[1]))
    if "timeseries" in inspect.signature(ps.SimulationResult.save).parameters:
        ways = {"default": ({}, False), "csv": ({"timeseries": "csv"}, False),
                "report": ({"plots": True}, True)}
    else:
        ways = {"default": ({}, True), "csv": ({"plots": False}, False), "report": ({}, True)}
    out = {}
    for name, (kwargs, report) in ways.items():
        folder = Path(tempfile.mkdtemp()) / "run"
        t0 = time.perf_counter()
        saved = result.save(folder, **kwargs)
        if report:
            write_simulate_report(folder, saved.files)
        out[name] = time.perf_counter() - t0
    print(json.dumps(out))
    """
)


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return env | extra


def _timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float, str]:
    """Wall and CPU (user + sys) seconds of a child process, and its stdout."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stdout


class Checkout:
    def __init__(self, label: str, root: Path) -> None:
        self.label, self.root = label, root
        self.python = root / ".venv" / "bin" / "python"
        self.script = root / ".venv" / "bin" / "pneumatic-suspension"
        for path in (self.python, self.script):
            if not path.exists():
                raise SystemExit(f"{label}: {path} not found (set up its .venv first)")
        self.out = Path(tempfile.mkdtemp(prefix=f"bench_cli_{label}_"))

    def simulate(self, **env: str) -> tuple[float, float]:
        cmd = [str(self.script), "simulate", str(SCENARIO), "--out", str(self.out / "run")]
        wall, cpu, _ = _timed(cmd, _env(**env))
        return wall, cpu

    def import_time(self) -> tuple[float, float]:
        _, _, stdout = _timed([str(self.python), "-c", _IMPORT], _env())
        wall, cpu = map(float, stdout.split())
        return wall, cpu

    def save_times(self) -> dict[str, float]:
        _, _, stdout = _timed([str(self.python), "-c", _SAVE, str(SCENARIO)], _env())
        return dict(json.loads(stdout.strip().splitlines()[-1]))


def _stats(values: list[float]) -> dict[str, float]:
    return {
        "min": round(min(values), 3),
        "median": round(statistics.median(values), 3),
        "max": round(max(values), 3),
    }


def _row(name: str, figures: dict[str, dict[str, float]], target: float | None) -> str:
    cells = [f"{f['min']:6.2f} {f['median']:6.2f} {f['max']:6.2f}" for f in figures.values()]
    goal = f"  (target <= {target:g})" if target is not None else ""
    return f"{name:<26}" + "  |  ".join(cells) + goal


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of each (default 5)")
    parser.add_argument("--baseline", type=Path, help="another checkout with its .venv")
    parser.add_argument("--cold", action="store_true", help="also a cold simulate of each")
    args = parser.parse_args()

    checkouts = [Checkout("this", ROOT)]
    if args.baseline is not None:
        checkouts.append(Checkout("baseline", args.baseline.resolve()))
    for c in checkouts:  # fill the numba cache and the .pyc files, untimed
        c.simulate()
        c.import_time()

    runs: dict[str, dict[str, list[float]]] = {c.label: {} for c in checkouts}
    loads = []
    for _ in range(max(args.repeat, 1)):
        loads.append(os.getloadavg()[0])
        for c in checkouts:  # alternating: both see the same load
            figures = runs[c.label]
            wall, cpu = c.import_time()
            figures.setdefault("import_s", []).append(wall)
            figures.setdefault("import_cpu_s", []).append(cpu)
            wall, cpu = c.simulate()
            figures.setdefault("simulate_s", []).append(wall)
            figures.setdefault("simulate_cpu_s", []).append(cpu)
            for way, seconds in c.save_times().items():
                figures.setdefault(f"save_{way}_s" if way != "default" else "save_s", []).append(
                    seconds
                )
    if args.cold:
        for c in checkouts:
            with tempfile.TemporaryDirectory() as cache:
                wall, cpu = c.simulate(NUMBA_CACHE_DIR=cache)
            runs[c.label]["simulate_cold_s"] = [wall]
            runs[c.label]["simulate_cold_cpu_s"] = [cpu]

    result = {
        label: {name: _stats(values) for name, values in figures.items()}
        for label, figures in runs.items()
    }
    print(f"{len(loads)} rounds; load average {min(loads):.2f} .. {max(loads):.2f} "
          f"on {os.cpu_count()} cores")  # fmt: skip
    print(f"{'seconds: min median max':<26}" + "  |  ".join(f"{c.label:^20}" for c in checkouts))
    for name in result["this"]:
        figures = {c.label: result[c.label][name] for c in checkouts if name in result[c.label]}
        print(_row(name, figures, TARGETS.get(name)))
    print("save_s: what simulate writes by default; save_csv_s: the time series as CSV; "
          "save_report_s: with the figures and report.html")  # fmt: skip
    print(json.dumps({"load_average": [min(loads), max(loads)], "targets": TARGETS, **result}))


if __name__ == "__main__":
    sys.exit(main())
