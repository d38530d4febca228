"""``compare``: several ``simulate`` runs side by side, on one self-contained page.

:func:`load_runs` reads the runs' folders (``metrics.json``, ``scenario.toml`` and the
recorded signals, ``timeseries.parquet`` or ``timeseries.csv``); :func:`comparison_table`
is their metrics over one window with units and, against the baseline run, the % change
where a ratio means something (the registry's magnitudes: not margins, flags, window
bounds or counts); :func:`write_comparison` writes the overlaid time series
(``compare_time.png``: body acceleration, suspension travel, tyre load, valve command),
the spectra (``compare_spectrum.png``: the PSD of the body acceleration over the window,
ISO 2631-1 Wk over it), the table (``comparison.md``) and ``report.html`` with all of
it, together or not at all.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ._io import staged_folder, write_text
from .metric_registry import RATIO_METRIC_KEYS, TABLE_METRIC_KEYS, metric, resolve_window

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "COMPARE_FILES",
    "TIME_PANELS",
    "SavedRun",
    "comparison_markdown",
    "compare_report",
    "comparison_table",
    "default_baseline",
    "load_runs",
    "read_signals",
    "time_figure",
    "write_comparison",
]

FloatArray = npt.NDArray[np.float64]

#: The files :func:`write_comparison` writes.
COMPARE_FILES = ("compare_time.png", "compare_spectrum.png", "comparison.md", "report.html")
#: The time panels: (label, unit, how to get it from the signals).
TIME_PANELS: tuple[tuple[str, str, str], ...] = (
    ("body acceleration z_s_ddot", "m/s^2", "z_s_ddot"),
    ("suspension travel z_s - z_u", "m", "travel"),
    ("tyre load: dynamic / static (RTF)", "-", "RTF"),
    ("valve command u", "V", "u"),
)
_SIGNALS = ("t", "z_s", "z_u", "z_s_ddot", "RTF", "u")
_TIMESERIES = ("timeseries.parquet", "timeseries.csv")
_POINTS = 4000  # min/max pairs per drawn line


@dataclasses.dataclass(frozen=True)
class SavedRun:
    """One ``simulate`` output folder: its ``label`` on the page, ``metrics.json``
    (``doc``), ``scenario.toml`` (text and parsed) and the signals the page draws
    (``None``: the run recorded none)."""

    folder: Path
    label: str
    doc: dict[str, Any]
    scenario_toml: str
    scenario: dict[str, Any]
    signals: dict[str, FloatArray] | None

    @property
    def controller(self) -> str:
        return str(self.doc.get("controller", "?"))

    def window(self, window: Any) -> tuple[float, float]:
        """``window`` (``full``, ``steady``, ``(t0, t1)``) in s for this run."""
        start = float(self.scenario.get("metrics", {}).get("steady_start", 0.0))
        return resolve_window(window, start)[1]


def read_signals(folder: Path, names: Sequence[str] = _SIGNALS) -> dict[str, FloatArray] | None:
    """The signals ``names`` of a run's ``timeseries.parquet`` or ``timeseries.csv``
    (the first that exists; ``None`` if the run recorded fewer than 2 samples or none
    of them). ValueError naming the file if neither exists or one cannot be read."""
    import pandas as pd

    for name in _TIMESERIES:
        path = folder / name
        if not path.exists():
            continue
        try:
            if path.suffix == ".parquet":
                import pyarrow.parquet as pq

                have = set(pq.read_schema(path).names)
                df = pd.read_parquet(path, columns=[n for n in names if n in have])
            else:
                df = pd.read_csv(path, usecols=lambda c: c in set(names), dtype=np.float64)
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: cannot read the time series: {exc}") from None
        if len(df) < 2 or "t" not in df:
            return None
        return {c: df[c].to_numpy(dtype=np.float64) for c in df.columns}
    raise ValueError(f"{folder}: no {' or '.join(_TIMESERIES)} (is {folder} a simulate output?)")


def _read_doc(folder: Path) -> tuple[dict[str, Any], str, dict[str, Any]]:
    path = folder / "metrics.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file (is {folder} a simulate output?)") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read: {exc}") from None
    toml_path = folder / "scenario.toml"
    try:
        text = toml_path.read_text(encoding="utf-8")
        scenario = tomllib.loads(text)
    except FileNotFoundError:
        raise ValueError(f"{toml_path}: no such file (is {folder} a simulate output?)") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"{toml_path}: cannot read: {exc}") from None
    return doc, text, scenario


def load_runs(folders: Sequence[Path], *, signals: bool = True) -> list[SavedRun]:
    """The runs of ``folders`` (each once, in order), labelled ``"NAME (controller)"``
    (by the path where two folders share a name and controller)."""
    runs: list[SavedRun] = []
    seen: set[Path] = set()
    for folder in folders:
        if folder in seen:
            continue
        seen.add(folder)
        doc, text, scenario = _read_doc(folder)
        label = f"{folder.name} ({doc.get('controller', '?')})"
        if any(r.label == label for r in runs):
            label = f"{folder} ({doc.get('controller', '?')})"
        data = read_signals(folder) if signals else None
        runs.append(SavedRun(folder, label, doc, text, scenario, data))
    return runs


def window_metrics(runs: Sequence[SavedRun], window: str) -> dict[str, dict[str, float]]:
    """Per run label, its numeric metrics of ``window`` (the key of ``metrics.json``:
    from the recorded signals, or for ``full`` and ``steady`` of a run that recorded
    too little, the online ones of the compiled loop); ValueError naming the file when a
    run has none."""
    out: dict[str, dict[str, float]] = {}
    for run in runs:
        per_window = run.doc.get("metrics") or {}
        metrics = per_window.get(window)
        online = (run.doc.get("online_metrics") or {}).get(window)
        if not isinstance(metrics, dict) and isinstance(online, dict) and len(online) > 1:
            metrics = online
        if not isinstance(metrics, dict):
            have = ", ".join(k for k, v in per_window.items() if v) or "none"
            raise ValueError(
                f"{run.folder / 'metrics.json'}: no metrics for window {window!r} (has: "
                f"{have}; simulate --window adds one)"
            )
        out[run.label] = {k: v for k, v in metrics.items() if isinstance(v, int | float)}
    return out


def comparison_table(runs: Sequence[SavedRun], window: str, baseline: str) -> list[list[str]]:
    """Rows ``[metric, unit, value per run..., % vs baseline per other run...]`` of the
    registry's comparable metrics (:data:`TABLE_METRIC_KEYS`) the runs have; the % is
    ``100 (value - base) / |base|`` for :data:`RATIO_METRIC_KEYS`, ``-`` for the others
    (a margin, whose sign is the event), ``n/a`` where the baseline is 0 or missing."""
    metrics = window_metrics(runs, window)
    keys = [k for k in TABLE_METRIC_KEYS if any(k in m for m in metrics.values())]
    base = metrics[baseline]
    others = [r.label for r in runs if r.label != baseline]
    rows = []
    for k in keys:
        row = [k, metric(k).unit] + [_cell(metrics[r.label].get(k)) for r in runs]
        for label in others:
            b, v = base.get(k), metrics[label].get(k)
            if k not in RATIO_METRIC_KEYS:
                row.append("-")
            elif _finite(b) and _finite(v) and b != 0.0:
                assert b is not None and v is not None
                row.append(f"{100.0 * (v - b) / abs(b):.4g}")
            else:
                row.append("n/a")
        rows.append(row)
    return rows


def table_columns(runs: Sequence[SavedRun], baseline: str) -> list[str]:
    return ["metric", "unit", *(r.label for r in runs)] + [
        f"{r.label} vs {baseline} [%]" for r in runs if r.label != baseline
    ]


def _finite(v: float | None) -> bool:
    return v is not None and math.isfinite(v)


def _cell(v: float | None) -> str:
    return f"{v:.4g}" if _finite(v) else "n/a"


def comparison_markdown(runs: Sequence[SavedRun], window: str, baseline: str) -> str:
    """The table as GitHub-flavoured Markdown (with a trailing newline)."""
    head = table_columns(runs, baseline)
    lines = ["| " + " | ".join(head) + " |", "|:---|:---|" + "---:|" * (len(head) - 2)]
    for row in comparison_table(runs, window, baseline):
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |")
    return "\n".join(lines) + "\n"


def default_baseline(runs: Sequence[SavedRun]) -> str:
    """The first passive run's label, else the first run's."""
    return next((r.label for r in runs if r.controller == "passive"), runs[0].label)


# -- figures ----------------------------------------------------------------------------------
def _envelope(t: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """About :data:`_POINTS` (min, max) pairs of ``y`` over ``t``, in the order they
    occur (the samples after the last whole stretch as they are): a line of screen
    resolution that keeps the peaks."""
    if t.size <= 2 * _POINTS:
        return t, y
    width = t.size // _POINTS
    n = width * _POINTS
    tb, yb = t[:n].reshape(_POINTS, width), y[:n].reshape(_POINTS, width)
    lo, hi = yb.argmin(axis=1), yb.argmax(axis=1)
    first, last = np.minimum(lo, hi), np.maximum(lo, hi)
    rows = np.arange(_POINTS)
    tt = np.column_stack([tb[rows, first], tb[rows, last]]).ravel()
    yy = np.column_stack([yb[rows, first], yb[rows, last]]).ravel()
    return np.concatenate([tt, t[n:]]), np.concatenate([yy, y[n:]])


def _panel_signal(signals: Mapping[str, FloatArray], key: str) -> FloatArray | None:
    if key == "travel":
        if "z_s" in signals and "z_u" in signals:
            return signals["z_s"] - signals["z_u"]
        return None
    return signals.get(key)


def time_figure(runs: Sequence[SavedRun], window: Any) -> Figure:
    """The runs overlaid against time (:data:`TIME_PANELS`); the metrics window shaded,
    the rattle space (+-z_R) and tyre lift-off (RTF = +-1) dashed."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 2.2 * len(TIME_PANELS)))  # a fixed layout: cheaper
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.07, top=0.95, hspace=0.12)
    axes = fig.subplots(len(TIME_PANELS), 1, sharex=True, squeeze=False)[:, 0]
    rattle = {r.scenario.get("plant", {}).get("rattle_space") for r in runs}
    ranges: list[list[float]] = [[] for _ in TIME_PANELS]  # the extremes inside the window
    for k, run in enumerate(runs):
        if run.signals is None:
            continue
        t = run.signals["t"]
        t0, t1 = run.window(window)
        inside = (t >= t0) & (t <= t1)
        for i, (ax, (_, _, key)) in enumerate(zip(axes, TIME_PANELS, strict=True)):
            y = _panel_signal(run.signals, key)
            if y is not None:
                ax.plot(*_envelope(t, y), color=f"C{k}", lw=0.8, label=run.label)
                if inside.any():
                    ranges[i] += [float(np.min(y[inside])), float(np.max(y[inside]))]
    for ax, extremes in zip(axes, ranges, strict=True):  # the window's scale: a start-up
        if extremes and np.all(np.isfinite(extremes)):  # transient may leave the axes
            lo, hi = min(extremes), max(extremes)
            pad = 0.1 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
            ax.set_ylim(lo - pad, hi + pad)
    drawn = [r for r in runs if r.signals is not None]
    if drawn:
        t0, t1 = drawn[0].window(window)
        t_end = max(float(r.signals["t"][-1]) for r in drawn if r.signals is not None)
        if t0 > 0.0 or t1 < t_end:
            for ax in axes:
                ax.axvspan(t0, min(t1, t_end), color="0.9", zorder=0)
    if len(rattle) == 1 and isinstance(next(iter(rattle)), float):
        z_r = float(next(iter(rattle)))
        for sign in (1.0, -1.0):
            axes[1].axhline(sign * z_r, color="tab:red", ls="--", lw=0.8)
    for sign in (1.0, -1.0):
        axes[2].axhline(sign, color="tab:red", ls="--", lw=0.8)
    for ax, (label, unit, _) in zip(axes, TIME_PANELS, strict=True):
        ax.set_ylabel(f"{label} [{unit}]", fontsize="small")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(
        "the runs against time (shaded: the metrics window, which sets the scale; dashed: "
        "the rattle space and tyre lift-off)", fontsize="medium",
    )  # fmt: skip
    return fig


def spectra_figure(runs: Sequence[SavedRun], window: Any) -> tuple[Figure, list[str]]:
    """The PSDs of the runs' body acceleration over ``window``, with |Wk|; and the labels
    of the runs that recorded too little for one."""
    from .spectra import run_spectrum, spectrum_figure

    spectra, left_out = [], []
    for run in runs:
        s = None
        if run.signals is not None and "z_s_ddot" in run.signals:
            s = run_spectrum(run.label, run.signals["t"], run.signals["z_s_ddot"],
                             run.window(window))  # fmt: skip
        if s is None:
            left_out.append(run.label)
        else:
            spectra.append(s)
    title = "PSD of the body acceleration over the metrics window"
    return spectrum_figure(spectra, title), left_out


def write_comparison(
    runs: Sequence[SavedRun], out: Path, window: Any, baseline: str | None = None
) -> list[Path]:
    """Write :data:`COMPARE_FILES` into ``out`` (created), all or none; returns them."""
    from .metric_registry import window_label
    from .plotting import save_figure
    from .report import render_report

    label = window_label(window)
    base = baseline or default_baseline(runs)
    markdown = comparison_markdown(runs, label, base)
    time_fig = time_figure(runs, window)
    psd_fig, left_out = spectra_figure(runs, window)
    with staged_folder(out) as stage:
        figures = [
            save_figure(time_fig, stage / COMPARE_FILES[0]),
            save_figure(psd_fig, stage / COMPARE_FILES[1]),
        ]
        write_text(stage / COMPARE_FILES[2], f"window {label}; baseline {base}\n\n{markdown}")
        report = compare_report(runs, label, base, figures, left_out)
        write_text(stage / COMPARE_FILES[3], render_report(report))
    return [out / name for name in COMPARE_FILES]


_CAPTIONS = {
    COMPARE_FILES[0]: "The runs against time: body acceleration, suspension travel (dashed: "
    "the rattle space +-z_R), dynamic over static tyre load (dashed: lift-off) and the valve "
    "command; the metrics window shaded, and the vertical scale is that of the window (a "
    "start-up transient before it may leave the axes).",
    COMPARE_FILES[1]: "Power spectral density of the body acceleration over the metrics "
    "window (Welch), with the ISO 2631-1 Wk weighting's magnitude over it (right axis): the "
    "band the weighted RMS and the VDV count most (4-8 Hz).",
}


def compare_report(
    runs: Sequence[SavedRun],
    window: str,
    baseline: str,
    figures: Sequence[Path],
    left_out: Sequence[str] = (),
) -> Any:
    """The :class:`~.report.Report` of the comparison (``window``: the metrics' key)."""
    from .report import Cell, Figure, Report, Table, fmt

    columns = table_columns(runs, baseline)
    rows = [
        [Cell(row[0]), Cell(row[1])] + [Cell(c, "num") for c in row[2:]]
        for row in comparison_table(runs, window, baseline)
    ]
    note = (
        f"Metrics of the window '{window}' from each run's metrics.json. '% vs {baseline}': "
        "100 (value - baseline) / |baseline| for the magnitudes; '-' for the funnel margin "
        "(a signed distance, its crossing of 0 the event: no ratio); n/a where the baseline "
        "is 0 or missing."
    )
    facts = [("window", window), ("baseline", baseline)]
    for r in runs:
        sim = r.scenario.get("simulation", {})
        facts.append((r.label, f"{r.doc.get('scenario', '')}: {r.doc.get('status', '')}, "
                      f"t = 0 .. {fmt(r.doc.get('stop_time'))} s, dt = {fmt(sim.get('dt'))} s "
                      f"({r.folder})"))  # fmt: skip
    intro = [f"{len(runs)} runs of simulate compared over the window '{window}'."]
    if left_out:
        intro.append(f"Not in the spectrum (too few recorded samples): {', '.join(left_out)}.")
    return Report(
        title=f"Comparison: {', '.join(r.label for r in runs)}",
        kind="compare",
        facts=facts,
        intro=intro,
        tables=[Table("comparison", f"Metrics ({window})", columns, rows, note)],
        figures=[Figure(p, _CAPTIONS.get(p.name, p.stem)) for p in figures],
        sources=[(f"{r.label}: scenario.toml", r.scenario_toml) for r in runs],
    )
