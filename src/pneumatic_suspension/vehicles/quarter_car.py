"""The pneumatic quarter car (paper eqs. 1-11): ``[vehicle] model = "quarter_car"``, the
default; its parameters are the scenario's ``[plant]`` table
(:class:`~pneumatic_suspension.parameters.QuarterCarParameters`).

State (SI units, positive up, from the static equilibrium)::

    z_s      sprung-mass (body) displacement, m
    z_s_dot  body velocity, m/s
    z_u      unsprung-mass (wheel) displacement, m
    z_u_dot  wheel velocity, m/s
    p_as     air-spring working pressure P_as, Pa (eq. 4: F_a = A_as P_as)

then the actuator's (the valve's spool). The paper's fifth state ``x5 = A_as P_as / m_ch``
(eq. 9) is derived from it: with a sprung mass that varies in time the pressure is the
physical state, the acceleration ``x5`` is not. Input: one valve command ``u`` (V).

One corner, one wheel; its measurement channels are :data:`~.interface.CORNER_CHANNELS`
(the five states, the wheel and body accelerations of eq. 1, the deflection
``z_s - z_u``). The dynamics are written once, in :func:`forces` and :func:`_rhs`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Literal, NamedTuple

import numpy as np
import numpy.typing as npt
from pydantic import Field

from .._compiling import inlined
from .._signals import Signal, signal_eval, zero_signal
from ..actuators import compiled as act
from ..actuators.ideal import IdealParams
from ..actuators.interface import ActuatorConfig, Column, CornerGas
from ..parameters import PlantParams, QuarterCarParameters
from ..status import VOLUME
from . import compiled
from .interface import (
    CORNER_CHANNELS,
    ChannelSpec,
    CornerParameters,
    Equilibrium,
    MetricLayout,
    StateSpec,
    VehicleModel,
    Wheel,
)

if TYPE_CHECKING:
    from ..scenario import Scenario

N_STATES = 5
STATES = (
    StateSpec("z_s", "m", "body displacement"),
    StateSpec("z_s_dot", "m/s", "body velocity"),
    StateSpec("z_u", "m", "wheel displacement"),
    StateSpec("z_u_dot", "m/s", "wheel velocity"),
    StateSpec("p_as", "Pa", "air-spring pressure from its charge"),
)
COLUMNS = (
    *(Column(s.name, s.unit, s.description) for s in STATES),
    Column("z_r", "m", "road height under the wheel"),
    Column("z_r_dot", "m/s", "road height rate"),
    Column("z_s_ddot", "m/s^2", "body acceleration (eq. 1)"),
    Column("z_u_ddot", "m/s^2", "wheel acceleration"),
    Column("u", "V", "valve command applied (after the limit)"),
    Column("u_cmd", "V", "valve command asked by the controller"),
    Column("F_t", "N", "dynamic tyre force (eq. 2, with lift-off)"),
    Column("RSD", "-", "relative suspension deflection (z_s - z_u)/z_R (eq. 13)"),
    Column("RTF", "-", "relative dynamic tyre force (eq. 12; 1 at lift-off)"),
    Column("m_s", "kg", "true sprung mass"),
    Column("x5", "m/s^2", "the paper's state A_as p_as / m_s (eq. 9)"),
)
CHANNELS = tuple(
    ChannelSpec(name, name, kind.unit, 0, kind.description)
    for name, kind in CORNER_CHANNELS.items()
)
WHEELS = (Wheel("wheel", 0.0, 0.0),)
LAYOUT = MetricLayout(
    accelerations=(("z_s_ddot", "wk"),),
    ratios=("RSD", "RTF"),
    commands=("u",),
    settle=("z_s",),
    names=(
        ("rms_acc", "rms", 0),
        ("peak_acc", "peak", 0),
        ("rms_acc_weighted", "rms_paper", 0),
        ("rms_acc_wk", "rms_weighted", 0),
        ("vdv", "vdv", 0),
        ("max_abs_rsd", "max_abs", 0),
        ("rsd_within_limit", "within_limit", 0),
        ("max_abs_rtf", "max_abs", 1),
        ("rtf_within_limit", "within_limit", 1),
        ("rms_u", "rms_command", 0),
        ("max_abs_u", "max_abs_command", 0),
        ("ppf_min_margin", "min_margin", 0),
        ("settling_time", "settling_time", 0),
        ("window_start", "window_start", 0),
        ("window_end", "window_end", 0),
        ("n_samples", "n_samples", 0),
    ),
)


class QuarterCar(VehicleModel):
    """The paper's quarter car (module docstring); its parameters are ``[plant]``."""

    model: Literal["quarter_car"] = Field(
        "quarter_car", description="the vehicle: 'quarter_car' (the paper's; [plant] holds it)"
    )
    corners: ClassVar[tuple[str, ...]] = ("corner",)
    output_columns: ClassVar[tuple[str, ...]] = ("F_t", "RTF", "RSD")

    def vehicle_states(self) -> tuple[StateSpec, ...]:
        return STATES

    def channels(self) -> tuple[ChannelSpec, ...]:
        return CHANNELS

    def wheels(self, scenario: Scenario) -> tuple[Wheel, ...]:
        return WHEELS

    def record_columns(self, actuator: ActuatorConfig) -> tuple[Column, ...]:
        return (*COLUMNS, *actuator.record_columns)

    def metric_layout(self) -> MetricLayout:
        return LAYOUT

    def plot_signals(self) -> tuple[str, ...]:
        return ("z_s", "z_s_ddot", "RSD", "RTF", "u", "z_r")

    def equilibrium(self, scenario: Scenario) -> Equilibrium:
        p = scenario.plant
        n = N_STATES + len(scenario.actuator.state_names)
        load = (p.sprung_mass + p.unsprung_mass) * p.gravity
        return Equilibrium(np.zeros(n), (load,), (p.sprung_mass,))

    def nominal_mass(self, scenario: Scenario, given: float | None = None) -> float:
        """``given``, else Table 1's 550 kg (``QuarterCarParameters``' default sprung mass:
        the paper's controllers are designed for it, whatever ``plant.sprung_mass``)."""
        if given is not None:
            return float(given)
        return float(QuarterCarParameters().sprung_mass)

    def corner(self, scenario: Scenario, c: int, nominal_mass: float) -> CornerParameters:
        p = scenario.plant
        return CornerParameters(
            name=self.corners[c],
            sprung_mass=float(nominal_mass),
            unsprung_mass=p.unsprung_mass,
            spring_stiffness=p.spring_stiffness,
            damper_coefficient=p.damper_coefficient,
            tire_stiffness=p.tire_stiffness,
            tire_damping=p.tire_damping,
            rattle_space=p.rattle_space,
            air_spring_height=p.air_spring_height,
            gas_constant=p.gas_constant,
            effective_area=p.effective_area,
            polytropic_index=p.polytropic_index,
            gas_temperature=p.gas_temperature,
            valve_gain=p.valve_gain,
            bellow_stiffness=0.0,
            gravity=p.gravity,
            tire_liftoff=p.tire_liftoff,
            load_weight_change=p.load_weight_change,
            static_pressure=scenario.actuator.static_pressure_offset(),
            static_load=(nominal_mass + p.unsprung_mass) * p.gravity,
            actuator=scenario.actuator,
            index=c,
        )

    def corner_gas(self, scenario: Scenario, c: int) -> CornerGas:
        """What the actuator at corner ``c`` is sized from."""
        return CornerGas(scenario.plant.valve_gain, scenario.plant.gas_temperature)

    def initial_state(self, scenario: Scenario) -> npt.NDArray[np.float64]:
        x = [*scenario.initial_state.as_array(), *scenario.actuator.initial_state()]
        return np.ascontiguousarray(x, dtype=np.float64)

    def compiled(
        self, scenario: Scenario, roads: Sequence[Signal], actuators: Sequence[Any]
    ) -> QuarterCarModel:
        sim = scenario.simulation
        dist = scenario.disturbances
        return QuarterCarModel(
            scenario.plant.compiled(),
            (roads[0],),
            dist.mass_variation.build(sim.duration, sim.dt),
            dist.body.build(sim.duration, sim.dt),
            dist.pressure.build(sim.duration, sim.dt),
            (actuators[0],),
        )

    def check(self, scenario: Scenario) -> None:
        x0, p = scenario.initial_state, scenario.plant
        height = p.air_spring_height + x0.z_s - x0.z_u
        if height <= 0.0:
            raise ValueError(
                "initial_state: air-spring height z_as0 + z_s - z_u = "
                f"{height:.4g} m must be > 0 (the volume of eq. 6 must be positive)"
            )
        scenario.actuator.check_initial(x0.p_as, "initial_state.p_as")
        if scenario.manoeuvres:
            raise ValueError(
                "manoeuvres: the quarter car has no pitch or roll for a braking or a turn to "
                "act on; use vehicle.model = 'half_car' (braking) or 'full_car'"
            )
        variation = scenario.disturbances.mass_variation
        if variation.type != "zero":
            lowest = variation.lowest(scenario.simulation.duration, scenario.simulation.dt)
            if p.sprung_mass + lowest <= 0.0:
                raise ValueError(
                    f"disturbances.mass_variation: the true sprung mass plant.sprung_mass + "
                    f"variation reaches {p.sprung_mass + lowest:.4g} kg during the run "
                    f"(lowest variation {lowest:.4g} kg, plant.sprung_mass = "
                    f"{p.sprung_mass:.4g} kg); it must stay > 0 kg"
                )


class QuarterCarModel(NamedTuple):
    """The compiled quarter car: parameters, the road under its wheel, the exogenous
    signals and its actuator.

    ``mass_variation`` (kg) is added to ``params.sprung_mass``; ``body_disturbance`` is
    d(t) on the body acceleration (m/s^2, eq. 11); ``pressure_disturbance`` is the lumped
    pressure-rate error (Pa/s) on the pressure dynamics (eq. 11's p0 + p(t), there written
    in the units of x5: ``x6 = A_as/m_s * pressure_disturbance``).
    """

    params: PlantParams
    roads: tuple[Signal]
    mass_variation: Signal
    body_disturbance: Signal
    pressure_disturbance: Signal
    actuators: tuple[Any]


def corner_model(corner: CornerParameters) -> QuarterCarModel:
    """The compiled quarter car of a corner's nominal parameters, on a flat road with no
    disturbance and the paper's actuator (what a per-corner design linearises)."""
    z = zero_signal()
    params = PlantParams(
        float(corner.sprung_mass),
        float(corner.unsprung_mass),
        float(corner.spring_stiffness),
        float(corner.damper_coefficient),
        float(corner.tire_stiffness),
        float(corner.tire_damping),
        float(corner.rattle_space),
        float(corner.air_spring_height),
        float(corner.gas_constant),
        float(corner.effective_area),
        float(corner.polytropic_index),
        float(corner.gas_temperature),
        float(corner.bellow_stiffness),
        float(corner.gravity),
        1.0 if corner.tire_liftoff else 0.0,
        1.0 if corner.load_weight_change else 0.0,
    )
    return QuarterCarModel(params, (z,), z, z, z, (IdealParams(float(corner.valve_gain)),))


# ------------------------------------------------------------------ compiled dynamics
# exo = (m_s, dm, z_r, z_r_dot, d, p_dist, actuator inputs): the true sprung mass m_s =
# sprung_mass + dm (kg), road height (m) and velocity (m/s), body-acceleration
# disturbance d (m/s^2), pressure-rate disturbance (Pa/s), the actuator's own inputs.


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
def forces(x: Any, p: PlantParams, exo: Any) -> tuple[float, float, float, float]:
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
def _exogenous(model: QuarterCarModel, t: float, w: Any) -> Any:
    dm = signal_eval(model.mass_variation, t)[0]
    d = signal_eval(model.body_disturbance, t)[0]
    pd = signal_eval(model.pressure_disturbance, t)[0]
    aexo = act.actuator_exogenous(model.actuators[0], t)
    return model.params.sprung_mass + dm, dm, w[0, 0], w[0, 1], d, pd, aexo


@inlined
def _rhs(model: QuarterCarModel, x: Any, u: Any, exo: Any, dx: Any) -> None:
    p = model.params
    a = model.actuators[0]
    _, z_s_ddot, z_u_ddot, height = forces(x, p, exo)
    dx[0] = x[1]
    dx[1] = z_s_ddot
    dx[2] = x[3]
    dx[3] = z_u_ddot
    # eq. (8) plus the lumped pressure disturbance of eq. (11); the compression acts on
    # the actuator's chamber pressure (p_as, or the absolute pressure of the valve)
    p_c = act.compression_pressure(a, x[4])
    inflow = act.chamber_inflow(
        a, p_c, x, N_STATES, u[0], exo[6], p.gas_constant, p.gas_temperature, p.effective_area
    )
    dx[4] = p.polytropic_index / height * (inflow - p_c * (x[1] - x[3])) + exo[5]
    act.actuator_rates(a, x, N_STATES, u[0], exo[6], dx)


@inlined
def _check(model: QuarterCarModel, x: Any) -> int:
    if model.params.air_spring_height + x[0] - x[2] <= 0.0:
        return VOLUME
    return act.actuator_check(model.actuators[0], x[4])


@inlined
def _measure(model: QuarterCarModel, x: Any, exo: Any, y: Any) -> Any:
    out = forces(x, model.params, exo)
    for i in range(N_STATES):
        y[i] = x[i]
    y[5] = out[2]  # z_u_ddot
    y[6] = out[1]  # z_s_ddot
    y[7] = x[0] - x[2]  # deflection
    return out


@inlined
def _metric_inputs(model: QuarterCarModel, x: Any, exo: Any, aux: Any, m: Any) -> None:
    p = model.params
    m[0] = aux[1]  # z_s_ddot
    m[1] = (x[0] - x[2]) / p.rattle_space  # RSD, eq. (13)
    m[2] = relative_tire_force(aux[0], exo[1], p)  # RTF, eq. (12)
    m[3] = x[0]  # z_s, for the settling time


@inlined
def _record(
    model: QuarterCarModel, x: Any, exo: Any, aux: Any, m: Any, u: Any, u_cmd: Any, vals: Any
) -> None:
    p = model.params
    for i in range(N_STATES):
        vals[i] = x[i]
    vals[5] = exo[2]
    vals[6] = exo[3]
    vals[7] = aux[1]
    vals[8] = aux[2]
    vals[9] = u[0]
    vals[10] = u_cmd[0]
    vals[11] = aux[0]
    vals[12] = m[1]
    vals[13] = m[2]
    vals[14] = exo[0]
    vals[15] = p.effective_area * x[4] / exo[0]
    act.actuator_record(model.actuators[0], x[4], x, N_STATES, exo[6], vals, 16)


compiled.exogenous.implement(QuarterCarModel, _exogenous)
compiled.rhs.implement(QuarterCarModel, _rhs)
compiled.check.implement(QuarterCarModel, _check)
compiled.measure.implement(QuarterCarModel, _measure)
compiled.metric_inputs.implement(QuarterCarModel, _metric_inputs)
compiled.record.implement(QuarterCarModel, _record)
