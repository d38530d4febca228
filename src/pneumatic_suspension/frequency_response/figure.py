"""The figure of a frequency-response study: per output its magnitude and phase against
frequency (the linearised loops as lines, the stepped-sine runs as markers: filled red
where the valve reached its voltage limit, a cross where the run stopped), and under
them what the runs reached: the largest valve voltage against the limit and the largest
relative tyre force against lift-off (|RTF| = 1)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .stepped_sines import SETTLED_TOLERANCE

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .study import FrequencyResponseStudy

__all__ = ["response_figure"]


def _markers(ax: Any, f: Any, y: Any, points: Any, color: str, label: str) -> None:
    ok = np.array([p.ok for p in points])
    sat = np.array([p.saturated for p in points])
    loose = np.array([p.ok and not p.settled <= SETTLED_TOLERANCE for p in points])
    plain = ok & ~sat
    ax.plot(f[plain], y[plain], "o", color=color, mfc="none", label=label)
    if np.any(ok & sat):
        ax.plot(f[ok & sat], y[ok & sat], "o", color=color, mfc="tab:red", mec="tab:red",
                label=f"{label}: valve at its voltage limit")  # fmt: skip
    if np.any(loose):
        ax.plot(f[loose], y[loose], "s", color=color, mfc="none", ms=11, alpha=0.6,
                label=f"{label}: not periodic (no steady state)")  # fmt: skip


def response_figure(study: FrequencyResponseStudy) -> Figure:
    """The study's figure (a matplotlib ``Figure``, no pyplot)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    rows = len(study.transmissibilities) + 1
    # a fixed layout: the constrained one measures every tick of the eight log axes
    # again, most of the figure's cost
    fig = Figure(figsize=(11.0, 2.7 * rows))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.95, hspace=0.12, wspace=0.22)
    axes = fig.subplots(rows, 2, sharex=True, squeeze=False)
    fc = study.curve_frequencies
    for i, (o, label, unit) in enumerate(study.transmissibilities):
        mag, phase = axes[i]
        for k, s in enumerate(study.systems):
            color = f"C{k}"
            if s.name in study.curves:
                h = study.curves[s.name][o]
                style = "-" if k == 0 else "--"  # the controller's over the reference's
                mag.loglog(fc, np.abs(h), style, color=color, lw=1.2,
                           label=f"{s.name} (linearised)")  # fmt: skip
                phase.semilogx(fc, np.degrees(np.angle(h)), style, color=color, lw=1.2)
            m = s.measured
            f, h = m.frequencies, m.response(o)
            _markers(mag, f, np.abs(h), m.points, color, f"{s.name} (simulated)")
            _markers(phase, f, np.degrees(np.angle(h)), m.points, color, f"{s.name} (simulated)")
            for p in m.failed:
                mag.axvline(p.frequency, color=color, ls=":", lw=0.8)
                mag.annotate(f"{s.name}: {p.status}", (p.frequency, 1.0), xycoords=("data",
                             "axes fraction"), rotation=90, va="top", ha="right", fontsize=7,
                             color=color)  # fmt: skip
        mag.set_ylabel(f"|{label} / z_r| [{unit}]")
        phase.set_ylabel("phase [deg]")
        phase.set_ylim(-180.0, 180.0)
        phase.set_yticks([-180, -90, 0, 90, 180])
        mag.yaxis.set_minor_locator(NullLocator())  # the decades suffice: minor ticks on
        for ax in (mag, phase):  # eight log axes cost most of the figure's drawing
            ax.grid(True, alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    axes[0, 1].legend(handles, labels, fontsize=7)
    volts, tyre = axes[-1]
    for k, s in enumerate(study.systems):
        m = s.measured
        f = m.frequencies
        volts.semilogx(f, [p.max_abs_u for p in m.points], "o-", color=f"C{k}", mfc="none",
                       label=s.name)  # fmt: skip
        tyre.loglog(f, [p.max_abs_rtf for p in m.points], "o-", color=f"C{k}", mfc="none",
                      label=s.name)  # fmt: skip
    limit = study.systems[-1].measured.voltage_limit
    if limit is not None:
        volts.axhline(limit, color="tab:red", ls="--", lw=1.0, label=f"voltage limit {limit:g} V")
    volts.set_ylabel("max |u| over the fit [V]")
    tyre.axhline(1.0, color="tab:red", ls="--", lw=1.0, label="lift-off (|RTF| = 1)")
    tyre.set_ylabel("max |RTF| over the fit [-]")
    tyre.yaxis.set_minor_locator(NullLocator())
    for ax in (volts, tyre):
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    lo, hi = axes[0, 0].get_xlim()
    ticks = [m * 10.0**e for e in range(-3, 5) for m in (1.0, 2.0, 5.0)]
    for ax in axes.ravel():  # 1-2-5 frequencies labelled, no minor ticks
        ax.xaxis.set_major_locator(FixedLocator([t for t in ticks if lo <= t <= hi]))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_locator(NullLocator())
    fig.suptitle(
        f"road transmissibility: {study.scenario} ({study.controller}); stepped sines of "
        f"{study.amplitude:g} m" + ("" if study.input == "road" else f" under {study.input}")
    )
    return fig
