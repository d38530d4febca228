"""The metrics the closed loop accumulates at every RK4 step (memory-free), for any
vehicle: what the loop is given (:class:`OnlineMetrics`) and what its accumulators
mean (:func:`online_metrics`).

The vehicle's :class:`~.vehicles.MetricLayout` says which signals the metrics are of (its
comfort accelerations, limit ratios, settling displacements; the commands come from the
loop) and names each metric; their units and meanings are in :mod:`.metric_registry`.
The offline twin, from recorded signals, is :func:`.metrics.compute_metrics`.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from ._compiling import inlined
from .metric_registry import MIN_WINDOW_SAMPLES, WINDOW_NAMES

if TYPE_CHECKING:
    from .scenario import Scenario
    from .vehicles.interface import MetricLayout

FloatArray = npt.NDArray[np.float64]

# the accumulator columns: these four, then 5 per acceleration, 1 per ratio, 2 per
# command, 2 per settling displacement (acc_layout)
ACC_COUNT, ACC_FIRST_T, ACC_LAST_T, ACC_MIN_MARGIN = range(4)
ACC_SUM_A2, ACC_MAX_A, ACC_SUM_AW2, ACC_SUM_AWK2, ACC_SUM_AWK4 = range(5)  # + base
ACC_SUM_U2, ACC_MAX_U = range(2)  # + base
ACC_LAST_VIOLATION, ACC_LAST_VIOLATED = range(2)  # + base
N_HEAD = 4


class OnlineMetrics(NamedTuple):
    """The windows (rows ``(t_start, t_end)``) and what they accumulate into the rows of
    ``acc`` (:func:`acc_layout`); ``sos_paper`` / ``sos_weighted`` (n_acc, n_sections,
    6) the paper's W(s) and the ISO 2631-1 weighting of each comfort acceleration;
    ``n_ratios`` and ``n_settle`` the metric inputs after the accelerations;
    ``settle_band`` (m)."""

    windows: FloatArray
    acc: FloatArray
    sos_paper: FloatArray
    sos_weighted: FloatArray
    n_ratios: int
    n_settle: int
    settle_band: float


def acc_layout(
    n_acc: int, n_ratios: int, n_commands: int, n_settle: int
) -> tuple[int, int, int, int, int]:
    """``(acceleration base, ratio base, command base, settle base, width)`` of the
    accumulator columns."""
    a = N_HEAD
    r = a + 5 * n_acc
    c = r + n_ratios
    s = c + 2 * n_commands
    return a, r, c, s, s + 2 * n_settle


def metric_windows(scenario: Scenario) -> FloatArray:
    """Rows (t_start, t_end) of the windows in :data:`WINDOW_NAMES`."""
    return np.array([[0.0, math.inf], [scenario.metrics.steady_start, math.inf]])


@functools.lru_cache(maxsize=16)  # a run's step dt: a sweep uses one or a few
def weighting_filters(dt: float, rotational: str = "wk") -> tuple[FloatArray, FloatArray]:
    """Discrete SOS of the paper's W(s) and of the ISO 2631-1 weighting ``rotational``
    (``"wk"``, vertical) at the step rate 1/dt (read-only arrays)."""
    from .weighting import weighting_sos

    fs = 1.0 / dt
    out = (
        np.ascontiguousarray(weighting_sos("paper", fs), dtype=np.float64),
        np.ascontiguousarray(weighting_sos(rotational, fs), dtype=np.float64),  # type: ignore[arg-type]
    )
    for a in out:
        a.flags.writeable = False
    return out


def _stacked(filters: list[FloatArray]) -> FloatArray:
    """Sections of several filters (n, sections, 6), padded with pass-through sections
    (b = [1, 0, 0], a = [1, 0, 0]: exactly the input) to the longest."""
    n = max(f.shape[0] for f in filters)
    out = np.zeros((len(filters), n, 6))
    out[:, :, 0] = 1.0
    out[:, :, 3] = 1.0
    for i, f in enumerate(filters):
        out[i, : f.shape[0]] = f
    return out


def build_online_metrics(
    scenario: Scenario, layout: MetricLayout, n_commands: int
) -> OnlineMetrics:
    """The loop's :class:`OnlineMetrics` for a run of ``scenario`` with the vehicle's
    metric ``layout`` and ``n_commands`` actuators."""
    windows = metric_windows(scenario)
    width = acc_layout(
        len(layout.accelerations), len(layout.ratios), n_commands, len(layout.settle)
    )
    acc = np.zeros((windows.shape[0], width[-1]))
    acc[:, ACC_MIN_MARGIN] = math.inf
    base_s = width[3]
    for i in range(len(layout.settle)):
        acc[:, base_s + 2 * i + ACC_LAST_VIOLATION] = -math.inf
    dt = scenario.simulation.dt
    pairs = [weighting_filters(dt, rot) for _, rot in layout.accelerations]
    return OnlineMetrics(
        windows,
        acc,
        _stacked([p[0] for p in pairs]),
        _stacked([p[1] for p in pairs]),
        len(layout.ratios),
        len(layout.settle),
        float(scenario.metrics.settling_band),
    )


def per_g(angle: float, acceleration: float, gravity: float) -> float:
    """The largest angle (rad) per the largest acceleration (m/s^2), in deg per g (NaN
    without an acceleration)."""
    if not acceleration > 0.0:
        return math.nan
    return float(math.degrees(angle) / (acceleration / gravity))


def online_metrics(
    acc: FloatArray, layout: MetricLayout, n_commands: int, dt: float
) -> dict[str, dict[str, float]]:
    """The metrics of each window (:data:`WINDOW_NAMES`) from the loop's accumulators,
    named and ordered as ``layout.names``; a window with fewer than
    ``MIN_WINDOW_SAMPLES`` steps has only its ``n_samples``."""
    base_a, base_r, base_c, base_s, _ = acc_layout(
        len(layout.accelerations), len(layout.ratios), n_commands, len(layout.settle)
    )
    out: dict[str, dict[str, float]] = {}
    for w, name in enumerate(WINDOW_NAMES[: acc.shape[0]]):
        r = acc[w]
        n = r[ACC_COUNT]
        if n < MIN_WINDOW_SAMPLES:  # nothing to average: no numbers, only the count
            out[name] = {"n_samples": n}
            continue

        def value(stat: str, i: int, r: FloatArray = r, n: float = n) -> float:
            a = base_a + 5 * i
            if stat == "rms":
                return math.sqrt(r[a + ACC_SUM_A2] / n)
            if stat == "peak":
                return float(r[a + ACC_MAX_A])
            if stat == "rms_paper":
                return math.sqrt(r[a + ACC_SUM_AW2] / n)
            if stat == "rms_weighted":
                return math.sqrt(r[a + ACC_SUM_AWK2] / n)
            if stat == "vdv":
                return float((r[a + ACC_SUM_AWK4] * dt) ** 0.25)
            if stat == "max_abs":
                return float(r[base_r + i])
            if stat == "within_limit":
                return float(r[base_r + i] < 1.0)
            if stat == "over_limit":
                return float(r[base_r + i] >= 1.0)
            if stat == "rms_command":
                return math.sqrt(r[base_c + 2 * i + ACC_SUM_U2] / n)
            if stat == "max_abs_command":
                return float(r[base_c + 2 * i + ACC_MAX_U])
            if stat == "settling_time":
                s = base_s + 2 * i
                if r[s + ACC_LAST_VIOLATED]:
                    return math.nan
                if r[s + ACC_LAST_VIOLATION] < r[ACC_FIRST_T]:
                    return float(r[ACC_FIRST_T])
                return float(r[s + ACC_LAST_VIOLATION] + dt)
            if stat == "min_margin":
                return float(r[ACC_MIN_MARGIN])
            if stat == "window_start":
                return float(r[ACC_FIRST_T])
            if stat == "window_end":
                return float(r[ACC_LAST_T])
            if stat == "n_samples":
                return float(n)
            raise ValueError(f"metric layout: unknown statistic {stat!r}")

        def pooled(stat: str, i: int | tuple[int, ...], r: FloatArray = r, n: float = n) -> float:
            if isinstance(i, int):
                return value(stat, i)
            if stat in ("max_abs", "max_abs_command", "peak"):
                return max(value(stat, j) for j in i)
            if stat == "within_limit":
                return float(all(value(stat, j) for j in i))
            if stat == "rms_command":
                return math.sqrt(sum(r[base_c + 2 * j + ACC_SUM_U2] for j in i) / (n * len(i)))
            if stat == "vtv":
                k = layout.total_factors
                return math.sqrt(sum((k[j] * value("rms_weighted", j)) ** 2 for j in i))
            if stat == "per_g":
                return per_g(r[base_r + i[0]], r[base_r + i[1]], layout.gravity)
            raise ValueError(f"metric layout: statistic {stat!r} of several signals")

        out[name] = {key: pooled(stat, i) for key, stat, i in layout.names}
    return out


# What the closed loop (:mod:`._core`) calls at every step: the filters and the sums.


@inlined
def sos_step(sos: FloatArray, zi: FloatArray, x: float) -> float:
    """One sample through second-order sections (transposed direct form II, as
    ``scipy.signal.sosfilt``). ``sos`` (n, 6) with a0 = 1, ``zi`` (n, 2) updated."""
    for s in range(sos.shape[0]):
        y = sos[s, 0] * x + zi[s, 0]
        zi[s, 0] = sos[s, 1] * x - sos[s, 4] * y + zi[s, 1]
        zi[s, 1] = sos[s, 2] * x - sos[s, 5] * y
        x = y
    return x


@inlined
def accumulate(
    metrics: OnlineMetrics,
    t: float,
    m: FloatArray,
    weighted: FloatArray,
    u: FloatArray,
    margin: float,
) -> None:
    """Add the step at t to every window that holds it: the metric inputs ``m``, their
    weighted accelerations ``weighted`` (n_acc, 2) and the commands ``u``."""
    n_a = weighted.shape[0]
    n_r = metrics.n_ratios
    n_c = u.shape[0]
    n_s = metrics.n_settle
    if n_a == 1 and n_r == 2 and n_c == 1 and n_s == 1:
        # one corner: the same code with the counts as constants, which the compiler
        # unrolls (a quarter car's loop runs a tenth faster)
        _accumulate_windows(metrics, t, m, weighted, u, margin, 1, 2, 1, 1)
    else:
        _accumulate_windows(metrics, t, m, weighted, u, margin, n_a, n_r, n_c, n_s)


@inlined
def _accumulate_windows(
    metrics: OnlineMetrics,
    t: float,
    m: FloatArray,
    weighted: FloatArray,
    u: FloatArray,
    margin: float,
    n_a: int,
    n_r: int,
    n_c: int,
    n_s: int,
) -> None:
    """:func:`accumulate` for ``n_a`` accelerations, ``n_r`` ratios, ``n_c`` commands
    and ``n_s`` settling displacements."""
    acc = metrics.acc
    windows = metrics.windows
    base_r = N_HEAD + 5 * n_a
    base_c = base_r + n_r
    base_s = base_c + 2 * n_c
    band = metrics.settle_band
    for w in range(windows.shape[0]):
        if t < windows[w, 0] or t > windows[w, 1]:
            continue
        r = acc[w]
        if r[ACC_COUNT] == 0.0:
            r[ACC_FIRST_T] = t
        r[ACC_COUNT] += 1.0
        for i in range(n_a):
            b = N_HEAD + 5 * i
            a = m[i]
            aw = weighted[i, 0]
            awk = weighted[i, 1]
            r[b + ACC_SUM_A2] += a * a
            r[b + ACC_MAX_A] = max(r[b + ACC_MAX_A], abs(a))
            r[b + ACC_SUM_AW2] += aw * aw
            r[b + ACC_SUM_AWK2] += awk * awk
            r[b + ACC_SUM_AWK4] += awk * awk * awk * awk
        for i in range(n_r):
            r[base_r + i] = max(r[base_r + i], abs(m[n_a + i]))
        for i in range(n_c):
            b = base_c + 2 * i
            r[b + ACC_SUM_U2] += u[i] * u[i]
            r[b + ACC_MAX_U] = max(r[b + ACC_MAX_U], abs(u[i]))
        for i in range(n_s):
            b = base_s + 2 * i
            if abs(m[n_a + n_r + i]) > band:
                r[b + ACC_LAST_VIOLATION] = t
                r[b + ACC_LAST_VIOLATED] = 1.0
            else:
                r[b + ACC_LAST_VIOLATED] = 0.0
        r[ACC_LAST_T] = t
        r[ACC_MIN_MARGIN] = min(r[ACC_MIN_MARGIN], margin)
