"""The metric registry (every place that names metrics reads it), ``SimulationResult.save``
(what ``simulate`` writes, all or nothing), the low-level file writing and
``check_scenario``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

import pneumatic_suspension as ps
from conftest import scenario
from pneumatic_suspension import _io, metric_registry, plotting, sweeps
from pneumatic_suspension.experiments import paper
from pneumatic_suspension.metrics import METRIC_KEYS, compute_metrics
from pneumatic_suspension.result import SimulationResult


@pytest.fixture(scope="module")
def proposed_run() -> SimulationResult:
    """2.2 s of the paper's proposed controller at dt = 1e-4 s (10 kHz, every step; the
    steady window starts at 2 s)."""
    return ps.simulate(ps.paper_scenario("proposed"), duration=2.2, dt=1e-4)


# -- the registry ------------------------------------------------------------------------
def test_the_registry_names_each_metric_once_with_a_unit_and_a_meaning() -> None:
    names = [m.name for m in metric_registry.METRICS]
    assert len(names) == len(set(names))
    for m in metric_registry.METRICS:
        assert m.unit and m.description, m.name
        assert metric_registry.metric(m.name) is m
    with pytest.raises(KeyError, match="no metric 'rms'"):
        metric_registry.metric("rms")
    # the units the docs and the paper's metrics.md state
    units = {m.name: m.unit for m in metric_registry.METRICS}
    assert units["rms_acc_weighted"] == "m/s^2" and units["vdv"] == "m/s^1.75"
    assert units["rms_u"] == "V" and units["ppf_min_margin"] == "m"
    assert units["settling_time"] == "s" and units["max_abs_rsd"] == "-"


def test_offline_metrics_are_the_registrys_signal_metrics() -> None:
    t = np.arange(0.0, 1.0, 1e-3)
    m = compute_metrics(
        t,
        body_acceleration=np.sin(20 * t),
        rsd=0.1 * t,
        rtf=0.2 * t,
        valve_voltage=np.cos(t),
        sprung_displacement=np.exp(-t),
    )
    assert tuple(m) == METRIC_KEYS == metric_registry.OFFLINE_METRIC_KEYS
    assert "ppf_min_margin" not in METRIC_KEYS  # from the funnel, not the signals


def test_online_metrics_and_sweep_columns_read_the_registry(
    proposed_run: SimulationResult,
) -> None:
    keys = metric_registry.ONLINE_METRIC_KEYS
    for window in metric_registry.WINDOW_NAMES:
        assert tuple(proposed_run.online_metrics[window]) == keys
    assert "ppf_violated" not in keys and "ppf_min_margin" in keys
    assert keys == sweeps.METRIC_NAMES
    assert sweeps.metric_columns() == [
        f"{w}.{k}" for w in metric_registry.WINDOW_NAMES for k in keys
    ]
    # the recorded run's offline metrics are registered too (funnel ones included)
    offline = proposed_run.metrics()
    assert set(offline) <= {m.name for m in metric_registry.METRICS}
    assert {"ppf_min_margin", "ppf_violated"} <= set(offline)


def test_the_papers_report_and_tables_read_the_registry(proposed_run: SimulationResult) -> None:
    m = paper.run_metrics(proposed_run, (0.0, math.inf))
    expected = [
        paper.PAPER_METRIC_NAMES.get(k.name, k.name)
        for k in metric_registry.METRICS
        if k.kind != "count"
    ]
    assert list(m) == expected
    assert m["e1_settling_time"] == proposed_run.metrics()["settling_time"]
    assert (
        tuple(paper.PAPER_METRIC_NAMES.get(k, k) for k in metric_registry.TABLE_METRIC_KEYS)
        == paper.MD_KEYS
    )
    # the comparable metrics: no flags, window bounds or counts
    assert "rsd_within_limit" not in metric_registry.TABLE_METRIC_KEYS
    assert "window_start" not in metric_registry.TABLE_METRIC_KEYS
    assert "n_samples" not in metric_registry.TABLE_METRIC_KEYS


def test_units_legend_groups_by_unit_in_order() -> None:
    legend = metric_registry.units_legend(["rms_acc", "vdv", "peak_acc", "max_abs_rsd", "x"])
    assert legend == "m/s^2: rms_acc, peak_acc; m/s^1.75: vdv; -: max_abs_rsd"


# -- save -------------------------------------------------------------------------------
SAVED = ("scenario.toml", "timeseries.parquet", "metrics.json", "response.png", "spectrum.png",
         "controller.png")  # fmt: skip


def test_save_writes_what_simulate_writes(proposed_run: SimulationResult, tmp_path: Path) -> None:
    out = tmp_path / "run"
    saved = proposed_run.save(out, windows=[(0.1, 0.2)], plots=True)
    assert [p.name for p in saved.files] == list(SAVED)
    assert all(p.parent == out and p.is_file() for p in saved.files)
    assert sorted(os.listdir(out)) == sorted(SAVED)  # no staging folder left
    doc = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert doc["controller"] == "proposed" and doc["status"] == "ok"
    assert list(doc["metrics"]) == ["full", "steady", "0.1-0.2"]
    assert doc["metrics"]["steady"]["window_start"] == pytest.approx(2.0)
    assert doc["metrics"]["full"]["rms_acc"] == pytest.approx(
        proposed_run.metrics()["rms_acc"], rel=1e-12
    )
    assert doc["metrics"]["0.1-0.2"]["window_start"] == pytest.approx(0.1)
    import pyarrow.parquet as pq

    table = pq.read_table(out / "timeseries.parquet")
    assert table.column_names == list(proposed_run.signals)
    for name, column in zip(table.column_names, table.columns, strict=True):
        assert np.array_equal(column.to_numpy(), proposed_run.signals[name])  # to the bit
    # without plots (the default) no figures; as CSV on request
    bare = proposed_run.save(tmp_path / "bare", timeseries="csv")
    assert [p.name for p in bare.files] == ["scenario.toml", "timeseries.csv", "metrics.json"]
    with pytest.raises(ValueError, match="timeseries = 'xlsx': valid: 'parquet', 'csv'"):
        proposed_run.save(tmp_path / "bad", timeseries="xlsx")  # type: ignore[arg-type]
    assert not (tmp_path / "bad").exists()
    assert ps.load_scenario(out / "scenario.toml") == proposed_run.scenario
    # a 2.2 s run: every window is shorter than one period of the 0.4 Hz band limit
    assert [n.split(" spans ")[0] for n in saved.notes] == [
        "window full",
        "window steady",
        "window 0.1-0.2",
    ]
    assert all("less than one period (2.5 s)" in n for n in saved.notes)


def test_save_notes_what_it_left_out(tmp_path: Path) -> None:
    r = ps.simulate(scenario(), duration=0.05, dt=1e-3, record_every=0)
    saved = r.save(tmp_path / "o", windows=[(0.01, 0.02)], plots=True)
    assert [p.name for p in saved.files] == ["scenario.toml", "timeseries.parquet", "metrics.json"]
    assert any("no plots" in n for n in saved.notes)
    assert "no plots" in saved.notes[-1]
    assert saved.notes[:-1] == tuple(
        f"metrics[{w}] not computed from the recorded signals: window {w} ({span} s) holds "
        "0 recorded sample(s), fewer than the 2 metrics need; nothing was recorded "
        "(record_every = 0)"
        for w, span in (("full", "[0, inf]"), ("steady", "[2, inf]"), ("0.01-0.02", "[0.01, 0.02]"))
    )
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["metrics"] == {
        "full": None,
        "steady": None,
        "0.01-0.02": None,
    }


def test_a_failing_save_leaves_the_folder_as_it_was(
    proposed_run: SimulationResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text("old", encoding="utf-8")
    (out / "notes.txt").write_text("mine", encoding="utf-8")

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("disk full while drawing")

    # the last file (controller.png) fails: none of the earlier ones may appear
    monkeypatch.setattr(plotting, "controller_figure", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        proposed_run.save(out, plots=True)
    assert sorted(os.listdir(out)) == ["metrics.json", "notes.txt"]
    assert (out / "metrics.json").read_text(encoding="utf-8") == "old"
    fresh = tmp_path / "new" / "run"
    with pytest.raises(RuntimeError, match="disk full"):
        proposed_run.save(fresh, plots=True)
    assert not fresh.exists()  # the folder made for the files goes too
    monkeypatch.undo()
    proposed_run.save(out)  # and a good save replaces the old file
    assert json.loads((out / "metrics.json").read_text(encoding="utf-8"))["status"] == "ok"
    assert (out / "notes.txt").read_text(encoding="utf-8") == "mine"


def test_plotting_draws_the_controllers_internals(proposed_run: SimulationResult) -> None:
    fig = plotting.controller_figure(proposed_run)
    assert fig is not None
    titles = [ax.get_ylabel() for ax in fig.axes]
    assert titles[0] == "tracking error [m]" and "network [-]" in titles
    passive = ps.simulate(scenario(), duration=0.05, dt=1e-3)
    assert plotting.controller_figure(passive) is None  # no diagnostics


# -- low-level writing ------------------------------------------------------------------
def test_atomic_write_keeps_the_old_file_on_failure(tmp_path: Path) -> None:
    path = tmp_path / "a.txt"
    _io.write_text(path, "old")

    def fail(f: object) -> None:
        raise OSError("no space")

    with pytest.raises(OSError, match="no space"):
        _io.atomic_write(path, fail)
    assert path.read_text(encoding="utf-8") == "old"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_write_json_is_strict(tmp_path: Path) -> None:
    data = {"a": np.float64(math.nan), "b": np.arange(2), "c": (math.inf, 1.5), "d": tmp_path}
    path = _io.write_json(tmp_path / "x.json", data)
    assert json.loads(path.read_text(encoding="utf-8")) == {
        "a": None,
        "b": [0, 1],
        "c": [None, 1.5],
        "d": str(tmp_path),
    }


# -- check_scenario ---------------------------------------------------------------------
def test_check_scenario_refuses_an_initial_error_outside_the_funnel() -> None:
    good = ps.paper_scenario("proposed")
    ps.check_scenario(good)
    data = good.model_dump()
    data["initial_state"]["z_s"] = 0.1  # rho_0 kappa = 0.0568 m
    with pytest.raises(ValueError, match=r"e1\(0\) = 0.1 m is outside"):
        ps.check_scenario(ps.load_scenario(data))
