"""The analysis of a finished sweep: per-controller summaries with the runs flagged
(:mod:`.flags`), ``summary.md`` and the figures (:mod:`.figures`): box plots, and by the
sweep's axes (:mod:`.axes`) lines over one axis or heat maps over two; each controller
relative to a reference controller (passive by default) on the same load, road and
speed (:mod:`.relative`: ``relative_to_REFERENCE.md/.csv/.json`` and its plots)."""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import write_text
from ..metric_registry import WINDOW_NAMES
from .axes import Axis, level_text, sweep_axes
from .flags import FLAGS, base_scenario_of, cell_letters, run_flags
from .relative import (
    DEFAULT_REFERENCE,
    RELATIVE_COLUMNS,
    _fmt,
    _pct,
    controller_order,
    controllers,
    has_reference,
    ratios,
    relative_markdown,
    relative_to_reference,
    write_relative,
)
from .spec import SweepError

__all__ = [
    "DEFAULT_REFERENCE",
    "RELATIVE_COLUMNS",
    "has_reference",
    "plot_sweep",
    "relative_markdown",
    "relative_to_reference",
    "summarize_sweep",
    "write_relative",
]

_SUMMARY_METRICS = (
    ("rms_acc_weighted", "weighted RMS acceleration", "m/s^2"),
    ("max_abs_rsd", "max|RSD|", "ratio to the limit (-)"),
    ("max_abs_rtf", "max|RTF|", "ratio to the limit (-)"),
)


def summarize_sweep(
    df: pd.DataFrame, window: str = "steady", base_scenario: Mapping[str, Any] | None = None
) -> pd.DataFrame:
    """Per controller: runs, failure and PPF-violation rates, the distribution of the
    weighted RMS acceleration (m/s^2), max|RSD| and max|RTF| over the runs that finished
    (metrics of ``window``), and the runs flagged (:mod:`.flags`: ``lift_off``,
    ``saturated`` (against ``base_scenario``'s voltage limit unless the table has it),
    ``funnel_left``)."""
    if window not in WINDOW_NAMES:
        raise ValueError(f"window = {window!r}: valid: {', '.join(WINDOW_NAMES)}")
    ctrl = controllers(df)
    flags = run_flags(df, window, base_scenario)
    rows = []
    for name in controller_order(ctrl.unique().tolist()):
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
        for flag in FLAGS:
            row[flag.key] = int(flags.loc[ctrl == name, flag.key].sum())
        rows.append(row)
    return pd.DataFrame(rows)


def _flag_counts(r: Mapping[Any, Any]) -> str:
    return " | ".join(f"{r[f.key]}/{r['runs']}" for f in FLAGS)


def _axis_tables(df: pd.DataFrame, axes: Sequence[Axis], flags: pd.DataFrame,
                 window: str) -> list[str]:  # fmt: skip
    """Markdown: the mean weighted RMS acceleration per controller over the first axis
    (one axis: with its min..max) or the first two (rows: the second), with the flags'
    letters and the failed runs of each point."""
    if not axes:
        return []
    ctrl = controllers(df)
    value = df[f"{window}.rms_acc_weighted"].where(~df["failed"].astype(bool))
    frame = pd.DataFrame({"c": ctrl, "v": value, "f": df["failed"].astype(int)}).join(flags)
    x = axes[0]
    lines = [f"## Mean weighted RMS acceleration (m/s^2, `{window}`) by {x.label}"
             + (f" x {axes[1].label}" if len(axes) > 1 else ""), ""]  # fmt: skip
    if len(axes) > 2:
        rest = ", ".join(a.label for a in axes[2:])
        lines += [f"Averaged over {rest}.", ""]
    lines += ["Letters: " + "; ".join(f"{f.letter}: {f.meaning}" for f in FLAGS) + ".", ""]

    def cell(sub: pd.DataFrame) -> str:
        if sub.empty:
            return "-"
        v = sub["v"].dropna()
        text = f"{v.mean():.4g}" if v.size else "all failed"
        if len(axes) == 1 and v.size > 1:
            text += f" ({v.min():.3g}..{v.max():.3g})"
        letters = cell_letters(sub)
        text += f" {letters}" if letters else ""
        k = int(sub["f"].sum())
        return text + (f" ({k}/{len(sub)} failed)" if 0 < k < len(sub) else "")

    xs = frame.assign(x=x.value)
    if len(axes) == 1:
        names = controller_order(ctrl.unique().tolist())
        lines += [f"| {x.label} | " + " | ".join(names) + " |",
                  "|---|" + "---:|" * len(names)]  # fmt: skip
        for level in x.levels:
            row = [cell(xs[(xs["x"] == level) & (xs["c"] == n)]) for n in names]
            lines.append(f"| {level_text(level)} | " + " | ".join(row) + " |")
        return [*lines, ""]
    y = axes[1]
    xs = xs.assign(y=y.value)
    for name in controller_order(ctrl.unique().tolist()):
        cols = [level_text(v) for v in x.levels]
        lines += [f"### {name}", "", f"| {y.label} | " + " | ".join(cols) + " |",
                  "|---|" + "---:|" * len(cols)]  # fmt: skip
        for level in y.levels:
            row = [cell(xs[(xs["c"] == name) & (xs["y"] == level) & (xs["x"] == lx)])
                   for lx in x.levels]  # fmt: skip
            lines.append(f"| {level_text(level)} | " + " | ".join(row) + " |")
        lines.append("")
    return lines


def _summary_markdown(
    name: str, df: pd.DataFrame, summary: pd.DataFrame, window: str, axis_lines: list[str],
    images: Sequence[str], relative: str = "",
) -> str:  # fmt: skip
    flag_heads = " | ".join(f.label for f in FLAGS)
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
        f"max\\|RTF\\| median | max\\|RTF\\| max | RTF < 1 | {flag_heads} |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        + "---:|" * len(FLAGS),
    ]
    for r in summary.to_dict("records"):
        lines.append(
            f"| {r['controller']} | {r['runs']} | {_pct(r['failure_rate'])} | "
            f"{_pct(r['ppf_violation_rate'])} | {_pct(r['rejected_rate'])} | "
            f"{_fmt(r['rms_acc_weighted_mean'])} | {_fmt(r['rms_acc_weighted_median'])} | "
            f"{_fmt(r['rms_acc_weighted_p95'])} | {_fmt(r['max_abs_rsd_median'])} | "
            f"{_fmt(r['max_abs_rsd_max'])} | {_pct(r['max_abs_rsd_below_1'])} | "
            f"{_fmt(r['max_abs_rtf_median'])} | {_fmt(r['max_abs_rtf_max'])} | "
            f"{_pct(r['max_abs_rtf_below_1'])} | {_flag_counts(r)} |"
        )
    lines += ["", "PPF violations: runs stopped because e1 left the funnel (n/a: the "
              "controller has no funnel); rejected: runs refused before the start (e.g. the "
              "initial error outside the funnel). Flagged runs, of all: "
              + "; ".join(f.meaning for f in FLAGS) + ".", ""]  # fmt: skip
    if relative:
        lines += [relative]
    lines += axis_lines
    status = df["status"].value_counts()
    lines += ["## Status", "", "| status | runs |", "|---|---:|"]
    lines += [f"| {s} | {int(c)} |" for s, c in status.items()]
    lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in images] + [""]
    return "\n".join(lines)


def _read(out: Path) -> tuple[pd.DataFrame, str, dict[str, Any] | None]:
    from .store import results_metadata

    path = out / "results.parquet"
    if not path.exists():
        raise SweepError(f"{out}: no results.parquet (run the sweep first)")
    df = pd.read_parquet(path)
    name = out.name
    manifest = out / "sweep.json"
    if manifest.exists():
        with contextlib.suppress(OSError, ValueError):
            name = json.loads(manifest.read_text(encoding="utf-8")).get("name", name)
    base = None
    with contextlib.suppress(OSError, ValueError):
        base = base_scenario_of(results_metadata(out))
    return df, name, base


def plot_sweep(
    out_dir: str | Path, *, window: str = "steady", reference: str | None = DEFAULT_REFERENCE
) -> dict[str, Path]:
    """Analyse ``DIR/results.parquet`` and write ``DIR/summary.md`` (per controller:
    failure / PPF-violation rates, distributions, flagged runs; the level per point of
    the sweep's axes), ``DIR/boxplots.png`` and, by the sweep's axes (:mod:`.axes`):
    ``DIR/lines_rms_acc_weighted.png`` for one axis, ``DIR/heatmap_rms_acc_weighted.png``
    for two or more (the first two; one colour scale, m/s^2). When the sweep runs the
    ``reference`` controller and others, also :func:`write_relative` (the table relative
    to it, also in ``summary.md``, its box plots and, for two axes, its heat maps centred
    on 1); the one-axis lines then show the ratio too. Returns the written files."""
    from ..plotting import save_figure
    from .figures import box_figure, heat_figure, line_figure
    from .flags import voltage_limits

    out = Path(out_dir)
    df, name, base = _read(out)
    summary = summarize_sweep(df, window, base)
    flags = run_flags(df, window, base)
    ctrl = controllers(df)
    axes, _ = sweep_axes(df)
    relative = has_reference(df, reference)
    written: dict[str, Path] = {}
    written["boxplots.png"] = save_figure(box_figure(df, ctrl, window), out / "boxplots.png")
    if len(axes) == 1:
        ratio = ratios(df, reference, window) if relative and reference else None
        limits = voltage_limits(df, base)
        limit = float(limits.max()) if np.isfinite(limits).any() else None
        fig = line_figure(df, ctrl, axes[0], window, flags, ratio,
                          reference if relative else None, limit)  # fmt: skip
        written["lines_rms_acc_weighted.png"] = save_figure(fig, out / "lines_rms_acc_weighted.png")
    elif len(axes) >= 2:
        fig = heat_figure(df, ctrl, axes[0], axes[1], window, flags, rest=axes[2:])
        written["heatmap_rms_acc_weighted.png"] = save_figure(
            fig, out / "heatmap_rms_acc_weighted.png"
        )
    relative_text = ""
    if relative:
        assert reference is not None
        written.update(write_relative(out, df, reference=reference, window=window,
                                      base_scenario=base))  # fmt: skip
        relative_text = relative_markdown(relative_to_reference(df, reference, window),
                                          reference, window)  # fmt: skip
    images = [n for n in written if n.endswith(".png")]
    text = _summary_markdown(name, df, summary, window, _axis_tables(df, axes, flags, window),
                             images, relative_text)  # fmt: skip
    write_text(out / "summary.md", text)
    written["summary.md"] = out / "summary.md"
    return written
