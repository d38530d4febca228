"""The design model of ``mpc`` (:mod:`.mpc`) and its condensed quadratic programme.

**The corner's linear model** (:func:`corner_linear_model`), linearised at the static
state (x = 0, valve shut, road 0), in relative coordinates (the model is invariant to a
vertical shift of the body, the wheel and the road together, so only the road's *rate*
enters)::

    xi = [d = z_s - z_u (m), z_s_dot (m/s), delta = z_u - z_r (m), z_u_dot (m/s),
          p_as (Pa), o (-)]

    d'        = z_s_dot - z_u_dot
    z_s_ddot  = (A p_as - k_s d - c_a d') / m_s
    delta'    = z_u_dot - z_r_dot
    z_u_ddot  = (k_s d + c_a d' - A p_as - k_t delta - c_t delta') / m_u
    p_as'     = n / z_as0 (R T k_v U_fs o / A - p_0 d')          (eq. 8, linearised)
    o'        = (v / U_fs - o) / tau                              (the spool's lag)

with ``p_0`` the pressure the compression term acts on at rest (the valve: its static
charge, so ``n p_0 A / z_as0`` is the chamber's gas stiffness; the paper's ideal
actuator: 0) and, for the ISO 6358 valve, ``k_v`` its flow gain at the static charge
(:meth:`~..actuators.valve.ValveActuator.equivalent_valve_gain`, the mean of filling
and venting), ``o`` the port opening (-1..1) and ``v`` the command *past the spool's
overlap* (the controller inverts the dead band: ``v`` = the voltage of a valve without
one). The ideal actuator has no ``o``: ``p_as' = n / z_as0 (R T k_v v / A - p_0 d')``
(eq. 8 with the paper's ``m_dot = k_v u``, eq. 7).

**The comfort filter**: the body acceleration passes through the ISO 2631-1 ``Wk``
weighting without its 100 Hz band limit ``Hl`` (``Hh Ht Hs``, six states: ``Hl`` is
flat to 1 below 30 Hz and would only add two stiff states), or the paper's W(s) of
eq. 98 (three states); its states follow the corner's.

**The delay**: ``max(delay, 1)`` registers hold the commands decided but not yet applied
(``r_1`` the last one, ``r_delay`` the one the valve gets now); with ``delay = 0`` the one
register is the last command (for the rate's weight). Discretised at the sample period
by the exact zero-order hold (the command and the road rate held over a sample).

**The cost** over the horizon (steps ``k = 0 .. N-1``, then the cost-to-go of the
unconstrained problem at ``N``, :func:`solve_dare`) weighs the outputs
``z = [a_w, d / z_R, F_t / F_static, v / U_max, (v - r_1) / (h U_max)]`` (the weighted
body acceleration in m/s^2, the travel as a fraction of the rattle space, the dynamic
tyre load as a fraction of the static load, the command and its rate) with
``h diag(q_acc, q_travel, q_tire, r_u, r_du)``: ``sum_k h z_k' W z_k`` is the integral
of the weighted outputs.

**The QP** (:class:`CondensedQP`): condensed (the states eliminated: ``xi_k`` is linear
in the initial state, the decisions and the road), the commands blocked into ``moves``
(the first moves one sample long, then growing), the road given by its heights at
knots every ``knot_steps`` samples ahead (piecewise linear between them: its rate is
piecewise constant, exact under the zero-order hold). Variables ``[V (moves), e_travel,
e_pressure]`` (one slack per soft limit, an exact l1 penalty plus a quadratic one);
constraints: ``|V_i| <= v_max`` and ``|V_i - V_(i-1)| <= dv_max`` (hard, the first move
against the last command), ``|d_k| <= travel + e_travel z_R``, ``p_lo - e_p band <= p_k
<= p_hi + e_p band`` at the end of each move, ``e >= 0``. Only ``q``, ``l`` and ``u``
depend on the sample (on ``theta = [xi_0, road heights]``), linearly:
``q = q_theta theta``, ``l = l_0 + l_theta theta``, ``u = u_0 + u_theta theta``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
import numpy.typing as npt

from ..actuators.ideal import IdealActuator
from ..actuators.valve import ValveActuator
from ..vehicles.interface import CornerParameters
from ..weighting import iso2631_wk_sos_analog, paper_weighting

FloatArray = npt.NDArray[np.float64]
Weighting = Literal["wk", "paper"]

#: The corner's states in the model (relative coordinates; module docstring).
CORNER_STATES = ("deflection", "z_s_dot", "tire_deflection", "z_u_dot", "p_as", "opening")
#: The weighted outputs, in the order of the weights.
OUTPUTS = ("acc_weighted", "travel", "tire_load", "command", "command_rate")
N_OUT = len(OUTPUTS)
# the pressure is scaled by this (Pa) inside the matrix exponential (a balanced matrix)
_PRESSURE_SCALE = 1.0e4


@dataclasses.dataclass(frozen=True)
class CornerModel:
    """The continuous linear corner (module docstring): ``xi' = a xi + b v + e z_r_dot``,
    the body acceleration ``z_s_ddot = c_acc xi``, the dynamic tyre force ``F_t = c_tire
    xi + d_tire z_r_dot`` (N). ``states``: their names (no ``opening`` for the ideal
    actuator). SI units."""

    a: FloatArray
    b: FloatArray
    e: FloatArray
    c_acc: FloatArray
    c_tire: FloatArray
    d_tire: float
    states: tuple[str, ...]
    valve_gain: float  # kg/(s V): the flow per volt of v (after the overlap's inverse)


def actuator_kind(plant: CornerParameters) -> str:
    """``"valve"`` or ``"ideal"``; any other actuator is refused."""
    act = plant.actuator
    if isinstance(act, ValveActuator):
        return "valve"
    if isinstance(act, IdealActuator):
        return "ideal"
    raise ValueError(
        f"controller 'mpc': actuator.model = {getattr(act, 'model', act)!r} has no linear "
        "design model; valid: 'ideal', 'valve'"
    )


def corner_linear_model(plant: CornerParameters) -> CornerModel:
    """The corner's quarter car with its actuator, linearised at the static state
    (module docstring). ``plant`` is the corner's nominal quarter car."""
    kind = actuator_kind(plant)
    m_s, m_u = plant.sprung_mass, plant.unsprung_mass
    k_s = plant.spring_stiffness + plant.bellow_stiffness
    c_a, k_t, c_t = plant.damper_coefficient, plant.tire_stiffness, plant.tire_damping
    area, n, z0 = plant.effective_area, plant.polytropic_index, plant.air_spring_height
    rt = plant.gas_constant * plant.gas_temperature
    p0 = plant.static_pressure
    nx = 6 if kind == "valve" else 5
    a = np.zeros((nx, nx))
    b = np.zeros(nx)
    e = np.zeros(nx)
    a[0, 1], a[0, 3] = 1.0, -1.0
    a[1] = 0.0
    a[1, 0], a[1, 1], a[1, 3], a[1, 4] = -k_s / m_s, -c_a / m_s, c_a / m_s, area / m_s
    a[2, 3], e[2] = 1.0, -1.0
    a[3, 0], a[3, 1], a[3, 2] = k_s / m_u, c_a / m_u, -k_t / m_u
    a[3, 3], a[3, 4], e[3] = -(c_a + c_t) / m_u, -area / m_u, c_t / m_u
    a[4, 1], a[4, 3] = -n * p0 / z0, n * p0 / z0
    if kind == "valve":
        act = plant.actuator
        assert isinstance(act, ValveActuator)
        fill, vent = act.equivalent_valve_gain(plant.valve_gain, plant.gas_temperature)
        gain = 0.5 * (fill + vent)
        u_fs, tau = act.full_scale_voltage, act.spool_time_constant
        a[4, 5] = n / z0 * rt * gain * u_fs / area
        a[5, 5] = -1.0 / tau
        b[5] = 1.0 / (tau * u_fs)
        states: tuple[str, ...] = CORNER_STATES
    else:
        gain = plant.valve_gain
        b[4] = n / z0 * rt * gain / area
        states = CORNER_STATES[:5]
    c_tire = np.zeros(nx)
    c_tire[2], c_tire[3] = k_t, c_t
    return CornerModel(a, b, e, a[1].copy(), c_tire, -c_t, states, gain)


def comfort_filter(weighting: Weighting) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """``(A_w, B_w, C_w, D_w)``: the comfort weighting of the body acceleration as a
    continuous state space (input and output in m/s^2; module docstring)."""
    from scipy import signal  # here, not at the top: importing it takes 0.5 s

    if weighting == "paper":
        num, den = paper_weighting()
        aw, bw, cw, dw = signal.tf2ss(num, den)
        return aw, bw[:, 0], cw[0], float(dw[0, 0])
    if weighting != "wk":
        raise ValueError(f"comfort_weighting = {weighting!r}; valid: 'wk', 'paper'")
    sections = iso2631_wk_sos_analog()[[0, 2, 3]]  # Hh, Ht, Hs (Hl dropped)
    aw = np.zeros((0, 0))
    bw = np.zeros(0)
    cw = np.zeros(0)
    dw = 1.0
    for row in sections:  # cascade: the next section's input is this one's output
        a2, b2, c2, d2 = signal.tf2ss(np.trim_zeros(row[:3], "f"), row[3:])
        b2, c2, d2 = b2[:, 0], c2[0], float(d2[0, 0])
        n1 = aw.shape[0]
        a_new = np.zeros((n1 + 2, n1 + 2))
        a_new[:n1, :n1] = aw
        a_new[n1:, :n1] = np.outer(b2, cw)
        a_new[n1:, n1:] = a2
        bw, cw = np.concatenate([bw, b2 * dw]), np.concatenate([d2 * cw, c2])
        aw, dw = a_new, d2 * dw
    return aw, bw, cw, dw


@dataclasses.dataclass(frozen=True)
class DiscreteDesign:
    """The augmented discrete model at the sample period ``h`` (s) and its cost
    (module docstring): ``xi_(k+1) = a xi_k + b v_k + e z_r_dot_k``, the weighted outputs
    ``z_k = c_z xi_k + d_z v_k + e_z z_r_dot_k``, the stage cost ``z' w z`` (``w``
    includes ``h``). ``n_corner`` corner states, then ``n_filter`` filter states, then
    ``n_register`` command registers (``registers[0]`` the last command, ``[-1]`` the one
    applied now when ``delay >= 1``)."""

    a: FloatArray
    b: FloatArray
    e: FloatArray
    c_z: FloatArray
    d_z: FloatArray
    e_z: FloatArray
    w: FloatArray
    h: float
    delay: int
    n_corner: int
    n_filter: int
    corner: CornerModel

    @property
    def n(self) -> int:
        return int(self.a.shape[0])

    @property
    def n_register(self) -> int:
        return self.n - self.n_corner - self.n_filter

    @property
    def registers(self) -> slice:
        return slice(self.n_corner + self.n_filter, self.n)

    @property
    def filter_states(self) -> slice:
        return slice(self.n_corner, self.n_corner + self.n_filter)

    def lq_matrices(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Q, R, S)`` of the stage cost ``xi' Q xi + 2 xi' S v + R v^2`` (road at rest)."""
        q = self.c_z.T @ self.w @ self.c_z
        q = 0.5 * (q + q.T)  # symmetric to the bit
        r = np.array([[float(self.d_z @ self.w @ self.d_z)]])
        s = (self.c_z.T @ self.w @ self.d_z)[:, None]
        return q, r, s


def discrete_design(
    plant: CornerParameters,
    h: float,
    *,
    delay: int,
    weighting: Weighting,
    weights: tuple[float, float, float, float, float],
    command_scale: float,
) -> DiscreteDesign:
    """The design model (module docstring) at the sample period ``h`` (s) with ``delay``
    samples of computation delay; ``weights`` = ``(q_acc, q_travel, q_tire, r_u, r_du)``
    (s^4/m^2, -, -, -, s^2); ``command_scale`` (V) the command's full range ``U_max``."""
    from scipy import linalg  # here, not at the top: the package imports quickly

    corner = corner_linear_model(plant)
    aw, bw, cw, dw = comfort_filter(weighting)
    nc, nf = corner.a.shape[0], aw.shape[0]
    n = nc + nf
    # continuous [corner; filter], inputs [v, z_r_dot]: the filter's input is z_s_ddot
    ac = np.zeros((n, n))
    ac[:nc, :nc] = corner.a
    ac[nc:, :nc] = np.outer(bw, corner.c_acc)
    ac[nc:, nc:] = aw
    bc = np.zeros((n, 2))
    bc[:nc, 0], bc[:nc, 1] = corner.b, corner.e
    # ZOH by the matrix exponential, the pressure scaled (a balanced matrix)
    scale = np.ones(n)
    scale[4] = _PRESSURE_SCALE
    s_inv = 1.0 / scale
    block = np.zeros((n + 2, n + 2))
    block[:n, :n] = s_inv[:, None] * ac * scale[None, :]
    block[:n, n:] = s_inv[:, None] * bc
    phi = linalg.expm(block * h)
    ad = scale[:, None] * phi[:n, :n] * s_inv[None, :]
    bd = scale[:, None] * phi[:n, n:]
    nr = max(delay, 1)
    na = n + nr
    a = np.zeros((na, na))
    b = np.zeros(na)
    e = np.zeros(na)
    a[:n, :n] = ad
    e[:n] = bd[:, 1]
    if delay == 0:
        b[:n] = bd[:, 0]  # applied at once; the register keeps it for the rate
    else:
        a[:n, n + nr - 1] = bd[:, 0]  # the oldest register is applied now
        for i in range(1, nr):
            a[n + i, n + i - 1] = 1.0  # the registers shift
    b[n] = 1.0  # the new command enters the first register
    # weighted outputs z = [a_w, d/z_R, F_t/F_s, v/U, (v - r_1)/(h U)]
    c_z = np.zeros((N_OUT, na))
    d_z = np.zeros(N_OUT)
    e_z = np.zeros(N_OUT)
    c_z[0, :nc] = dw * corner.c_acc
    c_z[0, nc:n] = cw
    c_z[1, 0] = 1.0 / plant.rattle_space
    c_z[2, :nc] = corner.c_tire / plant.static_load
    e_z[2] = corner.d_tire / plant.static_load
    d_z[3] = 1.0 / command_scale
    d_z[4] = 1.0 / (h * command_scale)
    c_z[4, n] = -1.0 / (h * command_scale)
    w = h * np.diag(np.asarray(weights, dtype=np.float64))
    return DiscreteDesign(a, b, e, c_z, d_z, e_z, w, float(h), int(delay), nc, nf, corner)


def solve_dare(design: DiscreteDesign) -> tuple[FloatArray, FloatArray]:
    """``(P, K)``: the cost-to-go ``xi' P xi`` of the unconstrained infinite-horizon problem
    (road at rest) and its gain ``v = -K xi`` (the discrete algebraic Riccati equation with
    the cross term, :func:`scipy.linalg.solve_discrete_are`)."""
    from scipy import linalg  # here, not at the top: the package imports quickly

    q, r, s = design.lq_matrices()
    a, b = design.a, design.b[:, None]
    p = linalg.solve_discrete_are(a, b, q, r, s=s)
    k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a + s.T)
    return p, k[0]


def move_blocks(horizon: int, moves: int) -> FloatArray:
    """The lengths (samples) of ``moves`` blocks filling ``horizon`` samples: the first one
    sample long, growing geometrically (each at least one sample; ``moves >= horizon``:
    every block one sample)."""
    if moves >= horizon:
        return np.ones(horizon)
    if moves == 1:
        return np.array([float(horizon)])
    # ratio r with sum_{i<moves} r^i = horizon, then whole samples, strictly increasing ends
    lo, hi = 1.0, float(horizon)
    for _ in range(200):
        r = 0.5 * (lo + hi)
        total = moves if r == 1.0 else (r**moves - 1.0) / (r - 1.0)
        lo, hi = (r, hi) if total < horizon else (lo, r)
    r = 0.5 * (lo + hi)
    ends = np.cumsum(r ** np.arange(moves))
    ends = np.round(ends * horizon / ends[-1]).astype(int)
    for i in range(moves):  # at least one sample each, the last at the horizon
        ends[i] = max(ends[i], (ends[i - 1] if i else 0) + 1)
    ends[-1] = horizon
    for i in range(moves - 2, -1, -1):
        ends[i] = min(ends[i], ends[i + 1] - 1)
    return np.diff(np.concatenate([[0], ends])).astype(np.float64)


@dataclasses.dataclass(frozen=True)
class CondensedQP:
    """The condensed QP of :func:`condense` (module docstring): ``1/2 z' P z + q' z``,
    ``l <= A z <= u``, ``z = [V, e_travel, e_pressure]``; ``q = q_0 + q_theta theta``,
    ``l = l_0 + l_theta theta``, ``u = u_0 + u_theta theta`` with ``theta = [xi_0, road
    heights at the knots]``; ``blocks`` the moves' lengths (samples), ``knot_times`` the
    knots' times ahead (s), ``rate_row`` the first rate constraint's row (its bound moves
    with the last command, a register of ``xi_0``)."""

    p: FloatArray
    q_0: FloatArray
    q_theta: FloatArray
    a: FloatArray
    l_0: FloatArray
    u_0: FloatArray
    l_theta: FloatArray
    u_theta: FloatArray
    blocks: FloatArray
    knot_times: FloatArray
    n_moves: int
    constraint_steps: npt.NDArray[np.int64]


def condense(
    design: DiscreteDesign,
    *,
    horizon: int,
    moves: int,
    knot_steps: int,
    terminal: FloatArray | None,
    v_max: float,
    dv_max: float,
    travel: float,
    pressure: tuple[float, float] | None,
    slack_weight: float,
) -> CondensedQP:
    """The QP over ``horizon`` samples with ``moves`` blocked commands and the road at
    knots every ``knot_steps`` samples (module docstring). ``terminal``: the cost-to-go
    matrix at the horizon (None: none); ``v_max`` (V), ``dv_max`` (V per sample) the hard
    limits; ``travel`` (m) and ``pressure`` (``(p_lo, p_hi)`` in Pa from the static
    charge, None: no pressure limit) the soft ones, with the slack's weight
    ``slack_weight`` (per unit of the limit, linear and quadratic)."""
    n, nh = design.n, int(horizon)
    blocks = move_blocks(nh, moves)
    nm = blocks.size
    block_of = np.repeat(np.arange(nm), blocks.astype(int))  # the move of each sample
    n_knots = int(math.ceil(nh / knot_steps)) + 1
    knot_times = np.arange(n_knots, dtype=np.float64) * (knot_steps * design.h)
    # road rate at each sample from the knot heights: the slope of its interval
    road = np.zeros((nh, n_knots))
    for k in range(nh):
        j = k // knot_steps
        road[k, j], road[k, j + 1] = -1.0, 1.0
    road /= knot_steps * design.h
    nt = n + n_knots
    # xi_k = X[k] theta + U[k] V, recursively; z_k and the cost accumulated on the way
    x_th = np.zeros((n, nt))
    x_th[:, :n] = np.eye(n)
    x_u = np.zeros((n, nm))
    h_uu = np.zeros((nm, nm))
    h_ut = np.zeros((nm, nt))
    ends = np.cumsum(blocks).astype(int)  # constraint points: the end of each move
    c_d = np.zeros(n)
    c_d[0] = 1.0
    c_p = np.zeros(n)
    c_p[4] = 1.0
    travel_u, travel_th = np.zeros((nm, nm)), np.zeros((nm, nt))
    press_u, press_th = np.zeros((nm, nm)), np.zeros((nm, nt))
    w = design.w
    for k in range(nh):
        sel = np.zeros(nm)
        sel[block_of[k]] = 1.0
        z_th = design.c_z @ x_th
        z_th[:, n:] += np.outer(design.e_z, road[k])
        z_u = design.c_z @ x_u + np.outer(design.d_z, sel)
        h_uu += z_u.T @ w @ z_u
        h_ut += z_u.T @ w @ z_th
        x_th = design.a @ x_th
        x_th[:, n:] += np.outer(design.e, road[k])
        x_u = design.a @ x_u + np.outer(design.b, sel)
        hit = np.flatnonzero(ends == k + 1)
        if hit.size:
            i = int(hit[0])
            travel_u[i], travel_th[i] = c_d @ x_u, c_d @ x_th
            press_u[i], press_th[i] = c_p @ x_u, c_p @ x_th
    if terminal is not None:
        h_uu += x_u.T @ terminal @ x_u
        h_ut += x_u.T @ terminal @ x_th
    # the objective: V's part, then the slacks (quadratic and linear); scaled so that the
    # commands' Hessian has a unit mean diagonal (the ADMM's step rho is then O(1))
    scale = nm / float(np.trace(h_uu))
    nz = nm + 2
    p = np.zeros((nz, nz))
    p[:nm, :nm] = 2.0 * scale * h_uu  # OSQP minimises 1/2 z' P z + q' z
    p[nm, nm] = p[nm + 1, nm + 1] = 2.0 * slack_weight
    q_0 = np.zeros(nz)
    q_0[nm:] = slack_weight
    q_theta = np.zeros((nz, nt))
    q_theta[:nm] = 2.0 * scale * h_ut
    # the constraints (rows scaled to the limits)
    rows_a, rows_l, rows_u, rows_lt, rows_ut = [], [], [], [], []
    big = 1.0e30

    def add(a_row: FloatArray, lo: float, hi: float, theta: FloatArray | None = None) -> None:
        rows_a.append(a_row)
        rows_l.append(lo)
        rows_u.append(hi)
        t = np.zeros(nt) if theta is None else theta
        rows_lt.append(t)
        rows_ut.append(t)

    for i in range(nm):  # |V_i| <= v_max
        row = np.zeros(nz)
        row[i] = 1.0 / v_max
        add(row, -1.0, 1.0)
    last = np.zeros(nt)
    last[design.registers.start] = 1.0 / dv_max  # the last command, a register of xi_0
    for i in range(nm if math.isfinite(dv_max) else 0):  # |V_i - V_(i-1)| <= dv_max ...
        # ... per sample: the first move against the last command; a later one against
        # the move before it over the samples between their middles (a blocked ramp)
        span = 1.0 if i == 0 else 0.5 * (blocks[i - 1] + blocks[i])
        row = np.zeros(nz)
        row[i] = 1.0 / (dv_max * span)
        if i:
            row[i - 1] = -1.0 / (dv_max * span)
        add(row, -1.0, 1.0, last if i == 0 else None)
    for i in range(nm):  # -travel - e <= d_k <= travel + e, rows over travel
        row = np.zeros(nz)
        row[:nm] = travel_u[i] / travel
        row[nm] = 1.0
        add(row, -1.0, big, -travel_th[i] / travel)
        row = row.copy()
        row[nm] = -1.0
        add(row, -big, 1.0, -travel_th[i] / travel)
    if pressure is not None:
        lo_p, hi_p = pressure
        band = 0.5 * (hi_p - lo_p)
        mid = 0.5 * (hi_p + lo_p)
        for i in range(nm):  # |p_k - mid| <= band (1 + e)
            row = np.zeros(nz)
            row[:nm] = press_u[i] / band
            row[nm + 1] = 1.0
            add(row, -1.0 + mid / band, big, -press_th[i] / band)
            row = row.copy()
            row[nm + 1] = -1.0
            add(row, -big, 1.0 + mid / band, -press_th[i] / band)
    for j in (nm, nm + 1):  # e >= 0
        row = np.zeros(nz)
        row[j] = 1.0
        add(row, 0.0, big)
    a_mat = np.array(rows_a)
    l_0, u_0 = np.array(rows_l), np.array(rows_u)
    l_theta, u_theta = np.array(rows_lt), np.array(rows_ut)
    # a row bound at +-big keeps it (never active); its theta part is dropped
    l_theta[l_0 <= -big] = 0.0
    u_theta[u_0 >= big] = 0.0
    return CondensedQP(
        p, q_0, q_theta, a_mat, l_0, u_0, l_theta, u_theta, blocks, knot_times, nm,
        (ends - 1).astype(np.int64),
    )  # fmt: skip
