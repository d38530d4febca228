"""Write the golden results (tests/golden/) from the code installed.

    .venv/bin/python scripts/make_golden.py [--out DIR] [--paper-metrics PATH | --reproduce]
                                            [--only simulate,paper,sweeps,tune,adapters]

Computes the cases of ``tests/golden/cases.py`` and writes, into ``DIR`` (default
``tests/golden``):

* ``baseline_<commit>.json``: the simulate, tune and adapter cases, the analysis tables of
  the shipped sweeps and the scenario ids of their test subsets, and (informational) the
  versions of Python and the numerical libraries it was computed with;
* ``sweep_robustness_<commit>.parquet``, ``sweep_robustness_real_<commit>.parquet``: the
  full results tables of ``examples/sweeps/robustness.toml`` and ``robustness_real.toml``
  (``run_sweep`` on 2 threads; without ``runtime_s``; float64 columns, exact);
* ``paper_metrics_<commit>.json``: the paper study's ``metrics.json``, copied from
  ``--paper-metrics`` or written by ``pneumatic-suspension reproduce`` (``--reproduce``).

The saved files are the reference ``tests/test_golden.py`` holds later code to: they
are written once, from the commit they are named after (``cases.BASELINE_COMMIT``), and
not rewritten to make a test pass. Writing them into another folder (``--out``) and
comparing is how to check that the results are reproducible (another checkout, another
process, another thread count). Takes about 2 minutes on 2 cores with a warm numba cache.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from golden import cases  # noqa: E402

SECTIONS = ("simulate", "paper", "sweeps", "tune", "adapters")


def environment() -> dict[str, str]:
    """The versions the results were computed with (informational)."""
    import control
    import gymnasium
    import llvmlite
    import numba
    import numpy
    import pandas
    import pyarrow
    import scipy

    import pneumatic_suspension

    mods = (numpy, scipy, numba, llvmlite, pandas, pyarrow, control, gymnasium)
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "pneumatic_suspension": pneumatic_suspension.__version__,
        **{m.__name__: str(m.__version__) for m in mods},
    }


def write_json(path: Path, doc: Any) -> None:
    # allow_nan: NaN is a result (a metric of a window without the quantity); Python's
    # json reads it back. Floats are written as repr (round-trip exact).
    path.write_text(json.dumps(doc, indent=1, allow_nan=True) + "\n", encoding="utf-8")


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=cases.GOLDEN_DIR, help="output folder")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--paper-metrics", type=Path, help="a metrics.json of reproduce to copy")
    src.add_argument("--reproduce", action="store_true", help="run reproduce for it")
    p.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    args = p.parse_args(argv)
    only = [s for s in args.only.split(",") if s]
    unknown = sorted(set(only) - set(SECTIONS))
    if unknown:
        p.error(f"unknown sections {unknown}; valid: {', '.join(SECTIONS)}")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / cases.BASELINE_JSON.name
    doc: dict[str, Any] = {}
    if json_path.exists() and set(only) != set(SECTIONS):
        doc = json.loads(json_path.read_text(encoding="utf-8"))  # update some sections
    doc.update(
        {
            "commit": cases.BASELINE_COMMIT,
            "environment": environment(),
            "scenarios": list(cases.SCENARIOS),
            "controllers": list(cases.CONTROLLERS),
        }
    )
    t_all = time.perf_counter()
    if "simulate" in only:
        t0 = time.perf_counter()
        doc["simulate"] = cases.simulate_cases()
        log(f"simulate: {len(doc['simulate'])} cases ({time.perf_counter() - t0:.1f} s)")
    if "paper" in only:
        t0 = time.perf_counter()
        target = out / cases.PAPER_JSON.name
        if args.paper_metrics is not None:
            shutil.copyfile(args.paper_metrics, target)
        elif args.reproduce:
            with tempfile.TemporaryDirectory(prefix="golden-reproduce-") as tmp:
                write_json(target, cases.reproduce_metrics(Path(tmp)))
        else:
            p.error("the paper section needs --paper-metrics PATH or --reproduce")
        log(f"paper: {target} ({time.perf_counter() - t0:.1f} s)")
    if "sweeps" in only:
        sweeps: dict[str, Any] = {}
        for name in cases.SWEEPS:
            t0 = time.perf_counter()
            df = cases.full_sweep_table(name)
            path = out / cases.table_path(name).name
            df.to_parquet(path, index=False)
            subset = cases.subset_sweep_table(name)
            sweeps[name] = {
                "table": path.name,
                "rows": len(df),
                "columns": list(df.columns),
                "dtypes": [str(t) for t in df.dtypes],
                "subset_scenario_ids": subset["scenario_id"].tolist(),
                "analysis": cases.analysis_tables(df),
            }
            log(f"sweep {name}: {len(df)} rows -> {path} ({time.perf_counter() - t0:.1f} s)")
        doc["sweeps"] = sweeps
    if "tune" in only:
        t0 = time.perf_counter()
        doc["tune"] = {"optimizer": cases.SHORT_OPTIMIZER, "cases": cases.tune_cases()}
        log(f"tune: {len(cases.TUNES)} short tunes ({time.perf_counter() - t0:.1f} s)")
    if "adapters" in only:
        t0 = time.perf_counter()
        doc["adapters"] = cases.adapter_cases()
        log(f"adapters ({time.perf_counter() - t0:.1f} s)")
    write_json(json_path, doc)
    log(f"wrote {json_path} ({time.perf_counter() - t_all:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
