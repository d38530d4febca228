"""``check-design``: the paper's stability condition, the start-up demand and the funnel's
feasibility for a scenario's funnel controller (:mod:`..design_check`)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from .._io import jsonable
from ..design_check import check_design, format_check
from ..scenario import load_scenario
from . import (
    add_commands,
    add_plugin_option,
    add_scenario_argument,
    command,
    load_cli_plugins,
    positive_float,
    with_plugins,
)

__all__ = ["register"]

EXIT_FAILS = 1


def _arguments(p: argparse.ArgumentParser) -> None:
    add_scenario_argument(p)
    p.add_argument(
        "--deflection-bound",
        metavar="M",
        type=positive_float,
        help="|z_s - z_u| bound of the Lipschitz region (m; default the rattle space z_R, each "
        "corner's on a car with several)",
    )
    p.add_argument(
        "--velocity-bound",
        metavar="M_S",
        type=positive_float,
        default=1.0,
        help="|z_s_dot - z_u_dot| bound of the Lipschitz region (m/s; default 1)",
    )
    p.add_argument(
        "--x5-bound",
        metavar="M_S2",
        type=positive_float,
        default=10.0,
        help="|x5| = |A_as p_as/m| bound of the Lipschitz region (m/s^2; default 10)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_plugin_option(p)


@command("check-design", _arguments)
def cmd_check_design(args: argparse.Namespace) -> int:
    """check a funnel controller's design before a run (Gamma > 0, start-up demand)

    For the scenario's funnel controller (eso_backstepping, proposed): the paper's stability
    condition (Gamma of eq. 56 from the gains, the observer bandwidth, the nominal model and the
    stated bounds; its smallest eigenvalue), the voltage the law asks at t = 0 against the valve
    limit, and whether the funnel is feasible for the actuator. On the half and the full car the
    checks run at each corner, on that corner's nominal quarter car (its share of the nominal mass,
    its springs and valve): a table per corner and a summary. Exit code 1 if a condition fails (at
    any corner).

    Examples:
      pneumatic-suspension check-design examples/scenarios/paper.toml
      pneumatic-suspension check-design examples/scenarios/full_car_iso_c.toml
    """
    plugins = load_cli_plugins(args)
    scenario = with_plugins(load_scenario(args.scenario), plugins)
    report = check_design(
        scenario,
        deflection_bound=args.deflection_bound,
        velocity_bound=args.velocity_bound,
        x5_bound=args.x5_bound,
    )
    if args.json:
        print(json.dumps(jsonable(report), indent=2))
    else:
        print(format_check(report))
    return 0 if report["ok"] else EXIT_FAILS


def register(subparsers: Any) -> None:
    """Add ``check-design``."""
    add_commands(subparsers, cmd_check_design)
