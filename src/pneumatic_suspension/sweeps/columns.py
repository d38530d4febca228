"""The columns of a sweep's results table that every sweep has (see ``docs/sweeps.md``):
the descriptors of the scenario as run, the online metrics and the run's status."""

from __future__ import annotations

import difflib
from collections.abc import Sequence

from ..metric_registry import ONLINE_METRIC_KEYS, WINDOW_NAMES, metric

__all__ = ["DESCRIPTOR_FIELDS", "METRIC_NAMES", "STATUS_COLUMNS", "check_metric_name",
           "is_metric_column", "metric_columns"]  # fmt: skip


#: Online metrics of one window, in the order of the result columns (the registry's,
#: :data:`pneumatic_suspension.metric_registry.ONLINE_METRIC_KEYS`).
METRIC_NAMES: tuple[str, ...] = ONLINE_METRIC_KEYS

#: Fields of the scenario as run that every results table has (unless varied).
DESCRIPTOR_FIELDS: tuple[str, ...] = (
    "controller.name",
    "plant.sprung_mass",
    "road.type",
    "road.road_class",
    "road.speed",
)

#: What every run reports beside its metrics (see ``docs/sweeps.md``).
STATUS_COLUMNS: tuple[str, ...] = ("status", "failed", "error", "stop_time_s", "runtime_s")


def metric_columns(names: Sequence[str] = METRIC_NAMES) -> list[str]:
    """The metric columns of a results table: ``WINDOW.METRIC`` for the metrics
    ``names`` (default the quarter car's; a sweep's: its base vehicle's, in the order of
    its ``MetricLayout``)."""
    return [f"{w}.{m}" for w in WINDOW_NAMES for m in names]


def is_metric_column(column: str) -> bool:
    """Whether ``column`` is ``WINDOW.METRIC`` (any vehicle's metric, a per-corner one
    ``WINDOW.CORNER.METRIC`` too)."""
    window, _, name = column.partition(".")
    if window not in WINDOW_NAMES or not name:
        return False
    try:
        metric(name)
    except KeyError:
        return False
    return True


def check_metric_name(name: str) -> str:
    """``name`` if it is a metric column (``WINDOW.METRIC``), else ValueError."""
    if is_metric_column(name):
        return name
    if name not in metric_columns():
        close = difflib.get_close_matches(name, metric_columns(), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(
            f"{name!r} is not a metric{hint}; metrics are WINDOW.METRIC with WINDOW in "
            f"{', '.join(WINDOW_NAMES)} and METRIC in {', '.join(METRIC_NAMES)}"
        )
    return name
