"""Ride-comfort and safety metrics from recorded (uniformly sampled) time series.

:func:`compute_metrics` is the reference (offline, NumPy) definition of the scalar
metrics reported for a run; an online compiled implementation must reproduce it. The
exact semantics are:

1. The comfort weightings (:func:`pneumatic_suspension.weighting.weighting_sos`: the
   paper's eq. (98) ``"paper"`` filter and ISO 2631-1 ``"wk"``) run over the WHOLE body
   acceleration record from zero initial state at ``fs = 1 / (t[1] - t[0])``.
2. Only then the window is applied: the samples with ``window[0] <= t <= window[1]``.
3. Every metric is computed over the window samples only (see :func:`compute_metrics`).

:func:`comparison_table` and :func:`comparison_markdown` tabulate the metrics of several
runs against a baseline (by default the passive suspension).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeGuard

import numpy as np
import numpy.typing as npt

from pneumatic_suspension.metric_registry import OFFLINE_METRIC_KEYS
from pneumatic_suspension.online_metrics import per_g
from pneumatic_suspension.paper_preset import PAPER_RHO_INF
from pneumatic_suspension.vehicles.interface import MetricLayout
from pneumatic_suspension.vehicles.quarter_car import LAYOUT
from pneumatic_suspension.weighting import sosfilt, weighting_sos

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "METRIC_KEYS",
    "DEFAULT_SETTLING_BAND",
    "BaselineNotFoundError",
    "rms",
    "vdv",
    "settling_time",
    "compute_metrics",
    "layout_metrics",
    "comparison_table",
    "comparison_markdown",
]

#: Default settling band on the sprung-mass displacement (m): the paper's rho_inf.
DEFAULT_SETTLING_BAND = PAPER_RHO_INF

#: Keys of the dictionary returned by :func:`compute_metrics`, in order (the registry's
#: metrics defined from the signals, :mod:`pneumatic_suspension.metric_registry`).
METRIC_KEYS: tuple[str, ...] = OFFLINE_METRIC_KEYS

# Relative tolerance on the uniformity of t (spacing vs t[1] - t[0]).
_UNIFORM_RTOL = 1e-9


class BaselineNotFoundError(ValueError, KeyError):
    """The requested baseline run is not among the runs (both a ValueError and a KeyError)."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


def rms(x: npt.ArrayLike) -> float:
    """Root mean square ``sqrt(mean(x^2))`` (same unit as ``x``); NaN for an empty array."""
    a = np.asarray(x, dtype=np.float64)
    if a.size == 0:
        return math.nan
    return float(np.sqrt(np.mean(a * a)))


def vdv(weighted: npt.ArrayLike, dt: float) -> float:
    """Vibration dose value ``(sum(aw^4) * dt)^(1/4)`` (ISO 2631-1, 6.3.2, rectangle rule).

    Parameters
    ----------
    weighted
        Frequency-weighted acceleration samples ``aw`` in m/s^2 (already weighted).
    dt
        Sample interval in s (> 0).

    Returns
    -------
    float
        VDV in m/s^1.75.
    """
    dt_f = float(dt)
    if not (math.isfinite(dt_f) and dt_f > 0.0):
        raise ValueError(f"dt must be finite and > 0, got dt = {dt!r}")
    a = np.asarray(weighted, dtype=np.float64)
    a2 = a * a
    return float((np.sum(a2 * a2) * dt_f) ** 0.25)


def settling_time(t: npt.ArrayLike, z: npt.ArrayLike, band: float) -> float:
    """Absolute time from which ``|z| <= band`` holds for every remaining sample.

    It is the time of the sample right after the last sample with ``|z| > band``; the
    first sample time when no sample violates the band; NaN when the last sample
    violates it (never settled). ``t`` and ``z`` are the (already windowed) samples.
    """
    tt = np.asarray(t, dtype=np.float64)
    zz = np.asarray(z, dtype=np.float64)
    if tt.shape != zz.shape or tt.ndim != 1 or tt.size == 0:
        raise ValueError("t and z must be non-empty 1-D arrays of equal length")
    violating = np.flatnonzero(np.abs(zz) > band)
    if violating.size == 0:
        return float(tt[0])
    last = int(violating[-1])
    if last == tt.size - 1:
        return math.nan
    return float(tt[last + 1])


def _as_1d(name: str, x: npt.ArrayLike, n: int | None) -> npt.NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    if n is not None and a.size != n:
        raise ValueError(f"{name} must have the same length as t ({n}), got {a.size}")
    return a


def _check_time(t: npt.NDArray[np.float64]) -> float:
    if t.size < 2:
        raise ValueError(f"t must have at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite")
    d = np.diff(t)
    dt = float(d[0])
    if not (dt > 0.0 and np.all(d > 0.0)):
        raise ValueError("t must be strictly increasing")
    # Uniform within 1e-9 relative to dt; plus a few ulps of |t| so that the rounding of
    # representing t0 + k*dt in floating point is never mistaken for non-uniformity.
    tol = _UNIFORM_RTOL * dt + 4.0 * np.finfo(np.float64).eps * max(abs(t[0]), abs(t[-1]))
    dev = float(np.max(np.abs(d - dt)))
    if dev > tol:
        raise ValueError(
            f"t must be uniformly sampled (within {_UNIFORM_RTOL:g} relative): spacing "
            f"deviates from t[1] - t[0] = {dt!r} by up to {dev!r}"
        )
    return dt


def compute_metrics(
    t: npt.ArrayLike,
    *,
    body_acceleration: npt.ArrayLike,
    rsd: npt.ArrayLike,
    rtf: npt.ArrayLike,
    valve_voltage: npt.ArrayLike,
    sprung_displacement: npt.ArrayLike,
    window: tuple[float, float] = (0.0, math.inf),
    settling_band: float = DEFAULT_SETTLING_BAND,
) -> dict[str, float]:
    """Comfort and safety metrics of one recorded run.

    Parameters
    ----------
    t
        Sample times in s: 1-D, at least 2 samples, strictly increasing and uniform
        (within 1e-9 relative); ``fs = 1 / (t[1] - t[0])`` must exceed 400 Hz (ISO ``Wk``).
    body_acceleration
        Sprung-mass (body) vertical acceleration in m/s^2.
    rsd
        Relative suspension deflection normalised by its limit (dimensionless; safe while
        ``|rsd| < 1``).
    rtf
        Relative tyre (dynamic) load normalised by the static load (dimensionless; road
        holding kept while ``|rtf| < 1``).
    valve_voltage
        Control input ``u`` (valve voltage) in V.
    sprung_displacement
        Sprung-mass displacement ``z`` in m (for the settling time).
    window
        ``(start, end)`` in s; the metrics use the samples with ``start <= t <= end``.
    settling_band
        Settling band on ``|z|`` in m.

    Returns
    -------
    dict
        ``rms_acc`` (m/s^2), ``peak_acc`` = max ``|a|`` (m/s^2), ``rms_acc_weighted`` (RMS of
        the eq. (98)-weighted acceleration, m/s^2), ``rms_acc_wk`` (RMS of the ISO ``Wk``
        weighted acceleration, m/s^2), ``vdv`` = ``(sum(aw_wk^4) dt)^(1/4)`` (m/s^1.75),
        ``max_abs_rsd``, ``rsd_within_limit`` (bool, ``max_abs_rsd < 1``), ``max_abs_rtf``,
        ``rtf_within_limit`` (bool, ``max_abs_rtf < 1``), ``rms_u`` and ``max_abs_u`` (V),
        ``settling_time`` (absolute time in s, see :func:`settling_time`; NaN if the last
        window sample is outside the band), ``window_start`` and ``window_end`` (times of
        the first/last window sample, s) and ``n_samples`` (int).

    Raises
    ------
    ValueError
        Invalid arrays (naming the argument), a window without samples (``window``), or
        a sample rate too low for the weightings (``fs``).
    """
    signals = {
        "z_s_ddot": body_acceleration,
        "RSD": rsd,
        "RTF": rtf,
        "u": valve_voltage,
        "z_s": sprung_displacement,
    }
    labels = {
        "z_s_ddot": "body_acceleration",
        "RSD": "rsd",
        "RTF": "rtf",
        "u": "valve_voltage",
        "z_s": "sprung_displacement",
    }
    return layout_metrics(
        t, signals, LAYOUT, window=window, settling_band=settling_band, labels=labels
    )


def layout_metrics(
    t: npt.ArrayLike,
    signals: Mapping[str, npt.ArrayLike],
    layout: MetricLayout,
    *,
    window: tuple[float, float] = (0.0, math.inf),
    settling_band: float = DEFAULT_SETTLING_BAND,
    labels: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The metrics of a vehicle's ``layout`` (:class:`~.vehicles.MetricLayout`) from its
    recorded ``signals`` (by column name) over ``window``: what :func:`compute_metrics`
    documents, for each acceleration, ratio, command and settling displacement the
    layout names (the funnel's margin is the caller's: ``SimulationResult.metrics``).
    ``labels`` name the signals in error messages (default: their column names)."""
    tt = _as_1d("t", t, None)
    n = tt.size
    label = labels or {}

    def column(name: str) -> npt.NDArray[np.float64]:
        return _as_1d(label.get(name, name), signals[name], n)

    accs = [(column(c), rot) for c, rot in layout.accelerations]
    ratios = [column(c) for c in layout.ratios]
    commands = [column(c) for c in layout.commands]
    settle = [column(c) for c in layout.settle]
    dt = _check_time(tt)

    try:
        w0, w1 = (float(v) for v in window)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"window must be a (start, end) pair of floats, got {window!r}") from exc
    if math.isnan(w0) or math.isnan(w1):
        raise ValueError(f"window must not contain NaN, got {window!r}")
    if w0 > w1:
        raise ValueError(f"window = {window!r}: its start must not be after its end (s)")
    band = float(settling_band)
    if not (band >= 0.0):
        raise ValueError(f"settling_band must be >= 0, got {settling_band!r}")

    # Weightings over the whole record from zero state (eq. 98 and ISO 2631-1), THEN
    # the window.
    fs = 1.0 / dt
    weighted = [
        (sosfilt(weighting_sos("paper", fs), a), sosfilt(weighting_sos(rot, fs), a))  # type: ignore[arg-type]
        for a, rot in accs
    ]

    mask = (tt >= w0) & (tt <= w1)
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        raise ValueError(
            f"window = {window!r} contains no samples (t spans [{tt[0]!r}, {tt[-1]!r}])"
        )
    tw = tt[idx]

    def value(stat: str, i: int) -> Any:
        if stat == "rms":
            return rms(accs[i][0][idx])
        if stat == "peak":
            return float(np.max(np.abs(accs[i][0][idx])))
        if stat == "rms_paper":
            return rms(weighted[i][0][idx])
        if stat == "rms_weighted":
            return rms(weighted[i][1][idx])
        if stat == "vdv":
            return vdv(weighted[i][1][idx], dt)
        if stat == "max_abs":
            return float(np.max(np.abs(ratios[i][idx])))
        if stat == "within_limit":
            return bool(float(np.max(np.abs(ratios[i][idx]))) < 1.0)
        if stat == "over_limit":
            return bool(float(np.max(np.abs(ratios[i][idx]))) >= 1.0)
        if stat == "rms_command":
            return rms(commands[i][idx])
        if stat == "max_abs_command":
            return float(np.max(np.abs(commands[i][idx])))
        if stat == "settling_time":
            return settling_time(tw, settle[i][idx], band)
        if stat == "window_start":
            return float(tw[0])
        if stat == "window_end":
            return float(tw[-1])
        if stat == "n_samples":
            return int(idx.size)
        raise ValueError(f"metric layout: unknown statistic {stat!r}")

    def pooled(stat: str, i: int | tuple[int, ...]) -> Any:
        if isinstance(i, int):
            return value(stat, i)
        if stat in ("max_abs", "max_abs_command", "peak"):
            return max(value(stat, j) for j in i)
        if stat == "within_limit":
            return all(value(stat, j) for j in i)
        if stat == "rms_command":
            return rms(np.concatenate([commands[j][idx] for j in i]))
        if stat == "vtv":
            k = layout.total_factors
            return math.sqrt(sum((k[j] * value("rms_weighted", j)) ** 2 for j in i))
        if stat == "per_g":
            angle, acc = (float(np.max(np.abs(ratios[j][idx]))) for j in i)
            return per_g(angle, acc, layout.gravity)
        raise ValueError(f"metric layout: statistic {stat!r} of several signals")

    return {name: pooled(stat, i) for name, stat, i in layout.names if stat != "min_margin"}


def _is_number(v: object) -> TypeGuard[float]:
    return isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_)


def _as_float(v: object) -> float:
    if isinstance(v, bool | np.bool_):
        return float(bool(v))
    if isinstance(v, numbers.Real):
        return float(v)
    return math.nan


def comparison_table(
    runs: Mapping[str, Mapping[str, float]],
    baseline: str = "passive",
    keys: Sequence[str] | None = None,
    ratio_keys: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Tabulate metric dictionaries of several runs against a baseline run.

    Parameters
    ----------
    runs
        Run name -> metrics (e.g. the output of :func:`compute_metrics`).
    baseline
        Name of the reference run (must be in ``runs``).
    keys
        Metric names (rows) to show, in order; default: every key of every run, in order
        of first appearance (baseline first).
    ratio_keys
        The rows that get a % change (default: every row); the others get NaN there
        (e.g. :data:`~pneumatic_suspension.metric_registry.RATIO_METRIC_KEYS`: no % of a
        margin, a flag or a count).

    Returns
    -------
    pandas.DataFrame
        Index = metric names (``"metric"``); one float column per run (in ``runs`` order;
        booleans as 1.0/0.0, missing or non-numeric values as NaN), then for each
        non-baseline run a column ``"<name> vs <baseline> [%]"`` equal to
        ``100 * (value - base) / |base|`` (NaN when ``base`` is 0, missing, boolean or
        non-numeric, or the value is, or the row is not in ``ratio_keys``).

    Raises
    ------
    BaselineNotFoundError
        (a ``ValueError`` and ``KeyError``) when ``baseline`` is not in ``runs``.
    """
    if baseline not in runs:
        raise BaselineNotFoundError(f"baseline {baseline!r} not found among runs {list(runs)!r}")
    names = list(runs)
    if keys is None:
        row_keys: list[str] = []
        seen: set[str] = set()
        for name in [baseline] + [r for r in names if r != baseline]:
            for k in runs[name]:
                if k not in seen:
                    seen.add(k)
                    row_keys.append(k)
    else:
        row_keys = list(keys)

    data: dict[str, list[float]] = {
        name: [_as_float(runs[name].get(k, math.nan)) for k in row_keys] for name in names
    }
    base_run = runs[baseline]
    for name in names:
        if name == baseline:
            continue
        col: list[float] = []
        for k in row_keys:
            b = base_run.get(k)
            v = runs[name].get(k)
            if ratio_keys is not None and k not in ratio_keys:
                col.append(math.nan)
            elif _is_number(b) and _is_number(v):
                bf, vf = float(b), float(v)
                col.append(100.0 * (vf - bf) / abs(bf) if bf != 0.0 else math.nan)
            else:
                col.append(math.nan)
        data[f"{name} vs {baseline} [%]"] = col
    import pandas as pd  # not at import: a run's metrics do not need it

    df = pd.DataFrame(data, index=pd.Index(row_keys, name="metric"), dtype=np.float64)
    return df


def _format_cell(v: object) -> str:
    if isinstance(v, bool | np.bool_):
        text = str(bool(v))
    elif isinstance(v, numbers.Integral):
        text = str(int(v))
    elif isinstance(v, numbers.Real):
        x = float(v)
        if math.isnan(x):
            text = "NaN"
        elif math.isinf(x):
            text = "inf" if x > 0 else "-inf"
        elif x == 0.0 or 1e-4 <= abs(x) < 1e9:
            # 4 significant digits, positional (no exponent) in this range
            text = np.format_float_positional(
                x, precision=4, unique=False, fractional=False, trim="-"
            )
        else:
            text = f"{x:.4g}"
    else:
        text = str(v)
    return text.replace("|", "\\|").replace("\n", " ")


def comparison_markdown(df: pd.DataFrame) -> str:
    """Render a table (e.g. from :func:`comparison_table`) as GitHub-flavoured markdown.

    Written by hand (no optional ``tabulate`` dependency). The first column holds the
    index (header = index name, default ``"metric"``); numbers are shown with 4
    significant digits, NaN as ``NaN``. Returns the table with a trailing newline.
    """
    index_name = str(df.index.name) if df.index.name is not None else "metric"
    header = [index_name] + [str(c) for c in df.columns]
    lines = [
        "| " + " | ".join(_format_cell(h) for h in header) + " |",
        "|" + "|".join([":---"] + ["---:"] * len(df.columns)) + "|",
    ]
    for label, row in zip(df.index, df.itertuples(index=False, name=None), strict=True):
        cells = [_format_cell(label)] + [_format_cell(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
