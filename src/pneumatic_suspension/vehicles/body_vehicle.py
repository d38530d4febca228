"""The Python side of a rigid body on pneumatic corners (the half car, the full car):
its declarations and its compiled model, from its corners' places (``corner_places``).
The dynamics are :mod:`.rigid_body`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np
import numpy.typing as npt

from ..actuators.interface import ActuatorConfig, Column, CornerGas
from ..manoeuvres import build_accelerations
from ..roads import check_wheels
from .interface import (
    BODY_CHANNELS,
    CORNER_CHANNELS,
    ChannelSpec,
    CornerParameters,
    Equilibrium,
    MetricLayout,
    StateSpec,
    VehicleModel,
    Wheel,
)
from .rigid_body import (
    CORNER_COLUMNS,
    N_SCRATCH,
    Axle,
    BodyParams,
    BodyVehicle,
    corner_row,
)

if TYPE_CHECKING:
    from ..scenario import Scenario

P_ATM = 1.01325e5  # Pa: the charge of an air spring that carries nothing


class CornerPlace(NamedTuple):
    """A corner: its name, axle parameters, place from the CG (m) and the share of its
    axle's static load it carries (1 on a half car, 1/2 on each side of a full car)."""

    name: str
    axle: Axle
    x: float
    y: float
    share: float


class RigidBodyVehicle(BodyVehicle, VehicleModel):
    """A rigid body on corners (the half car, the full car): everything but the
    corners' places (``corner_places``), the body's degrees of freedom (``has_roll``)
    and the compiled model's class (``model_class``), which each model declares."""

    has_roll: ClassVar[bool] = False
    model_class: ClassVar[Any] = None
    output_columns: ClassVar[tuple[str, ...]] = ("F_t", "RTF", "RSD")

    # -- what each model declares ---------------------------------------------------------
    def corner_places(self) -> tuple[CornerPlace, ...]:
        raise NotImplementedError

    def roll_inertia_value(self) -> float:
        return 1.0  # the half car has no roll

    def roll_arm(self) -> float:
        return 0.0

    def anti_roll_bars(self) -> list[tuple[float, float, int, int]]:
        """``(k_R N m/rad, track m, left corner, right corner)`` of each axle's bar."""
        return []

    # -- the interface ------------------------------------------------------------------
    @property
    def body_dofs(self) -> tuple[str, ...]:
        return ("heave", "pitch", "roll") if self.has_roll else ("heave", "pitch")

    def vehicle_states(self) -> tuple[StateSpec, ...]:
        units = {"heave": "m", "pitch": "rad", "roll": "rad"}
        body = [
            StateSpec(f"{d}{suffix}", units[d] + unit, f"body {d}{what}")
            for d in self.body_dofs
            for suffix, unit, what in (("", "", ""), ("_dot", "/s", " rate"))
        ]
        corners = [
            StateSpec(f"{c.name}.{n}", u, f"{n} at corner {c.name}")
            for c in self.corner_places()
            for n, u in (("z_u", "m"), ("z_u_dot", "m/s"), ("p_as", "Pa"))
        ]
        return (*body, *corners)

    def channels(self) -> tuple[ChannelSpec, ...]:
        corners = [
            ChannelSpec(f"{c.name}.{kind}", kind, spec.unit, i, spec.description)
            for i, c in enumerate(self.corner_places())
            for kind, spec in CORNER_CHANNELS.items()
        ]
        body = [
            ChannelSpec(kind, kind, BODY_CHANNELS[kind].unit, -1, BODY_CHANNELS[kind].description)
            for d in self.body_dofs
            for kind in (d, f"{d}_dot", f"{d}_ddot")
        ]
        return (*corners, *body)

    def wheels(self, scenario: Scenario) -> tuple[Wheel, ...]:
        return tuple(Wheel(c.name, c.x, c.y) for c in self.corner_places())

    def record_columns(self, actuator: ActuatorConfig) -> tuple[Column, ...]:
        body = [Column(s.name, s.unit, s.description) for s in self.channels() if s.corner < 0]
        body += [
            Column("a_x", "m/s^2", "the manoeuvre's longitudinal acceleration (+ forward)"),
            Column("a_y", "m/s^2", "the manoeuvre's lateral acceleration (+ left)"),
            Column("m_s", "kg", "true sprung mass"),
        ]
        places = self.corner_places()
        corners = [
            Column(f"{c.name}.{n}", u, f"{what} at {c.name}")
            for c in places
            for n, u, what in CORNER_COLUMNS
        ]
        acts = [
            Column(f"{c.name}.{col.name}", col.unit, col.description)
            for c in places
            for col in actuator.record_columns
        ]
        return (*body, *corners, *acts)

    def plot_signals(self) -> tuple[str, ...]:
        rot = (
            ("pitch", "pitch_ddot", "roll", "roll_ddot")
            if self.has_roll
            else ("pitch", "pitch_ddot")
        )
        return ("heave", "heave_ddot", *rot)

    def metric_layout(self) -> MetricLayout:
        names = [c.name for c in self.corner_places()]
        n = len(names)
        rot = ("pitch_ddot", "roll_ddot") if self.has_roll else ("pitch_ddot",)
        accelerations = (("heave_ddot", "wk"), *((r, "we") for r in rot))
        nb = len(accelerations)
        ratios = (
            *(f"{c}.RSD" for c in names),
            *(f"{c}.RTF" for c in names),
            *(f"{c}.p_as" for c in names),
            "pitch",
            "a_x",
            *(("roll", "a_y") if self.has_roll else ()),
        )
        rsd, rtf, pas = tuple(range(n)), tuple(range(n, 2 * n)), tuple(range(2 * n, 3 * n))
        pitch, ax = 3 * n, 3 * n + 1
        entries: list[tuple[str, str, Any]] = [
            ("rms_acc", "rms", 0),
            ("peak_acc", "peak", 0),
            ("rms_acc_weighted", "rms_paper", 0),
            ("rms_acc_wk", "rms_weighted", 0),
            ("vdv", "vdv", 0),
            ("rms_pitch_acc", "rms", 1),
            ("rms_pitch_acc_we", "rms_weighted", 1),
        ]
        if self.has_roll:
            entries += [("rms_roll_acc", "rms", 2), ("rms_roll_acc_we", "rms_weighted", 2)]
        entries += [
            ("vtv", "vtv", tuple(range(nb))),
            ("max_abs_rsd", "max_abs", rsd),
            ("rsd_within_limit", "within_limit", rsd),
            ("max_abs_rtf", "max_abs", rtf),
            ("rtf_within_limit", "within_limit", rtf),
            ("rms_u", "rms_command", tuple(range(n))),
            ("max_abs_u", "max_abs_command", tuple(range(n))),
            ("ppf_min_margin", "min_margin", 0),
            ("settling_time", "settling_time", 0),
            ("pitch_per_g", "per_g", (pitch, ax)),
        ]
        if self.has_roll:
            entries.append(("roll_per_g", "per_g", (3 * n + 2, 3 * n + 3)))
        for i, c in enumerate(names):
            entries += [
                (f"{c}.max_abs_rsd", "max_abs", rsd[i]),
                (f"{c}.max_abs_rtf", "max_abs", rtf[i]),
                (f"{c}.lift_off", "over_limit", rtf[i]),
                (f"{c}.max_abs_p_as", "max_abs", pas[i]),
                (f"{c}.rms_u", "rms_command", i),
            ]
        entries += [
            ("window_start", "window_start", 0),
            ("window_end", "window_end", 0),
            ("n_samples", "n_samples", 0),
        ]
        # ISO 2631-1 seat-surface factors for the vibration total value (docs/paper-notes)
        factors = (1.0, 0.40, 0.63)[:nb]
        return MetricLayout(
            accelerations=accelerations,
            ratios=ratios,
            commands=tuple(f"{c}.u" for c in names),
            settle=("heave",),
            names=tuple(entries),
            total_factors=factors,
        )

    # -- from a scenario ----------------------------------------------------------------
    def corner_masses(self, mass: float | None = None) -> tuple[float, ...]:
        """The body mass (kg) each corner carries statically."""
        m = self.sprung_mass if mass is None else mass
        length = self.wheelbase
        out = []
        for c in self.corner_places():
            axle_share = self.cg_to_rear / length if c.x > 0.0 else self.cg_to_front / length
            out.append(m * axle_share * c.share)
        return tuple(out)

    def corner_loads(self) -> tuple[float, ...]:
        """Each tyre's static load (N): the corner's body mass and its wheel, times g."""
        masses = self.corner_masses()
        return tuple(
            (m + c.axle.unsprung_mass) * self.gravity
            for m, c in zip(masses, self.corner_places(), strict=True)
        )

    def charges(self, actuator: ActuatorConfig) -> tuple[float | None, ...]:
        """Each corner's static charge (Pa abs) for an actuator on the absolute pressure:
        its air spring carries ``air_load_share`` of the corner's static body weight."""
        if actuator.static_pressure_offset() == 0.0:
            return tuple(None for _ in self.corner_places())
        return tuple(
            P_ATM + self.air_load_share * m * self.gravity / c.axle.effective_area
            for m, c in zip(self.corner_masses(), self.corner_places(), strict=True)
        )

    def equilibrium(self, scenario: Scenario) -> Equilibrium:
        x = self.initial_state(scenario) * 0.0
        return Equilibrium(x, self.corner_loads(), self.corner_masses())

    def nominal_mass(self, scenario: Scenario, given: float | None = None) -> float:
        if given is not None:
            return float(given)
        return float(self.presets[self.preset]["sprung_mass"])

    def corner(self, scenario: Scenario, c: int, nominal_mass: float) -> CornerParameters:
        place = self.corner_places()[c]
        a = place.axle
        share = self.corner_masses(nominal_mass)[c]
        charge = self.charges(scenario.actuator)[c]
        return CornerParameters(
            name=place.name,
            sprung_mass=share,
            unsprung_mass=a.unsprung_mass,
            spring_stiffness=a.spring_stiffness,
            damper_coefficient=a.damper_coefficient,
            tire_stiffness=a.tire_stiffness,
            tire_damping=a.tire_damping,
            rattle_space=a.rattle_space,
            air_spring_height=a.air_spring_height,
            gas_constant=self.gas_constant,
            effective_area=a.effective_area,
            polytropic_index=self.polytropic_index,
            gas_temperature=self.gas_temperature,
            valve_gain=a.valve_gain,
            bellow_stiffness=0.0,
            gravity=self.gravity,
            tire_liftoff=self.tire_liftoff,
            load_weight_change=self.load_weight_change,
            static_pressure=scenario.actuator.static_pressure_offset(charge),
            static_load=(share + a.unsprung_mass) * self.gravity,
            actuator=scenario.actuator,
            index=c,
            corner_count=len(self.corner_places()),
        )

    def corner_gas(self, scenario: Scenario, c: int) -> CornerGas:
        axle = self.corner_places()[c].axle
        charge = self.charges(scenario.actuator)[c]
        return CornerGas(axle.valve_gain, self.gas_temperature, charge)

    def initial_state(self, scenario: Scenario) -> npt.NDArray[np.float64]:
        """From ``[initial_state]``: ``z_s``, ``z_s_dot`` the body's heave and its rate
        (pitch and roll start level), ``z_u``, ``z_u_dot``, ``p_as`` every corner's."""
        x0 = scenario.initial_state
        body = [x0.z_s, x0.z_s_dot, 0.0, 0.0] + ([0.0, 0.0] if self.has_roll else [])
        places = self.corner_places()
        corners = [v for _ in places for v in (x0.z_u, x0.z_u_dot, x0.p_as)]
        acts = [v for _ in places for v in scenario.actuator.initial_state()]
        return np.ascontiguousarray([*body, *corners, *acts], dtype=np.float64)

    def compiled(self, scenario: Scenario, roads: Sequence[Any], actuators: Sequence[Any]) -> Any:
        sim = scenario.simulation
        dist = scenario.disturbances
        places = self.corner_places()
        loads = self.corner_loads()
        table = np.ascontiguousarray(
            [corner_row(c.axle, c.x, c.y, load) for c, load in zip(places, loads, strict=True)],
            dtype=np.float64,
        )
        bars = np.ascontiguousarray(self.anti_roll_bars() or np.zeros((0, 4)), dtype=np.float64)
        bars = bars.reshape(-1, 4)
        body = BodyParams(
            float(self.sprung_mass),
            float(self.pitch_inertia),
            float(self.roll_inertia_value()),
            float(self.cg_height - self.pitch_centre_height),
            float(self.roll_arm()),
            float(self.gravity),
            float(self.gas_constant),
            float(self.gas_temperature),
            float(self.polytropic_index),
            1.0 if self.tire_liftoff else 0.0,
            1.0 if self.load_weight_change else 0.0,
            3 if self.has_roll else 2,
        )
        ax, ay = build_accelerations(scenario.manoeuvres, sim.duration, sim.dt)
        return self.model_class(
            body,
            table,
            bars,
            tuple(roads),
            dist.mass_variation.build(sim.duration, sim.dt),
            dist.body.build(sim.duration, sim.dt),
            dist.pressure.build(sim.duration, sim.dt),
            ax,
            ay,
            tuple(actuators),
            np.zeros((len(places), N_SCRATCH)),
        )

    def check(self, scenario: Scenario) -> None:
        check_wheels(scenario.road, self.wheels(scenario))  # a road under every wheel
        x0 = scenario.initial_state
        for c in self.corner_places():
            height = c.axle.air_spring_height + x0.z_s - x0.z_u
            if height <= 0.0:
                raise ValueError(
                    f"initial_state: air-spring height z_as0 + z_s - z_u = {height:.4g} m at "
                    f"corner {c.name} must be > 0 (the volume of eq. 6 must be positive)"
                )
        scenario.actuator.check_initial(x0.p_as, "initial_state.p_as")
        for c, charge in zip(self.corner_places(), self.charges(scenario.actuator), strict=True):
            if charge is not None:
                scenario.actuator.check_charge(charge, f"vehicle corner {c.name}")
        if scenario.manoeuvres and not self.has_roll:
            lateral = [m.type for m in scenario.manoeuvres if m.type in _LATERAL]
            if lateral:
                raise ValueError(
                    f"manoeuvres: {', '.join(lateral)} need a car that rolls "
                    f"(vehicle.model = 'full_car'); the {self.model} has no roll"
                )
        variation = scenario.disturbances.mass_variation
        if variation.type != "zero":
            lowest = variation.lowest(scenario.simulation.duration, scenario.simulation.dt)
            if self.sprung_mass + lowest <= 0.0:
                raise ValueError(
                    f"disturbances.mass_variation: the true sprung mass vehicle.sprung_mass + "
                    f"variation reaches {self.sprung_mass + lowest:.4g} kg; it must stay > 0 kg"
                )


_LATERAL = ("step_steer", "steady_cornering", "double_lane_change")
