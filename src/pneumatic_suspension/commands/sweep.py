"""``sweep``, ``plot-sweep``, ``robustness`` and ``tune``.

* ``sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS] [--force]`` runs a
  sweep file (:mod:`pneumatic_suspension.sweeps`, ``docs/sweeps.md``) into ``DIR`` (resumable:
  run it again after an interruption and only the missing chunks run);
* ``plot-sweep DIR [--window steady|full]`` writes ``DIR/summary.md``,
  ``DIR/boxplots.png`` and, by the sweep's axes, ``DIR/lines_rms_acc_weighted.png`` or
  ``DIR/heatmap_rms_acc_weighted.png`` (and the plots relative to passive);
* ``robustness [--realistic] [--vehicle quarter_car|full_car] [--out DIR] [--workers N]
  [--scheduler ADDRESS] [--duration S]`` runs the shipped ``examples/sweeps/robustness.toml``
  (the paper's four controllers over constant sprung masses 450-650 kg on ISO 8608 roads
  A-C at 10-30 m/s) or, with ``--realistic``, ``examples/sweeps/robustness_real.toml``
  (passive, the baselines and the paper's controller on the real valve with noisy
  sensors, 400-700 kg, classes A-D), or with ``--realistic --vehicle full_car``
  ``examples/sweeps/robustness_real_full_car.toml`` (the whole car on four valves, loads,
  braking in a turn), and plots it, with the table of every controller relative to
  passive (on the full car also on the vibration total value, roll and pitch per g);
* ``tune TUNE.toml --out DIR [--workers N] [--scheduler ADDRESS]`` tunes gains with
  differential evolution and writes ``DIR/best_scenario.toml`` and ``DIR/tuning.json``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import (
    add_commands,
    add_force_option,
    add_out_option,
    add_plugin_option,
    add_seconds_option,
    check_output_folder,
    command,
    load_cli_plugins,
    merge_plugins,
    parse_window,
    positive_float,
)
from ._study import print_body_relative, subset_sweep, table_values, value_range

if TYPE_CHECKING:
    from ..sweeps import SweepProgress, SweepSpec

# ..sweeps (pandas, pyarrow) is imported by the commands that run, not with the parser

__all__ = ["ROBUSTNESS_SWEEP", "register", "robustness_sweep_path"]

#: The shipped robustness sweep (relative to the repository root).
ROBUSTNESS_SWEEP = Path("examples") / "sweeps" / "robustness.toml"


#: ``robustness --vehicle``: the vehicles a shipped study exists for, and its file
#: (package data, realistic studies only for the half and the full car).
ROBUSTNESS_VEHICLES = ("quarter_car", "half_car", "full_car")
_STUDY_FILES = {
    (False, "quarter_car"): "robustness.toml",
    (True, "quarter_car"): "robustness_real.toml",
    (True, "full_car"): "robustness_real_full_car.toml",
}


def robustness_sweep_path(realistic: bool = False, vehicle: str = "quarter_car") -> Path:
    """The shipped robustness sweep: package data ``pneumatic_suspension/data/
    robustness.toml`` (``realistic``: ``robustness_real.toml``; ``realistic`` on
    ``vehicle = "full_car"``: ``robustness_real_full_car.toml``; the files of the same
    name in ``examples/sweeps/`` of the source tree link to them), so ``robustness``
    works from any installation and folder. A study that is not shipped (the plain one on
    a whole car, any on the half car) is a ValueError naming ``--vehicle`` and what is."""
    name = _STUDY_FILES.get((realistic, vehicle))
    if name is None:
        shipped = ", ".join(f"{'--realistic ' if r else ''}--vehicle {v}" for r, v in _STUDY_FILES)
        raise ValueError(
            f"--vehicle {vehicle}{' with --realistic' if realistic else ''}: no study is "
            f"shipped for it (valid: {shipped}; --vehicle one of "
            f"{', '.join(ROBUSTNESS_VEHICLES)})"
        )
    return Path(__file__).resolve().parents[1] / "data" / name


#: How :func:`describe_sweep` names a varied field: (one, several, unit).
_FIELD_WORDS = {
    "controller": ("controller", "controllers", ""),
    "plant.sprung_mass": ("constant sprung mass", "constant sprung masses", "kg"),
    "road.road_class": ("ISO 8608 class", "ISO 8608 classes", ""),
    "road.speed": ("speed", "speeds", "m/s"),
    "vehicle": ("load", "loads", ""),
    "manoeuvres": ("manoeuvre set", "manoeuvre sets", ""),
}


def describe_sweep(spec: SweepSpec) -> str:
    """What a sweep runs, from its file: ``7 controllers (passive, ...) x 5 constant
    sprung masses 400-700 kg x 4 ISO 8608 classes A-D x 3 speeds 10-30 m/s: 420 runs of
    10 s`` (a random field: its samples and its range)."""
    parts = []
    for field, values in spec.grid.items():
        one, several, unit = _FIELD_WORDS.get(
            field, (f"value of {field}", f"values of {field}", "")
        )
        n = len(values)
        tables = table_values(field, list(values))
        if field == "controller":
            parts.append(f"{n} {several if n > 1 else one} ({', '.join(map(str, values))})")
        elif tables is not None:
            parts.append(f"{n} {several if n > 1 else one} ({tables})")
        else:
            parts.append(f"{n} {several if n > 1 else one} {value_range(list(values), unit)}")
    if spec.random is not None:
        for field, dist in spec.random.fields.items():
            _, several, unit = _FIELD_WORDS.get(field, ("", f"values of {field}", ""))
            spread = dist.uniform or dist.integers or dist.choice or dist.normal or []
            how = "Latin hypercube" if spec.random.method == "latin_hypercube" else "random"
            parts.append(
                f"{spec.random.samples} {several} {value_range(list(spread), unit)} ({how})"
            )
    duration = spec.fixed.get("simulation.duration", spec.base_dict()["simulation"]["duration"])
    return f"{' x '.join(parts)}: {spec.n_scenarios()} runs of {float(duration):g} s"


def _robustness_facts() -> dict[str, str]:
    """The figures of ``robustness --help``, from the shipped sweep files."""
    from ..sweeps import load_sweep

    return {
        "plain": describe_sweep(load_sweep(robustness_sweep_path(False))),
        "realistic": describe_sweep(load_sweep(robustness_sweep_path(True))),
        "full_car": describe_sweep(load_sweep(robustness_sweep_path(True, "full_car"))),
    }


def sweep_files() -> dict[str, str]:
    """The files a sweep writes into DIR, as ``sweep --help`` names them."""
    from ..sweeps.store import MANIFEST, RESULTS, chunk_path

    chunk = chunk_path(Path("DIR"), 0)
    return {
        "manifest": f"DIR/{MANIFEST}",
        "chunks": f"{chunk.parent}/*{chunk.suffix}",
        "results": f"DIR/{RESULTS}",
    }


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def _add_execution(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers", metavar="N", type=_positive_int,
        help="local threads (default: all cores); ignored with --scheduler",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://host:8786 "
        "(needs pneumatic-suspension[dask])",
    )  # fmt: skip


def _sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep_file", metavar="SWEEP.toml", type=Path, help="sweep file")
    add_out_option(p)
    _add_execution(p)
    add_plugin_option(p)
    add_force_option(p)
    p.add_argument(
        "--report", action="store_true",
        help="also plot it (as plot-sweep) and write DIR/report.html",
    )  # fmt: skip


def _plot_sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("out", metavar="DIR", type=Path, help="folder of a sweep")
    p.add_argument(
        "--window", metavar="WINDOW", nargs="+", default=["steady"],
        help="metric window: full or steady (default steady: after metrics.steady_start); "
        "a sweep's table holds these two windows only (its runs record no signals)",
    )  # fmt: skip


def _robustness_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--realistic", action="store_true",
        help="the realistic study (examples/sweeps/robustness_real.toml): the real valve "
        "with noisy sensors, passive and the baselines beside the paper's controller "
        "(default --out robustness_real)",
    )  # fmt: skip
    p.add_argument(
        "--vehicle", choices=ROBUSTNESS_VEHICLES, default="quarter_car",
        help="the car of the study (default quarter_car); --realistic --vehicle full_car: "
        "examples/sweeps/robustness_real_full_car.toml, the whole car with a valve at each "
        "corner (default --out robustness_real_full_car); no study is shipped for the "
        "half car, nor a plain one for the full car",
    )  # fmt: skip
    p.add_argument(
        "--out", metavar="DIR", type=Path, default=None,
        help="output folder (default: robustness, or robustness_real with --realistic, "
        "robustness_real_full_car with --realistic --vehicle full_car)",
    )  # fmt: skip
    p.add_argument(
        "--subset", metavar="FIELD=VALUES", action="append", default=[],
        help="run only these values of one of the study's grid fields (comma-separated; "
        "a value by its text, or #N for the grid's N-th value, 1-based: tables such as "
        "the loads), e.g. --subset road.road_class=A,D --subset vehicle=#1,#3; repeatable",
    )  # fmt: skip
    _add_execution(p)
    add_seconds_option(p, "--duration", "simulated time per run (s)", type=positive_float)
    add_force_option(p)


def _tune_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("tune_file", metavar="TUNE.toml", type=Path, help="tuning file")
    add_out_option(p)
    _add_execution(p)
    add_plugin_option(p)


def _with_plugins(spec: SweepSpec, plugins: tuple[str, ...]) -> SweepSpec:
    """``spec`` whose scenarios also name ``plugins`` (so workers and re-runs load them)."""
    if not plugins:
        return spec
    return spec.with_fixed({"plugins": merge_plugins(spec.base_dict(), plugins)})


def _progress() -> Any:
    """The ``progress`` of :func:`run_sweep` for the commands: a tqdm bar on a terminal
    (``None``), else one line per written chunk on stderr (logs, CI)."""
    if sys.stderr.isatty():
        return None

    def line(p: SweepProgress) -> None:
        print(
            f"chunk {p.chunks_done}/{p.n_chunks}: {p.scenarios_done}/{p.n_scenarios} "
            f"scenarios ({p.elapsed_s:.1f} s)",
            file=sys.stderr,
            flush=True,
        )

    return line


def _run(spec: SweepSpec, args: argparse.Namespace) -> Any:
    """``run_sweep`` of ``spec`` into ``args.out``, announced and with progress on stderr."""
    from ..sweeps import run_sweep

    print(f"running sweep {spec.name} -> {args.out} ...", file=sys.stderr, flush=True)
    return run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        progress=_progress(),
    )


def _report(df: Any, out: Path) -> None:
    n_failed = int(df["failed"].sum())
    print(f"{len(df)} scenarios ({n_failed} failed) -> {out / 'results.parquet'}")


@command("sweep", _sweep_arguments, sweep_files)
def cmd_sweep(args: argparse.Namespace) -> int:
    """run a sweep file (grid x random samples) into a results table

    Expand SWEEP.toml, validate every scenario, then run them in chunks and write
    {manifest}, {chunks} (Arrow IPC, one per chunk) and {results} (one row per scenario:
    varied fields, road seed, metrics, status). Running it again resumes: finished chunks are
    kept.

    Example:
      pneumatic-suspension sweep examples/sweeps/robustness.toml --out out/robustness --workers 2 \
        --report
    """
    from ..sweeps import load_sweep, plot_sweep

    plugins = load_cli_plugins(args)
    spec = _with_plugins(load_sweep(args.sweep_file), plugins)
    check_output_folder(args.out)
    df = _run(spec, args)
    _report(df, args.out)
    if args.report:
        from ..sweeps.page import write_sweep_report

        written = plot_sweep(args.out)
        written["report.html"] = write_sweep_report(args.out, spec, "steady", [*written.values()])
        print("wrote " + ", ".join(str(p) for p in written.values()))
    return 0


def _print_summary(out: Path, window: str) -> None:
    import pandas as pd

    from ..sweeps import summarize_sweep

    df = pd.read_parquet(out / "results.parquet")
    table = summarize_sweep(df, window)
    if window == "steady" and not np.isfinite(table["rms_acc_weighted_mean"]).any():
        print(
            "note: no finished run has samples in the 'steady' window (t >= "
            "metrics.steady_start): the runs are too short or all failed; try --window full",
            file=sys.stderr,
        )
    print(f"{'controller':<18}{'runs':>5}{'failed':>9}{'PPF viol.':>10}"
          f"{'RMS a_w mean':>14}{'max|RSD| med':>14}{'max|RTF| med':>14}")  # fmt: skip
    for r in table.to_dict("records"):
        ppf = r["ppf_violation_rate"]
        print(
            f"{r['controller']:<18}{r['runs']:>5}{100 * r['failure_rate']:>8.1f}%"
            + (f"{100 * ppf:>9.1f}%" if math.isfinite(ppf) else f"{'n/a':>10}")
            + f"{r['rms_acc_weighted_mean']:>14.4g}{r['max_abs_rsd_median']:>14.4g}"
            f"{r['max_abs_rtf_median']:>14.4g}"
        )


@command("plot-sweep", _plot_sweep_arguments)
def cmd_plot_sweep(args: argparse.Namespace) -> int:
    """box plots, lines or heat maps and a summary table of a finished sweep

    Read DIR/results.parquet and write DIR/summary.md (per controller: failure and PPF-violation
    rates, distributions of the weighted RMS acceleration, max|RSD| and max|RTF|, the runs where the
    tyre lifts off, the valve saturates or the funnel is left), DIR/boxplots.png and, by what the
    sweep varies besides the controller: DIR/lines_rms_acc_weighted.png for one field (the mean and
    its spread over seeds and samples), DIR/heatmap_rms_acc_weighted.png for two or more (over the
    first two); with passive in the sweep also each controller relative to it (its table, its box
    plots and, for two fields, DIR/heatmap_ratio_to_passive.png centred on 1).

    Example:
      pneumatic-suspension plot-sweep out/robustness --window steady
    """
    from ..sweeps import plot_sweep

    window = parse_window(args.window)
    if not isinstance(window, str):
        raise ValueError(
            f"--window {' '.join(args.window)}: a sweep's table holds the windows full and "
            "steady only (its runs record no signals to window afterwards)"
        )
    written = plot_sweep(args.out, window=window)
    _print_summary(args.out, window)
    for path in written.values():
        print(f"wrote {path}")
    return 0


def _print_relative(out: Path, window: str) -> None:
    """The table of every controller relative to passive (written by plot_sweep)."""
    import json

    from ..sweeps.analysis import DEFAULT_REFERENCE

    path = out / f"relative_to_{DEFAULT_REFERENCE}.json"
    if not path.exists():
        return
    table = json.loads(path.read_text(encoding="utf-8"))["controllers"]

    def num(v: Any, spec: str) -> str:
        return "n/a" if v is None else format(v, spec)

    print(f"\nrelative to {DEFAULT_REFERENCE} on the same load, road and speed ({window}):")
    print(f"{'controller':<18}{'runs':>5}{'failed':>7}{'ratio mean':>11}{'worst':>8}"
          f"{'max|RSD|':>9}{'max|RTF|':>9}{'RMS u V':>8}  failures")  # fmt: skip
    for r in table:
        print(
            f"{r['controller']:<18}{r['runs']:>5}{r['failed']:>7}"
            f"{num(r['ratio_mean'], '.3f'):>11}{num(r['ratio_max'], '.3f'):>8}"
            f"{num(r['max_abs_rsd'], '.3f'):>9}{num(r['max_abs_rtf'], '.3f'):>9}"
            f"{num(r['rms_u'], '.2f'):>8}  {r['failures'] or '-'}"
        )


@command("robustness", _robustness_arguments, _robustness_facts)
def cmd_robustness(args: argparse.Namespace) -> int:
    """the paper's controllers under varying passenger loads (sweep + plots)

    Run examples/sweeps/robustness.toml ({plain}) and plot it: per controller the distribution
    of the weighted RMS acceleration, max|RSD|, max|RTF| and the rate of PPF violations, and each
    controller relative to passive on the same load, road and speed; DIR/report.html shows it all
    on one page.

    --realistic runs examples/sweeps/robustness_real.toml instead ({realistic}), on the real valve
    (ISO 6358, +-10 V, spool dynamics, absolute chamber pressure) with noisy, quantised sensors,
    and prints per controller the failed runs, the mean and worst ratio of the steady weighted RMS
    acceleration to passive, max|RSD|, max|RTF| and the RMS valve voltage.

    --realistic --vehicle full_car runs examples/sweeps/robustness_real_full_car.toml
    ({full_car}): the whole car on four real valves, noisy sensors and its body IMU, loads that
    move the mass and the centre of gravity, with and without braking in a turn; it also prints
    (and writes DIR/relative_to_passive_body.json) per controller the mean and worst ratio of the
    vibration total value to passive, the largest roll and pitch per g, the largest travel and
    the worst corner's tyre load.

    Examples:
      pneumatic-suspension robustness --out out/robustness --duration 5
      pneumatic-suspension robustness --realistic --out out/robustness_real
      pneumatic-suspension robustness --realistic --vehicle full_car --out out/rr_full --duration 6
    """
    from ..sweeps import load_sweep, plot_sweep

    path = robustness_sweep_path(args.realistic, args.vehicle)
    if args.out is None:
        args.out = Path(path.stem if args.realistic else "robustness")
    spec = subset_sweep(load_sweep(path), args.subset)
    window = "steady"
    if args.duration is not None:
        from ..scenario import load_scenario
        from ._options import FieldOption, apply_options

        # its base scenario with the option: an error names --duration, not the field
        option = FieldOption("--duration", "simulation.duration", args.duration)
        apply_options(load_scenario(spec.base_dict()), str(path), [option])
        spec = spec.with_fixed({"simulation.duration": args.duration})
        steady_start = float(spec.base_dict()["metrics"]["steady_start"])
        if args.duration <= steady_start:
            window = "full"
            print(
                f"note: --duration {args.duration:g} s <= metrics.steady_start = "
                f"{steady_start:g} s: summarising the 'full' window",
                file=sys.stderr,
            )
    check_output_folder(args.out)
    df = _run(spec, args)
    _report(df, args.out)
    from ..sweeps.page import write_sweep_report

    written = plot_sweep(args.out, window=window)
    _print_summary(args.out, window)
    _print_relative(args.out, window)
    for extra in print_body_relative(args.out, window):
        written[extra.name] = extra
    written["report.html"] = write_sweep_report(args.out, spec, window, list(written.values()))
    for path in written.values():
        print(f"wrote {path}")
    return 0


@command("tune", _tune_arguments)
def cmd_tune(args: argparse.Namespace) -> int:
    """tune controller gains with differential evolution over a small sweep

    Minimise the cost of TUNE.toml (a metric aggregated over its sweep) under limits on metrics,
    over the parameter ranges it gives, and write DIR/best_scenario.toml and DIR/tuning.json.

    Example:
      pneumatic-suspension tune examples/sweeps/tune.toml --out out/tune
    """
    from ..sweeps import load_tune, run_tune

    plugins = load_cli_plugins(args)
    spec = load_tune(args.tune_file)
    if plugins:
        spec = spec.model_copy(update={"sweep": _with_plugins(spec.sweep, plugins)})
    check_output_folder(args.out)
    opt = spec.optimizer
    print(
        f"tuning {spec.name}: differential evolution over {', '.join(spec.ranges())} "
        f"(maxiter {opt.maxiter}, popsize {opt.popsize}) -> {args.out} ...",
        file=sys.stderr,
        flush=True,
    )
    report = run_tune(spec, args.out, workers=args.workers, scheduler=args.scheduler)
    best = ", ".join(f"{k} = {v:.6g}" for k, v in report["best_parameters"].items())
    met = "met" if report["constraints_met"] else "NOT met"
    print(f"best cost {report['best_cost']:.6g} ({report['n_evaluations']} evaluations): {best}")
    print(f"constraints {met}")
    print(f"wrote {args.out / 'best_scenario.toml'}")
    print(f"wrote {args.out / 'tuning.json'}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``sweep``, ``plot-sweep``, ``robustness`` and ``tune``."""
    add_commands(subparsers, cmd_sweep, cmd_plot_sweep, cmd_robustness, cmd_tune)
