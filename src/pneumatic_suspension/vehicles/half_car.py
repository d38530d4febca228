"""The half car: ``[vehicle] model = "half_car"``, a body that heaves and pitches on a
front and a rear corner (one side of a car in side view: its sprung mass is half the
car's, each axle one corner), each with its own air spring and actuator
(:mod:`.rigid_body` has the equations).

Presets (``preset``, the fields not given): ``"passenger_car"``, one side of the full
car's passenger car (:mod:`.full_car`: Set A of the reference note, an air-spring
passenger car), and ``"paper_car"``, two of the paper's Table 1 corners under half of
the paper car (``I_yy = m a b``: each corner then moves as the paper's quarter car
with its share of the mass, the decoupling test of ``tests/test_half_full_car.py``).
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal, NamedTuple

from pydantic import Field

from .._compiling import inlined
from .._signals import signal_eval
from ..actuators import compiled as act
from . import compiled, rigid_body
from .body_vehicle import CornerPlace, RigidBodyVehicle
from .presets import HALF_CAR_PRESETS


class HalfCarModel(NamedTuple):
    """The compiled half car (the fields of :class:`.rigid_body.BodyModel`)."""

    body: Any
    corners: Any
    arb: Any
    roads: Any
    mass_variation: Any
    body_disturbance: Any
    pressure_disturbance: Any
    accel_x: Any
    accel_y: Any
    actuators: Any
    scratch: Any


class HalfCar(RigidBodyVehicle):
    """A body in heave and pitch on a front and a rear corner (module docstring)."""

    model: Literal["half_car"] = Field(
        "half_car", description="the vehicle: a body in heave and pitch on two corners"
    )
    corners: ClassVar[tuple[str, ...]] = ("front", "rear")
    has_roll: ClassVar[bool] = False
    model_class: ClassVar[Any] = HalfCarModel
    presets: ClassVar[dict[str, dict[str, Any]]] = HALF_CAR_PRESETS

    def corner_places(self) -> tuple[CornerPlace, ...]:
        return (
            CornerPlace("front", self.front, self.cg_to_front, 0.0, 1.0),
            CornerPlace("rear", self.rear, -self.cg_to_rear, 0.0, 1.0),
        )


@inlined
def _exogenous(model: HalfCarModel, t: float, w: Any) -> Any:
    dm = signal_eval(model.mass_variation, t)[0]
    d = signal_eval(model.body_disturbance, t)[0]
    pd = signal_eval(model.pressure_disturbance, t)[0]
    a_x = signal_eval(model.accel_x, t)[0]
    a_y = signal_eval(model.accel_y, t)[0]
    roads = (w[0, 0], w[0, 1], w[1, 0], w[1, 1])
    acts = (
        act.actuator_exogenous(model.actuators[0], t),
        act.actuator_exogenous(model.actuators[1], t),
    )
    return model.body.mass + dm, dm, d, pd, a_x, a_y, roads, acts


compiled.exogenous.implement(HalfCarModel, _exogenous)
_BODY = rigid_body.body_functions(2, 2)
compiled.rhs.implement(HalfCarModel, _BODY.rhs)
compiled.check.implement(HalfCarModel, _BODY.check)
compiled.measure.implement(HalfCarModel, _BODY.measure)
compiled.metric_inputs.implement(HalfCarModel, _BODY.metric_inputs)
compiled.record.implement(HalfCarModel, _BODY.record)
