"""Each controller of a finished sweep relative to a reference controller (passive by
default) on the same load, road and speed: :func:`relative_to_reference` (the table),
:func:`relative_markdown` and :func:`write_relative` (``relative_to_REFERENCE.md``,
``.csv`` and ``.json``, and the plots of the ratios: their box plots and, for a sweep
of two axes or more, the heat maps centred on 1, :mod:`.figures`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import write_json, write_text
from ..metric_registry import WINDOW_NAMES
from .columns import STATUS_COLUMNS, is_metric_column
from .spec import SweepError

__all__ = [
    "DEFAULT_REFERENCE",
    "RELATIVE_COLUMNS",
    "controller_order",
    "controllers",
    "has_reference",
    "ratios",
    "relative_markdown",
    "relative_to_reference",
    "write_relative",
]

#: The controller the relative table compares with, unless told otherwise.
DEFAULT_REFERENCE = "passive"


def controller_order(names: Any) -> list[str]:
    """The controllers in the order they first appear (the sweep's list order)."""
    return list(dict.fromkeys(names))


def controllers(df: pd.DataFrame) -> pd.Series:
    """The controller's name of every row."""
    col = "controller.name" if "controller.name" in df else "controller"
    return df[col].astype(str)


def _fmt(value: Any, spec: str = ".4g") -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def _pct(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100.0 * value:.1f} %"


def has_reference(df: pd.DataFrame, reference: str | None) -> bool:
    """Whether the sweep runs ``reference`` and some other controller to compare with it."""
    names = set(controllers(df).unique().tolist())
    return reference is not None and reference in names and len(names) > 1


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


def ratios(
    df: pd.DataFrame, reference: str, window: str, metric: str = "rms_acc_weighted"
) -> pd.Series:
    """Per row, ``metric`` of ``window`` over the reference controller's on the same load,
    road and speed (NaN where either run failed or the reference has no such run)."""
    ctrl = controllers(df)
    names = ctrl.unique().tolist()
    if reference not in names:
        raise SweepError(
            f"reference = {reference!r}: not a controller of the sweep (valid: "
            f"{', '.join(controller_order(names))})"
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


def per_controller(
    df: pd.DataFrame,
    ratio: pd.Series,
    window: str,
    largest: tuple[str, ...] = ("max_abs_rsd", "max_abs_rtf"),
) -> list[dict[str, Any]]:
    """One row per controller (in :func:`controller_order`) of the sweep table ``df``:
    ``runs``, ``failed`` (status != ok), ``failures`` (``"status: n"``, ``;``-joined),
    ``pairs`` (the finite entries of ``ratio``, each run's ratio to its reference run),
    their mean ``ratio_mean``, worst ``ratio_max`` and share below 1 ``ratio_below_1``,
    and over the runs that finished: the largest ``|WINDOW.metric|`` of each of
    ``largest`` (under the metric's name) and ``rms_u`` (V), the RMS valve voltage over all
    of them (``sqrt(mean(rms_u^2))``: the windows are equally long)."""
    ctrl = controllers(df)
    rows = []
    for name in controller_order(ctrl.unique().tolist()):
        mine = ctrl == name
        sub = df[mine]
        failed = sub["failed"].astype(bool)
        ok = sub[~failed]
        r = ratio[mine].to_numpy(float)
        r = r[np.isfinite(r)]
        counts = sub.loc[failed, "status"].astype(str).value_counts()
        u = ok[f"{window}.rms_u"].to_numpy(float)
        u = u[np.isfinite(u)]
        row: dict[str, Any] = {
            "controller": name,
            "runs": len(sub),
            "failed": int(failed.sum()),
            "failures": "; ".join(f"{s}: {int(n)}" for s, n in counts.items()),
            "pairs": int(r.size),
            "ratio_mean": float(r.mean()) if r.size else math.nan,
            "ratio_max": float(r.max()) if r.size else math.nan,
            "ratio_below_1": float((r < 1.0).mean()) if r.size else math.nan,
        }
        for metric in largest:
            v = ok[f"{window}.{metric}"].to_numpy(float)
            v = v[np.isfinite(v)]
            row[metric] = float(np.abs(v).max()) if v.size else math.nan
        row["rms_u"] = float(np.sqrt(np.mean(u**2))) if u.size else math.nan
        rows.append(row)
    return rows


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
    rows = per_controller(df, ratios(df, reference, window), window)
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


def _plot_relative(
    out: Path, df: pd.DataFrame, reference: str, window: str,
    base_scenario: Mapping[str, Any] | None = None,
) -> dict[str, Path]:  # fmt: skip
    """The box plots of the ratios to the reference and, for two axes or more, their
    heat maps; returns the written PNGs by file name."""
    from ..plotting import save_figure
    from .axes import sweep_axes
    from .figures import heat_figure, ratio_box_figure
    from .flags import run_flags

    ratio = ratios(df, reference, window)
    ctrl = controllers(df)
    written: dict[str, Path] = {}
    if len(set(ctrl)) < 2:
        return written
    axes, _ = sweep_axes(df)
    if len(axes) >= 2:
        flags = run_flags(df, window, base_scenario)
        fig = heat_figure(df, ctrl, axes[0], axes[1], window, flags, ratio, reference, axes[2:])
        name = f"heatmap_ratio_to_{reference}.png"
        written[name] = save_figure(fig, out / name)
    name = f"ratio_to_{reference}.png"
    written[name] = save_figure(ratio_box_figure(ratio, ctrl, reference, window), out / name)
    return written


def write_relative(
    out_dir: str | Path, df: pd.DataFrame | None = None, *,
    reference: str = DEFAULT_REFERENCE, window: str = "steady", plots: bool = True,
    base_scenario: Mapping[str, Any] | None = None,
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
        written.update(_plot_relative(out, df, reference, window, base_scenario))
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
