"""What the paper's parts add, measured (issue 18.5): ablations of ``saturation_aware``
and the paper's ``proposed`` against ``eso_backstepping`` in the realistic study's car
(the real valve, noisy sensors, 1 kHz with a one-sample delay), under the conditions
where an observer or a learned model should help.

    python scripts/ablations_real.py [--duration S] [--classes C ...] [--speed M_S]

Every run uses the realistic study's base scenario (``robustness_real.toml``: its
actuator, sensors, ECU timing and metrics window) with the road, the condition and the
controller below; each ratio is the weighted RMS body acceleration (eq. 98, steady
window) over passive's on the same road and condition. Prints one table per road class
(the ratio, ``fail`` for a run that stopped), then a JSON line with every figure.

Conditions (the designs are always for the nominal 550 kg car with a new damper):

* ``nominal``: the 550 kg car;
* ``heavy load``, ``light load``: 700 kg and 400 kg on it (the design's mass 550 kg);
* ``load moving``: the mass varying as 550 + 120 sin(2 pi 0.25 t) kg (a load shifting);
* ``load transfer``: a braking-then-cornering body force profile, +1.5 m/s^2 from 2.5
  to 4.3 s then -1 m/s^2 from 4.6 to 5.9 s (the corner's share of the pitch and roll
  load transfer, ``disturbances.body``);
* ``supply drift``: the supply decaying from 8 bar towards the atmosphere from 2 s with
  a 10 s time constant (5.7 bar abs at 6 s; ``faults`` ``supply_lost``);
* ``worn damper``: the car's damper at half its coefficient, the designs not told
  (``nominal_damper_coefficient``).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import pneumatic_suspension as ps
from pneumatic_suspension.sweeps import expand_sweep, load_sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "src" / "pneumatic_suspension" / "data" / "robustness_real.toml"

#: label -> the controller table (a funnel design also gets the worn damper's nominal)
VARIANTS: dict[str, dict[str, Any]] = {
    "passive": {"name": "passive"},
    "saturation_aware": {"name": "saturation_aware"},
    "sa ESO weighted": {"name": "saturation_aware", "x6_weight": 1.0},
    "sa no ESO": {"name": "saturation_aware", "use_eso": False},
    "sa no network": {"name": "saturation_aware", "use_network": False},
    "sa no funnel": {"name": "saturation_aware", "use_funnel": False},
    "sa ESO weighted, no funnel": {
        "name": "saturation_aware",
        "x6_weight": 1.0,
        "use_funnel": False,
    },  # fmt: skip
    "proposed": {"name": "proposed"},
    "eso_backstepping": {"name": "eso_backstepping"},
    # the paper's two through their funnel violations (the transform saturated just
    # inside it), so that their rides compare where the stop mode ends the runs
    "proposed, continue": {"name": "proposed", "ppf": {"on_violation": "continue"}},
    "eso_backstepping, continue": {
        "name": "eso_backstepping",
        "ppf": {"on_violation": "continue"},
    },  # fmt: skip
}
FUNNEL = ("saturation_aware", "proposed", "eso_backstepping")


def ramp(t: float, start: float, length: float) -> float:
    """0 before ``start``, 1 after ``start + length`` (s), a half-cosine between."""
    x = min(max((t - start) / length, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * x)


def load_transfer(t: float) -> float:
    """The body force profile (m/s^2) of braking (+1.5 from 2.5 s to 4.3 s) then
    cornering (-1 from 4.6 s to 5.9 s), half-cosine ramps of 0.3 s."""
    brake = ramp(t, 2.5, 0.3) - ramp(t, 4.0, 0.3)
    corner = ramp(t, 4.6, 0.3) - ramp(t, 5.6, 0.3)
    return 1.5 * brake - 1.0 * corner


#: tabulated every 20 ms (the disturbance's cubic spline then follows the ramps)
LOAD_TRANSFER = {
    "type": "series",
    "t": [0.02 * i for i in range(601)],
    "values": [load_transfer(0.02 * i) for i in range(601)],
}


def conditions(damper: float) -> dict[str, tuple[dict[str, Any], dict[str, Any]]]:
    """label -> (scenario updates, updates of a funnel design's controller)."""
    return {
        "nominal": ({}, {}),
        "heavy load": ({"plant.sprung_mass": 700.0}, {}),
        "light load": ({"plant.sprung_mass": 400.0}, {}),
        "load moving": (
            {
                "disturbances.mass_variation": {
                    "type": "sine",
                    "amplitude": 120.0,
                    "frequency": 0.25,
                }
            },
            {},
        ),  # fmt: skip
        "load transfer": ({"disturbances.body": LOAD_TRANSFER}, {}),
        "supply drift": (
            {"faults": [{"type": "supply_lost", "time": 2.0, "decay_time": 10.0}]},
            {},
        ),
        "worn damper": (
            {"plant.damper_coefficient": 0.5 * damper},
            {"nominal_damper_coefficient": damper},
        ),
    }


def run(duration: float, classes: list[str], speed: float) -> dict[str, Any]:
    base = expand_sweep(load_sweep(STUDY)).scenario_dict(0)
    base["simulation"]["duration"] = duration
    base["plant"]["sprung_mass"] = 550.0  # the designs' nominal car
    damper = ps.load_scenario(base).plant.damper_coefficient
    out: dict[str, Any] = {"duration_s": duration, "speed_m_s": speed, "classes": {}}
    for cls in classes:
        table: dict[str, dict[str, Any]] = {}
        for cond, (updates, ctrl_updates) in conditions(damper).items():
            acc: dict[str, float] = {}
            for label, ctrl in VARIANTS.items():
                ctrl = {**ctrl, **(ctrl_updates if ctrl["name"] in FUNNEL else {})}
                sc = ps.load_scenario(base).with_updates(
                    {"road.road_class": cls, "road.speed": speed, "controller": ctrl, **updates}
                )
                r = ps.simulate(sc, record_every=0, on_error="return")
                steady = r.online_metrics.get("steady", {})
                ok = r.status == "ok"
                acc[label] = float(steady["rms_acc_weighted"]) if ok else math.nan
            ref = acc["passive"]
            table[cond] = {k: v / ref for k, v in acc.items() if k != "passive"}
            table[cond]["passive (m/s^2)"] = ref
        out["classes"][cls] = table
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=8.0, help="run length (s)")
    ap.add_argument("--classes", nargs="+", default=["B", "C"], help="ISO 8608 classes")
    ap.add_argument("--speed", type=float, default=20.0, help="speed (m/s)")
    args = ap.parse_args()
    res = run(args.duration, args.classes, args.speed)
    for cls, table in res["classes"].items():
        labels = [k for k in VARIANTS if k != "passive"]
        print(f"\nclass {cls}, {args.speed:g} m/s, {args.duration:g} s: ratio to passive")
        print("| condition | passive (m/s^2) | " + " | ".join(labels) + " |")
        print("|---|" + "---:|" * (len(labels) + 1))
        for cond, row in table.items():
            cells = ["fail" if not math.isfinite(row[k]) else f"{row[k]:.3f}" for k in labels]
            print(f"| {cond} | {row['passive (m/s^2)']:.3f} | " + " | ".join(cells) + " |")
    print(json.dumps({"ablations_real": res}, allow_nan=True))


if __name__ == "__main__":
    main()
