"""The closed-form roads: flat, harmonic, a 1 - cos bump and a step, evaluated
analytically by the compiled evaluator at any time."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator

from .._signals import Signal, bump_signal, sine_signal, step_signal, zero_signal
from ..series import SignalSpec, check_run

_TWO_PI = 2.0 * math.pi


class ZeroRoad(SignalSpec):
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


class SineRoad(SignalSpec):
    """Harmonic road ``z_r(t) = amplitude * sin(2*pi*frequency*t + phase)`` (m).

    The defaults are the paper's road ``z_r = 0.02 sin(4 pi t)``. Velocity
    ``z_r_dot = 2*pi*frequency*amplitude*cos(2*pi*frequency*t + phase)`` (m/s).
    """

    type: Literal["sine"] = "sine"
    amplitude: float = Field(default=0.02, gt=0.0, le=1.0, description="height amplitude (m)")
    frequency: float = Field(default=2.0, gt=0.0, le=100.0, description="temporal frequency (Hz)")
    phase: float = Field(
        default=0.0, ge=-_TWO_PI, le=_TWO_PI, description="phase at t = 0 (rad), in [-2 pi, 2 pi]"
    )

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form sine signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return sine_signal(self.amplitude, _TWO_PI * self.frequency, self.phase, 0.0, 0.0)


class BumpRoad(SignalSpec):
    """One ``1 - cos`` bump (or pothole) of ``length`` m driven over at ``speed`` m/s.

    With ``D = length/speed`` (s) and ``tau = t - start_time``:
    ``z_r = height/2 * (1 - cos(2*pi*tau/D))`` for ``0 < tau < D`` and 0 otherwise (m);
    the velocity is its exact derivative ``height*pi/D * sin(2*pi*tau/D)`` (m/s).
    A negative ``height`` is a pothole.
    """

    type: Literal["bump"] = "bump"
    height: float = Field(
        default=0.05, ge=-0.5, le=0.5, description="peak height (m), nonzero; < 0 for a pothole"
    )
    length: float = Field(
        default=5.0, gt=0.0, le=100.0, description="bump length along the road (m)"
    )
    speed: float = Field(default=10.0, gt=0.0, le=60.0, description="vehicle speed (m/s)")
    start_time: float = Field(
        default=0.5, ge=0.0, le=1.0e5, description="time the wheel reaches the bump (s)"
    )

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


class StepRoad(SignalSpec):
    """A step of ``height`` m at ``start_time`` s, optionally smoothed.

    With ``tau = t - start_time``: 0 before the step; for ``rise_time > 0`` a half-cosine
    rise ``height/2 * (1 - cos(pi*tau/rise_time))`` over ``0 <= tau < rise_time`` with its
    exact derivative; ``height`` afterwards. ``rise_time = 0`` is an ideal step whose
    (Dirac) derivative is taken as 0: the road velocity is 0 everywhere, so the tire
    damping term sees no impulse.
    """

    type: Literal["step"] = "step"
    height: float = Field(
        default=0.05, ge=-0.5, le=0.5, description="step height (m), < 0 steps down"
    )
    start_time: float = Field(default=0.5, ge=0.0, le=1.0e5, description="start of the step (s)")
    rise_time: float = Field(
        default=0.0, ge=0.0, le=100.0, description="half-cosine rise time (s); 0 = ideal step"
    )

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form step signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return step_signal(self.height, self.start_time, self.rise_time)


