"""Validated scenarios: everything one run needs, from TOML or a dict.

A :class:`Scenario` holds the vehicle (``[vehicle] model``, the quarter car by default,
whose parameters are ``[plant]``), the road, the disturbances, the controller, the
initial state, the integration settings, the actuator, the sensors, the faults and the
metric settings. Every field is checked on construction; a bad one is reported by its dotted
name, its value and its valid range (:func:`format_validation_error`).

One rule for omitted fields: they take their defaults, the paper's Table 1 plant and
Table 2 gains on its road, at rest, with no disturbance, mass variation or bellow
stiffness. ``base = "paper"`` (``"paper:NAME"``: with controller ``NAME``) at the top
starts from the paper's set-up (:data:`~pneumatic_suspension.paper_preset.PAPER_PRESET`),
``base = "other.toml"`` (relative to the file) from another file; the validated base is
laid under the file's values (:func:`overlay`). Sweeps resolve ``base`` the same way.
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from collections.abc import Collection, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import tomli_w
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    field_validator,
    model_validator,
)

from . import controllers as _controllers  # noqa: F401  (registers the built-ins)
from ._registry import family_of
from ._schema import (
    fields_of,
    is_open,
    locate,
    models_in,
    valid_range,
)
from .actuators import ActuatorConfig, IdealActuator, actuator_from_dict
from .controllers.interface import ControllerConfig, controller_from_dict
from .controllers.plugins import load_plugin, resolve_plugin
from .disturbances import Disturbance, NoDisturbance
from .faults import Fault, check_faults
from .manoeuvres import Manoeuvre
from .paper_preset import PAPER_RHO_INF, PAPER_STEADY_START, paper_preset
from .parameters import QuarterCarParameters
from .roads import Road, SineRoad
from .sensors import Sensors
from .vehicles import QuarterCar, VehicleModel, vehicle_from_dict


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class InitialState(_Frozen):
    """Initial plant state (SI), from the static equilibrium; the default is rest (all
    zero). The paper's (``base = "paper"``): x1(0) = 0.05 m, x5(0) = 0.5e5 read as the
    pressure P_as(0) = 5e4 Pa (paper-notes "x5(0)")."""

    z_s: float = Field(0.0, ge=-1.0, le=1.0, description="body displacement (m)")
    z_s_dot: float = Field(0.0, ge=-100.0, le=100.0, description="body velocity (m/s)")
    z_u: float = Field(0.0, ge=-1.0, le=1.0, description="wheel displacement (m)")
    z_u_dot: float = Field(0.0, ge=-100.0, le=100.0, description="wheel velocity (m/s)")
    p_as: float = Field(0.0, ge=-1.0e7, le=1.0e7, description="air-spring pressure (Pa)")

    def as_array(self) -> npt.NDArray[np.float64]:
        return np.array([self.z_s, self.z_s_dot, self.z_u, self.z_u_dot, self.p_as])


class SimulationSettings(_Frozen):
    """Fixed-step RK4 settings."""

    duration: float = Field(10.0, gt=0.0, le=36000.0, description="simulated time (s)")
    dt: float = Field(
        1.0e-4,
        gt=0.0,
        lt=2.5e-3,
        description="RK4 step (s); below 2.5 ms so the ISO 2631 Wk filter (fs > 400 Hz) runs",
    )
    sample_period: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description="controller sample period (s): the controller runs every sample_period "
        "and holds its voltage in between (zero-order hold); a whole multiple of dt; none: "
        "every RK4 step",
    )
    command_delay: int = Field(
        0,
        ge=0,
        le=1000,
        description="controller samples a command waits before it is applied (an ECU's "
        "computation delay: 1 = the command of one sample is applied at the next)",
    )
    record_every: int = Field(
        1, ge=0, le=1_000_000, description="record every n-th step (0: metrics only)"
    )
    record_signals: tuple[str, ...] | None = Field(
        None,
        description="signals to record (recorded columns and controller diagnostics by "
        "name; 't' is always recorded); none: all",
    )

    @model_validator(mode="after")
    def _check(self) -> SimulationSettings:
        n = self.duration / self.dt
        if n > 2.0e9:
            raise ValueError(f"duration/dt = {n:.3g} steps is more than the 2e9 allowed; raise dt")
        if self.sample_period is not None:
            ratio = self.sample_period / self.dt
            if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio) or round(ratio) < 1:
                raise ValueError(
                    f"sample_period = {self.sample_period} must be a whole multiple "
                    f"(>= 1) of dt = {self.dt}"
                )
        return self

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def steps_per_sample(self) -> int:
        if self.sample_period is None:
            return 1
        return int(round(self.sample_period / self.dt))


class Disturbances(_Frozen):
    """Lumped disturbances of eq. (11) and the sprung-mass variation."""

    body: Disturbance = Field(
        default_factory=NoDisturbance, description="d(t) on the body acceleration (m/s^2)"
    )
    pressure: Disturbance = Field(
        default_factory=NoDisturbance, description="p0 + p(t) on dP_as/dt (Pa/s)"
    )
    mass_variation: Disturbance = Field(
        default_factory=NoDisturbance, description="added to plant.sprung_mass (kg)"
    )


class MetricSettings(_Frozen):
    """Windows and bands of the metrics."""

    steady_start: float = Field(
        PAPER_STEADY_START,
        ge=0.0,
        description="start of the 'steady' window (s); 'full' is the whole run",
    )
    settling_band: float = Field(
        PAPER_RHO_INF, gt=0.0, le=1.0, description="|z_s| band for the settling time (m)"
    )


class Scenario(_Frozen):
    """One run: plant, road, disturbances, controller, initial state and settings."""

    name: str = Field(
        "scenario", max_length=200, description="the scenario's name (results and reports show it)"
    )
    description: str = Field("", description="free text about the scenario")
    plugins: tuple[str, ...] = Field(
        (),
        description="files (relative to the scenario file) or modules to import first: "
        "they register the controllers of your own",
    )
    vehicle: SerializeAsAny[VehicleModel] = Field(
        default_factory=QuarterCar,
        description="the vehicle: the quarter car, the half car or the full car "
        "([vehicle] model = ...), its body and its corners",
    )
    plant: QuarterCarParameters = Field(
        default_factory=QuarterCarParameters,
        description="the quarter car's parameters (paper Table 1); a half or full car "
        "reads its corners from [vehicle] instead",
    )
    road: Road = Field(default_factory=SineRoad, description="the road under the wheels")
    disturbances: Disturbances = Field(
        default_factory=Disturbances, description="the lumped disturbances and the mass variation"
    )
    controller: SerializeAsAny[ControllerConfig] = Field(
        default_factory=lambda: controller_from_dict("passive"),
        description="the controller, chosen by its name, and its settings",
    )
    initial_state: InitialState = Field(
        default_factory=InitialState, description="the plant's state at t = 0"
    )
    simulation: SimulationSettings = Field(
        default_factory=SimulationSettings,
        description="the run: duration, steps, controller sampling, recording",
    )
    actuator: SerializeAsAny[ActuatorConfig] = Field(
        default_factory=IdealActuator,
        description="the valve at every corner: the paper's ideal one or a real one",
    )
    sensors: Sensors = Field(
        default_factory=Sensors, description="noise, bias, resolution and delay of the sensors"
    )
    faults: tuple[Fault, ...] = Field(
        (), description="timed faults of the valve, the supply and the sensors ([[faults]])"
    )
    manoeuvres: tuple[Manoeuvre, ...] = Field(
        (),
        description="braking, accelerating, steering ([[manoeuvres]]): they add up and act "
        "on the body through its centre of gravity",
    )
    metrics: MetricSettings = Field(
        default_factory=MetricSettings, description="the steady window and the settling band"
    )

    @model_validator(mode="before")
    @classmethod
    def _load_plugins(cls, data: Any) -> Any:
        """Import the plugins (absolute paths kept) before the controller is validated."""
        if isinstance(data, dict) and data.get("plugins"):
            plugins = data["plugins"]
            if isinstance(plugins, str) or not all(isinstance(p, str) for p in plugins):
                raise ValueError(f"plugins = {plugins!r}: a list of files or module names")
            resolved = tuple(resolve_plugin(p) for p in plugins)
            for spec in resolved:
                load_plugin(spec)
            data = {**data, "plugins": resolved}
        return data

    @field_validator("controller", mode="before")
    @classmethod
    def _controller(cls, value: Any) -> ControllerConfig:
        return controller_from_dict(value)

    @field_validator("vehicle", mode="before")
    @classmethod
    def _vehicle(cls, value: Any) -> VehicleModel:
        return vehicle_from_dict(value)

    @field_validator("actuator", mode="before")
    @classmethod
    def _actuator(cls, value: Any) -> ActuatorConfig:
        return actuator_from_dict(value)

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        self.vehicle.check(self)
        act = self.actuator
        names = [ch.name for ch in self.vehicle.channels()]
        check_faults(self.faults, self.simulation.duration, act.model, act.plant_faults, names)
        return self

    # -- conversions ---------------------------------------------------------------
    def to_dict(self, fields: Collection[str] | None = None) -> dict[str, Any]:
        """Every field with its default filled in (JSON/TOML-safe: no None); only the
        top-level ``fields`` if given (cheaper than the whole)."""
        include = None if fields is None else set(fields)
        return _drop_none(self.model_dump(mode="json", include=include))

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (validated; :class:`ScenarioError`)."""
        data = self.model_dump()
        data.update(changes)
        return load_scenario(data)

    def with_updates(self, updates: Mapping[str, Any]) -> Scenario:
        """A copy with dotted fields set, e.g. ``{"plant.sprung_mass": 600}`` (validated;
        a bad value raises :class:`ScenarioError` naming the field and its range).

        Setting a table's kind (``actuator.model``, ``vehicle.model``, ``controller.name``,
        ``road.type``) to another one starts that table afresh, at the new kind's defaults
        (a field of the same name may mean another thing there: a bump's ``length`` is not
        an ISO road's); set its fields in the same update: :meth:`updated_data`."""
        return load_scenario(self.updated_data(updates.items()))

    def updated_data(self, updates: Iterable[tuple[str, Any]]) -> dict[str, Any]:
        """This scenario's data (``model_dump``) with the dotted ``updates`` set in order;
        an update of a table's tag to another kind replaces the table by ``{tag: kind}``
        first (the old kind's values are this scenario's, not the update's)."""
        data = self.model_dump()
        changes = list(updates)
        for dotted, value in changes:
            section, _, tag = dotted.partition(".")
            table = data.get(section)
            if not isinstance(table, dict) or tag not in table or table[tag] == value:
                continue
            if _is_tag(section, tag):
                data[section] = {tag: table[tag]}
        return apply_dotted(data, changes)


def _is_tag(section: str, field: str) -> bool:
    """Whether ``field`` names the kind of the scenario's table ``section`` (a registered
    family's tag, or a road's ``type``)."""
    if section == "road":
        return field == "type"
    info = Scenario.model_fields.get(section)
    family = family_of(info.annotation) if info is not None else None
    return family is not None and family.tag == field


def apply_dotted(data: Mapping[str, Any], updates: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A deep copy of ``data`` with the dotted ``updates`` set in the given order."""
    out = _copy_data(dict(data))
    for dotted, value in updates:
        set_dotted(out, dotted, _copy_data(value))
    return out


_ATOMIC_TYPES = frozenset({str, int, float, bool, type(None)})


def _copy_data(obj: Any) -> Any:
    """A deep copy of plain data (dicts, lists, tuples, scalars; anything else through
    ``copy.deepcopy``): a sweep copies its base scenario once per scenario, so the
    exact built-in types go first, without ``isinstance`` (a quarter of the time)."""
    kind = type(obj)
    if kind is dict:
        return {k: v if type(v) in _ATOMIC_TYPES else _copy_data(v) for k, v in obj.items()}
    if kind in _ATOMIC_TYPES:
        return obj
    if kind is list:
        return [v if type(v) in _ATOMIC_TYPES else _copy_data(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _copy_data(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_copy_data(v) for v in obj]
    if isinstance(obj, str | int | float | bool | None):
        return obj
    if isinstance(obj, tuple):
        return tuple(_copy_data(v) for v in obj)
    return copy.deepcopy(obj)


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``data["a"]["b"] = value`` for ``dotted = "a.b"`` (creating tables)."""
    parts = dotted.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value


def _drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_drop_none(v) for v in obj]
    if isinstance(obj, float) and math.isnan(obj):
        return obj
    return obj


class ScenarioError(ValueError):
    """A scenario that cannot be read or does not validate (message is user-facing)."""


def check_scenario_field(dotted: str) -> str:
    """Check that ``dotted`` names a scenario field (in any road, disturbance or
    controller type); returns it or raises ValueError naming the part that is wrong."""
    if not isinstance(dotted, str) or not dotted:
        raise ValueError(f"{dotted!r} is not a dotted scenario field name")
    parts = dotted.split(".")
    if any(not p for p in parts):
        raise ValueError(f"{dotted!r} is not a dotted scenario field name (empty part)")
    classes: list[Any] = [Scenario]
    for i, part in enumerate(parts):
        names: set[str] = set()
        found = open_ = False
        next_classes: list[Any] = []
        for cls in classes:
            fields = fields_of(cls) or {}
            names.update(fields)
            if part in fields:
                found = True
                annotation = fields[part].annotation
                for sub in models_in(annotation):  # a family: any registered member
                    family = family_of(sub)
                    registered = list(family.registry.values()) if family is not None else []
                    subs = registered or [sub]
                    next_classes.extend(c for c in subs if c not in next_classes)
                open_ = open_ or is_open(annotation)
        where = ".".join(parts[:i]) or "the scenario"
        if not found:
            close = difflib.get_close_matches(part, sorted(names), n=1)
            hint = f"; did you mean {'.'.join([*parts[:i], close[0]])!r}?" if close else ""
            raise ValueError(
                f"{dotted!r} is not a scenario field: {where} has no field {part!r}{hint}"
            )
        if open_:
            return dotted
        if i < len(parts) - 1 and not next_classes:
            raise ValueError(
                f"{dotted!r} is not a scenario field: {'.'.join(parts[: i + 1])} is a value, "
                f"not a table"
            )
        classes = next_classes
    return dotted


def format_validation_error(
    err: ValidationError,
    source: str = "scenario",
    *,
    model: Any = None,
    data: Any = None,
) -> str:
    """One line per problem: ``source: field.path = value: what is wrong; valid range``.

    ``model`` is the class that was validated (default: :class:`Scenario` if the error
    is one of its) and ``data`` the input; with them the line names the field by its
    dotted path (union tags left out) and gives the field's valid range and description.
    """
    if model is None and err.title == "Scenario":
        model = Scenario
    lines = []
    for e in err.errors():
        path, info = (
            locate(model, tuple(e["loc"]), data)
            if model is not None
            else (".".join(str(p) for p in e["loc"]), None)
        )
        value = e.get("input")
        msg = e["msg"]
        kind = e["type"]
        if kind in ("extra_forbidden", "unexpected_keyword_argument"):
            msg = "unknown field (check its spelling)"
        elif kind == "value_error" and msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        elif kind == "missing":
            msg = "missing: this field is required"
        extra = [x for x in (valid_range(path.rsplit(".", 1)[-1], info),) if x]
        if info is not None and info.description:
            extra.append(info.description)
        tail = f" ({'; '.join(extra)})" if extra else ""
        if kind == "missing" or isinstance(value, Mapping):  # nothing useful to show
            where = f"{path}: " if path else ""
            lines.append(f"{source}: {where}{msg}{tail}")
            continue
        shown = repr(value)
        if len(shown) > 60:
            shown = shown[:57] + "..."
        lines.append(f"{source}: {path or '(top level)'} = {shown}: {msg}{tail}")
    return "\n".join(lines)


def _resolve_paths(data: Any, base: Path) -> None:
    """Make the data-file and plugin paths of a scenario file relative to that file's
    folder."""
    if not isinstance(data, dict):
        return
    plugins = data.get("plugins")
    if isinstance(plugins, list):
        data["plugins"] = [resolve_plugin(p, base) if isinstance(p, str) else p for p in plugins]
    tables = [data.get("road")]
    dist = data.get("disturbances")
    if isinstance(dist, dict):
        tables += list(dist.values())
    manoeuvres = data.get("manoeuvres")
    if isinstance(manoeuvres, list):
        tables += manoeuvres  # a recorded history's file
    for table in tables:
        if isinstance(table, dict) and isinstance(table.get("path"), str):
            p = Path(table["path"]).expanduser()
            if not p.is_absolute():
                table["path"] = str((base / p).resolve())


def read_toml(
    path: Path, what: str = "scenario", error: type[ScenarioError] = ScenarioError
) -> dict[str, Any]:
    """The table of a TOML file; a missing, unreadable or invalid file raises ``error``
    with a one-line message (``what`` names the kind of file)."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None


def overlay(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` laid over ``base`` (both scenario dicts; neither is changed).

    Tables are merged key by key, except that a table naming another ``type`` (a road or
    disturbance) or another controller ``name`` than the base's replaces the base's
    table; any other value replaces the base's value.
    """
    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        old = out.get(key)
        if isinstance(value, Mapping) and isinstance(old, dict) and _same_kind(old, value):
            out[key] = overlay(old, value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _same_kind(old: Mapping[str, Any], new: Mapping[str, Any]) -> bool:
    return all(new[tag] == old.get(tag) for tag in ("type", "name") if tag in new)


PAPER_BASE = "paper"


def check_base(base: Any) -> None:
    """ValueError unless ``base`` is ``"paper"``, ``"paper:NAME"`` or a path (unchecked)."""
    if not isinstance(base, str) or not base.strip():
        raise ValueError(f"base = {base!r}: expected 'paper', 'paper:NAME' or a scenario file path")
    head, sep, name = base.partition(":")
    if head == PAPER_BASE and sep and name not in ControllerConfig.registry:
        valid = ", ".join([PAPER_BASE, *(f"paper:{c}" for c in sorted(ControllerConfig.registry))])
        raise ValueError(f"base = {base!r}: no controller {name!r}; valid: {valid}")


def _base_dict(base: Any, root: Path, label: str, seen: tuple[Path, ...]) -> dict[str, Any]:
    """The validated ``base`` as a full dict (every default filled in)."""
    try:
        check_base(base)
    except ValueError as exc:
        raise ScenarioError(f"{label}: {exc}") from None
    head, _, name = base.partition(":")
    if head == PAPER_BASE:
        return _load(paper_preset(name or None), root, "base 'paper'", seen).to_dict()
    path = Path(base).expanduser()
    if not path.is_absolute():
        path = root / path
    if path.resolve() in seen:
        chain = " -> ".join(str(p) for p in (*seen, path.resolve()))
        raise ScenarioError(f"{label}: base = {base!r}: the bases form a cycle: {chain}")
    return _load(path, root, label, seen).to_dict()


def _load(
    source: str | Path | Mapping[str, Any], root: Path, label: str, seen: tuple[Path, ...]
) -> Scenario:
    if isinstance(source, Mapping):
        data: Any = dict(source)
    else:
        path = Path(source)
        label = str(path)
        data = read_toml(path)
        _resolve_paths(data, path.parent)
        root = path.parent
        seen = (*seen, path.resolve())
    if isinstance(data, dict) and "base" in data:
        data = overlay(_base_dict(data.pop("base"), root, label, seen), data)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, label, data=data)) from None


def load_scenario(source: str | Path | Mapping[str, Any], *, root: Path | None = None) -> Scenario:
    """A scenario from a TOML file or a dict; raises :class:`ScenarioError`.

    A ``base`` at the top (``"paper"``, ``"paper:NAME"`` or a scenario file path,
    relative to the file's folder, or for a dict to ``root``, default the working
    directory) is the scenario it starts from (module docstring).
    """
    return _load(source, root if root is not None else Path.cwd(), "scenario", ())


def paper_scenario(controller: str = "proposed", **overrides: Any) -> Scenario:
    """The paper's section 4.1 set-up (``base = "paper:CONTROLLER"``), with
    ``overrides`` (``simulation__duration=2.0`` sets ``simulation.duration``; a whole
    table given replaces the preset's)."""
    data = load_scenario({"base": f"{PAPER_BASE}:{controller}"}).to_dict()
    for key, value in overrides.items():
        set_dotted(data, key.replace("__", "."), value)
    return load_scenario(data)
