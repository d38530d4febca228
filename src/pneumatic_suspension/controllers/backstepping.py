"""Traditional backstepping: no funnel, no observer, the nominal model (paper Table 2).

It measures the full state (body and wheel displacement and velocity, the air-spring
pressure, and the wheel acceleration), so it needs no observer; it knows only the
nominal sprung mass and neither k_ap nor the disturbances. Without a funnel the error
transformation is the identity: ``z1 = e1``, ``alpha1 = -k1 z1``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
from numba import njit

from ..parameters import QuarterCarParameters
from ._base import (
    STEP_SIGNATURE,
    Y_PAS,
    Y_ZS,
    Y_ZS_DOT,
    Y_ZU,
    Y_ZU_DDOT,
    Y_ZU_DOT,
    CompiledController,
    register_controller,
)
from ._law import (
    D_XHAT1,
    D_XHAT2,
    D_XHAT5,
    D_XHAT6,
    DIAGNOSTICS,
    P_AREA,
    P_MASS,
    P_USE_WHEEL_ACC,
    STATUS_MESSAGES,
    LawConfig,
    backstepping_voltage,
    nominal_f1,
    nominal_f1_rate,
    nominal_f2,
    nominal_g,
    virtual_control,
)


@njit(STEP_SIGNATURE, cache=True)
def backstepping_step(t, y, state, p, sample_period, diag):
    x1 = y[Y_ZS]
    x2 = y[Y_ZS_DOT]
    x3 = y[Y_ZU]
    x4 = y[Y_ZU_DOT]
    x4d = y[Y_ZU_DDOT] if p[P_USE_WHEEL_ACC] != 0.0 else 0.0
    x5 = p[P_AREA] * y[Y_PAS] / p[P_MASS]  # eq. (9) with the nominal mass
    f1 = nominal_f1(p, x1, x2, x3, x4)
    a = x5 + f1  # the nominal model's body acceleration
    alpha1, z1zeta, status = virtual_control(t, x1, x2, a, p, diag)
    if status != 0:
        return math.nan, status
    f1_dot = nominal_f1_rate(p, x2, a, x4, x4d)
    f2 = nominal_f2(p, x1, x2, x3, x4, x5)
    g = nominal_g(p, x1, x3)
    u = backstepping_voltage(alpha1, z1zeta, x2, a, x5, 0.0, f2, g, f1, f1_dot, p, diag)
    diag[D_XHAT1] = x1
    diag[D_XHAT2] = x2
    diag[D_XHAT5] = x5
    diag[D_XHAT6] = 0.0
    return u, 0


@register_controller
class BacksteppingConfig(LawConfig):
    """Traditional backstepping (section 4, "Backstepping": k1 = 100, k2 = 20, k3 = 5)."""

    name: Literal["backstepping"] = "backstepping"

    def build(
        self,
        plant: QuarterCarParameters,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        return CompiledController(
            name=self.name,
            step=backstepping_step,
            params=self.law_params(plant, None, voltage_limit),
            initial_state=np.zeros(1),
            diagnostic_names=DIAGNOSTICS,
            status_messages=STATUS_MESSAGES,
        )
