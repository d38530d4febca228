"""The analysis of a finished sweep: per-controller summaries, box plots, heat maps over
sprung mass x road class and ``summary.md``."""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import pandas as pd

from .._io import write_text
from ..metric_registry import WINDOW_NAMES
from ..paper_preset import PAPER_CONTROLLERS
from ..plotting import save_figure
from .spec import SweepError

__all__ = ["plot_sweep", "summarize_sweep"]


_SUMMARY_METRICS = (
    ("rms_acc_weighted", "weighted RMS acceleration", "m/s^2"),
    ("max_abs_rsd", "max|RSD|", "ratio to the limit (-)"),
    ("max_abs_rtf", "max|RTF|", "ratio to the limit (-)"),
)


def _controller_order(names: Sequence[str]) -> list[str]:
    known = [c for c in PAPER_CONTROLLERS if c in names]
    return known + sorted(set(names) - set(known))


def _controllers(df: pd.DataFrame) -> pd.Series:
    col = "controller.name" if "controller.name" in df else "controller"
    return df[col].astype(str)


def summarize_sweep(df: pd.DataFrame, window: str = "steady") -> pd.DataFrame:
    """Per controller: runs, failure and PPF-violation rates and the distribution of the
    weighted RMS acceleration (m/s^2), max|RSD| and max|RTF| over the runs that finished
    (metrics of ``window``)."""
    if window not in WINDOW_NAMES:
        raise ValueError(f"window = {window!r}: valid: {', '.join(WINDOW_NAMES)}")
    ctrl = _controllers(df)
    rows = []
    for name in _controller_order(ctrl.unique().tolist()):
        sub = df[ctrl == name]
        ok = sub[~sub["failed"]]
        n = len(sub)
        margin = sub["full.ppf_min_margin"]
        has_ppf = bool(np.isfinite(margin).any() or (sub["status"] == "ppf").any())
        row: dict[str, Any] = {
            "controller": name,
            "runs": n,
            "failed": int(sub["failed"].sum()),
            "failure_rate": float(sub["failed"].mean()) if n else math.nan,
            # stopped at a crossing, or crossed in the opt-in 'continue' mode (margin <= 0)
            "ppf_violation_rate": float(((sub["status"] == "ppf") | (margin <= 0.0)).mean())
            if has_ppf
            else math.nan,
            "rejected_rate": float((sub["status"] == "rejected").mean()) if n else math.nan,
        }
        for metric, _, _ in _SUMMARY_METRICS:
            values = ok[f"{window}.{metric}"].to_numpy(dtype=float)
            finite = values[np.isfinite(values)]
            row[f"{metric}_mean"] = float(finite.mean()) if finite.size else math.nan
            row[f"{metric}_median"] = float(np.median(finite)) if finite.size else math.nan
            row[f"{metric}_p95"] = float(np.percentile(finite, 95)) if finite.size else math.nan
            row[f"{metric}_max"] = float(finite.max()) if finite.size else math.nan
        for metric in ("max_abs_rsd", "max_abs_rtf"):
            values = ok[f"{window}.{metric}"].to_numpy(dtype=float)
            row[f"{metric}_below_1"] = float((values < 1.0).mean()) if values.size else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


class _HeatCells(NamedTuple):
    """Per controller, over road class (rows) x sprung mass (columns): the mean weighted
    RMS acceleration of the finished runs (m/s^2), and the run and failure counts."""

    mean: pd.DataFrame
    runs: pd.DataFrame
    failed: pd.DataFrame

    def label(self, i: int, j: int) -> str:
        """A cell's text: the mean, and 'k/n failed' when some run of it failed."""
        n = int(self.runs.to_numpy(float)[i, j])
        k = int(self.failed.to_numpy(float)[i, j])
        v = float(self.mean.to_numpy(float)[i, j])
        if n == 0:
            return "-"
        head = "all failed" if k == n else (f"{v:.3g}" if math.isfinite(v) else "n/a")
        return head if k == 0 or k == n else f"{head} ({k}/{n} failed)"


def _heat_table(df: pd.DataFrame, window: str) -> dict[str, _HeatCells]:
    """:class:`_HeatCells` by controller, road class x sprung mass."""
    ctrl = _controllers(df)
    mass: pd.Series[Any] = df["plant.sprung_mass"].astype(float)
    if mass.nunique() > 12:
        mass = pd.cut(mass, 8).astype(str)
    cls = df["road.road_class"].fillna("-").astype(str) if "road.road_class" in df else None
    value = df[f"{window}.rms_acc_weighted"].where(~df["failed"])
    frame = pd.DataFrame(
        {"controller": ctrl, "mass": mass, "road_class": cls if cls is not None else "-",
         "value": value, "failed": df["failed"].astype(float), "one": 1.0}
    )  # fmt: skip
    out = {}
    for name in _controller_order(ctrl.unique().tolist()):
        sub = frame[frame["controller"] == name]

        def pivot(
            column: str, how: Literal["mean", "sum"], sub: pd.DataFrame = sub
        ) -> pd.DataFrame:
            return sub.pivot_table(index="road_class", columns="mass", values=column,
                                   aggfunc=how, dropna=False)  # fmt: skip

        mean = pivot("value", "mean")
        runs = pivot("one", "sum").reindex_like(mean).fillna(0.0)
        failed = pivot("failed", "sum").reindex_like(mean).fillna(0.0)
        out[name] = _HeatCells(mean, runs, failed)
    return out


def _fmt(value: Any, spec: str = ".4g") -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def _pct(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100.0 * value:.1f} %"


def _summary_markdown(
    name: str, df: pd.DataFrame, summary: pd.DataFrame, heat: Mapping[str, _HeatCells],
    window: str, images: Sequence[str],
) -> str:  # fmt: skip
    lines = [
        f"# Sweep `{name}`",
        "",
        f"{len(df)} scenarios, {int(df['failed'].sum())} failed. Metrics of the `{window}` "
        "window; distributions over the runs that finished (`failed = False`).",
        "",
        "## Per controller",
        "",
        "| controller | runs | failed | PPF violations | rejected | RMS a_w mean (m/s^2) | "
        "RMS a_w median | RMS a_w p95 | max\\|RSD\\| median | max\\|RSD\\| max | RSD < 1 | "
        "max\\|RTF\\| median | max\\|RTF\\| max | RTF < 1 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in summary.to_dict("records"):
        lines.append(
            f"| {r['controller']} | {r['runs']} | {_pct(r['failure_rate'])} | "
            f"{_pct(r['ppf_violation_rate'])} | {_pct(r['rejected_rate'])} | "
            f"{_fmt(r['rms_acc_weighted_mean'])} | {_fmt(r['rms_acc_weighted_median'])} | "
            f"{_fmt(r['rms_acc_weighted_p95'])} | {_fmt(r['max_abs_rsd_median'])} | "
            f"{_fmt(r['max_abs_rsd_max'])} | {_pct(r['max_abs_rsd_below_1'])} | "
            f"{_fmt(r['max_abs_rtf_median'])} | {_fmt(r['max_abs_rtf_max'])} | "
            f"{_pct(r['max_abs_rtf_below_1'])} |"
        )
    lines += ["", "PPF violations: runs stopped because e1 left the funnel (n/a: the "
              "controller has no funnel); rejected: runs refused before the start (e.g. the "
              "initial error outside the funnel).", ""]  # fmt: skip
    lines += ["## Mean weighted RMS acceleration (m/s^2) by road class x sprung mass (kg)", ""]
    for ctrl, cells in heat.items():
        cols = [str(c) for c in cells.mean.columns]
        lines += [f"### {ctrl}", "", "| class | " + " | ".join(cols) + " |",
                  "|---|" + "---:|" * len(cols)]  # fmt: skip
        for i, cls in enumerate(cells.mean.index):
            row = [cells.label(i, j) for j in range(len(cols))]
            lines.append(f"| {cls} | " + " | ".join(row) + " |")
        lines.append("")
    status = df["status"].value_counts()
    lines += ["## Status", "", "| status | runs |", "|---|---:|"]
    lines += [f"| {s} | {int(c)} |" for s, c in status.items()]
    lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in images] + [""]
    return "\n".join(lines)


def plot_sweep(out_dir: str | Path, *, window: str = "steady") -> dict[str, Path]:
    """Analyse ``DIR/results.parquet``: box plots by controller (weighted RMS
    acceleration, max|RSD|, max|RTF|), heat maps of the mean weighted RMS acceleration
    over sprung mass x road class per controller, and ``DIR/summary.md`` with the table
    of failure / PPF-violation rates and distributions. Returns the written files."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out_dir)
    path = out / "results.parquet"
    if not path.exists():
        raise SweepError(f"{out}: no results.parquet (run the sweep first)")
    df = pd.read_parquet(path)
    manifest = out / "sweep.json"
    name = out.name
    if manifest.exists():
        with contextlib.suppress(OSError, ValueError):
            name = json.loads(manifest.read_text(encoding="utf-8")).get("name", name)
    summary = summarize_sweep(df, window)
    heat = _heat_table(df, window)
    ctrl = _controllers(df)
    order = _controller_order(ctrl.unique().tolist())
    written: dict[str, Path] = {}

    def save(fig: Figure, file: str) -> None:
        FigureCanvasAgg(fig)
        written[file] = save_figure(fig, out / file)

    fig = Figure(figsize=(4.2 * len(_SUMMARY_METRICS), 4.2), layout="constrained")
    axes = fig.subplots(1, len(_SUMMARY_METRICS))
    for ax, (metric, title, unit) in zip(np.atleast_1d(axes), _SUMMARY_METRICS, strict=True):
        data = []
        for c in order:
            v = df.loc[(ctrl == c) & ~df["failed"], f"{window}.{metric}"].to_numpy(float)
            data.append(v[np.isfinite(v)])
        ax.boxplot(data, tick_labels=order)
        if metric != "rms_acc_weighted":
            ax.axhline(1.0, color="red", lw=0.8, ls="--")
        ax.set_title(f"{title} ({window})")
        ax.set_ylabel(unit)
        ax.tick_params(axis="x", labelrotation=20)
    save(fig, "boxplots.png")

    # one colour scale per controller: their levels differ by orders of magnitude, and a
    # shared scale would hide the load and road effect within each
    fig = Figure(figsize=(4.4 * max(1, len(heat)), 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(heat))))
    for ax, (c, cells) in zip(axes, heat.items(), strict=False):
        arr = cells.mean.to_numpy(float)
        ok = arr[np.isfinite(arr)]
        vmin, vmax = (float(ok.min()), float(ok.max())) if ok.size else (0.0, 1.0)
        image = ax.imshow(np.ma.masked_invalid(arr), aspect="auto", origin="lower",
                          vmin=vmin, vmax=vmax, cmap="viridis")  # fmt: skip
        ax.set_xticks(range(arr.shape[1]), [str(x) for x in cells.mean.columns], rotation=30)
        ax.set_yticks(range(arr.shape[0]), [str(y) for y in cells.mean.index])
        ax.set_xlabel("sprung mass (kg)")
        ax.set_ylabel("ISO 8608 class")
        ax.set_title(c)
        ax.set_facecolor("0.85")
        for (i, j), v in np.ndenumerate(arr):
            light = math.isfinite(v) and (v - vmin) > 0.6 * (vmax - vmin)
            text = cells.label(i, j).replace(" (", "\n(")
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color="black" if light or not math.isfinite(v) else "white")  # fmt: skip
        fig.colorbar(image, ax=ax, label=f"mean weighted RMS acc. ({window}) m/s^2")
    save(fig, "heatmap_rms_acc_weighted.png")

    text = _summary_markdown(name, df, summary, heat, window, list(written))
    write_text(out / "summary.md", text)
    written["summary.md"] = out / "summary.md"
    return written
