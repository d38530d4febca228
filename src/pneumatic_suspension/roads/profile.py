"""A measured road profile, from a CSV file or from in-memory data: one track, or a
left and a right track."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field, model_validator

from .._signals import Signal
from ..series import load_series, spline_signal
from .tracks import RoadSpec, Track, WheelLayout

FloatArray = npt.NDArray[np.float64]


class ProfileRoad(RoadSpec):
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

    Under several wheels (:meth:`wheel_signals`): the axis is where the front wheels
    are; a wheel ``d`` m behind them is at ``x = speed*t - d`` on a distance axis, and at
    time ``t - d/vehicle_speed`` on a time axis (``vehicle_speed`` is then required for a
    vehicle with wheels behind others): the profile is the same, the rear wheels meet it
    later (before its first sample they hold its first height). Two tracks: the CSV
    columns ``left_column`` and ``right_column`` (or ``left_heights``/``right_heights`` in
    memory) are the tracks of the wheels at ``y > 0`` and ``y < 0``; a vehicle with every
    wheel at ``y = 0`` runs on ``height_column`` (``heights``), read only then. A
    one-track profile is the road under every wheel, left and right alike.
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
    left_column: str | None = Field(
        default=None, min_length=1, description="CSV column of the left track's heights (m)"
    )
    right_column: str | None = Field(
        default=None, min_length=1, description="CSV column of the right track's heights (m)"
    )
    left_heights: tuple[float, ...] | None = Field(
        default=None, description="in-memory left track's heights (m), one per axis sample"
    )
    right_heights: tuple[float, ...] | None = Field(
        default=None, description="in-memory right track's heights (m), one per axis sample"
    )
    vehicle_speed: float | None = Field(
        default=None,
        gt=0.0,
        le=60.0,
        description=(
            "vehicle speed (m/s) for axis='time': delays the wheels behind the front ones "
            "(by their distance behind / vehicle_speed); a distance axis is driven at speed"
        ),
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
        if self.axis == "distance" and self.vehicle_speed is not None:
            raise ValueError(
                f"vehicle_speed = {self.vehicle_speed} m/s is for axis='time'; a distance "
                "axis is driven at speed, which also delays the wheels behind"
            )
        columns = (self.left_column, self.right_column)
        arrays = (self.left_heights, self.right_heights)
        for names, pair in (("left_column and right_column", columns),
                            ("left_heights and right_heights", arrays)):  # fmt: skip
            if (pair[0] is None) != (pair[1] is None):
                raise ValueError(f"{names} go together (the left and right tracks, m): "
                                 "give both or neither")  # fmt: skip
        if columns[0] is not None and self.path is None:
            raise ValueError("left_column/right_column are CSV columns and need path; "
                             "in memory give left_heights/right_heights")  # fmt: skip
        if arrays[0] is not None and self.path is not None:
            raise ValueError("left_heights/right_heights are in-memory tracks; "
                             "with path give left_column/right_column")  # fmt: skip
        if not self.two_tracks:
            self.load()
            return self
        self.load_track("left")
        self.load_track("right")
        if self.heights is not None:
            self.load()
        return self

    @classmethod
    def from_arrays(
        cls,
        axis_values: npt.ArrayLike,
        heights: npt.ArrayLike | None = None,
        axis: Literal["time", "distance"] = "time",
        speed: float | None = None,
        *,
        left: npt.ArrayLike | None = None,
        right: npt.ArrayLike | None = None,
        vehicle_speed: float | None = None,
    ) -> ProfileRoad:
        """A profile from in-memory samples: ``axis_values`` (s or m) and ``heights`` (m),
        and/or the ``left`` and ``right`` tracks' heights (m).

        All are 1-D of the same length (>= 4); they are stored as tuples of floats.
        """
        arrays = {"axis_values": axis_values, "heights": heights, "left": left, "right": right}
        values: dict[str, tuple[float, ...] | None] = {}
        for name, data in arrays.items():
            if data is None:
                values[name] = None
                continue
            a = np.asarray(data, dtype=np.float64)
            if a.ndim != 1:
                raise ValueError(f"ProfileRoad.from_arrays: {name} must be 1-D")
            values[name] = tuple(float(v) for v in a)
        return cls(
            axis=axis,
            speed=speed,
            vehicle_speed=vehicle_speed,
            axis_values=values["axis_values"],
            heights=values["heights"],
            left_heights=values["left"],
            right_heights=values["right"],
        )

    @property
    def two_tracks(self) -> bool:
        """The profile has a left and a right track."""
        return self.left_column is not None or self.left_heights is not None

    @property
    def resolved_axis_column(self) -> str:
        """The CSV axis column actually read (``axis_column`` or its default)."""
        if self.axis_column is not None:
            return self.axis_column
        return "t" if self.axis == "time" else "x"

    def load(self) -> tuple[FloatArray, FloatArray]:
        """The validated samples ``(axis, heights)``: s or m, and m; shape ``(rows,)``
        (the centre track: ``height_column`` or ``heights``)."""
        if self.path is None and self.heights is None and self.left_heights is not None:
            raise ValueError(
                "ProfileRoad: heights is not given: this profile has a left and a right "
                "track only, and a vehicle with every wheel at y = 0 runs on heights"
            )
        return load_series(
            owner="ProfileRoad",
            path=self.path,
            axis_column=self.resolved_axis_column,
            value_column=self.height_column,
            axis_values=self.axis_values,
            values=self.heights,
            names=("axis_values", "heights"),
        )

    def load_track(self, track: Track) -> tuple[FloatArray, FloatArray]:
        """The validated samples ``(axis, heights)`` of one ``track``: ``"centre"`` is
        :meth:`load`; ``"left"``/``"right"`` need the two tracks (:attr:`two_tracks`)."""
        if track == "centre":
            return self.load()
        if not self.two_tracks:
            raise ValueError(f"ProfileRoad: no {track} track (give left_column/right_column "
                             "or left_heights/right_heights)")  # fmt: skip
        column = self.left_column if track == "left" else self.right_column
        values = self.left_heights if track == "left" else self.right_heights
        return load_series(
            owner="ProfileRoad",
            path=self.path,
            axis_column=self.resolved_axis_column,
            value_column=column or "",
            axis_values=self.axis_values,
            values=values,
            names=("axis_values", f"{track}_heights"),
        )

    def build(self, duration: float, dt: float) -> Signal:
        """Spline-resampled road signal on ``t_i = i*dt/2`` (see the class docstring)."""
        axis, z = self.load()
        scale = 1.0 if self.axis == "time" else float(self.speed or 0.0)
        return spline_signal(axis, z, duration, dt, scale)

    def _shifts(self, layout: WheelLayout) -> tuple[float, ...]:
        """How far each wheel is behind on the axis: m (distance) or s (time)."""
        if self.axis == "distance":
            return tuple(w.behind for w in layout.wheels)
        return layout.delays(self.vehicle_speed, "vehicle_speed", self.type)

    def _tracks(self, layout: WheelLayout) -> tuple[Track, ...]:
        """The track under each wheel (the one track of a one-track profile)."""
        if self.two_tracks and layout.sided:
            layout.side_tracks("road (left_column/right_column, left_heights/right_heights)")
            return tuple(w.track for w in layout.wheels)
        return tuple("centre" for _ in layout.wheels)

    def check_layout(self, layout: WheelLayout) -> None:
        """Wheels behind on a time axis need ``vehicle_speed``; two tracks need every
        wheel on a side, or all on the centre line and a centre track."""
        self._shifts(layout)
        if "centre" in self._tracks(layout) and self.two_tracks:
            self.load()

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        """Each wheel's track, tabulated ``behind`` late (class docstring)."""
        shifts = self._shifts(layout)
        tracks = self._tracks(layout)
        scale = 1.0 if self.axis == "time" else float(self.speed or 0.0)
        samples = {track: self.load_track(track) for track in set(tracks)}
        made: dict[tuple[Track, float], Signal] = {}
        for track, shift in zip(tracks, shifts, strict=True):
            if (track, shift) not in made:
                axis, z = samples[track]
                shifted = axis if shift == 0.0 else axis + shift
                made[track, shift] = spline_signal(shifted, z, duration, dt, scale)
        return tuple(made[key] for key in zip(tracks, shifts, strict=True))
