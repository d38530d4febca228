"""Vehicles: the scenario's ``[vehicle]`` table and its models, one file each.

``model = "quarter_car"`` (:mod:`.quarter_car`, the default) is the paper's. The
interface a model implements is :mod:`.interface` (its states, corners, wheels,
channels, recorded columns, metric signals and static equilibrium) and
:mod:`.compiled` (its dynamics; the RK4 stepping is written there once for all).
"""

from . import compiled
from .interface import (
    CORNER_CHANNELS,
    CORNER_KINDS,
    ChannelKind,
    ChannelSpec,
    CornerParameters,
    Equilibrium,
    MetricLayout,
    StateSpec,
    VehicleModel,
    Wheel,
    corner_channel_index,
    vehicle_from_dict,
)
from .quarter_car import QuarterCar, QuarterCarModel

__all__ = [
    "CORNER_CHANNELS",
    "CORNER_KINDS",
    "ChannelKind",
    "ChannelSpec",
    "CornerParameters",
    "Equilibrium",
    "MetricLayout",
    "QuarterCar",
    "QuarterCarModel",
    "StateSpec",
    "VehicleModel",
    "Wheel",
    "compiled",
    "corner_channel_index",
    "vehicle_from_dict",
]
