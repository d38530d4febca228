"""The controller interface every controller (built-in or a user's) implements.

A controller is a compiled *step* function with the signature :data:`STEP_SIGNATURE`::

    u, status = step(t, y, state, params, sample_period, diagnostics)

called once per controller sample, at ``t = k * sample_period`` (s), with

* ``y`` (shape (7,)): the measurement vector, ordered as :data:`MEASUREMENTS`; a controller
  uses only the channels it declares it measures (the others hold the true values);
* ``state`` (shape (n,)): the controller's own state at ``t``; the step overwrites it with
  the state at ``t + sample_period`` (the *new state*), the input being held (ZOH);
* ``params`` (shape (m,)): the controller's parameters, packed by its config;
* ``diagnostics`` (shape (d,)): internals the step writes for recording (its names are
  :attr:`CompiledController.diagnostic_names`);

and returns the valve voltage ``u`` (V) to hold until the next sample and a status
(0 = fine; any other value stops the run with ``status_messages[status]``).

Plain floats and arrays only, so one compiled simulator loop serves every controller
(the step is passed as a first-class function) and its machine code is cached.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from numba import types
from pydantic import BaseModel, ConfigDict, Field

from ..parameters import QuarterCarParameters

STEP_SIGNATURE = types.Tuple((types.float64, types.int64))(
    types.float64,
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
    types.float64,
    types.float64[::1],
)
STEP_TYPE = types.FunctionType(STEP_SIGNATURE)

MEASUREMENTS = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_u_ddot", "z_s_ddot")
Y_ZS, Y_ZS_DOT, Y_ZU, Y_ZU_DOT, Y_PAS, Y_ZU_DDOT, Y_ZS_DDOT = range(7)
N_MEASUREMENTS = len(MEASUREMENTS)


@dataclasses.dataclass(frozen=True)
class CompiledController:
    """What the simulator needs of a controller: the step and its packed data.

    ``margin_index`` names the diagnostic that holds the prescribed-performance margin
    (``-1`` if the controller has none); the simulator tracks its minimum.
    """

    name: str
    step: Callable[..., tuple[float, int]]
    params: npt.NDArray[np.float64]
    initial_state: npt.NDArray[np.float64]
    diagnostic_names: tuple[str, ...] = ()
    status_messages: dict[int, str] = dataclasses.field(default_factory=dict)
    margin_index: int = -1


class ControllerConfig(BaseModel):
    """Base of every controller's validated configuration.

    A subclass sets ``name`` (a ``Literal``), registers itself with
    :func:`register_controller` and implements :meth:`build`.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    nominal_sprung_mass: float = Field(
        550.0, gt=0.0, le=1.0e5, description="sprung mass the controller is designed for (kg)"
    )

    registry: ClassVar[dict[str, type[ControllerConfig]]] = {}

    def build(
        self,
        plant: QuarterCarParameters,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        """Pack this configuration for the compiled loop.

        ``plant`` is the *nominal* model the controller may know
        (:func:`~pneumatic_suspension.simulator.nominal_plant`: ``sprung_mass`` is this
        config's ``nominal_sprung_mass``, ``bellow_stiffness`` is 0; the true mass, its
        variation and the disturbances are never passed); ``y0`` the first measurement,
        for initialising observers; ``voltage_limit`` (V) the valve's saturation, which
        the controller applies itself so that its observer sees the voltage actually
        applied.
        """
        raise NotImplementedError

    def check_initial(self, y0: npt.NDArray[np.float64]) -> None:  # noqa: B027
        """Raise ValueError if the initial condition is outside this controller's domain."""


def register_controller(cls: type[ControllerConfig]) -> type[ControllerConfig]:
    """Class decorator: make a controller selectable by its ``name``."""
    name_field = cls.model_fields["name"]
    default = name_field.default
    if not isinstance(default, str):
        raise TypeError(f"{cls.__name__}.name needs a string default")
    ControllerConfig.registry[default] = cls
    return cls


def controller_names() -> tuple[str, ...]:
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
        raise ValueError(
            f"controller.name = {name!r} is not a known controller; "
            f"valid: {', '.join(sorted(ControllerConfig.registry))}"
        )
    return ControllerConfig.registry[name].model_validate(data)
