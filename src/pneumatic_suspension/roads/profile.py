"""A measured road profile, from a CSV file or from in-memory data."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field, model_validator

from .._signals import Signal
from ..series import SignalSpec, load_series, spline_signal

FloatArray = npt.NDArray[np.float64]


class ProfileRoad(SignalSpec):
    """A measured road profile, from a CSV file or from in-memory data.

    Sources (exactly one): ``path``, a CSV file with a header row whose columns
    ``axis_column`` and ``height_column`` (m) are read (comma-separated; blank lines and
    lines starting with ``#`` are skipped; relative paths are resolved against the
    current directory); or ``axis_values``/``heights`` (use :meth:`from_arrays`), which
    keeps the data inside the model so it stays validated and serialisable.

    The axis is time (s) for ``axis="time"`` or distance along the road (m) for
    ``axis="distance"``; a distance profile needs ``speed`` (m/s) and is traversed as
    ``x(t) = speed*t`` (the axis is absolute: the wheel is at ``x = 0`` at ``t = 0``).
    Likewise a time axis is simulation time.

    Validation (at construction, reported as :class:`ValueError` naming the file, column
    and offending row/value): file exists and is readable, columns present, at least 4
    rows, all values finite, axis strictly increasing, ``speed`` given iff the axis is
    distance. The file is read again (and re-validated) by :meth:`build`.

    Tabulation: a not-a-knot :class:`scipy.interpolate.CubicSpline` through the samples is
    evaluated on ``t_i = i*dt/2``: heights from the spline, velocities from its derivative
    (times ``speed`` for a distance axis). Outside the measured range the end height is
    held with zero velocity (so the road is continuous but its velocity may jump at the
    ends; a profile that does not start at 0 m makes the road start at that height).
    """

    type: Literal["profile"] = "profile"
    path: Path | None = Field(default=None, description="CSV file with a header row (heights in m)")
    axis: Literal["time", "distance"] = Field(
        default="time", description="meaning of the axis column: time (s) or distance (m)"
    )
    speed: float | None = Field(
        default=None,
        gt=0.0,
        le=60.0,
        description="vehicle speed (m/s); required iff axis='distance'",
    )
    height_column: str = Field(default="z", min_length=1, description="CSV column of heights (m)")
    axis_column: str | None = Field(
        default=None,
        min_length=1,
        description="CSV column of the axis (s or m); default 't' (time) or 'x' (distance)",
    )
    axis_values: tuple[float, ...] | None = Field(
        default=None, description="in-memory axis samples (s or m), strictly increasing"
    )
    heights: tuple[float, ...] | None = Field(
        default=None, description="in-memory heights (m), one per axis sample"
    )

    @model_validator(mode="after")
    def _validate_source(self) -> ProfileRoad:
        if self.axis == "distance" and self.speed is None:
            raise ValueError("speed (m/s) is required when axis='distance'")
        if self.axis == "time" and self.speed is not None:
            raise ValueError(
                "speed must not be given when axis='time' (it is only used "
                "to traverse a distance axis)"
            )
        self.load()
        return self

    @classmethod
    def from_arrays(
        cls,
        axis_values: npt.ArrayLike,
        heights: npt.ArrayLike,
        axis: Literal["time", "distance"] = "time",
        speed: float | None = None,
    ) -> ProfileRoad:
        """A profile from in-memory samples: ``axis_values`` (s or m) and ``heights`` (m).

        Both are 1-D of the same length (>= 4); they are stored as tuples of floats.
        """
        a = np.asarray(axis_values, dtype=np.float64)
        z = np.asarray(heights, dtype=np.float64)
        if a.ndim != 1 or z.ndim != 1:
            raise ValueError("ProfileRoad.from_arrays: axis_values and heights must be 1-D")
        return cls(
            axis=axis,
            speed=speed,
            axis_values=tuple(float(v) for v in a),
            heights=tuple(float(v) for v in z),
        )

    @property
    def resolved_axis_column(self) -> str:
        """The CSV axis column actually read (``axis_column`` or its default)."""
        if self.axis_column is not None:
            return self.axis_column
        return "t" if self.axis == "time" else "x"

    def load(self) -> tuple[FloatArray, FloatArray]:
        """The validated samples ``(axis, heights)``: s or m, and m; shape ``(rows,)``."""
        return load_series(
            owner="ProfileRoad",
            path=self.path,
            axis_column=self.resolved_axis_column,
            value_column=self.height_column,
            axis_values=self.axis_values,
            values=self.heights,
            names=("axis_values", "heights"),
        )

    def build(self, duration: float, dt: float) -> Signal:
        """Spline-resampled road signal on ``t_i = i*dt/2`` (see the class docstring)."""
        axis, z = self.load()
        scale = 1.0 if self.axis == "time" else float(self.speed or 0.0)
        return spline_signal(axis, z, duration, dt, scale)


