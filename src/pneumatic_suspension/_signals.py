"""Compiled scalar signals of time: roads, disturbances, the sprung-mass variation.

A :class:`Signal` is a plain tuple that numba compiles over. Every signal gives its
value and its exact time derivative, so a road's velocity is always consistent with
its height (no numerical differentiation inside the simulator).

Kinds (``Signal.kind``) and their parameter vector ``p``:

``ZERO``      0
``CONSTANT``  ``p = [value]``
``SINE``      ``p = [amplitude, angular_frequency (rad/s), phase (rad), offset, t_start (s)]``;
              ``offset + amplitude*sin(w*t + phase)`` for ``t >= t_start`` (``offset`` before)
``BUMP``      ``p = [height, duration (s), t_start (s)]``; one-period ``h/2*(1 - cos(2*pi*tau/D))``
``STEP``      ``p = [height, t_start (s), rise_time (s)]``; a half-cosine rise of ``rise_time``;
              ``rise_time = 0`` is an ideal step whose (Dirac) derivative is taken as 0
``TABLE``     uniform table ``table[:, 0]`` values and ``table[:, 1]`` derivatives at
              ``t0 + i*dt``; linear interpolation of each column; the end values are held
              (derivative 0) outside the table.
``SPATIAL``   a periodic profile over distance driven at constant speed:
              ``p = [speed (m/s), dx (m), lead_in (m), offset (m)]``, ``table[:, 0]``
              heights and ``table[:, 1]`` slopes at ``x_j = j*dx`` (one period, ``M*dx``);
              at ``x = speed*t - offset`` the cubic Hermite interpolant of heights and
              slopes, faded in by ``3s^2 - 2s^3`` (``s = x/lead_in``) over the first
              ``lead_in`` m; the time derivative is ``speed`` times the exact x-derivative.
              ``offset`` is how far the wheel is behind the one that meets ``x = 0`` at
              ``t = 0`` (0: that wheel, the quarter car's): before it reaches ``x = 0`` the
              road under it is flat (0 m) when faded in, and the periodic profile itself
              (``x < 0`` is ``x + M*dx``) when ``lead_in = 0``. Its size is the road's,
              not the run's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from ._compiling import inlined

ZERO = 0
CONSTANT = 1
SINE = 2
BUMP = 3
STEP = 4
TABLE = 5
SPATIAL = 6


class Signal(NamedTuple):
    """A compiled signal of time (see the module docstring for the kinds)."""

    kind: int
    p: tuple[float, float, float, float, float]
    table: npt.NDArray[np.float64]
    t0: float
    dt: float


_EMPTY_TABLE = np.zeros((1, 2))
_NO_PARAMS = (0.0, 0.0, 0.0, 0.0, 0.0)


def _params(*values: float) -> tuple[float, float, float, float, float]:
    """Parameters as a fixed 5-tuple of floats (tuples compile without reference
    counting, unlike arrays, which keeps the hot signal evaluation cheap)."""
    padded = [float(v) for v in values] + [0.0] * (5 - len(values))
    return (padded[0], padded[1], padded[2], padded[3], padded[4])


def zero_signal() -> Signal:
    return Signal(ZERO, _NO_PARAMS, _EMPTY_TABLE, 0.0, 1.0)


def constant_signal(value: float) -> Signal:
    return Signal(CONSTANT, _params(value), _EMPTY_TABLE, 0.0, 1.0)


def sine_signal(
    amplitude: float,
    angular_frequency: float,
    phase: float = 0.0,
    offset: float = 0.0,
    t_start: float = 0.0,
) -> Signal:
    p = _params(amplitude, angular_frequency, phase, offset, t_start)
    return Signal(SINE, p, _EMPTY_TABLE, 0.0, 1.0)


def bump_signal(height: float, duration: float, t_start: float) -> Signal:
    if not duration > 0.0:
        raise ValueError(f"bump duration must be > 0 s, got {duration}")
    return Signal(BUMP, _params(height, duration, t_start), _EMPTY_TABLE, 0.0, 1.0)


def step_signal(height: float, t_start: float, rise_time: float = 0.0) -> Signal:
    if rise_time < 0.0:
        raise ValueError(f"step rise_time must be >= 0 s, got {rise_time}")
    return Signal(STEP, _params(height, t_start, rise_time), _EMPTY_TABLE, 0.0, 1.0)


def table_signal(values: npt.ArrayLike, derivatives: npt.ArrayLike, t0: float, dt: float) -> Signal:
    """A signal tabulated on the uniform grid ``t0 + i*dt`` (values and time derivatives)."""
    v = np.asarray(values, dtype=np.float64)
    d = np.asarray(derivatives, dtype=np.float64)
    if v.ndim != 1 or v.shape != d.shape or v.size < 2:
        raise ValueError("table signal needs two 1-D arrays of equal length >= 2")
    if not dt > 0.0:
        raise ValueError(f"table dt must be > 0, got {dt}")
    table = np.ascontiguousarray(np.stack([v, d], axis=1))
    return Signal(TABLE, _NO_PARAMS, table, float(t0), float(dt))


def spatial_signal(
    heights: npt.ArrayLike,
    slopes: npt.ArrayLike,
    dx: float,
    speed: float,
    lead_in: float,
    offset: float = 0.0,
) -> Signal:
    """A periodic spatial profile (heights in m, slopes dz/dx) on ``j*dx`` driven at
    ``speed`` m/s, faded in over ``lead_in`` m, under a wheel ``offset`` m behind the one
    that meets ``x = 0`` at ``t = 0`` (see the module docstring)."""
    h = np.asarray(heights, dtype=np.float64)
    d = np.asarray(slopes, dtype=np.float64)
    if h.ndim != 1 or h.shape != d.shape or h.size < 2:
        raise ValueError("spatial signal needs two 1-D arrays of equal length >= 2")
    table = np.ascontiguousarray(np.stack([h, d], axis=1))
    return spatial_table_signal(table, dx, speed, lead_in, offset)


def spatial_table_signal(
    table: npt.NDArray[np.float64], dx: float, speed: float, lead_in: float, offset: float = 0.0
) -> Signal:
    """:func:`spatial_signal` of a ready ``(M, 2)`` C-contiguous float64 table (heights,
    slopes), used as it is: not copied (a shared road profile), only read."""
    if table.ndim != 2 or table.shape[1] != 2 or table.shape[0] < 2:
        raise ValueError(f"spatial signal needs an (M >= 2, 2) table, got {table.shape}")
    if table.dtype != np.float64 or not table.flags.c_contiguous:
        raise ValueError("spatial signal table must be C-contiguous float64")
    if not (dx > 0.0 and speed > 0.0 and lead_in >= 0.0 and 0.0 <= offset < math.inf):
        raise ValueError(
            "spatial signal: need dx > 0, speed > 0, lead_in >= 0, finite offset >= 0 "
            f"({dx}, {speed}, {lead_in}, {offset})"
        )
    return Signal(SPATIAL, _params(speed, dx, lead_in, offset), table, 0.0, float(dx))


@inlined
def _spatial_eval(
    table: npt.NDArray[np.float64], dx: float, lead_in: float, x: float
) -> tuple[float, float]:
    """Height and x-slope of the faded periodic Hermite profile at distance x >= 0 (m)."""
    m = table.shape[0]
    pos = x / dx
    jf = math.floor(pos)
    f = pos - jf
    j0 = int(jf) % m
    j1 = (j0 + 1) % m
    h0, s0 = table[j0, 0], table[j0, 1]
    h1, s1 = table[j1, 0], table[j1, 1]
    f2 = f * f
    f3 = f2 * f
    v = (2.0 * f3 - 3.0 * f2 + 1.0) * h0 + (f3 - 2.0 * f2 + f) * dx * s0
    v += (3.0 * f2 - 2.0 * f3) * h1 + (f3 - f2) * dx * s1
    d = (6.0 * f2 - 6.0 * f) * (h0 - h1) / dx
    d += (3.0 * f2 - 4.0 * f + 1.0) * s0 + (3.0 * f2 - 2.0 * f) * s1
    if x < lead_in:
        sl = x / lead_in
        w = sl * sl * (3.0 - 2.0 * sl)
        d = 6.0 * sl * (1.0 - sl) / lead_in * v + w * d
        v = w * v
    return v, d


@inlined
def signal_eval(s: Signal, t: float) -> tuple[float, float]:
    """Value and time derivative of signal ``s`` at time ``t`` (s)."""
    kind = s.kind
    if kind == ZERO:
        return 0.0, 0.0
    p = s.p
    if kind == CONSTANT:
        return p[0], 0.0
    if kind == SINE:
        if t < p[4]:
            return p[3], 0.0
        arg = p[1] * t + p[2]
        return p[3] + p[0] * math.sin(arg), p[0] * p[1] * math.cos(arg)
    if kind == BUMP:
        tau = t - p[2]
        if tau <= 0.0 or tau >= p[1]:
            return 0.0, 0.0
        w = 2.0 * math.pi / p[1]
        return 0.5 * p[0] * (1.0 - math.cos(w * tau)), 0.5 * p[0] * w * math.sin(w * tau)
    if kind == STEP:
        tau = t - p[1]
        if tau < 0.0:
            return 0.0, 0.0
        if p[2] <= 0.0 or tau >= p[2]:
            return p[0], 0.0
        w = math.pi / p[2]
        return 0.5 * p[0] * (1.0 - math.cos(w * tau)), 0.5 * p[0] * w * math.sin(w * tau)
    if kind == SPATIAL:
        speed = p[0]
        # offset 0 (the front wheel): x - 0.0 is x to the bit, so the road is as before
        x = (speed * t if t > 0.0 else 0.0) - p[3]
        if x < 0.0:  # a wheel behind, not yet at x = 0: flat, or the periodic profile
            x = 0.0 if p[2] > 0.0 else x % (s.table.shape[0] * p[1])
        z, slope = _spatial_eval(s.table, p[1], p[2], x)
        return z, speed * slope
    # TABLE
    table = s.table
    n = table.shape[0]
    x = (t - s.t0) / s.dt
    if x <= 0.0:
        return table[0, 0], 0.0 if x < 0.0 else table[0, 1]
    if x >= n - 1:
        return table[n - 1, 0], 0.0 if x > n - 1 else table[n - 1, 1]
    i = int(x)
    f = x - i
    return (
        table[i, 0] + f * (table[i + 1, 0] - table[i, 0]),
        table[i, 1] + f * (table[i + 1, 1] - table[i, 1]),
    )


def evaluate(
    s: Signal, t: npt.ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Vectorised convenience: value and derivative of ``s`` at the times ``t``."""
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    out = _evaluate_many(s, ts)
    return out[:, 0], out[:, 1]


@njit(cache=True)
def _evaluate_many(s: Signal, ts: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    out = np.empty((ts.size, 2))
    for i in range(ts.size):
        v, d = signal_eval(s, ts[i])
        out[i, 0] = v
        out[i, 1] = d
    return out
