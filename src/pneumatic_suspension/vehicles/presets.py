"""The half car's and the full car's parameter sets (``[vehicle] preset``); sources and
the choices made where they are silent: docs/paper-notes.md, "The half and the full car".
"""

from __future__ import annotations

from typing import Any

from ..paper_preset import PAPER_VALVE_GAIN

#: Table 1 of the paper: one of its corners (the quarter car without its sprung mass).
PAPER_CORNER: dict[str, float] = {
    "unsprung_mass": 60.0,
    "spring_stiffness": 16000.0,
    "damper_coefficient": 2300.0,
    "tire_stiffness": 145000.0,
    "tire_damping": 1100.0,
    "rattle_space": 0.04,
    "air_spring_height": 0.18,
    "effective_area": 0.0047,
    "valve_gain": PAPER_VALVE_GAIN,
}

# Set A of the reference note (Hindawi ISRN 2015, "Equivalent Air Spring Suspension Model",
# Table 2): body, geometry, wheels, springs, dampers, tyres. Chosen here (the set gives
# none): the CG height 0.5 m, the rattle space 0.08 m, the paper's bellow height, an air
# spring of 0.0092 m^2 (the front corners then sit at about 6 bar abs carrying their load,
# the rear at 3.8 bar), the valve gain scaled with that area from the paper's (the same
# pressure rate per volt), and anti-roll bars of 45 and 25 kN m/rad (about 4 deg/g of
# roll on the springs; 11.5 deg/g without).
_AREA = 0.0092
_PASSENGER_FRONT: dict[str, float] = {
    "unsprung_mass": 40.0,
    "spring_stiffness": 19960.0,
    "damper_coefficient": 1290.0,
    "tire_stiffness": 175500.0,
    "tire_damping": 14.6,
    "rattle_space": 0.08,
    "air_spring_height": 0.18,
    "effective_area": _AREA,
    "valve_gain": PAPER_VALVE_GAIN * _AREA / PAPER_CORNER["effective_area"],
}
_PASSENGER_REAR = {
    **_PASSENGER_FRONT,
    "unsprung_mass": 35.5,
    "spring_stiffness": 17500.0,
    "damper_coefficient": 1690.0,
}

_PAPER_MASS = 4 * 550.0  # four of the paper's corners
_PAPER_A = _PAPER_B = 1.4
_PAPER_TRACK = 1.5

FULL_CAR_PRESETS: dict[str, dict[str, Any]] = {
    "passenger_car": {
        "sprung_mass": 1460.0,
        "roll_inertia": 460.0,
        "pitch_inertia": 2460.0,
        "cg_to_front": 1.011,
        "cg_to_rear": 1.803,
        "track_front": 1.51,
        "track_rear": 1.51,
        "cg_height": 0.5,
        "front": {**_PASSENGER_FRONT, "anti_roll_stiffness": 45000.0},
        "rear": {**_PASSENGER_REAR, "anti_roll_stiffness": 25000.0},
    },
    "paper_car": {
        "sprung_mass": _PAPER_MASS,
        "roll_inertia": _PAPER_MASS * (0.5 * _PAPER_TRACK) ** 2,
        "pitch_inertia": _PAPER_MASS * _PAPER_A * _PAPER_B,
        "cg_to_front": _PAPER_A,
        "cg_to_rear": _PAPER_B,
        "track_front": _PAPER_TRACK,
        "track_rear": _PAPER_TRACK,
        "cg_height": 0.5,
        "front": dict(PAPER_CORNER),
        "rear": dict(PAPER_CORNER),
    },
}

#: The half car: one side of the full car (half its sprung mass and pitch inertia, one
#: corner per axle, no anti-roll bar).
HALF_CAR_PRESETS: dict[str, dict[str, Any]] = {
    name: {
        "sprung_mass": p["sprung_mass"] / 2.0,
        "pitch_inertia": p["pitch_inertia"] / 2.0,
        "cg_to_front": p["cg_to_front"],
        "cg_to_rear": p["cg_to_rear"],
        "cg_height": p["cg_height"],
        "front": {k: v for k, v in p["front"].items() if k != "anti_roll_stiffness"},
        "rear": {k: v for k, v in p["rear"].items() if k != "anti_roll_stiffness"},
    }
    for name, p in FULL_CAR_PRESETS.items()
}
