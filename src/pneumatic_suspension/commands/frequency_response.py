"""``frequency-response``: the road transmissibility of any controller, measured by
stepped sines on the nonlinear model, with the linearised loop's beside it where the
controller has a continuous-time form; the library is :mod:`..frequency_response`."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..controllers import controller_names
from . import (
    add_commands,
    add_out_option,
    add_plugin_option,
    add_scenario_argument,
    add_seconds_option,
    check_output_folder,
    command,
    load_cli_plugins,
    with_plugins,
)

__all__ = ["EXIT_MISMATCH", "register"]

#: The exit code when the simulated and the linearised responses disagree (or a run
#: stopped); the files are written all the same.
EXIT_MISMATCH = 1
_MAX_HZ = 100.0  # SineRoad.frequency's bound
_MAX_AMPLITUDE = 0.1  # m


def _arguments(p: argparse.ArgumentParser) -> None:
    from ..frequency_response import (
        DEFAULT_AMPLITUDE,
        DEFAULT_FREQUENCIES,
        DEFAULT_SPEED,
        DEFAULT_TOLERANCE,
    )

    add_scenario_argument(p)
    add_out_option(p)
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="replace the scenario's controller by NAME with its default settings "
        f"({', '.join(sorted(controller_names()))}, or one of --plugin)",
    )
    p.add_argument(
        "--frequencies", "--check", metavar="HZ", type=float, nargs="+",
        default=list(DEFAULT_FREQUENCIES),
        help="frequencies of the stepped sines, one simulation each (Hz, at most "
        f"{_MAX_HZ:g}; default {' '.join(f'{f:g}' for f in DEFAULT_FREQUENCIES)})",
    )  # fmt: skip
    p.add_argument(
        "--amplitude", metavar="M", type=float, default=DEFAULT_AMPLITUDE,
        help=f"road amplitude of the stepped sines (m; default {DEFAULT_AMPLITUDE:g})",
    )  # fmt: skip
    p.add_argument(
        "--tolerance", metavar="REL", type=float, default=DEFAULT_TOLERANCE,
        help="largest relative discrepancy |H_sim - H_lin| / |H_lin| that counts as "
        f"agreement (default {DEFAULT_TOLERANCE:g}); beyond it the command exits "
        f"{EXIT_MISMATCH}",
    )  # fmt: skip
    add_seconds_option(
        p, "--settle", "transient waited out before each fit (default: the funnel's "
        "convergence plus 9 e-folds of the slowest linear mode, or of the passive car's)",
    )  # fmt: skip
    p.add_argument(
        "--sensors", choices=("ideal", "scenario"), default="ideal",
        help="the simulated runs' sensors: ideal (default; as the linearised loop's) or the "
        "scenario's (noise, resolution, delay)",
    )  # fmt: skip
    from ..vehicles.interface import VehicleModel

    wheels = "; ".join(
        f"the {name}'s {', '.join(cls.corners)}"
        for name, cls in sorted(VehicleModel.registry.items())
        if len(cls.corners) > 1
    )
    p.add_argument(
        "--input", metavar="WHERE", default="road",
        help="where the road enters a half or a full car: 'road' (default; every wheel, "
        "a rear wheel d m behind the front ones d/speed s later, both tracks the same), "
        "'track:left' or 'track:right' (the full car: that side's wheels on the road, the "
        "other side's flat), 'wheel:NAME' (that wheel alone on a shaker, e.g. wheel:FL; "
        f"{wheels}); the responses are then the body's heave, pitch and roll "
        "accelerations. The quarter car: 'road' only",
    )  # fmt: skip
    p.add_argument(
        "--speed", metavar="M/S", type=float, default=None,
        help="the speed that delays the rear wheels behind the front ones (m/s; default: "
        f"the scenario road's speed, else {DEFAULT_SPEED:g})",
    )  # fmt: skip
    p.add_argument("--fmin", metavar="HZ", type=float, default=0.1,
                   help="lowest frequency of the linearised curves (default 0.1)")  # fmt: skip
    p.add_argument("--fmax", metavar="HZ", type=float, default=100.0,
                   help="highest frequency of the linearised curves (default 100)")  # fmt: skip
    p.add_argument("--points", metavar="N", type=int, default=300,
                   help="linearised curves: log-spaced frequencies (default 300)")  # fmt: skip
    add_plugin_option(p)


def _check_args(args: argparse.Namespace) -> None:
    fmin, fmax, points = args.fmin, args.fmax, args.points
    if not (math.isfinite(fmin) and 0.0 < fmin <= 1.0e4):
        raise ValueError(f"--fmin {fmin}: must be a frequency in (0, 1e4] Hz")
    if not (math.isfinite(fmax) and fmin < fmax <= 1.0e4):
        raise ValueError(f"--fmax {fmax}: must be in (--fmin = {fmin}, 1e4] Hz")
    if not 2 <= points <= 100_000:
        raise ValueError(f"--points {points}: must be in [2, 100000]")
    for f in args.frequencies:
        if not (math.isfinite(f) and 0.0 < f <= _MAX_HZ):
            raise ValueError(f"--frequencies {f}: each frequency must be in (0, {_MAX_HZ:g}] Hz")
    a = args.amplitude
    if not (math.isfinite(a) and 0.0 < a <= _MAX_AMPLITUDE):
        raise ValueError(f"--amplitude {a}: must be a road amplitude in (0, {_MAX_AMPLITUDE:g}] m")
    tol = args.tolerance
    if not (math.isfinite(tol) and 0.0 < tol <= 10.0):
        raise ValueError(f"--tolerance {tol}: must be a relative discrepancy in (0, 10]")
    if args.speed is not None and not (math.isfinite(args.speed) and 0.0 < args.speed <= 100.0):
        raise ValueError(f"--speed {args.speed}: must be a vehicle speed in (0, 100] m/s")
    if args.settle is not None and not (math.isfinite(args.settle) and 0 <= args.settle <= 600):
        raise ValueError(f"--settle {args.settle}: must be in [0, 600] s")


@command("frequency-response", _arguments)
def cmd_frequency_response(args: argparse.Namespace) -> int:
    """road-to-body/deflection/tyre-force transmissibility of any controller: simulated by
    stepped sines, the linearised loop's beside it

    Measure the transmissibility from road height to body acceleration, suspension deflection and
    dynamic tyre force of SCENARIO.toml's controller (or --controller NAME) and of the passive car:
    one simulation of the nonlinear model per frequency on a sine road of --amplitude from rest,
    its steady state fitted over whole periods. Each run's largest valve voltage (saturation at the
    actuator's voltage_limit) and tyre force (lift-off at |RTF| >= 1) is shown. Where the
    controller has a continuous-time form (the python-control adapter's) its linearised
    response is drawn beside it; where the two differ by more than --tolerance, or a run stops,
    the command says so and exits 1. The scenario's disturbances, faults and (unless --sensors
    scenario) sensor models are switched off. Writes DIR/frequency_response.csv (the linearised
    curves), DIR/simulated_response.csv, DIR/frequency_response.png and DIR/summary.json. Cost: one
    run of the settle time plus at least 1 s per frequency and controller (the default 9
    frequencies for passive and a controller: 0.4-1.5 s of CPU, about 5-6 s with the import, the
    linearisation and the figure). Needs the 'control' extra for the linearised response.

    On a half or a full car the road enters where --input says (the whole road, one
    track, one wheel) and the responses are the body's heave, pitch and roll accelerations
    (per metre of road; the linearised response is the passive car's only there).

    Examples:
      pneumatic-suspension frequency-response examples/scenarios/paper.toml --out out/fr
      pneumatic-suspension frequency-response examples/scenarios/full_car_iso_c.toml \
        --out out/fr_left --controller passive --input track:left
      pneumatic-suspension frequency-response examples/scenarios/real_valve.toml --out out/fr_sky \
        --controller skyhook --amplitude 0.005
    """
    from ..frequency_response import FILES, frequency_response, write_study
    from ..frequency_response.stepped_sines import SETTLED_TOLERANCE
    from ..scenario import load_scenario

    _check_args(args)
    out: Path = args.out
    check_output_folder(out)
    plugins = load_cli_plugins(args)
    scenario = with_plugins(load_scenario(args.scenario), plugins)
    if args.controller is not None:
        known = sorted(controller_names())
        if args.controller not in known:
            raise ValueError(
                f"--controller {args.controller}: not a known controller; valid: "
                f"{', '.join(known)} (a controller of your own: --plugin FILE)"
            )
        scenario = scenario.replace(controller={"name": args.controller})
    print(f"measuring {scenario.name} ({scenario.controller.name}) ...", file=sys.stderr,
          flush=True)  # fmt: skip
    study = frequency_response(
        scenario,
        frequencies=args.frequencies,
        amplitude=args.amplitude,
        tolerance=args.tolerance,
        curve_frequencies=_log_grid(args.fmin, args.fmax, args.points),
        sensors=args.sensors,
        settle=args.settle,
        input=args.input,
        speed=args.speed,
    )
    written = write_study(study, out)
    for note in study.notes:
        print(f"note: {note}", file=sys.stderr)
    _print_table(study)
    for s in study.systems:
        loose = [f"{p.frequency:g}" for p in s.measured.unsettled]
        if loose:
            print(f"warning: {s.name}: no steady state at {', '.join(loose)} Hz (the two halves "
                  f"of the fit differ by more than {SETTLED_TOLERANCE:g}): a cycle of its own, a "
                  "slow transient (try --settle) or sensor noise", file=sys.stderr)  # fmt: skip
    print("wrote " + ", ".join(str(p) for p in written if p.name in FILES))
    problems = study.problems()
    for line in problems:
        print(line, file=sys.stderr)
    if problems:
        print(f"the simulated and the linearised responses disagree (--tolerance "
              f"{study.tolerance:g}); exit {EXIT_MISMATCH}", file=sys.stderr)  # fmt: skip
        return EXIT_MISMATCH
    return 0


def _log_grid(fmin: float, fmax: float, points: int) -> Any:
    import numpy as np

    return np.logspace(math.log10(fmin), math.log10(fmax), points)


def _print_table(study: Any) -> None:
    heads = {"z_s_ddot": "|a/z_r| 1/s^2", "deflection": "|d/z_r| -", "F_t": "|F_t/z_r| N/m",
             "heave_ddot": "|heave''/z_r|", "pitch_ddot": "|pitch''/z_r|",
             "roll_ddot": "|roll''/z_r|"}  # fmt: skip
    outputs = [o for o, _, _ in study.transmissibilities]
    print(f"{'system':<18}{'f Hz':>6}" + "".join(f"{heads[o]:>15}{'vs lin':>9}" for o in outputs)
          + f"{'max|u| V':>10}{'max|RTF|':>10}  flags")  # fmt: skip
    for s in study.systems:
        by_key = {(d.frequency, d.output): d for d in s.discrepancies}
        for p in s.measured.points:
            cells = ""
            for o in outputs:
                d = by_key.get((p.frequency, o))
                rel = "-" if d is None else f"{d.relative:.1e}"
                cells += f"{abs(p.response[o]):>15.5g}{rel:>9}"
            flags = [p.status] if not p.ok else []
            flags += ["valve at limit"] * p.saturated + ["tyre lifts off"] * p.lifts_off
            flags += ["not periodic"] * (p in s.measured.unsettled)
            print(f"{s.name:<18}{p.frequency:>6.3g}{cells}{p.max_abs_u:>10.3g}"
                  f"{p.max_abs_rtf:>10.3g}  {', '.join(flags)}")  # fmt: skip
        line = f"{s.name}: "
        if s.linear is None:
            line += "no linearised response; the simulated one alone"
        elif not s.linear.stable:
            line += "the linearised loop is unstable"
        else:
            line += f"largest discrepancy to the linearised loop {s.max_discrepancy:.3g}"
        print(line)


def register(subparsers: Any) -> None:
    """Add ``frequency-response``."""
    add_commands(subparsers, cmd_frequency_response)
