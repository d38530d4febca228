"""The paper reproduction end to end (a shorter horizon than the paper's 10 s)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pneumatic_suspension import cli, paper_scenario, simulate
from pneumatic_suspension.experiments import paper
from pneumatic_suspension.experiments.paper_figures import FIGURES

REQUIRED = ("rms_acc", "peak_acc", "rms_acc_weighted", "max_abs_rsd", "max_abs_rtf", "rms_u",
            "max_abs_u", "ppf_violated", "ppf_min_margin", "e1_settling_time")  # fmt: skip
CLAIM_KEYS = {"claim", "paper", "this_run", "reproduced", "why"}


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("paper")
    code = cli.main(["reproduce", "--out", str(out), "--duration", "3.0"])
    assert code == 0
    doc = json.loads((out / "metrics.json").read_text(), parse_constant=_refuse)
    return out, doc


def _refuse(name: str) -> None:
    raise AssertionError(f"metrics.json holds the invalid JSON constant {name}")


def test_metrics_json_has_every_key(reproduction: tuple[Path, dict[str, Any]]) -> None:
    _, doc = reproduction
    assert set(doc["controllers"]) == set(paper.PAPER_CONTROLLERS)
    for name, entry in doc["controllers"].items():
        assert entry["status"] == "ok", (name, entry.get("message"))
        for window in ("full", "steady"):
            missing = [k for k in REQUIRED if k not in entry[window]]
            assert not missing, (name, window, missing)
            assert entry[window]["rms_acc"] > 0.0
        assert entry["steady"]["window_start"] == pytest.approx(2.0)
    assert len(doc["claims"]) == 6
    for claim in doc["claims"]:
        assert set(claim) == CLAIM_KEYS
        assert isinstance(claim["reproduced"], bool) and claim["why"]


def test_figures_and_markdown_are_written(reproduction: tuple[Path, dict[str, Any]]) -> None:
    out, doc = reproduction
    for stem, _ in FIGURES:
        png = out / f"{stem}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
    assert len(FIGURES) == 11 and sorted(doc["figures"]) == sorted(f"{s}.png" for s, _ in FIGURES)
    md = (out / "metrics.md").read_text()
    assert "## Window `full`" in md and "## Window `steady`" in md
    assert "## The paper's claims" in md and "Proposed vs Passive [%]" in md


def test_claims_are_judged_from_the_metrics(reproduction: tuple[Path, dict[str, Any]]) -> None:
    """The claim entries restate the run's own metrics (no hard-coded numbers)."""
    _, doc = reproduction
    ctrl = doc["controllers"]
    first = doc["claims"][0]
    base, prop = ctrl["passive"]["full"]["rms_acc"], ctrl["proposed"]["full"]["rms_acc"]
    assert first["this_run"]["full_percent_lower"] == pytest.approx(100 * (base - prop) / base)
    assert first["reproduced"] == (abs(first["this_run"]["full_percent_lower"] - 69.43) <= 10)
    inside = doc["claims"][4]["this_run"]
    for name in ("eso_backstepping", "proposed"):
        assert inside[name]["inside"] == (not ctrl[name]["full"]["ppf_violated"])
        assert inside[name]["min_margin_m"] == ctrl[name]["full"]["ppf_min_margin"]


def test_funnel_margin_is_measured_against_the_paper_funnel() -> None:
    """run_metrics' margin equals the controller's own recorded margin (funnel controllers)
    and is computed from the paper's funnel for the others."""
    r = simulate(paper_scenario("proposed"), duration=1.0)
    m = paper.run_metrics(r, (0.0, math.inf))
    assert m["ppf_min_margin"] == pytest.approx(float(np.min(r["ppf_margin"])), rel=1e-12)
    p = simulate(paper_scenario("passive"), duration=1.0)
    mp = paper.run_metrics(p, (0.0, math.inf))
    t = p.t
    rho = (0.058 - 0.0029) * np.exp(-1.5 * t) + 0.0029
    expected = np.min(np.minimum(0.98 * rho - p["z_s"], p["z_s"] + 0.98 * rho))
    assert mp["ppf_min_margin"] == pytest.approx(float(expected), rel=1e-12)
    assert mp["ppf_violated"] == bool(expected <= 0.0)
