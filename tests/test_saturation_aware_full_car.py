"""saturation_aware at each corner of the full car (issue 17's target on the realistic
study): the corner's load acceleration (``load_bandwidth``, docs/paper-notes.md, "The
realistic study on a whole car") is what keeps the per-corner design alive through
braking in a turn; on the quarter car it is off, so the quarter car's runs are today's."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.controllers.saturation_aware import (
    LOAD_BANDWIDTH_PER_CORNER,
    SaturationAwareConfig,
)
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.simulator import nominal_corner
from pneumatic_suspension.sweeps import expand_sweep, load_sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "examples" / "sweeps" / "robustness_real_full_car.toml"


def study_case(controller: Any, duration: float) -> dict[str, Any]:
    """The study's own run of ``controller`` on class A at 10 m/s, the lightest load,
    braking in a turn (the 0.4 g turn from t = 0, 0.5 g braking from 3 s)."""
    plan = expand_sweep(load_sweep(STUDY))
    for i in range(plan.n_scenarios):
        d = plan.scenario_dict(i)
        if (
            d["controller"] in ("saturation_aware", {"name": "saturation_aware"})
            and d["road"]["road_class"] == "A"
            and d["road"]["speed"] == 10.0
            and d["vehicle"]["sprung_mass"] == 1535.0
            and d["manoeuvres"]
        ):
            d["controller"] = controller
            d["simulation"]["duration"] = duration
            return d
    raise AssertionError("the study has no such case")


def test_the_load_acceleration_is_on_only_with_several_corners() -> None:
    """Unset, the bandwidth is 0 on the quarter car (today's law, bit for bit) and
    LOAD_BANDWIDTH_PER_CORNER at every corner of the full car; a set value wins."""
    cfg = SaturationAwareConfig()
    quarter = load_scenario({"controller": "saturation_aware"})
    assert nominal_corner(quarter).corner_count == 1
    assert cfg.load_bandwidth_for(nominal_corner(quarter)) == 0.0
    full = load_scenario(study_case("saturation_aware", 1.0))
    corners = [nominal_corner(full, c) for c in range(4)]
    assert [c.corner_count for c in corners] == [4, 4, 4, 4]
    assert {cfg.load_bandwidth_for(c) for c in corners} == {LOAD_BANDWIDTH_PER_CORNER}
    set_one = SaturationAwareConfig(load_bandwidth=3.0)
    assert set_one.load_bandwidth_for(nominal_corner(quarter)) == 3.0
    with pytest.raises(ValueError, match="load_bandwidth"):
        SaturationAwareConfig(load_bandwidth=-1.0)


def test_braking_in_a_turn_finishes_and_beats_passive_on_the_full_car() -> None:
    """The study's class A run with braking in a turn, 5 s: without the load acceleration
    (load_bandwidth = 0, the per-corner design before it) the state blows up after the
    braking starts; with it the run finishes with well under passive's vibration total
    value (measured 0.5-0.6 of it)."""
    duration = 5.0
    passive = ps.simulate(load_scenario(study_case("passive", duration)))
    vtv_passive = passive.metrics("steady")["vtv"]
    before = ps.simulate(
        load_scenario(study_case({"name": "saturation_aware", "load_bandwidth": 0.0}, duration)),
        on_error="return",
    )
    assert before.status != "ok"
    after = ps.simulate(load_scenario(study_case("saturation_aware", duration)), on_error="return")
    assert after.status == "ok", after.message
    ratio = after.metrics("steady")["vtv"] / vtv_passive
    assert ratio < 0.8, ratio
