"""The pneumatic quarter-car plant (paper eqs. 1-11), compiled with numba.

State ``x`` (shape (5,), SI units)::

    x[0] z_s      sprung-mass (body) displacement, m, positive up
    x[1] z_s_dot  body velocity, m/s
    x[2] z_u      unsprung-mass (wheel) displacement, m
    x[3] z_u_dot  wheel velocity, m/s
    x[4] p_as     air-spring working pressure P_as, Pa (eq. 4: F_a = A_as P_as)

The paper's fifth state ``x5 = A_as P_as / m_ch`` (eq. 9) is derived from it: with a
sprung mass that varies in time the pressure is the physical state, the acceleration
``x5`` is not. Input ``u``: valve voltage (V).

There is one dynamics function, :func:`plant_rhs` ``(t, x, u, model, dx)``; everything
(the RK4 loop, the python-control and scipy adapters, the tests) calls it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from ._signals import Signal, signal_eval
from .parameters import PlantParams

N_STATES = 5
STATE_NAMES = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")


class PlantModel(NamedTuple):
    """Everything the compiled plant needs: parameters and the exogenous signals.

    ``mass_variation`` (kg) is added to ``params.sprung_mass``; ``body_disturbance`` is
    d(t) on the body acceleration (m/s^2, eq. 11); ``pressure_disturbance`` is the lumped
    pressure-rate error (Pa/s) on the pressure dynamics (eq. 11's p0 + p(t), there written
    in the units of x5: ``x6 = A_as/m_s * pressure_disturbance``).
    """

    params: PlantParams
    road: Signal
    mass_variation: Signal
    body_disturbance: Signal
    pressure_disturbance: Signal


@njit(cache=True, inline="always")
def plant_outputs(
    t: float, x: npt.NDArray[np.float64], model: PlantModel
) -> tuple[float, float, float, float, float, float, float]:
    """Forces and accelerations at (t, x); none of them depends on the valve voltage.

    Returns ``(m_s, z_r, z_r_dot, F_t, z_s_ddot, z_u_ddot, bellow_height)``: the true
    sprung mass (kg), road height (m) and velocity (m/s), the dynamic tire force (N,
    eq. 2 with lift-off), the two accelerations (m/s^2) and ``z_as0 + z_s - z_u`` (m),
    whose product with ``A_as`` is the air-spring volume (eq. 6).
    """
    p = model.params
    dm, _ = signal_eval(model.mass_variation, t)
    m_s = p.sprung_mass + dm
    z_r, z_r_dot = signal_eval(model.road, t)
    d, _ = signal_eval(model.body_disturbance, t)
    deflection = x[0] - x[2]
    deflection_rate = x[1] - x[3]
    # eq. (2): dynamic tire force, positive when the tire unloads
    f_tire = p.tire_stiffness * (x[2] - z_r) + p.tire_damping * (x[3] - z_r_dot)
    if p.tire_liftoff != 0.0:
        static_load = (m_s + p.unsprung_mass) * p.gravity
        if f_tire > static_load:  # contact force (static_load - f_tire) never negative
            f_tire = static_load
    # eq. (1) with F_sp including k_ap (eq. 10) and F_a = A_as P_as (eq. 4)
    f_susp = (p.spring_stiffness + p.bellow_stiffness) * deflection
    f_susp += p.damper_coefficient * deflection_rate
    f_air = p.effective_area * x[4]
    z_s_ddot = (f_air - f_susp) / m_s + d
    if p.load_weight_change != 0.0:
        z_s_ddot -= dm * p.gravity / m_s
    z_u_ddot = (f_susp - f_air - f_tire) / p.unsprung_mass
    return m_s, z_r, z_r_dot, f_tire, z_s_ddot, z_u_ddot, p.air_spring_height + deflection


@njit(cache=True, inline="always")
def pressure_rate(
    t: float, x: npt.NDArray[np.float64], u: float, bellow_height: float, model: PlantModel
) -> float:
    """dP_as/dt (Pa/s), eq. (8) plus the lumped pressure disturbance of eq. (11)."""
    p = model.params
    pd, _ = signal_eval(model.pressure_disturbance, t)
    inflow = p.gas_constant * p.gas_temperature * p.valve_gain * u / p.effective_area
    return p.polytropic_index / bellow_height * (inflow - x[4] * (x[1] - x[3])) + pd


@njit(cache=True)
def plant_rhs(
    t: float,
    x: npt.NDArray[np.float64],
    u: float,
    model: PlantModel,
    dx: npt.NDArray[np.float64],
) -> None:
    """dx/dt of the quarter car at (t, x) under valve voltage u (V), written into dx."""
    _, _, _, _, z_s_ddot, z_u_ddot, height = plant_outputs(t, x, model)
    dx[0] = x[1]
    dx[1] = z_s_ddot
    dx[2] = x[3]
    dx[3] = z_u_ddot
    dx[4] = pressure_rate(t, x, u, height, model)


def dynamics(
    t: float, x: npt.ArrayLike, u: float, model: PlantModel
) -> npt.NDArray[np.float64]:
    """``f(t, x, u, params)``: the same :func:`plant_rhs`, returning a new array."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    dx = np.empty(N_STATES)
    plant_rhs(float(t), xa, float(u), model, dx)
    return dx
