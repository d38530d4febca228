"""The ISO 8608 random road: a spatial profile of a road class, synthesised once per
process and shared (:data:`PROFILE_CACHE`), driven at a constant speed; a left and a
right track of a chosen coherence under a vehicle with wheels on both sides."""

from __future__ import annotations

import functools
import math
import sys
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable
from typing import Literal

import numpy as np
import numpy.typing as npt
from numpy.fft import irfft
from pydantic import Field, ValidationInfo, field_validator, model_validator

from .._signals import Signal, evaluate, spatial_signal, spatial_table_signal
from ..series import check_run, time_grid
from .tracks import BOGSJO_RHO, Coherence, RoadSpec, WheelLayout, coherence, coherent_track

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


def _profile_cache() -> ProfileCache:
    """The cache in use: ``pneumatic_suspension.roads.PROFILE_CACHE``, looked up at each
    use, so that replacing it there (another budget, a test's own) takes effect."""
    package = sys.modules.get(__package__ or "")
    cache = getattr(package, "PROFILE_CACHE", PROFILE_CACHE)
    return cache if isinstance(cache, ProfileCache) else PROFILE_CACHE


class ISO8608Road(RoadSpec):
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

    Under several wheels (:meth:`wheel_signals`): a wheel ``d`` m behind the front ones
    is at ``x = speed*t - d`` on the same profile (flat before it reaches the faded-in
    start; with ``lead_in = 0`` on the periodic profile's end). A vehicle with wheels on
    both sides runs on two tracks ``B`` m apart (``B`` from its wheels,
    :mod:`.tracks`): the left track is the one-track profile above (the quarter car's
    road of the same fields), the right one has per spectral line
    ``R_k = gamma(n_k) L_k + sqrt(1 - gamma(n_k)^2) N_k`` with ``N_k`` of the left's
    amplitude and phases drawn from the same generator after the left's
    (:func:`.tracks.coherent_track`); ``gamma`` is the ``coherence`` model
    (:func:`.tracks.coherence`: ``"isotropic"`` from the PSD alone, or ``"bogsjo"``,
    ``exp(-coherence_rho B n)``). Both tracks have the PSD ``Gd`` (the right one in
    expectation) and the pair the coherence ``gamma``; both are cached.
    """

    omitted_at_default = ("coherence", "coherence_rho")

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
    coherence: Coherence = Field(
        default="isotropic",
        description=(
            "coherence of the left and right tracks: 'isotropic' (Dodds & Robson 1973, "
            "Kamash & Robson 1978: fixed by the PSD) or 'bogsjo' (Bogsjo 2008: "
            "exp(-coherence_rho B n), B the track width in m, n in cycles/m)"
        ),
    )
    coherence_rho: float = Field(
        default=BOGSJO_RHO,
        gt=0.0,
        le=50.0,
        description="rho of the 'bogsjo' coherence exp(-rho B n) (1; median of Bogsjo's fits)",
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
        rng = np.random.default_rng(self.seed)
        phases = rng.uniform(0.0, _TWO_PI, size=idx.size)
        amplitudes = np.sqrt(2.0 * self.gd(n[idx]) / self.length)
        # irfft(X)[j] = (1/M) sum_k 2 Re(X_k e^{j 2 pi k j / M}) for 0 < k < M/2.
        return self._tabulate(0.5 * m * amplitudes * np.exp(1j * phases))

    def _tabulate(self, lines: npt.NDArray[np.complex128]) -> tuple[FloatArray, float]:
        """The ``(M, 2)`` table of heights and slopes of the spectral ``lines`` (at the
        generated frequencies, irfft-scaled) and its ``dx`` (m)."""
        m, idx, _, slope_factor = _spectral_grid(self.length, self.n_min, self.n_max)
        spectrum = np.zeros(m // 2 + 1, dtype=np.complex128)
        spectrum[idx] = lines
        table = np.empty((m, 2))
        irfft(spectrum, m, out=table[:, 0])  # heights h
        irfft(spectrum * slope_factor, m, out=table[:, 1])  # slopes dh/dx
        return table, self.length / m

    def coherence_of(self, n: npt.ArrayLike, track_width: float) -> FloatArray:
        """The model coherence ``gamma`` (1) of the two tracks ``track_width`` m apart at
        spatial frequencies ``n`` (cycles/m): :func:`.tracks.coherence` of the fields."""
        return coherence(self.coherence, n, track_width, self.waviness, self.coherence_rho)

    def _synthesise_right(self, track_width: float) -> tuple[FloatArray, float]:
        """The right track's table (:meth:`_synthesise`'s, for the track of coherence
        ``gamma`` with the left one ``track_width`` m away)."""
        m, idx, n, _ = _spectral_grid(self.length, self.n_min, self.n_max)
        rng = np.random.default_rng(self.seed)
        left = np.exp(1j * rng.uniform(0.0, _TWO_PI, size=idx.size))  # the left's phases
        independent = np.exp(1j * rng.uniform(0.0, _TWO_PI, size=idx.size))  # then N's
        amplitudes = np.sqrt(2.0 * self.gd(n[idx]) / self.length)
        lines = coherent_track(left, independent, self.coherence_of(n[idx], track_width))
        return self._tabulate(0.5 * m * amplitudes * lines)

    def _right_table(self, track_width: float) -> tuple[FloatArray, float]:
        """The right track's table from :data:`PROFILE_CACHE` (the left's key, the
        coherence model and the track width)."""
        rho = self.coherence_rho if self.coherence == "bogsjo" else None
        key = (*self.profile_key(), "right", self.coherence, rho, float(track_width))
        return _profile_cache().get(key, lambda: self._synthesise_right(track_width))

    def _table(self) -> tuple[FloatArray, float]:
        """The profile's ``(M, 2)`` table of heights and slopes and its ``dx`` (m), from
        :data:`PROFILE_CACHE` (synthesised once per :meth:`profile_key`; shared, never
        written: the compiled evaluator only reads it)."""
        return _profile_cache().get(self.profile_key(), self._synthesise)

    def track_heights(self, track_width: float) -> tuple[FloatArray, FloatArray, float]:
        """The unfaded left and right tracks ``track_width`` m apart on their grid:
        ``(h_left, h_right, dx)``, shapes ``(M,)``, m, m, m (copies; ``h_left`` is
        :meth:`heights`' ``h``)."""
        left, dx = self._table()
        right, _ = self._right_table(track_width)
        return left[:, 0].copy(), right[:, 0].copy(), dx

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
        self._check_run(duration, dt)
        table, dx = self._table()
        return spatial_table_signal(table, dx, self.speed, self.lead_in)

    def _check_run(self, duration: float, dt: float) -> None:
        check_run(duration, dt)
        distance = self.speed * duration
        if distance > self.length:
            warnings.warn(
                f"the ISO 8608 road ({self.length:g} m long) repeats: this run drives "
                f"{distance:.0f} m; raise road.length for a road that does not repeat",
                stacklevel=3,
            )

    def check_layout(self, layout: WheelLayout) -> None:
        """Wheels on both sides need every wheel on a side (none at y = 0)."""
        layout.side_tracks(f"road.type = {self.type!r} under this vehicle")

    def wheel_signals(self, layout: WheelLayout, duration: float, dt: float) -> tuple[Signal, ...]:
        """The profile under each wheel, ``behind`` m late: the left and right tracks for
        a vehicle with wheels on both sides, the one track otherwise (class docstring)."""
        self.check_layout(layout)
        self._check_run(duration, dt)
        left = self._table()
        width = layout.track_width
        right = left if width is None else self._right_table(width)
        tables = {"left": left, "right": right, "centre": left}
        return tuple(
            spatial_table_signal(
                tables[w.track][0], tables[w.track][1], self.speed, self.lead_in, w.behind
            )
            for w in layout.wheels
        )
