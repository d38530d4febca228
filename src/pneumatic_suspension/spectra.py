"""The power spectral density of the body acceleration, and its figure with the ISO
2631-1 Wk weighting drawn over it (the single run's ``spectrum.png``, the ``compare``
page).

:func:`acceleration_psd` is Welch's estimate (:func:`scipy.signal.welch`: Hann window,
50 % overlap, the mean removed) of a uniformly sampled signal; one-sided, in
(m/s^2)^2/Hz, so that its integral over frequency is the signal's variance. Segments
are half the window (three of them at 50 % overlap are averaged), at most
:data:`MAX_SEGMENT` s long: the resolution is 2 / (window length), 0.25 Hz for the 8 s
steady window of a 10 s run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


class _Run(Protocol):
    """What the spectrum reads of a run (a ``SimulationResult``)."""

    scenario: Any
    signals: dict[str, npt.NDArray[np.float64]]


__all__ = [
    "MAX_SEGMENT",
    "PSD_BAND",
    "Spectrum",
    "acceleration_psd",
    "draw_spectra",
    "result_spectrum_figure",
    "run_spectrum",
    "spectrum_figure",
]

FloatArray = npt.NDArray[np.float64]

#: The longest Welch segment (s): a resolution of 1/20 Hz at best.
MAX_SEGMENT = 20.0
#: The band drawn (Hz): ISO 2631-1 Wk's band limits are 0.4 and 100 Hz.
PSD_BAND = (0.1, 100.0)
_MIN_SEGMENT_SAMPLES = 16


class Spectrum(NamedTuple):
    """One run's PSD: ``label``, frequencies ``f`` (Hz), ``psd`` ((m/s^2)^2/Hz) and the
    ``window`` (s, s) it was estimated over."""

    label: str
    f: FloatArray
    psd: FloatArray
    window: tuple[float, float]


def acceleration_psd(t: npt.ArrayLike, a: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Welch's one-sided PSD of ``a`` sampled at the uniform times ``t`` (s):
    ``(f in Hz, psd in units of a^2/Hz)``. ValueError if ``t`` is not uniform or too
    short for a segment of :data:`_MIN_SEGMENT_SAMPLES` samples."""
    from scipy.signal import welch

    t_ = np.asarray(t, dtype=np.float64)
    a_ = np.asarray(a, dtype=np.float64)
    if t_.size != a_.size:
        raise ValueError(f"acceleration_psd: {t_.size} times for {a_.size} samples")
    if t_.size < 3 * _MIN_SEGMENT_SAMPLES // 2:
        raise ValueError(f"acceleration_psd: {t_.size} samples, too few for a spectrum")
    steps = np.diff(t_)
    dt = float(np.median(steps))
    if not (dt > 0.0 and np.max(np.abs(steps - dt)) <= 1e-6 * dt + 1e-12):
        raise ValueError("acceleration_psd: the samples are not uniformly spaced in time")
    fs = 1.0 / dt
    # three segments at 50 % overlap, at most MAX_SEGMENT s
    nperseg = max(_MIN_SEGMENT_SAMPLES, min(t_.size // 2, int(MAX_SEGMENT * fs)))
    f, psd = welch(a_, fs=fs, window="hann", nperseg=nperseg, detrend="constant")
    return f.astype(np.float64), psd.astype(np.float64)


def run_spectrum(
    label: str, t: FloatArray, a: FloatArray, window: tuple[float, float]
) -> Spectrum | None:
    """The :class:`Spectrum` of ``a`` over ``window`` (s, s; the end may be inf), or
    ``None`` when the window holds too few samples."""
    sel = (t >= window[0]) & (t <= window[1])
    if int(sel.sum()) < 3 * _MIN_SEGMENT_SAMPLES // 2:
        return None
    f, psd = acceleration_psd(t[sel], a[sel])
    return Spectrum(label, f, psd, (float(t[sel][0]), float(t[sel][-1])))


def draw_spectra(ax: Axes, spectra: Sequence[Spectrum]) -> Axes:
    """The PSDs on ``ax`` (log-log over :data:`PSD_BAND`) and ``|Wk(f)|`` of ISO 2631-1
    on a twin axis (right, dimensionless); returns the twin axis."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    from .weighting import wk_magnitude

    lo, hi = PSD_BAND
    peaks = []
    for k, s in enumerate(spectra):
        band = (s.f >= lo) & (s.f <= hi) & (s.psd > 0.0)
        ax.loglog(s.f[band], s.psd[band], color=f"C{k}", lw=1.0, label=s.label)
        if band.any():
            peaks.append(float(s.psd[band].max()))
    ax.set_xlim(lo, hi)
    if peaks:  # each run's top six decades
        ax.set_ylim(bottom=max(ax.get_ylim()[0], 1e-6 * min(peaks)))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD of body acceleration [(m/s^2)^2/Hz]")
    ax.grid(True, alpha=0.3)
    twin = ax.twinx()
    f = np.logspace(math.log10(lo), math.log10(hi), 400)
    twin.loglog(f, wk_magnitude(f), color="0.35", ls="--", lw=1.2, label="ISO 2631-1 |Wk| (right)")
    twin.set_ylabel("|Wk(f)| (ISO 2631-1) [-]")
    twin.set_ylim(1e-2, 2.0)
    twin.yaxis.set_minor_locator(NullLocator())
    ticks = [m * 10.0**e for e in range(-1, 3) for m in (1.0, 2.0, 5.0) if m * 10.0**e <= hi]
    for axis in (ax.xaxis, twin.xaxis):  # 1-2-5 Hz labelled, no minor ticks: cheap to draw
        axis.set_major_locator(FixedLocator(ticks))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_locator(NullLocator())
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [str(ln.get_label()) for ln in lines], fontsize="small", loc="lower left")
    return twin


def spectrum_figure(spectra: Sequence[Spectrum], title: str) -> Figure:
    """A figure of :func:`draw_spectra` (no pyplot)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 4.2))  # a fixed layout: cheaper than the constrained one
    fig.subplots_adjust(left=0.11, right=0.89, bottom=0.12, top=0.91)
    ax = fig.subplots()
    draw_spectra(ax, spectra)
    ax.set_title(title)
    return fig


def result_spectrum_figure(result: _Run) -> Figure | None:
    """``spectrum.png`` of a run: the PSD of its body acceleration (the vehicle's first
    comfort acceleration: the quarter car's ``z_s_ddot``, a car's ``heave_ddot``) over
    the ``steady`` window (the whole run if that holds too few samples) with ``|Wk|``;
    ``None`` when the run recorded too little of it."""
    sig = result.signals
    body = result.scenario.vehicle.metric_layout().accelerations[0][0]
    if body not in sig or sig["t"].size < 2:
        return None
    start = result.scenario.metrics.steady_start
    for name, window in (("steady", (start, math.inf)), ("full", (0.0, math.inf))):
        spectrum = run_spectrum(result.scenario.controller.name, sig["t"], sig[body],
                                window)  # fmt: skip
        if spectrum is not None:
            t0, t1 = spectrum.window
            title = f"{result.scenario.name}: body acceleration, {name} window ({t0:g}-{t1:g} s)"
            return spectrum_figure([spectrum], title)
    return None
