"""``report.html`` of a finished sweep (``sweep --report``, ``robustness``): the summary
per controller with its flagged runs counted, the table relative to passive, the runs
that were flagged or failed one by one, the figures of :func:`.analysis.plot_sweep` and
the resolved sweep and base scenario (built with :mod:`..report`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..report import (
    REPORT_NAME,
    Cell,
    Report,
    Table,
    captioned,
    figure_files,
    fmt,
    write_report,
)
from .axes import level_text, sweep_axes
from .flags import FLAGS, run_flags
from .relative import DEFAULT_REFERENCE, controllers, has_reference, ratios, relative_to_reference

if TYPE_CHECKING:
    import pandas as pd

    from .spec import SweepSpec

__all__ = ["MAX_FLAGGED_ROWS", "sweep_report", "write_sweep_report"]

#: The flagged or failed runs listed one by one (the first ones, in the sweep's order).
MAX_FLAGGED_ROWS = 100
_LETTERS = "; ".join(f"{f.letter}: {f.meaning}" for f in FLAGS)


def _num(value: Any) -> Cell:
    return Cell(fmt(value), "num")


def _percent(value: Any) -> Cell:
    ok = isinstance(value, int | float) and math.isfinite(value)
    return Cell(f"{100.0 * value:.1f} %" if ok else "n/a", "num")


def _count(k: int, n: int) -> Cell:
    """``k/n``, marked when ``k > 0``."""
    return Cell(f"{k}/{n}", "num no" if k else "num")


def _captions(axes: Sequence[Any], window: str) -> dict[str, str]:
    ref = DEFAULT_REFERENCE
    over = ""
    if len(axes) >= 2:
        over = f"{axes[0].label} (columns) x {axes[1].label} (rows)"
        if len(axes) > 2:
            over += "; averaged over " + ", ".join(a.label for a in axes[2:])
    one = axes[0].label if axes else ""
    return {
        "boxplots.png": "Per controller: the distributions of the weighted RMS acceleration, "
        f"max|RSD| and max|RTF| over the runs that finished ('{window}' window; dashed: the "
        "limits at 1).",
        "lines_rms_acc_weighted.png": f"Against {one}: per controller the mean (line) and the "
        "spread, min..max (band), over the runs of each point (seeds, other samples) of the "
        f"weighted RMS body acceleration, its ratio to {ref}, max|RTF| (dashed: lift-off) and "
        "max|u| (dashed: the voltage limit). Open markers on the first panel: a run of the "
        "point is flagged (triangle: tyre lift-off; square: the valve at its voltage limit; "
        "diamond: the funnel left); failed runs are counted at the top.",
        "heatmap_rms_acc_weighted.png": "Heat maps of the mean weighted RMS body acceleration "
        f"(m/s^2) over {over}; one colour scale for every controller (logarithmic when the "
        f"levels span more than a decade). Letters in a cell: {_LETTERS}; 'k/n failed': runs "
        "that stopped (not in the mean).",
        f"heatmap_ratio_to_{ref}.png": f"Heat maps over {over}: {ref}'s level (m/s^2, grey) "
        f"and every other controller's mean ratio to {ref} on the same load, road and speed, "
        "on one diverging scale centred on 1 and symmetric in log (blue: better than "
        f"{ref}, red: worse). Letters: {_LETTERS}.",
        f"ratio_to_{ref}.png": "Per controller: the distribution of the ratio of its weighted "
        f"RMS body acceleration to {ref} on the same load, road and speed.",
    }


def _summary_table(summary: pd.DataFrame, window: str) -> Table:
    rows = []
    for r in summary.to_dict("records"):
        n = int(r["runs"])
        rows.append(
            [
                Cell(str(r["controller"])),
                _num(n),
                _percent(r["failure_rate"]),
                _percent(r["rejected_rate"]),
                *(_num(r[f"rms_acc_weighted_{s}"]) for s in ("mean", "median", "p95")),
                _num(r["max_abs_rsd_median"]),
                _num(r["max_abs_rsd_max"]),
                _num(r["max_abs_rtf_median"]),
                _num(r["max_abs_rtf_max"]),
                *(_count(int(r[f.key]), n) for f in FLAGS),
            ]
        )
    columns = [
        "controller", "runs", "failed", "rejected",
        "RMS a_w mean (m/s^2)", "RMS a_w median (m/s^2)", "RMS a_w p95 (m/s^2)",
        "max|RSD| median (-)", "max|RSD| max (-)", "max|RTF| median (-)", "max|RTF| max (-)",
        *(f"{f.label} (runs)" for f in FLAGS),
    ]  # fmt: skip
    note = (
        f"Metrics of the '{window}' window; distributions over the runs that finished; "
        "rejected: runs refused before the start. Flagged runs, of all the controller's: "
        + "; ".join(f.meaning for f in FLAGS)
        + f" (the tyre and the valve over the '{window}' window, the funnel over the whole run)."
    )
    return Table("summary", "Per controller", columns, rows, note)


def _relative_table(df: pd.DataFrame, window: str) -> list[Table]:
    if not has_reference(df, DEFAULT_REFERENCE):
        return []
    table = relative_to_reference(df, DEFAULT_REFERENCE, window)
    rows = [
        [
            Cell(str(r["controller"])), _num(int(r["runs"])), _num(int(r["failed"])),
            Cell(r["failures"] or "-"), _num(int(r["pairs"])), _num(r["ratio_mean"]),
            _num(r["ratio_max"]), _percent(r["ratio_below_1"]), _num(r["max_abs_rsd"]),
            _num(r["max_abs_rtf"]), _num(r["rms_u"]),
        ]
        for r in table.to_dict("records")
    ]  # fmt: skip
    columns = [
        "controller", "runs", "failed", "failures (status: runs)", "pairs",
        "RMS a_w / passive, mean (-)", "RMS a_w / passive, worst (-)", "better than passive",
        "max|RSD| (-)", "max|RTF| (-)", "RMS u (V)",
    ]  # fmt: skip
    note = (
        f"Metrics of the '{window}' window. Ratio: a run's weighted RMS body acceleration "
        f"over the {DEFAULT_REFERENCE} run on the same load, road (same seed) and speed; mean "
        "and worst over the pairs where both finished. max|RSD|, max|RTF| and the RMS valve "
        "voltage over the runs that finished; failed: status != ok."
    )
    title = f"Relative to {DEFAULT_REFERENCE} on the same load, road and speed"
    return [Table("relative", title, columns, rows, note)]


def _flagged_table(df: pd.DataFrame, window: str, base: Mapping[str, Any] | None) -> Table:
    """One row per run flagged or failed (the first :data:`MAX_FLAGGED_ROWS`)."""
    axes, repeats = sweep_axes(df)
    flags = run_flags(df, window, base)
    ctrl = controllers(df)
    ratio = ratios(df, DEFAULT_REFERENCE, window) if has_reference(df, DEFAULT_REFERENCE) else None
    hit = flags.any(axis=1) | df["failed"].astype(bool)
    picked = df.index[hit.to_numpy()]
    shown = picked[:MAX_FLAGGED_ROWS]
    acc = df[f"{window}.rms_acc_weighted"].astype(float)
    rows = []
    for i in shown:
        row = [Cell(str(ctrl[i]))]
        row += [Cell(level_text(a.value[i])) for a in axes]
        row += [Cell(str(df.at[i, c])) for c in repeats]
        row.append(Cell(" ".join(f.letter for f in FLAGS if flags.at[i, f.key]) or "-"))
        row.append(Cell(str(df.at[i, "status"]), "no" if df.at[i, "failed"] else ""))
        row.append(_num(float(acc[i])))
        if ratio is not None:
            row.append(_num(float(ratio[i])))
        rows.append(row)
    columns = ["controller", *(a.label for a in axes), *repeats, "flags", "status",
               "RMS a_w (m/s^2)"]  # fmt: skip
    if ratio is not None:
        columns.append(f"/ {DEFAULT_REFERENCE} (-)")
    note = f"Flags: {_LETTERS}. "
    note += (
        f"The first {len(shown)} of {len(picked)} runs." if len(picked) > len(shown)
        else f"{len(picked)} of {len(df)} runs."
    )  # fmt: skip
    return Table("flagged", "Runs flagged or failed", columns, rows, note)


def sweep_report(out: Path, spec: SweepSpec, window: str, figures: Sequence[Path]) -> Report:
    """The page of a finished sweep in ``out``: its per-controller summary (from
    ``results.parquet``), the plots ``figures`` and the resolved sweep and base scenario."""
    import pandas as pd
    import tomli_w

    from ..scenario import load_scenario
    from .analysis import summarize_sweep

    df = pd.read_parquet(out / "results.parquet")
    base = spec.base_dict()
    summary = summarize_sweep(df, window, base)
    status = df["status"].value_counts()
    axes, repeats = sweep_axes(df)
    tables = [
        _summary_table(summary, window),
        *_relative_table(df, window),
        _flagged_table(df, window, base),
        Table("status", "Status", ["status", "runs"],
              [[Cell(str(s)), _num(int(n))] for s, n in status.items()]),
    ]  # fmt: skip
    facts = [
        ("sweep", spec.name),
        *([("description", spec.description)] if spec.description else []),
        ("scenarios", f"{len(df)} ({int(df['failed'].sum())} failed)"),
        ("varied", ", ".join(spec.varied_fields()) or "nothing"),
        ("axes", ", ".join(a.label for a in axes) or "none (one point per controller)"),
        ("repeats", ", ".join(repeats) or "none"),
        ("metrics window", window),
    ]
    spec_toml = tomli_w.dumps(spec.model_dump(mode="json", exclude_none=True))
    base_toml = load_scenario(base).to_toml()
    return Report(
        title=f"Sweep {spec.name}",
        kind="sweep",
        facts=facts,
        tables=tables,
        figures=captioned(figures, _captions(axes, window)),
        sources=[("sweep", spec_toml), ("base scenario", base_toml)],
    )


def write_sweep_report(out: Path, spec: SweepSpec, window: str, written: Sequence[Path]) -> Path:
    """Write ``out/report.html`` of a sweep; ``written``: the files ``plot_sweep`` wrote
    (its PNGs are embedded)."""
    return write_report(sweep_report(out, spec, window, figure_files(written)), out / REPORT_NAME)
