"""Where a frequency response's road input enters a car: the whole road, one track or
one wheel (``frequency-response --input``).

* ``road`` (the default): every wheel on the road, a wheel ``d`` m behind the front
  ones ``d / speed`` s later; on a car with a left and a right track both tracks are the
  same (a symmetric input: the body does not roll);
* ``track:left`` / ``track:right`` (a car with two tracks, the full car): the wheels of
  that side on the road, the rear one delayed as above, the other side's wheels on a
  flat road;
* ``wheel:NAME`` (``NAME`` one of the vehicle's wheels, e.g. ``FL``): that wheel alone
  on a shaker, every other on a flat road (a four-poster rig driving one post).

:func:`road_input` resolves a spec on a scenario's vehicle: the wheels driven and each
one's delay. The linearised response is the sum over the driven wheels of ``e^(-j w
delay) (H_z_r + j w H_z_r_dot)`` (:func:`..adapters.python_control.road_frequency_response`);
the simulated one runs the car on :class:`RigSineRoad`, the sine under the driven wheels
(delayed) and a flat road under the others. The quarter car has one wheel: its only
input is ``road``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Literal

from .._signals import Signal, sine_signal, zero_signal
from ..roads.tracks import RoadSpec, WheelLayout, wheel_layout

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["DEFAULT_SPEED", "INPUT_FORMS", "RigSineRoad", "RoadInput", "road_input"]

#: The speed (m/s) that delays the rear wheels when neither ``--speed`` nor the
#: scenario's road gives one.
DEFAULT_SPEED = 20.0
#: The forms of an input spec (``--input``).
INPUT_FORMS = ("road", "track:left", "track:right", "wheel:NAME")


@dataclasses.dataclass(frozen=True)
class RoadInput:
    """A resolved road input: ``spec`` as given, the vehicle's ``wheels`` (names, in its
    order), which are ``driven`` and each one's ``delay`` (s, behind the first driven
    wheel; 0 for the others); ``speed`` (m/s) that gave the delays (None: none
    needed); ``note``: how the speed was chosen, if it was not given."""

    spec: str
    wheels: tuple[str, ...]
    driven: tuple[bool, ...]
    delays: tuple[float, ...]
    speed: float | None
    note: str = ""

    @property
    def label(self) -> str:
        """The spec as a file-name-safe label (``track_left``, ``wheel_FL``)."""
        return self.spec.replace(":", "_")

    @property
    def wheel_delays(self) -> dict[str, float]:
        """Driven wheel -> delay (s)."""
        return {w: d for w, on, d in zip(self.wheels, self.driven, self.delays, strict=True) if on}


def road_input(scenario: Scenario, spec: str = "road", speed: float | None = None) -> RoadInput:
    """Resolve ``spec`` (module docstring) on ``scenario``'s vehicle. ``speed`` (m/s)
    delays the rear wheels (default: the scenario's ``road.speed``, else
    :data:`DEFAULT_SPEED`); a ``ValueError`` names ``--input`` for a spec the vehicle
    has no wheels for."""
    wheels = scenario.vehicle.wheels(scenario)
    layout = wheel_layout(wheels)
    names = tuple(w.name for w in wheels)
    if len(wheels) == 1 or layout.one_place_on_centre:
        if spec != "road":
            raise ValueError(
                f"--input {spec}: the {scenario.vehicle.model} has one wheel on one track; "
                "its only input is 'road'"
            )
        return RoadInput(spec, names, (True,) * len(names), (0.0,) * len(names), None)
    if spec == "road":
        driven = tuple(True for _ in names)
    elif spec in ("track:left", "track:right"):
        side = spec.split(":")[1]
        if not layout.sided:
            raise ValueError(
                f"--input {spec}: the {scenario.vehicle.model}'s wheels are all on one track "
                f"(y = 0); valid: road, {', '.join(f'wheel:{n}' for n in names)}"
            )
        driven = tuple(w.track == side for w in layout.wheels)
    elif spec.startswith("wheel:") and spec[len("wheel:") :] in names:
        driven = tuple(n == spec[len("wheel:") :] for n in names)
    else:
        tracks = ", track:left, track:right" if layout.sided else ""
        raise ValueError(
            f"--input {spec}: not an input of the {scenario.vehicle.model}; valid: road"
            f"{tracks}, {', '.join(f'wheel:{n}' for n in names)}"
        )
    behind = [w.behind for w, on in zip(layout.wheels, driven, strict=True) if on]
    first = min(behind)
    note = ""
    if max(behind) == first:
        return RoadInput(spec, names, driven, (0.0,) * len(names), None)
    if speed is None:
        speed = getattr(scenario.road, "speed", None)
        if speed is None:
            speed = DEFAULT_SPEED
            note = (
                f"the rear wheels meet the road {DEFAULT_SPEED:g} m/s later by their distance "
                "(no --speed and no road speed in the scenario)"
            )
    if not (math.isfinite(speed) and 0.0 < speed <= 100.0):
        raise ValueError(f"--speed {speed}: must be a vehicle speed in (0, 100] m/s")
    delays = tuple(
        (w.behind - first) / speed if on else 0.0
        for w, on in zip(layout.wheels, driven, strict=True)
    )
    return RoadInput(spec, names, driven, delays, float(speed), note)


class RigSineRoad(RoadSpec):
    """``amplitude sin(2 pi frequency (t - delay))`` (m) under each driven wheel from
    ``t = delay`` on (flat before), a flat road under the others: a :class:`RoadInput`
    as a road signal per wheel. Built by the frequency response (not a scenario road:
    it has no TOML form)."""

    type: Literal["rig_sine"] = "rig_sine"
    amplitude: float
    frequency: float
    driven: tuple[bool, ...]
    delays: tuple[float, ...]

    def build(self, duration: float, dt: float) -> Signal:
        """The one-track signal (the quarter car): the sine."""
        return sine_signal(self.amplitude, 2.0 * math.pi * self.frequency, 0.0, 0.0, 0.0)

    def check_layout(self, layout: WheelLayout) -> None:
        if len(layout.wheels) != len(self.driven):
            raise ValueError(
                f"rig road for {len(self.driven)} wheels under {len(layout.wheels)} wheels"
            )

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        self.check_layout(layout)
        w = 2.0 * math.pi * self.frequency
        return tuple(
            sine_signal(self.amplitude, w, -w * d, 0.0, d) if on else zero_signal()
            for on, d in zip(self.driven, self.delays, strict=True)
        )
