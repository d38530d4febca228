"""Traditional backstepping: no funnel, no observer, the nominal model (paper Table 2).

It measures the full state (body and wheel displacement and velocity, the air-spring
pressure, and the wheel acceleration), so it needs no observer; it knows only the
nominal sprung mass and neither k_ap nor the disturbances. Without a funnel the error
transformation is the identity: ``z1 = e1``, ``alpha1 = -k1 z1``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

from numba import njit

from ._law import LawConfig, law_voltage, nominal_f1, nominal_f1_rate, virtual_control
from .interface import Y, register_controller

FULL_STATE = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")


class BacksteppingConfig(LawConfig):
    """Traditional backstepping (section 4, "Backstepping": k1 = 100, k2 = 20, k3 = 5)."""

    name: Literal["backstepping"] = "backstepping"
    measures: ClassVar[tuple[str, ...]] = (*FULL_STATE, "z_u_ddot")

    def measurements(self) -> tuple[str, ...]:
        """The full state; the wheel acceleration only with ``use_wheel_acceleration``."""
        return (*FULL_STATE, "z_u_ddot") if self.use_wheel_acceleration else FULL_STATE


P = BacksteppingConfig.P


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def backstepping_step(t, y, state, p, sample_period, diag):
    x1 = y[Y.z_s]
    x2 = y[Y.z_s_dot]
    x3 = y[Y.z_u]
    x4 = y[Y.z_u_dot]
    x4d = y[Y.z_u_ddot] if p[P.use_wheel_acceleration] != 0.0 else 0.0
    x5 = p[P.effective_area] * y[Y.p_as] / p[P.nominal_mass]  # eq. (9), the nominal mass
    f1 = nominal_f1(p, x1, x2, x3, x4)
    a = x5 + f1  # the nominal model's body acceleration
    alpha1, z1zeta, status = virtual_control(t, x1, x2, a, p, diag)
    if status != 0:
        return math.nan, status
    f1_dot = nominal_f1_rate(p, x2, a, x4, x4d)
    u = law_voltage(alpha1, z1zeta, (x1, x2, x3, x4, x5, 0.0), a, f1, f1_dot, p, diag)
    return u, 0


register_controller(BacksteppingConfig, step=backstepping_step)
