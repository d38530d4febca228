"""ESO backstepping with prescribed performance (paper section 3.3, eqs. 28-46).

Measured: the body displacement x1 and the wheel states x3, x4 (and, only with
``use_wheel_acceleration = true``, the wheel acceleration, for the term of the exact
derivatives that eq. 41 leaves out; off by default); the body velocity x2, the acceleration state
x5 and the lumped disturbance x6 come from the extended state observer (eq. 24). The
nominal model term f1 is compensated with the observer's estimates (eq. 40).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..observer import ObserverSettings, eso_rhs, observer_initial_state, observer_step
from ..parameters import QuarterCarParameters
from ._base import (
    STEP_SIGNATURE,
    Y_ZS,
    Y_ZU,
    Y_ZU_DDOT,
    Y_ZU_DOT,
    CompiledController,
    register_controller,
)
from ._law import (
    D_MARGIN,
    D_XHAT1,
    D_XHAT2,
    D_XHAT5,
    D_XHAT6,
    DIAGNOSTICS,
    N_LAW_PARAMS,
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
from .ppf import PrescribedPerformance

# observer bandwidth, first-order hold (1/0), wheel states measured (1/0)
P_W0, P_HOLD, P_WHEELS = N_LAW_PARAMS, N_LAW_PARAMS + 1, N_LAW_PARAMS + 2


@njit(cache=True, inline="always")
def observer_front(t, y, state, p, diag):
    """What the observer-based controllers share before their compensation term:
    the measured x1, x3, x4 (and x4'), the estimates ``xh``, their derivatives ``d``
    and alpha1 (eq. 33) along ``(x1, xhat2, xhat2')``."""
    y1 = y[Y_ZS]
    if p[P_WHEELS] != 0.0:
        x3 = y[Y_ZU]
        x4 = y[Y_ZU_DOT]
        x4d = y[Y_ZU_DDOT] if p[P_USE_WHEEL_ACC] != 0.0 else 0.0
    else:  # only the body displacement is measured: the nominal model sees a still wheel
        x3 = 0.0
        x4 = 0.0
        x4d = 0.0
    xh = (state[0], state[1], state[2], state[3])
    d = eso_rhs(xh, y1, x3, x4, 0.0, p[P_W0], p)  # xhat1', xhat2' do not depend on u
    alpha1, z1zeta, status = virtual_control(t, y1, xh[1], d[1], p, diag)
    return y1, x3, x4, x4d, xh, d, alpha1, z1zeta, status


@njit(cache=True, inline="always")
def observer_voltage(alpha1, z1zeta, y1, x3, x4, xh, d, comp, comp_dot, state, p, h, diag):
    """Eq. (46) with the estimates, then the observer's step to the next sample."""
    f2 = nominal_f2(p, xh[0], xh[1], x3, x4, xh[2])
    g = nominal_g(p, xh[0], x3)
    u = backstepping_voltage(
        alpha1, z1zeta, xh[1], d[1], xh[2], xh[3], f2, g, comp, comp_dot, p, diag
    )
    diag[D_XHAT1] = xh[0]
    diag[D_XHAT2] = xh[1]
    diag[D_XHAT5] = xh[2]
    diag[D_XHAT6] = xh[3]
    observer_step(state, y1, x3, x4, u, p[P_W0], p[P_HOLD], p, h)
    return u


@njit(STEP_SIGNATURE, cache=True)
def eso_backstepping_step(t, y, state, p, sample_period, diag):
    y1, x3, x4, x4d, xh, d, alpha1, z1zeta, status = observer_front(t, y, state, p, diag)
    if status != 0:
        return math.nan, status
    f1 = nominal_f1(p, xh[0], xh[1], x3, x4)  # f1 hat of eq. (40)
    f1_dot = nominal_f1_rate(p, d[0], d[1], x4, x4d)
    h = sample_period
    u = observer_voltage(alpha1, z1zeta, y1, x3, x4, xh, d, f1, f1_dot, state, p, h, diag)
    return u, 0


class FunnelConfig(LawConfig):
    """A law with the prescribed-performance funnel and the extended state observer."""

    ppf: PrescribedPerformance = Field(default_factory=PrescribedPerformance)
    observer: ObserverSettings = Field(default_factory=ObserverSettings)
    wheel_states: Literal["measured", "unmeasured"] = Field(
        "measured",
        description="measured: x3, x4 (wheel displacement, velocity) are measured and used "
        "in f1, f2, g; unmeasured: only x1 is, the nominal model takes x3 = x4 = 0 and the "
        "observer absorbs the wheel's effect",
    )

    def observer_params(self) -> list[float]:
        """Bandwidth, hold and wheel-measurement flags, packed after the law's."""
        return [*self.observer.pack(), 1.0 if self.wheel_states == "measured" else 0.0]

    def check_initial(self, y0: npt.NDArray[np.float64]) -> None:
        self.ppf.check_initial(float(y0[Y_ZS]), 0.0)

    def observer_initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """xhat(0) = (measured x1, 0, 0, 0) and the held samples (paper-notes)."""
        return observer_initial_state(y0)


@register_controller
class EsoBacksteppingConfig(FunnelConfig):
    """ESO backstepping with PPF (Table 2 "ESO": k1 = 100, k2 = 20, k3 = 5, w0 = 150)."""

    name: Literal["eso_backstepping"] = "eso_backstepping"

    def build(
        self,
        plant: QuarterCarParameters,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        params = np.append(self.law_params(plant, self.ppf, voltage_limit), self.observer_params())
        return CompiledController(
            name=self.name,
            step=eso_backstepping_step,
            params=params,
            initial_state=self.observer_initial_state(y0),
            diagnostic_names=DIAGNOSTICS,
            status_messages=STATUS_MESSAGES,
            margin_index=D_MARGIN,
        )
