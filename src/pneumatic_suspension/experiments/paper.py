"""The paper's simulation study (section 4): scenario preset and reproduction."""

from __future__ import annotations

import math
from typing import Any

from ..parameters import PAPER_BELLOW_STIFFNESS, PAPER_VALVE_GAIN

PAPER_CONTROLLERS = ("passive", "backstepping", "eso_backstepping", "proposed")

# Gaps the paper leaves, filled as docs/paper-notes.md explains.
PAPER_BODY_DISTURBANCE = {"type": "sine", "amplitude": 0.1, "frequency": 1.0}  # m/s^2
PAPER_PRESSURE_DISTURBANCE = {"type": "sine", "amplitude": 2000.0, "frequency": 0.5,
                              "offset": 1000.0}  # Pa/s  # fmt: skip


def controller_dict(name: str) -> dict[str, Any]:
    """Table 2 for one controller."""
    base: dict[str, Any] = {"name": name, "nominal_sprung_mass": 550.0}
    if name == "passive":
        return base
    base.update(k1=100.0, k2=20.0, k3=5.0)
    if name == "backstepping":
        return base
    base["ppf"] = {"rho_0": 0.058, "rho_inf": 0.0029, "phi": 1.5, "kappa_lower": 0.98,
                   "kappa_upper": 0.98}  # fmt: skip
    base["observer"] = {"observer_bandwidth": 150.0}
    if name == "eso_backstepping":
        return base
    if name == "proposed":
        base["network"] = {"n_nodes": 21, "centre_min": -2.0, "centre_max": 2.0,
                           "width": 0.01, "learning_rate": 50.0, "leakage": 30.0}  # fmt: skip
        return base
    raise ValueError(f"no paper preset for controller {name!r}; valid: {PAPER_CONTROLLERS}")


def paper_scenario_dict(controller: str = "proposed") -> dict[str, Any]:
    """Section 4.1 as a scenario dict (Table 1, sine road, initial state, Table 2)."""
    return {
        "name": "paper",
        "description": "Section 4.1 of the paper: Table 1 plant, 0.02 sin(4 pi t) road, "
        "x1(0) = 0.05 m, P_as(0) = 0.5e5 Pa, m_s = 550 + 100 sin(pi t) kg.",
        "plant": {
            "sprung_mass": 550.0, "unsprung_mass": 60.0, "spring_stiffness": 16000.0,
            "damper_coefficient": 2300.0, "tire_stiffness": 145000.0, "tire_damping": 1100.0,
            "rattle_space": 0.04, "air_spring_height": 0.18, "gas_constant": 287.5,
            "effective_area": 0.0047, "polytropic_index": 1.4, "gas_temperature": 293.15,
            "valve_gain": PAPER_VALVE_GAIN, "bellow_stiffness": PAPER_BELLOW_STIFFNESS,
        },  # fmt: skip
        "road": {"type": "sine", "amplitude": 0.02, "frequency": 2.0},
        "disturbances": {
            "mass_variation": {"type": "sine", "amplitude": 100.0, "frequency": 0.5},
            "body": dict(PAPER_BODY_DISTURBANCE),
            "pressure": dict(PAPER_PRESSURE_DISTURBANCE),
        },
        "controller": controller_dict(controller),
        "initial_state": {"z_s": 0.05, "z_s_dot": 0.0, "z_u": 0.0, "z_u_dot": 0.0,
                          "p_as": 5.0e4},  # fmt: skip
        "simulation": {"duration": 10.0, "dt": 1.0e-4, "record_every": 1},
        "metrics": {"steady_start": 2.0, "settling_band": 0.0029},
    }


_ = math
