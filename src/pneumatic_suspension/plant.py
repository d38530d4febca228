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

With ``[actuator] model = "valve"`` (:mod:`.actuator`) the state has a sixth entry,
``x[5]`` the valve spool position ``s`` (-1..1), and ``p_as`` is the chamber's absolute
pressure minus its static charge: ``p_abs = static_pressure + p_as`` (Pa), on which the
polytropic law acts; the ideal model (``valve.model == 0``) is the paper's eq. 8.

Measurement ``y`` (shape (8,), ordered as :data:`MEASUREMENTS`): the five states, then
the wheel and body accelerations ``z_u_ddot``, ``z_s_ddot`` (m/s^2, eq. 1), then the
suspension deflection ``z_s - z_u`` (m).

The dynamics are written once, in :func:`rhs` (given the exogenous inputs of
:func:`exogenous`); :func:`plant_rhs` ``(t, x, u, model, dx)`` is the ``f(t, x, u, params)``
form every adapter calls. Every user of the plant steps it with :func:`advance` (fixed-
step RK4, :func:`rk4_step`, the exogenous inputs evaluated once per distinct stage time,
then the finite/volume checks) and reads it with :func:`measure` / :func:`measure_at`.

The actuator ``v`` that :func:`rhs_with`, :func:`exogenous_with`, :func:`rk4_step` and
:func:`rk4_checked` take is ``p.valve``, or ``None`` for the ideal actuator known when
compiling: numba prunes every valve branch from that specialisation (the closed loop of
an ideal-actuator run compiles none of the valve model). :func:`rhs`, :func:`exogenous`
and :func:`advance` pass ``p.valve``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from ._compiling import inlined
from ._signals import Signal, signal_eval
from .actuator import ValveParams, chamber_mass_flow, spool_rate, valve_exogenous
from .parameters import PlantParams
from .status import NON_FINITE, OK, PRESSURE, VOLUME

N_STATES = 5
STATE_NAMES = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")
SPOOL = 5  # index of the spool position in the valve model's state
N_VALVE_STATES = 6
VALVE_STATE_NAMES = (*STATE_NAMES, "spool")  # the valve model's state (spool: -1..1)

MEASUREMENTS = (
    "z_s",
    "z_s_dot",
    "z_u",
    "z_u_dot",
    "p_as",
    "z_u_ddot",
    "z_s_ddot",
    "deflection",
)
Y_ZS, Y_ZS_DOT, Y_ZU, Y_ZU_DOT, Y_PAS, Y_ZU_DDOT, Y_ZS_DDOT, Y_DEFLECTION = range(8)
N_MEASUREMENTS = len(MEASUREMENTS)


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


Exogenous = tuple[float, float, float, float, float, float, float, float, float]


@inlined
def exogenous(t: float, model: PlantModel) -> Exogenous:
    """:func:`exogenous_with` the model's actuator ``model.params.valve``."""
    return exogenous_with(t, model, model.params.valve)


@inlined
def exogenous_with(t: float, model: PlantModel, v: ValveParams | None) -> Exogenous:
    """The time-dependent inputs at t: ``(m_s, dm, z_r, z_r_dot, d, p_dist, p_supply,
    leak, spool_free)``; ``v``: ``model.params.valve`` or None (module docstring).

    True sprung mass m_s = sprung_mass + dm (kg), road height (m) and velocity (m/s),
    body-acceleration disturbance d (m/s^2), pressure-rate disturbance (Pa/s); for the
    valve model its fault-driven inputs (:func:`.actuator.valve_exogenous`: supply
    pressure Pa abs, leak conductance m^3/(s Pa), 1 while the spool is free).
    """
    dm, _ = signal_eval(model.mass_variation, t)
    z_r, z_r_dot = signal_eval(model.road, t)
    d, _ = signal_eval(model.body_disturbance, t)
    pd, _ = signal_eval(model.pressure_disturbance, t)
    p_supply, leak, free = 0.0, 0.0, 1.0
    if v is not None and v.model != 0.0:  # pruned when compiled for the ideal actuator
        p_supply, leak, free = valve_exogenous(t, v)
    return model.params.sprung_mass + dm, dm, z_r, z_r_dot, d, pd, p_supply, leak, free


@inlined
def static_tire_load(p: PlantParams) -> float:
    """``(m_s + m_u) g`` (N) with the *mean* sprung mass: the contact force at the state 0.

    The coordinates are measured from the equilibrium of the mean mass, so the contact
    force is ``static_tire_load - F_t`` whatever the mass variation does (it changes
    the inertia, and with ``load_weight_change`` the weight, which moves the wheel and
    so changes F_t itself).
    """
    return (p.sprung_mass + p.unsprung_mass) * p.gravity


@inlined
def relative_tire_force(f_tire: float, dm: float, p: PlantParams) -> float:
    """RTF (eq. 12): the dynamic tire load over the static load of the current weight.

    ``dm`` (kg) is the sprung-mass variation. The weight the tire carries statically is
    ``(m_s + m_u) g``, plus ``dm g`` if ``load_weight_change`` is on; the dynamic load is
    that static load minus the contact force ``static_tire_load - F_t``. So RTF = 1
    exactly when the contact force is zero (lift-off), with or without the weight change.
    """
    dw = dm * p.gravity if p.load_weight_change != 0.0 else 0.0
    return (f_tire + dw) / (static_tire_load(p) + dw)


@inlined
def forces(
    x: npt.NDArray[np.float64], p: PlantParams, exo: Exogenous
) -> tuple[float, float, float, float]:
    """``(F_t, z_s_ddot, z_u_ddot, bellow_height)`` at state x; none depends on u.

    The dynamic tire force F_t (N, eq. 2 with lift-off), the two accelerations (m/s^2)
    and ``z_as0 + z_s - z_u`` (m), whose product with ``A_as`` is the volume (eq. 6).
    """
    m_s, dm, z_r, z_r_dot, d = exo[0], exo[1], exo[2], exo[3], exo[4]
    deflection = x[0] - x[2]
    deflection_rate = x[1] - x[3]
    # eq. (2): dynamic tire force, positive when the tire unloads
    f_tire = p.tire_stiffness * (x[2] - z_r) + p.tire_damping * (x[3] - z_r_dot)
    if p.tire_liftoff != 0.0:
        static_load = static_tire_load(p)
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
    return f_tire, z_s_ddot, z_u_ddot, p.air_spring_height + deflection


@inlined
def rhs(
    x: npt.NDArray[np.float64],
    u: float,
    p: PlantParams,
    exo: Exogenous,
    dx: npt.NDArray[np.float64],
) -> None:
    """dx/dt at state x under valve voltage u (V), given the exogenous inputs:
    :func:`rhs_with` the actuator ``p.valve``."""
    rhs_with(x, u, p, p.valve, exo, dx)


@inlined
def rhs_with(
    x: npt.NDArray[np.float64],
    u: float,
    p: PlantParams,
    v: ValveParams | None,
    exo: Exogenous,
    dx: npt.NDArray[np.float64],
) -> None:
    """dx/dt at state x under valve voltage u (V), given the exogenous inputs; ``v``:
    ``p.valve`` or None (module docstring)."""
    _, z_s_ddot, z_u_ddot, height = forces(x, p, exo)
    dx[0] = x[1]
    dx[1] = z_s_ddot
    dx[2] = x[3]
    dx[3] = z_u_ddot
    if v is not None and v.model != 0.0:  # pruned when compiled for the ideal actuator
        # eq. (8) on the absolute pressure, the ISO 6358 valve's mass flow (actuator.py)
        p_abs = v.static_pressure + x[4]
        m_dot = chamber_mass_flow(p_abs, x[SPOOL], v, exo[6], exo[7])
        inflow = p.gas_constant * p.gas_temperature * m_dot / p.effective_area
        dx[4] = p.polytropic_index / height * (inflow - p_abs * (x[1] - x[3])) + exo[5]
        dx[SPOOL] = spool_rate(x[SPOOL], u, v, exo[8])
        return
    # eq. (8) plus the lumped pressure disturbance of eq. (11)
    inflow = p.gas_constant * p.gas_temperature * p.valve_gain * u / p.effective_area
    dx[4] = p.polytropic_index / height * (inflow - x[4] * (x[1] - x[3])) + exo[5]


@njit(cache=True)
def plant_rhs(
    t: float,
    x: npt.NDArray[np.float64],
    u: float,
    model: PlantModel,
    dx: npt.NDArray[np.float64],
) -> None:
    """``f(t, x, u, params)``: dx/dt of the quarter car, written into dx."""
    rhs(x, u, model.params, exogenous(t, model), dx)


def dynamics(t: float, x: npt.ArrayLike, u: float, model: PlantModel) -> npt.NDArray[np.float64]:
    """``f(t, x, u, params)``: the same :func:`plant_rhs`, returning a new array."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    dx = np.empty(xa.shape[0])
    plant_rhs(float(t), xa, float(u), model, dx)
    return dx


@inlined
def measure_at(
    x: npt.NDArray[np.float64], p: PlantParams, exo: Exogenous, y: npt.NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """Write the noise-free measurement at state x (exogenous inputs ``exo``) into y.

    ``y`` (8,) as :data:`MEASUREMENTS`. Returns :func:`forces` ``(F_t, z_s_ddot,
    z_u_ddot, bellow_height)``, which the closed loop also needs.
    """
    out = forces(x, p, exo)
    for i in range(N_STATES):
        y[i] = x[i]
    y[Y_ZU_DDOT] = out[2]
    y[Y_ZS_DDOT] = out[1]
    y[Y_DEFLECTION] = x[0] - x[2]
    return out


@njit(cache=True)
def measure(
    t: float, x: npt.NDArray[np.float64], model: PlantModel, y: npt.NDArray[np.float64]
) -> None:
    """Write the noise-free measurement vector at time t (s), state x into y (8,)."""
    # the measurement reads only the forces' inputs, none of the valve's (exo[6:])
    measure_at(x, model.params, exogenous_with(t, model, None), y)


@inlined
def rk4_step(
    x: npt.NDArray[np.float64],
    u: float,
    p: PlantParams,
    v: ValveParams | None,
    exo0: Exogenous,
    exo_mid: Exogenous,
    exo1: Exogenous,
    h: float,
    k: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
) -> None:
    """Classical RK4 step of size h (s) in place on x, u held; ``v``: ``p.valve`` or
    None (module docstring).

    ``exo0``, ``exo_mid``, ``exo1``: the exogenous inputs at t, t + h/2 and t + h
    (evaluated once each); ``k`` (4, n) and ``xs`` (n,) are scratch, n = ``x.shape[0]``
    (5, or 6 for the valve model).
    """
    n = x.shape[0]
    rhs_with(x, u, p, v, exo0, k[0])
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k[0, i]
    rhs_with(xs, u, p, v, exo_mid, k[1])
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k[1, i]
    rhs_with(xs, u, p, v, exo_mid, k[2])
    for i in range(n):
        xs[i] = x[i] + h * k[2, i]
    rhs_with(xs, u, p, v, exo1, k[3])
    for i in range(n):
        x[i] += h / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])


@inlined
def rk4_checked(
    x: npt.NDArray[np.float64],
    u: float,
    p: PlantParams,
    v: ValveParams | None,
    exo0: Exogenous,
    exo_mid: Exogenous,
    exo1: Exogenous,
    h: float,
    k: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
) -> int:
    """One :func:`rk4_step`, then the state checks: the status ``OK``, ``NON_FINITE``
    (a state not finite), ``VOLUME`` (air-spring volume ``A_as (z_as0 + z_s - z_u)``
    not positive, eq. 6) or, for the valve model, ``PRESSURE`` (absolute chamber
    pressure not positive); x holds the new state in every case.

    The closed loop, which needs the plant at every step, calls this with the exogenous
    inputs it evaluates anyway (it takes ``p``, not the model, so no signal array
    enters the step).
    """
    rk4_step(x, u, p, v, exo0, exo_mid, exo1, h, k, xs)
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return NON_FINITE
    if p.air_spring_height + x[0] - x[2] <= 0.0:
        return VOLUME
    # pruned when compiled for the ideal actuator
    if v is not None and v.model != 0.0 and v.static_pressure + x[4] <= 0.0:
        return PRESSURE
    return OK


@inlined
def advance(
    x: npt.NDArray[np.float64],
    u: float,
    model: PlantModel,
    k0: int,
    h: float,
    n_steps: int,
    exo: Exogenous,
    k: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
) -> tuple[int, int, Exogenous]:
    """Step the plant ``n_steps`` RK4 steps of h (s) in place on x, valve voltage u held.

    The run starts at step index ``k0`` (time ``k0*h``; step ``i`` spans
    ``[i*h, (i+1)*h]``, so every caller evaluates the same times); ``exo`` is
    ``exogenous(k0*h, model)``; ``k`` (4, n) and ``xs`` (n,) are scratch. Each step is
    :func:`rk4_checked` with the exogenous inputs at t + h/2 and t + h; a status other
    than ``OK`` stops, x holding that state. Returns ``(status, steps_done, exogenous
    inputs at (k0 + steps_done)*h)``.
    """
    p = model.params
    for i in range(n_steps):
        t = (k0 + i) * h
        exo_mid = exogenous(t + 0.5 * h, model)
        exo_next = exogenous((k0 + i + 1) * h, model)
        status = rk4_checked(x, u, p, p.valve, exo, exo_mid, exo_next, h, k, xs)
        exo = exo_next
        if status != OK:
            return status, i + 1, exo
    return OK, n_steps, exo
