"""``lqr`` at an ECU's rate (issue 18.2): its continuous design against the sampled one
(``sampled_design``: the valve's spool lag as a state, the zero-order hold at the sample
period, the cost over the sample, the delay compensated) in the realistic study's car,
at 1 kHz with the one-sample delay and at 10 kHz without it, beside skyhook and
saturation_aware.

    python scripts/lqr_rate.py [--duration S] [--masses KG ...] [--classes C ...]
                               [--speeds M_S ...]

The scenarios are the shipped studies' (``robustness_real.toml`` at 1 kHz with the
delay, ``examples/sweeps/robustness_real_10khz.toml`` at 10 kHz), on a reduced grid
(default 400, 550, 700 kg x ISO 8608 A-D x 10, 20, 30 m/s, 6 s runs, metrics after 2 s:
the roads of the study's sweeps, their seeds derived as the sweeps derive them, so a
controller's figures here are its figures in the two files run at that size). Each
ratio is the weighted RMS body acceleration (eq. 98, steady window) over passive's on
the same load, road and speed and timing. Prints, per timing, each variant's failed runs
and mean and worst ratio, and its mean per road class; then a JSON line with every
figure. Also: 1 kHz without the delay, and 1 kHz with the delay on ideal sensors (what
the sampling, the delay and the per-sample sensor noise each cost), and both rates on a
valve with a near-instant spool (0.2 ms, no slew limit: what the spool's lag costs the
continuous design). About two minutes on one core at the default size.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import pneumatic_suspension as ps
from pneumatic_suspension.sweeps import expand_sweep, load_sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY_1KHZ = ROOT / "src" / "pneumatic_suspension" / "data" / "robustness_real.toml"
STUDY_10KHZ = ROOT / "examples" / "sweeps" / "robustness_real_10khz.toml"

LQR_CONTINUOUS = {"name": "lqr", "sampled_design": False}
LQR_SAMPLED = {"name": "lqr", "sampled_design": True}
#: the valve with a 0.2 ms spool lag and no slew limit (the real one: 5 ms, 200 /s)
FAST_SPOOL = {"actuator.spool_time_constant": 2.0e-4, "actuator.spool_slew_rate": None}
#: timing label -> (study file, scenario changes, label -> controller table)
TIMINGS: dict[str, tuple[Path, dict[str, Any], dict[str, dict[str, Any]]]] = {
    "1 kHz + delay": (STUDY_1KHZ, {}, {
        "skyhook": {"name": "skyhook"},
        "saturation_aware": {"name": "saturation_aware"},
        "lqr (default: sampled)": {"name": "lqr"},
        "lqr continuous": LQR_CONTINUOUS,
    }),
    "10 kHz": (STUDY_10KHZ, {}, {
        "skyhook": {"name": "skyhook"},
        "saturation_aware": {"name": "saturation_aware"},
        "lqr (default: continuous)": {"name": "lqr"},
        "lqr sampled": LQR_SAMPLED,
    }),
    "1 kHz, no delay": (STUDY_1KHZ, {"simulation.command_delay": 0}, {
        "lqr sampled": LQR_SAMPLED,
        "lqr continuous": LQR_CONTINUOUS,
    }),
    "1 kHz + delay, ideal sensors": (STUDY_1KHZ, {"sensors": {}}, {
        "lqr (default: sampled)": {"name": "lqr"},
        "lqr continuous": LQR_CONTINUOUS,
    }),
    "10 kHz, ideal sensors": (STUDY_10KHZ, {"sensors": {}}, {
        "lqr (default: continuous)": {"name": "lqr"},
    }),
    # the hypothesis: a valve without the spool's lag costs the continuous design little
    "1 kHz + delay, near-instant spool": (STUDY_1KHZ, FAST_SPOOL, {
        "lqr (default: sampled)": {"name": "lqr"},
        "lqr continuous": LQR_CONTINUOUS,
    }),
    "10 kHz, near-instant spool": (STUDY_10KHZ, FAST_SPOOL, {
        "lqr (default: continuous)": {"name": "lqr"},
    }),
}  # fmt: skip


def scenarios(path: Path, grid: dict[str, list[Any]], duration: float) -> list[dict[str, Any]]:
    """The study's scenarios on the reduced ``grid`` (one controller: passive), as its
    sweep expands them (the derived road seeds)."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["grid"] = {"controller": ["passive"], **grid}
    data["base_scenario"]["simulation"]["duration"] = duration
    plan = expand_sweep(load_sweep(data, root=path.parent))
    return [plan.scenario_dict(i) for i in range(plan.n_scenarios)]


def steady_rms(sc: dict[str, Any], changes: dict[str, Any], ctrl: dict[str, Any]) -> float:
    s = ps.load_scenario(copy.deepcopy(sc)).with_updates({**changes, "controller": ctrl})
    r = ps.simulate(s, record_every=0, on_error="return")
    if r.status != "ok":
        return math.nan
    return float(r.online_metrics["steady"]["rms_acc_weighted"])


def run(duration: float, grid: dict[str, list[Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"duration_s": duration, "grid": grid, "timings": {}}
    for timing, (path, changes, variants) in TIMINGS.items():
        cases = scenarios(path, grid, duration)
        passive = [steady_rms(sc, changes, {"name": "passive"}) for sc in cases]
        table: dict[str, Any] = {}
        for label, ctrl in variants.items():
            ratios = [
                steady_rms(sc, changes, ctrl) / p for sc, p in zip(cases, passive, strict=True)
            ]
            ok = [x for x in ratios if math.isfinite(x)]
            by_class: dict[str, list[float]] = {}
            for sc, x in zip(cases, ratios, strict=True):
                by_class.setdefault(sc["road"]["road_class"], []).append(x)
            table[label] = {
                "failed": len(ratios) - len(ok),
                "ratio_mean": sum(ok) / len(ok) if ok else math.nan,
                "ratio_worst": max(ok) if ok else math.nan,
                "by_class": {c: sum(v) / len(v) for c, v in by_class.items()},
            }
        out["timings"][timing] = table
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=6.0, help="run length (s)")
    ap.add_argument("--masses", nargs="+", type=float, default=[400.0, 550.0, 700.0])
    ap.add_argument("--classes", nargs="+", default=["A", "B", "C", "D"])
    ap.add_argument("--speeds", nargs="+", type=float, default=[10.0, 20.0, 30.0])
    args = ap.parse_args()
    grid = {
        "plant.sprung_mass": args.masses,
        "road.road_class": args.classes,
        "road.speed": args.speeds,
    }
    res = run(args.duration, grid)
    for timing, table in res["timings"].items():
        print(f"\n{timing}: ratio to passive ({args.duration:g} s runs)")
        print("| controller | failed | mean | worst | " + " | ".join(args.classes) + " |")
        print("|---|---:|---:|---:|" + "---:|" * len(args.classes))
        for label, row in table.items():
            cls = " | ".join(f"{row['by_class'][c]:.3f}" for c in args.classes)
            print(
                f"| {label} | {row['failed']} | {row['ratio_mean']:.3f} | "
                f"{row['ratio_worst']:.3f} | {cls} |"
            )
    print(json.dumps({"lqr_rate": res}, allow_nan=True))


if __name__ == "__main__":
    main()
