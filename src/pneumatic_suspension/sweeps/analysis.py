"""The analysis of a finished sweep: per-controller summaries, box plots, heat maps over
sprung mass x road class and ``summary.md``; each controller relative to a reference
controller (passive by default) on the same load, road and speed
(:func:`relative_to_reference`, ``relative_to_REFERENCE.md/.csv/.json`` and its plots)."""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import pandas as pd

from .._io import write_json, write_text
from ..metric_registry import WINDOW_NAMES
from ..plotting import save_figure
from .columns import STATUS_COLUMNS, is_metric_column
from .spec import SweepError

__all__ = ["plot_sweep", "relative_to_reference", "summarize_sweep", "write_relative"]

#: The controller the relative table compares with, unless told otherwise.
DEFAULT_REFERENCE = "passive"


_SUMMARY_METRICS = (
    ("rms_acc_weighted", "weighted RMS acceleration", "m/s^2"),
    ("max_abs_rsd", "max|RSD|", "ratio to the limit (-)"),
    ("max_abs_rtf", "max|RTF|", "ratio to the limit (-)"),
)


def _controller_order(names: Sequence[str]) -> list[str]:
    """The controllers in the order they first appear (the sweep's list order)."""
    return list(dict.fromkeys(names))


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


def _heat_table(
    df: pd.DataFrame, window: str, value: pd.Series | None = None
) -> dict[str, _HeatCells]:
    """:class:`_HeatCells` by controller, road class x sprung mass; ``value`` (per row,
    NaN where not counted) in place of the weighted RMS acceleration of ``window``."""
    ctrl = _controllers(df)
    mass: pd.Series[Any] = df["plant.sprung_mass"].astype(float)
    if mass.nunique() > 12:
        mass = pd.cut(mass, 8).astype(str)
    cls = df["road.road_class"].fillna("-").astype(str) if "road.road_class" in df else None
    if value is None:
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
    window: str, images: Sequence[str], relative: str = "",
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
    if relative:
        lines += [relative]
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


def has_reference(df: pd.DataFrame, reference: str | None) -> bool:
    """Whether the sweep runs ``reference`` and some other controller to compare with it."""
    names = set(_controllers(df).unique().tolist())
    return reference is not None and reference in names and len(names) > 1


def plot_sweep(
    out_dir: str | Path, *, window: str = "steady", reference: str | None = DEFAULT_REFERENCE
) -> dict[str, Path]:
    """Analyse ``DIR/results.parquet``: box plots by controller (weighted RMS
    acceleration, max|RSD|, max|RTF|), heat maps of the mean weighted RMS acceleration
    over sprung mass x road class per controller, and ``DIR/summary.md`` with the table
    of failure / PPF-violation rates and distributions. When the sweep runs the
    ``reference`` controller and others, also :func:`write_relative` (the table relative
    to it, also in ``summary.md``, and its plots). Returns the written files."""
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

    relative = ""
    if has_reference(df, reference):
        assert reference is not None
        written.update(write_relative(out, df, reference=reference, window=window))
        relative = relative_markdown(relative_to_reference(df, reference, window), reference,
                                     window)  # fmt: skip
    images = [n for n in written if n.endswith(".png")]
    text = _summary_markdown(name, df, summary, heat, window, images, relative)
    write_text(out / "summary.md", text)
    written["summary.md"] = out / "summary.md"
    return written


# -- relative to a reference controller ----------------------------------------------------

#: The relative table's columns: (key, header, unit) for the Markdown, CSV and JSON.
RELATIVE_COLUMNS = (
    ("controller", "controller", ""),
    ("runs", "runs", ""),
    ("failed", "failed", ""),
    ("failures", "failures (status: runs)", ""),
    ("pairs", "pairs", ""),
    ("ratio_mean", "RMS a_w / reference, mean", "-"),
    ("ratio_max", "RMS a_w / reference, worst", "-"),
    ("ratio_below_1", "better than reference", ""),
    ("max_abs_rsd", "max|RSD|", "-"),
    ("max_abs_rtf", "max|RTF|", "-"),
    ("rms_u", "RMS u", "V"),
)


def _pair_keys(df: pd.DataFrame) -> list[str]:
    """The columns that say which load, road and speed a run drove (everything but the
    controller, the ids, the metrics and the status): runs equal on them are a pair."""
    skip = {"scenario_index", "scenario_id", *STATUS_COLUMNS}
    return [
        c for c in df.columns
        if c not in skip and not is_metric_column(c) and c != "controller"
        and not c.startswith("controller.")
    ]  # fmt: skip


def _pair_key(df: pd.DataFrame) -> pd.Series:
    keys = _pair_keys(df)
    if not keys:
        return pd.Series("", index=df.index)
    text = df[keys].astype(str)
    return text.apply(lambda row: "\x1f".join(row), axis=1)


def _ratios(
    df: pd.DataFrame, reference: str, window: str, metric: str = "rms_acc_weighted"
) -> pd.Series:
    """Per row, ``metric`` of ``window`` over the reference controller's on the same load,
    road and speed (NaN where either run failed or the reference has no such run)."""
    ctrl = _controllers(df)
    names = ctrl.unique().tolist()
    if reference not in names:
        raise SweepError(
            f"reference = {reference!r}: not a controller of the sweep (valid: "
            f"{', '.join(_controller_order(names))})"
        )
    column = f"{window}.{metric}"
    key = _pair_key(df)
    is_ref = ctrl == reference
    if key[is_ref].duplicated().any():
        raise SweepError(
            f"reference = {reference!r}: several of its runs share a load, road and speed "
            "(the sweep varies a field of the controller itself); compare within a sweep "
            "that runs it once per point"
        )
    value = df[column].astype(float).where(~df["failed"].astype(bool))
    ref = pd.Series(value[is_ref].to_numpy(), index=key[is_ref].to_numpy())
    return value / key.map(ref).astype(float)


def relative_to_reference(
    df: pd.DataFrame, reference: str = DEFAULT_REFERENCE, window: str = "steady"
) -> pd.DataFrame:
    """Per controller, relative to the ``reference`` controller's run on the same load,
    road and speed (every non-controller column of the table equal, road seed included):
    ``runs``, ``failed`` (status != ok) and ``failures`` (``"status: n"``, ``;``-joined),
    ``pairs`` (runs whose ratio exists: both finished), the ``ratio_mean`` and worst
    ``ratio_max`` of the weighted RMS body acceleration (eq. 98) of ``window`` to the
    reference's, ``ratio_below_1`` (share of the pairs better than the reference), and over
    the runs that finished: the largest max|RSD| and max|RTF| (-) and ``rms_u`` (V), the RMS
    valve voltage over all of them (``sqrt(mean(rms_u^2))``: the windows are equally long)."""
    if window not in WINDOW_NAMES:
        raise ValueError(f"window = {window!r}: valid: {', '.join(WINDOW_NAMES)}")
    ratio = _ratios(df, reference, window)
    ctrl = _controllers(df)
    rows = []
    for name in _controller_order(ctrl.unique().tolist()):
        mine = ctrl == name
        sub = df[mine]
        failed = sub["failed"].astype(bool)
        ok = sub[~failed]
        r = ratio[mine].to_numpy(float)
        r = r[np.isfinite(r)]
        counts = sub.loc[failed, "status"].astype(str).value_counts()
        u = ok[f"{window}.rms_u"].to_numpy(float)
        u = u[np.isfinite(u)]

        def largest(metric: str, ok: pd.DataFrame = ok) -> float:
            v = ok[f"{window}.{metric}"].to_numpy(float)
            v = v[np.isfinite(v)]
            return float(np.abs(v).max()) if v.size else math.nan

        rows.append(
            {
                "controller": name,
                "runs": len(sub),
                "failed": int(failed.sum()),
                "failures": "; ".join(f"{s}: {int(n)}" for s, n in counts.items()),
                "pairs": int(r.size),
                "ratio_mean": float(r.mean()) if r.size else math.nan,
                "ratio_max": float(r.max()) if r.size else math.nan,
                "ratio_below_1": float((r < 1.0).mean()) if r.size else math.nan,
                "max_abs_rsd": largest("max_abs_rsd"),
                "max_abs_rtf": largest("max_abs_rtf"),
                "rms_u": float(np.sqrt(np.mean(u**2))) if u.size else math.nan,
            }
        )
    return pd.DataFrame(rows, columns=[c for c, _, _ in RELATIVE_COLUMNS])


def relative_markdown(table: pd.DataFrame, reference: str, window: str) -> str:
    """The relative table as Markdown (with what its columns mean)."""
    heads = [h + (f" ({u})" if u and u != "-" else "") for _, h, u in RELATIVE_COLUMNS]
    lines = [
        f"## Relative to `{reference}` on the same load, road and speed",
        "",
        "| " + " | ".join(h.replace("|", "\\|") for h in heads) + " |",
        "|---|" + "---:|" * (len(heads) - 2) + "---:|",
    ]
    for r in table.to_dict("records"):
        cells = [
            str(r["controller"]), str(r["runs"]), str(r["failed"]), r["failures"] or "-",
            str(r["pairs"]), _fmt(r["ratio_mean"], ".3f"), _fmt(r["ratio_max"], ".3f"),
            _pct(r["ratio_below_1"]), _fmt(r["max_abs_rsd"], ".3f"),
            _fmt(r["max_abs_rtf"], ".3f"), _fmt(r["rms_u"], ".2f"),
        ]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Metrics of the `{window}` window. Ratio: the weighted RMS body acceleration "
        f"(W(s), eq. 98) of a run over the `{reference}` run on the same load, road (the "
        "same seed) and speed; mean and worst over the pairs where both finished. "
        "max|RSD|, max|RTF| (ratios to their limits: < 1 is within) and the RMS valve "
        "voltage are over the runs that finished; failed: status != ok.",
        "",
    ]
    return "\n".join(lines)


def _plot_relative(out: Path, df: pd.DataFrame, reference: str, window: str) -> dict[str, Path]:
    """Heat maps of the mean ratio to the reference per controller (class x mass) and box
    plots of the ratios; returns the written PNGs by file name."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure

    ratio = _ratios(df, reference, window)
    ctrl = _controllers(df)
    others = [c for c in _controller_order(ctrl.unique().tolist()) if c != reference]
    written: dict[str, Path] = {}
    if not others:
        return written
    heat = {c: cells for c, cells in _heat_table(df, window, ratio).items() if c != reference}
    finite = np.concatenate(
        [cells.mean.to_numpy(float).ravel() for cells in heat.values()]
    )  # fmt: skip
    finite = finite[np.isfinite(finite)]
    lo = min(float(finite.min()), 0.99) if finite.size else 0.5
    hi = max(float(finite.max()), 1.01) if finite.size else 1.5
    norm = TwoSlopeNorm(vcenter=1.0, vmin=lo, vmax=hi)  # one scale: ratios compare
    ncol = min(3, len(heat))
    nrow = math.ceil(len(heat) / ncol)
    fig = Figure(figsize=(4.4 * ncol, 3.8 * nrow), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol)).ravel()
    image = None
    for ax, (c, cells) in zip(axes, heat.items(), strict=False):
        arr = cells.mean.to_numpy(float)
        image = ax.imshow(np.ma.masked_invalid(arr), aspect="auto", origin="lower",
                          norm=norm, cmap="RdBu_r")  # fmt: skip
        ax.set_xticks(range(arr.shape[1]), [str(x) for x in cells.mean.columns], rotation=30)
        ax.set_yticks(range(arr.shape[0]), [str(y) for y in cells.mean.index])
        ax.set_xlabel("sprung mass (kg)")
        ax.set_ylabel("ISO 8608 class")
        ax.set_title(f"{c} / {reference}")
        ax.set_facecolor("0.85")
        for (i, j), v in np.ndenumerate(arr):
            dark = math.isfinite(v) and abs(float(norm(v)) - 0.5) > 0.3  # deep blue or red
            ax.text(j, i, cells.label(i, j).replace(" (", "\n("), ha="center",
                    va="center", fontsize=7, color="white" if dark else "black")  # fmt: skip
    for ax in axes[len(heat) :]:
        ax.set_visible(False)
    if image is not None:
        label = f"mean ratio of weighted RMS acc. to {reference} ({window})"
        fig.colorbar(image, ax=list(axes[: len(heat)]), label=label)
    name = f"heatmap_ratio_to_{reference}.png"
    FigureCanvasAgg(fig)
    written[name] = save_figure(fig, out / name)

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
    ax.axhline(1.0, color="red", lw=0.8, ls="--")
    ax.set_ylabel(f"weighted RMS acc. / {reference} (-)")
    ax.set_title(f"ratio to {reference} on the same load, road and speed ({window})")
    ax.tick_params(axis="x", labelrotation=20)
    name = f"ratio_to_{reference}.png"
    FigureCanvasAgg(fig)
    written[name] = save_figure(fig, out / name)
    return written


def write_relative(
    out_dir: str | Path, df: pd.DataFrame | None = None, *,
    reference: str = DEFAULT_REFERENCE, window: str = "steady", plots: bool = True,
) -> dict[str, Path]:  # fmt: skip
    """Write :func:`relative_to_reference` of the sweep in ``out_dir`` (its
    ``results.parquet`` unless ``df`` is given) as ``relative_to_REFERENCE.md``, ``.csv``
    and ``.json`` (with the reference, window and column units) and, with ``plots``, its
    heat map and box plot. Returns the written files by name."""
    out = Path(out_dir)
    if df is None:
        path = out / "results.parquet"
        if not path.exists():
            raise SweepError(f"{out}: no results.parquet (run the sweep first)")
        df = pd.read_parquet(path)
    table = relative_to_reference(df, reference, window)
    stem = f"relative_to_{reference}"
    written: dict[str, Path] = {}
    if plots:
        written.update(_plot_relative(out, df, reference, window))
    written[f"{stem}.csv"] = write_text(out / f"{stem}.csv", table.to_csv(index=False))
    written[f"{stem}.json"] = write_json(
        out / f"{stem}.json",
        {
            "reference": reference,
            "window": window,
            "units": {c: u for c, _, u in RELATIVE_COLUMNS if u},
            "controllers": table.to_dict("records"),  # NaN -> null
        },
    )
    text = relative_markdown(table, reference, window)
    images = [n for n in written if n.endswith(".png")]
    text += "\n".join(f"![{n}]({n})" for n in images) + ("\n" if images else "")
    written[f"{stem}.md"] = write_text(out / f"{stem}.md", text)
    return written
