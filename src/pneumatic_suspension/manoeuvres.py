"""Manoeuvres: the longitudinal and lateral accelerations the car makes, acting on the
body through its centre of gravity (the scenario's ``[[manoeuvres]]``).

Each manoeuvre gives ``a_x(t)`` (m/s^2, forward positive: braking is negative) and
``a_y(t)`` (m/s^2, to the left positive: a left turn is positive); those of a scenario
add up. The body feels them as the inertial moments ``-m h_p a_x`` (pitch, nose-down
positive, so braking dives the nose) and ``m h_r a_y`` (roll, left side up positive, so a
left turn lifts the left side), ``h_p`` and ``h_r`` the centre of gravity's height over
the pitch and roll axes (``vehicles/rigid_body.py``); each corner's load moves through
its springs. The road's speed stays what the road says (a manoeuvre loads the body; it
does not change the excitation). Combinable with any road.

Kinds: ``braking`` and ``accelerating`` (an onset, a hold and a release, each a
half-cosine ramp), ``step_steer`` (a lateral acceleration from a time on),
``steady_cornering`` (from the start), ``double_lane_change`` (ISO 3888-1's path as a
lateral acceleration history: two half-cosine lane changes of ``offset`` m at
``speed``, ``a_y = v^2 y''(s)``), ``table`` (a CSV or in-memory history of ``t``,
``a_x``, ``a_y``).

They are tabulated on the run's grid over the span they act (a table that ends with its
data: memory bounded by the manoeuvre, not the run) and held after it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ._signals import Signal, table_signal, zero_signal
from .series import check_run, load_series, time_grid

FloatArray = npt.NDArray[np.float64]
G = 9.81  # m/s^2, for the descriptions in g


class _Manoeuvre(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    def accelerations(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(a_x, a_y)`` (m/s^2) at the times ``t`` (s)."""
        raise NotImplementedError

    def end_time(self) -> float:
        """When it stops changing (s; inf: it holds a value to the end)."""
        raise NotImplementedError


def _ramp(t: FloatArray, start: float, length: float) -> FloatArray:
    """0 before ``start``, a half-cosine rise to 1 over ``length`` s (a step if 0)."""
    if length <= 0.0:
        return (t >= start).astype(np.float64)
    u = np.clip((t - start) / length, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(math.pi * u))


class _Pulse(_Manoeuvre):
    start_time: float = Field(1.0, ge=0.0, le=36000.0, description="when it begins (s)")
    onset: float = Field(0.3, ge=0.0, le=60.0, description="half-cosine rise time (s)")
    hold: float = Field(2.0, ge=0.0, le=36000.0, description="time at full level (s)")
    release: float = Field(0.3, ge=0.0, le=60.0, description="half-cosine fall time (s)")

    def envelope(self, t: FloatArray) -> FloatArray:
        up = _ramp(t, self.start_time, self.onset)
        down = _ramp(t, self.start_time + self.onset + self.hold, self.release)
        return up - down

    def end_time(self) -> float:
        return self.start_time + self.onset + self.hold + self.release


class Braking(_Pulse):
    """A stop: ``a_x = -deceleration`` over an onset, a hold and a release."""

    type: Literal["braking"] = "braking"
    deceleration: float = Field(
        0.5 * G, gt=0.0, le=15.0, description="deceleration at full level (m/s^2; 0.5 g)"
    )

    def accelerations(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        return -self.deceleration * self.envelope(t), np.zeros_like(t)


class Accelerating(_Pulse):
    """Pulling away: ``a_x = +acceleration`` over an onset, a hold and a release."""

    type: Literal["accelerating"] = "accelerating"
    acceleration: float = Field(
        0.3 * G, gt=0.0, le=15.0, description="acceleration at full level (m/s^2; 0.3 g)"
    )

    def accelerations(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self.acceleration * self.envelope(t), np.zeros_like(t)


class StepSteer(_Manoeuvre):
    """A step steer: the lateral acceleration rises to ``lateral_acceleration`` from
    ``start_time`` over ``onset`` s and holds (positive: a left turn)."""

    type: Literal["step_steer"] = "step_steer"
    lateral_acceleration: float = Field(
        0.4 * G, ge=-15.0, le=15.0, description="steady lateral acceleration (m/s^2; + left)"
    )
    start_time: float = Field(1.0, ge=0.0, le=36000.0, description="when it begins (s)")
    onset: float = Field(0.2, ge=0.0, le=60.0, description="half-cosine rise time (s)")

    def accelerations(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        return np.zeros_like(t), self.lateral_acceleration * _ramp(t, self.start_time, self.onset)

    def end_time(self) -> float:
        return math.inf


class SteadyCornering(StepSteer):
    """Steady cornering from the start (a step steer at t = 0, by default ramped in
    over 1 s so the car does not start with a jolt)."""

    type: Literal["steady_cornering"] = "steady_cornering"  # type: ignore[assignment]
    start_time: float = Field(0.0, ge=0.0, le=36000.0, description="when it begins (s)")
    onset: float = Field(1.0, ge=0.0, le=60.0, description="half-cosine rise time (s)")


class DoubleLaneChange(_Manoeuvre):
    """ISO 3888-1's double lane change as a lateral acceleration history: at ``speed``
    the car's path ``y(s)`` moves ``offset`` m to the left over ``change_length`` m
    (a half-cosine), runs ``lane_length`` m, and comes back over ``return_length`` m;
    ``a_y(t) = v^2 y''(v (t - start_time))``. The default lengths are ISO 3888-1's
    sections (entry 15 m, lane change 30 m, side lane 25 m, lane change 25 m) and its
    3.5 m offset; at 80 km/h the peak is about 0.9 g."""

    type: Literal["double_lane_change"] = "double_lane_change"
    speed: float = Field(80.0 / 3.6, gt=0.0, le=70.0, description="the car's speed (m/s)")
    offset: float = Field(3.5, gt=0.0, le=10.0, description="lateral offset of the lane (m)")
    entry_length: float = Field(15.0, ge=0.0, le=1000.0, description="straight entry (m)")
    change_length: float = Field(30.0, gt=0.0, le=1000.0, description="first change (m)")
    lane_length: float = Field(25.0, ge=0.0, le=1000.0, description="in the side lane (m)")
    return_length: float = Field(25.0, gt=0.0, le=1000.0, description="change back (m)")
    start_time: float = Field(0.0, ge=0.0, le=36000.0, description="when the entry begins (s)")

    def _curvature(self, s: FloatArray) -> FloatArray:
        """``y''(s)`` (1/m): + for the change to the left, - for the way back."""
        out = np.zeros_like(s)
        s1 = self.entry_length
        for begin, length, sign in (
            (s1, self.change_length, 1.0),
            (s1 + self.change_length + self.lane_length, self.return_length, -1.0),
        ):
            inside = (s >= begin) & (s <= begin + length)
            u = (s[inside] - begin) / length
            out[inside] = sign * 0.5 * self.offset * (math.pi / length) ** 2 * np.cos(math.pi * u)
        return out

    def accelerations(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        s = self.speed * (t - self.start_time)
        return np.zeros_like(t), self.speed**2 * self._curvature(s)

    def end_time(self) -> float:
        length = self.entry_length + self.change_length + self.lane_length + self.return_length
        return self.start_time + length / self.speed


class TableManoeuvre(_Manoeuvre):
    """A recorded history: columns ``t`` (s), ``a_x`` and ``a_y`` (m/s^2) of a CSV file
    (``path``) or in-memory ``times`` / ``a_x`` / ``a_y``; linear in between, the last
    values held after."""

    type: Literal["table"] = "table"
    path: Path | None = Field(None, description="CSV file with columns t, a_x, a_y")
    times: tuple[float, ...] | None = Field(None, description="in-memory times (s)")
    a_x: tuple[float, ...] | None = Field(None, description="in-memory a_x (m/s^2)")
    a_y: tuple[float, ...] | None = Field(None, description="in-memory a_y (m/s^2)")

    @model_validator(mode="after")
    def _source(self) -> TableManoeuvre:
        self.load()
        return self

    def load(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        t, ax = load_series(owner="manoeuvre table", path=self.path, axis_column="t",
                            value_column="a_x", axis_values=self.times, values=self.a_x,
                            names=("times", "a_x"))  # fmt: skip
        t2, ay = load_series(owner="manoeuvre table", path=self.path, axis_column="t",
                             value_column="a_y", axis_values=self.times, values=self.a_y,
                             names=("times", "a_y"))  # fmt: skip
        return t, ax, ay

    def accelerations(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        tt, ax, ay = self.load()
        return np.interp(t, tt, ax), np.interp(t, tt, ay)

    def end_time(self) -> float:
        return float(self.load()[0][-1])


Manoeuvre = Annotated[
    Braking | Accelerating | StepSteer | SteadyCornering | DoubleLaneChange | TableManoeuvre,
    Field(discriminator="type"),
]
"""Any manoeuvre, discriminated by its ``type``."""


def build_accelerations(
    manoeuvres: Sequence[_Manoeuvre], duration: float, dt: float
) -> tuple[Signal, Signal]:
    """``(a_x, a_y)`` as compiled signals for a run of ``duration`` s at the step ``dt``:
    the sum of the manoeuvres, tabulated on the run's grid (``t_i = i dt/2``) over the
    span they act and held after (zero signals without a manoeuvre)."""
    check_run(duration, dt)
    if not manoeuvres:
        return zero_signal(), zero_signal()
    end = min(duration, max(m.end_time() for m in manoeuvres))
    t, h = time_grid(end, dt)
    ax = np.zeros_like(t)
    ay = np.zeros_like(t)
    for m in manoeuvres:
        mx, my = m.accelerations(t)
        ax += mx
        ay += my
    out = []
    for a in (ax, ay):
        rate = np.gradient(a, h) if a.size > 1 else np.zeros_like(a)
        out.append(table_signal(a, rate, 0.0, h) if np.any(a != 0.0) else zero_signal())
    return out[0], out[1]


def peak_accelerations(
    manoeuvres: Sequence[_Manoeuvre], duration: float, dt: float
) -> tuple[float, float]:
    """The largest |a_x| and |a_y| (m/s^2) of the manoeuvres over a run."""
    if not manoeuvres:
        return 0.0, 0.0
    end = min(duration, max(m.end_time() for m in manoeuvres))
    t, _ = time_grid(end, dt)
    ax = sum((m.accelerations(t)[0] for m in manoeuvres), np.zeros_like(t))
    ay = sum((m.accelerations(t)[1] for m in manoeuvres), np.zeros_like(t))
    return float(np.max(np.abs(ax))), float(np.max(np.abs(ay)))


__all__ = [
    "Accelerating",
    "Braking",
    "DoubleLaneChange",
    "Manoeuvre",
    "SteadyCornering",
    "StepSteer",
    "TableManoeuvre",
    "build_accelerations",
    "peak_accelerations",
]
