"""A rigid body on pneumatic corners: what the half car and the full car share.

The body (sprung mass ``m``) heaves ``z`` (m, up), pitches ``theta`` (rad, nose-down
positive) and, on the full car, rolls ``phi`` (rad, left side up positive), small
angles, ISO 8855 axes (x forward, y left, z up). Corner ``i`` sits at ``(x_i, y_i)``
from the centre of gravity (the front at ``x = a``, the rear at ``x = -b``, the left at
``y = +t/2``), where the body moves by ``z_b,i = z - x_i theta + y_i phi``. Each corner
is the paper's quarter car without its sprung mass: a coil spring and the bellow's
stiffness ``k_i``, a damper ``c_i``, an air spring of area ``A_i`` and pressure ``p_i``
(its actuator's chamber, eq. 8 at that corner's deflection), a wheel ``m_u,i`` and a
tyre with the lift-off rule. Forces on the body, up: ``F_i = A_i p_i - k_i d_i - c_i d_i'``
with ``d_i = z_b,i - z_u,i``::

    m z''       = sum F_i + m d(t)                       (with load_weight_change: - dm g)
    I_yy theta'' = -sum x_i F_i - m h_p a_x + m g h_p theta
    I_xx phi''   =  sum y_i F_i + m h_r a_y + m g h_r phi - sum_axles k_R (phi - (z_uL - z_uR)/t)
    m_u,i z_u,i'' = -F_i - F_t,i (+- k_R/t (phi - (z_uL - z_uR)/t) on the left / right wheel)

``a_x``, ``a_y``: the manoeuvre's accelerations (:mod:`..manoeuvres`); ``h_p``, ``h_r``
the centre of gravity's height over the pitch and roll axes (``cg_height`` minus the
pitch / roll centre's); the ``m g h theta`` terms are the body's weight once its centre
of gravity has moved with the rotation (they soften pitch and roll: the quasi-static
roll per g is ``m h_r / (K_phi - m g h_r)``). ``F_t,i = k_t (z_u,i - z_r,i) + c_t (...)``
is the dynamic tyre force (positive when the tyre unloads), capped at the corner's
static tyre load ``(m_i + m_u,i) g`` with ``tire_liftoff`` (the contact force never
pulls); ``m_i`` the body mass the corner carries statically (``m b / L`` front and
``m a / L`` rear per axle, split between its sides). Coordinates are from the static
equilibrium of the scenario's mass; the inertias do not move with a mass variation.

State: the body's ``[z, z', theta, theta', (phi, phi')]``, then per corner ``[z_u, z_u',
p_as]``, then the actuators' states of each corner.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal, NamedTuple

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .._compiling import generic
from ..actuators import compiled as act
from ..status import OK, VOLUME

# the columns of the compiled corner table (n_corners, N_CORNER)
CX, CY, CMU, CK, CC, CKT, CCT, CRS, CH0, CA, CLOAD, N_CORNER = range(12)


class Axle(BaseModel):
    """One corner of an axle: its spring, damper, air spring, wheel and tyre (SI; the
    paper's quarter car without its sprung mass)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    unsprung_mass: float = Field(gt=0.0, le=1.0e4, description="wheel mass m_u (kg)")
    spring_stiffness: float = Field(ge=0.0, le=1.0e8, description="coil spring k (N/m)")
    damper_coefficient: float = Field(ge=0.0, le=1.0e7, description="damper c (N s/m)")
    tire_stiffness: float = Field(gt=0.0, le=1.0e9, description="tyre stiffness k_t (N/m)")
    tire_damping: float = Field(ge=0.0, le=1.0e7, description="tyre damping c_t (N s/m)")
    rattle_space: float = Field(gt=0.0, le=10.0, description="rattle space z_R (m)")
    air_spring_height: float = Field(gt=0.0, le=10.0, description="bellow height z_as0 (m)")
    effective_area: float = Field(gt=0.0, le=10.0, description="air spring area A_as (m^2)")
    valve_gain: float = Field(gt=0.0, le=10.0, description="valve gain sigma_pc q_as (kg/(s V))")
    bellow_stiffness: float = Field(0.0, ge=-1.0e7, le=1.0e8, description="bellow k_ap (N/m)")
    anti_roll_stiffness: float = Field(
        0.0, ge=0.0, le=1.0e7, description="anti-roll bar of the axle (N m/rad; full car)"
    )


class BodyParams(NamedTuple):
    """The compiled body (plain floats, SI)."""

    mass: float
    pitch_inertia: float
    roll_inertia: float
    pitch_arm: float  # h_p (m)
    roll_arm: float  # h_r (m)
    gravity: float
    gas_constant: float
    gas_temperature: float
    polytropic_index: float
    tire_liftoff: float
    load_weight_change: float
    n_body: int  # 2: heave and pitch, 3: and roll


class BodyModel(NamedTuple):
    """The compiled fields the half car's and the full car's models share (each has a
    NamedTuple class of its own with these fields, so each is its own type)."""

    body: BodyParams
    corners: npt.NDArray[np.float64]  # (n_corners, N_CORNER)
    arb: npt.NDArray[np.float64]  # (n_axles, 4): k_R, track, left corner, right corner
    roads: tuple[Any, ...]
    mass_variation: Any
    body_disturbance: Any
    pressure_disturbance: Any
    accel_x: Any
    accel_y: Any
    actuators: tuple[Any, ...]
    scratch: npt.NDArray[np.float64]  # (n_corners, N_SCRATCH): per-call work space


# per-corner work space of one evaluation (BodyModel.scratch)
SF, SFT, SD, SDD, SH, SZB, SZBD, SAU, N_SCRATCH = range(9)


class BodyVehicle(BaseModel):
    """The fields of a rigid-body vehicle (mixed into the half car's and the full car's
    ``[vehicle]`` tables): the body, its geometry and one :class:`Axle` front and rear."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    preset: Literal["passenger_car", "paper_car"] = Field(
        "passenger_car",
        description="the parameter set the fields not given take: 'passenger_car' (a "
        "published air-spring car, docs/paper-notes.md) or 'paper_car' (the paper's "
        "Table 1 corners)",
    )
    sprung_mass: float = Field(gt=0.0, le=1.0e5, description="body mass m (kg)")
    pitch_inertia: float = Field(gt=0.0, le=1.0e6, description="I_yy (kg m^2)")
    cg_to_front: float = Field(gt=0.0, le=10.0, description="a: CG to the front axle (m)")
    cg_to_rear: float = Field(gt=0.0, le=10.0, description="b: CG to the rear axle (m)")
    cg_height: float = Field(ge=0.0, le=5.0, description="CG height above the ground (m)")
    pitch_centre_height: float = Field(
        0.0, ge=0.0, le=5.0, description="pitch axis height (m); h_p = cg_height minus it"
    )
    front: Axle = Field(description="a front corner")
    rear: Axle = Field(description="a rear corner")
    gas_constant: float = Field(287.5, gt=0.0, le=1.0e5, description="R (J/(kg K))")
    polytropic_index: float = Field(1.4, ge=1.0, le=2.0, description="kappa (-)")
    gas_temperature: float = Field(293.15, gt=0.0, le=2000.0, description="T (K)")
    gravity: float = Field(9.81, gt=0.0, le=100.0, description="g (m/s^2)")
    tire_liftoff: bool = Field(True, description="the contact force never pulls the wheel")
    load_weight_change: bool = Field(
        False, description="a sprung-mass variation also changes the weight (not only inertia)"
    )
    air_load_share: float = Field(
        1.0,
        ge=0.0,
        le=1.0,
        description="the share of each corner's static weight its air spring carries (the "
        "rest a coil preload): sets each corner's charge for the valve",
    )

    presets: ClassVar[dict[str, dict[str, Any]]] = {}

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data: Any) -> Any:
        """Fill what the table leaves out from its preset (the axles key by key)."""
        if not isinstance(data, dict):
            return data
        name = data.get("preset", "passenger_car")
        preset = cls.presets.get(name)
        if preset is None:
            return data
        out = dict(preset)
        for key, value in data.items():
            if key in ("front", "rear") and isinstance(value, dict):
                out[key] = {**preset.get(key, {}), **value}
            else:
                out[key] = value
        return out

    @property
    def wheelbase(self) -> float:
        return self.cg_to_front + self.cg_to_rear


def corner_row(axle: Axle, x: float, y: float, load: float) -> list[float]:
    """A row of the compiled corner table (``CX`` .. ``CLOAD``)."""
    row = [0.0] * N_CORNER
    row[CX], row[CY], row[CMU] = x, y, axle.unsprung_mass
    row[CK] = axle.spring_stiffness + axle.bellow_stiffness
    row[CC], row[CKT], row[CCT] = axle.damper_coefficient, axle.tire_stiffness, axle.tire_damping
    row[CRS], row[CH0], row[CA] = axle.rattle_space, axle.air_spring_height, axle.effective_area
    row[CLOAD] = load
    return row


# ------------------------------------------------------------------ compiled dynamics


class BodyFunctions(NamedTuple):
    """The compiled functions of a rigid body with ``NB`` degrees of freedom (2: heave
    and pitch; 3: and roll) on ``N`` corners, the counts constants of their machine code
    (loops over the corners unrolled, the roll pruned from the half car's)."""

    rhs: Any
    check: Any
    measure: Any
    metric_inputs: Any
    record: Any


def body_functions(NB: int, N: int) -> BodyFunctions:  # noqa: N803  (the constants)
    """:class:`BodyFunctions` for ``NB`` body degrees of freedom on ``N`` corners."""
    # exo = (m_s, dm, d, p_dist, a_x, a_y, roads (z_r, z_r' per wheel, flat), actuator inputs)

    @generic  # closures over NB, N: inlined into the cached loop, not cached themselves
    def _evaluate(model: Any, x: Any, exo: Any) -> tuple[float, float, float]:
        """Every corner's forces into ``model.scratch`` and the body's accelerations
        ``(z'', theta'', phi'')`` at state x; the wheels' accelerations in ``SAU``."""
        b = model.body
        cs = model.corners
        s = model.scratch
        nb = NB
        n = N
        z, zd, th, thd = x[0], x[1], x[2], x[3]
        ph = x[4] if nb == 3 else 0.0
        phd = x[5] if nb == 3 else 0.0
        roads = exo[6]
        f_sum = 0.0
        m_pitch = 0.0
        m_roll = 0.0
        for i in range(n):
            j = 2 * nb + 3 * i
            xi, yi = cs[i, CX], cs[i, CY]
            zb = z - xi * th + yi * ph
            zbd = zd - xi * thd + yi * phd
            zu, zud, p = x[j], x[j + 1], x[j + 2]
            d = zb - zu
            dd = zbd - zud
            ft = cs[i, CKT] * (zu - roads[2 * i]) + cs[i, CCT] * (zud - roads[2 * i + 1])
            if b.tire_liftoff != 0.0 and ft > cs[i, CLOAD]:
                ft = cs[i, CLOAD]  # the contact force (static load - F_t) never negative
            f = cs[i, CA] * p - cs[i, CK] * d - cs[i, CC] * dd
            s[i, SF], s[i, SFT], s[i, SD], s[i, SDD] = f, ft, d, dd
            s[i, SH], s[i, SZB], s[i, SZBD] = cs[i, CH0] + d, zb, zbd
            s[i, SAU] = (-f - ft) / cs[i, CMU]
            f_sum += f
            m_pitch -= xi * f
            m_roll += yi * f
        m_s, dm = exo[0], exo[1]
        z_acc = f_sum / m_s + exo[2]
        if b.load_weight_change != 0.0:
            z_acc -= dm * b.gravity / m_s
        th_acc = m_pitch - m_s * b.pitch_arm * exo[4] + m_s * b.gravity * b.pitch_arm * th
        th_acc /= b.pitch_inertia
        ph_acc = 0.0
        if nb == 3:
            arb = model.arb
            for k in range(arb.shape[0]):
                left, right = int(arb[k, 2]), int(arb[k, 3])
                jl, jr = 2 * nb + 3 * left, 2 * nb + 3 * right
                rel = ph - (x[jl] - x[jr]) / arb[k, 1]
                m_roll -= arb[k, 0] * rel
                s[left, SAU] += arb[k, 0] / arb[k, 1] * rel / cs[left, CMU]
                s[right, SAU] -= arb[k, 0] / arb[k, 1] * rel / cs[right, CMU]
            ph_acc = m_roll + m_s * b.roll_arm * exo[5] + m_s * b.gravity * b.roll_arm * ph
            ph_acc /= b.roll_inertia
        return z_acc, th_acc, ph_acc

    @generic
    def body_rhs(model: Any, x: Any, u: Any, exo: Any, dx: Any) -> None:
        """dx/dt of the rigid body on its corners (module docstring)."""
        b = model.body
        nb = NB
        s = model.scratch
        n = N
        za, tha, pha = _evaluate(model, x, exo)
        dx[0], dx[1], dx[2], dx[3] = x[1], za, x[3], tha
        if nb == 3:
            dx[4], dx[5] = x[5], pha
        n_act = (x.shape[0] - 2 * nb - 3 * n) // n
        for i in range(n):
            j = 2 * nb + 3 * i
            a = model.actuators[i]
            aexo = exo[7][i]
            ja = 2 * nb + 3 * n + n_act * i
            dx[j], dx[j + 1] = x[j + 1], s[i, SAU]
            # eq. (8) at the corner, plus the lumped pressure disturbance of eq. (11)
            p_c = act.compression_pressure(a, x[j + 2])
            inflow = act.chamber_inflow(a, p_c, x, ja, u[i], aexo, b.gas_constant,
                                        b.gas_temperature, model.corners[i, CA])  # fmt: skip
            dx[j + 2] = b.polytropic_index / s[i, SH] * (inflow - p_c * s[i, SDD]) + exo[3]
            act.actuator_rates(a, x, ja, u[i], aexo, dx)

    @generic
    def body_check(model: Any, x: Any) -> int:
        """``VOLUME`` if a corner's bellow height is not positive, or an actuator's status."""
        nb = NB
        cs = model.corners
        z, th = x[0], x[2]
        ph = x[4] if nb == 3 else 0.0
        for i in range(N):
            j = 2 * nb + 3 * i
            if cs[i, CH0] + z - cs[i, CX] * th + cs[i, CY] * ph - x[j] <= 0.0:
                return VOLUME
            status = act.actuator_check(model.actuators[i], x[j + 2])
            if status != OK:
                return status
        return OK

    @generic
    def body_measure(model: Any, x: Any, exo: Any, y: Any) -> Any:
        """Each corner's eight channels (``CORNER_CHANNELS``), then the body's (heave,
        pitch, roll and their rates and accelerations; the half car without roll)."""
        nb = NB
        s = model.scratch
        cs = model.corners
        n = N
        za, tha, pha = _evaluate(model, x, exo)
        for i in range(n):
            j = 2 * nb + 3 * i
            k = 8 * i
            y[k], y[k + 1] = s[i, SZB], s[i, SZBD]
            y[k + 2], y[k + 3], y[k + 4] = x[j], x[j + 1], x[j + 2]
            y[k + 5] = s[i, SAU]
            y[k + 6] = za - cs[i, CX] * tha + cs[i, CY] * pha
            y[k + 7] = s[i, SD]
        k = 8 * n
        y[k], y[k + 1], y[k + 2] = x[0], x[1], za
        y[k + 3], y[k + 4], y[k + 5] = x[2], x[3], tha
        if nb == 3:
            y[k + 6], y[k + 7], y[k + 8] = x[4], x[5], pha
        return (za, tha, pha)

    @generic
    def relative_tire_force(model: Any, i: int, exo: Any) -> float:
        """RTF (eq. 12) of corner ``i``: its dynamic tyre load over its static load (the
        weight change of a mass variation shared by the corners as their static loads)."""
        b = model.body
        load = model.corners[i, CLOAD]
        dw = 0.0
        if b.load_weight_change != 0.0:
            dw = exo[1] * b.gravity * load / total_load(model)
        return (model.scratch[i, SFT] + dw) / (load + dw)

    @generic
    def total_load(model: Any) -> float:
        total = 0.0
        for i in range(N):
            total += model.corners[i, CLOAD]
        return total

    @generic
    def body_metric_inputs(model: Any, x: Any, exo: Any, aux: Any, m: Any) -> None:
        """``[z'', theta'', (phi'')]``, then each corner's RSD, each corner's RTF, each
        corner's p_as, |theta|, |a_x|, (|phi|, |a_y|), then z (settling)."""
        nb = NB
        cs = model.corners
        n = N
        m[0], m[1] = aux[0], aux[1]
        k = 2
        if nb == 3:
            m[2] = aux[2]
            k = 3
        for i in range(n):
            m[k + i] = model.scratch[i, SD] / cs[i, CRS]
            m[k + n + i] = relative_tire_force(model, i, exo)
            m[k + 2 * n + i] = x[2 * nb + 3 * i + 2]
        k += 3 * n
        m[k], m[k + 1] = x[2], exo[4]
        if nb == 3:
            m[k + 2], m[k + 3] = x[4], exo[5]
            k += 2
        m[k + 2] = x[0]

    @generic
    def body_record(
        model: Any, x: Any, exo: Any, aux: Any, m: Any, u: Any, u_cmd: Any, vals: Any
    ) -> None:
        """The body's columns, then each corner's (``CORNER_COLUMNS``), then the actuators'."""
        nb = NB
        s = model.scratch
        cs = model.corners
        n = N
        vals[0], vals[1], vals[2] = x[0], x[1], aux[0]
        vals[3], vals[4], vals[5] = x[2], x[3], aux[1]
        k = 6
        if nb == 3:
            vals[6], vals[7], vals[8] = x[4], x[5], aux[2]
            k = 9
        vals[k], vals[k + 1], vals[k + 2] = exo[4], exo[5], exo[0]
        k += 3
        base_ratios = nb
        roads = exo[6]
        for i in range(n):
            j = 2 * nb + 3 * i
            vals[k], vals[k + 1] = s[i, SZB], x[j]
            vals[k + 2], vals[k + 3], vals[k + 4] = x[j + 1], x[j + 2], roads[2 * i]
            vals[k + 5] = roads[2 * i + 1]
            vals[k + 6] = aux[0] - cs[i, CX] * aux[1] + cs[i, CY] * aux[2]
            vals[k + 7] = s[i, SAU]
            vals[k + 8], vals[k + 9] = u[i], u_cmd[i]
            vals[k + 10] = s[i, SFT]
            vals[k + 11] = m[base_ratios + i]
            vals[k + 12] = m[base_ratios + n + i]
            vals[k + 13] = s[i, SD]
            k += N_CORNER_COLUMNS
        n_act = (x.shape[0] - 2 * nb - 3 * n) // n
        for i in range(n):
            ja = 2 * nb + 3 * n + n_act * i
            k = act.actuator_record(
                model.actuators[i], x[2 * nb + 3 * i + 2], x, ja, exo[7][i], vals, k
            )

    return BodyFunctions(body_rhs, body_check, body_measure, body_metric_inputs, body_record)


#: Each corner's recorded columns (after the body's), as the quarter car names them.
CORNER_COLUMNS = (
    ("z_s", "m", "body displacement above the corner"),
    ("z_u", "m", "wheel displacement"),
    ("z_u_dot", "m/s", "wheel velocity"),
    ("p_as", "Pa", "air-spring pressure from its charge"),
    ("z_r", "m", "road height under the wheel"),
    ("z_r_dot", "m/s", "road height rate"),
    ("z_s_ddot", "m/s^2", "body acceleration above the corner"),
    ("z_u_ddot", "m/s^2", "wheel acceleration"),
    ("u", "V", "valve command applied (after the limit)"),
    ("u_cmd", "V", "valve command asked by the controller"),
    ("F_t", "N", "dynamic tyre force (positive when the tyre unloads)"),
    ("RSD", "-", "relative suspension deflection d / z_R"),
    ("RTF", "-", "dynamic tyre load over the corner's static load (1 at lift-off)"),
    ("deflection", "m", "suspension deflection z_s - z_u"),
)
N_CORNER_COLUMNS = len(CORNER_COLUMNS)


def peak_ratio(value: float) -> float:
    """A guard for the per-g metrics (no manoeuvre: NaN)."""
    return value if math.isfinite(value) else math.nan
