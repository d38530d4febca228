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
    K2_PER_CORNER,
    K3_PER_CORNER,
    LOAD_BANDWIDTH_PER_CORNER,
    SaturationAwareConfig,
)
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.simulator import nominal_corner
from pneumatic_suspension.sweeps import expand_sweep, load_sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "examples" / "sweeps" / "robustness_real_full_car.toml"


def study_case(controller: Any, duration: float, speed: float = 10.0) -> dict[str, Any]:
    """The study's own run of ``controller`` on class A at ``speed`` (m/s), the lightest
    load, braking in a turn (the 0.4 g turn from t = 0, 0.5 g braking from 3 s)."""
    plan = expand_sweep(load_sweep(STUDY))
    for i in range(plan.n_scenarios):
        d = plan.scenario_dict(i)
        if (
            d["controller"] in ("saturation_aware", {"name": "saturation_aware"})
            and d["road"]["road_class"] == "A"
            and d["road"]["speed"] == speed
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


def test_the_funnel_is_off_and_the_gains_stiffer_only_at_the_corners_of_a_body() -> None:
    """By default the funnel runs on the quarter car (today's law) and not at the corners
    of the full car, whose k2 and k3 are k2_several_corners and k3_several_corners (the
    quarter car keeps k2 = 0.88 and k3 = 0.32); ``funnel_on_several_corners`` keeps the
    funnel there, ``use_funnel`` = false takes it off everywhere. A scenario that goes
    through its table (``with_updates``, as a re-run of a saved one does) keeps them."""
    quarter = nominal_corner(load_scenario({"controller": "saturation_aware"}))
    full = nominal_corner(load_scenario(study_case("saturation_aware", 1.0)), 1)
    cfg = SaturationAwareConfig()
    assert cfg.funnel_for(quarter) and not cfg.funnel_for(full)
    kept = SaturationAwareConfig(funnel_on_several_corners=True)
    assert kept.funnel_for(quarter) and kept.funnel_for(full)
    off = SaturationAwareConfig(use_funnel=False, funnel_on_several_corners=True)
    assert not off.funnel_for(quarter) and not off.funnel_for(full)
    on_full, on_quarter = cfg.parameters(full, 1e-4, 10.0), cfg.parameters(quarter, 1e-4, 10.0)
    assert (on_full["use_ppf"], on_quarter["use_ppf"]) == (0.0, 1.0)
    assert (on_full["k2"], on_full["k3"]) == (K2_PER_CORNER, K3_PER_CORNER)
    assert (on_quarter["k2"], on_quarter["k3"]) == (0.88, 0.32)
    both = SaturationAwareConfig(k2=2.0, k3=1.0, k2_several_corners=3.0, k3_several_corners=1.5)
    assert both.gains_for(quarter) == (2.0, 1.0) and both.gains_for(full) == (3.0, 1.5)
    sc = load_scenario(study_case("saturation_aware", 1.0))
    again = sc.with_updates({"simulation.duration": 2.0}).controller
    assert again.gains_for(full) == (K2_PER_CORNER, K3_PER_CORNER)
    assert not again.funnel_for(full)
    with pytest.raises(ValueError, match="k2_several_corners"):
        SaturationAwareConfig(k2_several_corners=0.0)


#: the per-corner design before: the funnel at every corner, the quarter car's k2 and k3
BEFORE = {
    "name": "saturation_aware",
    "funnel_on_several_corners": True,
    "k2_several_corners": 0.88,
    "k3_several_corners": 0.32,
}


def test_braking_in_a_turn_at_30_m_s_finishes_and_beats_passive() -> None:
    """The study's class A run at 30 m/s braking in a turn (one of the 8 runs the
    per-corner design lost): with the funnel at every corner and the quarter car's k2, k3
    (the design before) the body rolls away from the corners' references in the turn's
    onset, the valves go to their limits and the state blows up (measured at 1.45 s);
    now the run finishes, the worst corner's travel within the rattle space (measured
    max|RSD| 0.52; 2.5 with the funnel kept on the same case at 10 m/s), with well under
    passive's vibration total value (measured 0.53 of it)."""
    duration = 5.0
    passive = ps.simulate(load_scenario(study_case("passive", duration, speed=30.0)))
    vtv_passive = passive.metrics("steady")["vtv"]
    before = ps.simulate(load_scenario(study_case(BEFORE, duration, 30.0)), on_error="return")
    assert before.status != "ok"
    after = ps.simulate(
        load_scenario(study_case("saturation_aware", duration, 30.0)), on_error="return"
    )
    assert after.status == "ok", after.message
    full = after.metrics("full")
    assert full["max_abs_rsd"] < 1.0, full["max_abs_rsd"]
    ratio = after.metrics("steady")["vtv"] / vtv_passive
    assert ratio < 0.7, ratio
