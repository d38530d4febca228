"""The paper's simulation set-up (section 4.1) as a preset: only what it changes.

The defaults of every field are the paper's Table 1 plant and Table 2 gains, driven over
the paper's road (0.02 sin(4 pi t) m) from rest (initial state zero, no disturbance, no
mass variation, no bellow stiffness). :data:`PAPER_PRESET` holds what section 4.1 adds to
that: its initial state, its sprung-mass variation and the values this project fills in
where the paper gives none (docs/paper-notes.md). A scenario starts from it with
``base = "paper"`` (or ``"paper:NAME"`` for the paper's set-up with controller ``NAME``).

This module is the bottom layer: it imports nothing from the package, so every other
module (configs, scenario, experiments) may read its numbers, each written once here.
"""

from __future__ import annotations

import copy
from typing import Any

# Gaps the paper leaves, filled as docs/paper-notes.md explains.
#: sigma_pc * q_as of eqs. (7)-(8), kg/(s V) (paper-notes "valve gain"); the default.
PAPER_VALVE_GAIN = 2.0e-3
#: the bellow's own stiffness k_ap of eq. (10), N/m (paper-notes "k_ap").
PAPER_BELLOW_STIFFNESS = 2000.0
#: d(t) on the body acceleration, m/s^2 (paper-notes "disturbances").
PAPER_BODY_DISTURBANCE: dict[str, Any] = {"type": "sine", "amplitude": 0.1, "frequency": 1.0}
#: p0 + p(t) on dP_as/dt, Pa/s (paper-notes "disturbances").
PAPER_PRESSURE_DISTURBANCE: dict[str, Any] = {
    "type": "sine",
    "amplitude": 2000.0,
    "frequency": 0.5,
    "offset": 1000.0,
}

#: rho_inf of the prescribed performance funnel, m (section 4.1, eq. 16); also the band
#: the settling time of e1 is measured in.
PAPER_RHO_INF = 0.0029
#: start of the "steady" window, s (past the initial transient of section 4.1's runs).
PAPER_STEADY_START = 2.0

#: the four controllers of the paper's comparison (section 4).
PAPER_CONTROLLERS = ("passive", "backstepping", "eso_backstepping", "proposed")

#: Section 4.1, minus what the defaults already are.
PAPER_PRESET: dict[str, Any] = {
    "name": "paper",
    "description": "Section 4.1 of the paper: Table 1 plant, 0.02 sin(4 pi t) road, "
    "x1(0) = 0.05 m, P_as(0) = 0.5e5 Pa, m_s = 550 + 100 sin(pi t) kg.",
    "plant": {"bellow_stiffness": PAPER_BELLOW_STIFFNESS},
    "disturbances": {
        "mass_variation": {"type": "sine", "amplitude": 100.0, "frequency": 0.5},  # kg
        "body": PAPER_BODY_DISTURBANCE,
        "pressure": PAPER_PRESSURE_DISTURBANCE,
    },
    # x1(0) = 0.05 m; x5(0) = 0.5e5 read as the pressure P_as(0) (paper-notes "x5(0)")
    "initial_state": {"z_s": 0.05, "p_as": 5.0e4},
}


def paper_preset(controller: str | None = None) -> dict[str, Any]:
    """A fresh copy of :data:`PAPER_PRESET`, with ``controller`` (a registered name,
    at its defaults: Table 2 for the paper's four) if given."""
    data = copy.deepcopy(PAPER_PRESET)
    if controller is not None:
        data["controller"] = {"name": controller}
    return data
