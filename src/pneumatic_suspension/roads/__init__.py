"""Road profiles as validated, serialisable specifications.

Every road is a frozen pydantic model with a literal ``type`` discriminator and a method
``build(duration, dt) -> Signal`` that returns the compiled road signal for a run of
``duration`` seconds integrated with the fixed step ``dt`` seconds. The signal gives the
road height ``z_r`` (m, positive up) and its exact time derivative ``z_r_dot`` (m/s): the
velocity is always the derivative of the height that is returned, never an independent
approximation.

Closed-form roads (:class:`ZeroRoad`, :class:`SineRoad`, :class:`BumpRoad`,
:class:`StepRoad`) are evaluated analytically by the compiled evaluator at any time.
The ISO 8608 road (:class:`ISO8608Road`) is a spatial profile the compiled evaluator
interpolates at ``x = speed*t`` (memory: the road's length, not the run's). A measured profile
(:class:`ProfileRoad`) is sampled on the grid ``t_i = i*dt/2``
(:func:`~pneumatic_suspension.series.time_grid`), i.e. exactly at the RK4 stage times
``t_k``, ``t_k + dt/2``, ``t_k + dt``, so the simulator sees the tabulated values
themselves, not interpolants, up to one point past the end of its data or of the run;
after the end of the table the last height is held with zero velocity.

:data:`Road` is the discriminated union to embed in a bigger scenario model::

    class Scenario(BaseModel):
        road: Road = SineRoad()

A vehicle has a road signal under each wheel (:func:`wheel_signals`): the front wheels
meet the road's start at ``t = 0``, a wheel ``d`` m behind them ``d / speed`` s later;
wheels at ``y > 0`` run on the left track, ``y < 0`` on the right one, ``y = 0`` on the
centre track (the one track of a vehicle with every wheel at ``y = 0``: the quarter car's
road is the road's one-track signal, :meth:`build`). An ISO 8608 road has two partially
coherent tracks, a bump or a step may lie on one side, a measured profile may have a
column per track (:mod:`.tracks`: the conventions, the coherence models and the base
class :class:`.tracks.RoadSpec`). The spec base class and the tabulation helpers the
roads share with :mod:`pneumatic_suspension.disturbances` live in
:mod:`pneumatic_suspension.series`; the roads, one file per kind: :mod:`.closed_form`,
:mod:`.iso8608`, :mod:`.profile`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any

from pydantic import Field

from .._signals import Signal
from .closed_form import BumpRoad, SineRoad, StepRoad, ZeroRoad
from .iso8608 import ISO8608_GD0, PROFILE_CACHE, ISO8608Road, ProfileCache
from .profile import ProfileRoad
from .tracks import BOGSJO_RHO, RoadSpec, WheelLayout, WheelTrack, coherence, wheel_layout

__all__ = [
    "BOGSJO_RHO",
    "ISO8608_GD0",
    "PROFILE_CACHE",
    "BumpRoad",
    "ISO8608Road",
    "ProfileCache",
    "ProfileRoad",
    "Road",
    "RoadSpec",
    "SineRoad",
    "StepRoad",
    "WheelLayout",
    "WheelTrack",
    "ZeroRoad",
    "check_wheels",
    "coherence",
    "wheel_layout",
    "wheel_signals",
]

Road = Annotated[
    ZeroRoad | SineRoad | BumpRoad | StepRoad | ISO8608Road | ProfileRoad,
    Field(discriminator="type"),
]
"""Any road specification, discriminated by its ``type`` field."""


def wheel_signals(
    road: RoadSpec, wheels: Sequence[Any], duration: float, dt: float
) -> tuple[Signal, ...]:
    """The road signal under each of ``wheels`` (``vehicles.Wheel``: where it meets the
    road, ``x`` m ahead of the centre of gravity, ``y`` m to its left) for a run of
    ``duration`` s at the step ``dt`` s, in the order of ``wheels``.

    Wheels all at one place on the centre line (the quarter car's one wheel) share the
    road's one-track signal ``road.build(duration, dt)``; otherwise each wheel has its
    track, delayed by its distance behind the front wheels (module docstring). A road
    that cannot run under the wheels raises :class:`ValueError` naming its field (a
    closed-form road under wheels behind others without ``speed``, say)."""
    layout = wheel_layout(wheels)
    if layout.one_place_on_centre:
        signal = road.build(duration, dt)
        return tuple(signal for _ in wheels)
    return road.wheel_signals(layout, duration, dt)


def check_wheels(road: RoadSpec, wheels: Sequence[Any]) -> None:
    """Raise the :class:`ValueError` :func:`wheel_signals` would for ``road`` under
    ``wheels``, without building a signal (for a scenario's validation)."""
    layout = wheel_layout(wheels)
    if not layout.one_place_on_centre:
        road.check_layout(layout)
