"""The one list of a run's metrics: name, unit, meaning and who computes each.

Every place that names metrics reads :data:`METRICS`: the compiled loop's online
metrics (:data:`ONLINE_METRIC_KEYS`, ``SimulationResult.online_metrics``), the offline
definition (:data:`OFFLINE_METRIC_KEYS`, :func:`pneumatic_suspension.metrics.compute_metrics`),
the comparison tables (:data:`TABLE_METRIC_KEYS`: the paper's ``metrics.md`` and the
``compare`` command; their % change against a baseline only for
:data:`RATIO_METRIC_KEYS`) and the sweep's result columns (``WINDOW.METRIC`` for every online
metric). A new metric is added here first; the tests then hold each of those places to
this list.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

__all__ = [
    "BODY_METRICS",
    "METRICS",
    "OFFLINE_METRIC_KEYS",
    "ONLINE_METRIC_KEYS",
    "RATIO_METRIC_KEYS",
    "TABLE_METRIC_KEYS",
    "MIN_WINDOW_DURATION",
    "MIN_WINDOW_SAMPLES",
    "WINDOW_NAMES",
    "Metric",
    "MetricWindowWarning",
    "Window",
    "metric",
    "resolve_window",
    "units_legend",
    "window_label",
]

#: Windows the compiled loop accumulates metrics over: the whole run, and from
#: ``scenario.metrics.steady_start`` on.
WINDOW_NAMES: tuple[str, ...] = ("full", "steady")

#: A metrics window as every API and command names it: ``"full"`` (the whole run),
#: ``"steady"`` (from ``scenario.metrics.steady_start`` to the end) or ``(start, end)``
#: in s (on the command line ``--window full``, ``--window steady`` or ``--window T0 T1``).
Window = str | tuple[float, float]

#: Fewer recorded samples than this in a window is an error: there is nothing to
#: average (an RMS of one sample is that sample).
MIN_WINDOW_SAMPLES = 2

#: A window shorter than this (s) gets a warning: one period of the lowest band limit of
#: the comfort weightings (ISO 2631-1 Wk's high-pass f1 = 0.4 Hz; the lowest pole of the
#: paper's W(s), eq. 98, is at 0.40 Hz as well), so its weighted RMS and VDV do not
#: represent the band they weight.
MIN_WINDOW_DURATION = 1.0 / 0.4


class MetricWindowWarning(UserWarning):
    """A metrics window was cut short by the run's end or is shorter than
    :data:`MIN_WINDOW_DURATION`: its numbers are computed but do not mean what the
    window's name suggests."""


def window_label(window: Window) -> str:
    """The key of ``window`` in ``metrics.json`` and the tables: ``"full"``,
    ``"steady"`` or ``"T0-T1"`` (``%g`` seconds)."""
    return resolve_window(window, 0.0)[0]


def resolve_window(window: Window, steady_start: float) -> tuple[str, tuple[float, float]]:
    """``(label, (start, end))`` of ``window`` (s; ``end`` may be ``inf``).

    Raises ``ValueError`` naming the window and the valid forms for anything else
    (an unknown name, a start after the end, a negative or NaN bound).
    """
    if isinstance(window, str):
        if window == "full":
            return "full", (0.0, math.inf)
        if window == "steady":
            return "steady", (float(steady_start), math.inf)
        raise ValueError(
            f"window = {window!r}: not a window; use 'full', 'steady' or a (start, end) pair in s"
        )
    try:
        t0, t1 = (float(v) for v in window)
    except (TypeError, ValueError):
        raise ValueError(
            f"window = {window!r}: not a window; use 'full', 'steady' or a (start, end) pair in s"
        ) from None
    if math.isnan(t0) or math.isnan(t1) or t0 < 0.0:
        raise ValueError(f"window = {window!r}: need 0 <= start < end (s; end may be inf)")
    if t0 > t1:
        raise ValueError(f"window = {window!r}: its start must not be after its end (s)")
    if t0 == t1:
        raise ValueError(f"window = {window!r}: empty (start == end); need start < end (s)")
    return f"{t0:g}-{t1:g}", (t0, t1)


@dataclasses.dataclass(frozen=True)
class Metric:
    """One scalar metric of a run over a time window.

    ``kind``: ``"value"`` (a non-negative magnitude, 0 meaning none of it: its ratio to
    a baseline's means something), ``"margin"`` (a signed distance to a bound, whose
    crossing of 0 is the event: no ratio), ``"flag"`` (a bool), ``"window"`` (a bound
    of the window's samples) or ``"count"``. ``source``:
    ``"signals"`` (defined by :func:`~pneumatic_suspension.metrics.compute_metrics` from
    the body acceleration, RSD, RTF, u and z_s) or ``"funnel"`` (from the distance of
    e1 to the prescribed-performance funnel, eqs. 15-21). ``online``: also accumulated
    by the compiled loop at every RK4 step.
    """

    name: str
    unit: str
    description: str
    kind: Literal["value", "margin", "flag", "window", "count"] = "value"
    source: Literal["signals", "funnel"] = "signals"
    online: bool = True


METRICS: tuple[Metric, ...] = (
    Metric("rms_acc", "m/s^2", "RMS body (sprung-mass) acceleration"),
    Metric("peak_acc", "m/s^2", "largest |body acceleration|"),
    Metric("rms_acc_weighted", "m/s^2",
           "RMS of the body acceleration weighted by the paper's W(s) (eq. 98)"),
    Metric("rms_acc_wk", "m/s^2",
           "RMS of the body acceleration weighted by ISO 2631-1 Wk"),
    Metric("vdv", "m/s^1.75",
           "vibration dose value (sum(aw^4) dt)^(1/4) of the Wk-weighted acceleration"),
    Metric("max_abs_rsd", "-",
           "largest |RSD|: suspension deflection over the rattle space z_R (safe below 1)"),
    Metric("rsd_within_limit", "-", "max_abs_rsd < 1", kind="flag"),
    Metric("max_abs_rtf", "-",
           "largest |RTF|: dynamic tyre load over the static load (road holding below 1)"),
    Metric("rtf_within_limit", "-", "max_abs_rtf < 1", kind="flag"),
    Metric("rms_u", "V", "RMS valve voltage"),
    Metric("max_abs_u", "V", "largest |valve voltage|"),
    Metric("ppf_violated", "-", "e1 left the prescribed-performance funnel (margin <= 0)",
           kind="flag", source="funnel", online=False),
    Metric("ppf_min_margin", "m",
           "smallest distance of e1 to the nearer funnel bound (negative: outside)",
           kind="margin", source="funnel"),
    Metric("settling_time", "s",
           "time from which |z_s| stays within the settling band to the window's end "
           "(NaN: outside at the end)"),
    Metric("window_start", "s", "time of the window's first sample", kind="window"),
    Metric("window_end", "s", "time of the window's last sample", kind="window"),
    Metric("n_samples", "-", "samples in the window", kind="count"),
)  # fmt: skip

#: The metrics a rigid body on several corners adds (the half car, the full car: their
#: ``MetricLayout``); a per-corner one is named ``CORNER.name`` (``FL.max_abs_rtf``) and
#: read here by its ``name``.
BODY_METRICS: tuple[Metric, ...] = (
    Metric("rms_pitch_acc", "rad/s^2", "RMS pitch acceleration"),
    Metric("rms_pitch_acc_we", "rad/s^2",
           "RMS of the pitch acceleration weighted by ISO 2631-1 We (rotational)"),
    Metric("rms_roll_acc", "rad/s^2", "RMS roll acceleration"),
    Metric("rms_roll_acc_we", "rad/s^2",
           "RMS of the roll acceleration weighted by ISO 2631-1 We (rotational)"),
    Metric("vtv", "m/s^2",
           "vibration total value sqrt(a_wz^2 + (0.40 a_w,pitch)^2 + (0.63 a_w,roll)^2) "
           "(ISO 2631-1, seat-surface factors in m/rad)"),
    Metric("pitch_per_g", "deg/g",
           "largest |pitch| over the largest |a_x| (per g): in steady braking the pitch "
           "gradient (NaN without a manoeuvre)"),
    Metric("roll_per_g", "deg/g",
           "largest |roll| over the largest |a_y| (per g): in steady cornering the roll "
           "gradient (NaN without a manoeuvre)"),
    Metric("lift_off", "-", "the tyre left the road (max |RTF| >= 1)", kind="flag"),
    Metric("max_abs_p_as", "Pa", "largest |air-spring pressure| from its charge"),
)  # fmt: skip

_BY_NAME = {m.name: m for m in (*METRICS, *BODY_METRICS)}

#: Keys of each window of ``SimulationResult.online_metrics``, in order.
ONLINE_METRIC_KEYS: tuple[str, ...] = tuple(m.name for m in METRICS if m.online)
#: Keys of :func:`pneumatic_suspension.metrics.compute_metrics`, in order.
OFFLINE_METRIC_KEYS: tuple[str, ...] = tuple(m.name for m in METRICS if m.source == "signals")
#: Rows of the comparison tables: the metrics to compare between runs (values, margins).
TABLE_METRIC_KEYS: tuple[str, ...] = tuple(m.name for m in METRICS if m.kind in ("value", "margin"))
#: The metrics a % change against a baseline run means something for (kind ``value``):
#: not margins, flags, window bounds or counts.
RATIO_METRIC_KEYS: tuple[str, ...] = tuple(m.name for m in METRICS if m.kind == "value")


def metric(name: str) -> Metric:
    """The registry entry of ``name`` (a per-corner ``CORNER.name`` by its ``name``;
    ``KeyError`` naming the known metrics)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        base = name.rsplit(".", 1)[-1]
        if base != name and base in _BY_NAME:
            return _BY_NAME[base]
        raise KeyError(f"no metric {name!r}; metrics: {', '.join(_BY_NAME)}") from None


def units_legend(names: tuple[str, ...] | list[str]) -> str:
    """``"unit: name, name; unit: ..."`` for the registered metrics among ``names``, in
    the order the units first appear (``-``: dimensionless)."""
    groups: dict[str, list[str]] = {}
    for name in names:
        try:
            entry: Metric | None = metric(name)
        except KeyError:
            entry = None
        if entry is not None:
            groups.setdefault(entry.unit, []).append(name)
    return "; ".join(f"{unit}: {', '.join(group)}" for unit, group in groups.items())
