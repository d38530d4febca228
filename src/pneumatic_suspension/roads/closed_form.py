"""The closed-form roads: flat, harmonic, a 1 - cos bump and a step, evaluated
analytically by the compiled evaluator at any time.

They are functions of time under the front wheels; a wheel ``d`` m behind them sees
the same function ``d / speed`` s later (flat before), so a vehicle with wheels behind
others needs the road's ``speed`` (m/s). A bump or a step may lie on one side of the
road (``track``): the wheels of that side meet it, the others run flat; a vehicle
whose wheels are all on the centre line (the quarter car, the half car) has one track
and meets every bump and step. The road is the same on both sides otherwise.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator

from .._signals import Signal, bump_signal, sine_signal, step_signal, zero_signal
from ..series import check_run
from .tracks import RoadSpec, WheelLayout

_TWO_PI = 2.0 * math.pi

Side = Literal["both", "left", "right"]

_SPEED_DESCRIPTION = (
    "vehicle speed (m/s); only delays the wheels behind the front ones (by their "
    "distance behind / speed): required for a vehicle with wheels behind others"
)
_TRACK_DESCRIPTION = (
    "the side of the road it lies on: 'both' (across the road), 'left' or 'right' (only "
    "the wheels of that side meet it; a pothole on one side is a negative height); a "
    "vehicle with every wheel at y = 0 meets it whatever the side"
)


def _on_track(side: Side, layout: WheelLayout) -> tuple[bool, ...]:
    """Which wheels of ``layout`` meet a road feature on ``side``."""
    if side == "both" or not layout.sided:
        return tuple(True for _ in layout.wheels)
    layout.side_tracks(f"road.track = {side!r}")
    return tuple(w.track == side for w in layout.wheels)


class ZeroRoad(RoadSpec):
    """A flat road, ``z_r = 0`` m and ``z_r_dot = 0`` m/s at every time.

    The road of an equilibrium: a scenario with it and no disturbances stays at rest
    from the rest state (``adapters.python_control.equilibrium``), and the road inputs of
    the python-control systems start from it.
    """

    type: Literal["zero"] = "zero"

    def build(self, duration: float, dt: float) -> Signal:
        """The zero signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return zero_signal()

    def check_layout(self, layout: WheelLayout) -> None:
        """Any vehicle runs on a flat road."""

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        """The zero signal under every wheel."""
        signal = self.build(duration, dt)
        return tuple(signal for _ in layout.wheels)


class SineRoad(RoadSpec):
    """Harmonic road ``z_r(t) = amplitude * sin(2*pi*frequency*t + phase)`` (m).

    The defaults are the paper's road ``z_r = 0.02 sin(4 pi t)``. Velocity
    ``z_r_dot = 2*pi*frequency*amplitude*cos(2*pi*frequency*t + phase)`` (m/s).
    Under the front wheels; a wheel ``d`` m behind sees ``z_r(t - d/speed)`` from
    ``t = d/speed`` on and 0 before (``speed`` required for such a vehicle).
    """

    type: Literal["sine"] = "sine"
    amplitude: float = Field(default=0.02, gt=0.0, le=1.0, description="height amplitude (m)")
    frequency: float = Field(default=2.0, gt=0.0, le=100.0, description="temporal frequency (Hz)")
    phase: float = Field(
        default=0.0, ge=-_TWO_PI, le=_TWO_PI, description="phase at t = 0 (rad), in [-2 pi, 2 pi]"
    )
    speed: float | None = Field(default=None, gt=0.0, le=60.0, description=_SPEED_DESCRIPTION)

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form sine signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return sine_signal(self.amplitude, _TWO_PI * self.frequency, self.phase, 0.0, 0.0)

    def check_layout(self, layout: WheelLayout) -> None:
        """A vehicle with wheels behind others needs ``speed``."""
        layout.delays(self.speed, "speed", self.type)

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        """The sine under each wheel, started ``behind/speed`` s late behind the front."""
        front = self.build(duration, dt)
        w = _TWO_PI * self.frequency
        return tuple(
            front if d == 0.0 else sine_signal(self.amplitude, w, self.phase - w * d, 0.0, d)
            for d in layout.delays(self.speed, "speed", self.type)
        )


class BumpRoad(RoadSpec):
    """One ``1 - cos`` bump (or pothole) of ``length`` m driven over at ``speed`` m/s.

    With ``D = length/speed`` (s) and ``tau = t - start_time``:
    ``z_r = height/2 * (1 - cos(2*pi*tau/D))`` for ``0 < tau < D`` and 0 otherwise (m);
    the velocity is its exact derivative ``height*pi/D * sin(2*pi*tau/D)`` (m/s).
    A negative ``height`` is a pothole. Under the front wheels; a wheel ``d`` m behind
    meets it ``d/speed`` s later; on one side (``track = "left"`` or ``"right"``) only
    the wheels of that side meet it.
    """

    omitted_at_default = ("track",)

    type: Literal["bump"] = "bump"
    height: float = Field(
        default=0.05,
        ge=-0.5,
        le=0.5,
        description="peak height (m), nonzero; < 0 for a pothole (on one side: see track)",
    )
    length: float = Field(
        default=5.0, gt=0.0, le=100.0, description="bump length along the road (m)"
    )
    speed: float = Field(
        default=10.0,
        gt=0.0,
        le=60.0,
        description="vehicle speed (m/s); also delays the wheels behind the front ones",
    )
    start_time: float = Field(
        default=0.5, ge=0.0, le=1.0e5, description="time the front wheels reach the bump (s)"
    )
    track: Side = Field(default="both", description=_TRACK_DESCRIPTION)

    @field_validator("height")
    @classmethod
    def _nonzero_height(cls, v: float) -> float:
        if v == 0.0:
            raise ValueError("height must be nonzero (m): > 0 for a bump, < 0 for a pothole")
        return v

    @property
    def bump_duration(self) -> float:
        """Time the wheel spends on the bump, ``length/speed`` (s)."""
        return self.length / self.speed

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form bump signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return bump_signal(self.height, self.bump_duration, self.start_time)

    def check_layout(self, layout: WheelLayout) -> None:
        """A one-sided bump needs every wheel on a side (or all on the centre line)."""
        _on_track(self.track, layout)

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        """The bump under the wheels of its side, ``behind/speed`` s late; flat elsewhere."""
        front = self.build(duration, dt)
        on_track = _on_track(self.track, layout)
        delays = layout.delays(self.speed, "speed", self.type)
        length = self.bump_duration
        return tuple(
            (front if d == 0.0 else bump_signal(self.height, length, self.start_time + d))
            if on
            else zero_signal()
            for on, d in zip(on_track, delays, strict=True)
        )


class StepRoad(RoadSpec):
    """A step of ``height`` m at ``start_time`` s, optionally smoothed.

    With ``tau = t - start_time``: 0 before the step; for ``rise_time > 0`` a half-cosine
    rise ``height/2 * (1 - cos(pi*tau/rise_time))`` over ``0 <= tau < rise_time`` with its
    exact derivative; ``height`` afterwards. ``rise_time = 0`` is an ideal step whose
    (Dirac) derivative is taken as 0: the road velocity is 0 everywhere, so the tire
    damping term sees no impulse. Under the front wheels; a wheel ``d`` m behind steps
    ``d/speed`` s later (``speed`` required for such a vehicle); on one side (``track``)
    only the wheels of that side step.
    """

    omitted_at_default = ("track",)

    type: Literal["step"] = "step"
    height: float = Field(
        default=0.05, ge=-0.5, le=0.5, description="step height (m), < 0 steps down"
    )
    start_time: float = Field(
        default=0.5, ge=0.0, le=1.0e5, description="start of the step under the front wheels (s)"
    )
    rise_time: float = Field(
        default=0.0, ge=0.0, le=100.0, description="half-cosine rise time (s); 0 = ideal step"
    )
    speed: float | None = Field(default=None, gt=0.0, le=60.0, description=_SPEED_DESCRIPTION)
    track: Side = Field(default="both", description=_TRACK_DESCRIPTION)

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form step signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return step_signal(self.height, self.start_time, self.rise_time)

    def check_layout(self, layout: WheelLayout) -> None:
        """Wheels behind others need ``speed``; a one-sided step, wheels on a side."""
        _on_track(self.track, layout)
        layout.delays(self.speed, "speed", self.type)

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        """The step under the wheels of its side, ``behind/speed`` s late; flat elsewhere."""
        front = self.build(duration, dt)
        on_track = _on_track(self.track, layout)
        delays = layout.delays(self.speed, "speed", self.type)
        return tuple(
            (front if d == 0.0 else step_signal(self.height, self.start_time + d, self.rise_time))
            if on
            else zero_signal()
            for on, d in zip(on_track, delays, strict=True)
        )
