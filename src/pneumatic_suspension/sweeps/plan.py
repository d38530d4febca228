"""The expansion of a sweep into validated scenarios with stable ids and road seeds
(see ``docs/sweeps.md``, "Expansion"); nothing runs here."""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import ValidationError

from .. import __version__
from ..scenario import Scenario, ScenarioError, apply_dotted, format_validation_error
from ..vehicles import vehicle_from_dict
from .columns import DESCRIPTOR_FIELDS, METRIC_NAMES, STATUS_COLUMNS, metric_columns
from .spec import SweepError, SweepSpec

__all__ = ["PlannedScenario", "SweepPlan", "apply_updates", "canonical_json",
           "derive_road_seed", "expand_sweep"]  # fmt: skip

#: Version of the sweep.json / chunk layout (part of the spec hash).

FORMAT_VERSION = 1

_MAX_SCENARIOS = 10_000_000
_MAX_REPORTED = 20


def canonical_json(obj: Any) -> str:
    """``obj`` as compact JSON with sorted keys (the text that ids and hashes digest)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _sha(obj: Any) -> str:
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


def _controller_preset(name: str, nominal: Any) -> dict[str, Any]:
    preset: dict[str, Any] = {"name": name}
    if nominal is not None:
        preset["nominal_sprung_mass"] = nominal
    return preset


def apply_updates(base: Mapping[str, Any], updates: Sequence[tuple[str, Any]]) -> dict[str, Any]:
    """``base`` (deep-copied) with the dotted ``updates`` applied in the given order; a
    string value of ``"controller"`` swaps in that controller at its defaults (Table 2
    for the paper's four), keeping the ``nominal_sprung_mass`` of the controller it
    replaces."""
    resolved: list[tuple[str, Any]] = []
    current = base.get("controller")
    for key, value in updates:
        if key == "controller":
            if isinstance(value, str):
                nominal = current.get("nominal_sprung_mass") if isinstance(current, dict) else None
                value = _controller_preset(value, nominal)
            current = value
        resolved.append((key, value))
    return apply_dotted(base, resolved)


def derive_road_seed(
    seed: int, scenario: Mapping[str, Any], per: Literal["road", "scenario"] = "road"
) -> int:
    """The road seed of a scenario (full dict) for the master ``seed`` (63 bits).

    ``per="road"`` (``road_seed = "derive"``): a hash of the road's own fields but its
    seed and its ``speed`` (for ISO 8608: the class, band, PSD law, length and lead-in),
    so every scenario on the same road definition drives the same road, whatever its
    controller, load, plant, speed or run length. ``per="scenario"``
    (``road_seed = "per_scenario"``): a hash of everything but the controller, the name,
    the description and the road seed (any other difference, the speed or the load
    included, gives an independent road)."""
    road = dict(scenario.get("road", {}))
    road.pop("seed", None)
    if per == "road":
        road.pop("speed", None)
        payload: dict[str, Any] = {"seed": seed, "road": road}
    else:
        rest = {k: v for k, v in scenario.items() if k not in ("controller", "name", "description")}
        rest["road"] = road
        payload = {"seed": seed, "scenario": rest}
    digest = hashlib.sha256(canonical_json(payload).encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def dotted_get(data: Mapping[str, Any], dotted: str) -> Any:
    """The value at a dotted path of nested mappings (None where a key is missing)."""
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def _attribute(model: Any, dotted: str) -> Any:
    """The value at a dotted path of a validated model's attributes (None where a
    field is missing, e.g. ``road.road_class`` of a sine road): what :func:`dotted_get`
    reads from its dict, without dumping it."""
    node = model
    for part in dotted.split("."):
        node = getattr(node, part, None)
        if node is None:
            return None
    return node


def _kind(values: Sequence[Any]) -> str:
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int"
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return "float"
    if all(isinstance(v, str) for v in values):
        return "str"
    return "json"


def _cell(value: Any, kind: str) -> Any:
    if kind == "float":
        return float(value)
    if kind == "json":
        return canonical_json(value)
    return value


@dataclass(frozen=True, slots=True)
class PlannedScenario:
    """One scenario of an expansion: its position, id, varied values and road seed."""

    index: int
    scenario_id: str
    values: dict[str, Any]
    road_seed: int | None
    descriptors: dict[str, Any]


@dataclass(frozen=True)
class SweepPlan:
    """A validated expansion. Scenario dicts are built on demand (:meth:`scenario_dict`)."""

    name: str
    seed: int
    chunk_size: int
    base: dict[str, Any]
    fixed: tuple[tuple[str, Any], ...]
    grid_fields: tuple[str, ...]
    random_fields: tuple[str, ...]
    scenarios: tuple[PlannedScenario, ...]
    spec_hash: str
    column_kinds: dict[str, str] = field(default_factory=dict)
    metric_names: tuple[str, ...] = METRIC_NAMES

    @property
    def varied_fields(self) -> tuple[str, ...]:
        return self.grid_fields + self.random_fields

    @property
    def n_scenarios(self) -> int:
        return len(self.scenarios)

    @property
    def n_chunks(self) -> int:
        return -(-len(self.scenarios) // self.chunk_size)

    def chunk(self, k: int) -> range:
        """The scenario indices of chunk ``k``."""
        return range(k * self.chunk_size, min((k + 1) * self.chunk_size, len(self.scenarios)))

    def updates(self, values: Mapping[str, Any]) -> list[tuple[str, Any]]:
        """Fixed and varied updates of one scenario in application order."""
        items: list[tuple[int, int, int, str, Any]] = []
        for pos, (key, value) in enumerate(self.fixed):
            items.append((key.count("."), 0, pos, key, value))
        ranks = {k: 1 for k in self.grid_fields} | {k: 2 for k in self.random_fields}
        for pos, (key, value) in enumerate(values.items()):
            items.append((key.count("."), ranks.get(key, 3), pos, key, value))
        items.sort(key=lambda t: t[:3])
        return [(key, value) for *_, key, value in items]

    def scenario_dict(self, i: int) -> dict[str, Any]:
        """The scenario dict of scenario ``i`` (validated at expansion)."""
        planned = self.scenarios[i]
        data = apply_updates(self.base, self.updates(planned.values))
        if planned.road_seed is not None and isinstance(data.get("road"), dict):
            data["road"]["seed"] = planned.road_seed
        data["name"] = f"{self.name}-{planned.scenario_id}"
        return data

    def column_of(self, key: str) -> str:
        """The result column of the varied or fixed field ``key``: ``key`` itself, but
        ``controller.name`` for a controller given by name (its preset: the name is
        the fact, and a second column of it would repeat it)."""
        kind = self.column_kinds.get(key)
        if kind is None and key in dict(self.fixed):
            kind = _kind([dict(self.fixed)[key]])
        return "controller.name" if key == "controller" and kind == "str" else key

    @functools.cached_property
    def fixed_columns(self) -> dict[str, tuple[Any, str]]:
        """Column -> (value, kind) of each ``[fixed]`` field that no varied column or
        descriptor already holds (in file order): every row says what produced it.
        Computed once (every row repeats it)."""
        taken = {self.column_of(k) for k in self.varied_fields} | set(DESCRIPTOR_FIELDS)
        out: dict[str, tuple[Any, str]] = {}
        for key, value in self.fixed:
            column = self.column_of(key)
            if column not in taken and key not in self.varied_fields:
                kind = _kind([value])
                out[column] = (_cell(value, kind), kind)
        return out

    def row_prefix(self, i: int) -> dict[str, Any]:
        """The identifying columns of scenario ``i``'s result row."""
        planned = self.scenarios[i]
        row: dict[str, Any] = {"scenario_index": planned.index, "scenario_id": planned.scenario_id}
        for key, column, kind in self._varied_columns:
            row[column] = _cell(planned.values[key], kind)
        for column, (value, _) in self.fixed_columns.items():
            row[column] = value
        for key in DESCRIPTOR_FIELDS:
            if key not in row:
                row[key] = planned.descriptors.get(key)
        row["road_seed"] = planned.road_seed
        return row

    @functools.cached_property
    def _varied_columns(self) -> tuple[tuple[str, str, str], ...]:
        """(field, column, kind) of each varied field, in order (computed once)."""
        return tuple((k, self.column_of(k), self.column_kinds[k]) for k in self.varied_fields)

    def field_kinds(self) -> dict[str, str]:
        """Column -> kind (``float``, ``int``, ``bool``, ``str``, ``json``) of the
        varied and fixed columns."""
        kinds = {self.column_of(k): self.column_kinds[k] for k in self.varied_fields}
        kinds.update({c: kind for c, (_, kind) in self.fixed_columns.items()})
        return kinds

    def columns(self) -> list[str]:
        """Every column of the results table, in order."""
        prefix = ["scenario_index", "scenario_id", *(self.column_of(k) for k in self.varied_fields)]
        prefix += [c for c in self.fixed_columns if c not in prefix]
        prefix += [k for k in DESCRIPTOR_FIELDS if k not in prefix]
        return [*prefix, "road_seed", *metric_columns(self.metric_names), *STATUS_COLUMNS]

    def manifest(self) -> dict[str, Any]:
        """The content of ``sweep.json``."""
        return {
            "format": FORMAT_VERSION,
            "package_version": __version__,
            "name": self.name,
            "spec_hash": self.spec_hash,
            "seed": self.seed,
            "chunk_size": self.chunk_size,
            "n_scenarios": self.n_scenarios,
            "n_chunks": self.n_chunks,
            "varied_fields": list(self.varied_fields),
            "scenario_ids": [s.scenario_id for s in self.scenarios],
        }


def _describe(values: Mapping[str, Any]) -> str:
    shown = ", ".join(f"{k}={v!r}" for k, v in values.items())
    return shown if len(shown) <= 160 else shown[:157] + "..."


def expand_sweep(
    spec: SweepSpec,
    *,
    extra_fixed: Mapping[str, Any] | None = None,
    label: str | None = None,
) -> SweepPlan:
    """Expand and validate every scenario of ``spec`` (nothing runs).

    ``extra_fixed`` adds updates applied like ``[fixed]`` (used by tuning). Raises
    :class:`SweepError` listing the invalid scenarios (id, values, field, value, range).
    """
    label = label or spec.name
    n_total = spec.n_scenarios()
    if n_total > _MAX_SCENARIOS:
        raise SweepError(f"{label}: {n_total} scenarios is more than the {_MAX_SCENARIOS} allowed")
    try:
        base = spec.base_dict()
    except ScenarioError as exc:
        raise SweepError(f"{label}: base scenario: {exc}") from None
    fixed = tuple(spec.fixed.items()) + tuple((extra_fixed or {}).items())
    grid_fields = tuple(spec.grid)
    random_fields = tuple(spec.random.fields) if spec.random is not None else ()
    draws = spec.random.draws(spec.seed) if spec.random is not None else [{}]
    fixed_keys = {k for k, _ in fixed}
    explicit_seed = "road.seed" in fixed_keys or "road.seed" in (*grid_fields, *random_fields)
    derive = spec.road_seed != "keep" and not explicit_seed
    per: Literal["road", "scenario"] = "scenario" if spec.road_seed == "per_scenario" else "road"

    proto = SweepPlan(spec.name, spec.seed, spec.chunk_size, base, fixed, grid_fields,
                      random_fields, (), "")  # fmt: skip
    scenarios: list[PlannedScenario] = []
    errors: list[str] = []
    n_invalid = 0
    seen: dict[str, int] = {}
    index = 0
    for combo in itertools.product(*(spec.grid[k] for k in grid_fields)):
        for draw in draws:
            values = dict(zip(grid_fields, combo, strict=True)) | draw
            key = canonical_json(values)
            dup = seen.get(key, 0)
            seen[key] = dup + 1
            sid = _sha({"seed": spec.seed, "values": values, "n": dup})[:12]
            data = apply_updates(base, proto.updates(values))
            try:
                sc = Scenario.model_validate(data)
            except ValidationError as exc:
                n_invalid += 1
                if len(errors) < _MAX_REPORTED:
                    where = (
                        f"scenario {sid} (#{index}: {_describe(values)})"
                        if values
                        else "the base scenario with [fixed]"
                    )
                    errors.append(format_validation_error(exc, where, data=data))
                index += 1
                continue
            # the part of the scenario's dict (every default filled in) the road seed
            # reads: the whole of it only for a seed per scenario
            full = sc.to_dict(None if per == "scenario" and derive else ("road",))
            road_seed: int | None = None
            road = full.get("road", {})
            if "seed" in road:
                road_seed = derive_road_seed(spec.seed, full, per) if derive else int(road["seed"])
            descriptors = {k: _attribute(sc, k) for k in DESCRIPTOR_FIELDS}
            scenarios.append(PlannedScenario(index, sid, values, road_seed, descriptors))
            index += 1
    if n_invalid:
        more = n_invalid - len(errors)
        tail = f"\n... and {more} more" if more > 0 else ""
        raise SweepError(
            f"{label}: {n_invalid} of {n_total} expanded scenarios are invalid:\n"
            + "\n".join(errors)
            + tail
        )
    kinds = {k: _kind([s.values[k] for s in scenarios]) for k in (*grid_fields, *random_fields)}
    spec_hash = _sha(
        {
            "format": FORMAT_VERSION,
            "package_version": __version__,
            "name": spec.name,
            "seed": spec.seed,
            "chunk_size": spec.chunk_size,
            "base": base,
            "fixed": [list(item) for item in fixed],
            "scenarios": [[s.scenario_id, s.values, s.road_seed] for s in scenarios],
        }
    )
    names = tuple(n for n, _, _ in vehicle_from_dict(base.get("vehicle", {})).metric_layout().names)
    return SweepPlan(spec.name, spec.seed, spec.chunk_size, base, fixed, grid_fields,
                     random_fields, tuple(scenarios), spec_hash, kinds, names)  # fmt: skip
