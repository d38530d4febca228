"""The realistic study on a whole car (issue 17, item 8): ``robustness_real_full_car.toml``
(its cases counted, its loads recomputed from the seat positions its comment states, every
corner charged below the supply), ``robustness --realistic --vehicle full_car`` end to end on
a subset, and the whole-car table against ratios paired by hand."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pneumatic_suspension import cli
from pneumatic_suspension.commands._study import body_relative, subset_sweep
from pneumatic_suspension.commands.sweep import describe_sweep, robustness_sweep_path
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.sweeps import expand_sweep, load_sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "examples" / "sweeps" / "robustness_real_full_car.toml"
CONTROLLERS = ["passive", "skyhook", "modal_skyhook", "full_lqr", "saturation_aware"]

#: The empty car (the passenger-car preset) and the added masses of the study's comment:
#: (kg, m behind the front axle, m to the left, m above the ground).
EMPTY = (1460.0, 1.011, 0.0, 0.5)
EMPTY_INERTIA = (460.0, 2460.0)  # I_xx, I_yy (kg m^2)
WHEELBASE = 2.814
DRIVER, CO_DRIVER = (75.0, 1.30, 0.37, 0.55), (75.0, 1.30, -0.37, 0.55)
REAR_LEFT, REAR_RIGHT = (75.0, 2.20, 0.37, 0.55), (75.0, 2.20, -0.37, 0.55)
LUGGAGE = (80.0, 3.30, 0.0, 0.60)
LOADS = [
    [DRIVER],
    [DRIVER, CO_DRIVER, REAR_LEFT, REAR_RIGHT],
    [DRIVER, CO_DRIVER, REAR_LEFT, REAR_RIGHT, LUGGAGE],
]


def loaded_car(added: list[tuple[float, float, float, float]]) -> dict[str, float]:
    """Mass, CG and inertias of the empty car with point masses added (parallel axes)."""
    parts = np.array([EMPTY, *added])
    m = parts[:, 0]
    mass = m.sum()
    x, y, z = ((parts[:, k] * m).sum() / mass for k in (1, 2, 3))
    i_xx = EMPTY_INERTIA[0] + (m * ((parts[:, 2] - y) ** 2 + (parts[:, 3] - z) ** 2)).sum()
    i_yy = EMPTY_INERTIA[1] + (m * ((parts[:, 1] - x) ** 2 + (parts[:, 3] - z) ** 2)).sum()
    return {"sprung_mass": mass, "cg_to_front": x, "cg_to_rear": WHEELBASE - x,
            "cg_height": z, "roll_inertia": i_xx, "pitch_inertia": i_yy}  # fmt: skip


# -- the study file --------------------------------------------------------------------------


def test_the_examples_copy_is_the_packaged_study() -> None:
    assert STUDY.resolve() == robustness_sweep_path(True, "full_car").resolve()
    assert robustness_sweep_path(True, "full_car").parent.name == "data"


def test_the_study_has_the_cases_it_claims() -> None:
    spec = load_sweep(STUDY)
    assert spec.grid["controller"] == CONTROLLERS
    assert spec.grid["road.road_class"] == ["A", "B", "C", "D"]
    assert spec.grid["road.speed"] == [10.0, 20.0, 30.0]
    assert len(spec.grid["vehicle"]) == 3 and len(spec.grid["manoeuvres"]) == 2
    assert spec.n_scenarios() == 5 * 4 * 3 * 3 * 2 == 360
    comment = " ".join(ln.lstrip("# ") for ln in STUDY.read_text().splitlines() if ln[:1] == "#")
    stated = re.search(r"(\d+) controllers x (\d+) classes x (\d+) speeds x (\d+) loads x "
                       r"(\d+) manoeuvres \(grid\) = (\d+) runs", comment)  # fmt: skip
    assert stated is not None, comment
    assert list(map(int, stated.groups())) == [5, 4, 3, 3, 2, 360]
    described = describe_sweep(spec)
    assert described.endswith("360 runs of 10 s"), described
    assert "3 loads (full_car 1535-1840 kg)" in described
    assert "2 manoeuvre sets (none, steady_cornering+braking)" in described


def test_the_loads_are_the_seat_positions_the_comment_states() -> None:
    """Each load case's mass, CG and inertias, recomputed from the empty car and the
    occupants and luggage (parallel axes): to the 4 digits the file gives."""
    spec = load_sweep(STUDY)
    for table, added in zip(spec.grid["vehicle"], LOADS, strict=True):
        want = loaded_car(added)
        for field, value in want.items():
            assert table[field] == pytest.approx(value, abs=0.06 if "inertia" in field else 6e-5)
    masses = [t["sprung_mass"] for t in spec.grid["vehicle"]]
    assert masses == [1535.0, 1760.0, 1840.0]
    # the load moves the CG back and up: the rear axle carries more of it
    fronts = [t["cg_to_front"] for t in spec.grid["vehicle"]]
    assert fronts == sorted(fronts) and fronts[0] > EMPTY[1]


def test_every_corner_of_every_load_is_charged_below_the_supply() -> None:
    """Every scenario is valid (the expansion validates them), each corner's air spring
    holds its own static load below the 10 bar supply, and the rear corners' charge
    rises with the load (the CG moves back)."""
    plan = expand_sweep(load_sweep(STUDY))
    supply = plan.scenario_dict(0)["actuator"]["supply_pressure"]
    rear = []
    for i in range(0, plan.n_scenarios, 2):  # the manoeuvres vary fastest, then the loads
        sc = load_scenario(plan.scenario_dict(i))
        charges = sc.vehicle.charges(sc.actuator)
        assert all(c is not None and 1.5e5 < c < supply for c in charges), charges
        if i < 6:
            assert sc.vehicle.sprung_mass == [1535.0, 1760.0, 1840.0][i // 2]
            rear.append(charges[2])
    assert rear == sorted(rear) and rear[0] < rear[-1]


def test_subset_keeps_the_named_values_and_names_a_bad_one() -> None:
    spec = load_sweep(STUDY)
    small = subset_sweep(spec, ["road.road_class=D,A", "vehicle=#3", "road.speed=20"])
    assert small.grid["road.road_class"] == ["A", "D"]  # the file's order
    assert small.grid["vehicle"] == [spec.grid["vehicle"][2]]
    assert small.n_scenarios() == 5 * 2 * 1 * 1 * 2
    with pytest.raises(ValueError, match=r"'road\.speed=25'.*'25' is not a value of road\.speed"):
        subset_sweep(spec, ["road.speed=25"])
    with pytest.raises(ValueError, match=r"#4 is not one of #1-#3"):
        subset_sweep(spec, ["vehicle=#4"])
    with pytest.raises(ValueError, match=r"'plant\.sprung_mass' is not a grid field"):
        subset_sweep(spec, ["plant.sprung_mass=500"])


def test_no_study_for_the_half_car_is_said_so(capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["robustness", "--realistic", "--vehicle", "half_car", "--out", "x"])
    assert code == 2
    assert "--vehicle half_car with --realistic: no study is shipped" in capsys.readouterr().err


# -- the whole-car table ----------------------------------------------------------------------


def test_the_body_table_pairs_each_run_with_passive_on_its_case() -> None:
    """Two cases (a load and a manoeuvre each), passive and one controller: the VTV ratios
    by hand, a failed run left out of the ratios and counted, roll per g the largest."""
    rows = []
    for case, (p_vtv, a_vtv, roll) in enumerate([(2.0, 1.0, 4.0), (4.0, 3.0, math.nan)]):
        for ctrl, vtv in (("passive", p_vtv), ("modal_skyhook", a_vtv)):
            rows.append({"controller.name": ctrl, "vehicle": f"load{case}",
                         "status": "ok", "failed": False, "error": "",
                         "steady.vtv": vtv, "steady.roll_per_g": roll,
                         "steady.pitch_per_g": 2.0, "steady.max_abs_rsd": 0.5 + case,
                         "steady.max_abs_rtf": 0.3, "steady.rms_u": 3.0})  # fmt: skip
    rows.append({**rows[-1], "vehicle": "load2", "status": "air_spring", "failed": True})
    rows.append({**rows[0], "vehicle": "load2"})
    table = body_relative(pd.DataFrame(rows), "steady").set_index("controller")
    active = table.loc["modal_skyhook"]
    assert active["runs"] == 3 and active["failed"] == 1 and active["pairs"] == 2
    assert active["failures"] == "air_spring: 1"
    assert active["vtv_ratio_mean"] == pytest.approx((0.5 + 0.75) / 2)
    assert active["vtv_ratio_max"] == pytest.approx(0.75)
    assert active["roll_per_g_max"] == 4.0 and active["max_abs_rsd"] == 1.5
    assert table.loc["passive", "vtv_ratio_mean"] == 1.0


# -- the command line ------------------------------------------------------------------------


@pytest.mark.timeout(1200)
def test_cli_robustness_realistic_full_car(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The shipped study on one road, speed and load, passive and the modal skyhook, with
    and without the manoeuvres, shortened to 0.3 s a run (the full window)."""
    out = tmp_path / "rrf"
    code = cli.main(["robustness", "--realistic", "--vehicle", "full_car", "--out", str(out),
                     "--duration", "0.3", "--workers", "1", "--subset", "road.road_class=B",
                     "--subset", "road.speed=20", "--subset", "vehicle=#2",
                     "--subset", "controller=passive,modal_skyhook"])  # fmt: skip
    printed, err = capsys.readouterr()
    assert code == 0, err
    assert "summarising the 'full' window" in err and "4/4 scenarios" in err
    assert "whole car relative to passive" in printed
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 4 and not df["failed"].any()
    assert (df["vehicle"].map(json.loads).map(lambda v: v["sprung_mass"]) == 1760.0).all()
    table = json.loads((out / "relative_to_passive_body.json").read_text())
    rows = {r["controller"]: r for r in table["controllers"]}
    assert list(rows) == ["passive", "modal_skyhook"] and table["window"] == "full"
    assert rows["passive"]["vtv_ratio_mean"] == 1.0 and rows["passive"]["rms_u"] == 0.0
    mine = df[df["controller.name"] == "modal_skyhook"].sort_values("manoeuvres")
    ref = df[df["controller.name"] == "passive"].sort_values("manoeuvres")
    by_hand = mine["full.vtv"].to_numpy() / ref["full.vtv"].to_numpy()
    assert rows["modal_skyhook"]["vtv_ratio_mean"] == pytest.approx(by_hand.mean())
    assert rows["modal_skyhook"]["rms_u"] > 0.0
    body = printed.split("whole car relative to passive")[1]
    line = next(x for x in body.splitlines() if x.startswith("modal_skyhook "))
    assert f"{by_hand.mean():.3f}" in line
    # the turn's roll per g only where there is a manoeuvre
    turning = df["manoeuvres"] != "[]"
    assert df.loc[turning, "full.roll_per_g"].gt(0.0).all()
    assert df.loc[~turning, "full.roll_per_g"].isna().all()
    assert (out / "report.html").stat().st_size > 0
