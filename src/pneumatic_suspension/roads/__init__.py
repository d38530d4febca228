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

A vehicle has a road signal under each wheel (:func:`wheel_signals`). The spec base
class and the tabulation helpers the roads share with
:mod:`pneumatic_suspension.disturbances` live in :mod:`pneumatic_suspension.series`;
the roads, one file per kind: :mod:`.closed_form`, :mod:`.iso8608`, :mod:`.profile`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any

from pydantic import Field

from .._signals import Signal
from .closed_form import BumpRoad, SineRoad, StepRoad, ZeroRoad
from .iso8608 import ISO8608_GD0, PROFILE_CACHE, ISO8608Road, ProfileCache
from .profile import ProfileRoad

__all__ = [
    "ISO8608_GD0",
    "PROFILE_CACHE",
    "BumpRoad",
    "ISO8608Road",
    "ProfileCache",
    "ProfileRoad",
    "Road",
    "SineRoad",
    "StepRoad",
    "ZeroRoad",
    "wheel_signals",
]

Road = Annotated[
    ZeroRoad | SineRoad | BumpRoad | StepRoad | ISO8608Road | ProfileRoad,
    Field(discriminator="type"),
]
"""Any road specification, discriminated by its ``type`` field."""


def wheel_signals(
    road: Any, wheels: Sequence[Any], duration: float, dt: float
) -> tuple[Signal, ...]:
    """The road signal under each of ``wheels`` (``vehicles.Wheel``: where it meets the
    road) for a run of ``duration`` s at the step ``dt``: the road's one track under
    wheels at one place (the quarter car's one wheel)."""
    places = {(float(w.x), float(w.y)) for w in wheels}
    if len(places) == 1 or road.type == "zero":  # the same under every wheel
        signal = road.build(duration, dt)
        return tuple(signal for _ in wheels)
    raise ValueError(
        f"road.type = {road.type!r} gives one track; a vehicle with wheels at "
        f"{len(places)} places needs a road under each"
    )
