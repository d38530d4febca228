"""report.html: the builder (escaping, embedded figures, nothing fetched, atomic write) and
the pages of simulate, reproduce, sweep --report and robustness in headless chromium."""

from __future__ import annotations

import base64
import html.parser
import json
import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from pneumatic_suspension import cli
from pneumatic_suspension.experiments import paper
from pneumatic_suspension.experiments.paper_figures import FIGURES, LABELS
from pneumatic_suspension.metric_registry import TABLE_METRIC_KEYS
from pneumatic_suspension.report import (
    METRIC_UNITS,
    REPORT_NAME,
    Cell,
    Figure,
    Report,
    Table,
    fmt,
    render_report,
    write_report,
)
from pneumatic_suspension.scenario import paper_scenario, set_dotted

HOSTILE = "<script>alert('x')</script> & \"q\" <img src=http://example.com/a.png>"
URL = re.compile(r"(?i)\b(?:https?|ftp)://|//[a-z0-9-]+\.[a-z]")
SHORT = {"simulation.duration": 0.4, "simulation.dt": 5.0e-4, "metrics.steady_start": 0.2}


# -- parsing the page without a browser ----------------------------------------------------
class _Page(html.parser.HTMLParser):
    """Tags, attributes and text of a page, and its tables as lists of rows of cell texts."""

    def __init__(self, text: str) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []
        self.tables: dict[str, list[list[str]]] = {}
        self._table: str | None = None
        self._row: list[str] | None = None
        self._cell: list[str] | None = None
        self._in_body = False
        self.feed(text)
        self.close()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "table":
            self._table = a.get("data-table") or ""
            self.tables[self._table] = []
        elif tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._row is not None and self._cell is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        elif tag == "tr" and self._row is not None and self._table is not None:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == "tbody":
            self._in_body = False

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)

    def images(self) -> list[dict[str, str | None]]:
        return [a for t, a in self.tags if t == "img"]


def png(path: Path, colour: str = "tab:red") -> Path:
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(2, 1.5))
    fig.subplots().plot([0, 1], [1, 0], color=colour)
    fig.savefig(path, format="png", dpi=50)
    return path


def hostile_report(tmp_path: Path) -> tuple[Report, list[Path]]:
    figures = [png(tmp_path / "a.png"), png(tmp_path / "b.png", "tab:blue")]
    report = Report(
        title=HOSTILE,
        kind="test",
        facts=[("name " + HOSTILE, HOSTILE)],
        intro=[HOSTILE],
        tables=[
            Table(
                "t", "T " + HOSTILE, ["a", "b"], [[Cell(HOSTILE), Cell("1", "num")]], note=HOSTILE
            )
        ],
        figures=[Figure(p, HOSTILE) for p in figures],
        sources=[("scenario " + HOSTILE, f'name = "{HOSTILE}"\n')],
    )
    return report, figures


# -- the builder ---------------------------------------------------------------------------
def test_every_text_is_escaped(tmp_path: Path) -> None:
    report, _ = hostile_report(tmp_path)
    page = render_report(report)
    assert "<script" not in page and "<img src=http" not in page
    assert "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &#34;q&#34;" in page
    parsed = _Page(page)
    # no tag came from the text: one img per figure, no script, the text reads back as given
    assert [t for t, _ in parsed.tags].count("script") == 0
    assert len(parsed.images()) == 2
    text = "".join(parsed.text)
    assert text.count(HOSTILE) >= 7  # title (2x), intro, fact, cell, note, captions, source
    assert parsed.tables["t"] == [[HOSTILE, "1"]]
    assert parsed.tables["facts"] == [["name " + HOSTILE, HOSTILE]]
    for img in parsed.images():
        assert img["alt"] == HOSTILE


def test_every_figure_is_embedded_byte_for_byte_and_nothing_is_fetched(tmp_path: Path) -> None:
    report, figures = hostile_report(tmp_path)
    page = render_report(report)
    sources = [img["src"] or "" for img in _Page(page).images()]
    assert len(sources) == len(figures)
    for src, path in zip(sources, figures, strict=True):
        head, data = src.split(",", 1)
        assert head == "data:image/png;base64"
        assert base64.b64decode(data, validate=True) == path.read_bytes()
    plain = render_report(Report("plain", "test", figures=[Figure(p, "c") for p in figures]))
    assert not URL.search(plain), URL.search(plain)
    csp = [a for t, a in _Page(page).tags if a.get("http-equiv") == "Content-Security-Policy"]
    assert csp and csp[0]["content"] == (
        "default-src 'none'; img-src data:; style-src 'unsafe-inline'"
    )


def test_a_bad_figure_is_refused_and_nothing_is_written(tmp_path: Path) -> None:
    out = tmp_path / REPORT_NAME
    out.write_text("previous", encoding="utf-8")
    not_png = tmp_path / "fake.png"
    not_png.write_bytes(b"GIF89a....")
    for figure, message in (
        (not_png, "fake.png: not a image/png file"),
        (tmp_path / "missing.png", "missing.png: cannot read the figure"),
        (tmp_path / "plot.pdf", "plot.pdf: not a figure (valid: .png, .svg)"),
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            write_report(Report("t", "test", figures=[Figure(figure, "c")]), out)
        assert out.read_text(encoding="utf-8") == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fake.png", REPORT_NAME]


def test_a_table_row_must_match_its_header() -> None:
    with pytest.raises(ValueError, match=r"table 'x': row 1 has 1 cells, the header 2"):
        Table("x", "X", ["a", "b"], [[Cell("1"), Cell("2")], [Cell("1")]])


def test_fmt() -> None:
    assert [fmt(v) for v in (None, True, False, 3, 0.000123456, float("nan"), "s")] == [
        "n/a", "yes", "no", "3", "0.0001235", "n/a", "s"
    ]  # fmt: skip
    assert fmt({"a": 1.23456, "b": {"c": None}}) == "a: 1.235; b: c: n/a"


# -- the commands' pages -------------------------------------------------------------------
def scenario_file(path: Path, **updates: Any) -> Path:
    data = paper_scenario("proposed").to_dict()
    for key, value in {**SHORT, **updates}.items():
        set_dotted(data, key, value)
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Output folders of simulate (a hostile name), reproduce, sweep --report, robustness."""
    root = tmp_path_factory.mktemp("reports")
    sc = scenario_file(root / "sc.toml", name=HOSTILE)
    sweep = root / "sweep.toml"
    sweep.write_text(
        """
name = "mini"
base = "paper:proposed"
[grid]
"controller" = ["passive", "proposed"]
"plant.sprung_mass" = [500.0, 600.0]
"road.road_class" = ["A", "C"]
[fixed]
"road" = { type = "iso8608", road_class = "A", speed = 20.0 }
"disturbances.mass_variation" = { type = "zero" }
"simulation.duration" = 0.6
"simulation.dt" = 5e-4
"metrics.steady_start" = 0.3
""",
        encoding="utf-8",
    )
    line = root / "line.toml"  # one axis (the load) over three road seeds: lines, not heat maps
    line.write_text(
        """
name = "mini-line"
base = "paper:proposed"
[grid]
"controller" = ["passive", "skyhook"]
"plant.sprung_mass" = [450.0, 550.0, 650.0]
"road.seed" = [1, 2, 3]
[fixed]
"road" = { type = "iso8608", road_class = "C", speed = 20.0 }
"disturbances.mass_variation" = { type = "zero" }
"actuator.voltage_limit" = 2.0
"simulation.duration" = 0.6
"simulation.dt" = 5e-4
"metrics.steady_start" = 0.3
""",
        encoding="utf-8",
    )
    runs = {
        "simulate": ["simulate", sc, "--out", root / "simulate", "--report"],
        "passive": ["simulate", scenario_file(root / "p.toml"), "--out", root / "passive",
                    "--controller", "passive"],
        "compare": ["compare", root / "passive", root / "simulate", "--window", "steady",
                    "--out", root / "compare"],
        "line": ["sweep", line, "--out", root / "line", "--report"],
        "reproduce": ["reproduce", "--out", root / "reproduce", "--duration", "2.2",
                      "--dt", "2e-4"],
        "sweep": ["sweep", sweep, "--out", root / "sweep", "--report"],
        "robustness": ["robustness", "--out", root / "robustness", "--duration", "0.2"],
    }  # fmt: skip
    for name, argv in runs.items():
        assert cli.main([str(a) for a in argv]) == 0, name
    return {name: root / name for name in runs if name != "passive"}


def test_simulate_page(pages: dict[str, Path]) -> None:
    out = pages["simulate"]
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    parsed = _Page((out / REPORT_NAME).read_text(encoding="utf-8"))
    assert [f.name for f in out.iterdir() if f.name.startswith(".")] == []  # no temp file
    assert len(parsed.images()) == 3  # response.png, spectrum.png, controller.png
    assert [a["data-figure"] for t, a in parsed.tags if t == "figure"] == [
        "response.png", "spectrum.png", "controller.png"
    ]  # fmt: skip
    rows = {r[0]: r for r in parsed.tables["metrics"]}
    assert list(rows) == list(doc["metrics"]["full"])
    assert rows["rms_acc"][1:] == [
        "m/s^2", fmt(doc["metrics"]["full"]["rms_acc"]), fmt(doc["metrics"]["steady"]["rms_acc"])
    ]  # fmt: skip
    assert rows["rsd_within_limit"][2] == fmt(doc["metrics"]["full"]["rsd_within_limit"])
    # one table of metrics, not the recorded and the online ones side by side
    assert list(parsed.tables) == ["facts", "metrics"]
    facts = dict(parsed.tables["facts"])  # type: ignore[arg-type]
    assert facts["scenario"] == HOSTILE and facts["status"] == "ok"
    text = "".join(parsed.text)
    assert (out / "scenario.toml").read_text(encoding="utf-8") in text


def test_every_reported_metric_has_a_unit(pages: dict[str, Path]) -> None:
    sim = json.loads((pages["simulate"] / "metrics.json").read_text(encoding="utf-8"))
    keys = {k for doc in (sim["metrics"], sim["online_metrics"]) for m in doc.values() for k in m}
    rep = json.loads((pages["reproduce"] / "metrics.json").read_text(encoding="utf-8"))
    keys |= {k for c in rep["controllers"].values() for k in c["full"]}
    assert keys - set(METRIC_UNITS) == set()


def test_reproduce_page(pages: dict[str, Path]) -> None:
    out = pages["reproduce"]
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    page = (out / REPORT_NAME).read_text(encoding="utf-8")
    parsed = _Page(page)
    assert len(parsed.images()) == len(FIGURES) == len(doc["figures"])
    claims = parsed.tables["claims"]
    assert len(claims) == len(doc["claims"]) == 6
    for row, claim in zip(claims, doc["claims"], strict=True):
        assert row[0] == claim["claim"] and row[1] == claim["paper"] and row[4] == claim["why"]
        assert row[3] == ("yes" if claim["reproduced"] else "no")
    full = {r[0]: r for r in parsed.tables["metrics-full"]}
    assert len(full) == len(paper.MD_KEYS) + 1  # + ppf_violated
    proposed = doc["controllers"]["proposed"]["full"]
    assert full["rms_acc"][:2] == ["rms_acc", "m/s^2"]
    assert full["rms_acc"][5] == fmt(proposed["rms_acc"])  # metric, unit, 4 controllers
    passive = doc["controllers"]["passive"]["full"]["rms_acc"]
    assert float(full["rms_acc"][8]) == pytest.approx(
        100 * (proposed["rms_acc"] - passive) / passive, rel=1e-3
    )  # the % vs passive of a magnitude; none of a margin or a flag
    assert full["ppf_min_margin"][6:] == full["ppf_violated"][6:] == ["-", "-", "-"]
    assert len(parsed.tables["metrics-steady"]) == len(full)
    # the four resolved scenarios
    assert [a["data-source"] for t, a in parsed.tags if t == "details"] == [
        f"{LABELS[c]} ({c})" for c in paper.PAPER_CONTROLLERS
    ]
    assert not URL.search(page)


def test_line_sweep_page(pages: dict[str, Path]) -> None:
    """One axis (the load) over three road seeds: lines with their spread, no heat map;
    the skyhook's valve held at its 2 V limit is counted, lettered and listed."""
    import pandas as pd

    out = pages["line"]
    parsed = _Page((out / REPORT_NAME).read_text(encoding="utf-8"))
    assert [a["data-figure"] for t, a in parsed.tags if t == "figure"] == [
        "boxplots.png", "lines_rms_acc_weighted.png", "ratio_to_passive.png"
    ]  # fmt: skip
    facts = dict(parsed.tables["facts"])  # type: ignore[arg-type]
    assert facts["axes"] == "sprung mass (kg)" and facts["repeats"] == "road.seed"
    df = pd.read_parquet(out / "results.parquet")
    sky = df[df["controller.name"] == "skyhook"]
    saturated = int((sky["steady.max_abs_u"] >= 2.0 * (1 - 1e-9)).sum())
    assert saturated > 0
    summary = {r[0]: r for r in parsed.tables["summary"]}
    assert summary["skyhook"][-2] == f"{saturated}/9" and summary["passive"][-2] == "0/9"
    flagged = [r for r in parsed.tables["flagged"] if "S" in r[3]]
    assert len(flagged) == saturated and all(r[0] == "skyhook" for r in flagged)
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert "| sprung mass (kg) | passive | skyhook |" in md and " S |" in md


def test_sweep_and_robustness_pages(pages: dict[str, Path]) -> None:
    import pandas as pd

    for name, n_controllers in (("sweep", 2), ("robustness", 4)):
        out = pages[name]
        page = (out / REPORT_NAME).read_text(encoding="utf-8")
        parsed = _Page(page)
        # heat maps and box plots; both sweeps run passive: its ratio heat maps and box plots
        assert len(parsed.images()) == 4, name
        assert [a["data-figure"] for t, a in parsed.tags if t == "figure"] == [
            "boxplots.png", "heatmap_rms_acc_weighted.png", "heatmap_ratio_to_passive.png",
            "ratio_to_passive.png",
        ]  # fmt: skip
        summary = parsed.tables["summary"]
        df = pd.read_parquet(out / "results.parquet")
        assert len(summary) == n_controllers
        relative = {r[0]: r for r in parsed.tables["relative"]}
        assert len(relative) == n_controllers and relative["passive"][5] == fmt(1.0)
        assert sum(int(r[1]) for r in summary) == len(df)
        assert sum(int(r[1]) for r in parsed.tables["status"]) == len(df)
        assert not URL.search(page), name
    summary = {r[0]: r for r in _Page((pages["sweep"] / REPORT_NAME).read_text()).tables["summary"]}
    df = pd.read_parquet(pages["sweep"] / "results.parquet")
    mean = df.loc[(df["controller.name"] == "passive") & ~df["failed"], "steady.rms_acc_weighted"]
    assert summary["passive"][4] == fmt(float(mean.mean()))


# -- in a real browser ---------------------------------------------------------------------
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
    "--disable-default-apps", "--disable-extensions", "--window-size=1200,900",
)  # fmt: skip


def _missing(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set: the browser tests must run)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """Debian's chromium, headless, driven by its chromedriver through selenium."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _missing("selenium is not installed (pip install -e '.[dev]')")
    chromium = shutil.which("chromium")
    driver_path = shutil.which("chromedriver")
    if chromium is None or driver_path is None:
        _missing("chromium / chromedriver not found (apt-get install chromium chromium-driver)")
    assert chromium is not None and driver_path is not None
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    try:
        yield driver
    finally:
        driver.quit()


_PAGE_STATE = """
return {
  ready: document.readyState,
  images: Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight]),
  tables: Object.fromEntries(Array.from(document.querySelectorAll('table[data-table]')).map(
    t => [t.dataset.table, t.querySelectorAll('tbody tr').length])),
  title: document.querySelector('h1').textContent,
};
"""


def open_page(driver: Any, path: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Load ``path``; its state once loaded and the console entries at error level."""
    driver.get_log("browser")  # drop what an earlier page left
    driver.get(path.resolve().as_uri())
    state = driver.execute_script(_PAGE_STATE)
    errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    return state, errors


def test_the_check_catches_a_broken_page(browser: Any, tmp_path: Path) -> None:
    """The browser checks can fail: a fetched image is blocked (CSP, console error) and an
    undecodable one has natural width 0."""
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 40)  # the signature, no image
    page = render_report(Report("broken", "test", figures=[Figure(bad, "bad")]))
    page = page.replace("</body>", '<img src="http://127.0.0.1:9/x.png"></body>')
    path = tmp_path / REPORT_NAME
    path.write_text(page, encoding="utf-8")
    state, errors = open_page(browser, path)
    assert [w for _, w, _ in state["images"]] == [0, 0]
    assert any("Content Security Policy" in e["message"] for e in errors), errors


@pytest.mark.parametrize(
    "name", ["simulate", "reproduce", "sweep", "robustness", "compare", "line"]
)
def test_page_in_chromium(browser: Any, pages: dict[str, Path], name: str) -> None:
    out = pages[name]
    figures = [p for p in out.iterdir() if p.suffix == ".png"]
    state, errors = open_page(browser, out / REPORT_NAME)
    assert state["ready"] == "complete"
    assert errors == []
    assert len(state["images"]) == len(figures) > 0
    for complete, width, height in state["images"]:
        assert complete and width > 100 and height > 100
    tables = state["tables"]
    assert tables["facts"] >= 2
    if name == "simulate":
        assert state["title"].startswith(HOSTILE)  # shown as text, not run as markup
        doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        assert tables["metrics"] == len(doc["metrics"]["full"])
        assert "online-metrics" not in tables
    elif name == "reproduce":
        assert tables["claims"] == 6
        assert tables["metrics-full"] == tables["metrics-steady"] == len(paper.MD_KEYS) + 1
    elif name == "compare":
        docs = [json.loads((pages[r] / "metrics.json").read_text())["metrics"]["steady"]
                for r in ("simulate",)] + [json.loads((out.parent / "passive" / "metrics.json")
                .read_text())["metrics"]["steady"]]  # fmt: skip
        numeric = {k for d in docs for k, v in d.items() if isinstance(v, int | float)}
        assert tables["comparison"] == len(numeric & set(TABLE_METRIC_KEYS)) >= 9
        assert state["title"].startswith("Comparison: passive (passive), simulate (proposed)")
    else:
        n = {"sweep": 2, "robustness": 4, "line": 2}[name]
        assert tables["summary"] == n and tables["status"] >= 1 and "flagged" in tables
