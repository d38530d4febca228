"""The rule for omitted fields (defaults at rest; ``base = "paper"``) and the examples."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from pneumatic_suspension import paper_scenario
from pneumatic_suspension.paper_preset import (
    PAPER_BELLOW_STIFFNESS,
    PAPER_PRESET,
    PAPER_RHO_INF,
    paper_preset,
)
from pneumatic_suspension.scenario import Scenario, ScenarioError, load_scenario, overlay

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
AT_REST = {"z_s": 0.0, "z_s_dot": 0.0, "z_u": 0.0, "z_u_dot": 0.0, "p_as": 0.0}
NO_DISTURBANCES = {k: {"type": "zero"} for k in ("body", "pressure", "mass_variation")}


def leaves(data: Any, prefix: str = "") -> dict[str, Any]:
    """``{"plant.sprung_mass": 550.0, ...}``: every field of a scenario dict."""
    if not isinstance(data, dict):
        return {prefix: data}
    out: dict[str, Any] = {}
    for key, value in data.items():
        out |= leaves(value, f"{prefix}.{key}" if prefix else key)
    return out


def test_paper_toml_is_the_preset_field_by_field() -> None:
    written = leaves(load_scenario(EXAMPLES / "paper.toml").to_dict())
    preset = leaves(load_scenario({"base": "paper:proposed"}).to_dict())
    assert written.keys() == preset.keys()
    assert {k: (v, preset[k]) for k, v in written.items() if v != preset[k]} == {}
    assert load_scenario(EXAMPLES / "paper.toml") == paper_scenario("proposed")


def test_the_preset_holds_only_what_differs_from_the_defaults() -> None:
    defaults = leaves(Scenario().to_dict())
    paper = leaves(paper_scenario("passive").to_dict())
    changed = {k for k in paper if paper[k] != defaults.get(k)}
    preset = set(leaves(PAPER_PRESET))
    assert preset <= changed  # nothing in the preset repeats a default
    tables = {"disturbances.body", "disturbances.pressure", "disturbances.mass_variation"}
    assert {k for k in changed - preset if k.rpartition(".")[0] not in tables} == set()
    assert paper["plant.bellow_stiffness"] == PAPER_BELLOW_STIFFNESS
    assert (paper["initial_state.z_s"], paper["initial_state.p_as"]) == (0.05, 5.0e4)


def test_omitted_fields_are_the_table_1_plant_at_rest() -> None:
    sc = load_scenario({"controller": {"name": "proposed"}})
    assert sc.initial_state.model_dump() == AT_REST
    assert sc.plant.bellow_stiffness == 0.0 and sc.plant.sprung_mass == 550.0
    assert {k: v.type for k, v in sc.disturbances} == dict.fromkeys(NO_DISTURBANCES, "zero")
    assert sc.controller.model_dump()["ppf"]["rho_inf"] == PAPER_RHO_INF  # Table 2
    assert sc.metrics.settling_band == PAPER_RHO_INF


def test_base_paper_starts_from_the_paper_and_the_file_overrides_it(tmp_path: Path) -> None:
    path = tmp_path / "short.toml"
    path.write_text(
        'base = "paper"\nname = "short"\n[controller]\nname = "proposed"\nk1 = 120.0\n'
        '[plant]\nsprung_mass = 600.0\n[road]\ntype = "bump"\n[disturbances.body]\n'
        'type = "constant"\nvalue = 0.2\n',
        encoding="utf-8",
    )
    sc = load_scenario(path)
    paper = paper_scenario("proposed")
    assert sc.name == "short"
    assert sc.initial_state == paper.initial_state  # z_s(0) = 0.05 m from the paper
    assert sc.plant.bellow_stiffness == PAPER_BELLOW_STIFFNESS and sc.plant.sprung_mass == 600.0
    assert sc.controller.model_dump()["k1"] == 120.0
    assert sc.controller.model_dump()["k2"] == paper.controller.model_dump()["k2"]
    assert sc.road.type == "bump" and sc.road.model_dump()["height"] > 0  # replaced whole
    assert sc.disturbances.body.model_dump() == {"type": "constant", "value": 0.2}
    assert sc.disturbances.pressure == paper.disturbances.pressure  # kept
    same = load_scenario({**paper_preset(), "controller": {"name": "proposed", "k1": 120.0}})
    assert sc.with_updates({"name": "x", "plant.sprung_mass": 550.0}) == same.with_updates(
        {"name": "x", "road": {"type": "bump"}, "disturbances.body": {"type": "constant",
                                                                     "value": 0.2}}
    )  # fmt: skip


def test_a_base_file_is_relative_to_the_file_and_chains(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.toml").write_text('base = "paper:eso_backstepping"\n')
    (tmp_path / "b.toml").write_text('base = "sub/a.toml"\n[simulation]\nduration = 2.0\n')
    sc = load_scenario(tmp_path / "b.toml")
    assert sc == paper_scenario("eso_backstepping", simulation__duration=2.0)
    assert load_scenario({"base": "b.toml"}, root=tmp_path) == sc


@pytest.mark.parametrize(
    ("base", "message"),
    [
        ("paper:nonsense", "base = 'paper:nonsense': no controller 'nonsense'; valid: paper, "),
        (3, "base = 3: expected 'paper', 'paper:NAME' or a scenario file path"),
        ("missing.toml", "missing.toml: no such scenario file"),
        ("c.toml", "the bases form a cycle"),
    ],
)
def test_a_bad_base_is_one_clear_line(tmp_path: Path, base: object, message: str) -> None:
    (tmp_path / "c.toml").write_text('base = "c.toml"\n')
    path = tmp_path / "x.toml"
    path.write_text(f"base = {base!r}\n".replace("'", '"'))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_overlay_merges_tables_and_replaces_another_kind() -> None:
    base = {"road": {"type": "sine", "amplitude": 0.02}, "plant": {"sprung_mass": 1.0, "a": 2}}
    over = {"road": {"type": "sine", "frequency": 3.0}, "plant": {"a": 5}}
    assert overlay(base, over) == {
        "road": {"type": "sine", "amplitude": 0.02, "frequency": 3.0},
        "plant": {"sprung_mass": 1.0, "a": 5},
    }
    assert overlay(base, {"road": {"type": "bump"}})["road"] == {"type": "bump"}
    assert base["road"] == {"type": "sine", "amplitude": 0.02}  # unchanged


def test_the_examples_resolve_to_what_they_say() -> None:
    bump = load_scenario(EXAMPLES / "bump.toml")
    assert bump.initial_state.model_dump() == AT_REST and bump.plant.bellow_stiffness == 0.0
    assert bump.road.model_dump() == {"type": "bump", "height": 0.05, "length": 2.0,
                                      "speed": 10.0, "start_time": 0.5}  # fmt: skip
    assert {k: v.type for k, v in bump.disturbances} == dict.fromkeys(NO_DISTURBANCES, "zero")
    assert (bump.simulation.duration, bump.metrics.steady_start) == (3.0, 1.5)
    assert bump.controller.name == "passive"

    iso = load_scenario(EXAMPLES / "iso_c_highway.toml")
    assert iso.initial_state.model_dump() == AT_REST and iso.plant.bellow_stiffness == 0.0
    assert {k: v.type for k, v in iso.disturbances} == dict.fromkeys(NO_DISTURBANCES, "zero")
    assert iso.plant.sprung_mass == 600.0 and iso.actuator.voltage_limit == 10.0
    road = iso.road.model_dump()
    assert (road["type"], road["road_class"], road["speed"], road["seed"]) == (
        "iso8608", "C", 25.0, 1)  # fmt: skip
    ctrl = iso.controller.model_dump()
    assert ctrl["name"] == "proposed" and ctrl["ppf"]["rho_inf"] == 0.05
    assert ctrl["nominal_sprung_mass"] == 550.0 and ctrl["k1"] == 100.0


def test_apply_dotted_deep_copies_plain_data_of_any_type() -> None:
    """The base of a sweep is copied per scenario: nothing of the result is shared with
    the input (dicts, lists, tuples, dict subclasses (copied as dicts), other objects),
    values and the types of lists and tuples are kept, and the updates are set in order."""
    from collections import OrderedDict

    from pneumatic_suspension.scenario import apply_dotted

    class Box:
        def __init__(self, v: list[int]) -> None:
            self.v = v

    box = Box([1])
    base = {"a": {"b": [1, 2.5, {"c": None}], "t": (1, [2])}, "o": OrderedDict(x=[3]),
            "box": box, "flag": True, "s": "text"}  # fmt: skip
    out = apply_dotted(base, [("a.new", 4), ("a.b", [9]), ("z.y", {"k": 1})])
    assert out["a"]["new"] == 4 and out["a"]["b"] == [9] and out["z"] == {"y": {"k": 1}}
    same = apply_dotted(base, [])
    assert {k: v for k, v in same.items() if k != "box"} == {
        k: v for k, v in base.items() if k != "box"
    }
    assert type(same["o"]) is dict and type(same["a"]["t"]) is tuple
    assert type(same["box"]) is Box and same["box"].v == [1]
    same["a"]["b"][2]["c"] = 1
    same["a"]["t"][1].append(3)
    same["o"]["x"].append(4)
    same["box"].v.append(2)
    assert base["a"]["b"][2] == {"c": None} and base["a"]["t"] == (1, [2])
    assert base["o"]["x"] == [3] and box.v == [1] and same["box"] is not box


def test_switching_a_tables_kind_starts_it_at_the_new_kinds_defaults() -> None:
    """``actuator.model``, ``controller.name``, ``road.type``, ``vehicle.model`` set to
    another kind on a loaded scenario (whose dump holds every field of the old kind): the
    table starts afresh at the new kind's defaults, with the fields set in the same update;
    a field the new kind lacks, set explicitly, is still refused."""
    here = Path(__file__).resolve().parents[1]
    valve = load_scenario(here / "examples/scenarios/real_valve.toml")
    assert valve.actuator.model == "valve" and valve.actuator.voltage_limit == 10.0
    ideal = valve.with_updates({"actuator.model": "ideal", "actuator.voltage_limit": 7.0})
    assert ideal.actuator.model == "ideal" and ideal.actuator.voltage_limit == 7.0
    assert "supply_pressure" not in ideal.actuator.model_dump()
    back = ideal.with_updates({"actuator.model": "valve", "actuator.supply_pressure": 9.0e5})
    assert back.actuator.supply_pressure == 9.0e5
    assert back.actuator.dead_band == type(back.actuator)().dead_band != valve.actuator.dead_band
    with pytest.raises(ScenarioError, match="actuator.supply_pressure"):
        valve.with_updates({"actuator.model": "ideal", "actuator.supply_pressure": 5.0e5})
    sky = paper_scenario("proposed").with_updates({"controller.name": "skyhook"})
    assert sky.controller == load_scenario({"controller": "skyhook"}).controller
    # an ISO road's length (2 km) is not a bump's (at most 100 m): not carried over
    bump = valve.with_updates({"road.type": "bump", "road.height": 0.02})
    assert bump.road.type == "bump" and bump.road.height == 0.02
    car = valve.with_updates({"vehicle.model": "half_car"})
    assert car.vehicle.model == "half_car" and car.actuator == valve.actuator
    # the same kind again changes nothing
    assert valve.with_updates({"actuator.model": "valve"}) == valve
