"""The linear extended state observer of the paper (section 3.2, eqs. 22-27).

It estimates ``[x1, x2, x5, x6]`` (body displacement, body velocity, the acceleration
state ``x5 = A P/m`` and the lumped pressure disturbance ``x6``) from the measured body
displacement, driven by the *nominal* model f1, f2, g (eq. 23) and the valve voltage::

    e = y1 - xhat1
    xhat1' = xhat2 + 4 w0 e
    xhat2' = xhat5 + f1(xhat1, xhat2) + 6 w0^2 e
    xhat5' = xhat6 + f2(xhat1, xhat2, xhat5) + g(xhat1) u + 4 w0^3 e
    xhat6' = w0^4 e                                                   (eq. 24)

The wheel states x3, x4 inside f1, f2, g are measured (see docs/paper-notes.md,
"measured signals"). Between controller samples the inputs are held (zero-order hold)
and the observer is advanced by one classical RK4 step of the sample period, with the
measurements extrapolated linearly from the last two samples (first-order hold;
``measurement_hold = "zero_order"`` holds them instead).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from .._compiling import inlined
from ._law import nominal_f1, nominal_f2, nominal_g

N_OBSERVER = 4


class ObserverSettings(BaseModel):
    """ESO tuning: the bandwidth w0 (rad/s) places all four poles at -w0."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    observer_bandwidth: float = Field(150.0, gt=0.0, le=1.0e5, description="w0 (rad/s)")
    measurement_hold: Literal["first_order", "zero_order"] = Field(
        "first_order",
        description="how the sampled observer sees the measurements between samples",
    )

    def pack(self) -> list[float]:
        return [self.observer_bandwidth, 1.0 if self.measurement_hold == "first_order" else 0.0]


N_HELD = 2  # held samples after the estimates in a controller's state: y1, x4


def observer_initial_state(y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(xhat1, xhat2, xhat5, xhat6, y1_prev, x4_prev)`` at t = 0: the measured x1,
    nothing else known (docs/paper-notes.md), the first samples as the previous ones."""
    return np.array([y0[0], 0.0, 0.0, 0.0, y0[0], y0[3]])


@inlined
def observer_step(
    state: npt.NDArray[np.float64],
    y1: float,
    x3: float,
    x4: float,
    u: float,
    w0: float,
    first_order: float,
    p: npt.NDArray[np.float64],
    h: float,
) -> None:
    """Advance ``state[:6]`` (estimates and held samples) in place by one sample h."""
    xh = (state[0], state[1], state[2], state[3])
    if first_order != 0.0:
        y1_rate = (y1 - state[4]) / h
        x4_rate = (x4 - state[5]) / h
    else:
        y1_rate = 0.0
        x4_rate = 0.0
    x3_rate = x4 if first_order != 0.0 else 0.0  # x3' = x4, measured
    new = eso_advance(xh, y1, x3, x4, u, w0, p, h, y1_rate, x3_rate, x4_rate)
    for i in range(N_OBSERVER):
        state[i] = new[i]
    state[4] = y1
    state[5] = x4


Obs = tuple[float, float, float, float]


@inlined
def eso_rhs(
    xh: Obs, y1: float, x3: float, x4: float, u: float, w0: float, p: npt.NDArray[np.float64]
) -> Obs:
    """d/dt of the observer state ``xh = (xhat1, xhat2, xhat5, xhat6)`` (eq. 24)."""
    e = y1 - xh[0]
    f1 = nominal_f1(p, xh[0], xh[1], x3, x4)
    f2 = nominal_f2(p, xh[0], xh[1], x3, x4, xh[2])
    g = nominal_g(p, xh[0], x3)
    w2 = w0 * w0
    return (
        xh[1] + 4.0 * w0 * e,
        xh[2] + f1 + 6.0 * w2 * e,
        xh[3] + f2 + g * u + 4.0 * w2 * w0 * e,
        w2 * w2 * e,
    )


@inlined
def _axpy(x: Obs, h: float, k: Obs) -> Obs:
    return x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2], x[3] + h * k[3]


@inlined
def eso_advance(
    xh: Obs,
    y1: float,
    x3: float,
    x4: float,
    u: float,
    w0: float,
    p: npt.NDArray[np.float64],
    h: float,
    y1_rate: float = 0.0,
    x3_rate: float = 0.0,
    x4_rate: float = 0.0,
) -> Obs:
    """The observer state one RK4 step of h (s) later, u held.

    The measurements follow ``y(t_k + tau) = y + tau * y_rate`` over the step: rates 0
    hold them (zero-order hold); the controllers pass the rates of the last two samples
    (first-order hold, extrapolated), which removes the half-sample lag that a held
    measurement gives the observer (an error ~ w0^4 Ts^2 in xhat6).
    """
    hh = 0.5 * h
    ym, x3m, x4m = y1 + hh * y1_rate, x3 + hh * x3_rate, x4 + hh * x4_rate
    ye, x3e, x4e = y1 + h * y1_rate, x3 + h * x3_rate, x4 + h * x4_rate
    k1 = eso_rhs(xh, y1, x3, x4, u, w0, p)
    k2 = eso_rhs(_axpy(xh, hh, k1), ym, x3m, x4m, u, w0, p)
    k3 = eso_rhs(_axpy(xh, hh, k2), ym, x3m, x4m, u, w0, p)
    k4 = eso_rhs(_axpy(xh, h, k3), ye, x3e, x4e, u, w0, p)
    c = h / 6.0
    return (
        xh[0] + c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        xh[1] + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        xh[2] + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        xh[3] + c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    )
