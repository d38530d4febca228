"""The full car: ``[vehicle] model = "full_car"``, a body that heaves, pitches and rolls
on four corners (front left, front right, rear left, rear right), each with its own air
spring and actuator, and optional anti-roll bars front and rear (:mod:`.rigid_body` has
the equations).

Presets (``preset``, the fields not given; sources and choices in docs/paper-notes.md):
``"passenger_car"``, Set A of the reference note (an air-spring passenger car: 1460 kg,
I_xx 460, I_yy 2460 kg m^2, a 1.011 m, b 1.803 m, track 1.51 m, wheels 40 / 35.5 kg,
springs 19960 / 17500 N/m, dampers 1290 / 1690 N s/m, tyres 175500 N/m), with the CG
height, rattle space, air springs, valve gains and anti-roll bars chosen here (it gives
none); and ``"paper_car"``, four of the paper's Table 1 corners (m = 4 x 550 kg, a = b
= 1.4 m, track 1.5 m, ``I_yy = m a b``, ``I_xx = m (t/2)^2``, no anti-roll bar: each
corner moves as the paper's quarter car, but for the warp the rigid body cannot make).
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal, NamedTuple

from pydantic import Field

from .._compiling import inlined
from .._signals import signal_eval
from ..actuators import compiled as act
from . import compiled, rigid_body
from .body_vehicle import CornerPlace, RigidBodyVehicle
from .presets import FULL_CAR_PRESETS


class FullCarModel(NamedTuple):
    """The compiled full car (the fields of :class:`.rigid_body.BodyModel`)."""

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


class FullCar(RigidBodyVehicle):
    """A body in heave, pitch and roll on four corners (module docstring)."""

    model: Literal["full_car"] = Field(
        "full_car", description="the vehicle: a body in heave, pitch and roll on four corners"
    )
    roll_inertia: float = Field(gt=0.0, le=1.0e6, description="I_xx (kg m^2)")
    track_front: float = Field(gt=0.0, le=10.0, description="front track t_f (m)")
    track_rear: float = Field(gt=0.0, le=10.0, description="rear track t_r (m)")
    roll_centre_height: float = Field(
        0.0, ge=0.0, le=5.0, description="roll axis height (m); h_r = cg_height minus it"
    )

    corners: ClassVar[tuple[str, ...]] = ("FL", "FR", "RL", "RR")
    has_roll: ClassVar[bool] = True
    model_class: ClassVar[Any] = FullCarModel
    presets: ClassVar[dict[str, dict[str, Any]]] = FULL_CAR_PRESETS

    def corner_places(self) -> tuple[CornerPlace, ...]:
        a, b = self.cg_to_front, self.cg_to_rear
        tf, tr = 0.5 * self.track_front, 0.5 * self.track_rear
        return (
            CornerPlace("FL", self.front, a, tf, 0.5),
            CornerPlace("FR", self.front, a, -tf, 0.5),
            CornerPlace("RL", self.rear, -b, tr, 0.5),
            CornerPlace("RR", self.rear, -b, -tr, 0.5),
        )

    def roll_inertia_value(self) -> float:
        return float(self.roll_inertia)

    def roll_arm(self) -> float:
        return float(self.cg_height - self.roll_centre_height)

    def anti_roll_bars(self) -> list[tuple[float, float, int, int]]:
        bars = []
        if self.front.anti_roll_stiffness > 0.0:
            bars.append((self.front.anti_roll_stiffness, self.track_front, 0, 1))
        if self.rear.anti_roll_stiffness > 0.0:
            bars.append((self.rear.anti_roll_stiffness, self.track_rear, 2, 3))
        return bars


@inlined
def _exogenous(model: FullCarModel, t: float, w: Any) -> Any:
    dm = signal_eval(model.mass_variation, t)[0]
    d = signal_eval(model.body_disturbance, t)[0]
    pd = signal_eval(model.pressure_disturbance, t)[0]
    a_x = signal_eval(model.accel_x, t)[0]
    a_y = signal_eval(model.accel_y, t)[0]
    roads = (w[0, 0], w[0, 1], w[1, 0], w[1, 1], w[2, 0], w[2, 1], w[3, 0], w[3, 1])
    acts = (
        act.actuator_exogenous(model.actuators[0], t),
        act.actuator_exogenous(model.actuators[1], t),
        act.actuator_exogenous(model.actuators[2], t),
        act.actuator_exogenous(model.actuators[3], t),
    )
    return model.body.mass + dm, dm, d, pd, a_x, a_y, roads, acts


compiled.exogenous.implement(FullCarModel, _exogenous)
_BODY = rigid_body.body_functions(3, 4)
compiled.rhs.implement(FullCarModel, _BODY.rhs)
compiled.check.implement(FullCarModel, _BODY.check)
compiled.measure.implement(FullCarModel, _BODY.measure)
compiled.metric_inputs.implement(FullCarModel, _BODY.metric_inputs)
compiled.record.implement(FullCarModel, _BODY.record)
