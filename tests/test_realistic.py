"""The realistic study (issue 9, part 4): ``robustness_real.toml`` (the real valve with
noisy sensors), the table of every controller relative to passive on the same load, road
and speed (against hand-computed values), the baselines taking the static charge from
the valve model, and ``robustness --realistic`` on the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pneumatic_suspension import cli
from pneumatic_suspension.commands.sweep import robustness_sweep_path
from pneumatic_suspension.controllers import MEASUREMENTS, controller_from_dict
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.simulator import build_model, initial_measurement, nominal_corner
from pneumatic_suspension.sweeps import (
    SweepError,
    expand_sweep,
    load_sweep,
    relative_to_reference,
    write_relative,
)

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / "examples" / "sweeps" / "robustness_real.toml"
REAL_10KHZ = ROOT / "examples" / "sweeps" / "robustness_real_10khz.toml"
CONTROLLERS = ["passive", "skyhook", "groundhook", "hybrid", "lqr", "proposed", "saturation_aware",
               "mpc", "learned"]  # fmt: skip


# -- the sweep file ------------------------------------------------------------------------


def test_the_examples_copy_is_the_packaged_sweep() -> None:
    assert REAL.resolve() == robustness_sweep_path(realistic=True).resolve()
    assert robustness_sweep_path(realistic=True).name == "robustness_real.toml"


def test_the_realistic_sweep_runs_every_controller_over_the_same_roads() -> None:
    plan = expand_sweep(load_sweep(REAL))
    assert plan.n_scenarios == 540 >= 250
    rows = [plan.scenario_dict(i) for i in range(plan.n_scenarios)]
    assert sorted({r["controller"]["name"] for r in rows}) == sorted(CONTROLLERS)
    assert sorted({r["plant"]["sprung_mass"] for r in rows}) == [400.0, 475.0, 550.0, 625.0,
                                                                 700.0]  # fmt: skip
    assert sorted({r["road"]["road_class"] for r in rows}) == ["A", "B", "C", "D"]
    assert sorted({r["road"]["speed"] for r in rows}) == [10.0, 20.0, 30.0]
    # one road per class (road_seed = "derive": from the road's own fields), driven by
    # every controller, load and speed: paired comparisons
    seeds: dict[str, set[int]] = {}
    for r in rows:
        assert r["actuator"]["model"] == "valve" and r["actuator"]["voltage_limit"] == 10.0
        assert r["simulation"]["duration"] == 10.0 and r["simulation"]["dt"] == 1.0e-4
        # the ECU's timing: 1 kHz, each command applied one sample late
        assert r["simulation"]["sample_period"] == 1.0e-3
        assert r["simulation"]["command_delay"] == 1
        assert r["metrics"]["steady_start"] == 2.0
        seeds.setdefault(r["road"]["road_class"], set()).add(r["road"]["seed"])
    assert len(seeds) == 4 and all(len(s) == 1 for s in seeds.values())
    assert len({next(iter(s)) for s in seeds.values()}) == 4  # independent roads


def test_every_channel_a_controller_reads_is_noisy() -> None:
    sc = load_scenario(expand_sweep(load_sweep(REAL)).scenario_dict(0))
    noise = dict(zip(MEASUREMENTS, sc.sensors.noise_std(), strict=True))
    for name in CONTROLLERS:
        for channel in controller_from_dict(name).measurements():
            assert noise[channel] > 0.0, (name, channel)


# -- the static charge from the actuator ----------------------------------------------------


def _packed_static_pressure(name: str, **updates: Any) -> float:
    sc = load_scenario(expand_sweep(load_sweep(REAL)).scenario_dict(0)).with_updates(
        {"controller": {"name": name}, **updates}
    )
    ctrl = compile_controller(sc, initial_measurement(sc, build_model(sc))).compiled[0]
    if name == "lqr":  # the design's compression stiffness -kappa p0 / z_as0 (eq. 8)
        cfg = sc.controller.for_actuator(sc.actuator)
        plant = nominal_corner(sc)  # what the design is given: the corner's nominal car
        a, _, _ = cfg.design_model(plant)
        return float(-a[4, 1] * plant.air_spring_height / plant.polytropic_index)
    return float(ctrl.params[type(sc.controller).P.static_pressure])


@pytest.mark.parametrize("name", ["skyhook", "groundhook", "hybrid", "lqr"])
def test_the_baselines_take_the_static_charge_of_the_valve(name: str) -> None:
    assert _packed_static_pressure(name) == pytest.approx(4.0e5, rel=1e-12)
    assert _packed_static_pressure(name, **{"actuator.static_pressure": 3.0e5}) == pytest.approx(
        3.0e5, rel=1e-12
    )
    # the ideal actuator: the paper's air spring, no compression term (a whole table: an
    # ideal one has none of the valve's fields)
    ideal = {"actuator": {"model": "ideal", "voltage_limit": 10.0}}
    assert _packed_static_pressure(name, **ideal) == 0.0
    # given explicitly, it wins over the actuator's
    explicit = {"controller": {"name": name, "static_pressure": 1.5e5}}
    sc = load_scenario(expand_sweep(load_sweep(REAL)).scenario_dict(0)).with_updates(explicit)
    assert _packed_static_pressure(name, **explicit) == 1.5e5
    assert sc.controller.static_pressure == 1.5e5


# -- the relative table ---------------------------------------------------------------------


def _table(rows: list[tuple[str, float, str, float, float, float, float, float]]) -> pd.DataFrame:
    """A results table: controller, mass, class, weighted RMS, RSD, RTF, rms_u, status."""
    out = []
    for i, (ctrl, mass, cls, acc, rsd, rtf, u, status) in enumerate(rows):
        out.append({
            "scenario_index": i, "scenario_id": f"id{i}", "controller.name": ctrl,
            "plant.sprung_mass": mass, "road.road_class": cls, "road_seed": 7,
            "steady.rms_acc_weighted": acc, "steady.max_abs_rsd": rsd,
            "steady.max_abs_rtf": rtf, "steady.rms_u": u, "status": status,
            "failed": status != "ok", "error": "", "stop_time_s": 1.0, "runtime_s": 0.1,
        })  # fmt: skip
    return pd.DataFrame(out)


ROWS = [
    ("passive", 400.0, "A", 2.0, 0.5, 0.4, 0.0, "ok"),
    ("passive", 400.0, "B", 4.0, 0.9, 0.6, 0.0, "ok"),
    ("passive", 700.0, "A", 1.0, 0.3, 0.2, 0.0, "ok"),
    ("passive", 700.0, "B", 5.0, 1.2, 0.7, 0.0, "ppf"),  # a failed reference: no pair
    ("a", 400.0, "A", 1.0, 0.6, 0.5, 3.0, "ok"),
    ("a", 400.0, "B", 3.0, -0.7, 0.3, 4.0, "ok"),
    ("a", 700.0, "A", 1.5, 0.4, 0.1, 0.0, "ok"),
    ("a", 700.0, "B", 2.0, 0.2, 0.1, 6.0, "ok"),
    ("b", 400.0, "A", 9.0, 3.0, 3.0, 9.0, "ppf"),
    ("b", 400.0, "B", 2.0, 0.1, 0.2, 1.0, "ok"),
    ("b", 700.0, "A", 9.0, 3.0, 3.0, 9.0, "ppf"),
    ("b", 700.0, "B", 9.0, 3.0, 3.0, 9.0, "non_finite"),
]


def test_relative_table_against_hand_values() -> None:
    t = relative_to_reference(_table(ROWS)).set_index("controller")
    assert list(t.index) == ["passive", "a", "b"]  # the sweep's order
    a = t.loc["a"]
    # pairs: 1/2, 3/4, 1.5/1 (the 700 kg class B passive run failed)
    assert a["pairs"] == 3 and a["failed"] == 0 and a["failures"] == ""
    assert a["ratio_mean"] == pytest.approx((0.5 + 0.75 + 1.5) / 3, rel=1e-14)
    assert a["ratio_max"] == pytest.approx(1.5, rel=1e-14)
    assert a["ratio_below_1"] == pytest.approx(2 / 3, rel=1e-14)
    assert a["max_abs_rsd"] == pytest.approx(0.7) and a["max_abs_rtf"] == pytest.approx(0.5)
    assert a["rms_u"] == pytest.approx(math.sqrt((9 + 16 + 0 + 36) / 4), rel=1e-14)
    b = t.loc["b"]
    assert b["runs"] == 4 and b["failed"] == 3 and b["pairs"] == 1
    assert b["failures"] == "ppf: 2; non_finite: 1"
    assert b["ratio_mean"] == b["ratio_max"] == pytest.approx(0.5)
    assert b["max_abs_rsd"] == pytest.approx(0.1) and b["rms_u"] == pytest.approx(1.0)
    p = t.loc["passive"]
    assert p["ratio_mean"] == p["ratio_max"] == 1.0 and p["failed"] == 1
    # any controller can be the reference
    ta = relative_to_reference(_table(ROWS), reference="a").set_index("controller")
    assert ta.loc["passive", "ratio_max"] == pytest.approx(2.0, rel=1e-14)


def test_relative_table_refuses_a_missing_or_ambiguous_reference() -> None:
    with pytest.raises(SweepError, match=r"reference = 'lqr': not a controller .* passive, a"):
        relative_to_reference(_table(ROWS), reference="lqr")
    twice = _table([*ROWS, ("passive", 400.0, "A", 2.5, 0.5, 0.4, 0.0, "ok")])
    with pytest.raises(SweepError, match="several of its runs share a load"):
        relative_to_reference(twice)
    with pytest.raises(ValueError, match="window = 'late'"):
        relative_to_reference(_table(ROWS), window="late")


def test_write_relative_writes_markdown_csv_json(tmp_path: Path) -> None:
    written = write_relative(tmp_path, _table(ROWS))
    assert set(written) == {
        "relative_to_passive.md", "relative_to_passive.csv", "relative_to_passive.json",
        "heatmap_ratio_to_passive.png", "ratio_to_passive.png",
    }  # fmt: skip
    data = json.loads((tmp_path / "relative_to_passive.json").read_text())
    assert data["reference"] == "passive" and data["units"]["rms_u"] == "V"
    b = next(r for r in data["controllers"] if r["controller"] == "b")
    assert b["failed"] == 3 and b["ratio_mean"] == pytest.approx(0.5)
    csv = pd.read_csv(tmp_path / "relative_to_passive.csv")
    assert csv["controller"].tolist() == ["passive", "a", "b"]
    md = (tmp_path / "relative_to_passive.md").read_text()
    assert "| a | 4 | 0 | - | 3 | 0.917 | 1.500 | 66.7 % |" in md


# -- the command line -----------------------------------------------------------------------


def test_cli_robustness_realistic(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The shipped study, shortened to 0.05 s a run (the full window)."""
    out = tmp_path / "real"
    code = cli.main(["robustness", "--realistic", "--out", str(out), "--duration", "0.05",
                     "--workers", "2"])  # fmt: skip
    printed, err = capsys.readouterr()
    assert code == 0, err
    assert "summarising the 'full' window" in err and "540/540 scenarios" in err
    assert "relative to passive on the same load, road and speed (full):" in printed
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 540
    table = json.loads((out / "relative_to_passive.json").read_text())["controllers"]
    assert [r["controller"] for r in table] == CONTROLLERS
    relative = printed.split("relative to passive on the same load, road and speed")[1]
    for r in table:
        assert r["runs"] == 60
        line = next(x for x in relative.splitlines() if x.startswith(r["controller"] + " "))
        assert f"{r['runs']:>5}{r['failed']:>7}" in line
        if r["ratio_mean"] is not None:
            assert f"{r['ratio_mean']:.3f}" in line
    passive = table[0]
    assert passive["ratio_mean"] == 1.0 and passive["rms_u"] == 0.0
    for name in ("heatmap_ratio_to_passive.png", "ratio_to_passive.png", "report.html"):
        assert (out / name).stat().st_size > 0
    html = (out / "report.html").read_text()
    assert "Relative to passive on the same load, road and speed" in html
    assert np.isfinite(df["full.rms_acc_weighted"]).all()


# -- tuning against a reference controller ---------------------------------------------------

TUNE_REF = """
name = "tiny-ref"
seed = 3
[sweep]
base = "paper:skyhook"
[sweep.grid]
"plant.sprung_mass" = [450.0, 650.0]
[sweep.fixed]
"disturbances.mass_variation" = {type = "zero"}
"road" = {type = "iso8608", road_class = "C"}
"simulation.duration" = 0.4
"simulation.dt" = 1.0e-3
[parameters]
"controller.c_sky" = [500.0, 5000.0]
[cost]
metric = "full.rms_acc_weighted"
aggregate = "mean"
reference = "passive"
[optimizer]
maxiter = 1
popsize = 2
"""


def test_tune_cost_relative_to_a_reference_controller(tmp_path: Path) -> None:
    """Each candidate's objective is the mean over the runs of its metric over the
    passive car's on the same scenario (checked against runs made here, one by one)."""
    import pneumatic_suspension as ps
    from pneumatic_suspension.sweeps import load_tune, run_tune

    path = tmp_path / "tune.toml"
    path.write_text(TUNE_REF, encoding="utf-8")
    spec = load_tune(path)
    report = run_tune(spec, tmp_path / "out", workers=2, progress=False)
    assert report["cost"]["reference"] == "passive"
    plan = expand_sweep(spec.sweep)
    passive = {}
    for i, s in enumerate(plan.scenarios):
        sc = load_scenario(plan.scenario_dict(i)).with_updates({"controller": {"name": "passive"}})
        passive[s.scenario_id] = ps.run_scenario(sc, record=False).online_metrics["full"][
            "rms_acc_weighted"
        ]
    assert report["reference_values"] == pytest.approx(passive, rel=1e-12)
    entry = report["history"][0]
    ratios = []
    for i, s in enumerate(plan.scenarios):
        sc = load_scenario(plan.scenario_dict(i)).with_updates(
            {"controller.c_sky": entry["params"]["controller.c_sky"]}
        )
        acc = ps.run_scenario(sc, record=False).online_metrics["full"]["rms_acc_weighted"]
        ratios.append(acc / passive[s.scenario_id])
    assert entry["objective"] == pytest.approx(float(np.mean(ratios)), rel=1e-12)
    assert 0.0 < entry["objective"] < 1.5 and entry["cost"] == entry["objective"]


def test_tune_reference_must_be_a_controller(tmp_path: Path) -> None:
    from pneumatic_suspension.sweeps import load_tune, run_tune

    path = tmp_path / "tune.toml"
    path.write_text(TUNE_REF.replace('reference = "passive"', 'reference = "nope"'))
    with pytest.raises(SweepError, match="(?s)cost.reference = 'nope'.*'nope' is not a known"):
        run_tune(load_tune(path), tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_tune_can_start_from_the_base_values(tmp_path: Path) -> None:
    """optimizer.start = "base": the base scenario's value (here skyhook's default c_sky,
    clipped to the bounds) is one of the first population, so the best is no worse."""
    from pneumatic_suspension.controllers.skyhook import SkyhookConfig
    from pneumatic_suspension.sweeps import load_tune, run_tune

    path = tmp_path / "tune.toml"
    path.write_text(TUNE_REF.replace("popsize = 2", 'popsize = 2\nstart = "base"'))
    report = run_tune(load_tune(path), tmp_path / "out", workers=2, progress=False)
    default = SkyhookConfig.model_fields["c_sky"].default
    tried = [h["params"]["controller.c_sky"] for h in report["history"]]
    assert default in tried
    base_cost = next(
        h["cost"] for h in report["history"] if h["params"]["controller.c_sky"] == default
    )
    assert report["best_cost"] <= base_cost
    path.write_text(
        TUNE_REF.replace("popsize = 2", 'popsize = 2\nstart = "base"').replace(
            "[500.0, 5000.0]", "[100.0, 200.0]"
        )
    )
    report = run_tune(load_tune(path), tmp_path / "out2", workers=2, progress=False)
    assert 200.0 in [h["params"]["controller.c_sky"] for h in report["history"]]  # clipped


@pytest.mark.parametrize("name", ["skyhook", "groundhook", "hybrid", "lqr", "saturation_aware"])
def test_the_real_valve_tune_files(name: str) -> None:
    from pneumatic_suspension.sweeps import load_tune

    spec = load_tune(ROOT / "examples" / "sweeps" / f"tune_{name}_real.toml")
    assert spec.cost.reference == "passive"
    plan = expand_sweep(spec.sweep)
    assert plan.n_scenarios == 8
    # tuned on the study before the ECU timing: its 10 kHz twin's car and sensors
    real = load_scenario(expand_sweep(load_sweep(REAL_10KHZ)).scenario_dict(0))
    for i in range(plan.n_scenarios):
        sc = load_scenario(plan.scenario_dict(i))
        assert sc.controller.name == name
        assert sc.actuator == real.actuator and sc.sensors == real.sensors
        assert all(k.startswith("controller.") for k in spec.ranges())
