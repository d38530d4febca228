"""The figures of a finished sweep (:func:`.analysis.plot_sweep` writes them):

* one axis (:func:`line_figure`): per controller the mean weighted RMS body acceleration
  against the axis with its spread (min..max) over the other runs of each point (seeds,
  random samples), its ratio to the reference controller's, the largest |RTF| (lift-off
  at 1) and |u| (the voltage limit); points where a run was flagged (:mod:`.flags`) or
  failed are marked;
* two axes or more (:func:`heat_figure`): annotated heat maps over the first two, the
  others averaged over: the reference controller's absolute level (m/s^2) and every other
  controller's ratio to it on a diverging scale centred on 1 (blue: better); each cell
  with its value, the letters of its flags and its failed runs;
* box plots per controller (:func:`box_figure`, :func:`ratio_box_figure`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .axes import Axis, level_text
from .flags import FLAGS, cell_letters

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["box_figure", "heat_figure", "line_figure", "ratio_box_figure"]

_UNIT = "m/s^2"
_METRIC = "weighted RMS body acc."


def _order(names: pd.Series) -> list[str]:
    return list(dict.fromkeys(names.tolist()))


# -- box plots --------------------------------------------------------------------------------
_BOX_METRICS = (
    ("rms_acc_weighted", "weighted RMS acceleration", "m/s^2"),
    ("max_abs_rsd", "max|RSD|", "ratio to the limit (-)"),
    ("max_abs_rtf", "max|RTF|", "ratio to the limit (-)"),
)


def box_figure(df: pd.DataFrame, ctrl: pd.Series, window: str) -> Figure:
    """Per controller, the distributions of the weighted RMS acceleration, max|RSD| and
    max|RTF| over the runs that finished (the limits at 1 dashed)."""
    from matplotlib.figure import Figure

    order = _order(ctrl)
    fig = Figure(figsize=(max(4.2, 0.9 * len(order) + 1.5) * len(_BOX_METRICS) / 1.3, 4.4),
                 layout="constrained")  # fmt: skip
    axes = fig.subplots(1, len(_BOX_METRICS))
    for ax, (metric, title, unit) in zip(np.atleast_1d(axes), _BOX_METRICS, strict=True):
        data = []
        for c in order:
            v = df.loc[(ctrl == c) & ~df["failed"], f"{window}.{metric}"].to_numpy(float)
            data.append(v[np.isfinite(v)])
        ax.boxplot(data, tick_labels=order)
        if metric != "rms_acc_weighted":
            ax.axhline(1.0, color="tab:red", lw=0.8, ls="--")
        ax.set_title(f"{title} ({window})")
        ax.set_ylabel(unit)
        ax.tick_params(axis="x", labelrotation=30)
        ax.grid(True, axis="y", alpha=0.3)
    return fig


def ratio_box_figure(ratio: pd.Series, ctrl: pd.Series, reference: str, window: str) -> Figure:
    """Per controller but the reference, the distribution of its ratio to the reference."""
    from matplotlib.figure import Figure

    others = [c for c in _order(ctrl) if c != reference]
    fig = Figure(figsize=(max(5.0, 1.2 * len(others) + 2.0), 4.2), layout="constrained")
    ax = fig.subplots()
    data = []
    for c in others:
        v = ratio[ctrl == c].to_numpy(float)
        data.append(v[np.isfinite(v)])
    labels = [
        c if d.size else f"{c}\n(no pair finished)" for c, d in zip(others, data, strict=True)
    ]
    ax.boxplot(data, tick_labels=labels)
    ax.axhline(1.0, color="tab:red", lw=0.8, ls="--")
    ax.set_ylabel(f"{_METRIC} / {reference} (-)")
    ax.set_title(f"ratio to {reference} on the same load, road and speed ({window})")
    ax.tick_params(axis="x", labelrotation=20)
    ax.grid(True, axis="y", alpha=0.3)
    return fig


# -- one axis ---------------------------------------------------------------------------------
def _points(x: pd.Series, y: pd.Series, levels: Sequence[Any]) -> tuple[Any, Any, Any, Any]:
    """Per level: mean, min and max of the finite ``y`` (NaN where none)."""
    frame = pd.DataFrame({"x": x, "y": y}).replace([np.inf, -np.inf], np.nan)
    g = frame.dropna().groupby("x")["y"]
    stats = pd.DataFrame({"mean": g.mean(), "min": g.min(), "max": g.max()}).reindex(list(levels))
    xs = np.arange(len(levels)) if not _numeric(levels) else np.asarray(levels, float)
    return xs, stats["mean"].to_numpy(), stats["min"].to_numpy(), stats["max"].to_numpy()


def _numeric(levels: Sequence[Any]) -> bool:
    return all(isinstance(v, int | float | np.number) for v in levels)


def line_figure(
    df: pd.DataFrame,
    ctrl: pd.Series,
    axis: Axis,
    window: str,
    flags: pd.DataFrame,
    ratio: pd.Series | None,
    reference: str | None,
    limit: float | None,
) -> Figure:
    """The one-axis figure (see the module's docstring)."""
    from matplotlib.figure import Figure

    panels: list[tuple[str, pd.Series, float | None]] = [
        (f"{_METRIC} ({window}) [{_UNIT}]", df[f"{window}.rms_acc_weighted"], None)
    ]
    if ratio is not None and reference is not None:
        panels.append((f"{_METRIC} / {reference} [-]", ratio, 1.0))
    panels.append((f"max|RTF| ({window}) [-]  (lift-off at 1)", df[f"{window}.max_abs_rtf"], 1.0))
    panels.append((f"max|u| ({window}) [V]", df[f"{window}.max_abs_u"], limit))
    ncol = 2
    nrow = math.ceil(len(panels) / ncol)
    fig = Figure(figsize=(11.0, 3.6 * nrow), layout="constrained")
    grid = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, squeeze=False)).ravel()
    ok = ~df["failed"].astype(bool)
    levels = axis.levels
    for k, name in enumerate(_order(ctrl)):
        mine = ctrl == name
        color = f"C{k}"
        for ax, (_, values, _) in zip(grid, panels, strict=False):
            y = pd.to_numeric(values, errors="coerce").where(ok)
            xs, mean, lo, hi = _points(axis.value[mine], y[mine], levels)
            ax.plot(xs, mean, "o-", color=color, ms=4, lw=1.2, label=name)
            if np.any(hi > lo):
                ax.fill_between(xs, lo, hi, color=color, alpha=0.15, lw=0)
        # the flags and the failures, on the first panel at the point's mean
        xs, mean, _, hi = _points(axis.value[mine], panels[0][1].where(ok)[mine], levels)
        top = np.nanmax(hi) if np.isfinite(hi).any() else 1.0
        for flag in FLAGS:
            hit = flags.loc[mine, flag.key].groupby(axis.value[mine]).any().reindex(levels)
            sel = hit.fillna(False).to_numpy(bool)
            grid[0].plot(xs[sel], np.where(np.isfinite(mean[sel]), mean[sel], top), flag.marker,
                         color=color, mfc="none", ms=10, mew=1.5)  # fmt: skip
        failed = (~ok[mine]).groupby(axis.value[mine]).sum().reindex(levels).fillna(0)
        for x, n in zip(xs, failed.to_numpy(), strict=True):
            if n:
                grid[0].annotate(f"{int(n)} failed", (x, top), color=color, fontsize=7,
                                 ha="center", va="bottom", rotation=90)  # fmt: skip
    for ax, (label, _, line) in zip(grid, panels, strict=False):
        if line is not None and math.isfinite(line):
            ax.axhline(line, color="tab:red", ls="--", lw=0.9)
        ax.set_ylabel(label, fontsize="small")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel(axis.label)
        if not _numeric(levels):
            ax.set_xticks(range(len(levels)), [level_text(v) for v in levels])
    for ax in grid[len(panels) :]:
        ax.set_visible(False)
    handles, labels = grid[0].get_legend_handles_labels()
    from matplotlib.lines import Line2D

    handles += [Line2D([], [], ls="none", marker=f.marker, mfc="none", color="0.3", ms=8)
                for f in FLAGS]  # fmt: skip
    labels += [f.meaning for f in FLAGS]
    grid[0].legend(handles, labels, fontsize=7)
    fig.suptitle(f"against {axis.label}: mean and spread (min..max) of the runs at each point")
    return fig


# -- two axes ---------------------------------------------------------------------------------
class _Cells:
    """Per controller, over the first two axes (rows: the second, columns: the first):
    the mean ``value`` of the finished runs, their count, the failed ones and the flags."""

    def __init__(self, frame: pd.DataFrame, x: Axis, y: Axis) -> None:
        g = frame.groupby(["y", "x"])
        idx = pd.MultiIndex.from_product([y.levels, x.levels], names=["y", "x"])
        self.shape = (len(y.levels), len(x.levels))
        self.mean = g["value"].mean().reindex(idx).to_numpy(float).reshape(self.shape)
        self.runs = g.size().reindex(idx).fillna(0).to_numpy(int).reshape(self.shape)
        self.failed = g["failed"].sum().reindex(idx).fillna(0).to_numpy(int).reshape(self.shape)
        letters = g[[f.key for f in FLAGS]].apply(cell_letters).reindex(idx).fillna("")
        self.letters = letters.to_numpy(str).reshape(self.shape)

    def text(self, i: int, j: int, spec: str) -> str:
        n, k, v = self.runs[i, j], self.failed[i, j], self.mean[i, j]
        if n == 0:
            return "-"
        lines = ["all failed" if k == n else (format(v, spec) if math.isfinite(v) else "n/a")]
        if self.letters[i, j]:
            lines.append(self.letters[i, j])
        if 0 < k < n:
            lines.append(f"{k}/{n} failed")
        return "\n".join(lines)


def _cells(df: pd.DataFrame, ctrl: pd.Series, value: pd.Series, flags: pd.DataFrame,
           x: Axis, y: Axis) -> dict[str, _Cells]:  # fmt: skip
    failed = df["failed"].astype(bool)
    frame = pd.DataFrame({"x": x.value, "y": y.value, "value": value.where(~failed),
                          "failed": failed.astype(int)}).join(flags)  # fmt: skip
    frame["value"] = pd.to_numeric(frame["value"], errors="coerce").replace(
        [np.inf, -np.inf], np.nan
    )
    return {c: _Cells(frame[ctrl == c], x, y) for c in _order(ctrl)}


def _draw_cells(ax: Axes, cells: _Cells, x: Axis, y: Axis, norm: Any, cmap: str,
                spec: str, title: str) -> Any:  # fmt: skip
    from matplotlib import colormaps

    image = ax.imshow(np.ma.masked_invalid(cells.mean), aspect="auto", origin="lower",
                      norm=norm, cmap=cmap)  # fmt: skip
    ax.set_xticks(range(len(x.levels)), [level_text(v) for v in x.levels], rotation=30)
    ax.set_yticks(range(len(y.levels)), [level_text(v) for v in y.levels])
    ax.set_xlabel(x.label)
    ax.set_ylabel(y.label)
    ax.set_title(title)
    ax.set_facecolor("0.85")  # no finished run in the cell
    colours = colormaps[cmap]
    for (i, j), v in np.ndenumerate(cells.mean):
        dark = False
        if math.isfinite(v):
            r, g, b, _ = colours(float(norm(v)))
            dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
        ax.text(j, i, cells.text(i, j, spec), ha="center", va="center", fontsize=8,
                color="white" if dark else "black")  # fmt: skip
    return image


def _ratio_norm(values: np.ndarray) -> Any:
    """A colour scale centred on 1 and symmetric in log (0.5 as far from 1 as 2)."""
    from matplotlib.colors import FuncNorm

    finite = values[np.isfinite(values) & (values > 0.0)]
    span = float(np.max(np.abs(np.log(finite)))) if finite.size else math.log(2.0)
    span = max(span, math.log(1.05))

    def forward(v: Any) -> Any:
        return np.log(np.maximum(v, 1e-300))

    return FuncNorm((forward, np.exp), vmin=math.exp(-span), vmax=math.exp(span))


def _ratio_ticks(norm: Any) -> list[float]:
    ticks = [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0]
    inside = [t for t in ticks if norm.vmin <= t <= norm.vmax]
    return inside if len(inside) >= 3 else [norm.vmin, 1.0, norm.vmax]


def heat_figure(
    df: pd.DataFrame,
    ctrl: pd.Series,
    x: Axis,
    y: Axis,
    window: str,
    flags: pd.DataFrame,
    ratio: pd.Series | None = None,
    reference: str | None = None,
    rest: Sequence[Axis] = (),
) -> Figure:
    """Heat maps over ``x`` (columns) and ``y`` (rows), the other axes (``rest``)
    averaged over.
    With ``ratio`` (per row, to ``reference``): the reference's absolute level, then the
    others' ratios on one diverging scale centred on 1. Without: every controller's
    absolute level on one scale (logarithmic when they span more than a decade)."""
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    absolute = _cells(df, ctrl, df[f"{window}.rms_acc_weighted"], flags, x, y)
    names = list(absolute)
    ncol = min(3, len(names))
    nrow = math.ceil(len(names) / ncol)
    w = max(3.8, 0.95 * len(x.levels) + 1.8)
    h = max(3.2, 0.62 * len(y.levels) + 1.9)
    fig = Figure(figsize=(w * ncol + 1.2, h * nrow), layout="constrained")
    grid = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    for ax in grid[len(names) :]:
        ax.set_visible(False)
    abs_label = f"mean {_METRIC} ({window}) [{_UNIT}]"
    if ratio is not None and reference is not None:
        rel = _cells(df, ctrl, ratio, flags, x, y)
        ref = absolute[reference]
        finite = ref.mean[np.isfinite(ref.mean)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        norm = Normalize(lo, hi if hi > lo else lo + 1.0)
        order = [reference, *(n for n in names if n != reference)]
        img = _draw_cells(grid[0], ref, x, y, norm, "Greys", ".3g", f"{reference} (absolute)")
        fig.colorbar(img, ax=grid[0], label=abs_label, shrink=0.9)
        others = [rel[n].mean.ravel() for n in order[1:]]
        rnorm = _ratio_norm(np.concatenate(others) if others else np.zeros(0))
        image = None
        for ax, name in zip(grid[1:], order[1:], strict=False):
            image = _draw_cells(ax, rel[name], x, y, rnorm, "RdBu_r", ".2f",
                                f"{name} / {reference}")  # fmt: skip
        if image is not None:
            bar = fig.colorbar(image, ax=list(grid[1 : len(names)]), shrink=0.9,
                               label=f"{_METRIC} / {reference} [-] (blue: better)")  # fmt: skip
            bar.set_ticks(_ratio_ticks(rnorm))
            bar.set_ticklabels([f"{t:g}" for t in _ratio_ticks(rnorm)])
    else:
        values = np.concatenate([c.mean.ravel() for c in absolute.values()])
        finite = values[np.isfinite(values) & (values > 0.0)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.1, 1.0)
        norm = LogNorm(lo, hi) if hi > 10.0 * lo else Normalize(lo, hi if hi > lo else lo + 1.0)
        image = None
        for ax, name in zip(grid, names, strict=False):
            image = _draw_cells(ax, absolute[name], x, y, norm, "viridis", ".3g", name)
        if image is not None:
            bar = fig.colorbar(image, ax=list(grid[: len(names)]), label=abs_label, shrink=0.9)
            if isinstance(norm, LogNorm):
                ticks = _log_ticks(lo, hi)
                bar.set_ticks(ticks)
                bar.set_ticklabels([f"{t:g}" for t in ticks])
    what = f"mean over the runs of each cell{_averaged(rest)}"
    letters = ", ".join(f"{f.letter} {f.label}" for f in FLAGS)
    fig.suptitle(f"{what}; letters: {letters}; 'k/n failed': runs that stopped (not in the mean)",
                 fontsize="medium")  # fmt: skip
    return fig


def _averaged(rest: Sequence[Axis]) -> str:
    return f", averaged over {', '.join(a.label for a in rest)}" if rest else ""


def _log_ticks(lo: float, hi: float) -> list[float]:
    """1, 2, 5 times the powers of ten between ``lo`` and ``hi``."""
    out = []
    for e in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1):
        out += [m * 10.0**e for m in (1.0, 2.0, 5.0) if lo <= m * 10.0**e <= hi]
    return out
