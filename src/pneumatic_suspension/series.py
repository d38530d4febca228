"""What the road and disturbance specifications share: their base class and series.

:class:`SignalSpec` is the frozen pydantic base of every road
(:mod:`pneumatic_suspension.roads`) and disturbance
(:mod:`pneumatic_suspension.disturbances`). The rest tabulates sampled data: the run
grid ``t_i = i*dt/2`` (:func:`time_grid`, exactly the RK4 stage times), a validated
``(axis, values)`` series from a CSV file or from memory (:func:`load_series`) and the
not-a-knot spline through it tabulated on that grid (:func:`spline_signal`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict

from pneumatic_suspension._signals import Signal, table_signal

__all__ = [
    "MAX_TABLE_POINTS",
    "MIN_SERIES_POINTS",
    "SignalSpec",
    "check_run",
    "check_series",
    "load_series",
    "read_csv_columns",
    "spline_signal",
    "time_grid",
]

FloatArray = npt.NDArray[np.float64]

# Largest table a tabulated signal may have (points); 2 columns of float64 -> 800 MB.
MAX_TABLE_POINTS = 50_000_000
MIN_SERIES_POINTS = 4


class SignalSpec(BaseModel):
    """Common configuration of the road and disturbance specifications."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    def build(self, duration: float, dt: float) -> Signal:  # pragma: no cover - abstract
        """The compiled signal for a run of ``duration`` s with simulator step ``dt`` s."""
        raise NotImplementedError


def check_run(duration: float, dt: float) -> None:
    """Validate the run length ``duration`` (s) and the simulator step ``dt`` (s)."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be a finite number > 0 s, got {duration!r}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")


def time_grid(duration: float, dt: float) -> tuple[FloatArray, float]:
    """The tabulation grid ``t_i = i*dt/2``, ``i = 0..ceil(duration/(dt/2)) + 1``.

    Returns ``(t, h)``: the times (s), shape ``(N,)`` with
    ``N = ceil(duration/(dt/2)) + 2``, and the grid step ``h = dt/2`` (s). The grid covers
    ``[0, duration]`` plus one guard point beyond ``ceil(duration/(dt/2))*dt/2``: the table
    evaluator drops the derivative to 0 past its last point, so the guard keeps the last
    RK4 stage (at ``t = duration``, possibly a rounding error past the nominal last grid
    point) inside the table.
    """
    check_run(duration, dt)
    h = 0.5 * dt
    # The tiny tolerance keeps e.g. 1.0/0.0005 = 2000.0000000000002 from adding a point.
    n_points = max(1, math.ceil(duration / h - 1e-9)) + 2
    if n_points > MAX_TABLE_POINTS:
        raise ValueError(
            f"a tabulated signal for duration={duration} s, dt={dt} s needs {n_points} "
            f"points (> {MAX_TABLE_POINTS}); use a larger dt or a shorter run"
        )
    return np.arange(n_points, dtype=np.float64) * h, h


def read_csv_columns(path: Path, columns: Sequence[str]) -> tuple[dict[str, FloatArray], list[int]]:
    """Read the named numeric ``columns`` of a CSV file with a header row.

    Blank lines and lines whose first field starts with ``#`` are skipped; the header is the
    first remaining line (names are stripped of surrounding white space). Returns the
    columns as float arrays of shape ``(rows,)`` and the 1-based file line number of each
    data row. Every problem is a :class:`ValueError` naming the file, and where it applies
    the column, the data row (1-based) and the file line.
    """
    if not path.exists():
        raise ValueError(f"file '{path}' not found")
    if not path.is_file():
        raise ValueError(f"'{path}' is not a regular file")
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            lines = list(enumerate(csv.reader(fh), start=1))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"file '{path}' cannot be read: {exc}") from exc

    rows = [(n, r) for n, r in lines if r and any(c.strip() for c in r)]
    rows = [(n, r) for n, r in rows if not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"file '{path}' is empty (a header row is needed)")
    header = [c.strip() for c in rows[0][1]]
    index: dict[str, int] = {}
    for name in columns:
        if name not in header:
            raise ValueError(f"file '{path}': column '{name}' not found; the header has {header}")
        index[name] = header.index(name)

    data: dict[str, list[float]] = {name: [] for name in columns}
    line_numbers: list[int] = []
    for row_no, (line_no, row) in enumerate(rows[1:], start=1):
        for name in columns:
            j = index[name]
            where = f"file '{path}': column '{name}' row {row_no} (line {line_no})"
            if j >= len(row):
                raise ValueError(f"{where}: missing value (the row has {len(row)} fields)")
            cell = row[j].strip()
            try:
                value = float(cell)
            except ValueError:
                raise ValueError(f"{where}: {cell!r} is not a number") from None
            data[name].append(value)
        line_numbers.append(line_no)
    return {name: np.asarray(v, dtype=np.float64) for name, v in data.items()}, line_numbers


def check_series(
    axis: FloatArray,
    values: FloatArray,
    *,
    source: str,
    axis_name: str,
    values_name: str,
    line_numbers: Sequence[int] | None = None,
) -> None:
    """Check a sampled series: >= 4 points, all finite, axis strictly increasing.

    ``source`` names the origin in messages (``"file 'x.csv'"``); with ``line_numbers``
    positions are reported as CSV data rows (1-based) and file lines, otherwise as
    0-based array indices.
    """

    def where(i: int) -> str:
        if line_numbers is None:
            return f"index {i}"
        return f"row {i + 1} (line {line_numbers[i]})"

    if axis.ndim != 1 or values.ndim != 1:
        raise ValueError(f"{source}: '{axis_name}' and '{values_name}' must be 1-D sequences")
    if axis.size != values.size:
        raise ValueError(
            f"{source}: '{axis_name}' has {axis.size} values but '{values_name}' has "
            f"{values.size}; they must have the same length"
        )
    if axis.size < MIN_SERIES_POINTS:
        raise ValueError(f"{source}: at least {MIN_SERIES_POINTS} rows are needed, got {axis.size}")
    for name, arr in ((axis_name, axis), (values_name, values)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"{source}: column '{name}' {where(i)}: value {arr[i]!r} is not finite"
            )
    steps = np.diff(axis)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(
            f"{source}: column '{axis_name}' must be strictly increasing, but {where(i)} has "
            f"{axis[i]!r} after {axis[i - 1]!r}"
        )


def check_one_source(
    owner: str, path: Path | None, axis_values: object, values: object, names: tuple[str, str]
) -> None:
    """Exactly one of ``path`` or the pair of in-memory sequences must be given."""
    a_name, v_name = names
    if path is not None:
        if axis_values is not None or values is not None:
            raise ValueError(f"{owner}: give either 'path' or '{a_name}'/'{v_name}', not both")
        return
    if axis_values is None or values is None:
        raise ValueError(
            f"{owner}: give either 'path' (a CSV file) or both '{a_name}' and '{v_name}'"
        )


def load_series(
    *,
    owner: str,
    path: Path | None,
    axis_column: str,
    value_column: str,
    axis_values: Sequence[float] | None,
    values: Sequence[float] | None,
    names: tuple[str, str],
) -> tuple[FloatArray, FloatArray]:
    """The validated ``(axis, values)`` arrays, shape ``(rows,)``, of a CSV file or memory.

    ``path`` with ``axis_column``/``value_column`` reads a CSV (see
    :func:`read_csv_columns`); otherwise ``axis_values``/``values`` (field names
    ``names``) are used. Problems raise :class:`ValueError` naming the file or field, the
    column and the offending row or index.
    """
    check_one_source(owner, path, axis_values, values, names)
    if path is not None:
        cols, lines = read_csv_columns(path, [axis_column, value_column])
        axis, vals = cols[axis_column], cols[value_column]
        check_series(
            axis,
            vals,
            source=f"file '{path}'",
            axis_name=axis_column,
            values_name=value_column,
            line_numbers=lines,
        )
        return axis, vals
    axis = np.asarray(axis_values, dtype=np.float64)
    vals = np.asarray(values, dtype=np.float64)
    check_series(axis, vals, source=owner, axis_name=names[0], values_name=names[1])
    return axis, vals


def spline_signal(
    axis: FloatArray, values: FloatArray, duration: float, dt: float, scale: float = 1.0
) -> Signal:
    """Tabulate a not-a-knot cubic spline through ``(axis, values)`` on the run grid.

    The spline argument at time ``t`` is ``s = scale*t`` (``scale = 1`` for a time axis,
    the speed in m/s for a distance axis); the tabulated value is ``spline(s)`` and the
    tabulated time derivative ``scale * spline'(s)``. Outside ``[axis[0], axis[-1]]`` the
    end value is held with derivative 0; the table ends one point past the data (or the
    run, whichever is first), the evaluator holding its last point beyond.
    """
    t, h = time_grid(duration, dt)
    # past the data the end value is held: the table need not outlast the data (its
    # memory is the data's, not the run's); the evaluator holds its last point
    data_end = axis[-1] / scale
    if data_end < t[-1]:
        t = t[: max(2, math.ceil(data_end / h) + 2)]
    from scipy.interpolate import CubicSpline  # here: scipy.interpolate takes 0.5 s to import

    spline = CubicSpline(axis, values, bc_type="not-a-knot", extrapolate=False)
    s = scale * t
    inside = (s >= axis[0]) & (s <= axis[-1])
    v = np.where(s < axis[0], values[0], values[-1]).astype(np.float64)
    d = np.zeros_like(v)
    if np.any(inside):
        v[inside] = spline(s[inside])
        d[inside] = scale * spline(s[inside], 1)
    return table_signal(v, d, 0.0, h)
