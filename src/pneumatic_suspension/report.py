"""``report.html``: one self-contained page per run, to open in a browser.

``simulate``, ``reproduce``, ``robustness`` (and ``sweep --report``) write it next to
their other outputs. It is built from what the command already computed or wrote:

* the PNG figures, embedded as base64 ``data:`` URIs (never re-rendered);
* the metrics tables, each metric with its unit (:data:`METRIC_UNITS`);
* for the reproduction, the paper's claims against this run (reproduced or not, and
  why: :func:`pneumatic_suspension.experiments.paper.paper_claims`);
* for a sweep (:mod:`.sweeps.page`), its figures and the per-controller summary;
* for ``compare`` (:mod:`.comparison`), the runs overlaid and their metrics;
* the resolved scenario (TOML, every default filled in), the package version and the
  run's date.

The page fetches nothing (a Content-Security-Policy forbids every source but inline
styles and ``data:`` images), so it opens offline. It is rendered from the Jinja2
template ``templates/report.html.j2`` with autoescaping: every text is HTML-escaped.
It is written atomically (a temporary file renamed over ``report.html``).
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as _dt
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from . import __version__
from ._io import atomic_write
from .metric_registry import METRICS

__all__ = [
    "METRIC_UNITS",
    "REPORT_NAME",
    "Cell",
    "Figure",
    "Report",
    "Table",
    "paper_report",
    "render_report",
    "simulate_report",
    "write_paper_report",
    "write_report",
    "write_simulate_report",
]

#: File name of the page in an output folder.
REPORT_NAME = "report.html"

#: Unit of every metric a command reports ("-": dimensionless; "yes/no": a flag), read
#: from the metric registry; ``e1_settling_time`` is the paper study's name of
#: ``settling_time``.
METRIC_UNITS: dict[str, str] = {
    m.name: "yes/no" if m.kind == "flag" else m.unit for m in METRICS
} | {"e1_settling_time": "s"}

#: Metrics that are flags (1.0/0.0 in the online metrics): shown as yes/no.
_FLAGS = frozenset(k for k, unit in METRIC_UNITS.items() if unit == "yes/no")
#: Metrics whose % change against a baseline means something (the registry's kind
#: ``value``: not margins, flags, window bounds or counts).
RATIO_METRICS = frozenset(m.name for m in METRICS if m.kind == "value") | {"e1_settling_time"}

# Figure files a report embeds, by suffix: (MIME type, leading bytes).
_IMAGE_TYPES = {".png": ("image/png", b"\x89PNG\r\n\x1a\n"), ".svg": ("image/svg+xml", b"<")}

_TEMPLATE = "report.html.j2"


# -- the page model -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Cell:
    """A table cell: its text and an optional CSS class (``num``, ``yes``, ``no``)."""

    text: str
    css: str = ""


@dataclasses.dataclass(frozen=True)
class Table:
    """A titled table; ``key`` names it in the page (``data-table="key"``)."""

    key: str
    title: str
    columns: Sequence[str]
    rows: Sequence[Sequence[Cell]]
    note: str = ""

    def __post_init__(self) -> None:
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(
                    f"table {self.key!r}: row {i} has {len(row)} cells, "
                    f"the header {len(self.columns)}"
                )


@dataclasses.dataclass(frozen=True)
class Figure:
    """A figure file the command wrote (PNG or SVG) and its caption."""

    path: Path
    caption: str


@dataclasses.dataclass(frozen=True)
class Report:
    """Everything on the page. ``sources`` are (label, TOML text) pairs."""

    title: str
    kind: str
    facts: Sequence[tuple[str, str]] = ()
    intro: Sequence[str] = ()
    tables: Sequence[Table] = ()
    figures: Sequence[Figure] = ()
    sources: Sequence[tuple[str, str]] = ()
    version: str = __version__
    created: str = dataclasses.field(
        default_factory=lambda: _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    )


def image_data_uri(path: Path) -> str:
    """``path`` (a PNG or SVG file) as a base64 ``data:`` URI; ValueError if it is not one."""
    kind = _IMAGE_TYPES.get(path.suffix.lower())
    if kind is None:
        raise ValueError(f"{path}: not a figure (valid: {', '.join(sorted(_IMAGE_TYPES))})")
    mime, magic = kind
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the figure: {exc.strerror or exc}") from None
    if not data.lstrip()[: len(magic)] == magic:
        raise ValueError(f"{path}: not a {mime} file")
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def figure_files(written: Sequence[Path]) -> list[Path]:
    """The figures (PNG, SVG) among the files a command ``written``, in order."""
    return [p for p in written if p.suffix.lower() in _IMAGE_TYPES]


def captioned(figures: Sequence[Path], captions: Mapping[str, str]) -> list[Figure]:
    """``figures`` with their ``captions`` by file name (the file's stem when not listed)."""
    return [Figure(p, captions.get(p.name, p.stem)) for p in figures]


def render_report(report: Report) -> str:
    """The HTML page of ``report`` (every text escaped, every figure embedded)."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(Path(__file__).parent / "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    figures = [
        {"name": f.path.name, "caption": f.caption, "uri": image_data_uri(f.path)}
        for f in report.figures
    ]
    return env.get_template(_TEMPLATE).render(report=report, figures=figures)


def write_report(report: Report, path: Path) -> Path:
    """Render ``report`` and write it to ``path`` atomically; returns ``path``."""
    text = render_report(report)  # fully rendered before the file is touched
    atomic_write(path, lambda f: f.write(text))
    return path


# -- formatting ---------------------------------------------------------------------------
def fmt(value: Any) -> str:
    """A value as table text: 4 significant digits, ``n/a`` for missing or not finite."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else "n/a"
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {fmt(v)}" for k, v in value.items())
    return str(value)


def _num(value: Any) -> Cell:
    return Cell(fmt(value), "num")


def _metric_cell(key: str, value: Any) -> Cell:
    if key in _FLAGS and isinstance(value, int | float) and not isinstance(value, bool):
        value = None if not math.isfinite(value) else bool(value)
    if key == "n_samples" and isinstance(value, float) and math.isfinite(value):
        value = int(value)
    return Cell(fmt(value), "" if isinstance(value, bool) else "num")


def _percent(value: Any) -> str:
    if not isinstance(value, int | float) or not math.isfinite(value):
        return "n/a"
    return f"{100.0 * value:.1f} %"


def _union(dicts: Sequence[Mapping[str, Any]]) -> list[str]:
    keys: list[str] = []
    for d in dicts:
        keys += [k for k in d if k not in keys]
    return keys


def metrics_table(
    key: str, title: str, windows: Mapping[str, Mapping[str, Any]], note: str = ""
) -> Table:
    """Metric rows (name, unit) x one column per window."""
    names = list(windows)
    rows = [
        [Cell(m), Cell(METRIC_UNITS.get(m, ""))]
        + [_metric_cell(m, windows[w].get(m)) for w in names]
        for m in _union(list(windows.values()))
    ]
    return Table(key, title, ["metric", "unit", *names], rows, note)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read it for the report: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a JSON object")
    return data


# -- simulate -----------------------------------------------------------------------------
_SIMULATE_CAPTIONS = {
    "response.png": "The response: body displacement and acceleration, RSD, RTF, valve "
    "voltage and road.",
    "controller.png": "The controller's internals (observer estimates, funnel, "
    "transformed errors, network).",
    "spectrum.png": "Power spectral density of the body acceleration (Welch) with the ISO "
    "2631-1 Wk weighting's magnitude over it (right axis): where the comfort weighting "
    "counts the vibration most (4-8 Hz).",
}


def simulate_report(out: Path, figures: Sequence[Path]) -> Report:
    """The page of a ``simulate`` output folder, from its ``metrics.json``,
    ``scenario.toml`` and the PNG ``figures`` the command wrote."""
    doc = _read_json(out / "metrics.json")
    toml_text = (out / "scenario.toml").read_text(encoding="utf-8")
    scenario = tomllib.loads(toml_text)
    sim = scenario.get("simulation", {})
    road = scenario.get("road", {})
    facts = [
        ("scenario", str(doc.get("scenario", ""))),
        ("controller", str(doc.get("controller", ""))),
        ("status", str(doc.get("status", ""))),
        ("stopped at", f"{fmt(doc.get('stop_time'))} s"),
        ("duration, step", f"{fmt(sim.get('duration'))} s, dt = {fmt(sim.get('dt'))} s"),
        ("road", fmt(road)),
    ]
    if doc.get("message"):
        facts.insert(3, ("message", str(doc["message"])))
    if scenario.get("description"):
        facts.insert(1, ("description", str(scenario["description"])))
    offline = doc.get("metrics") or {}
    online = doc.get("online_metrics") or {}
    computed = {w: m for w, m in offline.items() if isinstance(m, Mapping)}
    # the online metrics (every RK4 step) where the recording gave none (record_every
    # = 0, a window with too few recorded samples): one table, not two of the same
    fallback = {w: m for w, m in online.items() if m and w not in computed and len(m) > 1}
    windows = {**computed, **{f"{w} (online)": m for w, m in fallback.items()}}
    tables = []
    if windows:
        note = "Computed from the recorded signals (the saved time series); a window runs from "
        note += "window_start to window_end."
        if fallback:
            note += (
                f" The '(online)' columns ({', '.join(fallback)}): accumulated inside the "
                "compiled loop at every RK4 step, the recording having too few samples."
            )
        missing = [w for w in offline if w not in windows and w not in fallback]
        if missing:
            note += f" Not computed: {', '.join(missing)} (too few samples)."
        tables.append(metrics_table("metrics", "Metrics", windows, note))
    return Report(
        title=f"{doc.get('scenario', '')}: {doc.get('controller', '')}",
        kind="simulate",
        facts=facts,
        tables=tables,
        figures=captioned(figures, _SIMULATE_CAPTIONS),
        sources=[("scenario.toml", toml_text)],
    )


def write_simulate_report(out: Path, written: Sequence[Path]) -> Path:
    """Write ``out/report.html`` of a ``simulate`` run; ``written``: the files it wrote
    (its PNGs are embedded)."""
    return write_report(simulate_report(out, figure_files(written)), out / REPORT_NAME)


# -- the paper reproduction ---------------------------------------------------------------
def claims_table(claims: Sequence[Mapping[str, Any]]) -> Table:
    """The paper's claims: paper vs this run, reproduced or not, and why."""
    rows = [
        [
            Cell(str(c["claim"])),
            Cell(str(c["paper"])),
            Cell(fmt(c["this_run"])),
            Cell("yes", "yes") if c["reproduced"] else Cell("no", "no"),
            Cell(str(c["why"])),
        ]
        for c in claims
    ]
    columns = ["claim", "paper", "this run", "reproduced", "why"]
    return Table("claims", "The paper's claims", columns, rows)


@dataclasses.dataclass(frozen=True)
class PaperStudy:
    """What the reproduction's page needs to know of the study (given by
    :mod:`pneumatic_suspension.experiments.paper`, which this module never imports):
    display ``labels`` of the controllers, the table rows ``md_keys``, the start of the
    steady window (s) and the figure ``captions`` by file stem."""

    labels: Mapping[str, str]
    md_keys: Sequence[str]
    steady_start: float
    captions: Mapping[str, str]


def paper_report(
    report: Mapping[str, Any], out: Path, scenarios: Mapping[str, str], study: PaperStudy
) -> Report:
    """The page of the reproduction: ``report`` is the ``metrics.json`` content,
    ``scenarios`` the TOML of each controller's scenario."""
    from .metrics import comparison_table

    LABELS, MD_KEYS, STEADY_START = study.labels, study.md_keys, study.steady_start  # noqa: N806

    ctrl = report["controllers"]
    claims = report.get("claims") or []
    n_ok = sum(bool(c["reproduced"]) for c in claims)
    intro = [
        "The paper's section 4 study: passive, traditional backstepping, ESO backstepping "
        "and the proposed controller on the section 4.1 set-up."
    ]
    if claims:
        intro.append(f"{n_ok} of {len(claims)} of the paper's claims reproduced by this run.")
    else:
        intro.append(f"No claims judged: the run is shorter than t = {STEADY_START:g} s.")
    facts = [
        ("scenario", str(report["scenario"])),
        ("duration, step", f"{fmt(report['duration_s'])} s, dt = {fmt(report['dt_s'])} s"),
    ]
    runtime = report.get("runtime_s") or {}
    for c, entry in ctrl.items():
        status = str(entry.get("status", ""))
        if entry.get("message"):
            status += f": {entry['message']}"
        if c in runtime:
            status += f" ({fmt(runtime[c])} s wall time)"
        facts.append((LABELS.get(c, c), status))
    tables = [claims_table(claims)] if claims else []
    for window, what in (("full", "the whole run"), ("steady", f"t >= {STEADY_START:g} s")):
        runs = {LABELS.get(c, c): ctrl[c][window] for c in ctrl if ctrl[c].get(window)}
        if "Passive" not in runs:
            continue
        keys = [k for k in MD_KEYS if any(k in r for r in runs.values())]
        keys += [k for k in ("ppf_violated",) if any(k in r for r in runs.values())]
        frame = comparison_table(runs, baseline="Passive", keys=keys)
        rows = []
        for k in keys:
            row = [Cell(k), Cell(METRIC_UNITS.get(k, ""))]
            row += [_metric_cell(k, runs[name].get(k)) for name in runs]
            row += [
                _num(frame.at[k, col]) if k in RATIO_METRICS else Cell("-", "num")
                for col in frame.columns
                if col not in runs
            ]
            rows.append(row)
        columns = ["metric", "unit", *runs, *(c for c in frame.columns if c not in runs)]
        tables.append(
            Table(
                f"metrics-{window}",
                f"Metrics over {what} (window {window})",
                columns,
                rows,
                "'vs Passive [%]': 100 (value - passive) / |passive|, for the magnitudes "
                "('-': no ratio of a margin or a flag). ppf_min_margin: the "
                "smallest distance of e1 to the paper's funnel (negative: outside; measured "
                "against the paper's funnel for the controllers without one too).",
            )
        )
    captions = dict(study.captions)
    figures = [
        Figure(out / name, captions.get(Path(name).stem, Path(name).stem))
        for name in report.get("figures") or []
    ]
    return Report(
        title="Paper reproduction",
        kind="reproduce",
        facts=facts,
        intro=intro,
        tables=tables,
        figures=figures,
        sources=[(f"{LABELS.get(c, c)} ({c})", text) for c, text in scenarios.items()],
    )


def write_paper_report(
    out: Path, report: Mapping[str, Any], scenarios: Mapping[str, str], study: PaperStudy
) -> Path:
    """Write ``out/report.html`` of the reproduction (see :func:`paper_report`)."""
    return write_report(paper_report(report, out, scenarios, study), out / REPORT_NAME)
