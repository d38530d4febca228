"""Modal skyhook: dampers from the body's heave, pitch and roll to the sky, for the half
and the full car (a whole-vehicle controller; docs/controllers.md, "Modal skyhook").

The body's modal forces (positive in the sense of its coordinates: heave up, pitch
nose-down, roll left side up; :mod:`..vehicles.rigid_body`)::

    F_z = -c_heave z',   M_pitch = -c_pitch theta',   M_roll = -c_roll phi'

are shared out to the corners by the load-weighted right inverse of the corner geometry.
A corner ``i`` at ``(x_i, y_i)`` from the centre of gravity pushing the body up with
``F_i`` gives ``[F_z, M_pitch, M_roll] = T F`` with the columns ``T_i = [1, -x_i, y_i]``
(the half car: ``[1, -x_i]``, no roll). Of the corner forces that give the modal ones
exactly, the map takes the one of least ``sum F_i^2 / m_i`` (``m_i`` the body mass the
corner carries at rest, its nominal share)::

    F = W T' (T W T')^-1 [F_z, M_pitch, M_roll],   W = diag(m_i)

Why this inverse: the centre of gravity is the centroid of the corner loads
(``sum m_i x_i = sum m_i y_i = 0``), so a pure heave force goes to the corners in
proportion to the mass each carries, the share a per-corner skyhook of ``c_i = c_heave
m_i / m`` would give, and makes no pitch or roll moment; each air spring works in
proportion to the load it is charged for. On the half car ``T`` is square (2 corners, 2
modes) and the map is its inverse whatever ``W``. On the full car (4 corners, 3 modes)
the one force pattern ``T`` does not see is the warp (``FL - FR - RL + RR`` up to the
tracks), which the rigid body cannot feel but the tyres carry: the least-squares map puts
none in (the plain Moore-Penrose inverse would too, but it spreads a heave force equally
over the corners, which then pitches a car whose centre of gravity is not midway; it
also gives the roll moment to the axles by their tracks, the load-weighted one by the
loads they carry, like this car's anti-roll bars). With equal corner loads (the paper car)
both are the Moore-Penrose inverse.

**Attitude stiffness.** The inner pressure loop holds each chamber at ``p_des``, so the
absolute-pressure air spring no longer springs: its gas stiffness ``k_g,i = kappa p_0,i
A_i / z_as0`` (eq. 8 at the corner's charge ``p_0,i``; about 43 kN/m at the passenger
car's front corners, twice the coil spring) is gone, and the car rolls in a turn and
pitches in braking more than the passive car (measured: 5.7 against 4.1 deg/g of roll on
class A, docs/paper-notes.md "The realistic study on a whole car"). Each corner adds back
``-s k_g,i (d_i - sum_j w_j d_j)``, ``d`` the deflections, ``w_j = k_g,j / sum k_g``,
``s`` the ``attitude_stiffness`` share (default 1): no net heave force (the skyhook keeps
the soft heave), the gas springs' own stiffness in roll (a roll pattern ``d_i = y_i phi``
on a car symmetric left to right) and in pitch about the gas springs' stiffness centre.
With the ideal actuator (no gas stiffness, ``p_0 = 0``) it is 0.

Each corner then makes its force ``F_i + beta c_i (z_s_dot - z_u_dot)`` plus its attitude
term (``beta`` the damper cancellation of :mod:`._force_law`, ``c_i`` the corner's
damper) with the inner pressure loop of :mod:`._force_law`
(:func:`~._force_law.pressure_loop_voltage`) from
its own channels (``p_as``, ``deflection``, ``z_s_dot - z_u_dot``), its own air spring,
valve and static charge; ``p_des' = F_i'/A_i`` from the body's angular and heave
accelerations and the corner's with ``rate_feedforward``. Measured: the body's rates
``heave_dot, pitch_dot, (roll_dot)`` (an IMU) and each corner's ``z_s_dot, z_u_dot,
p_as, deflection`` (with the feedforward the accelerations: the body's and the corner's
``z_s_ddot, z_u_ddot``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..vehicles.body_vehicle import RigidBodyVehicle
from ..vehicles.full_car import FullCar
from ..vehicles.half_car import HalfCar
from ..vehicles.interface import BODY_CHANNELS, CORNER_KINDS, ChannelSpec
from ._force_law import damper_cancellation_field, pressure_gain_field, pressure_loop_voltage
from .interface import ControllerConfig, VehicleDesign, register_controller

#: Every channel a whole-vehicle controller of this package may read: the half car's
#: and the full car's (``vehicle_measurements`` picks the ones of the vehicle at hand).
BODY_VEHICLE_CHANNELS: tuple[str, ...] = (
    *(f"{c}.{k}" for v in (HalfCar, FullCar) for c in v.corners for k in CORNER_KINDS),
    *BODY_CHANNELS,
)

# the packed design block: a header, then a row per corner
H_N, H_NB, H_HEAVE, H_HEAVE_ACC, H_PITCH, H_PITCH_ACC, H_ROLL, H_ROLL_ACC, N_HEAD = range(9)
(
    R_MAP_Z, R_MAP_P, R_MAP_R, R_CANCEL, R_P0, R_KAPPA, R_RT, R_KV, R_H0, R_AREA,
    R_ZS_DOT, R_ZU_DOT, R_PAS, R_DEFL, R_ZS_ACC, R_ZU_ACC, R_K_ATT, R_W_ATT, N_ROW,
) = range(19)  # fmt: skip


def rigid_body(vehicle: Any, name: str, alternative: str) -> RigidBodyVehicle:
    """``vehicle`` if it is the half or the full car, else a ValueError naming the field
    (``alternative``: the per-corner controller to use on the quarter car)."""
    if not isinstance(vehicle, RigidBodyVehicle):
        model = getattr(vehicle, "model", type(vehicle).__name__)
        raise ValueError(
            f"controller.name = {name!r} is a whole-vehicle controller for a body on "
            f"corners (vehicle.model = 'half_car' or 'full_car'), not vehicle.model = "
            f"{model!r}; on one corner use controller.name = {alternative!r}"
        )
    return vehicle


def vehicle_design(plant: Any, name: str, alternative: str) -> tuple[RigidBodyVehicle, Any]:
    """The vehicle of a :class:`VehicleDesign` (checked by :func:`rigid_body`) and it."""
    if not isinstance(plant, VehicleDesign):
        raise ValueError(
            f"controller {name!r} is a whole-vehicle controller: it is built from a "
            f"VehicleDesign (the simulator passes one), not {type(plant).__name__}"
        )
    return rigid_body(plant.vehicle, name, alternative), plant


def modal_matrix(vehicle: RigidBodyVehicle) -> npt.NDArray[np.float64]:
    """``T`` (n_body, n_corners): the body's modal forces ``[F_z, M_pitch, (M_roll)]``
    of unit upward corner forces (columns ``[1, -x_i, (y_i)]``)."""
    places = vehicle.corner_places()
    rows = [[1.0] * len(places), [-p.x for p in places]]
    if vehicle.has_roll:
        rows.append([p.y for p in places])
    return np.array(rows, dtype=np.float64)


def corner_map(vehicle: RigidBodyVehicle, masses: Sequence[float]) -> npt.NDArray[np.float64]:
    """The load-weighted right inverse ``W T' (T W T')^-1`` (n_corners, n_body) of
    :func:`modal_matrix`, ``W = diag(masses)`` (module docstring)."""
    t = modal_matrix(vehicle)
    w = np.diag(np.asarray(masses, dtype=np.float64))
    return np.asarray(w @ t.T @ np.linalg.inv(t @ w @ t.T), dtype=np.float64)


def gas_stiffness(corner: Any) -> float:
    """``kappa p_0 A / z_as0`` (N/m): the corner's air spring's own stiffness at its
    absolute charge ``p_0`` (eq. 8 with the valve shut; 0 for the ideal actuator, whose
    chamber works on the pressure from its charge)."""
    return float(
        corner.polytropic_index * corner.static_pressure * corner.effective_area
        / corner.air_spring_height
    )  # fmt: skip


def channel_index(channels: Sequence[ChannelSpec], corner: int, kind: str) -> int:
    """Where in ``y`` the channel of ``kind`` at ``corner`` (-1: the body's) is; -1 if
    the vehicle has none."""
    for i, ch in enumerate(channels):
        if ch.kind == kind and ch.corner == corner:
            return i
    return -1


class ModalSkyhookConfig(ControllerConfig):
    """Skyhook on the body's heave, pitch and roll, shared to the corners by the
    load-weighted inverse of their geometry, each corner's force made by its own inner
    pressure loop (module docstring)."""

    name: Literal["modal_skyhook"] = "modal_skyhook"
    # defaults tuned on the full car's passenger preset, real valves (docs/controllers.md)
    c_heave: float = Field(
        20000.0, ge=0.0, le=1.0e7, description="heave skyhook damping c_heave (N s/m)"
    )
    c_pitch: float = Field(
        20000.0, ge=0.0, le=1.0e7, description="pitch skyhook damping c_pitch (N m s/rad)"
    )
    c_roll: float = Field(
        15000.0,
        ge=0.0,
        le=1.0e7,
        description="roll skyhook damping c_roll (N m s/rad; unused on the half car)",
    )
    damper_cancellation: float = damper_cancellation_field(0.83)
    pressure_gain: float = pressure_gain_field(85.0)
    attitude_stiffness: float = Field(
        1.0,
        ge=0.0,
        le=10.0,
        description="share of the air springs' gas stiffness in pitch and roll the loop "
        "adds back (-; 1: the passive car's attitude stiffness, which holding p_des takes "
        "away; 0: none)",
    )
    rate_feedforward: bool = Field(
        True,
        description="feed the rate p_des' forward (from the body's and the corners' "
        "accelerations); off: the loop follows p_des through k_p alone",
    )

    scope: ClassVar[Any] = "vehicle"
    measures: ClassVar[tuple[str, ...]] = BODY_VEHICLE_CHANNELS
    parameter_names: ClassVar[tuple[str, ...]] = (
        "c_heave", "c_pitch", "c_roll", "pressure_gain", "rate_feedforward", "voltage_limit",
        "design",
    )  # fmt: skip
    diagnostics: ClassVar[tuple[str, ...]] = ("F_heave", "M_pitch", "M_roll", "u_demand_max")

    def vehicle_measurements(self, vehicle: Any) -> tuple[str, ...]:
        """The body's rates and each corner's ``z_s_dot, z_u_dot, p_as, deflection``
        (with the feedforward the accelerations too), as ``vehicle`` names them."""
        rigid_body(vehicle, self.name, "skyhook")
        corner = ["z_s_dot", "z_u_dot", "p_as", "deflection"]
        body = ["heave_dot", "pitch_dot", "roll_dot"]
        if self.rate_feedforward:
            corner += ["z_s_ddot", "z_u_ddot"]
            body += ["heave_ddot", "pitch_ddot", "roll_ddot"]
        return tuple(
            ch.name for ch in vehicle.channels() if ch.kind in (corner if ch.corner >= 0 else body)
        )

    def parameters(self, plant: Any, sample_period: float, voltage_limit: float) -> dict[str, Any]:
        vehicle, design = vehicle_design(plant, self.name, "skyhook")
        corners = design.corners
        chans = design.channels
        nb = 3 if vehicle.has_roll else 2
        head = np.full(N_HEAD, -1.0)
        head[H_N], head[H_NB] = len(corners), nb
        for at, kind in ((H_HEAVE, "heave_dot"), (H_HEAVE_ACC, "heave_ddot"),
                         (H_PITCH, "pitch_dot"), (H_PITCH_ACC, "pitch_ddot"),
                         (H_ROLL, "roll_dot"), (H_ROLL_ACC, "roll_ddot")):  # fmt: skip
            head[at] = channel_index(chans, -1, kind)
        share = corner_map(vehicle, [c.sprung_mass for c in corners])
        k_gas = np.array([gas_stiffness(c) for c in corners])
        rows = np.zeros((len(corners), N_ROW))
        rows[:, R_K_ATT] = self.attitude_stiffness * k_gas
        rows[:, R_W_ATT] = k_gas / k_gas.sum() if k_gas.sum() > 0.0 else 0.0
        for i, c in enumerate(corners):
            row = rows[i]
            row[R_MAP_Z : R_MAP_Z + nb] = share[i]
            row[R_CANCEL] = self.damper_cancellation * c.damper_coefficient
            row[R_P0] = c.static_pressure
            row[R_KAPPA] = c.polytropic_index
            row[R_RT] = c.gas_constant * c.gas_temperature
            row[R_KV] = c.valve_gain
            row[R_H0] = c.air_spring_height
            row[R_AREA] = c.effective_area
            for at, kind in ((R_ZS_DOT, "z_s_dot"), (R_ZU_DOT, "z_u_dot"), (R_PAS, "p_as"),
                             (R_DEFL, "deflection"), (R_ZS_ACC, "z_s_ddot"),
                             (R_ZU_ACC, "z_u_ddot")):  # fmt: skip
                row[at] = channel_index(chans, i, kind)
        return {
            "c_heave": self.c_heave,
            "c_pitch": self.c_pitch,
            "c_roll": self.c_roll if nb == 3 else 0.0,
            "pressure_gain": self.pressure_gain,
            "rate_feedforward": 1.0 if self.rate_feedforward else 0.0,
            "voltage_limit": voltage_limit,
            "design": np.concatenate([head, rows.ravel()]),
        }


P = ModalSkyhookConfig.P
D = ModalSkyhookConfig.D


@njit(cache=True)  # compiled for VEHICLE_STEP_SIGNATURE when a run first needs it
def modal_skyhook_step(t, y, state, p, sample_period, diag, u):
    g = p[P.design :]
    n = int(g[H_N])
    roll = g[H_NB] == 3.0
    ff = p[P.rate_feedforward] != 0.0
    f_z = -p[P.c_heave] * y[int(g[H_HEAVE])]
    m_p = -p[P.c_pitch] * y[int(g[H_PITCH])]
    m_r = -p[P.c_roll] * y[int(g[H_ROLL])] if roll else 0.0
    f_z_dot = 0.0
    m_p_dot = 0.0
    m_r_dot = 0.0
    if ff:
        f_z_dot = -p[P.c_heave] * y[int(g[H_HEAVE_ACC])]
        m_p_dot = -p[P.c_pitch] * y[int(g[H_PITCH_ACC])]
        if roll:
            m_r_dot = -p[P.c_roll] * y[int(g[H_ROLL_ACC])]
    lim = p[P.voltage_limit]
    largest = 0.0
    d_mean = 0.0  # the gas-stiffness-weighted mean deflection and its rate
    d_mean_dot = 0.0
    for i in range(n):
        r = g[N_HEAD + i * N_ROW : N_HEAD + (i + 1) * N_ROW]
        d_mean += r[R_W_ATT] * y[int(r[R_DEFL])]
        d_mean_dot += r[R_W_ATT] * (y[int(r[R_ZS_DOT])] - y[int(r[R_ZU_DOT])])
    for i in range(n):
        r = g[N_HEAD + i * N_ROW : N_HEAD + (i + 1) * N_ROW]
        rate = y[int(r[R_ZS_DOT])] - y[int(r[R_ZU_DOT])]
        f = r[R_MAP_Z] * f_z + r[R_MAP_P] * m_p + r[R_MAP_R] * m_r + r[R_CANCEL] * rate
        f -= r[R_K_ATT] * (y[int(r[R_DEFL])] - d_mean)  # the gas springs' attitude stiffness
        f_dot = 0.0
        if ff:
            acc = y[int(r[R_ZS_ACC])] - y[int(r[R_ZU_ACC])]
            f_dot = r[R_MAP_Z] * f_z_dot + r[R_MAP_P] * m_p_dot + r[R_MAP_R] * m_r_dot
            f_dot += r[R_CANCEL] * acc - r[R_K_ATT] * (rate - d_mean_dot)
        area = r[R_AREA]
        v = pressure_loop_voltage(
            f / area, f_dot / area, y[int(r[R_PAS])], y[int(r[R_DEFL])], rate,
            p[P.pressure_gain], r[R_P0], r[R_KAPPA], r[R_RT], r[R_KV], r[R_H0], area,
        )  # fmt: skip
        largest = max(largest, abs(v))
        u[i] = min(max(v, -lim), lim)
    diag[D.F_heave] = f_z
    diag[D.M_pitch] = m_p
    diag[D.M_roll] = m_r
    diag[D.u_demand_max] = largest
    return 0


register_controller(ModalSkyhookConfig, step=modal_skyhook_step)
