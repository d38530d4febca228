"""Measure the effect of each gap the paper leaves (the figures in docs/paper-notes.md).

Runs the paper scenario with one documented choice changed at a time and prints, per
controller, whether the run completed and its main metrics. Usage:

    .venv/bin/python scripts/paper_variants.py [--duration 10]
"""

from __future__ import annotations

import argparse
import json
import math

from pneumatic_suspension import paper_scenario, run_scenario

VARIANTS: dict[str, dict[str, object]] = {
    "paper preset": {},
    "no disturbances (d = p = 0)": {
        "disturbances.body": {"type": "zero"},
        "disturbances.pressure": {"type": "zero"},
    },
    "k_ap = 0": {"plant.bellow_stiffness": 0.0},
    "valve gain 1e-3 kg/(s V)": {"plant.valve_gain": 1.0e-3},
    "valve gain 4e-3 kg/(s V)": {"plant.valve_gain": 4.0e-3},
    "RBF width 0.2": {"controller.network.width": 0.2},
    "RBF width 1.0": {"controller.network.width": 1.0},
    "wheel acceleration in derivatives": {"controller.use_wheel_acceleration": True},
    "eq. 46 as printed (alpha2c_dot only)": {"controller.full_alpha2_dot": False},
    "valve limit 10 V": {"actuator.voltage_limit": 10.0},
    "no tire lift-off cap": {"plant.tire_liftoff": False},
    "mass change also changes weight": {"plant.load_weight_change": True},
    "constant mass 550 kg": {"disturbances.mass_variation": {"type": "zero"}},
    "constant mass 450 kg": {
        "disturbances.mass_variation": {"type": "zero"},
        "plant.sprung_mass": 450.0,
    },
    "constant mass 450 kg, eq. 46 as printed": {
        "disturbances.mass_variation": {"type": "zero"},
        "plant.sprung_mass": 450.0,
        "controller.full_alpha2_dot": False,
    },
}
CONTROLLERS = ("backstepping", "eso_backstepping", "proposed")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    rows = []
    header = (
        f"{'variant':36s} {'controller':17s} {'status':8s} {'rms_acc':>8s} "
        f"{'steady':>8s} {'max|u|':>8s} {'steady|u|':>9s} {'e1 settle':>9s} "
        f"{'margin mm':>9s}"
    )
    print(header)
    for label, changes in VARIANTS.items():
        for ctrl in CONTROLLERS:
            upd = {
                k: v
                for k, v in changes.items()
                if not (k.startswith("controller.network") and ctrl != "proposed")
            }
            if label.startswith("RBF") and ctrl != "proposed":
                continue
            sc = paper_scenario(ctrl).with_updates({"simulation.duration": args.duration, **upd})
            r = run_scenario(sc, on_error="return", record=False)
            full = r.online_metrics["full"]
            steady = r.online_metrics.get("steady", {})
            row = {
                "variant": label,
                "controller": ctrl,
                "status": r.status,
                "stop_time": r.stop_time,
                "rms_acc": full.get("rms_acc", math.nan),
                "steady_rms_acc": steady.get("rms_acc", math.nan),
                "max_abs_u": full.get("max_abs_u", math.nan),
                "steady_max_abs_u": steady.get("max_abs_u", math.nan),
                "e1_settling_time": full.get("settling_time", math.nan),
                "ppf_min_margin_mm": 1000 * full.get("ppf_min_margin", math.nan),
            }
            rows.append(row)
            status = r.status if r.completed else f"{r.status}@{r.stop_time:.2f}"
            print(
                f"{label:36s} {ctrl:17s} {status:8s} {row['rms_acc']:8.4f} "
                f"{row['steady_rms_acc']:8.4f} {row['max_abs_u']:8.1f} "
                f"{row['steady_max_abs_u']:9.2f} {row['e1_settling_time']:9.3f} "
                f"{row['ppf_min_margin_mm']:9.3f}"
            )
    print(json.dumps(rows, default=float))


if __name__ == "__main__":
    main()
