"""The paper's ideal actuator (eqs. 7-8): a mass flow ``valve_gain * u`` into the air
spring without limit, the chamber pressure a perturbation ``p_as`` about an unspecified
charge (its compression term acts on ``p_as`` alone). No state, no fault.
``[actuator] model = "ideal"`` (the default)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal, NamedTuple

from pydantic import Field

from .._compiling import inlined
from ..status import OK
from . import compiled
from .interface import ActuatorConfig, CornerGas


class IdealParams(NamedTuple):
    """The compiled ideal actuator: the valve gain ``sigma_pc q_as`` (kg/(s V))."""

    valve_gain: float


class IdealActuator(ActuatorConfig):
    """The paper's actuator: ``m_dot = valve_gain u`` (``plant.valve_gain``)."""

    model: Literal["ideal"] = Field(
        "ideal", description="'ideal': the paper's eqs. 7-8; 'valve': ISO 6358 valve, p_abs"
    )

    def compiled(self, gas: CornerGas, faults: Sequence[Any] = ()) -> IdealParams:
        return IdealParams(float(gas.valve_gain))


@inlined
def _exogenous(act: IdealParams, t: float) -> tuple[()]:
    return ()


@inlined
def _compression_pressure(act: IdealParams, p_as: float) -> float:
    return p_as


@inlined
def _inflow(act, p_chamber, x, j, u, aexo, gas_constant, gas_temperature, area):
    return gas_constant * gas_temperature * act.valve_gain * u / area  # eq. (8)


@inlined
def _rates(act, x, j, u, aexo, dx):
    return None


@inlined
def _check(act: IdealParams, p_as: float) -> int:
    return OK


@inlined
def _record(act, p_as, x, j, aexo, vals, i):
    return i


compiled.actuator_exogenous.implement(IdealParams, _exogenous)
compiled.compression_pressure.implement(IdealParams, _compression_pressure)
compiled.chamber_inflow.implement(IdealParams, _inflow)
compiled.actuator_rates.implement(IdealParams, _rates)
compiled.actuator_check.implement(IdealParams, _check)
compiled.actuator_record.implement(IdealParams, _record)
