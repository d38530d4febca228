"""``reproduce``: the paper's simulation study (section 4)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from . import (
    add_commands,
    add_out_option,
    add_seconds_option,
    check_output_folder,
    command,
    positive_float,
    prefetch,
)

__all__ = ["positive_float", "register"]


def _arguments(p: argparse.ArgumentParser) -> None:
    add_out_option(p, default=Path("results/paper"))
    add_seconds_option(
        p,
        "--duration",
        "simulated time (s; default 10, the paper's)",
        type=positive_float,
        default=10.0,
    )
    add_seconds_option(p, "--dt", "RK4 step (s; default 1e-4)", type=positive_float, default=1.0e-4)


def _progress(line: str) -> None:
    """A progress line of the study, on stderr (stdout keeps the metrics table)."""
    print(line, file=sys.stderr, flush=True)


@command("reproduce", _arguments)
def cmd_reproduce(args: argparse.Namespace) -> int:
    """reproduce the paper's study: the four controllers, metrics and figures

    Run the paper's section 4.1 set-up with every controller and write the metrics
    (DIR/metrics.json, DIR/metrics.md), the figures and DIR/report.html (figures, metrics and the
    paper's claims on one self-contained page) into DIR.

    Example:
      pneumatic-suspension reproduce --out results/paper
    """
    from ..experiments import paper

    reproduce = getattr(paper, "reproduce", None)
    if reproduce is None:  # not written yet
        print("error: reproduce is not available in this version", file=sys.stderr)
        return 1
    out: Path = args.out
    # the options as the study sets them (errors name --duration and --dt, not the fields)
    from ..scenario import paper_scenario
    from ._options import FieldOption, apply_options

    apply_options(
        paper_scenario("proposed"),
        "the paper's set-up",
        [
            FieldOption("--duration", "simulation.duration", args.duration),
            FieldOption("--dt", "simulation.dt", args.dt),
        ],
    )
    check_output_folder(out)
    prefetch()  # the figures' and the report's modules, while the runs compile and run
    reproduce(out, duration=args.duration, dt=args.dt, log=_progress)
    table = out / "metrics.md"
    if table.is_file():
        sys.stdout.write(table.read_text(encoding="utf-8"))
    print(f"wrote {out}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``reproduce``."""
    add_commands(subparsers, cmd_reproduce)
