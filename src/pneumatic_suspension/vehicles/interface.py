"""The vehicle interface: what a vehicle model declares and builds.

A vehicle model is one file: a :class:`VehicleModel` subclass (the scenario's
``[vehicle]`` table, ``model`` a ``Literal`` naming it; defining the subclass registers
it) that declares

* its **states** (:meth:`VehicleModel.states`: names, units; the actuators' states of
  every corner follow, corner after corner),
* its **corners** (:attr:`VehicleModel.corners`; the quarter car has one) and its
  **wheels** (:meth:`VehicleModel.wheels`: where each meets the road),
* its **measurement channels** (:meth:`VehicleModel.channels`: the one table of what
  the sensors read, per corner and per body motion; each corner has every channel of
  :data:`CORNER_CHANNELS`, which a per-corner controller reads),
* its **recorded columns** and the **metric signals** the online and offline metrics
  are computed from (:class:`MetricLayout`),
* its **static equilibrium** (:meth:`VehicleModel.equilibrium`: the static load and the
  nominal quarter car of each corner, :class:`CornerParameters`),

and builds its compiled model (:meth:`VehicleModel.compiled`, a ``NamedTuple`` over
plain floats, arrays and compiled signals) for which it implements the compiled
functions of :mod:`.compiled`. The closed loop, the recording, the metrics, the sweeps,
the adapters and the command line read all of that from the model.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np
import numpy.typing as npt

from .._registry import RegisteredConfig
from ..actuators.interface import Column, CornerGas

if TYPE_CHECKING:
    from ..actuators.interface import ActuatorConfig
    from ..scenario import Scenario


class StateSpec(NamedTuple):
    """One entry of the plant state: its name, unit and meaning."""

    name: str
    unit: str
    description: str


class ChannelSpec(NamedTuple):
    """One measurement channel: its name in ``y``, its kind (the name the ``[sensors]``
    table and a per-corner controller know it by: one of :data:`CORNER_CHANNELS`, or a
    body motion's), its unit, the corner it belongs to (-1: the body) and its meaning."""

    name: str
    kind: str
    unit: str
    corner: int
    description: str


class ChannelKind(NamedTuple):
    """A kind of measurement: unit, the largest noise std / bias / resolution the
    ``[sensors]`` table allows for it, meaning."""

    unit: str
    bound: float
    description: str


#: The channels every corner has, in the order of a per-corner controller's ``y``
#: (``controllers.Y``): the corner's body point and wheel, its chamber pressure, their
#: accelerations and the suspension deflection. The one list of them.
CORNER_CHANNELS: dict[str, ChannelKind] = {
    "z_s": ChannelKind("m", 1.0, "body displacement above the corner"),
    "z_s_dot": ChannelKind("m/s", 10.0, "body velocity above the corner"),
    "z_u": ChannelKind("m", 1.0, "wheel displacement"),
    "z_u_dot": ChannelKind("m/s", 10.0, "wheel velocity"),
    "p_as": ChannelKind("Pa", 1.0e6, "air-spring pressure (from its static charge)"),
    "z_u_ddot": ChannelKind("m/s^2", 1000.0, "wheel acceleration"),
    "z_s_ddot": ChannelKind("m/s^2", 1000.0, "body acceleration above the corner"),
    "deflection": ChannelKind("m", 1.0, "suspension deflection z_s - z_u"),
}
CORNER_KINDS: tuple[str, ...] = tuple(CORNER_CHANNELS)

#: The body's channels (a body-mounted IMU and its integrals), by kind; a vehicle with a
#: body that heaves, pitches and rolls names them so.
BODY_CHANNELS: dict[str, ChannelKind] = {
    "heave": ChannelKind("m", 1.0, "body heave at the centre of gravity"),
    "heave_dot": ChannelKind("m/s", 10.0, "heave rate"),
    "heave_ddot": ChannelKind("m/s^2", 1000.0, "heave acceleration"),
    "pitch": ChannelKind("rad", 1.0, "pitch angle (nose-down positive)"),
    "pitch_dot": ChannelKind("rad/s", 10.0, "pitch rate"),
    "pitch_ddot": ChannelKind("rad/s^2", 1000.0, "pitch acceleration"),
    "roll": ChannelKind("rad", 1.0, "roll angle (left side up positive)"),
    "roll_dot": ChannelKind("rad/s", 10.0, "roll rate"),
    "roll_ddot": ChannelKind("rad/s^2", 1000.0, "roll acceleration"),
}


class Wheel(NamedTuple):
    """Where a wheel meets the road: ``x`` (m, ahead of the centre of gravity; a rear
    wheel is behind, x < 0) and ``y`` (m, to the left of the centre line)."""

    name: str
    x: float
    y: float


@dataclasses.dataclass(frozen=True)
class CornerParameters:
    """One corner as a controller designed for it may know it: the nominal quarter car
    of the corner (SI units, the names of ``QuarterCarParameters``) and its actuator.

    ``sprung_mass`` is the corner's share of the nominal sprung mass (the mass the
    controller is designed for, never the true one or its variation); ``bellow_stiffness``
    is 0 (eq. 10's k_ap is unknown to every design); ``static_pressure`` (Pa) is what the
    compression term of eq. 8 adds to ``p_as`` (0 for the paper's air spring, the static
    charge for the valve: ``ActuatorConfig.static_pressure_offset``); ``static_load`` (N)
    the tyre's static load at the corner; ``index`` the corner's position in the
    vehicle's ``corners`` (and its wheel's in ``wheels(scenario)``: a preview reads the
    road ahead of it), 0 on the quarter car; ``corner_count`` the vehicle's number of
    corners (1 on the quarter car: there the corner's model is the whole car's).
    """

    name: str
    sprung_mass: float
    unsprung_mass: float
    spring_stiffness: float
    damper_coefficient: float
    tire_stiffness: float
    tire_damping: float
    rattle_space: float
    air_spring_height: float
    gas_constant: float
    effective_area: float
    polytropic_index: float
    gas_temperature: float
    valve_gain: float
    bellow_stiffness: float
    gravity: float
    tire_liftoff: bool
    load_weight_change: bool
    static_pressure: float
    static_load: float
    actuator: ActuatorConfig
    index: int = 0
    corner_count: int = 1

    def replace(self, **changes: Any) -> CornerParameters:
        """A copy with fields changed."""
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class MetricLayout:
    """The signals a vehicle's metrics are computed from, by recorded column name (the
    offline metrics read these columns; the compiled ``metric_inputs`` writes the same
    quantities, in this order, for the online ones).

    * ``accelerations``: ``(column, rotational weighting)`` of each comfort
      acceleration (RMS, peak, the paper's W(s) and ISO 2631-1 weighted RMS, VDV);
      ``"wk"`` (vertical) for a translation;
    * ``ratios``: columns whose largest magnitude is a limit ratio (RSD, RTF);
    * ``commands``: the actuator commands (V);
    * ``settle``: the displacement whose band gives the settling time;
    * ``names``: ``(metric name, statistic, index in its group)`` of every online metric,
      in order: what ``SimulationResult.online_metrics`` holds (see
      :mod:`..metric_registry`). The index may be a tuple: the statistic over several
      signals of the group (the largest ``max_abs``/``peak``/``max_abs_command``, all
      ``within_limit``, the pooled ``rms_command``).

    Statistics: of an acceleration ``rms``, ``peak``, ``rms_paper`` (the paper's W(s)),
    ``rms_weighted`` (its ISO 2631-1 weighting), ``vdv``; of a ratio ``max_abs``,
    ``within_limit``, ``over_limit`` (its max reached 1: a tyre lifting off); of a command
    ``rms_command``, ``max_abs_command``; of a settling displacement ``settling_time``;
    of several accelerations ``vtv`` (ISO 2631-1's vibration total value
    ``sqrt(sum k_j^2 a_wj^2)`` of their weighted RMS, ``k_j`` the ``total_factors``); of
    a pair of ratio signals (an angle in rad, an acceleration in m/s^2) ``per_g`` (the
    largest angle over the largest acceleration, deg per g: roll per g, pitch per g;
    NaN without an acceleration); and ``min_margin`` (a controller's funnel margin),
    ``window_start``, ``window_end``, ``n_samples``. A vehicle with several corners names
    its whole-vehicle metrics as the quarter car does (its body's comfort, the worst
    corner's ratios, all commands) and may add per-corner ones as ``CORNER.name``; the
    meanings and units are :mod:`..metric_registry`'s.
    """

    accelerations: tuple[tuple[str, str], ...]
    ratios: tuple[str, ...]
    commands: tuple[str, ...]
    settle: tuple[str, ...]
    names: tuple[tuple[str, str, int | tuple[int, ...]], ...]
    total_factors: tuple[float, ...] = ()
    gravity: float = 9.81

    @property
    def n_inputs(self) -> int:
        """Length of the compiled ``metric_inputs`` vector: accelerations, ratios, settle."""
        return len(self.accelerations) + len(self.ratios) + len(self.settle)


class Equilibrium(NamedTuple):
    """A vehicle's static equilibrium: the state (its coordinates are from it: zeros)
    and, per corner, the static tyre load (N) and the body mass it carries (kg)."""

    state: npt.NDArray[np.float64]
    corner_loads: tuple[float, ...]
    corner_masses: tuple[float, ...]


class VehicleModel(RegisteredConfig):
    """Base of every vehicle model's ``[vehicle]`` table (module docstring)."""

    registry: ClassVar[dict[str, type[Any]]] = {}
    tag: ClassVar[str] = "model"
    family: ClassVar[str] = "vehicle"
    default_tag: ClassVar[str | None] = "quarter_car"

    model: str

    #: The corners, each with an air spring, its actuator and a wheel.
    corners: ClassVar[tuple[str, ...]] = ()
    #: The recorded columns (at each corner) the python-control plant outputs after
    #: the channels (``adapters.python_control.plant_outputs``).
    output_columns: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        if isinstance(cls.tag_default(), str):
            VehicleModel.register(cls)

    # -- declarations ------------------------------------------------------------------
    def vehicle_states(self) -> tuple[StateSpec, ...]:
        """The vehicle's own states (the actuators' follow them)."""
        raise NotImplementedError

    def states(self, actuator: ActuatorConfig) -> tuple[StateSpec, ...]:
        """The whole plant state: the vehicle's, then ``actuator``'s at each corner
        (named ``name`` for one corner, ``corner.name`` for several)."""
        own = self.vehicle_states()
        extra = [
            StateSpec(self.corner_name(c, s), "-", f"{s} of the actuator at corner {corner}")
            for c, corner in enumerate(self.corners)
            for s in actuator.state_names
        ]
        return (*own, *extra)

    def corner_name(self, c: int, name: str) -> str:
        """``name`` at corner ``c``: as it is for one corner, ``CORNER.name`` for more."""
        return name if len(self.corners) == 1 else f"{self.corners[c]}.{name}"

    def channels(self) -> tuple[ChannelSpec, ...]:
        """The measurement channels, in the order of ``y`` (module docstring)."""
        raise NotImplementedError

    def wheels(self, scenario: Scenario) -> tuple[Wheel, ...]:
        """Where each wheel meets the road (one road signal each)."""
        raise NotImplementedError

    def record_columns(self, actuator: ActuatorConfig) -> tuple[Column, ...]:
        """The recorded columns after ``t`` (the vehicle's, then ``actuator``'s at each
        corner); a controller's diagnostics follow them."""
        raise NotImplementedError

    def metric_layout(self) -> MetricLayout:
        """The signals the metrics are computed from (:class:`MetricLayout`)."""
        raise NotImplementedError

    def plot_signals(self) -> tuple[str, ...]:
        """The recorded columns a run's ``response.png`` shows, one panel each (default:
        the first six)."""
        return tuple(c.name for c in self.record_columns_default()[:6])

    def corner_quantities(self) -> tuple[str, ...]:
        """The columns ``corners.png`` shows of each corner (``CORNER.name``) of a vehicle
        with several corners, one panel per corner and quantity."""
        return ("RSD", "RTF", "u")

    def record_columns_default(self) -> tuple[Column, ...]:
        """The recorded columns with the paper's actuator (for declarations that do not
        depend on the actuator)."""
        from ..actuators.ideal import IdealActuator

        return self.record_columns(IdealActuator())

    # -- what it builds from a scenario -------------------------------------------------
    def equilibrium(self, scenario: Scenario) -> Equilibrium:
        """The static equilibrium of the scenario's vehicle."""
        raise NotImplementedError

    def nominal_mass(self, scenario: Scenario, given: float | None = None) -> float:
        """The sprung mass (kg) a controller is designed for: ``given`` (its
        ``nominal_sprung_mass``), or unset the vehicle's nominal one (its parameter set's,
        not the scenario's load; by default the body mass its corners carry at rest)."""
        if given is not None:
            return float(given)
        return float(sum(self.equilibrium(scenario).corner_masses))

    def corner(self, scenario: Scenario, c: int, nominal_mass: float) -> CornerParameters:
        """The nominal quarter car of corner ``c`` for a controller designed for the
        sprung mass ``nominal_mass`` (kg, the whole vehicle's)."""
        raise NotImplementedError

    def corner_gas(self, scenario: Scenario, c: int) -> CornerGas:
        """What the actuator at corner ``c`` is sized from (its air spring's valve gain
        and gas temperature)."""
        raise NotImplementedError

    def initial_state(self, scenario: Scenario) -> npt.NDArray[np.float64]:
        """The plant state at t = 0 (the actuators' initial states included)."""
        raise NotImplementedError

    def compiled(self, scenario: Scenario, roads: Sequence[Any], actuators: Sequence[Any]) -> Any:
        """The compiled model: a ``NamedTuple`` whose class implements
        :mod:`.compiled`, from the scenario, the road signal of each wheel and the
        compiled actuator of each corner."""
        raise NotImplementedError

    def check(self, scenario: Scenario) -> None:  # noqa: B027
        """Raise ValueError naming the field if the scenario's initial state or settings
        are outside this vehicle's valid region (Scenario validation calls it)."""


def vehicle_from_dict(data: Any) -> VehicleModel:
    """Validate a ``[vehicle]`` table as the model it names (default ``"quarter_car"``)."""
    from .._registry import config_from_data

    return config_from_data(VehicleModel, data)


@functools.lru_cache(maxsize=64)  # a run's vehicle: a sweep has one or a few
def corner_channel_index(vehicle: VehicleModel) -> npt.NDArray[np.int64]:
    """``(n_corners, len(CORNER_KINDS))``: the index in ``y`` of each corner's channel
    of each kind (what the loop gathers a per-corner controller's ``y`` from; a
    read-only array)."""
    table = vehicle.channels()
    out = np.full((len(vehicle.corners), len(CORNER_KINDS)), -1, dtype=np.int64)
    for i, ch in enumerate(table):
        if ch.corner >= 0 and ch.kind in CORNER_CHANNELS:
            out[ch.corner, CORNER_KINDS.index(ch.kind)] = i
    if np.any(out < 0):
        c, k = np.argwhere(out < 0)[0]
        raise ValueError(
            f"vehicle {vehicle.model!r}: corner {vehicle.corners[c]!r} has no channel of kind "
            f"{CORNER_KINDS[k]!r} (every corner needs all of {', '.join(CORNER_KINDS)})"
        )
    out.flags.writeable = False
    return out
