"""``lqr``'s design at an ECU's rate (:mod:`.lqr`, ``sampled_design``): the corner's
linear model with the valve's spool lag, sampled by the zero-order hold at the
controller's period, and the LQ gain of that sampled model with the cost integrated
over the sample (docs/paper-notes.md, "The realistic study at ECU timing").

**The spool** (the valve, :class:`~..actuators.valve.ValveActuator`): the opening ``o``
(-1..1) lags the command with the spool's time constant ``tau``,

    o' = (u / U_fs - o) / tau,        p_as' = ... + b_p U_fs o     (eq. 8, linearised)

where ``b_p`` is the pressure rate per volt of the model without a spool (``B`` of
:func:`.lqr.linear_model`, the paper's ``m_dot = k_v u``, eq. 7) scaled to the valve's
small-signal gain at its static charge (the mean of filling and venting,
:meth:`~..actuators.valve.ValveActuator.equivalent_valve_gain`; with the sized
conductances 1). The overlap (dead band) and the slew limit are left out (nonlinear).
The ideal actuator has no spool: the model is the one without it.

**The sampled cost** (Van Loan, 1978): with ``u`` held over a sample of ``h`` s,

    int_0^h x' Q x + r u^2 dt = x_k' Qd x_k + 2 x_k' Nd u_k + Rd u_k^2,

``[[Qd, Nd], [Nd', Rd]] = F22' F12`` from ``expm([[-Ab', Qb], [0, Ab]] h)`` with
``Ab = [[A, B], [0, 0]]``, ``Qb = diag(Q, r)``; ``F22 = expm(Ab h)`` holds the
zero-order-hold ``Ad, Bd``. The gain is the DARE's, ``K = (Rd + Bd' P Bd)^-1 (Bd' P Ad +
Nd')``; as ``h -> 0`` it tends to the continuous LQR gain of the same model.

**The delay** is not in this model: with a command acting ``d`` samples late the LQ law
on the model augmented with the ``d`` pending commands is this gain on the state ``d``
samples ahead (the cost of the samples before the command acts does not depend on it),
which is what :func:`.lqr.lqr_step` applies (the filter's prediction under the pending
commands); the tests hold the two equal.

The pressure (Pa) is scaled by ``PRESSURE_SCALE`` inside the matrix exponential and the
Riccati equation (a balanced problem); the results are in SI units.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..actuators.valve import ValveActuator
from ..vehicles.interface import CornerParameters

FloatArray = npt.NDArray[np.float64]

#: Pa per unit of the scaled pressure in the matrix exponential and the DARE.
PRESSURE_SCALE = 1.0e4
#: The pressure's row in the corner's state (z_s, z_s_dot, z_u, z_u_dot, p_as, ...).
PRESSURE = 4


def has_spool(plant: CornerParameters) -> bool:
    """Whether the corner's actuator has a spool the design models (the valve)."""
    return isinstance(plant.actuator, ValveActuator)


def with_spool(
    a: FloatArray, b: FloatArray, e: FloatArray, plant: CornerParameters
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, B, E)`` of the model without a spool (5 states, ``B`` the pressure rate
    per volt) with the valve's opening appended as a sixth state (module docstring):
    the command drives the opening, the opening the pressure. SI units."""
    act = plant.actuator
    if not isinstance(act, ValveActuator):
        raise ValueError(
            f"controller 'lqr': actuator.model = {getattr(act, 'model', act)!r} has no "
            "spool to model; valid: 'valve'"
        )
    fill, vent = act.equivalent_valve_gain(plant.valve_gain, plant.gas_temperature)
    ratio = 0.5 * (fill + vent) / plant.valve_gain
    u_fs, tau = act.full_scale_voltage, act.spool_time_constant
    n = a.shape[0]
    a6 = np.zeros((n + 1, n + 1))
    a6[:n, :n] = a
    a6[:n, n] = b[:, 0] * ratio * u_fs  # the pressure rate of a full opening
    a6[n, n] = -1.0 / tau
    b6 = np.zeros((n + 1, 1))
    b6[n, 0] = 1.0 / (tau * u_fs)
    e6 = np.zeros((n + 1, e.shape[1]))
    e6[:n] = e
    return a6, b6, e6


def _scale(n: int) -> FloatArray:
    """``s`` with ``x = s * x_scaled``: the pressure in units of ``PRESSURE_SCALE``."""
    s = np.ones(n)
    s[PRESSURE] = PRESSURE_SCALE
    return s


def sampled_cost(
    a: FloatArray, b: FloatArray, q: FloatArray, r: FloatArray, h: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(Ad, Bd, Qd, Rd, Nd)``: the zero-order-hold model and the cost integrated over
    a sample of ``h`` s (module docstring, Van Loan). SI units."""
    from scipy.linalg import expm

    n, m = b.shape
    s = _scale(n)
    ab = np.zeros((n + m, n + m))
    ab[:n, :n] = a * s[None, :] / s[:, None]
    ab[:n, n:] = b / s[:, None]
    qb = np.zeros((n + m, n + m))
    qb[:n, :n] = q * s[:, None] * s[None, :]
    qb[n:, n:] = r
    k = n + m
    big = np.zeros((2 * k, 2 * k))
    big[:k, :k] = -ab.T
    big[:k, k:] = qb
    big[k:, k:] = ab
    f = expm(big * h)
    f22 = f[k:, k:]
    w = f22.T @ f[:k, k:]
    w = 0.5 * (w + w.T)
    ad, bd = f22[:n, :n], f22[:n, n:]
    qd, nd, rd = w[:n, :n], w[:n, n:], w[n:, n:]
    inv = 1.0 / s
    return (
        ad * s[:, None] * inv[None, :],
        bd * s[:, None],
        qd * inv[:, None] * inv[None, :],
        rd,
        nd * inv[:, None],
    )


def sampled_gain(
    a: FloatArray, b: FloatArray, q: FloatArray, r: FloatArray, h: float
) -> FloatArray:
    """The LQ gain ``K`` (m, n) of the sampled model and cost (module docstring):
    ``u_k = -K x_k`` minimises the integral of ``x' Q x + u' r u`` under the zero-order
    hold at ``h`` s."""
    from scipy.linalg import solve_discrete_are

    n = a.shape[0]
    s = _scale(n)
    ad, bd, qd, rd, nd = sampled_cost(a, b, q, r, h)
    # the scaled problem (balanced), its gain scaled back
    ad_s = ad * s[None, :] / s[:, None]
    bd_s = bd / s[:, None]
    qd_s = qd * s[:, None] * s[None, :]
    nd_s = nd * s[:, None]
    p = solve_discrete_are(ad_s, bd_s, qd_s, rd, s=nd_s)
    k_s = np.linalg.solve(rd + bd_s.T @ p @ bd_s, bd_s.T @ p @ ad_s + nd_s.T)
    return np.asarray(k_s / s[None, :], dtype=np.float64)
