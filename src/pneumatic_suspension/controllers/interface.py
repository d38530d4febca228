"""The controller interface every controller (built-in or a user's) implements.

A controller commands every actuator of the vehicle. It is one of two kinds
(``scope``):

* a **per-corner** controller (``scope = "corner"``, the default; every built-in
  controller): the loop runs its step at each corner, on that corner's channels, with
  the parameters it packed for that corner (:meth:`ControllerConfig.parameters` gets
  the corner's nominal quarter car, :class:`~..vehicles.CornerParameters`: its share of
  the static load, its springs, its air spring and actuator), and applies the one
  command it returns to that corner's actuator. On the quarter car it runs once;
* a **whole-vehicle** controller (``scope = "vehicle"``): its step sees every channel of
  the vehicle (``measures`` names them as the vehicle's channel table does) and writes
  one command per actuator (:data:`VEHICLE_STEP_SIGNATURE`).

A per-corner controller is a compiled *step* function with the signature
:data:`STEP_SIGNATURE`::

    u, status = step(t, y, state, params, sample_period, diagnostics)

called once per controller sample, at ``t = k * sample_period`` (s), with

* ``y`` (shape (8,)): the corner's measurement vector, ordered as :data:`MEASUREMENTS`
  (index it by name: ``y[Y.z_s]``). Only the channels the controller declares
  (``measures``) hold values; the others are NaN, so a read of an undeclared channel
  poisons the output and :func:`~pneumatic_suspension.check_controller` names it;
* ``state`` (shape (n,)): the controller's own state at ``t``; the step overwrites it with
  the state at ``t + sample_period`` (the input being held, ZOH);
* ``params`` (shape (m,)): the parameters, packed in the order of the config's generated
  layout ``Config.P`` (index by name: ``params[P.kp]``);
* ``diagnostics`` (shape (d,)): the internals the step writes for recording, as declared
  in ``diagnostics`` (index by name through ``Config.D``: ``diagnostics[D.error]``);

and returns the valve voltage ``u`` (V) to hold until the next sample and a status (0 =
fine; a declared code of ``status_messages`` stops the run with its message). A
whole-vehicle step is ``status = step(t, y, state, params, sample_period, diagnostics,
u)``: ``y`` every channel, ``u`` (n_actuators,) the commands it writes.

A controller may also be plain Python (numpy, torch, OSQP, ...; ``controllers.plain``):
a config that overrides :meth:`ControllerConfig.controller` to return an object with
``step(t, y) -> u``, a step function ``step(t, y) -> u``, or a step of the signature
above that numba cannot compile. The simulator calls it at each sample, the compiled
plant stepping in between.

A controller is a :class:`ControllerConfig` subclass: its pydantic fields are its
settings, the class declares ``measures``, ``diagnostics`` (and optionally
``status_messages``, ``margin_diagnostic``) and is registered with its step::

    register_controller(PDConfig, step=pd_step)

The default :meth:`ControllerConfig.build` packs every numeric field in declaration
order (the layout ``P`` is generated from the field list), starts from
:meth:`ControllerConfig.initial_state` (empty by default) and hands the step to the
simulator. Plain floats and arrays only, so one compiled simulator loop serves every
controller (the step is passed as a first-class function) and its machine code is cached.

Controllers are found by name in the registry; names not registered yet are looked up
in the installed packages' entry points (group :data:`ENTRY_POINT_GROUP`) and a
scenario's ``plugins`` (files or modules, :func:`load_plugin`) are imported first.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from importlib import metadata
from typing import TYPE_CHECKING, Any, ClassVar, Literal, overload

import numpy as np
import numpy.typing as npt
from numba import types
from pydantic import ConfigDict, Field

from .._registry import RegisteredConfig
from ..actuators.interface import ActuatorConfig
from ..vehicles.interface import CORNER_KINDS, CornerParameters, VehicleModel
from .plugins import ENTRY_POINT_GROUP, load_plugin

if TYPE_CHECKING:
    from ..scenario import SimulationSettings

#: The channels of a per-corner controller's ``y``, in order (a corner's channels:
#: ``vehicles.CORNER_CHANNELS``).
MEASUREMENTS = CORNER_KINDS

STEP_SIGNATURE = types.Tuple((types.float64, types.int64))(
    types.float64,
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
    types.float64,
    types.float64[::1],
)
"""``(t, y, state, params, sample_period, diagnostics) -> (u, status)``: numba signature
of a controller step (``@njit(STEP_SIGNATURE, cache=True)``)."""
STEP_TYPE = types.FunctionType(STEP_SIGNATURE)
VEHICLE_STEP_SIGNATURE = types.int64(
    types.float64,
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
    types.float64,
    types.float64[::1],
    types.float64[::1],
)
"""``(t, y, state, params, sample_period, diagnostics, u) -> status``: numba signature
of a whole-vehicle controller's step (``u`` (n_actuators,) the commands it writes)."""
VEHICLE_STEP_TYPE = types.FunctionType(VEHICLE_STEP_SIGNATURE)
Scope = Literal["corner", "vehicle"]


def layout(names: Sequence[str], typename: str = "Layout") -> Any:
    """A named tuple of integer offsets, ``names[i] -> i``, for indexing a packed array
    by name in a compiled step (numba treats a global named tuple as a constant)."""
    names = tuple(names)
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"{typename}: duplicate names {', '.join(dup)}")
    cls = collections.namedtuple(typename, names)  # type: ignore[misc]
    return cls(*range(len(names)))


Y = layout(MEASUREMENTS, "Measurements")
"""Index of each measurement channel in ``y``: ``y[Y.z_s]``."""
Y_ZS, Y_ZS_DOT, Y_ZU, Y_ZU_DOT, Y_PAS, Y_ZU_DDOT, Y_ZS_DDOT, Y_DEFLECTION = Y


_EXPLICIT_PARAMETERS: set[type] = set()  # config classes that list parameter_names


class ControllerContractError(ValueError):
    """A controller breaks the interface (raised by declarations and ``check_controller``)."""


@dataclasses.dataclass(frozen=True)
class CompiledController:
    """What the simulator needs of a controller: the step and its packed data.

    One corner's (``scope = "corner"``: the simulator builds one per corner) or the
    whole vehicle's. ``measures`` names the channels of ``y`` the step is given (the
    others are NaN); ``margin_index`` the diagnostic that holds the
    prescribed-performance margin (``-1`` if none), whose minimum the simulator tracks;
    ``status_diagnostics`` the diagnostics a stop message shows; ``python`` the object a
    controller written in plain Python gave (:meth:`ControllerConfig.controller`), whose
    ``step(t, y)`` the simulator calls at each sample (``step`` is then unused).
    """

    name: str
    step: Callable[..., Any] | None
    params: npt.NDArray[np.float64]
    initial_state: npt.NDArray[np.float64]
    diagnostic_names: tuple[str, ...] = ()
    status_messages: Mapping[int, str] = dataclasses.field(default_factory=dict)
    margin_index: int = -1
    measures: tuple[str, ...] = MEASUREMENTS
    scope: Scope = "corner"
    status_diagnostics: tuple[str, ...] = ()
    python: Any = None

    def measured_mask(self, channels: Sequence[str] = MEASUREMENTS) -> npt.NDArray[np.float64]:
        """1.0 for each of ``channels`` (default: a corner's, :data:`MEASUREMENTS`) the
        step is given, else 0.0."""
        return np.array([1.0 if n in self.measures else 0.0 for n in channels])

    def mask(
        self, y: npt.NDArray[np.float64], channels: Sequence[str] = MEASUREMENTS
    ) -> npt.NDArray[np.float64]:
        """``y`` with the channels the step is not given set to NaN (a copy)."""
        return np.where(self.measured_mask(channels) != 0.0, y, math.nan)


def designed_sprung_mass(plant: CornerParameters | Any) -> float:
    """The sprung mass a controller built for ``plant`` is designed for (kg): a corner's
    share (``CornerParameters.sprung_mass``), or for a :class:`VehicleDesign` the sum of
    its corners' shares."""
    if isinstance(plant, VehicleDesign):
        return float(sum(c.sprung_mass for c in plant.corners))
    return float(plant.sprung_mass)


@dataclasses.dataclass(frozen=True)
class VehicleDesign:
    """What a whole-vehicle controller may know of the vehicle it is built for: its
    ``[vehicle]`` table, each corner's nominal quarter car (as a per-corner controller
    gets it), the channel table (``y``'s order) and the command count."""

    vehicle: Any
    corners: tuple[CornerParameters, ...]
    channels: tuple[Any, ...]

    @property
    def n_actuators(self) -> int:
        return len(self.corners)


class ControllerConfig(RegisteredConfig):
    """Base of every controller's validated configuration.

    A subclass sets ``name`` (a ``Literal`` with a default), declares what its step
    reads and writes, and is registered with :func:`register_controller`:

    * ``measures``: the channels of :data:`MEASUREMENTS` the step reads (the others are
      NaN); override :meth:`measurements` when it depends on the settings (a
      whole-vehicle controller: :meth:`vehicle_measurements`, given the vehicle);
    * ``diagnostics``: the names of the internals the step writes (``D`` is their
      generated layout);
    * ``status_messages``: ``{code: "short: text"}`` of every non-zero status the step
      may return;
    * ``margin_diagnostic``: the diagnostic holding a prescribed-performance margin
      (m), tracked as ``ppf_min_margin``;
    * ``parameter_names``: the packed parameters (``P`` is their generated layout);
      by default every float/int/bool field in declaration order, packed by
      :meth:`parameters` from the fields' values;
    * ``scope``: ``"corner"`` (the default: one step per corner, on its channels) or
      ``"vehicle"`` (one step on every channel, writing every command; module docstring);
    * ``status_diagnostics``: the diagnostics a run's stop message shows (e.g. the
      tracking error and the funnel's bounds).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")
    tag: ClassVar[str] = "name"
    family: ClassVar[str] = "controller"

    name: str
    nominal_sprung_mass: float | None = Field(
        None,
        gt=0.0,
        le=1.0e5,
        description="sprung mass the controller is designed for (kg; the whole vehicle's: "
        "each corner gets its share); unset: the vehicle's nominal mass (the quarter car's "
        "550 kg, Table 1)",
    )

    registry: ClassVar[dict[str, type[ControllerConfig]]] = {}
    step: ClassVar[Callable[..., tuple[float, int]] | None] = None
    measures: ClassVar[tuple[str, ...] | None] = None
    diagnostics: ClassVar[tuple[str, ...]] = ()
    status_messages: ClassVar[Mapping[int, str]] = {}
    margin_diagnostic: ClassVar[str | None] = None
    parameter_names: ClassVar[tuple[str, ...]] = ()
    scope: ClassVar[Scope] = "corner"
    status_diagnostics: ClassVar[tuple[str, ...]] = ()
    P: ClassVar[Any]
    D: ClassVar[Any]

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        if "parameter_names" in cls.__dict__:
            _EXPLICIT_PARAMETERS.add(cls)
        elif not any(b in _EXPLICIT_PARAMETERS for b in cls.__mro__[1:]):
            # generated: every float/int/bool field, in declaration order
            cls.parameter_names = tuple(
                n
                for n, f in cls.model_fields.items()
                if n != "name"
                and (f.annotation in (float, int, bool) or n == "nominal_sprung_mass")
            )
        cls.P = layout(cls.parameter_names, f"{cls.__name__}Params")
        cls.D = layout(cls.diagnostics, f"{cls.__name__}Diagnostics")

    # -- what a controller may override ------------------------------------------------
    def measurements(self) -> tuple[str, ...]:
        """The channels the step reads (default: the class's ``measures``)."""
        return tuple(type(self).measures or ())

    def vehicle_measurements(self, vehicle: VehicleModel) -> tuple[str, ...]:
        """The channels a whole-vehicle step reads on ``vehicle`` (the scenario's
        ``[vehicle]``; its channel names: ``vehicle.channels()``), within the class's
        ``measures``; default :meth:`measurements`. Override it when they depend on the
        vehicle (its corners' names, a body that rolls); raise ValueError for a vehicle
        the controller cannot run on. A per-corner controller's are :meth:`measurements`."""
        return self.measurements()

    def parameters(
        self, plant: CornerParameters | Any, sample_period: float, voltage_limit: float
    ) -> Mapping[str, float | npt.NDArray[np.float64]]:
        """The values of ``parameter_names`` (default: the fields' values). The last may
        be an array (a variable-length block, e.g. a network's centres).

        ``plant``: for a per-corner controller the corner's nominal quarter car
        (:class:`~..vehicles.CornerParameters`); for a whole-vehicle one the
        :class:`VehicleDesign` (the vehicle and each corner's). ``nominal_sprung_mass``
        is packed resolved: the mass the step is designed for, ``plant``'s (kg; a
        corner's share, or the whole vehicle's), whether the field is set or not."""
        return {
            n: designed_sprung_mass(plant)
            if n == "nominal_sprung_mass"
            else float(getattr(self, n))
            for n in self.parameter_names
        }

    def initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The step's state at t = 0 from the first measurement ``y0`` (undeclared
        channels NaN); default: no state."""
        return np.zeros(0)

    def controller(
        self, plant: CornerParameters | Any, sample_period: float, y0: npt.NDArray[np.float64]
    ) -> Any:
        """A controller written in plain Python (numpy, torch, OSQP, ...): override this
        instead of registering a compiled step. Return an object whose ``step(t, y)``
        returns the command (V; a whole-vehicle controller: an array, one per actuator),
        or ``(command, diagnostics)`` with the declared ``diagnostics`` in order. It is
        called with ``plant``, ``sample_period`` and ``y0`` as :meth:`build` is, once per
        corner for a per-corner controller (each corner its own object: keep its memory
        there), and its step at every sample with that corner's ``y`` (the undeclared
        channels NaN). The compiled plant steps between the samples
        (``controllers.plain``)."""
        raise NotImplementedError

    def check_initial(self, y0: npt.NDArray[np.float64]) -> None:  # noqa: B027
        """Raise ValueError if the initial condition is outside this controller's domain."""

    def for_actuator(self, actuator: ActuatorConfig) -> ControllerConfig:
        """This configuration with what it takes from the scenario's ``[actuator]``
        filled in (the simulator calls it before :meth:`build`); default: itself. (The
        built-in controllers read the actuator from their corner,
        ``CornerParameters.actuator``, instead.)"""
        return self

    def for_simulation(self, simulation: SimulationSettings) -> ControllerConfig:
        """This configuration with what it takes from the scenario's ``[simulation]``
        filled in (the simulator calls it after :meth:`for_actuator`, before
        :meth:`build`): e.g. ``mpc`` designs for ``simulation.command_delay`` (the ECU's
        computation delay, in samples). The sample period needs no hook: :meth:`build`
        is given it. Default: itself."""
        return self

    # -- the default packing -------------------------------------------------------------
    def pack_parameters(
        self, values: Mapping[str, float | npt.NDArray[np.float64]]
    ) -> npt.NDArray[np.float64]:
        """``values`` packed in the order of ``P`` (names exactly ``parameter_names``)."""
        names = self.parameter_names
        if tuple(values) != names:
            raise ControllerContractError(
                f"controller {self.name!r}: parameters() gives {', '.join(values) or '-'}; "
                f"parameter_names are {', '.join(names) or '-'} (same names, same order)"
            )
        if not names:
            return np.zeros(0)
        head: list[float] = []
        for n in names[:-1]:
            value = values[n]
            if isinstance(value, float | int):  # the common case, without numpy's calls
                head.append(float(value))
                continue
            part = np.atleast_1d(np.asarray(value, dtype=np.float64))
            if part.shape != (1,):
                raise ControllerContractError(
                    f"controller {self.name!r}: parameter {n!r} has shape {part.shape}; "
                    "only the last parameter may be an array"
                )
            head.append(float(part[0]))
        last = np.atleast_1d(np.asarray(values[names[-1]], dtype=np.float64))
        return np.concatenate([np.asarray(head, dtype=np.float64), last])

    def build(
        self,
        plant: CornerParameters | Any,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        """Pack this configuration for the compiled loop.

        ``plant`` is the *nominal* model the controller may know: its corner's
        (:class:`~..vehicles.CornerParameters`: ``sprung_mass`` the corner's share of this
        config's ``nominal_sprung_mass``, ``bellow_stiffness`` 0; the true mass, its
        variation and the disturbances are never passed), or for a whole-vehicle
        controller the :class:`VehicleDesign`; ``sample_period`` (s); ``y0`` the first
        measurement (undeclared channels NaN), for initialising observers;
        ``voltage_limit`` (V) the actuator's saturation, which a controller may apply
        itself (the loop clips the command in any case).
        """
        cls = type(self)
        python = None
        if _writes_python(cls):
            python = self.controller(plant, sample_period, y0)
            if not callable(getattr(python, "step", None)):
                raise ControllerContractError(
                    f"controller {self.name!r}: controller() gave {type(python).__name__!r}, "
                    "which has no step(t, y) method"
                )
        elif cls.step is None:
            raise ControllerContractError(
                f"controller {self.name!r}: no step; register it with "
                f"register_controller({cls.__name__}, step=...)"
            )
        diag = cls.diagnostics
        margin = diag.index(cls.margin_diagnostic) if cls.margin_diagnostic else -1
        return CompiledController(
            name=self.name,
            step=cls.step,
            params=self.pack_parameters(self.parameters(plant, sample_period, voltage_limit)),
            initial_state=np.ascontiguousarray(self.initial_state(y0), dtype=np.float64),
            diagnostic_names=diag,
            status_messages=dict(cls.status_messages),
            margin_index=margin,
            measures=(
                self.vehicle_measurements(plant.vehicle)
                if cls.scope == "vehicle" and isinstance(plant, VehicleDesign)
                else self.measurements()
            ),
            scope=cls.scope,
            status_diagnostics=tuple(cls.status_diagnostics),
            python=python,
        )


def _check_declarations(cls: type[ControllerConfig]) -> None:
    """Refuse (ControllerContractError) malformed class-level declarations."""
    where = f"{cls.__name__}"
    measures = cls.measures
    if measures is None:
        raise ControllerContractError(
            f"{where}.measures: declare the channels the step reads, a tuple of names "
            f"from {', '.join(MEASUREMENTS)} (() for none)"
        )
    if cls.scope not in ("corner", "vehicle"):
        raise ControllerContractError(
            f"{where}.scope = {cls.scope!r}: 'corner' (a step per corner) or 'vehicle'"
        )
    # a whole-vehicle controller names the vehicle's channels: checked when it is built
    known = MEASUREMENTS if cls.scope == "corner" else measures
    unknown = [m for m in measures if m not in known]
    if unknown or len(set(measures)) != len(measures):
        raise ControllerContractError(
            f"{where}.measures = {tuple(measures)!r}: unknown or repeated channel "
            f"{', '.join(map(repr, unknown)) or '(repeated)'}; valid: {', '.join(MEASUREMENTS)}"
        )
    diag = cls.diagnostics
    if not all(isinstance(d, str) and d.isidentifier() for d in diag):
        raise ControllerContractError(
            f"{where}.diagnostics = {diag!r}: each must be an identifier (a signal name)"
        )
    for code, text in cls.status_messages.items():
        if not (isinstance(code, int) and code > 0 and isinstance(text, str) and text):
            raise ControllerContractError(
                f"{where}.status_messages: {code!r}: {text!r}: codes are integers > 0 "
                "(0 is fine) with a non-empty message"
            )
    missing = [d for d in cls.status_diagnostics if d not in diag]
    if missing:
        raise ControllerContractError(
            f"{where}.status_diagnostics: {', '.join(missing)} not among its diagnostics "
            f"({', '.join(diag) or 'none'})"
        )
    if cls.margin_diagnostic is not None and cls.margin_diagnostic not in diag:
        raise ControllerContractError(
            f"{where}.margin_diagnostic = {cls.margin_diagnostic!r} is not one of its "
            f"diagnostics ({', '.join(diag) or 'none'})"
        )


@overload
def register_controller(cls: type[ControllerConfig]) -> type[ControllerConfig]: ...
@overload
def register_controller(
    cls: None = None, *, step: Callable[..., tuple[float, int]] | None = None
) -> Callable[[type[ControllerConfig]], type[ControllerConfig]]: ...
@overload
def register_controller(
    cls: type[ControllerConfig], *, step: Callable[..., tuple[float, int]] | None = None
) -> type[ControllerConfig]: ...
def register_controller(
    cls: type[ControllerConfig] | None = None,
    *,
    step: Callable[..., tuple[float, int]] | None = None,
) -> Any:
    """Make a controller selectable by its ``name``: ``register_controller(Cls, step=f)``
    or as a class decorator ``@register_controller`` (the class then sets ``step`` or
    overrides ``build``). Checks the declarations (ControllerContractError)."""
    if cls is None:
        return lambda c: register_controller(c, step=step)
    if not (isinstance(cls, type) and issubclass(cls, ControllerConfig)):
        raise TypeError(f"register_controller: {cls!r} is not a ControllerConfig subclass")
    default = cls.model_fields["name"].default
    if not isinstance(default, str):
        raise TypeError(f"{cls.__name__}.name needs a string default (a Literal)")
    if step is not None:
        cls.step = staticmethod(step)
    if (
        "build" not in vars(cls)
        and cls.step is None
        and _inherited_build(cls)
        and not (_writes_python(cls))
    ):
        raise ControllerContractError(
            f"{cls.__name__}: no step; register_controller({cls.__name__}, step=...)"
        )
    _check_declarations(cls)
    ControllerConfig.registry[default] = cls
    return cls


def _writes_python(cls: type[ControllerConfig]) -> bool:
    """True if ``cls`` is a controller in plain Python (it overrides ``controller``)."""
    return cls.controller is not ControllerConfig.controller


def _inherited_build(cls: type[ControllerConfig]) -> bool:
    """True if ``cls`` uses the default :meth:`ControllerConfig.build`."""
    return cls.build is ControllerConfig.build


_ENTRY_POINTS_LOADED = False


def load_entry_points() -> None:
    """Import the controllers installed packages provide (:data:`ENTRY_POINT_GROUP`),
    once per process; an entry point that is a config class not registered yet is
    registered. A broken entry point raises ValueError naming it."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            target = ep.load()
        except Exception as exc:
            raise ValueError(
                f"entry point {ep.name!r} = {ep.value!r} (group {ENTRY_POINT_GROUP}) "
                f"does not load: {type(exc).__name__}: {exc}"
            ) from exc
        is_config = isinstance(target, type) and issubclass(target, ControllerConfig)
        if is_config and target not in ControllerConfig.registry.values():
            register_controller(target)


def controller_names() -> tuple[str, ...]:
    """The registered controllers' names (with the installed packages' ones)."""
    load_entry_points()
    return tuple(ControllerConfig.registry)


def controller_from_dict(data: Any) -> ControllerConfig:
    """Validate ``data`` (a dict with ``name``, or a name) as the registered config."""
    if isinstance(data, ControllerConfig):
        return data
    if isinstance(data, str):
        data = {"name": data}
    if not isinstance(data, dict):
        raise ValueError(f"controller must be a table with a 'name', got {data!r}")
    name = data.get("name")
    if name not in ControllerConfig.registry:
        load_entry_points()
    if name not in ControllerConfig.registry:
        raise ValueError(
            f"controller.name = {name!r} is not a known controller; "
            f"valid: {', '.join(sorted(ControllerConfig.registry))} (a controller of your "
            "own: name its file in the scenario's plugins = [...] or pass --plugin)"
        )
    return ControllerConfig.registry[name].model_validate(data)


__all__ = [
    "ENTRY_POINT_GROUP",
    "MEASUREMENTS",
    "STEP_SIGNATURE",
    "VEHICLE_STEP_SIGNATURE",
    "Y",
    "CompiledController",
    "ControllerConfig",
    "ControllerContractError",
    "VehicleDesign",
    "controller_from_dict",
    "controller_names",
    "layout",
    "load_entry_points",
    "load_plugin",
    "register_controller",
]
