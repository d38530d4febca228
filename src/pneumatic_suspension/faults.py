"""Timed faults: the scenario's ``[[faults]]`` list.

Plant faults (need an actuator that models them, ``[actuator] model = "valve"``:
``ActuatorConfig.plant_faults``; each type at most once; permanent from ``time``; the
actuator reads them when it is built):

* ``valve_stuck``: the spool freezes at its position at ``time`` (ds/dt = 0);
* ``supply_lost``: the supply pressure decays to the atmosphere,
  ``p_atm + (p_supply - p_atm) exp(-(t - time)/decay_time)``;
* ``leak``: an orifice of sonic conductance ``conductance`` opens from the chamber to the
  atmosphere (the same ISO 6358 law as the valve's ports).

Sensor faults (any actuator, any number), on ``channel`` (a name of the vehicle's channel
table: for the quarter car ``z_s``, ``z_s_dot``, ..., ``deflection``) from ``time`` for
``duration``:

* ``sensor_frozen``: the channel repeats its last reading;
* ``sensor_dropout``: the channel reads 0 (a lost analogue signal reads zero volts).

A fault takes effect at the first RK4 stage (plant) or controller sample (sensor) at or
after its time. A fault never stops a run by itself; one that drives the plant out of its
valid region stops it with the usual status (``volume``, ``pressure``, ``non_finite``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from .sensors import SENSOR_DROPOUT, SENSOR_FROZEN

_CHANNEL = "the channel, by its name in the vehicle's channel table (quarter car: z_s, ...)"


class _Fault(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    time: float = Field(ge=0.0, le=36000.0, description="when the fault happens (s)")


class ValveStuck(_Fault):
    """The spool freezes at its opening at ``time``."""

    type: Literal["valve_stuck"] = "valve_stuck"


class SupplyLost(_Fault):
    """The supply decays to the atmosphere from ``time``."""

    type: Literal["supply_lost"] = "supply_lost"
    decay_time: float = Field(
        1.0, gt=0.0, le=3600.0, description="time constant of the supply's decay (s)"
    )


class Leak(_Fault):
    """An orifice to the atmosphere opens at ``time``."""

    type: Literal["leak"] = "leak"
    conductance: float = Field(
        5.0e-10, gt=0.0, le=1.0e-3, description="ISO 6358 C of the leak (m^3/(s Pa))"
    )


class SensorFrozen(_Fault):
    """``channel`` repeats its last reading from ``time`` for ``duration``."""

    type: Literal["sensor_frozen"] = "sensor_frozen"
    channel: str = Field(description=_CHANNEL)
    duration: float = Field(gt=0.0, le=36000.0, description="how long (s)")


class SensorDropout(_Fault):
    """``channel`` reads 0 from ``time`` for ``duration``."""

    type: Literal["sensor_dropout"] = "sensor_dropout"
    channel: str = Field(description=_CHANNEL)
    duration: float = Field(gt=0.0, le=36000.0, description="how long (s)")


Fault = Annotated[
    ValveStuck | SupplyLost | Leak | SensorFrozen | SensorDropout, Field(discriminator="type")
]
PLANT_FAULTS = ("valve_stuck", "supply_lost", "leak")


def check_faults(
    faults: Sequence[Any],
    duration: float,
    actuator_model: str,
    modelled: Sequence[str],
    channels: Sequence[str],
) -> None:
    """ValueError for a fault outside the run, a plant fault the actuator
    ``actuator_model`` does not model (``modelled``: its ``plant_faults``), a plant fault
    given twice, or a sensor fault on a channel not in ``channels`` (each named by its
    index in ``faults``)."""
    seen: dict[str, int] = {}
    for i, f in enumerate(faults):
        if f.time > duration:
            raise ValueError(
                f"faults[{i}].time = {f.time:.6g} s is outside the run (valid: 0 to "
                f"simulation.duration = {duration:.6g} s)"
            )
        if f.type in PLANT_FAULTS:
            if f.type not in modelled:
                raise ValueError(
                    f"faults[{i}].type = {f.type!r} needs the real valve: set "
                    f"actuator.model = 'valve' (actuator.model = {actuator_model!r} has no "
                    "spool, supply or chamber charge)"
                )
            if f.type in seen:
                raise ValueError(
                    f"faults[{i}].type = {f.type!r} is given twice (also faults"
                    f"[{seen[f.type]}]); a plant fault happens at most once"
                )
            seen[f.type] = i
        elif f.channel not in channels:
            raise ValueError(
                f"faults[{i}].channel = {f.channel!r} is not a channel of this vehicle; "
                f"valid: {', '.join(channels)}"
            )


def sensor_fault_table(faults: Sequence[Any], channels: Sequence[str]) -> npt.NDArray[np.float64]:
    """Rows ``(channel index in channels, kind, t_start, t_end)`` of the sensor faults
    (n, 4); ``channels``: the vehicle's channel names, in the order of ``y``."""
    rows = [
        (
            float(list(channels).index(f.channel)),
            SENSOR_FROZEN if f.type == "sensor_frozen" else SENSOR_DROPOUT,
            float(f.time),
            float(f.time + f.duration),
        )
        for f in faults
        if f.type in ("sensor_frozen", "sensor_dropout")
    ]
    return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(len(rows), 4))


__all__ = [
    "PLANT_FAULTS",
    "Fault",
    "Leak",
    "SensorDropout",
    "SensorFrozen",
    "SupplyLost",
    "ValveStuck",
    "check_faults",
    "sensor_fault_table",
]
