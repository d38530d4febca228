"""Sweep reports people read: the sweep's axes from its table, the flagged runs against
hand values, the ratio colour scale centred on 1, and the shipped sweeps (and the
sweeps of the shipped tuning files) at reduced size: lines for one axis, heat maps for
two, a page that lists what was flagged."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pneumatic_suspension.sweeps import load_sweep, plot_sweep, run_sweep, summarize_sweep
from pneumatic_suspension.sweeps.axes import BINS, sweep_axes
from pneumatic_suspension.sweeps.figures import _ratio_norm, heat_figure
from pneumatic_suspension.sweeps.flags import run_flags
from pneumatic_suspension.sweeps.page import sweep_report
from pneumatic_suspension.sweeps.tune import load_tune

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "sweeps"


def _table(rows: list[dict[str, Any]]) -> pd.DataFrame:
    base = {"scenario_index": 0, "scenario_id": "x", "status": "ok", "failed": False,
            "error": "", "stop_time_s": 1.0, "runtime_s": 0.1, "steady.max_abs_rtf": 0.5,
            "steady.max_abs_u": 1.0, "full.ppf_min_margin": math.inf,
            "steady.rms_acc_weighted": 1.0, "steady.max_abs_rsd": 0.5}  # fmt: skip
    return pd.DataFrame([{**base, **r, "scenario_index": i} for i, r in enumerate(rows)])


def test_axes_and_repeats_from_the_table() -> None:
    rows = [
        {"controller.name": c, "plant.sprung_mass": m, "road.road_class": k,
         "road": f'{{"road_class":"{k}"}}', "road_seed": 7 if k == "A" else 8,
         "road.seed": s, "simulation.dt": 1e-4}
        for c in ("passive", "lqr") for m in (400.0, 500.0) for k in ("A", "B") for s in (1, 2)
    ]  # fmt: skip
    axes, repeats = sweep_axes(_table(rows))
    # the road table follows its class, the derived seed its road: neither is an axis
    assert [a.column for a in axes] == ["plant.sprung_mass", "road.road_class"]
    assert axes[0].label == "sprung mass (kg)" and axes[0].levels == [400.0, 500.0]
    assert axes[1].levels == ["A", "B"] and repeats == ["road.seed"]
    drawn = _table([{"controller.name": "a", "road.speed": float(v)}
                    for v in np.linspace(10.0, 30.0, 40)])  # fmt: skip
    (speed,), _ = sweep_axes(drawn)
    assert len(speed.levels) == BINS and speed.label == "speed (m/s), binned"


def test_flags_against_hand_values() -> None:
    df = _table([
        {"steady.max_abs_rtf": 1.0},  # lifts off (the bound counts)
        {"steady.max_abs_rtf": 0.999},
        {"steady.max_abs_u": 10.0},  # at the limit
        {"steady.max_abs_u": 9.99},
        {"full.ppf_min_margin": -1e-9},  # out of the funnel
        {"full.ppf_min_margin": 0.0},  # on it
        {"status": "ppf", "failed": True, "full.ppf_min_margin": math.nan},
    ])  # fmt: skip
    f = run_flags(df, "steady", {"actuator": {"voltage_limit": 10.0}})
    assert f["lift_off"].tolist() == [True, False, False, False, False, False, False]
    assert f["saturated"].tolist() == [False, False, True, False, False, False, False]
    assert f["funnel_left"].tolist() == [False, False, False, False, True, True, True]
    assert not run_flags(df, "steady", {"actuator": {}})["saturated"].any()  # no limit
    limited = df.assign(**{"actuator.voltage_limit": 5.0})  # the table's own limit wins
    saturated = run_flags(limited, "steady", None)["saturated"].tolist()
    assert saturated == [False, False, True, True, False, False, False]
    table = summarize_sweep(df.assign(**{"controller.name": "a"}), "steady",
                            {"actuator": {"voltage_limit": 10.0}})  # fmt: skip
    assert table.loc[0, ["lift_off", "saturated", "funnel_left"]].tolist() == [1, 1, 3]


def test_ratio_scale_is_centred_on_one_and_symmetric_in_log() -> None:
    norm = _ratio_norm(np.array([0.4, 0.8, 1.3, np.nan]))
    assert float(norm(1.0)) == pytest.approx(0.5, abs=1e-12)  # the colour map's centre
    assert float(norm(0.4)) == pytest.approx(0.0, abs=1e-12)  # the farthest: 1 / 2.5
    assert float(norm(2.5)) == pytest.approx(1.0, abs=1e-12)
    assert float(norm(0.5)) + float(norm(2.0)) == pytest.approx(1.0, abs=1e-12)
    assert float(norm(0.8)) < 0.5 < float(norm(1.25))  # better is blue, worse is red


def test_heat_map_cells_say_their_flags_and_failures() -> None:
    rows = []
    for c in ("passive", "a"):
        for m in (400.0, 500.0):
            for k in ("A", "B"):
                bad = c == "a" and m == 500.0 and k == "B"
                rows += [{"controller.name": c, "plant.sprung_mass": m, "road.road_class": k,
                          "road.speed": s, "steady.rms_acc_weighted": 2.0 if c == "passive"
                          else 1.0, "steady.max_abs_rtf": 1.2 if bad else 0.5,
                          "status": "ppf" if bad and s == 20.0 else "ok",
                          "failed": bad and s == 20.0} for s in (10.0, 20.0)]  # fmt: skip
    df = _table(rows)
    axes, _ = sweep_axes(df)
    ctrl = df["controller.name"]
    flags = run_flags(df, "steady", None)
    from pneumatic_suspension.sweeps.relative import ratios

    fig = heat_figure(df, ctrl, axes[0], axes[1], "steady", flags, ratios(df, "passive", "steady"),
                      "passive", axes[2:])  # fmt: skip
    texts = {t.get_text() for ax in fig.axes for t in ax.texts}
    assert "2" in texts  # passive's level
    assert "0.50\nL F\n1/2 failed" in texts  # a / passive, lift-off, the funnel, a failure
    assert "averaged over speed (m/s)" in fig.get_suptitle()
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert any("[m/s^2]" in lab for lab in labels) and any("/ passive [-]" in lab for lab in labels)


def _reduced(spec: Any, tmp: Path) -> Any:
    """The sweep at reduced size: 0.3 s runs (the metrics from 0.1 s), the first two values
    of every grid field but the controller, two random samples."""
    data = spec.model_dump(exclude_none=True)
    data["grid"] = {k: (v if k == "controller" else v[:2]) for k, v in data["grid"].items()}
    if "random" in data:
        data["random"]["samples"] = 2
    data["fixed"] = {**data.get("fixed", {}), "simulation.duration": 0.3,
                     "metrics.steady_start": 0.1}  # fmt: skip
    return load_sweep(data, root=spec.root)


SHIPPED = sorted(p.name for p in EXAMPLES.glob("*.toml"))


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_sweep_at_reduced_size(name: str, tmp_path: Path) -> None:
    path = EXAMPLES / name
    spec = load_tune(path).sweep if name.startswith("tune") else load_sweep(path)
    small = _reduced(spec, tmp_path)
    out = tmp_path / "run"
    df = run_sweep(small, out, workers=2, progress=False)
    axes, _ = sweep_axes(df)
    n_axes = len([k for k in small.varied_fields() if k != "controller"])
    assert len(axes) == n_axes, [a.column for a in axes]
    written = plot_sweep(out, window="steady")
    assert ("lines_rms_acc_weighted.png" in written) == (len(axes) == 1)
    assert ("heatmap_rms_acc_weighted.png" in written) == (len(axes) >= 2)
    relative = "passive" in set(df["controller.name"]) and df["controller.name"].nunique() > 1
    assert ("heatmap_ratio_to_passive.png" in written) == (relative and len(axes) >= 2)
    report = sweep_report(out, small, "steady", [p for p in written.values() if p.suffix == ".png"])
    tables = {t.key: t for t in report.tables}
    assert {"summary", "flagged", "status"} <= set(tables)
    assert len(tables["summary"].rows) == df["controller.name"].nunique()
    n_flagged = len(tables["flagged"].rows)
    flags = run_flags(df, "steady", small.base_dict())
    assert n_flagged == min(100, int((flags.any(axis=1) | df["failed"]).sum()))
