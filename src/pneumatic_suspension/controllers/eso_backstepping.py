"""ESO backstepping with prescribed performance (paper section 3.3, eqs. 28-46).

Measured: the body displacement x1 and the wheel states x3, x4 (and, only with
``use_wheel_acceleration = true``, the wheel acceleration, for the term of the exact
derivatives that eq. 41 leaves out; off by default); the body velocity x2, the acceleration state
x5 and the lumped disturbance x6 come from the extended state observer (eq. 24). The
nominal model term f1 is compensated with the observer's estimates (eq. 40).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from .._compiling import inlined
from ..vehicles.interface import CornerParameters
from ._law import (
    LAW_PARAMETERS,
    LawConfig,
    law_voltage,
    nominal_f1,
    nominal_f1_rate,
    virtual_control,
)
from .interface import Y, register_controller
from .observer import ObserverSettings, eso_rhs, observer_initial_state, observer_step
from .ppf import PrescribedPerformance

# observer bandwidth (rad/s), first-order hold (1/0), wheel states measured (1/0)
OBSERVER_PARAMETERS = ("observer_bandwidth", "first_order_hold", "wheels_measured")


class FunnelConfig(LawConfig):
    """A law with the prescribed-performance funnel and the extended state observer."""

    measures: ClassVar[tuple[str, ...]] = ("z_s", "z_u", "z_u_dot", "z_u_ddot")
    margin_diagnostic: ClassVar[str | None] = "ppf_margin"
    parameter_names: ClassVar[tuple[str, ...]] = (*LAW_PARAMETERS, *OBSERVER_PARAMETERS)

    ppf: PrescribedPerformance = Field(default_factory=PrescribedPerformance)
    observer: ObserverSettings = Field(default_factory=ObserverSettings)
    wheel_states: Literal["measured", "unmeasured"] = Field(
        "measured",
        description="measured: x3, x4 (wheel displacement, velocity) are measured and used "
        "in f1, f2, g; unmeasured: only x1 is, the nominal model takes x3 = x4 = 0 and the "
        "observer absorbs the wheel's effect",
    )

    nominal_damper_coefficient: float | None = Field(
        None,
        gt=0.0,
        le=1.0e6,
        description="damper coefficient the design assumes (N s/m; a worn damper the "
        "design does not know: the car's plant.damper_coefficient below it); unset: the "
        "car's",
    )

    def designed_corner(self, plant: CornerParameters) -> CornerParameters:
        """The corner as the design knows it: with ``nominal_damper_coefficient``, that
        damper instead of the car's."""
        if self.nominal_damper_coefficient is None:
            return plant
        return dataclasses.replace(plant, damper_coefficient=self.nominal_damper_coefficient)

    def measurements(self) -> tuple[str, ...]:
        """x1; x3, x4 if the wheel states are measured (and x4' with
        ``use_wheel_acceleration``)."""
        if self.wheel_states == "unmeasured":
            return ("z_s",)
        return ("z_s", "z_u", "z_u_dot", *(("z_u_ddot",) if self.use_wheel_acceleration else ()))

    def funnel(self) -> PrescribedPerformance:
        return self.ppf

    def parameters(
        self, plant: CornerParameters, sample_period: float, voltage_limit: float
    ) -> dict[str, Any]:
        """The law's, then the observer's bandwidth, hold and wheel-measurement flags."""
        w0, first_order = self.observer.pack()
        return {
            **super().parameters(self.designed_corner(plant), sample_period, voltage_limit),
            "observer_bandwidth": w0,
            "first_order_hold": first_order,
            "wheels_measured": 1.0 if self.wheel_states == "measured" else 0.0,
        }

    def check_initial(self, y0: npt.NDArray[np.float64]) -> None:
        self.ppf.check_initial(float(y0[Y.z_s]), 0.0)

    def initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """xhat(0) = (measured x1, 0, 0, 0) and the held samples (paper-notes); an
        unmeasured wheel velocity is held as 0, as the observer sees it."""
        if self.wheel_states == "unmeasured":
            y0 = np.where(np.isnan(y0), 0.0, y0)
        return observer_initial_state(y0)


class EsoBacksteppingConfig(FunnelConfig):
    """ESO backstepping with PPF (Table 2 "ESO": k1 = 100, k2 = 20, k3 = 5, w0 = 150)."""

    name: Literal["eso_backstepping"] = "eso_backstepping"


P = FunnelConfig.P


@inlined
def observer_front(t, y, state, p, diag):
    """What the observer-based controllers share before their compensation term:
    the measured x1, x3, x4 (and x4'), the estimates ``xh``, their derivatives ``d``
    and alpha1 (eq. 33) along ``(x1, xhat2, xhat2')``."""
    y1 = y[Y.z_s]
    if p[P.wheels_measured] != 0.0:
        x3 = y[Y.z_u]
        x4 = y[Y.z_u_dot]
        x4d = y[Y.z_u_ddot] if p[P.use_wheel_acceleration] != 0.0 else 0.0
    else:  # only the body displacement is measured: the nominal model sees a still wheel
        x3 = 0.0
        x4 = 0.0
        x4d = 0.0
    xh = (state[0], state[1], state[2], state[3])
    d = eso_rhs(xh, y1, x3, x4, 0.0, p[P.observer_bandwidth], p)  # xhat1', xhat2': no u
    alpha1, z1zeta, status = virtual_control(t, y1, xh[1], d[1], p, diag)
    return y1, x3, x4, x4d, xh, d, alpha1, z1zeta, status


@inlined
def observer_voltage(alpha1, z1zeta, y1, x3, x4, xh, d, comp, comp_dot, state, p, h, diag):
    """Eq. (46) with the estimates, then the observer's step to the next sample."""
    x = (xh[0], xh[1], x3, x4, xh[2], xh[3])
    u = law_voltage(alpha1, z1zeta, x, d[1], comp, comp_dot, p, diag)
    observer_step(state, y1, x3, x4, u, p[P.observer_bandwidth], p[P.first_order_hold], p, h)
    return u


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def eso_backstepping_step(t, y, state, p, sample_period, diag):
    y1, x3, x4, x4d, xh, d, alpha1, z1zeta, status = observer_front(t, y, state, p, diag)
    if status != 0:
        return math.nan, status
    f1 = nominal_f1(p, xh[0], xh[1], x3, x4)  # f1 hat of eq. (40)
    f1_dot = nominal_f1_rate(p, d[0], d[1], x4, x4d)
    h = sample_period
    u = observer_voltage(alpha1, z1zeta, y1, x3, x4, xh, d, f1, f1_dot, state, p, h, diag)
    return u, 0


register_controller(EsoBacksteppingConfig, step=eso_backstepping_step)
