"""``frequency-response``: road transmissibility of the linearised closed loop, checked
against sine-road runs of the compiled (nonlinear, sampled) simulator.

Needs the ``control`` extra. The scenario's plant and controller are used; its road is
replaced by the input, and its disturbances, mass variation and sensor noise are
switched off (a transfer function has no room for them; a note says so). Either actuator:
for the ISO 6358 valve the linearisation is the local one (``python_control.linearize``
with ``valve="local"``), so a spool resting inside its dead band gives the controller no
small-signal authority (a note says so), as the small sine roads of the check see it.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from .._io import write_json
from . import add_commands, add_out_option, add_scenario_argument, check_output_folder, command

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = [
    "TRANSMISSIBILITIES",
    "SineCheck",
    "register",
    "sine_transmissibility",
]

FloatArray = npt.NDArray[np.float64]

#: (output, label, unit of |output / z_r|) of the three transmissibilities.
TRANSMISSIBILITIES: tuple[tuple[str, str, str], ...] = (
    ("z_s_ddot", "body acceleration", "1/s^2"),
    ("deflection", "suspension deflection", "m/m"),
    ("F_t", "dynamic tire force", "N/m"),
)
_MAX_CHECK_HZ = 100.0  # SineRoad.frequency's bound
_SETTLE_DECADES = 9.0  # run until the slowest linear mode has decayed by e^-9 (~1e-4)


def _arguments(p: argparse.ArgumentParser) -> None:
    add_scenario_argument(p)
    add_out_option(p)
    p.add_argument("--fmin", metavar="HZ", type=float, default=0.1, help="lowest frequency")
    p.add_argument("--fmax", metavar="HZ", type=float, default=100.0, help="highest frequency")
    p.add_argument("--points", metavar="N", type=int, default=300, help="frequencies (log)")
    p.add_argument(
        "--check",
        metavar="HZ",
        type=float,
        nargs="*",
        default=[0.5, 1.2, 3.0, 10.0, 30.0],
        help="frequencies of the sine-road simulations (default 0.5 1.2 3 10 30; none: no check)",
    )
    p.add_argument(
        "--amplitude",
        metavar="M",
        type=float,
        default=2.0e-4,
        help="road amplitude of the sine-road simulations (m; default 2e-4)",
    )


def _check_args(args: argparse.Namespace) -> None:
    fmin, fmax, points = args.fmin, args.fmax, args.points
    if not (math.isfinite(fmin) and 0.0 < fmin <= 1.0e4):
        raise ValueError(f"--fmin {fmin}: must be a frequency in (0, 1e4] Hz")
    if not (math.isfinite(fmax) and fmin < fmax <= 1.0e4):
        raise ValueError(f"--fmax {fmax}: must be in (--fmin = {fmin}, 1e4] Hz")
    if not 2 <= points <= 100_000:
        raise ValueError(f"--points {points}: must be in [2, 100000]")
    for f in args.check:
        if not (math.isfinite(f) and 0.0 < f <= _MAX_CHECK_HZ):
            raise ValueError(f"--check {f}: each frequency must be in (0, {_MAX_CHECK_HZ:g}] Hz")
    a = args.amplitude
    if not (math.isfinite(a) and 0.0 < a <= 0.01):
        raise ValueError(f"--amplitude {a}: must be in (0, 0.01] m (a small road: linear regime)")


@dataclass(frozen=True)
class SineCheck:
    """One sine-road run: the steady-state complex ratio of each output to the road."""

    system: str
    frequency: float  # Hz
    simulated: dict[str, complex]
    linear: dict[str, complex]

    def discrepancy(self, output: str) -> float:
        """``|H_sim - H_lin| / |H_lin|`` (-)."""
        lin = self.linear[output]
        return abs(self.simulated[output] - lin) / abs(lin)


def sine_transmissibility(
    scenario: Scenario,
    frequency: float,
    amplitude: float,
    settle: float,
    *,
    periods: int = 10,
) -> dict[str, complex]:
    """Steady-state ``output / z_r`` of the compiled simulator on ``z_r = A sin(2 pi f t)``.

    The run starts at rest (the equilibrium of the flat road), lasts ``settle`` s plus
    ``periods`` periods (at least 1 s); ``y = a sin + b cos + c`` is fitted by least
    squares over the last ``periods`` periods and ``H = (a + j b) / A`` returned for
    each output of :data:`TRANSMISSIBILITIES`.
    """
    from ..roads import SineRoad
    from ..simulator import simulate

    window = max(periods / frequency, 1.0)
    sc = scenario.model_copy(
        update={"road": SineRoad(amplitude=amplitude, frequency=frequency, phase=0.0)}
    )
    res = simulate(
        sc,
        duration=settle + window,
        record_signals=["z_s", "z_u", "z_s_ddot", "F_t", "z_r"],
    )
    s = res.signals
    t = s["t"]
    sel = t >= t[-1] - window
    w = 2.0 * math.pi * frequency
    basis = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())])
    series = {"z_s_ddot": s["z_s_ddot"], "deflection": s["z_s"] - s["z_u"], "F_t": s["F_t"]}
    out: dict[str, complex] = {}
    for name, y in series.items():
        coef, *_ = np.linalg.lstsq(basis, y[sel], rcond=None)
        out[name] = complex(coef[0], coef[1]) / amplitude
    return out


def _rest_scenario(scenario: Scenario, x_rest: FloatArray) -> tuple[Scenario, list[str]]:
    """The scenario at rest with no disturbance and no noise; notes of what changed.
    ``x_rest``: the plant's rest state (the valve's spool, if given, is not: the
    simulator starts it closed)."""
    from ..scenario import Disturbances, InitialState, Sensors

    notes = []
    if scenario.disturbances != Disturbances():
        notes.append("disturbances and mass variation switched off")
    if np.any(scenario.sensors.noise_std() > 0.0):
        notes.append("sensor noise switched off")
    names = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")
    rest = scenario.model_copy(
        update={
            "disturbances": Disturbances(),
            "sensors": Sensors(),
            "initial_state": InitialState(
                **dict(zip(names, map(float, x_rest[: len(names)]), strict=True))
            ),
        }
    )
    return rest, notes


@command("frequency-response", _arguments)
def cmd_frequency_response(args: argparse.Namespace) -> int:
    """road-to-body/deflection/tire-force transmissibility, passive vs the scenario's controller,
    checked by sine-road simulations

    Linearise the closed loop of SCENARIO.toml (and of the passive suspension) at its equilibrium on
    a flat road and write the transmissibility from road height to body acceleration, suspension
    deflection and dynamic tire force (DIR/frequency_response.csv, DIR/frequency_response.png),
    checked against runs of the compiled simulator on small sine roads (DIR/sine_check.csv; the
    largest discrepancy in DIR/summary.json). Needs the 'control' extra.

    Example:
      pneumatic-suspension frequency-response examples/scenarios/paper.toml --out out/fr
    """
    from ..scenario import load_scenario

    _check_args(args)
    out: Path = args.out
    check_output_folder(out)
    scenario = load_scenario(args.scenario)
    try:
        from ..adapters import python_control as pc
    except ModuleNotFoundError as exc:
        if exc.name != "control":
            raise
        raise ValueError(
            "frequency-response needs python-control: pip install 'pneumatic-suspension[control]'"
        ) from None

    freqs = np.logspace(math.log10(args.fmin), math.log10(args.fmax), args.points)
    rest, notes = _rest_scenario(scenario, np.zeros(5))
    systems: dict[str, Scenario] = {"passive": rest.model_copy(update={"controller": _passive()})}
    name = scenario.controller.name
    if name != "passive":
        if name in pc.CONTINUOUS_CONTROLLERS:
            systems[name] = rest
        else:
            notes.append(
                f"controller {name!r} has no continuous-time form (sampled-only); "
                "the passive suspension alone is shown"
            )
    for note in notes:
        print(f"note: {note}", file=sys.stderr)

    curves: dict[str, dict[str, FloatArray]] = {}
    checks: list[SineCheck] = []
    equilibria: dict[str, Any] = {}
    outputs = [o for o, _, _ in TRANSMISSIBILITIES]
    for label, sc in systems.items():
        system, _ = pc.closed_loop_system(sc, disturbances=False)
        eq = pc.equilibrium(sc, disturbances=False)
        lin = pc.linearize(system, eq)
        resp = pc.road_frequency_response(lin, freqs, outputs=outputs)
        h = np.asarray(resp.complex).reshape(len(outputs), freqs.size)
        curves[label] = {o: h[i] for i, o in enumerate(outputs)}
        poles = np.linalg.eigvals(np.asarray(lin.A))
        stable = poles.real[poles.real < -1e-9]
        slowest = float(-stable.max()) if stable.size else 1.0
        if np.any(poles.real > 1e-9):
            raise ValueError(
                f"the linearised {label} closed loop is unstable (pole at "
                f"{poles[np.argmax(poles.real)]:.4g} 1/s); no steady-state response"
            )
        settle = max(eq.t, 0.0) + _SETTLE_DECADES / slowest
        sc_rest, _ = _rest_scenario(sc, eq.plant_state)
        spool = eq.plant_state[5] if eq.plant_state.size > 5 else math.nan
        if label != "passive" and eq.dead_band > 0.0 and abs(spool) <= eq.dead_band:
            note = (
                f"the valve's spool rests inside its dead band (|s| = {abs(spool):.3g} <= "
                f"{eq.dead_band:g}): the small-signal valve gain is zero, so the linearised "
                f"{label} loop does not act (docs/python-control.md)"
            )
            notes.append(note)
            print(f"note: {note}", file=sys.stderr)
        equilibria[label] = {
            "t": eq.t,
            "plant_state": dict(zip(eq.state_names, map(float, eq.plant_state), strict=False)),
            "valve_voltage": eq.valve_voltage,
            "residual": eq.residual,
            "slowest_pole": -slowest,
            "settle_time": settle,
        }  # fmt: skip
        for f in args.check:
            sim = sine_transmissibility(sc_rest, f, args.amplitude, settle)
            lin_f = pc.road_frequency_response(lin, [f], outputs=outputs)
            hf = np.asarray(lin_f.complex).reshape(len(outputs))
            checks.append(
                SineCheck(label, f, sim, {o: complex(hf[i]) for i, o in enumerate(outputs)})
            )

    max_disc = max((c.discrepancy(o) for c in checks for o in outputs), default=math.nan)
    csv_text = _curves_csv(freqs, curves)
    check_text = _checks_csv(checks, outputs)
    figure = _figure(freqs, curves, checks, scenario.name)

    out.mkdir(parents=True, exist_ok=True)
    from ..result import atomic_write

    atomic_write(out / "frequency_response.csv", lambda fh: fh.write(csv_text))
    atomic_write(out / "sine_check.csv", lambda fh: fh.write(check_text))
    atomic_write(
        out / "frequency_response.png", lambda fh: figure.savefig(fh, format="png", dpi=120), "wb"
    )
    write_json(
        out / "summary.json",
        {
            "scenario": scenario.name,
            "systems": list(curves),
            "notes": notes,
            "equilibria": equilibria,
            "sine_amplitude": args.amplitude,
            "check_frequencies": list(args.check),
            "max_discrepancy": max_disc,
            "max_discrepancy_by_output": {
                o: max((c.discrepancy(o) for c in checks), default=math.nan) for o in outputs
            },
        },
    )
    print(f"{'system':<14}{'f [Hz]':>8}" + "".join(f"{o:>24}" for o in outputs))
    for c in checks:
        cells = "".join(f"{abs(c.linear[o]):>12.5g} {c.discrepancy(o):>10.2e} " for o in outputs)
        print(f"{c.system:<14}{c.frequency:>8.3g}{cells}")
    print(f"max discrepancy |H_sim - H_lin| / |H_lin|: {max_disc:.3e}")
    print(f"wrote {out}")
    return 0


def _passive() -> Any:
    from ..controllers import PassiveConfig

    return PassiveConfig()


def _curves_csv(freqs: FloatArray, curves: dict[str, dict[str, FloatArray]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    header = ["f_Hz"]
    for label, per_output in curves.items():
        for o in per_output:
            header += [f"{label}_{o}_mag", f"{label}_{o}_phase_deg"]
    writer.writerow(header)
    for k, f in enumerate(freqs):
        row = [f"{f:.10g}"]
        for per_output in curves.values():
            for h in per_output.values():
                row += [f"{abs(h[k]):.10g}", f"{math.degrees(np.angle(h[k])):.6f}"]
        writer.writerow(row)
    return buf.getvalue()


def _checks_csv(checks: list[SineCheck], outputs: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(
        ["system", "f_Hz", "output", "linear_mag", "simulated_mag", "linear_phase_deg",
         "simulated_phase_deg", "discrepancy"]
    )  # fmt: skip
    for c in checks:
        for o in outputs:
            lin, sim = c.linear[o], c.simulated[o]
            writer.writerow(
                [c.system, f"{c.frequency:.6g}", o, f"{abs(lin):.10g}", f"{abs(sim):.10g}",
                 f"{math.degrees(np.angle(lin)):.6f}", f"{math.degrees(np.angle(sim)):.6f}",
                 f"{c.discrepancy(o):.6e}"]
            )  # fmt: skip
    return buf.getvalue()


def _figure(
    freqs: FloatArray,
    curves: dict[str, dict[str, FloatArray]],
    checks: list[SineCheck],
    title: str,
) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 9.0), layout="constrained")
    axes = fig.subplots(len(TRANSMISSIBILITIES), 1, sharex=True)
    for ax, (o, label, unit) in zip(axes, TRANSMISSIBILITIES, strict=True):
        for i, (system, per_output) in enumerate(curves.items()):
            color = f"C{i}"
            ax.loglog(freqs, np.abs(per_output[o]), color=color, label=f"{system} (linearised)")
            pts = [(c.frequency, abs(c.simulated[o])) for c in checks if c.system == system]
            if pts:
                fx, fy = zip(*pts, strict=True)
                ax.loglog(fx, fy, "o", color=color, mfc="none", label=f"{system} (sine runs)")
        ax.set_ylabel(f"|{label} / z_r| [{unit}]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("frequency [Hz]")
    fig.suptitle(f"road transmissibility: {title}")
    return fig


def register(subparsers: Any) -> None:
    """Add ``frequency-response``."""
    add_commands(subparsers, cmd_frequency_response)
