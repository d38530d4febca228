"""``simulate``, ``validate``, ``controllers`` and ``show-scenario``."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._core import RECORD_COLUMNS
from ..controllers import controller_names
from ..controllers._base import ControllerConfig
from ..result import PLOT_SIGNALS, SIGNAL_UNITS, SimulationResult, atomic_write
from ..scenario import Scenario, load_scenario, paper_scenario
from ..simulator import (
    SimulationError,
    build_model,
    compile_controller,
    interruptible,
    recorded_signals,
    simulate,
)
from . import check_output_folder, write_json

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["register", "run_metrics", "write_outputs"]

# Panels of controller.png: (title, ((signal, label, style), ...)); a panel is drawn when
# its first signal was recorded.
_CONTROLLER_PANELS: tuple[tuple[str, tuple[tuple[str, str, str], ...]], ...] = (
    ("tracking error [m]", (("e1", "e1", "-"), ("ppf_lower", "ppf lower", "--"),
                            ("ppf_upper", "ppf upper", "--"))),
    ("body velocity [m/s]", (("xhat2", "xhat2 (ESO)", "-"), ("z_s_dot", "z_s_dot", "--"))),
    ("x5 [m/s^2]", (("xhat5", "xhat5 (ESO)", "-"), ("x5", "x5", "--"))),
    ("lumped disturbance [m/s^3]", (("xhat6", "xhat6 (ESO)", "-"),)),
    ("transformed errors [-]", (("z1", "z1", "-"), ("z2", "z2", "-"), ("z3", "z3", "-"))),
    ("compensation [m/s^2]", (("compensation", "f1 compensation", "-"),)),
    ("network [-]", (("W_norm", "|W|", "-"),)),
)  # fmt: skip


def register(subparsers: Any) -> None:
    """Add ``simulate``, ``validate``, ``controllers`` and ``show-scenario``."""
    p = subparsers.add_parser(
        "simulate",
        help="run one scenario and write its time series, metrics, scenario and plots",
        description="Run SCENARIO.toml and write DIR/timeseries.csv, DIR/metrics.json, "
        "DIR/scenario.toml (the full scenario: running it repeats the run) and PNG plots. "
        "The scenario and the overrides are validated before DIR is touched. Exit code 1 "
        "if the run stopped early (the files of the partial run are written).",
    )
    p.add_argument("scenario", metavar="SCENARIO.toml", type=Path, help="scenario file")
    p.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="replace the scenario's controller by NAME with its default settings "
        f"({', '.join(sorted(controller_names()))})",
    )
    p.add_argument("--duration", metavar="S", type=float, help="simulated time (s)")
    p.add_argument("--dt", metavar="S", type=float, help="RK4 step (s)")
    p.add_argument(
        "--record-every", metavar="N", type=int, help="record every N-th step (0: metrics only)"
    )
    p.add_argument(
        "--window",
        metavar=("T0", "T1"),
        nargs=2,
        type=float,
        action="append",
        default=[],
        help="also report the metrics over [T0, T1] s (repeatable); 'full' and 'steady' "
        "are always reported",
    )
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    p.set_defaults(func=cmd_simulate)

    p = subparsers.add_parser(
        "compare",
        help="tabulate the metrics of several simulate runs with the %% change vs a baseline",
        description="Read DIR/metrics.json of several `simulate` outputs and print one "
        "table (markdown): a column per run, and the %% change of each run against the "
        "baseline run (by default the one whose controller is passive, else the first).",
    )
    p.add_argument("runs", metavar="DIR", type=Path, nargs="+", help="simulate output folders")
    p.add_argument("--window", default="full", help="metrics window to compare (default full)")
    p.add_argument("--baseline", metavar="DIR", type=Path, help="the baseline run's folder")
    p.set_defaults(func=cmd_compare)

    p = subparsers.add_parser(
        "validate",
        help="check a scenario without running it",
        description="Validate SCENARIO.toml: every field, and the initial state against "
        "the controller's domain (e.g. the prescribed-performance funnel).",
    )
    p.add_argument("scenario", metavar="SCENARIO.toml", type=Path, help="scenario file")
    p.set_defaults(func=cmd_validate)

    p = subparsers.add_parser("controllers", help="list the registered controllers")
    p.set_defaults(func=cmd_controllers)

    p = subparsers.add_parser(
        "show-scenario",
        help="print a scenario as TOML with every default filled in",
        description="Print SCENARIO.toml, or the paper's section 4.1 set-up for CONTROLLER, "
        "or (with neither) the default scenario, as TOML with every default filled in.",
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "scenario", metavar="SCENARIO.toml", type=Path, nargs="?", help="scenario file"
    )
    group.add_argument(
        "--paper", metavar="CONTROLLER", help="the paper's set-up (section 4.1) for CONTROLLER"
    )
    p.set_defaults(func=cmd_show_scenario)


# -- simulate ----------------------------------------------------------------------------
#: Signals ``simulate`` always records (the columns of timeseries.csv the metrics and the
#: plots use), whatever ``simulation.record_signals`` selects besides.
OUTPUT_SIGNALS = ("t", "z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_r", "z_r_dot",
                  "z_s_ddot", "u", "F_t", "RSD", "RTF")  # fmt: skip


def cmd_simulate(args: argparse.Namespace) -> int:
    out: Path = args.out
    for t0, t1 in args.window:
        if not (0.0 <= t0 < t1):
            raise ValueError(f"--window {t0:g} {t1:g}: need 0 <= T0 < T1 (s)")
    check_output_folder(out)
    scenario = load_scenario(args.scenario)
    # Validates the overrides and the initial state before anything is written.
    wanted = scenario.simulation.record_signals
    result = interruptible(
        lambda abort: simulate(
            scenario,
            # a selection still gets the columns timeseries.csv, metrics.json, plots need
            record_signals=None if wanted is None else (*OUTPUT_SIGNALS, *wanted),
            controller=args.controller,
            duration=args.duration,
            dt=args.dt,
            record_every=args.record_every,
            on_error="return",
            abort=abort,
        )
    )
    windows = [(float(t0), float(t1)) for t0, t1 in args.window]
    written, notes = write_outputs(result, out, plots=not args.no_plots, windows=windows)
    print_summary(result, written)
    for note in notes:
        print(f"warning: {note}", file=sys.stderr)
    if not result.completed:
        raise SimulationError(result.message, result)
    return 0


def run_metrics(
    result: SimulationResult, windows: list[tuple[float, float]] | None = None
) -> tuple[dict[str, Any], list[str]]:
    """Offline metrics of the recorded signals: ``{"full": ..., "steady": ...}``.

    A window with fewer than 2 recorded samples is left out; a window whose metrics
    cannot be computed (e.g. a recording rate below 400 Hz) is ``None`` with a note.
    """
    out: dict[str, Any] = {}
    notes: list[str] = []
    t = result.signals.get("t", np.empty(0))
    steady = result.scenario.metrics.steady_start
    named = [("full", (0.0, math.inf)), ("steady", (steady, math.inf))]
    named += [(f"{t0:g}-{t1:g}", (t0, t1)) for t0, t1 in windows or []]
    for name, window in named:
        if int(np.count_nonzero((t >= window[0]) & (t <= window[1]))) < 2:
            if name not in ("full", "steady"):
                notes.append(f"window {name} s: fewer than 2 recorded samples, left out")
            continue
        try:
            out[name] = result.metrics(window)
        except ValueError as exc:
            out[name] = None
            notes.append(f"metrics[{name}] not computed from the recorded signals: {exc}")
    return out, notes


def metrics_document(
    result: SimulationResult, windows: list[tuple[float, float]] | None = None
) -> tuple[dict[str, Any], list[str]]:
    """The content of ``metrics.json`` and notes about metrics left out."""
    offline, notes = run_metrics(result, windows)
    doc = {
        "scenario": result.scenario.name,
        "controller": result.scenario.controller.name,
        "status": result.status,
        "message": result.message,
        "stop_time": result.stop_time,
        "metrics": offline,
        "online_metrics": result.online_metrics,
    }
    return doc, notes


def write_outputs(
    result: SimulationResult,
    out: Path,
    *,
    plots: bool = True,
    windows: list[tuple[float, float]] | None = None,
) -> tuple[list[Path], list[str]]:
    """Write the files of one run into ``out`` (created); returns them and notes."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    toml_text = result.scenario.to_toml()
    path = out / "scenario.toml"
    atomic_write(path, lambda f: f.write(toml_text))
    written.append(path)
    written.append(result.to_csv(out / "timeseries.csv"))
    doc, notes = metrics_document(result, windows)
    written.append(write_json(out / "metrics.json", doc))
    if plots:
        if result.t.size >= 2:
            written.extend(write_plots(result, out))
        else:
            notes.append("no plots: fewer than 2 recorded samples")
    return written, notes


def _save_figure(fig: Figure, path: Path) -> Path:
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110), mode="wb")
    return path


def write_plots(result: SimulationResult, out: Path) -> list[Path]:
    """``response.png`` and, if the controller recorded internals, ``controller.png``."""
    from matplotlib.figure import Figure

    # Figure objects, not pyplot: nothing global, no backend switch for a Python caller
    response = Figure(figsize=(8, 1.9 * len(PLOT_SIGNALS)), layout="constrained")
    written = [_save_figure(result.plot(fig=response), out / "response.png")]
    internals = controller_figure(result)
    if internals is not None:
        written.append(_save_figure(internals, out / "controller.png"))
    return written


def controller_figure(result: SimulationResult) -> Figure | None:
    """The controller's internals over time, or ``None`` if it recorded none."""
    from matplotlib.figure import Figure

    sig = result.signals
    diagnostics = [n for n in sig if n not in RECORD_COLUMNS]
    if not diagnostics:
        return None
    panels: list[tuple[str, list[tuple[str, str, str]]]] = []
    for title, known in _CONTROLLER_PANELS:
        if known[0][0] in diagnostics:
            panels.append((title, [ln for ln in known if ln[0] in sig]))
    if not panels:  # a user's controller: its first diagnostics, one panel each
        panels = [(n, [(n, n, "-")]) for n in diagnostics[:6]]
    fig = Figure(figsize=(8, 1.9 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (title, lines) in zip(axes, panels, strict=True):
        for name, label, style in lines:
            ax.plot(result.t, sig[name], style, lw=0.9, label=label)
        ax.set_ylabel(title)
        ax.grid(True, alpha=0.3)
        if len(lines) > 1:
            ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel(f"t [{SIGNAL_UNITS['t']}]")
    status = "" if result.completed else f" (stopped: {result.status})"
    axes[0].set_title(
        f"{result.scenario.name} - {result.scenario.controller.name} internals{status}"
    )
    return fig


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
    print(f"  rms_acc    {_fmt(metrics.get('rms_acc'), 'm/s^2')}")
    print(f"  max |RSD|  {_fmt(metrics.get('max_abs_rsd'))}")
    print(f"  max |RTF|  {_fmt(metrics.get('max_abs_rtf'))}")
    print("wrote " + ", ".join(str(p) for p in written))


# -- validate, controllers, show-scenario ------------------------------------------------
def check_scenario(scenario: Scenario) -> None:
    """Everything short of running: the fields, the compiled signals, the controller."""
    ctrl = compile_controller(scenario, build_model(scenario))
    recorded_signals(scenario, RECORD_COLUMNS + tuple(ctrl.diagnostic_names))


def cmd_validate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    check_scenario(scenario)
    print(f"ok: {scenario.name} (controller {scenario.controller.name})")
    return 0


def _first_doc_line(cls: type[ControllerConfig]) -> str:
    doc = (cls.__doc__ or "").strip()
    return doc.splitlines()[0].strip() if doc else ""


def cmd_controllers(args: argparse.Namespace) -> int:
    registry = ControllerConfig.registry
    width = max((len(n) for n in registry), default=0)
    for name in sorted(registry):
        print(f"{name:<{width}}  {_first_doc_line(registry[name])}")
    return 0


def cmd_show_scenario(args: argparse.Namespace) -> int:
    if args.paper is not None:
        scenario = paper_scenario(args.paper)
    elif args.scenario is not None:
        scenario = load_scenario(args.scenario)
    else:
        scenario = Scenario()
    sys.stdout.write(scenario.to_toml())
    return 0


# -- compare ------------------------------------------------------------------------------
def cmd_compare(args: argparse.Namespace) -> int:
    import json

    from ..metrics import comparison_markdown, comparison_table

    docs: dict[str, dict[str, Any]] = {}
    labels: dict[Path, str] = {}
    for run in [*args.runs, *([args.baseline] if args.baseline else [])]:
        if run in labels:
            continue
        path = run / "metrics.json"
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ValueError(f"{path}: no such file (is {run} a simulate output?)") from None
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: cannot read: {exc}") from None
        metrics = (doc.get("metrics") or {}).get(args.window)
        if not isinstance(metrics, dict):
            have = ", ".join(sorted(doc.get("metrics") or {})) or "none"
            raise ValueError(f"{path}: no metrics for window {args.window!r} (has: {have})")
        label = f"{run.name} ({doc.get('controller', '?')})"
        if label in docs:  # two folders of the same name and controller: use the path
            label = f"{run} ({doc.get('controller', '?')})"
        labels[run] = label
        docs[label] = {k: v for k, v in metrics.items() if isinstance(v, int | float)}
    if args.baseline is not None:
        base = labels[args.baseline]
    else:
        passive = [lab for lab in docs if lab.endswith("(passive)")]
        base = passive[0] if passive else next(iter(docs))
    table = comparison_table(docs, baseline=base)
    print(f"window {args.window}; baseline {base}\n")
    print(comparison_markdown(table))
    return 0
