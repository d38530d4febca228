"""Lumped disturbances as validated, serialisable specifications.

The same models describe the body-acceleration disturbance ``d(t)`` (m/s^2), the
pressure-rate disturbance ``p(t)`` (Pa/s) and the sprung-mass variation (kg): the models
are unit-agnostic and every value carries the unit of the quantity the caller uses it for
(times are always in s, frequencies in Hz, phases in rad).

Every model has a literal ``type`` discriminator and ``build(duration, dt) -> Signal``,
the compiled signal (value and exact time derivative) for a run of ``duration`` s with
simulator step ``dt`` s. :data:`Disturbance` is the discriminated union to embed in a
scenario model. Tabulated series share the CSV reader, the validation and the cubic-spline
tabulation with :class:`pneumatic_suspension.roads.ProfileRoad`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field, model_validator

from pneumatic_suspension._signals import Signal, constant_signal, sine_signal, zero_signal
from pneumatic_suspension.series import SignalSpec, check_run, load_series, spline_signal

__all__ = [
    "ConstantDisturbance",
    "Disturbance",
    "NoDisturbance",
    "SeriesDisturbance",
    "SineDisturbance",
]

FloatArray = npt.NDArray[np.float64]


class NoDisturbance(SignalSpec):
    """No disturbance: value 0 and derivative 0 at every time."""

    type: Literal["zero"] = "zero"

    def build(self, duration: float, dt: float) -> Signal:
        """The zero signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return zero_signal()

    def lowest(self, duration: float, dt: float) -> float:
        """The lowest value the signal takes over a run of ``duration`` s: 0."""
        return 0.0


class ConstantDisturbance(SignalSpec):
    """A constant ``value`` (unit of the disturbed quantity), derivative 0."""

    type: Literal["constant"] = "constant"
    value: float = Field(
        description="constant value, in the unit of the disturbed quantity (any finite)"
    )

    def build(self, duration: float, dt: float) -> Signal:
        """The constant signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return constant_signal(self.value)

    def lowest(self, duration: float, dt: float) -> float:
        """The lowest value the signal takes over a run of ``duration`` s: ``value``."""
        return self.value


class SineDisturbance(SignalSpec):
    """``offset + amplitude*sin(2*pi*frequency*t + phase)``, from ``t = 0``.

    ``amplitude`` and ``offset`` carry the unit of the disturbed quantity; the derivative
    ``2*pi*frequency*amplitude*cos(...)`` has that unit per second.
    """

    type: Literal["sine"] = "sine"
    amplitude: float = Field(
        description="amplitude, in the unit of the disturbed quantity (any finite)"
    )
    frequency: float = Field(gt=0.0, le=1.0e4, description="frequency (Hz)")
    phase: float = Field(
        default=0.0, ge=-2.0 * math.pi, le=2.0 * math.pi, description="phase at t = 0 (rad)"
    )
    offset: float = Field(
        default=0.0,
        description="constant offset, in the unit of the disturbed quantity (any finite)",
    )

    def build(self, duration: float, dt: float) -> Signal:
        """The closed-form sine signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return sine_signal(
            self.amplitude, 2.0 * math.pi * self.frequency, self.phase, self.offset, 0.0
        )

    def lowest(self, duration: float, dt: float) -> float:
        """The lowest value over ``[0, duration]`` (s): at an end or at a trough inside."""
        w = 2.0 * math.pi * self.frequency
        a, b = self.phase, w * duration + self.phase  # the sine's argument over the run
        trough = -0.5 * math.pi if self.amplitude >= 0.0 else 0.5 * math.pi
        k = math.ceil((a - trough) / (2.0 * math.pi))
        values = [math.sin(a), math.sin(b)]
        if trough + 2.0 * math.pi * k <= b:
            values.append(math.sin(trough))
        return self.offset + min(self.amplitude * v for v in values)


class SeriesDisturbance(SignalSpec):
    """A sampled disturbance ``value(t)``, in memory (``t``, ``values``) or from a CSV.

    Sources (exactly one): ``t`` (s) with ``values`` (unit of the disturbed quantity), or
    ``path``, a CSV file with a header row and the columns ``time_column`` (s) and
    ``value_column`` (comma-separated; blank lines and ``#`` lines are skipped). The data
    are validated at construction (>= 4 rows, all finite, ``t`` strictly increasing;
    errors are :class:`ValueError` naming the file or field, column and row/value).

    Tabulation on ``t_i = i*dt/2`` as for the profile road: a not-a-knot cubic spline
    gives the values, its derivative the time derivatives; outside ``[t[0], t[-1]]`` the
    end value is held with derivative 0.
    """

    type: Literal["series"] = "series"
    t: tuple[float, ...] | None = Field(
        default=None, description="sample times (s), strictly increasing"
    )
    values: tuple[float, ...] | None = Field(
        default=None, description="samples, in the unit of the disturbed quantity, one per time"
    )
    path: Path | None = Field(default=None, description="CSV file with a header row")
    time_column: str = Field(default="t", min_length=1, description="CSV column of times (s)")
    value_column: str = Field(default="value", min_length=1, description="CSV column of values")

    @model_validator(mode="after")
    def _validate_source(self) -> SeriesDisturbance:
        self.load()
        return self

    @classmethod
    def from_arrays(cls, t: npt.ArrayLike, values: npt.ArrayLike) -> SeriesDisturbance:
        """A series from 1-D arrays ``t`` (s) and ``values`` of the same length (>= 4)."""
        ta = np.asarray(t, dtype=np.float64)
        va = np.asarray(values, dtype=np.float64)
        if ta.ndim != 1 or va.ndim != 1:
            raise ValueError("SeriesDisturbance.from_arrays: t and values must be 1-D")
        return cls(t=tuple(float(x) for x in ta), values=tuple(float(x) for x in va))

    def load(self) -> tuple[FloatArray, FloatArray]:
        """The validated samples ``(t, values)``, each of shape ``(rows,)``."""
        return load_series(
            owner="SeriesDisturbance",
            path=self.path,
            axis_column=self.time_column,
            value_column=self.value_column,
            axis_values=self.t,
            values=self.values,
            names=("t", "values"),
        )

    def build(self, duration: float, dt: float) -> Signal:
        """Spline-tabulated signal on ``t_i = i*dt/2`` (see the class docstring)."""
        t, v = self.load()
        return spline_signal(t, v, duration, dt, 1.0)

    def lowest(self, duration: float, dt: float) -> float:
        """The lowest tabulated value over a run of ``duration`` s (spline overshoot included)."""
        return float(np.min(self.build(duration, dt).table[:, 0]))


Disturbance = Annotated[
    NoDisturbance | ConstantDisturbance | SineDisturbance | SeriesDisturbance,
    Field(discriminator="type"),
]
"""Any disturbance specification, discriminated by its ``type`` field."""
