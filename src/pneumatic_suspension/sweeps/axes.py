"""The axes of a finished sweep, read from its results table: the columns that vary
other than the controller, the ids, the metrics and the status. Seed columns
(``road.seed``, ``sensors.seed``, ``road_seed``, ...) are repeats, not axes: the analysis
shows the spread over them. A numeric axis with more than :data:`MAX_LEVELS` values
(a random draw) is cut into :data:`BINS` equal intervals."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from .columns import STATUS_COLUMNS, is_metric_column

__all__ = ["AXIS_UNITS", "BINS", "MAX_LEVELS", "Axis", "level_text", "sweep_axes"]

#: The units of the fields sweeps usually vary (for the axes' labels).
AXIS_UNITS: dict[str, str] = {
    "plant.sprung_mass": "kg", "plant.unsprung_mass": "kg", "road.speed": "m/s",
    "road.amplitude": "m", "road.frequency": "Hz", "actuator.voltage_limit": "V",
    "actuator.dead_band": "-", "actuator.supply_pressure": "Pa", "simulation.dt": "s",
    "simulation.duration": "s", "plant.spring_stiffness": "N/m",
    "plant.damper_coefficient": "N s/m", "plant.tire_stiffness": "N/m",
}  # fmt: skip
_NAMES = {"road.road_class": "ISO 8608 road class", "plant.sprung_mass": "sprung mass",
          "road.speed": "speed"}  # fmt: skip
#: A numeric axis with more values than this is binned.
MAX_LEVELS = 12
#: The intervals a binned axis is cut into.
BINS = 8


class Axis(NamedTuple):
    """One axis: its ``column``, a ``label`` with the unit, the ``levels`` in order and
    per row of the table its ``value`` (a level)."""

    column: str
    label: str
    levels: list[Any]
    value: pd.Series


def _is_seed(column: str) -> bool:
    return column == "road_seed" or column.rsplit(".", 1)[-1] == "seed"


def _label(column: str) -> str:
    name = _NAMES.get(column, column)
    unit = AXIS_UNITS.get(column)
    return f"{name} ({unit})" if unit and unit != "-" else name


def _axis(df: pd.DataFrame, column: str) -> Axis:
    raw = df[column]
    numeric = pd.to_numeric(raw, errors="coerce")
    if numeric.notna().all() and raw.dtype != object:
        if numeric.nunique() > MAX_LEVELS:
            cut = pd.cut(numeric, BINS)
            mid = cut.map(lambda iv: float(f"{iv.mid:.3g}")).astype(float)
            return Axis(column, f"{_label(column)}, binned", sorted(mid.unique()), mid)
        return Axis(column, _label(column), sorted(numeric.unique().tolist()), numeric)
    text = raw.fillna("-").astype(str)
    return Axis(column, _label(column), sorted(text.unique().tolist()), text)


def _same_partition(a: pd.Series, b: pd.Series) -> bool:
    pairs = pd.DataFrame({"a": a.astype(str), "b": b.astype(str)}).drop_duplicates()
    return len(pairs) == a.astype(str).nunique() == b.astype(str).nunique()


def sweep_axes(df: pd.DataFrame) -> tuple[list[Axis], list[str]]:
    """``(axes, repeats)`` of a results table: the varying columns in the table's order
    (the sweep's; the controller's name is the series, not an axis, its parameters are
    axes), and the seed columns that vary (the spread over them is shown). A column that
    varies with an earlier one value for value (a varied ``road`` table and its
    ``road.road_class``) is not an axis of its own."""
    skip = {"scenario_index", "scenario_id", "controller", "controller.name", *STATUS_COLUMNS}
    skip |= {c for c in df.columns if is_metric_column(c)}
    axes: list[Axis] = []
    repeats: list[str] = []
    for column in df.columns:
        if column in skip or df[column].astype(str).nunique(dropna=False) < 2:
            continue
        if _is_seed(column):
            if not any(_same_partition(df[c], df[column]) for c in repeats):
                repeats.append(column)
        elif not any(_same_partition(df[a.column], df[column]) for a in axes):
            axes.append(_axis(df, column))
    if axes:  # a seed that follows the axes (a road per class) is no repeat
        keys = [a.value.astype(str) for a in axes]
        repeats = [c for c in repeats if df[c].astype(str).groupby(keys).nunique().max() > 1]
    return axes, repeats


def level_text(value: Any) -> str:
    """A level as a tick label (``%g`` for numbers)."""
    if isinstance(value, float | np.floating):
        return f"{float(value):g}"
    return str(value)
