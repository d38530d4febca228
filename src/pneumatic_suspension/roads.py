"""Road profiles as validated, serialisable specifications.

Every road is a frozen pydantic model with a literal ``type`` discriminator and a method
``build(duration, dt) -> Signal`` that returns the compiled road signal for a run of
``duration`` seconds integrated with the fixed step ``dt`` seconds. The signal gives the
road height ``z_r`` (m, positive up) and its exact time derivative ``z_r_dot`` (m/s): the
velocity is always the derivative of the height that is returned, never an independent
approximation.

Closed-form roads (:class:`ZeroRoad`, :class:`SineRoad`, :class:`BumpRoad`,
:class:`StepRoad`) are evaluated analytically by the compiled evaluator at any time.
The ISO 8608 road (:class:`ISO8608Road`) is a spatial profile the compiled evaluator
interpolates at ``x = speed*t`` (memory: the road's length, not the run's). A measured profile
(:class:`ProfileRoad`) is sampled on the grid ``t_i = i*dt/2``
(:func:`~pneumatic_suspension.series.time_grid`), i.e. exactly at the RK4 stage times
``t_k``, ``t_k + dt/2``, ``t_k + dt``, so the simulator sees the tabulated values
themselves, not interpolants, up to one point past the end of its data or of the run;
after the end of the table the last height is held with zero velocity.

:data:`Road` is the discriminated union to embed in a bigger scenario model::

    class Scenario(BaseModel):
        road: Road = SineRoad()

The spec base class and the tabulation helpers it shares with
:mod:`pneumatic_suspension.disturbances` live in :mod:`pneumatic_suspension.series`.
"""

from __future__ import annotations

import functools
import math
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt
from numpy.fft import irfft
from pydantic import Field, ValidationInfo, field_validator, model_validator

from pneumatic_suspension._signals import (
    Signal,
    bump_signal,
    evaluate,
    sine_signal,
    spatial_signal,
    spatial_table_signal,
    step_signal,
    zero_signal,
)
from pneumatic_suspension.series import SignalSpec, check_run, load_series, spline_signal, time_grid

__all__ = [
    "ISO8608_GD0",
    "BumpRoad",
    "ISO8608Road",
    "ProfileRoad",
    "Road",
    "SineRoad",
    "StepRoad",
    "ZeroRoad",
]

FloatArray = npt.NDArray[np.float64]

#: ISO 8608 geometric-mean displacement PSD ``Gd(n0)`` (m^3) of each road class at the
#: reference spatial frequency ``n0 = 0.1`` cycles/m.
ISO8608_GD0: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}

_MAX_ROAD_POINTS = 2**24  # spatial grid points of an ISO 8608 road
_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------------------
# Closed-form roads
# ---------------------------------------------------------------------------------------


class ZeroRoad(SignalSpec):
    """A flat road, ``z_r = 0`` m and ``z_r_dot = 0`` m/s at every time.

    The road of an equilibrium: a scenario with it and no disturbances stays at rest
    from the rest state (``adapters.python_control.equilibrium``), and the road inputs of
    the python-control systems start from it.
    """

    type: Literal["zero"] = "zero"

    def build(self, duration: float, dt: float) -> Signal:
        """The zero signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return zero_signal()


class SineRoad(SignalSpec):
    """Harmonic road ``z_r(t) = amplitude * sin(2*pi*frequency*t + phase)`` (m).

    The defaults are the paper's road ``z_r = 0.02 sin(4 pi t)``. Velocity
    ``z_r_dot = 2*pi*frequency*amplitude*cos(2*pi*frequency*t + phase)`` (m/s).
    """

    type: Literal["sine"] = "sine"
    amplitude: float = Field(default=0.02, gt=0.0, le=1.0, description="height amplitude (m)")
    frequency: float = Field(default=2.0, gt=0.0, le=100.0, description="temporal frequency (Hz)")
    phase: float = Field(
        default=0.0, ge=-_TWO_PI, le=_TWO_PI, description="phase at t = 0 (rad), in [-2 pi, 2 pi]"
    )

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form sine signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return sine_signal(self.amplitude, _TWO_PI * self.frequency, self.phase, 0.0, 0.0)


class BumpRoad(SignalSpec):
    """One ``1 - cos`` bump (or pothole) of ``length`` m driven over at ``speed`` m/s.

    With ``D = length/speed`` (s) and ``tau = t - start_time``:
    ``z_r = height/2 * (1 - cos(2*pi*tau/D))`` for ``0 < tau < D`` and 0 otherwise (m);
    the velocity is its exact derivative ``height*pi/D * sin(2*pi*tau/D)`` (m/s).
    A negative ``height`` is a pothole.
    """

    type: Literal["bump"] = "bump"
    height: float = Field(
        default=0.05, ge=-0.5, le=0.5, description="peak height (m), nonzero; < 0 for a pothole"
    )
    length: float = Field(
        default=5.0, gt=0.0, le=100.0, description="bump length along the road (m)"
    )
    speed: float = Field(default=10.0, gt=0.0, le=60.0, description="vehicle speed (m/s)")
    start_time: float = Field(
        default=0.5, ge=0.0, le=1.0e5, description="time the wheel reaches the bump (s)"
    )

    @field_validator("height")
    @classmethod
    def _nonzero_height(cls, v: float) -> float:
        if v == 0.0:
            raise ValueError("height must be nonzero (m): > 0 for a bump, < 0 for a pothole")
        return v

    @property
    def bump_duration(self) -> float:
        """Time the wheel spends on the bump, ``length/speed`` (s)."""
        return self.length / self.speed

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form bump signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return bump_signal(self.height, self.bump_duration, self.start_time)


class StepRoad(SignalSpec):
    """A step of ``height`` m at ``start_time`` s, optionally smoothed.

    With ``tau = t - start_time``: 0 before the step; for ``rise_time > 0`` a half-cosine
    rise ``height/2 * (1 - cos(pi*tau/rise_time))`` over ``0 <= tau < rise_time`` with its
    exact derivative; ``height`` afterwards. ``rise_time = 0`` is an ideal step whose
    (Dirac) derivative is taken as 0: the road velocity is 0 everywhere, so the tire
    damping term sees no impulse.
    """

    type: Literal["step"] = "step"
    height: float = Field(
        default=0.05, ge=-0.5, le=0.5, description="step height (m), < 0 steps down"
    )
    start_time: float = Field(default=0.5, ge=0.0, le=1.0e5, description="start of the step (s)")
    rise_time: float = Field(
        default=0.0, ge=0.0, le=100.0, description="half-cosine rise time (s); 0 = ideal step"
    )

    def build(self, duration: float, dt: float) -> Signal:
        """Closed-form step signal (``duration``, ``dt`` in s are only validated)."""
        check_run(duration, dt)
        return step_signal(self.height, self.start_time, self.rise_time)


# ---------------------------------------------------------------------------------------
# ISO 8608 random road
# ---------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=16)
def _spectral_grid(
    length: float, n_min: float, n_max: float
) -> tuple[int, npt.NDArray[np.intp], FloatArray, npt.NDArray[np.complex128]]:
    """For a road of ``length`` m generated in ``[n_min, n_max]`` cycles/m: the grid size
    ``M``, the indices ``k`` of the generated frequencies, all frequencies ``k/length``
    (cycles/m, ``k = 0..M/2``) and the slope factor ``2 pi i k/length`` (the x-derivative
    of ``e^{2 pi i n x}``). Read-only arrays, shared by the roads of that grid."""
    from scipy.fft import next_fast_len  # here: scipy.fft takes 0.3 s to import

    m = int(next_fast_len(math.ceil(8.0 * n_max * length), real=True))
    k = np.arange(m // 2 + 1)
    n = k / length
    sel = (k > 0) & (n >= n_min) & (n <= n_max)
    if m % 2 == 0:
        sel[-1] = False  # the Nyquist bin cannot carry an arbitrary phase
    idx = np.flatnonzero(sel)
    slope_factor = np.asarray(1j * _TWO_PI * n, dtype=np.complex128)
    for a in (idx, n, slope_factor):
        a.flags.writeable = False
    return m, idx, n, slope_factor


class ProfileCache:
    """A thread-safe LRU cache of road profiles, bounded by the bytes it holds.

    ``get(key, make)`` returns the cached ``(table, dx)`` or stores ``make()``; the least
    recently used entries are dropped while the tables exceed ``max_bytes`` (an entry
    larger than the budget is returned but not kept). A sweep over speeds, masses or
    controllers on a few roads synthesises each road once (the FFT of a 2 km road costs
    more than a short run): threads asking for a road another thread is synthesising
    wait for it instead of synthesising it again. The heights are those of a fresh
    synthesis, bit for bit.
    """

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = int(max_bytes)
        self._entries: OrderedDict[tuple[object, ...], tuple[FloatArray, float]] = OrderedDict()
        self._making: dict[tuple[object, ...], threading.Event] = {}  # being synthesised
        self._lock = threading.Lock()
        self.nbytes = 0

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
            self.nbytes = 0

    def _hit(self, key: tuple[object, ...]) -> tuple[FloatArray, float] | None:
        hit = self._entries.get(key)  # under self._lock
        if hit is not None:
            self._entries.move_to_end(key)
        return hit

    def get(
        self, key: tuple[object, ...], make: Callable[[], tuple[FloatArray, float]]
    ) -> tuple[FloatArray, float]:
        with self._lock:
            hit = self._hit(key)
            if hit is not None:
                return hit
            making = self._making.get(key)
            if making is None:
                making = self._making[key] = threading.Event()
                mine = True
            else:
                mine = False
        if not mine:  # another thread synthesises this road: wait for it
            making.wait()
            with self._lock:
                hit = self._hit(key)
            # not kept (larger than the budget) or its synthesis failed: ask again
            return hit if hit is not None else self.get(key, make)
        try:
            value = make()  # outside the lock: threads synthesise different roads at once
            size = value[0].nbytes
            with self._lock:
                if key not in self._entries and size <= self.max_bytes:
                    self._entries[key] = value
                    self.nbytes += size
                    while self.nbytes > self.max_bytes:
                        _, (old, _) = self._entries.popitem(last=False)
                        self.nbytes -= old.nbytes
                return self._entries.get(key, value)
        finally:
            with self._lock:
                del self._making[key]
            making.set()


PROFILE_CACHE = ProfileCache(max_bytes=64 * 2**20)
"""The ISO 8608 profiles of this process (64 MiB: 25 roads of the default 2 km)."""


class ISO8608Road(SignalSpec):
    """Random road of an ISO 8608 class driven at constant ``speed``.

    Target one-sided displacement PSD over spatial frequency ``n`` (cycles/m):
    ``Gd(n) = Gd(n0) * (n/n0)**(-waviness)`` (m^3), ``Gd(n0) = ISO8608_GD0[road_class]``
    (the class geometric mean), band-limited to ``n_min <= n <= n_max``.

    The road is a *spatial* profile fixed by its fields other than ``speed`` (class,
    seed, band, ``length``, ``lead_in``): the same seed gives the same road whatever the
    speed, the run length or the step, so a speed sweep drives one road at several
    speeds. Generation (:meth:`heights`), harmonic superposition on an inverse-real-FFT
    grid of the road's ``length`` L: ``h(x) = sum_k A_k cos(2*pi*n_k*x + phi_k)`` with
    ``n_k = k/L`` in ``[n_min, n_max]``, deterministic amplitudes ``A_k = sqrt(2*Gd(n_k)/L)``
    and phases ``phi_k`` uniform on ``[0, 2*pi)`` drawn (in increasing ``k``) from
    ``np.random.default_rng(seed)``. Heights and slopes are computed with
    ``numpy.fft.irfft`` on ``M = next_fast_len(8*n_max*L)`` points (spacing
    ``dx = L/M <= 1/(8*n_max)``), both exact sums of cosines there; between the points the
    profile is the cubic Hermite interpolant of those heights and slopes (relative error
    about 1e-3 at ``n_max``, far less below). The profile is periodic: it repeats after
    ``length`` m (a warning says so when a run drives further).

    ``lead_in`` (m): the profile is faded in by ``w(x) = 3s^2 - 2s^3``, ``s = x/lead_in``,
    so the road starts at height 0 with slope 0 under the wheel at rest in its static
    equilibrium (no step into the tire at ``t = 0``); ``lead_in = 0`` starts wherever the
    phases put it.

    Time signal (:meth:`build`, kind ``SPATIAL``): ``z_r(t) = w h`` at ``x = speed*t``,
    ``z_r_dot = speed * d(w h)/dx``, the exact derivative of the height, evaluated by the
    compiled simulator at every RK4 stage; its memory is the road's, not the run's.
    """

    type: Literal["iso8608"] = "iso8608"
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = Field(
        default="C", description="ISO 8608 road class letter A (best) .. H (worst)"
    )
    speed: float = Field(default=20.0, gt=0.0, le=60.0, description="vehicle speed (m/s)")
    seed: int = Field(
        default=0, ge=0, description="seed of numpy.random.default_rng for the phases"
    )
    n0: float = Field(
        default=0.1, gt=0.0, le=10.0, description="reference spatial frequency of Gd(n0) (cycles/m)"
    )
    waviness: float = Field(
        default=2.0, gt=0.0, le=5.0, description="PSD exponent w of Gd(n) = Gd(n0) (n/n0)^-w (1)"
    )
    n_min: float = Field(
        default=0.01, gt=0.0, le=100.0, description="lowest generated spatial frequency (cycles/m)"
    )
    n_max: float = Field(
        default=10.0, gt=0.0, le=100.0, description="highest generated spatial frequency (cycles/m)"
    )
    length: float = Field(
        default=2000.0,
        gt=0.0,
        le=1.0e5,
        description="road length (m); the profile repeats after it",
    )
    lead_in: float = Field(
        default=5.0, ge=0.0, le=1000.0, description="fade-in distance from height 0 (m)"
    )

    @field_validator("n_max")
    @classmethod
    def _band_order(cls, v: float, info: ValidationInfo) -> float:
        n_min = info.data.get("n_min")
        if n_min is not None and not v > n_min:
            raise ValueError(f"n_max ({v} cycles/m) must be > n_min ({n_min} cycles/m)")
        return v

    @model_validator(mode="after")
    def _grid(self) -> ISO8608Road:
        points = 8.0 * self.n_max * self.length
        if points > _MAX_ROAD_POINTS:
            raise ValueError(
                f"length * n_max = {self.length * self.n_max:.4g} needs {points:.3g} grid "
                f"points, more than {_MAX_ROAD_POINTS}; shorten length or lower n_max"
            )
        if self._band()[1].size == 0:
            raise ValueError(
                f"length = {self.length} m holds no spatial frequency k/length in [n_min, "
                f"n_max] = [{self.n_min}, {self.n_max}] cycles/m; make the road longer"
            )
        return self

    @property
    def gd0(self) -> float:
        """``Gd(n0)`` of the road class (m^3)."""
        return ISO8608_GD0[self.road_class]

    def gd(self, n: npt.ArrayLike) -> FloatArray:
        """Target one-sided displacement PSD ``Gd(n)`` (m^3) at spatial frequencies ``n``.

        ``n`` (cycles/m, > 0) may be a scalar or an array; the result has its shape. This
        is the ISO 8608 law for every ``n``; the generated road only has content in
        ``[n_min, n_max]``.
        """
        n_arr = np.asarray(n, dtype=np.float64)
        return np.asarray(self.gd0 * (n_arr / self.n0) ** (-self.waviness), dtype=np.float64)

    def _band(self) -> tuple[int, npt.NDArray[np.intp]]:
        """The grid size ``M`` and the indices ``k`` of the generated frequencies
        ``k/length`` in ``[n_min, n_max]`` (one rule for the validation and the road)."""
        m, idx, _, _ = _spectral_grid(self.length, self.n_min, self.n_max)
        return m, idx

    def profile_key(self) -> tuple[object, ...]:
        """The fields the spatial profile depends on (not ``speed``, not ``lead_in``:
        the evaluator drives the profile and fades it in)."""
        return (
            self.road_class, self.seed, self.n0, self.waviness, self.n_min, self.n_max,
            self.length,
        )  # fmt: skip

    def _synthesise(self) -> tuple[FloatArray, float]:
        """The ``(M, 2)`` table of heights and slopes (the two inverse FFTs written into
        its columns) and its ``dx`` (m)."""
        m, idx, n, slope_factor = _spectral_grid(self.length, self.n_min, self.n_max)
        dx = self.length / m
        rng = np.random.default_rng(self.seed)
        phases = rng.uniform(0.0, _TWO_PI, size=idx.size)
        amplitudes = np.sqrt(2.0 * self.gd(n[idx]) / self.length)
        spectrum = np.zeros(m // 2 + 1, dtype=np.complex128)
        # irfft(X)[j] = (1/M) sum_k 2 Re(X_k e^{j 2 pi k j / M}) for 0 < k < M/2.
        spectrum[idx] = 0.5 * m * amplitudes * np.exp(1j * phases)
        table = np.empty((m, 2))
        irfft(spectrum, m, out=table[:, 0])  # heights h
        irfft(spectrum * slope_factor, m, out=table[:, 1])  # slopes dh/dx
        return table, dx

    def _table(self) -> tuple[FloatArray, float]:
        """The profile's ``(M, 2)`` table of heights and slopes and its ``dx`` (m), from
        :data:`PROFILE_CACHE` (synthesised once per :meth:`profile_key`; shared, never
        written: the compiled evaluator only reads it)."""
        return PROFILE_CACHE.get(self.profile_key(), self._synthesise)

    def heights(self) -> tuple[FloatArray, FloatArray, float]:
        """The unfaded profile on its grid: ``(h, dh/dx, dx)``, shapes ``(M,)``, m, 1, m.

        ``h[j]`` is the height at ``x = j*dx`` (one period, ``M*dx = length``). Copies
        (the shared table of :data:`PROFILE_CACHE` is not handed out).
        """
        table, dx = self._table()
        return table[:, 0].copy(), table[:, 1].copy(), dx

    def at_distance(self, x: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Height (m) and slope dz/dx (1) of the faded-in road at distances ``x`` (m, >= 0).

        ``x`` may have any shape; both results have its shape. The same compiled
        evaluator as the simulator's (the road driven at 1 m/s).
        """
        xa = np.asarray(x, dtype=np.float64)
        h, slope, dx = self.heights()
        z, dz = evaluate(spatial_signal(h, slope, dx, 1.0, self.lead_in), xa.ravel())
        return z.reshape(xa.shape), dz.reshape(xa.shape)

    def profile(self, duration: float, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The road along a run ``(t, z, z_dot)``: times (s), heights (m), velocities (m/s).

        All three have shape ``(N,)``, ``N = ceil(duration/(dt/2)) + 2``, ``t_i = i*dt/2``
        (the RK4 stage times plus one guard point), evaluated from :meth:`build`.
        """
        t, _ = time_grid(duration, dt)
        z, z_dot = evaluate(self.build(duration, dt), t)
        return t, z, z_dot

    def build(self, duration: float, dt: float) -> Signal:
        """The compiled road: the spatial profile driven at ``speed`` (kind ``SPATIAL``).

        Its memory is the road's (``M`` points), whatever the run's ``duration`` (s);
        ``dt`` (s) is only validated. Warns if the run drives past ``length``.
        """
        check_run(duration, dt)
        distance = self.speed * duration
        if distance > self.length:
            warnings.warn(
                f"the ISO 8608 road ({self.length:g} m long) repeats: this run drives "
                f"{distance:.0f} m; raise road.length for a road that does not repeat",
                stacklevel=2,
            )
        table, dx = self._table()
        return spatial_table_signal(table, dx, self.speed, self.lead_in)


# ---------------------------------------------------------------------------------------
# Measured profile
# ---------------------------------------------------------------------------------------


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


Road = Annotated[
    ZeroRoad | SineRoad | BumpRoad | StepRoad | ISO8608Road | ProfileRoad,
    Field(discriminator="type"),
]
"""Any road specification, discriminated by its ``type`` field."""
