"""``simulate``, ``compare``, ``validate``, ``controllers`` and ``show-scenario``."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..controllers import controller_names
from ..controllers.interface import ControllerConfig
from ..metric_registry import metric, units_legend, window_label
from ..report import write_simulate_report
from ..result import SimulationResult
from ..scenario import Scenario, load_scenario, paper_scenario
from ..simulator import SimulationError, check_scenario, interruptible, simulate
from . import (
    PLOT_MODULES,
    WINDOW_HELP,
    add_commands,
    add_out_option,
    add_plugin_option,
    add_scenario_argument,
    add_seconds_option,
    check_output_folder,
    command,
    load_cli_plugins,
    parse_window,
    prefetch,
    with_plugins,
)
from ._options import FieldOption, apply_options, check_windows

__all__ = ["register"]


def _simulate_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario_argument(p)
    add_out_option(p)
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="replace the scenario's controller by NAME with its default settings "
        f"({', '.join(sorted(controller_names()))})",
    )
    add_seconds_option(p, "--duration", "simulated time (s)")
    add_seconds_option(p, "--dt", "RK4 step (s)")
    p.add_argument(
        "--record-every", metavar="N", type=int, help="record every N-th step (0: metrics only)"
    )
    p.add_argument(
        "--window",
        metavar="WINDOW",
        nargs="+",
        action="append",
        default=[],
        help=f"also report the metrics over WINDOW: {WINDOW_HELP} (repeatable); 'full' "
        "and 'steady' are always reported",
    )
    p.add_argument(
        "--report", action="store_true",
        help="also draw the figures (response.png, spectrum.png, controller.png; corners.png "
        "for a car with several corners) and write report.html, "
        "the page that shows them with the metrics (matplotlib: a few seconds more)",
    )  # fmt: skip
    p.add_argument(
        "--csv", action="store_true",
        help="write the time series as timeseries.csv (text, several times slower to "
        "write and read) instead of timeseries.parquet",
    )  # fmt: skip
    # the default since figures became opt-in; kept so that older scripts still run
    p.add_argument("--no-plots", action="store_true", help=argparse.SUPPRESS)
    add_plugin_option(p)


def _compare_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("runs", metavar="DIR", type=Path, nargs="+", help="simulate output folders")
    p.add_argument(
        "--window", metavar="WINDOW", nargs="+", default=["full"],
        help=f"metrics window to compare: {WINDOW_HELP} (default full)",
    )  # fmt: skip
    p.add_argument("--baseline", metavar="DIR", type=Path, help="the baseline run's folder")
    add_out_option(p, default=Path("compare"))
    p.add_argument(
        "--no-page", action="store_true", help="print the table only; write no figures or page"
    )


def _validate_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario_argument(p)
    add_plugin_option(p)


def _show_scenario_arguments(p: argparse.ArgumentParser) -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "scenario", metavar="SCENARIO.toml", type=Path, nargs="?", help="scenario file"
    )
    group.add_argument(
        "--paper", metavar="CONTROLLER", help="the paper's set-up (section 4.1) for CONTROLLER"
    )


# -- simulate ----------------------------------------------------------------------------
def output_signals(scenario: Scenario) -> tuple[str, ...]:
    """The signals ``simulate`` always records: ``t`` and the vehicle's own columns (its
    states, roads, forces and ratios at every corner, what the metrics and the plots
    read), whatever ``simulation.record_signals`` selects besides (of a controller's
    diagnostics)."""
    columns = scenario.vehicle.record_columns(scenario.actuator)
    return ("t", *dict.fromkeys(c.name for c in columns))


#: What the simulate command writes while it runs (pyarrow, for the time series).
SAVE_MODULES = ("pyarrow", "pyarrow.parquet")


@command("simulate", _simulate_arguments)
def cmd_simulate(args: argparse.Namespace) -> int:
    """run one scenario and write its time series, metrics and scenario

    Run SCENARIO.toml and write DIR/timeseries.parquet (every recorded signal, one column each;
    --csv: DIR/timeseries.csv), DIR/metrics.json and DIR/scenario.toml (the full scenario: running
    it repeats the run). Figures are drawn only when asked: --report adds DIR/response.png,
    DIR/spectrum.png, DIR/controller.png (DIR/corners.png for a car with several corners: a
    panel per corner) and DIR/report.html (all of it on one self-contained page). The scenario, the
    options and the metric windows are checked before DIR is touched. Exit code 1 if the run
    stopped early (the files of the partial run are written).

    Examples:
      pneumatic-suspension simulate examples/scenarios/paper.toml --out out/paper
      pneumatic-suspension simulate examples/scenarios/paper.toml --out out/bs \
        --controller backstepping --window 2 10 --report
    """
    out: Path = args.out
    windows = [(" ".join(tokens), parse_window(tokens)) for tokens in args.window]
    check_output_folder(out)
    plugins = load_cli_plugins(args)
    source = str(args.scenario)
    loaded = with_plugins(load_scenario(args.scenario), plugins)
    # the options that set scenario fields, validated (errors name them as typed)
    scenario = apply_options(
        loaded,
        source,
        [
            FieldOption("--controller", "controller", args.controller),
            FieldOption("--duration", "simulation.duration", args.duration),
            FieldOption("--dt", "simulation.dt", args.dt),
            FieldOption("--record-every", "simulation.record_every", args.record_every),
        ],
    )
    early = check_windows(
        scenario,
        windows,
        source=source,
        duration_option="--duration" if args.duration is not None else None,
    )
    for note in early:  # said before the run, not after it again
        print(f"warning: {note}", file=sys.stderr)
    wanted = scenario.simulation.record_signals
    prefetch((*SAVE_MODULES, *(PLOT_MODULES if args.report else ())))  # while it runs
    print(f"running {scenario.name} ...", file=sys.stderr, flush=True)
    result = interruptible(
        lambda abort: simulate(
            scenario,
            # a selection still gets the columns the time series, metrics.json, plots need
            record_signals=None if wanted is None else (*output_signals(scenario), *wanted),
            on_error="return",
            abort=abort,
        )
    )
    saved = result.save(
        out,
        plots=args.report,
        windows=[w for _, w in windows],
        timeseries="csv" if args.csv else "parquet",
    )
    written = list(saved.files)
    if args.report:
        written.append(write_simulate_report(out, saved.files))  # report.html
    print_summary(result, written)
    for note in saved.notes:
        if not (early and note.startswith("metrics[steady] ")):
            print(f"warning: {note}", file=sys.stderr)
    if not result.completed:
        raise SimulationError(result.message, result)
    return 0


def _fmt(value: Any, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{float(value):.4g}" + (f" {unit}" if unit else "")


def print_summary(result: SimulationResult, written: list[Path]) -> None:
    sc = result.scenario
    metrics = result.online_metrics.get("full", {})
    if "rms_acc" not in metrics:
        metrics = {}
    span = f"t = 0 .. {_fmt(result.stop_time, 's')}"
    print(f"{sc.name} ({sc.controller.name}): {result.status}, {span}")
    margin = metrics.get("ppf_min_margin")
    if result.completed and margin is not None and math.isfinite(margin) and margin <= 0.0:
        print(
            f"  funnel VIOLATED: e1 left the prescribed performance bounds (min margin "
            f"{_fmt(margin, 'm')}; ppf.on_violation = 'continue' kept the run going)"
        )
    for label, key in (("rms_acc", "rms_acc"), ("max |RSD|", "max_abs_rsd"),
                       ("max |RTF|", "max_abs_rtf")):  # fmt: skip
        unit = metric(key).unit
        print(f"  {label:<9}  {_fmt(metrics.get(key), '' if unit == '-' else unit)}")
    print("wrote " + ", ".join(str(p) for p in written))


# -- validate, controllers, show-scenario ------------------------------------------------
@command("validate", _validate_arguments)
def cmd_validate(args: argparse.Namespace) -> int:
    """check a scenario without running it

    Validate SCENARIO.toml: every field, and the initial state against the controller's domain (e.g.
    the prescribed-performance funnel).

    Example:
      pneumatic-suspension validate examples/scenarios/iso_c_highway.toml
    """
    plugins = load_cli_plugins(args)
    scenario = with_plugins(load_scenario(args.scenario), plugins)
    for note in check_windows(scenario, [], source=str(args.scenario), duration_option=None):
        print(f"warning: {note}", file=sys.stderr)
    check_scenario(scenario)
    print(f"ok: {scenario.name} (controller {scenario.controller.name})")
    return 0


def _first_doc_line(cls: type[ControllerConfig]) -> str:
    doc = (cls.__doc__ or "").strip()
    return doc.splitlines()[0].strip() if doc else ""


@command("controllers", add_plugin_option)
def cmd_controllers(args: argparse.Namespace) -> int:
    """list the registered controllers

    List the controllers: the built-in ones, those installed packages provide (entry points) and
    those of --plugin.

    Example:
      pneumatic-suspension controllers --plugin examples/controllers/pd.py
    """
    load_cli_plugins(args)
    controller_names()  # with the installed packages' controllers
    registry = ControllerConfig.registry
    width = max((len(n) for n in registry), default=0)
    for name in sorted(registry):
        print(f"{name:<{width}}  {_first_doc_line(registry[name])}")
    return 0


@command("show-scenario", _show_scenario_arguments)
def cmd_show_scenario(args: argparse.Namespace) -> int:
    """print a scenario as TOML with every default filled in

    Print SCENARIO.toml, or the paper's section 4.1 set-up for CONTROLLER, or (with neither) the
    default scenario, as TOML with every default filled in.

    Example:
      pneumatic-suspension show-scenario --paper proposed
    """
    if args.paper is not None:
        scenario = paper_scenario(args.paper)
    elif args.scenario is not None:
        scenario = load_scenario(args.scenario)
    else:
        scenario = Scenario()
    sys.stdout.write(scenario.to_toml())
    return 0


# -- compare ------------------------------------------------------------------------------
@command("compare", _compare_arguments)
def cmd_compare(args: argparse.Namespace) -> int:
    """overlay several simulate runs and tabulate their metrics against a baseline, on one page

    Read several `simulate` outputs (DIR/metrics.json, DIR/scenario.toml and the time series) and
    print one table (markdown): the metrics of --window with their units, a column per run and, for
    the magnitudes (not the funnel margin), the % change of each run against the baseline run (by
    default the one whose controller is passive, else the first). Write into --out:
    compare_time.png (body acceleration, suspension travel, tyre load and valve command against
    time), compare_spectrum.png (the PSD of the body acceleration over the window, ISO 2631-1 Wk
    drawn over it), comparison.md and report.html (all of it on one self-contained page).

    Example:
      pneumatic-suspension compare out/passive out/paper --window steady --out out/compare
    """
    from ..comparison import comparison_markdown, default_baseline, load_runs, write_comparison

    window = parse_window(args.window)
    label = window_label(window)
    check_output_folder(args.out)
    folders = [*args.runs, *([args.baseline] if args.baseline else [])]
    runs = load_runs(folders)
    if args.baseline is not None:
        base = next(r.label for r in runs if r.folder == args.baseline)
    else:
        base = default_baseline(runs)
    table = comparison_markdown(runs, label, base)  # refuses a run without the window
    if not args.no_page:
        prefetch()
        written = write_comparison(runs, args.out, window, base)
    print(f"window {label}; baseline {base}\n")
    print(table)
    keys = [line.split("|")[1].strip() for line in table.splitlines()[2:]]
    print(f"Units: {units_legend(keys)}.")
    if not args.no_page:
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def register(subparsers: Any) -> None:
    """Add ``simulate``, ``compare``, ``validate``, ``controllers`` and ``show-scenario``."""
    add_commands(
        subparsers, cmd_simulate, cmd_compare, cmd_validate, cmd_controllers, cmd_show_scenario
    )
