"""Actuators: the scenario's ``[actuator]`` table and its models, one file each.

``model = "ideal"`` (:mod:`.ideal`, the default) is the paper's; ``model = "valve"``
(:mod:`.valve`) the ISO 6358 proportional valve. The interface a model implements is
:mod:`.interface` (the table, its states, recorded columns and faults) and
:mod:`.compiled` (the laws a vehicle's dynamics call).
"""

from . import compiled
from .ideal import IdealActuator, IdealParams
from .interface import ActuatorConfig, Column, CornerGas, actuator_from_dict
from .valve import (
    REFERENCE_DENSITY,
    REFERENCE_TEMPERATURE,
    ValveActuator,
    ValveParams,
    chamber_mass_flow,
    orifice_flow,
    phi,
    port_opening,
    spool_rate,
    valve_exogenous,
)

__all__ = [
    "REFERENCE_DENSITY",
    "REFERENCE_TEMPERATURE",
    "ActuatorConfig",
    "Column",
    "CornerGas",
    "IdealActuator",
    "IdealParams",
    "ValveActuator",
    "ValveParams",
    "actuator_from_dict",
    "chamber_mass_flow",
    "compiled",
    "orifice_flow",
    "phi",
    "port_opening",
    "spool_rate",
    "valve_exogenous",
]
