"""Full-vehicle LQR with a steady-state Kalman filter, for the half and the full car (a
whole-vehicle controller; docs/controllers.md, "Full-vehicle LQR").

**Design model**, assembled when the run is built from the scenario's own vehicle
(:class:`~.interface.VehicleDesign`: the corners' places from the ``[vehicle]`` table,
its inertias, anti-roll bars and CG heights; each corner's nominal quarter car, whose
sprung masses sum to the controller's nominal mass) and valves: the rigid body of
:mod:`..vehicles.rigid_body` linearised at the static equilibrium, in the relative state

    xi = [d_i, e_i, q', z_u,i', p_i, (s_i)]

``d_i = z_b,i - z_u,i`` each corner's deflection, ``e_i = z_u,i - z_r,i`` its tyre
deflection, ``q = [z, theta, (phi)]`` the body's heave, pitch (and roll), ``z_u,i'`` the
wheels' velocities, ``p_i`` the chambers' pressures from their charges and, with the
valve (``[actuator] model = "valve"``), its spool ``s_i`` in volts (``U_fs`` times the
stroke: the first-order lag ``s' = (u - s)/tau``; the dead band and slew limit are left
out). The chamber is eq. (8) at the corner: ``p_i' = kappa/z_as0 (R T k_v s_i / A_i -
p_0,i d_i')`` with the corner's own charge ``p_0,i`` (its static pressure: the gas
stiffness of the absolute-pressure air spring) and the valve's small-signal gain at that
charge (``ValveActuator.equivalent_valve_gain``; the ideal actuator: ``k_v u``, no
``p_0``). The road enters only through its velocities ``z_r,i'`` (an absolute height
cannot be seen from the car); the weight's moment ``m g h theta`` (and ``phi``) acts on
the body's attitude relative to the plane through the four contact points, the least-
squares fit of ``d_i + e_i`` (exact on a flat road: then ``xi = M x`` and the model is
the vehicle's own linearisation, tests/test_whole_vehicle_controllers.py).

**Cost** (``control.lqr``, continuous time)::

    J = int  q_heave a_z^2 + q_pitch a_theta^2 + q_roll a_phi^2
           + q_travel sum (d_i / z_R,i)^2 + q_tire sum (k_t,i e_i / W_i)^2 + r_u sum u_i^2  dt

``a`` the body's heave, pitch and roll accelerations, by default (``frequency_weighting``)
through ISO 2631-1's weightings in the comfort band (Wk's acceleration-velocity transition
and upward step for heave, We's transition for pitch and roll, without the band limits),
realised as filter states the controller runs on its estimate: the default weights are
the vibration total value's factors squared (1, 0.40^2, 0.63^2), so the acceleration
cost is the integrand of ``vtv^2``. Travel as a share of the rattle space ``z_R``, the
tyre load as a share of the corner's static load ``W_i`` (the RSD and RTF of the
metrics); every valve's voltage. The accelerations carry no ``u`` term: no cross
weight; ``u = -K [xi; w]``.

**Estimator**: a steady-state Kalman filter (``control.dlqe`` on the model discretised at
the sample period, ZOH) on each corner's ``deflection``, ``p_as``, ``z_s_ddot`` (the
body's acceleration above the corner) and ``z_u_ddot`` (the wheel's: it pins the tyre
deflection, ``k_t e_i = -m_u z_u'' - F_i``, which the body's channels see only through
the weight's moment; without it the filter put the weight's moment on a tilted road,
which its model cannot see, into the tyre deflections, and the loop rolled the car by
0.1 rad on a class A road), driven by each wheel's road velocity (white for an
ISO 8608 road at constant speed, ``road_intensity``; the tracks taken independent), a
force at each corner on the body (``body_noise``: the acceleration of the corner's mass
share, for the unknown load and springs) and each chamber's pressure rate
(``pressure_noise``). Each step corrects the prior with the measurement, runs the
weighting filters on the estimated accelerations, applies ``u`` clipped to the valve
limit and predicts with the applied voltages (so saturation does not wind the estimate
up), as :mod:`.lqr` does for one corner. :mod:`.lqr` is the quarter car's (a per-corner
design); this one couples the corners through the body.

**Disturbances** (``body_disturbance`` > 0, the default): the model above knows no
braking, turning or load: a manoeuvre's inertial moments (``m h a_x``, ``m h a_y``) and a
load away from the design's are, to it, unexplained heave, pitch and roll accelerations
``delta``. Without them in the model the filter explained a steady turn's roll by the
tyres and the road's tilt and the loop rolled the car further, to a valve's limit and an
empty chamber (the whole-car study: every run braking in a turn stopped, docs/paper-notes.md
"The realistic study on a whole car"). ``delta`` is appended to the state, ``delta' =
-DISTURBANCE_DECAY delta + noise`` (intensity ``body_disturbance`` per mode), acting on
the body's accelerations: the filter estimates it from the measured accelerations and
deflections, and the LQR, solved on the extended model (the weights unchanged, the body's
accelerations including ``delta``), acts on it too: the car leans against the turn and the
braking as far as the cost on travel and tyre load wants. ``body_disturbance = 0``: the
design without it.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..actuators.valve import ValveActuator
from ..vehicles.body_vehicle import RigidBodyVehicle
from ..vehicles.interface import CornerParameters
from ..weighting import iso2631_we_sos_analog, iso2631_wk_sos_analog
from .interface import CompiledController, ControllerConfig, register_controller
from .modal_skyhook import (
    BODY_VEHICLE_CHANNELS,
    channel_index,
    modal_matrix,
    rigid_body,
    vehicle_design,
)

FloatArray = npt.NDArray[np.float64]

# the design block's header: corners, body DOFs, xi's size, the filters', the measured
H_N, H_NB, H_NX, H_NW, H_NY, N_HEAD = range(6)
MEASURED_KINDS = ("deflection", "p_as", "z_s_ddot", "z_u_ddot")
DISTURBANCE_DECAY = 0.2
"""The rate (1/s) the body's unmodelled accelerations decay at in the design (module
docstring, "Disturbances"): slow against the body's modes (a braking or a turn holds for
seconds), not an integrator, so that the LQR's Riccati equation on the uncontrollable
disturbance is well posed."""
WARP_DECAY = 0.5
"""The rate (1/s) the road's warp under the wheels decays at in the design model (module
docstring): a road component no valve can move must not be a pure integrator for the
Riccati equations; 0.5 1/s at 20 m/s is a wavelength of 250 m."""


@dataclasses.dataclass(frozen=True)
class LinearModel:
    """``xi' = A xi + B u + E z_r'`` (module docstring) and where ``xi``'s parts start:
    ``d``, ``e``, ``v`` (the body's rates), ``w`` (the wheels' velocities), ``p``,
    ``s`` (the spools, if any; ``n_spool`` of them); ``acc`` (n_body, n_xi) the body's
    accelerations ``q'' = acc xi``."""

    a: FloatArray
    b: FloatArray
    e: FloatArray
    acc: FloatArray
    n_corners: int
    n_body: int
    n_spool: int

    @property
    def d(self) -> int:
        return 0

    @property
    def tyre(self) -> int:
        return self.n_corners

    @property
    def v(self) -> int:
        return 2 * self.n_corners

    @property
    def w(self) -> int:
        return 2 * self.n_corners + self.n_body

    @property
    def p(self) -> int:
        return 3 * self.n_corners + self.n_body

    @property
    def s(self) -> int:
        return 4 * self.n_corners + self.n_body


def valve_gain(corner: CornerParameters) -> float:
    """The valve's small-signal mass-flow gain (kg/(s V)) at the corner's charge: the
    mean of filling and venting (:meth:`ValveActuator.equivalent_valve_gain`; both are
    ``valve_gain`` with the default port sizing); the ideal actuator's ``valve_gain``."""
    act = corner.actuator
    if not isinstance(act, ValveActuator):
        return float(corner.valve_gain)
    at_charge = act.model_copy(update={"static_pressure": float(corner.static_pressure)})
    fill, vent = at_charge.equivalent_valve_gain(corner.valve_gain, corner.gas_temperature)
    return 0.5 * (fill + vent)


def linear_model(vehicle: RigidBodyVehicle, corners: tuple[CornerParameters, ...]) -> LinearModel:
    """The design model of ``vehicle`` on its corners' nominal quarter cars (module
    docstring), SI units."""
    n = len(corners)
    t = modal_matrix(vehicle)  # (nb, n): [1, -x_i, (y_i)] per corner
    nb = t.shape[0]
    spool = all(isinstance(c.actuator, ValveActuator) for c in corners)
    ns = n if spool else 0
    nx = 4 * n + nb + ns
    d0, e0, v0, w0, p0, s0 = 0, n, 2 * n, 2 * n + nb, 3 * n + nb, 4 * n + nb
    mass = sum(c.sprung_mass for c in corners)
    inertia = [mass, vehicle.pitch_inertia, vehicle.roll_inertia_value()][:nb]
    g = vehicle.gravity
    stiff = np.diag([0.0, mass * g * (vehicle.cg_height - vehicle.pitch_centre_height),
                     mass * g * vehicle.roll_arm()][:nb])  # fmt: skip
    plane = np.linalg.solve(t @ t.T, t)  # q of the plane through z_b,i - z_r,i = d_i + e_i
    k = np.diag([c.spring_stiffness + c.bellow_stiffness for c in corners])
    c_d = np.diag([c.damper_coefficient for c in corners])
    area = np.diag([c.effective_area for c in corners])
    m_u = np.array([c.unsprung_mass for c in corners])
    k_t = np.diag([c.tire_stiffness for c in corners])
    c_t = np.diag([c.tire_damping for c in corners])
    # each corner's force on the body, up: F = A p - k d - c (T' q' - z_u')
    force = np.zeros((n, nx))
    force[:, d0:e0] = -k
    force[:, v0:w0] = -c_d @ t.T
    force[:, w0:p0] = c_d
    force[:, p0:s0] = area
    body = t @ force  # the modal forces
    body[:, d0:e0] += stiff @ plane
    body[:, e0:v0] += stiff @ plane
    wheel = -force
    wheel[:, e0:v0] -= k_t
    wheel[:, w0:p0] -= c_t
    for k_r, track, left, right in vehicle.anti_roll_bars():
        rel = np.zeros(nx)  # phi - (z_uL - z_uR)/t = (d_L - d_R)/t
        rel[d0 + left], rel[d0 + right] = 1.0 / track, -1.0 / track
        body[2] -= k_r * rel
        wheel[left] += k_r / track * rel
        wheel[right] -= k_r / track * rel
    a = np.zeros((nx, nx))
    b = np.zeros((nx, n))
    e = np.zeros((nx, n))
    a[d0:e0, v0:w0] = t.T
    a[d0:e0, w0:p0] = -np.eye(n)
    a[e0:v0, w0:p0] = np.eye(n)
    e[e0:v0] = -np.eye(n)
    a[v0:w0] = body / np.array(inertia)[:, None]
    a[w0:p0] = wheel / m_u[:, None]
    e[w0:p0] = c_t / m_u[:, None]
    if n > nb:  # the road's warp, which the car cannot move: a slow decay (docstring)
        warp = np.linalg.svd(t)[2][nb:].T  # (n, n - nb): the patterns T does not see
        a[e0:v0, d0:v0] -= WARP_DECAY * warp @ warp.T @ np.hstack([np.eye(n), np.eye(n)])
    for i, c in enumerate(corners):
        kappa_h = c.polytropic_index / c.air_spring_height
        gain = kappa_h * c.gas_constant * c.gas_temperature * valve_gain(c) / c.effective_area
        comp = kappa_h * c.static_pressure  # the compression term on d_i'
        a[p0 + i] -= comp * a[d0 + i]
        if spool:
            a[p0 + i, s0 + i] = gain
            act = c.actuator
            assert isinstance(act, ValveActuator)
            tau = float(act.spool_time_constant)
            a[s0 + i, s0 + i] = -1.0 / tau
            b[s0 + i, i] = 1.0 / tau
        else:
            b[p0 + i, i] = gain
    return LinearModel(a, b, e, a[v0:w0].copy(), n, nb, ns)


def _filter(rows: npt.NDArray[np.float64]) -> tuple[FloatArray, ...]:
    """``(A, B, C, D)`` of the product of analog second-order sections ``rows``."""
    from scipy.signal import tf2ss

    num, den = np.array([1.0]), np.array([1.0])
    for r in rows:
        num, den = np.polymul(num, r[:3]), np.polymul(den, r[3:])
    num = np.trim_zeros(num, "f")
    return tuple(np.atleast_2d(np.asarray(m, dtype=np.float64)) for m in tf2ss(num, den))


def comfort_filters(n_body: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(A, B, C, D)`` of the comfort weightings, block-diagonal: heave through Wk's
    transition and upward step, pitch (and roll) through We's transition (ISO 2631-1
    Annex A; :mod:`..weighting`), inputs the body's accelerations."""
    parts = [_filter(iso2631_wk_sos_analog()[2:])] + [_filter(iso2631_we_sos_analog()[2:])] * (
        n_body - 1
    )
    sizes = [p[0].shape[0] for p in parts]
    nw = sum(sizes)
    a, b, c, d = (
        np.zeros((nw, nw)),
        np.zeros((nw, n_body)),
        np.zeros((n_body, nw)),
        np.zeros((n_body, n_body)),
    )
    at = 0
    for j, (fa, fb, fc, fd) in enumerate(parts):
        m = sizes[j]
        a[at : at + m, at : at + m] = fa
        b[at : at + m, j] = fb[:, 0]
        c[j, at : at + m] = fc[0]
        d[j, j] = fd[0, 0]
        at += m
    return a, b, c, d


def _control() -> Any:
    try:
        import control
    except ImportError:
        raise ValueError(
            "controller 'full_lqr' is designed with python-control, which is not installed: "
            "pip install 'pneumatic-suspension[control]'"
        ) from None
    return control


class FullLqrConfig(ControllerConfig):
    """LQR on the whole vehicle's linear model with its valves, a steady-state Kalman
    filter on every corner's deflection, pressure, body and wheel accelerations (module
    docstring)."""

    name: Literal["full_lqr"] = "full_lqr"
    # defaults tuned on the full car's passenger preset, real valves (docs/controllers.md)
    q_heave: float = Field(1.0, ge=0.0, le=1.0e9, description="weight on a_z^2 (s^4/m^2)")
    q_pitch: float = Field(
        0.16, ge=0.0, le=1.0e9, description="weight on a_theta^2 (s^4/rad^2; vtv: 0.40^2)"
    )
    q_roll: float = Field(
        0.397, ge=0.0, le=1.0e9, description="weight on a_phi^2 (s^4/rad^2; vtv: 0.63^2)"
    )
    q_travel: float = Field(
        0.02, ge=0.0, le=1.0e9, description="weight on (d_i / z_R)^2 per corner (m^2/s^4)"
    )
    q_tire: float = Field(
        0.05, ge=0.0, le=1.0e9, description="weight on (k_t e_i / W_i)^2 per corner (m^2/s^4)"
    )
    r_u: float = Field(3.0e-5, gt=0.0, le=1.0e9, description="weight on u_i^2 (m^2/(s^4 V^2))")
    frequency_weighting: bool = Field(
        True,
        description="weight the accelerations by ISO 2631-1 (Wk heave, We pitch and roll) "
        "in the cost; off: the plain accelerations",
    )
    road_intensity: float = Field(
        2.0e-3,
        gt=0.0,
        le=1.0e3,
        description="intensity of each wheel's road velocity the filter expects (m^2/s); "
        "ISO 8608 class C at 20 m/s: 2.0e-3",
    )
    body_noise: float = Field(
        1.0, ge=0.0, le=1.0e6, description="process noise per corner on the body (m^2/s^3)"
    )
    body_disturbance: float = Field(
        1.0,
        ge=0.0,
        le=1.0e6,
        description="intensity of the body's unmodelled heave, pitch and roll accelerations "
        "(manoeuvres, loads) the filter estimates and the LQR acts on ((m/s^2)^2/s, "
        "(rad/s^2)^2/s; 0: none, the plain design)",
    )
    pressure_noise: float = Field(
        1.0e10, ge=0.0, le=1.0e15, description="process noise on each p_as' (Pa^2/s)"
    )
    acc_noise: float = Field(
        0.05, gt=0.0, le=1.0e3, description="std of each z_s_ddot measurement (m/s^2)"
    )
    wheel_acc_noise: float = Field(
        0.05, gt=0.0, le=1.0e3, description="std of each z_u_ddot measurement (m/s^2)"
    )
    deflection_noise: float = Field(
        2.0e-4, gt=0.0, le=1.0, description="std of each deflection measurement (m)"
    )
    pressure_noise_std: float = Field(
        120.0, gt=0.0, le=1.0e6, description="std of each p_as measurement (Pa)"
    )

    scope: ClassVar[Any] = "vehicle"
    measures: ClassVar[tuple[str, ...]] = BODY_VEHICLE_CHANNELS
    parameter_names: ClassVar[tuple[str, ...]] = ("voltage_limit", "design")
    diagnostics: ClassVar[tuple[str, ...]] = (
        "heave_rate_hat", "pitch_rate_hat", "roll_rate_hat", "u_demand_max",
    )  # fmt: skip

    def vehicle_measurements(self, vehicle: Any) -> tuple[str, ...]:
        """Each corner's ``deflection``, ``p_as``, ``z_s_ddot`` and ``z_u_ddot``, as ``vehicle``
        names them."""
        rigid_body(vehicle, self.name, "lqr")
        return tuple(
            ch.name for ch in vehicle.channels() if ch.corner >= 0 and ch.kind in MEASURED_KINDS
        )

    # -- the design ------------------------------------------------------------------
    def model(self, plant: Any) -> LinearModel:
        """The design model of the :class:`VehicleDesign` ``plant``."""
        vehicle, design = vehicle_design(plant, self.name, "lqr")
        return linear_model(vehicle, design.corners)

    def extended(self, lin: LinearModel) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(A, B, acc)`` of the design model with the body's disturbances ``delta``
        appended to ``xi`` (module docstring, "Disturbances"; none with
        ``body_disturbance = 0``): ``acc`` the body's accelerations, ``delta`` included."""
        nx, nb = lin.a.shape[0], lin.n_body
        nd = nb if self.body_disturbance > 0.0 else 0
        a = np.zeros((nx + nd, nx + nd))
        a[:nx, :nx] = lin.a
        for j in range(nd):
            a[lin.v + j, nx + j] = 1.0
            a[nx + j, nx + j] = -DISTURBANCE_DECAY
        b = np.vstack([lin.b, np.zeros((nd, lin.n_corners))])
        acc = np.hstack([lin.acc, np.eye(nb)[:, :nd]])
        return a, b, acc

    def cost(self, plant: Any) -> tuple[FloatArray, ...]:
        """``(A, B, Q, R)`` of the LQ problem on ``[xi; delta; w]`` (``delta`` the body's
        disturbances, ``w`` the weighting filters' states; none without
        ``frequency_weighting``)."""
        lin = self.model(plant)
        corners = plant.corners
        n, nb = lin.n_corners, lin.n_body
        a_e, b_e, acc_e = self.extended(lin)
        nx = a_e.shape[0]
        if self.frequency_weighting:
            fa, fb, fc, fd = comfort_filters(nb)
        else:
            fa, fb, fc, fd = np.zeros((0, 0)), np.zeros((0, nb)), np.zeros((nb, 0)), np.eye(nb)
        nw = fa.shape[0]
        a = np.block([[a_e, np.zeros((nx, nw))], [fb @ acc_e, fa]])
        b = np.vstack([b_e, np.zeros((nw, n))])
        travel = np.zeros((n, nx + nw))
        tyre = np.zeros((n, nx + nw))
        for i, c in enumerate(corners):
            travel[i, lin.d + i] = 1.0 / c.rattle_space
            tyre[i, lin.tyre + i] = c.tire_stiffness / c.static_load
        comfort = np.hstack([fd @ acc_e, fc])
        cz = np.vstack([comfort, travel, tyre])
        weights = [self.q_heave, self.q_pitch, self.q_roll][:nb]
        weights += [self.q_travel] * n + [self.q_tire] * n
        q = cz.T @ np.diag(weights) @ cz
        return a, b, 0.5 * (q + q.T), self.r_u * np.eye(n)

    def gain(self, plant: Any) -> FloatArray:
        """The LQR gain ``K`` (n_corners, n_xi + n_w) on ``[xi; w]`` (``control.lqr``)."""
        control = _control()
        a, b, q, r = self.cost(plant)
        k, _, _ = control.lqr(a, b, q, r)
        return np.asarray(k, dtype=np.float64)

    def estimator(self, plant: Any, sample_period: float) -> tuple[FloatArray, ...]:
        """``(Ad, Bd, C, M)`` of the discrete Kalman filter on ``[xi; delta]`` (module
        docstring); ``C``'s rows: every corner's deflection, then its pressure, its body
        acceleration, its wheel acceleration."""
        from scipy.signal import cont2discrete

        control = _control()
        lin = self.model(plant)
        corners = plant.corners
        n, n_xi = lin.n_corners, lin.a.shape[0]
        a_e, b_e, acc_e = self.extended(lin)
        nx = a_e.shape[0]
        nd = nx - n_xi
        t = modal_matrix(plant.vehicle)
        force = np.zeros((nx, n))  # a force at each corner on the body, per its mass share
        force[lin.v : lin.w] = lin.a[lin.v : lin.w, lin.p : lin.p + n] / np.array(
            [c.effective_area for c in corners]
        )
        force[lin.v : lin.w] *= np.array([c.sprung_mass for c in corners])
        e_e = np.vstack([lin.e, np.zeros((nd, n))])
        g = np.hstack([e_e, force, np.eye(nx)[:, lin.p : lin.p + n], np.eye(nx)[:, n_xi:]])
        c = np.vstack([np.eye(nx)[lin.d : lin.d + n], np.eye(nx)[lin.p : lin.p + n],
                       t.T @ acc_e, a_e[lin.w : lin.p]])  # fmt: skip
        ad, bgd, *_ = cont2discrete((a_e, np.hstack([b_e, g]), c, 0.0), sample_period)
        bd, gd = bgd[:, :n], bgd[:, n:]
        intensity = [self.road_intensity] * n + [self.body_noise] * n + [self.pressure_noise] * n
        intensity += [self.body_disturbance] * nd
        qn = np.diag(intensity) / sample_period
        std = [self.deflection_noise] * n + [self.pressure_noise_std] * n + [self.acc_noise] * n
        std += [self.wheel_acc_noise] * n
        rn = np.diag(std) ** 2
        w = gd @ qn @ gd.T
        _, p_prior, _ = control.dlqe(ad, np.eye(nx), c, 0.5 * (w + w.T), rn)
        m = p_prior @ c.T @ np.linalg.inv(c @ p_prior @ c.T + rn)
        return ad, bd, c, m

    def parameters(self, plant: Any, sample_period: float, voltage_limit: float) -> dict[str, Any]:
        from scipy.signal import cont2discrete

        lin = self.model(plant)
        n, nb = lin.n_corners, lin.n_body
        _, _, acc_e = self.extended(lin)
        nx = acc_e.shape[1]  # xi and the body's disturbances: the filter's state
        k = self.gain(plant)
        ad, bd, c, m = self.estimator(plant, sample_period)
        if self.frequency_weighting:
            fa, fb, fc, fd = comfort_filters(nb)
            awd, bwd, *_ = cont2discrete((fa, fb, fc, fd), sample_period)
        else:
            awd, bwd = np.zeros((0, 0)), np.zeros((0, nb))
        nw = awd.shape[0]
        measured = [channel_index(plant.channels, i, kind) for kind in MEASURED_KINDS
                    for i in range(n)]  # fmt: skip
        head = [n, nb, nx, nw, len(measured), *measured]
        blocks = [k, ad, bd, c, m, acc_e, awd, bwd]
        design = np.concatenate([np.asarray(head, dtype=np.float64)]
                                + [np.ravel(x) for x in blocks])  # fmt: skip
        return {"voltage_limit": voltage_limit, "design": design}

    def build(
        self, plant: Any, sample_period: float, y0: FloatArray, *, voltage_limit: float = np.inf
    ) -> CompiledController:
        """The default packing, the prior at t = 0 from the first measurement: every
        corner's measured deflection and pressure, the rest 0."""
        ctrl = super().build(plant, sample_period, y0, voltage_limit=voltage_limit)
        lin = self.model(plant)
        g = ctrl.params[P.design :]
        nx, nw = int(g[H_NX]), int(g[H_NW])
        x0 = np.zeros(nx + nw)
        for i in range(lin.n_corners):
            x0[lin.d + i] = y0[channel_index(plant.channels, i, "deflection")]
            x0[lin.p + i] = y0[channel_index(plant.channels, i, "p_as")]
        return dataclasses.replace(ctrl, initial_state=x0)


P = FullLqrConfig.P
D = FullLqrConfig.D


@njit(cache=True)  # compiled for VEHICLE_STEP_SIGNATURE when a run first needs it
def full_lqr_step(t, y, state, p, sample_period, diag, u):
    g = p[P.design :]
    n, nb, nx, nw, ny = int(g[H_N]), int(g[H_NB]), int(g[H_NX]), int(g[H_NW]), int(g[H_NY])
    at = N_HEAD + ny
    k_at = at
    ad_at = k_at + n * (nx + nw)
    bd_at = ad_at + nx * nx
    c_at = bd_at + nx * n
    m_at = c_at + ny * nx
    acc_at = m_at + nx * ny
    aw_at = acc_at + nb * nx
    bw_at = aw_at + nw * nw
    innov = np.empty(ny)
    for i in range(ny):
        s = y[int(g[N_HEAD + i])]
        for j in range(nx):
            s -= g[c_at + i * nx + j] * state[j]
        innov[i] = s
    xi = np.empty(nx)  # the corrected estimate
    for j in range(nx):
        s = state[j]
        for i in range(ny):
            s += g[m_at + j * ny + i] * innov[i]
        xi[j] = s
    lim = p[P.voltage_limit]
    largest = 0.0
    for i in range(n):
        s = 0.0
        for j in range(nx):
            s -= g[k_at + i * (nx + nw) + j] * xi[j]
        for j in range(nw):
            s -= g[k_at + i * (nx + nw) + nx + j] * state[nx + j]
        largest = max(largest, abs(s))
        u[i] = min(max(s, -lim), lim)
    acc = np.zeros(3)
    for r in range(nb):
        s = 0.0
        for j in range(nx):
            s += g[acc_at + r * nx + j] * xi[j]
        acc[r] = s
    w_next = np.empty(nw)
    for r in range(nw):
        s = 0.0
        for j in range(nw):
            s += g[aw_at + r * nw + j] * state[nx + j]
        for j in range(nb):
            s += g[bw_at + r * nb + j] * acc[j]
        w_next[r] = s
    for r in range(nx):  # the prior one sample later, with the voltages applied
        s = 0.0
        for j in range(nx):
            s += g[ad_at + r * nx + j] * xi[j]
        for j in range(n):
            s += g[bd_at + r * n + j] * u[j]
        state[r] = s
    for r in range(nw):
        state[nx + r] = w_next[r]
    v = 2 * n
    diag[D.heave_rate_hat] = xi[v]
    diag[D.pitch_rate_hat] = xi[v + 1]
    diag[D.roll_rate_hat] = xi[v + 2] if nb == 3 else 0.0
    diag[D.u_demand_max] = largest
    return 0


register_controller(FullLqrConfig, step=full_lqr_step)
