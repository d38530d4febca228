"""Vehicles: the scenario's ``[vehicle]`` table and its models, one file each.

``model = "quarter_car"`` (:mod:`.quarter_car`, the default) is the paper's;
``"half_car"`` (:mod:`.half_car`) and ``"full_car"`` (:mod:`.full_car`) a rigid body on two
and four pneumatic corners (:mod:`.rigid_body`, :mod:`.body_vehicle`). The
interface a model implements is :mod:`.interface` (its states, corners, wheels,
channels, recorded columns, metric signals and static equilibrium) and
:mod:`.compiled` (its dynamics; the RK4 stepping is written there once for all).
"""

from . import compiled
from .full_car import FullCar, FullCarModel
from .half_car import HalfCar, HalfCarModel
from .interface import (
    BODY_CHANNELS,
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
    "BODY_CHANNELS",
    "CORNER_CHANNELS",
    "CORNER_KINDS",
    "ChannelKind",
    "ChannelSpec",
    "CornerParameters",
    "Equilibrium",
    "FullCar",
    "FullCarModel",
    "HalfCar",
    "HalfCarModel",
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
