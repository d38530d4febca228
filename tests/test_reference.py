"""docs/scenario-reference.md: every scenario, sweep and tuning file field, generated from
the schema (pneumatic_suspension.reference), committed and never stale."""

from __future__ import annotations

import tomllib
import typing
from pathlib import Path

import pytest
from pydantic import TypeAdapter

from pneumatic_suspension import reference
from pneumatic_suspension.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "scenario-reference.md"


def test_the_committed_page_is_what_the_code_generates() -> None:
    assert PAGE.read_text(encoding="utf-8") == reference.field_reference(), (
        "docs/scenario-reference.md is stale: run .venv/bin/python scripts/scenario_reference.py"
    )


def test_the_readme_links_the_page() -> None:
    assert "docs/scenario-reference.md" in (ROOT / "README.md").read_text(encoding="utf-8")


def _scenario_fields(cls: typing.Any = Scenario, prefix: str = "") -> set[str]:
    """Every dotted field of the scenario models, through tables and unions."""
    from pneumatic_suspension import controllers  # noqa: F401
    from pneumatic_suspension._schema import fields_of, models_in
    from pneumatic_suspension.controllers.interface import ControllerConfig

    out: set[str] = set()
    for name, info in (fields_of(cls) or {}).items():
        out.add(prefix + name)
        annotation = info.annotation
        if typing.get_origin(annotation) is tuple and typing.get_args(annotation):
            annotation = typing.get_args(annotation)[0]
        for sub in models_in(annotation):
            subs = list(ControllerConfig.registry.values()) if sub is ControllerConfig else [sub]
            for model in subs:
                if model.__module__.startswith("pneumatic_suspension."):
                    out |= _scenario_fields(model, f"{prefix}{name}.")
    return out


def test_every_field_has_a_row_with_a_meaning_a_default_and_the_values_it_takes() -> None:
    rows = reference.reference_rows()
    documented = {r.dotted for r in rows}
    # the three disturbances share their tables: shown once, under the first
    shared = {f"disturbances.{d}.": "disturbances.body." for d in ("pressure", "mass_variation")}
    fields = set()
    for name in _scenario_fields():
        for prefix, first in shared.items():
            name = first + name.removeprefix(prefix) if name.startswith(prefix) else name
        fields.add(name)
    assert fields - documented == set()
    for r in rows:
        assert r.meaning and r.default and r.valid, r
        # a plain value (not a table) has an example too
        if r.info is not None and not r.valid.startswith(("one of", "the table", "a list of the")):
            assert r.example, r


def test_every_example_is_a_valid_value_of_its_field() -> None:
    for r in reference.reference_rows():
        if r.info is None or not r.example:
            continue
        value = tomllib.loads(f"x = {r.example}")["x"]
        kind = r.info.annotation
        if r.info.metadata:  # its bounds
            kind = typing.Annotated[(kind, *r.info.metadata)]  # type: ignore[valid-type]
        adapter: TypeAdapter[typing.Any] = TypeAdapter(kind)
        adapter.validate_python(value)  # raises if the example is not one the field takes


def test_what_the_issue_found_undescribed_is_described() -> None:
    page = PAGE.read_text(encoding="utf-8")
    rows = {(r.table, r.dotted): r for r in reference.reference_rows()}
    # the CSV road: its fields and how the file is read
    assert ("road.profile", "road.path") in rows and '## [road] type = "profile"' in page
    assert "A CSV road: a text file with a header row" in page
    # the controller's sampling and the sensors' delay
    period = rows[("simulation", "simulation.sample_period")]
    assert period.unit == "s" and "zero-order hold" in period.meaning
    delay = rows[("sensors", "sensors.delay")]
    assert delay.unit == "whole controller samples" and "delay * sample_period" in page


def test_the_supplements_name_fields_that_need_them() -> None:
    # a meaning for a field the schema describes, or an example for one a shipped file
    # sets, is stale: the test fails until it is removed
    assert reference.supplements_used() == set(reference.MEANINGS) | set(reference.EXAMPLES)
    keys = {s.key for s in reference.sections()}
    assert set(reference.NOTES) <= keys


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("simulated time (s)", ("simulated time", "s")),
        ("RK4 step (s); below 2.5 ms", ("RK4 step; below 2.5 ms", "s")),
        ("gas constant R (J/(kg K))", ("gas constant R", "J/(kg K)")),
        ("time (s) or distance (m)", ("time (s) or distance (m)", "")),
        (
            "record every n-th step (0: metrics only)",
            ("record every n-th step (0: metrics only)", ""),
        ),
    ],
)
def test_split_unit(text: str, expected: tuple[str, str]) -> None:
    assert reference.split_unit(text) == expected
