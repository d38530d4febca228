"""The reference of every scenario, sweep and tuning file field, generated from the schema.

:func:`field_reference` walks the pydantic models (:class:`~.scenario.Scenario`, every
built-in controller's config, :class:`~.sweeps.spec.SweepSpec`,
:class:`~.sweeps.tune.TuneSpec`) and writes one Markdown page: per table its docstring and
one row per field with its meaning and unit (from the field's ``description``: the last
parenthesised group that reads as a unit), its default, its valid range (the field's
constraints, choices and type), and an example (a value a shipped example file gives it,
else its default). ``scripts/scenario_reference.py`` writes it to
``docs/scenario-reference.md``; ``tests/test_reference.py`` fails when that file is not
what the code generates, so the page cannot go stale.

What the schema does not say is in :data:`MEANINGS` (the meaning of a field that has no
``description``), :data:`EXAMPLES` (an example of a field without a default that no
example file sets) and :data:`NOTES` (a paragraph under a table): each entry must name a
field or table that exists, a meaning one that still lacks a description and an example
one that still lacks another (the test checks them), so none can go stale either.
"""

from __future__ import annotations

import inspect
import re
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import annotated_types
import tomli_w
from pydantic import TypeAdapter
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from ._registry import family_of
from ._schema import fields_of, models_in, tag_of, valid_range

__all__ = [
    "EXAMPLES",
    "MEANINGS",
    "NOTES",
    "Row",
    "Section",
    "example_values",
    "field_reference",
    "reference_rows",
    "sections",
    "split_unit",
    "supplements_used",
]

#: The meaning of the fields whose model gives no ``description`` (by dotted name, a
#: union member's fields under its tag: ``road.type``).
MEANINGS: dict[str, str] = {
    "base": "the scenario this file starts from: 'paper' (the paper's section 4.1 "
    "set-up), 'paper:NAME' (that with controller NAME) or a scenario file (relative to "
    "this one); what this file gives is laid over it (a key of the file, not a field of "
    "the scenario: read by load_scenario)",
    "plant.tire_liftoff": "if true the contact force never pulls the wheel down: the "
    "dynamic tire force is capped at the static load (docs/paper-notes.md, lift-off)",
    "plant.load_weight_change": "if true a sprung-mass variation also changes the weight on "
    "the body (-(m_s(t) - m_s) g); false (the paper's model): the mass varies in the "
    "inertia only",
    "controller.ppf.on_violation": "'stop' the run when e1 leaves the funnel, or 'continue' "
    "(recorded as ppf_violated, the transformation saturated just inside the bound)",
    "sweep.random.FIELD": "a quoted dotted scenario field -> its distribution (a table, "
    "below): the field's value in each draw",
}

#: An example of the fields that neither have a default nor get a value in a shipped
#: example file (by dotted name; ``@tag`` for a table of a kind).
EXAMPLES: dict[str, Any] = {
    "plugins": ["my_controller.py"],
    "road.axis_values@profile": [0.0, 0.5, 1.0, 1.5],
    "road.heights@profile": [0.0, 0.01, 0.0, -0.01],
    "disturbances.body.value@constant": 0.5,
    "disturbances.body.t@series": [0.0, 1.0, 2.0, 3.0],
    "disturbances.body.values@series": [0.0, 0.2, 0.0, -0.2],
    "disturbances.body.path@series": "disturbance.csv",
    "controller.static_pressure@groundhook": 400000.0,
    "controller.static_pressure@hybrid": 400000.0,
    "controller.static_pressure@lqr": 400000.0,
    "controller.sampled_design@lqr": False,
    "controller.static_pressure@skyhook": 400000.0,
    "controller.static_pressure@saturation_aware": 400000.0,
    "controller.dead_band@saturation_aware": 0.03,
    "controller.full_scale_voltage@saturation_aware": 10.0,
    "simulation.record_signals": ["u", "e1"],
    "actuator.sonic_conductance@valve": 2.0e-8,
    "actuator.exhaust_conductance@valve": 2.0e-8,
    "sensors.channels": ["z_s_ddot", "deflection", "p_as"],
    "faults.time@valve_stuck": 4.0,
    "faults.time@sensor_dropout": 2.0,
    "faults.channel@sensor_dropout": "p_as",
    "road.speed@sine": 20.0,
    "road.vehicle_speed@profile": 20.0,
    "road.left_heights@profile": [0.0, 0.002, 0.001, -0.001],
    "road.right_heights@profile": [0.0, 0.001, 0.002, 0.0],
    "manoeuvres.times@table": [0.0, 1.0, 2.0, 3.0],
    "manoeuvres.a_x@table": [0.0, -4.0, -4.0, 0.0],
    "manoeuvres.a_y@table": [0.0, 0.0, 3.0, 3.0],
    # the same field of every kind (a controller's, an actuator's)
    "controller.nominal_sprung_mass": 1400.0,
    "controller.policy": "runs/learned/learned_policy.npz",
    "controller.load_bandwidth": 7.0,
    "controller.voltage_limit": 10.0,
    "controller.command_rate_limit": 2000.0,
    "controller.dead_band": 0.03,
    "controller.nominal_damper_coefficient": 2300.0,
    "controller.command_delay": 1,
    "actuator.voltage_limit": 10.0,
    "road.speed@step": 20.0,
    "faults.duration@sensor_dropout": 0.5,
    "sweep.base_scenario": {"road": {"type": "iso8608", "road_class": "C"}},
    "sweep.random.FIELD.uniform": [10.0, 30.0],
    "sweep.random.FIELD.integers": [0, 1000],
    "sweep.random.FIELD.normal": [550.0, 50.0],
    "sweep.random.FIELD.choice": ["A", "B", "C"],
    "tune.parameters.FIELD.bounds": [20.0, 300.0],
}

#: A paragraph under a table (by its dotted name; a union member under its tag).
NOTES: dict[str, str] = {
    "simulation": "The controller runs every `sample_period` (a whole multiple of `dt`; "
    "none: every RK4 step) and its voltage is held in between (zero-order hold); the plant "
    "is stepped every `dt` and the metrics are accumulated at every step. `record_every` "
    "thins the recording only (the metrics do not change with it).",
    "sensors": "`delay` is counted in controller samples: the controller gets, at each "
    "sample, the reading taken `delay` samples earlier (`delay * sample_period` s; until "
    "then, the first reading). Every channel passes through its bias, its noise (one seeded "
    "stream in channel order), its quantisation (`resolution`), the sensor faults and then "
    "the delay; the channels a controller does not declare are NaN.",
    "road.profile": "A CSV road: a text file with a header row naming its columns, "
    "comma-separated, one sample per line (`#` lines and blank lines skipped), e.g. "
    "`t,z` then `0.0,0.0`, `0.01,0.0012`, ... for a time axis (heights in m) or `x,z` for a "
    "distance axis with `speed`. A relative `path` in a scenario file is relative to that "
    "file. At least 4 rows, all finite, the axis strictly increasing. "
    "`examples/scenarios/measured_road.toml` drives one (`measured_road.csv`).",
}

_SOURCES = Path(__file__).resolve().parent
_REPO = _SOURCES.parents[1]  # a source checkout: its examples give the examples


# -- units and meanings -------------------------------------------------------------------
_UNIT_WORDS = frozenset(
    ["m", "s", "kg", "N", "Pa", "V", "Hz", "K", "J", "rad", "cycles", "abs", "samples",
     "controller", "whole", "stroke", "fractions", "or", "-", "1"]
)  # fmt: skip


def _groups(text: str) -> list[tuple[int, int]]:
    """The (start, end) of each outermost parenthesised group of ``text``."""
    out, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch == "(":
            start = i if depth == 0 else start
            depth += 1
        elif ch == ")" and depth:
            depth -= 1
            if depth == 0:
                out.append((start, i + 1))
    return out


def split_unit(description: str) -> tuple[str, str]:
    """``("simulated time", "s")`` from ``"simulated time (s)"``: the one parenthesised
    group that reads as a unit, and the text without it (``""`` if there is none, or
    several: ``"time (s) or distance (m)"`` keeps both)."""
    units = []
    for start, end in _groups(description):
        inner = description[start + 1 : end - 1].strip()
        words = re.sub(r"\^-?[0-9.]+|[/*()]", " ", inner).split()
        if words and all(w in _UNIT_WORDS for w in words):
            units.append((start, end, inner))
    if len(units) != 1:
        return description, ""
    start, end, inner = units[0]
    return (description[:start].rstrip() + description[end:]).strip(), inner


# -- values -------------------------------------------------------------------------------
def _toml(value: Any) -> str:
    """``value`` as a TOML file writes it (inline; ``none`` for None)."""
    if value is None:
        return "none"
    if isinstance(value, Path):
        value = str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = [f"{_key(k)} = {_toml(v)}" for k, v in value.items()]
        return "{ " + ", ".join(items) + " }" if items else "{}"
    return tomli_w.dumps({"x": value}).strip().removeprefix("x = ")


def _key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else f'"{key}"'


def _default(info: FieldInfo) -> Any:
    if info.default is not PydanticUndefined:
        return info.default
    if info.default_factory is not None:
        return info.default_factory()  # type: ignore[call-arg]
    return PydanticUndefined


_PLURALS = {"a number": "numbers", "a whole number": "whole numbers", "text": "texts"}


def _kind(annotation: Any) -> str:
    """A plain reading of a field's type."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return _kind(args[0])
    if origin in (typing.Union, types.UnionType):
        kinds = " or ".join(dict.fromkeys(_kind(a) for a in args if a is not type(None)))
        return kinds + (" (or none)" if type(None) in args else "")
    if origin is typing.Literal:
        return ", ".join(_toml(a) for a in args)
    if origin in (tuple, list):
        if len(args) == 2 and args[1] is not Ellipsis:
            return f"[{_kind(args[0])}, {_kind(args[1])}]"
        inner = _kind(args[0]) if args else "any value"
        return f"a list of {_PLURALS.get(inner, inner)}"
    if origin in (dict, Mapping) or fields_of(annotation) is not None:
        return "a table"
    names = {bool: "true or false", int: "a whole number", float: "a number", str: "text",
             Path: "a file path", Any: "any value"}  # fmt: skip
    return names.get(annotation, str(annotation))


def _valid(name: str, info: FieldInfo) -> str:
    """The values a field accepts: its bounds, its choices or its type."""
    text = valid_range(name, info).removeprefix("valid: ")
    if text:
        text += " (or none)" if type(None) in typing.get_args(info.annotation) else ""
    else:
        text = _kind(info.annotation)
    for item in info.metadata:
        if isinstance(item, annotated_types.MinLen):
            what = "character" if "text" in text else "entry"
            text += f", at least {item.min_length} {what}{'s' if item.min_length > 1 else ''}"
    return text


# -- the rows -----------------------------------------------------------------------------
class Row(typing.NamedTuple):
    """One field of the reference: its dotted name (a union member's under its tag, as
    ``road.type``), the table it is in and the cells of its row."""

    dotted: str
    table: str
    meaning: str
    unit: str
    default: str
    valid: str
    example: str
    info: FieldInfo | None = None  # the field (None: a key that is not one)


class Section(typing.NamedTuple):
    """One table of a file: its title, its docstring as Markdown, its key (the dotted
    name, ``road.sine`` for a union member) and its rows."""

    title: str
    doc: str
    key: str
    rows: list[Row]


def _models(annotation: Any) -> tuple[list[Any], bool]:
    """The model classes a field holds, and whether it holds a list of them."""
    if typing.get_origin(annotation) is tuple:
        args = typing.get_args(annotation)
        inner = models_in(args[0]) if args else []
        return inner, bool(inner)
    return models_in(annotation), False


def _is_tag(info: FieldInfo) -> bool:
    """``type: Literal["sine"]``: the field that names a table's kind."""
    args = typing.get_args(info.annotation)
    return typing.get_origin(info.annotation) is typing.Literal and len(args) == 1


def _first_line(cls: Any) -> str:
    """The first sentence of a class's docstring."""
    text = _clean((inspect.getdoc(cls) or "").split("\n\n", 1)[0]) if cls.__doc__ else ""
    return re.split(r"\.(?:\s|$)", text, maxsplit=1)[0]


class _Walker:
    """Collects the sections of a file: a model's table, then each table below it (a
    nested model once, where it first appears: the controllers share theirs)."""

    def __init__(self, examples: Mapping[str, list[Any]]) -> None:
        self.examples = examples
        self.sections: list[Section] = []
        self.shown: dict[Any, str] = {}  # model class -> the key of its section
        self.used: set[str] = set()  # the MEANINGS and EXAMPLES keys that were needed

    def table(
        self,
        title: str,
        key: str,
        cls: Any,
        prefix: str,
        tag: str = "",
        unit_of: str = "",
        preset: Mapping[str, Any] | None = None,
    ) -> Section:
        """``preset``: what the table's default preset fills in (a vehicle's fields)."""
        fields = fields_of(cls) or {}
        doc = _clean(inspect.getdoc(cls) or "") if cls.__doc__ else ""
        section = Section(title, doc, key, [])
        self.sections.append(section)
        self.shown.setdefault(cls, key)
        if preset is None:
            presets = getattr(cls, "presets", None)
            field = fields.get("preset")
            if isinstance(presets, Mapping) and field is not None:
                preset = presets.get(field.default)
        preset = preset or {}
        for name, info in fields.items():
            row = self.row(f"{prefix}{name}", key, name, info, tag, unit_of)
            if row.default == "required" and name in preset:
                value = _toml(preset[name])
                row = row._replace(default=f"the preset's: {value}", example=value)
            section.rows.append(row)
        for name, info in fields.items():
            self.nested(f"{prefix}{name}", info, fields, preset.get(name))
        return section

    def nested(
        self,
        dotted: str,
        info: FieldInfo,
        siblings: Mapping[str, FieldInfo],
        preset: Mapping[str, Any] | None = None,
    ) -> None:
        models, _ = _models(info.annotation)
        family = family_of(models[0]) if len(models) == 1 else None
        if family is not None:  # a controller by its name, a vehicle, an actuator by model
            for name, cls in sorted(family.registry.items()):
                if cls.__module__.startswith(__package__ + "."):  # the built-in ones
                    self.table(f'[{dotted}] {family.tag} = "{name}"', f"{dotted}.{name}",
                               cls, f"{dotted}.", name)  # fmt: skip
        elif len(models) == 1 and models[0] not in self.shown:
            self.table(f"[{dotted}]", dotted, models[0], f"{dotted}.", preset=preset)
        elif len(models) > 1 and models[0] not in self.shown:
            sharing = [n for n, i in siblings.items() if i.annotation == info.annotation]
            unit_of = "; ".join(
                f"{split_unit(siblings[n].description or '')[1]} ({n})" for n in sharing
            ) if len(sharing) > 1 else ""  # fmt: skip
            for cls in models:
                tag = tag_of(cls)
                self.table(f'[{dotted}] type = "{tag}"', f"{dotted}.{tag}", cls, f"{dotted}.",
                           tag, unit_of)  # fmt: skip

    def row(
        self, dotted: str, table: str, name: str, info: FieldInfo, tag: str, unit_of: str
    ) -> Row:
        meaning, unit = split_unit(info.description or "")
        models, many = _models(info.annotation)
        if not meaning and dotted in MEANINGS:
            meaning = MEANINGS[dotted]
            self.used.add(dotted)
        if not meaning and _is_tag(info):
            meaning = f"selects this kind of table: {_toml(info.default)}"
        if not meaning and len(models) == 1:
            meaning = _first_line(models[0])
        if "unit of the disturbed quantity" in meaning and unit_of:
            unit = unit_of
        default = _default(info)
        if not models:
            shown = "required" if default is PydanticUndefined else _toml(default)
            example = self.example(dotted, tag, default)
            return Row(dotted, table, meaning, unit, shown, _valid(name, info), example, info)
        if many:
            return Row(dotted, table, meaning, unit, "none",
                       f"a list of the `[[{dotted}]]` tables below", "", info)  # fmt: skip
        family = family_of(models[0]) if len(models) == 1 else None
        if len(models) > 1 or family is not None:
            label = "type" if family is None else family.tag
            value = tag_of(default) if family is None else getattr(default, family.tag)
            shown = f"{label} = {_toml(value)}"
            first = self.shown.get(models[0])
            where = f"the `[{first.rsplit('.', 1)[0]}]` tables" if first else "the tables below"
            return Row(dotted, table, meaning, unit, shown, f"one of {where}", "", info)
        first = self.shown.get(models[0])
        where = f"the table `[{first}]`" if first else "the table below"
        return Row(dotted, table, meaning, unit, _changed(models[0], default), where, "", info)

    def example(self, dotted: str, tag: str, default: Any) -> str:
        """A value the shipped examples give the field (other than its default), else
        the default."""
        key = f"{dotted}@{tag}" if tag else dotted
        for k in (key, dotted):  # a kind's own example, else one for every kind
            if k in EXAMPLES:
                self.used.add(k)
                return _toml(EXAMPLES[k])
        for value in self.examples.get(key, []):
            if value != default and not (isinstance(value, Mapping) and not value):
                if isinstance(value, Mapping):  # a sweep's [grid]: its first entry
                    value = dict([next(iter(value.items()))])
                return _toml(value)
        if default is PydanticUndefined or default is None or default in ((), {}):
            return ""
        return _toml(default)


def _changed(cls: Any, default: Any) -> str:
    """A nested table's default: its fields' own, or which of them differ."""
    if default is PydanticUndefined:
        return "required"
    if default is None:
        return "none"
    try:
        plain = cls()
    except Exception:  # noqa: BLE001  (a table without defaults of its own)
        return "its fields' defaults"
    dump = TypeAdapter(cls).dump_python
    own = dump(plain, mode="json")
    changed = {k: v for k, v in dump(default, mode="json").items() if own.get(k) != v}
    return f"its fields' defaults but {_toml(changed)}" if changed else "its fields' defaults"


def _clean(doc: str) -> str:
    """A docstring as Markdown: roles and double backquotes as code, wrapped lines
    joined into paragraphs, a ``::`` block as TOML, the ``Attributes:`` list (the table
    says it) left out."""
    doc = re.sub(r":(?:class|meth|func|data|mod|attr):`~?\.?([^`]+)`", r"`\1`", doc)
    doc = doc.replace("``", "`")
    out = []
    for para in doc.split("\n\n"):
        if para.lstrip().startswith("Attributes:"):
            break
        if para.startswith("    "):
            out.append("```toml\n" + inspect.cleandoc(para) + "\n```")
        else:
            text = " ".join(line.strip() for line in para.splitlines())
            out.append(text[:-1] if text.endswith("::") else text)
    return "\n\n".join(out)


# -- examples from the shipped files ------------------------------------------------------
#: Sweep and tuning keys whose value is a table of dotted scenario fields (an example is
#: its first entry).
_FIELD_TABLES = frozenset({"grid", "fixed", "parameters", "constraints"})


#: The field naming the kind of a table that is not chosen by its ``type``.
_TAGS = {"controller.": "name", "vehicle.": "model", "actuator.": "model"}


def example_values(root: Path = _REPO) -> dict[str, list[Any]]:
    """Every value the example scenario, sweep and tuning files (``root/examples``) give
    a field, by dotted name (``name@tag`` inside a table of a kind: ``road.path@profile``,
    ``controller.k1@proposed``)."""
    out: dict[str, list[Any]] = {}

    def walk(data: Mapping[str, Any], prefix: str, tag: str) -> None:
        # a table of several kinds: its type (a controller: its name; a vehicle, an
        # actuator: its model)
        tag = str(data.get(_TAGS.get(prefix, "type"), tag))
        for key, value in data.items():
            dotted = f"{prefix}{key}"
            if isinstance(value, Mapping) and key not in _FIELD_TABLES:
                walk(value, f"{dotted}.", "")
            elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
                for item in value:
                    walk(item, f"{dotted}.", "")
            else:
                out.setdefault(f"{dotted}@{tag}" if tag else dotted, []).append(value)

    for path in sorted((root / "examples" / "scenarios").glob("*.toml")):
        walk(tomllib.loads(path.read_text(encoding="utf-8")), "", "")
    for path in sorted((root / "examples" / "sweeps").glob("*.toml")):
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        walk({k: v for k, v in data.items() if k != "base_scenario"},
             "tune." if "parameters" in data else "sweep.", "")  # fmt: skip
        walk(data.get("base_scenario") or {}, "", "")
    return out


# -- the page -----------------------------------------------------------------------------
def sections(root: Path = _REPO) -> list[Section]:
    """Every table of a scenario, a sweep and a tuning file, in page order."""
    return _walk(root).sections


def supplements_used(root: Path = _REPO) -> set[str]:
    """The keys of :data:`MEANINGS` and :data:`EXAMPLES` the page needs (the schema and
    the example files leave those fields without a meaning or an example)."""
    return _walk(root).used


def _walk(root: Path) -> _Walker:
    from . import actuators, controllers, vehicles  # noqa: F401  (register the built-in ones)
    from .scenario import Scenario
    from .sweeps.spec import Distribution, SweepSpec
    from .sweeps.tune import ParameterRange, TuneSpec

    walker = _Walker(example_values(root))
    top = walker.table("Scenario file: the top level", "", Scenario, "")
    choices = '"paper", "paper:NAME" or a file path'
    top.rows.insert(0, Row("base", "", MEANINGS["base"], "", "none", choices, '"paper:proposed"'))
    walker.used.add("base")
    walker.table("Sweep file: the top level", "sweep", SweepSpec, "sweep.")
    random = next(s for s in walker.sections if s.key == "sweep.random")
    field = MEANINGS["sweep.random.FIELD"]
    example = "{ uniform = [10.0, 30.0] }"
    random.rows.append(Row("sweep.random.FIELD", random.key, field, "", "none", "a table", example))
    walker.used.add("sweep.random.FIELD")
    walker.table("[sweep.random] a field's distribution", "sweep.random.FIELD",
                 Distribution, "sweep.random.FIELD.")  # fmt: skip
    walker.table("Tuning file: the top level", "tune", TuneSpec, "tune.")
    walker.table("[tune.parameters] a parameter's range", "tune.parameters.FIELD",
                 ParameterRange, "tune.parameters.FIELD.")  # fmt: skip
    return walker


def reference_rows(root: Path = _REPO) -> list[Row]:
    """Every row of the reference, in page order."""
    return [row for section in sections(root) for row in section.rows]


def _cell(text: str, code: bool = False) -> str:
    text = text.replace("|", "\\|").replace("\n", " ")
    plain = ("", "required", "none") + tuple(w for w in ("its fields",) if text.startswith(w))
    return f"`{text}`" if code and text not in plain and not text.startswith("its") else text


_INTRO = (
    "Every field of a scenario file (`pneumatic-suspension simulate SCENARIO.toml`), of a "
    "sweep file (`sweep SWEEP.toml`) and of a tuning file (`tune TUNE.toml`), table by "
    "table: its meaning, its unit (SI), its default (what a file that leaves it out gets), "
    "the values it accepts and an example (a value one of the shipped `examples/` files "
    "gives it, else the default). A field is named by its dotted name, as a sweep's "
    "`[grid]`, `[random]` and `[fixed]`, a tuning's `[parameters]` and "
    '`Scenario.with_updates` write it (quoted in TOML: `"plant.sprung_mass"`); in a '
    "scenario file it is the key `sprung_mass` of the table `[plant]`. A table of several "
    "kinds (`[road]`, the disturbances, `[controller]`, `[vehicle]`, `[actuator]`, "
    "`[[faults]]`, `[[manoeuvres]]`) is chosen by its `type` (the controller's by its "
    "`name`, the vehicle's and the actuator's by their `model`), each kind with its own "
    "fields. "
    "`pneumatic-suspension show-scenario FILE` prints a file with every default filled "
    "in; `pneumatic-suspension validate FILE` checks it."
)


def field_reference(root: Path = _REPO) -> str:
    """The Markdown page ``docs/scenario-reference.md``."""
    lines = [
        "# Scenario, sweep and tuning file reference",
        "",
        "<!-- Generated from the schema by scripts/scenario_reference.py: do not edit "
        "(tests/test_reference.py fails when this file is not what the code generates). -->",
        "",
        _INTRO,
        "",
    ]
    for section in sections(root):
        lines += [f"## {section.title}", ""]
        for text in (section.doc, NOTES.get(section.key, "")):
            lines += [text, ""] if text else []
        lines += [
            "| field | meaning | unit | default | valid | example |",
            "|---|---|---|---|---|---|",
        ]
        for r in section.rows:
            cells = [f"`{r.dotted}`", _cell(r.meaning), _cell(r.unit), _cell(r.default, True),
                     _cell(r.valid), _cell(r.example, True)]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
