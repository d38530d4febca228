"""The actuator interface: the scenario's ``[actuator]`` table and what a model of it
declares.

An actuator model is one file: a :class:`ActuatorConfig` subclass (its fields are its
parameters; ``model`` a ``Literal`` naming it) that declares its own states (per
corner), recorded columns and plant faults, packs its compiled parameters
(:meth:`ActuatorConfig.compiled`, a ``NamedTuple`` of floats) and implements the
compiled laws of :mod:`.compiled` for that tuple. Defining the subclass registers it;
``[actuator] model = "NAME"`` selects it (default ``"ideal"``). A vehicle has one
actuator per corner, each built from the one table for its corner.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar, NamedTuple

from pydantic import Field

from .._registry import RegisteredConfig


class Column(NamedTuple):
    """A recorded signal: its name, unit and meaning."""

    name: str
    unit: str
    description: str


class CornerGas(NamedTuple):
    """What an actuator needs of its corner's air spring to size itself: the valve
    gain ``sigma_pc q_as`` of the paper's model (kg/(s V), eqs. 7-8), the gas
    temperature T (K) and the corner's static charge (Pa abs; None: the actuator's own,
    ``[actuator] static_pressure``; a car charges each corner for its own load)."""

    valve_gain: float
    gas_temperature: float
    static_pressure: float | None = None


class ActuatorConfig(RegisteredConfig):
    """Base of every actuator model's ``[actuator]`` table (module docstring).

    ``voltage_limit`` applies to every model: the command is clipped to
    ``[-voltage_limit, voltage_limit]`` (V) before it reaches the actuator.
    """

    registry: ClassVar[dict[str, type[Any]]] = {}
    tag: ClassVar[str] = "model"
    family: ClassVar[str] = "actuator"
    default_tag: ClassVar[str | None] = "ideal"

    model: str
    voltage_limit: float | None = Field(
        None, gt=0.0, le=1000.0, description="symmetric saturation |u| <= limit (V); none"
    )

    #: The actuator's own states at one corner (names; the valve's spool), appended to
    #: the vehicle's states, corner after corner.
    state_names: ClassVar[tuple[str, ...]] = ()
    #: The columns it records at each corner (after the vehicle's).
    record_columns: ClassVar[tuple[Column, ...]] = ()
    #: The plant faults it models (``[[faults]]`` types: valve_stuck, supply_lost, leak).
    plant_faults: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        if isinstance(cls.tag_default(), str):
            ActuatorConfig.register(cls)

    @property
    def limit(self) -> float:
        """The voltage limit (V; inf without one)."""
        return math.inf if self.voltage_limit is None else float(self.voltage_limit)

    def compiled(self, gas: CornerGas, faults: Sequence[Any] = ()) -> Any:
        """The compiled parameters (a ``NamedTuple`` of floats) of this actuator at a
        corner of air spring ``gas``, with the plant ``faults`` of the scenario."""
        raise NotImplementedError

    def static_pressure_offset(self, charge: float | None = None) -> float:
        """The pressure (Pa) the compression term of eq. 8 adds to the state ``p_as``:
        0 for the paper's gauge-pressure air spring, the static charge (``charge``, the
        corner's, or the table's) for one on its absolute pressure (what the force laws
        and LQR invert)."""
        return 0.0

    def check_charge(self, charge: float, where: str) -> None:  # noqa: B027
        """Raise ValueError if a corner's static charge (Pa abs) cannot be held."""

    def spool_overlap(self) -> tuple[float, float]:
        """``(overlap dead band as a fraction of the stroke, full-scale command (V))`` of
        its spool, for a design that inverts the overlap; the ideal actuator has none:
        ``(0, 10 V)``."""
        return 0.0, 10.0

    def initial_state(self) -> tuple[float, ...]:
        """Its states at t = 0 (as :attr:`state_names`)."""
        return ()

    def check_initial(self, p_as: float, where: str) -> None:  # noqa: B027
        """Raise ValueError if the chamber state ``p_as`` (Pa) at t = 0 is outside this
        actuator's valid region (``where`` names the field)."""


def actuator_from_dict(data: Any) -> ActuatorConfig:
    """Validate an ``[actuator]`` table as the model it names (default ``"ideal"``)."""
    from .._registry import config_from_data

    return config_from_data(ActuatorConfig, data)
