"""Sweeps at scale: a TOML sweep file, its deterministic expansion, a resumable batch
runner (threads locally, or an existing Dask cluster), the analysis of a finished sweep
and gain tuning on top of it.

Sweep file
==========

A sweep file is validated like a scenario (a bad field is reported by its name, its value
and what is allowed, :func:`~pneumatic_suspension.scenario.format_validation_error`)::

    name = "robustness"            # [A-Za-z0-9_.-], <= 100 characters
    description = "..."            # free text (not part of the spec hash)
    base = "paper:proposed"        # "paper:NAME" (the paper's section 4.1 set-up with
                                   # controller NAME), or a scenario TOML path relative to
                                   # the sweep file; or omit it and give [base_scenario]
                                   # inline; neither: "paper:proposed"
    seed = 1234                    # master seed: random sampling and derived road seeds
    chunk_size = 16                # scenarios per chunk file (unit of storage, resume)
    road_seed = "derive"           # or "keep" (see below)

    [grid]                         # cartesian product: dotted scenario field -> values
    "controller" = ["passive", "proposed"]
    "plant.sprung_mass" = [450.0, 550.0, 650.0]

    [random]                       # `samples` draws; each entry one distribution
    samples = 4
    method = "latin_hypercube"     # or "random"
    "road.speed" = {uniform = [10.0, 30.0]}     # also {choice = [...]},
                                                # {integers = [lo, hi]} (inclusive),
                                                # {normal = [mu, sd]}

    [fixed]                        # applied to every scenario
    "road" = {type = "iso8608", road_class = "A", speed = 20.0}
    "simulation.duration" = 10.0

Dotted names must be quoted (TOML would otherwise nest them). Any scenario field can be
set; a whole table (``"road"``) replaces that table. A *controller name* as the value of
``"controller"`` swaps in the paper preset of that controller
(:func:`~pneumatic_suspension.experiments.paper.controller_dict`; a registered controller
without a preset gets its defaults) and keeps the ``nominal_sprung_mass`` of the base
scenario's controller. Updates are applied from the shallowest dotted path to the
deepest (so ``"controller"`` before ``"controller.k1"``, ``"road"`` before
``"road.speed"``); at equal depth ``fixed`` before ``grid`` before ``random``. A field may
appear in one section only.

Expansion
=========

Scenarios = grid x random samples: for every grid point (``itertools.product`` in the
order of the ``[grid]`` keys, the last key varying fastest) the same ``samples`` random
draws, in draw order. The draws are a ``(samples, d)`` matrix ``U`` of uniforms in
[0, 1) from ``scipy.stats.qmc.LatinHypercube(d, rng=seed)`` (``method =
"latin_hypercube"``) or ``numpy.random.default_rng(seed).random`` (``"random"``), mapped
column by column: ``uniform``: ``lo + U (hi - lo)``; ``integers``: ``lo + floor(U (hi -
lo + 1))``; ``choice``: ``values[floor(U n)]``; ``normal``: ``mu + sd Phi^-1(U)``.

Road seeds: with ``road_seed = "derive"`` (the default), unless ``"road.seed"`` is a key
of ``[grid]``, ``[random]`` or ``[fixed]``, every scenario whose road has a ``seed``
(ISO 8608) gets ``seed = sha256(master seed, the validated scenario without its
controller, name, description and road seed)`` (63 bits). Scenarios that differ only in
their controller therefore drive over the *same* road, and any other difference (load,
class, speed, duration, ...) gives an independent road. A seed written inside a whole
``"road"`` table does not count as explicit. ``road_seed = "keep"`` uses the scenarios'
own seeds.

Scenario ids: ``scenario_id`` is the first 12 hex digits of ``sha256`` of the canonical
JSON of (master seed, the varied values, the number of earlier scenarios with the same
values). It depends only on what varies, not on the position in the expansion, the
chunking or the workers; ``scenario_index`` is the position in the expansion, the order
of ``results.parquet``.

Every expanded scenario is validated before anything runs; invalid ones are reported
(first 20) by id, varied values, field, value and range.

Results
=======

``run_sweep(spec, DIR)`` writes ``DIR/sweep.json`` (the manifest: spec hash and the ids
in order) first, then ``DIR/chunks/chunk-000123.parquet`` per finished chunk (atomic),
then ``DIR/results.parquet``: one row per scenario, in expansion order, columns

* ``scenario_index`` (int), ``scenario_id`` (str);
* every varied field, named by its dotted path (e.g. ``plant.sprung_mass``,
  ``controller``); values of mixed or non-scalar type are stored as canonical JSON text;
* the descriptors :data:`DESCRIPTOR_FIELDS` of the scenario as run (``controller.name``,
  ``plant.sprung_mass`` (kg), ``road.type``, ``road.road_class``, ``road.speed`` (m/s);
  null where the road has no such field) unless already a varied column;
* ``road_seed`` (nullable int: the seed of the road that ran; null for roads without one);
* the online metrics as ``WINDOW.METRIC`` for ``WINDOW`` in ``full``, ``steady`` and
  ``METRIC`` in :data:`METRIC_NAMES` (SI: m/s^2, m/s^1.75 for ``vdv``, V, s, m; ratios
  ``max_abs_rsd``, ``max_abs_rtf`` are dimensionless). A run that stopped early keeps the
  metrics of its computed part; a run rejected before it started has NaN;
* ``status`` (``"ok"``, the simulator's stop reason such as ``"ppf"``, ``"rejected"``
  (a ``ValueError`` before the loop, e.g. the initial error outside the PPF) or
  ``"error"`` (any other exception)), ``failed`` (bool, ``status != "ok"``), ``error``
  (message, ``""`` if ok), ``stop_time_s`` (s simulated), ``runtime_s`` (wall s).

Resume: the spec hash covers the base scenario, the fixed updates, every expanded
scenario (id, values, road seed), the chunk size, the seed and the package version. On
start, chunk files of the same hash holding the expected ids are kept and only the other
chunks run; a ``sweep.json`` with another hash is an error unless ``force`` (which
discards the old chunks). Editing the simulator's code does not change the hash: use a
new folder or ``force`` to rerun after a code change.

Execution
=========

Locally the scenarios run on a ``ThreadPoolExecutor`` (``workers`` threads, default all
cores; also for ``workers=1``, so that the main thread stays free to take Ctrl-C: it
then sets the pool's own abort flag, which stops the running scenarios within 1024 RK4 steps,
and discards them; finished chunks stay on disk): the compiled loop is compiled with
``nogil=True`` and the Python around it (validation, road tabulation, packing: about 10
% of a 10 s run at dt = 1e-4 s) is small, so threads scale (2 threads: about 1.8-1.9x
the throughput of 1 on a 2-core machine) without the start-up, import and pickling costs
of processes. With ``scheduler="tcp://host:port"`` the work is submitted with
``distributed.Client.map`` to an existing Dask cluster (the task is the top-level
:func:`run_chunk` with plain scenario dicts as arguments, so it pickles) and the client
process writes the chunk files. On threads and on Dask every scenario is its own task
and a chunk is written when its scenarios are all done: the workers stay balanced
whatever ``chunk_size`` is (the chunk is the unit of storage and resume, not of
scheduling). Results are identical (except ``runtime_s``) for any worker count and on
Dask: every scenario is run from its own dict, independently.
"""

from __future__ import annotations

import contextlib
import copy
import difflib
import hashlib
import itertools
import json
import logging
import math
import os
import shutil
import sys
import time
import tomllib
import types
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple, Union, get_args, get_origin

import numpy as np
import numpy.typing as npt
import pandas as pd
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from .. import __version__
from ..controllers._base import ControllerConfig
from ..result import WINDOW_NAMES, atomic_write, jsonable
from ..scenario import Scenario, ScenarioError, format_validation_error, load_scenario, set_dotted
from ..simulator import ONLINE_METRIC_KEYS, new_abort_flag, run_scenario
from .paper import PAPER_CONTROLLERS, controller_dict, paper_scenario_dict

__all__ = [
    "DESCRIPTOR_FIELDS",
    "METRIC_NAMES",
    "Distribution",
    "PlannedScenario",
    "RandomSpec",
    "SweepError",
    "SweepPlan",
    "SweepProgress",
    "SweepSpec",
    "TuneSpec",
    "check_scenario_field",
    "expand_sweep",
    "load_sweep",
    "load_tune",
    "metric_columns",
    "plot_sweep",
    "run_chunk",
    "run_sweep",
    "run_tune",
    "summarize_sweep",
]

#: Version of the sweep.json / chunk layout (part of the spec hash).
FORMAT_VERSION = 1

#: Online metrics of one window, in the order of the result columns (see
#: :func:`pneumatic_suspension.simulator.run_scenario`).
METRIC_NAMES: tuple[str, ...] = ONLINE_METRIC_KEYS

#: Fields of the scenario as run that every results table has (unless varied).
DESCRIPTOR_FIELDS: tuple[str, ...] = (
    "controller.name",
    "plant.sprung_mass",
    "road.type",
    "road.road_class",
    "road.speed",
)

STATUS_COLUMNS: tuple[str, ...] = ("status", "failed", "error", "stop_time_s", "runtime_s")

_MAX_SCENARIOS = 10_000_000
_MAX_REPORTED = 20


class SweepError(ScenarioError):
    """A sweep that cannot be read, expanded or run (the message is user-facing)."""


def metric_columns() -> list[str]:
    """The metric columns of a results table: ``WINDOW.METRIC``."""
    return [f"{w}.{m}" for w in WINDOW_NAMES for m in METRIC_NAMES]


def _check_metric_name(name: str) -> str:
    if name not in metric_columns():
        close = difflib.get_close_matches(name, metric_columns(), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(
            f"{name!r} is not a metric{hint}; metrics are WINDOW.METRIC with WINDOW in "
            f"{', '.join(WINDOW_NAMES)} and METRIC in {', '.join(METRIC_NAMES)}"
        )
    return name


# ---------------------------------------------------------------------------------------
# Dotted scenario field names
# ---------------------------------------------------------------------------------------


def _pydantic_fields(cls: Any) -> dict[str, Any] | None:
    fields = getattr(cls, "__pydantic_fields__", None)
    return fields if isinstance(fields, dict) else None


def _models_in(annotation: Any) -> tuple[list[type], bool]:
    """The pydantic classes an annotation can hold, and whether it is open (any keys)."""
    if annotation is Any:
        return [], True
    origin = get_origin(annotation)
    if origin in (dict, Mapping):
        return [], True
    if isinstance(annotation, type) and origin is None:
        if issubclass(annotation, ControllerConfig):
            return list(ControllerConfig.registry.values()) or [annotation], False
        if _pydantic_fields(annotation) is not None:
            return [annotation], False
        return [], False
    if origin is Union or origin is types.UnionType or origin is Annotated:
        out: list[type] = []
        open_ = False
        for arg in get_args(annotation):
            classes, is_open = _models_in(arg)
            out.extend(classes)
            open_ = open_ or is_open
        return out, open_
    return [], False


def check_scenario_field(dotted: str) -> str:
    """Check that ``dotted`` names a scenario field (in any road, disturbance or
    controller type); returns it or raises ValueError naming the part that is wrong."""
    if not isinstance(dotted, str) or not dotted:
        raise ValueError(f"{dotted!r} is not a dotted scenario field name")
    parts = dotted.split(".")
    if any(not p for p in parts):
        raise ValueError(f"{dotted!r} is not a dotted scenario field name (empty part)")
    classes: list[type] = [Scenario]
    for i, part in enumerate(parts):
        found = False
        names: set[str] = set()
        next_classes: list[type] = []
        open_ = False
        for cls in classes:
            fields = _pydantic_fields(cls) or {}
            names.update(fields)
            if part in fields:
                found = True
                sub, is_open = _models_in(fields[part].annotation)
                next_classes.extend(c for c in sub if c not in next_classes)
                open_ = open_ or is_open
        where = ".".join(parts[:i]) or "the scenario"
        if not found:
            close = difflib.get_close_matches(part, sorted(names), n=1)
            hint = f"; did you mean {'.'.join([*parts[:i], close[0]])!r}?" if close else ""
            raise ValueError(
                f"{dotted!r} is not a scenario field: {where} has no field {part!r}{hint}"
            )
        if open_:
            return dotted
        if i < len(parts) - 1 and not next_classes:
            raise ValueError(
                f"{dotted!r} is not a scenario field: {'.'.join(parts[: i + 1])} is a value, "
                f"not a table"
            )
        classes = next_classes
    return dotted


def _check_keys(section: str, keys: Sequence[str]) -> None:
    for key in keys:
        try:
            check_scenario_field(key)
        except ValueError as exc:
            raise ValueError(f"[{section}] {exc}") from None


def _no_nested_tables(section: str, value: Any, allowed: Callable[[Any], bool]) -> None:
    """A TOML dotted key that was not quoted became a nested table: say so."""
    if not isinstance(value, Mapping):
        return
    for key, item in value.items():
        if isinstance(item, Mapping) and not allowed(item):
            inner = next(iter(item), "field")
            raise ValueError(
                f"[{section}] {key!r} is a table; dotted field names must be quoted, "
                f'e.g. "{key}.{inner}" = ...'
            )


# ---------------------------------------------------------------------------------------
# The sweep file
# ---------------------------------------------------------------------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


_DISTRIBUTIONS = ("uniform", "integers", "normal", "choice")


class Distribution(_Strict):
    """One random field: exactly one of ``uniform = [lo, hi]`` (lo < hi),
    ``integers = [lo, hi]`` (inclusive, lo <= hi), ``normal = [mu, sd]`` (sd > 0) or
    ``choice = [v1, v2, ...]`` (equally likely), in the field's unit."""

    uniform: tuple[float, float] | None = None
    integers: tuple[int, int] | None = None
    normal: tuple[float, float] | None = None
    choice: list[Any] | None = Field(None, min_length=1)

    @model_validator(mode="after")
    def _check(self) -> Distribution:
        given = [name for name in _DISTRIBUTIONS if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(
                f"give exactly one of {', '.join(_DISTRIBUTIONS)} (got {given or 'none'})"
            )
        if self.uniform is not None and not self.uniform[0] < self.uniform[1]:
            raise ValueError(f"uniform = {list(self.uniform)}: needs lo < hi")
        if self.integers is not None and not self.integers[0] <= self.integers[1]:
            raise ValueError(f"integers = {list(self.integers)}: needs lo <= hi")
        if self.normal is not None and not self.normal[1] > 0.0:
            raise ValueError(f"normal = {list(self.normal)}: needs sd > 0")
        return self

    def values(self, u: npt.NDArray[np.float64]) -> list[Any]:
        """Map uniforms ``u`` in [0, 1) to values of this distribution."""
        if self.uniform is not None:
            lo, hi = self.uniform
            return [float(lo + x * (hi - lo)) for x in u]
        if self.integers is not None:
            ilo, ihi = self.integers
            return [int(min(ihi, ilo + math.floor(x * (ihi - ilo + 1)))) for x in u]
        if self.normal is not None:
            from scipy.stats import norm

            mu, sd = self.normal
            z = norm.ppf(np.clip(u, 1e-12, 1.0 - 1e-12))
            return [float(mu + sd * v) for v in z]
        assert self.choice is not None
        n = len(self.choice)
        return [copy.deepcopy(self.choice[min(n - 1, int(x * n))]) for x in u]


class RandomSpec(BaseModel):
    """``[random]``: ``samples`` draws of the dotted fields given as distributions."""

    model_config = ConfigDict(frozen=True, extra="allow", allow_inf_nan=False)

    samples: int = Field(1, ge=1, le=1_000_000, description="number of draws")
    method: Literal["latin_hypercube", "random"] = Field(
        "latin_hypercube", description="Latin hypercube (scipy.stats.qmc) or plain uniform"
    )
    __pydantic_extra__: dict[str, Distribution]

    @model_validator(mode="before")
    @classmethod
    def _quoted(cls, data: Any) -> Any:
        _no_nested_tables("random", data, lambda item: any(k in item for k in _DISTRIBUTIONS))
        if isinstance(data, Mapping):
            own = ("samples", "method")
            for key, item in data.items():
                if key not in own and "." not in key and not isinstance(item, Mapping):
                    near = difflib.get_close_matches(key, own, n=1)
                    hint = f"did you mean {near[0]!r}?" if near else f"valid: {', '.join(own)}"
                    raise ValueError(
                        f"{key} = {item!r}: unknown field ({hint}; a random scenario "
                        "field is a quoted dotted name with a distribution table)"
                    )
        return data

    @model_validator(mode="after")
    def _check(self) -> RandomSpec:
        _check_keys("random", list(self.fields))
        return self

    @property
    def fields(self) -> dict[str, Distribution]:
        """The random fields, in file order."""
        return dict(self.__pydantic_extra__ or {})

    def draws(self, seed: int) -> list[dict[str, Any]]:
        """The ``samples`` draws (one dict per draw) for the master ``seed``."""
        fields = self.fields
        if not fields:
            return [{}]
        d = len(fields)
        if self.method == "latin_hypercube":
            from scipy.stats import qmc

            u = qmc.LatinHypercube(d=d, rng=seed).random(self.samples)
        else:
            u = np.random.default_rng(seed).random((self.samples, d))
        columns = {k: dist.values(u[:, j]) for j, (k, dist) in enumerate(fields.items())}
        return [{k: columns[k][i] for k in fields} for i in range(self.samples)]


class SweepSpec(_Strict):
    """A sweep file (see the module docstring for every key)."""

    name: str = Field(
        "sweep", min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$",
        description="sweep name (also the prefix of the scenario names)",
    )  # fmt: skip
    description: str = ""
    base: str | None = Field(
        None, min_length=1, description="'paper:NAME' or a scenario file relative to this file"
    )
    base_scenario: dict[str, Any] | None = Field(None, description="inline base scenario")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="master seed")
    chunk_size: int = Field(16, ge=1, le=100_000, description="scenarios per chunk")
    road_seed: Literal["derive", "keep"] = Field(
        "derive", description="derive road seeds from (seed, scenario) or keep them"
    )
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(default_factory=dict)
    random: RandomSpec | None = None
    fixed: dict[str, Any] = Field(default_factory=dict)

    _root: Path | None = PrivateAttr(None)

    @field_validator("grid", mode="before")
    @classmethod
    def _grid_quoted(cls, value: Any) -> Any:
        _no_nested_tables("grid", value, lambda item: False)
        return value

    @field_validator("grid")
    @classmethod
    def _grid_keys(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        _check_keys("grid", list(value))
        return value

    @field_validator("fixed")
    @classmethod
    def _fixed_keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        for key, item in value.items():
            try:
                check_scenario_field(key)
            except ValueError as exc:
                if isinstance(item, Mapping) and "." not in key:
                    raise ValueError(
                        f"[fixed] {exc}; if {key!r} was meant as a dotted name, quote it"
                    ) from None
                raise ValueError(f"[fixed] {exc}") from None
        return value

    @model_validator(mode="after")
    def _check(self) -> SweepSpec:
        if self.base is not None and self.base_scenario is not None:
            raise ValueError("give either base or [base_scenario], not both")
        if self.base is not None and self.base.startswith("paper:"):
            ctrl = self.base.split(":", 1)[1]
            if ctrl not in PAPER_CONTROLLERS:
                raise ValueError(
                    f"base = {self.base!r}: no paper preset {ctrl!r}; valid: "
                    + ", ".join(f"paper:{c}" for c in PAPER_CONTROLLERS)
                )
        seen: dict[str, str] = {}
        sections = [("fixed", list(self.fixed)), ("grid", list(self.grid))]
        if self.random is not None:
            sections.append(("random", list(self.random.fields)))
        for section, keys in sections:
            for key in keys:
                if key in seen:
                    raise ValueError(f"{key!r} is in both [{seen[key]}] and [{section}]")
                seen[key] = section
        return self

    # -- helpers ---------------------------------------------------------------------
    @property
    def root(self) -> Path:
        """The folder a relative ``base`` is resolved against."""
        return self._root if self._root is not None else Path.cwd()

    def with_root(self, root: Path | None) -> SweepSpec:
        """This spec with relative paths resolved against ``root``."""
        out = self.model_copy()
        out._root = root
        return out

    def with_fixed(self, updates: Mapping[str, Any]) -> SweepSpec:
        """A copy with ``updates`` added to ``[fixed]`` (removed from grid/random)."""
        data = self.model_dump(exclude_none=True)
        data["fixed"] = {**data.get("fixed", {}), **updates}
        for key in updates:
            data.get("grid", {}).pop(key, None)
            if "random" in data:
                data["random"].pop(key, None)
        return sweep_from_dict(data, root=self._root)

    def varied_fields(self) -> list[str]:
        """Grid fields then random fields, in file order."""
        rnd = list(self.random.fields) if self.random is not None else []
        return [*self.grid, *rnd]

    def n_scenarios(self) -> int:
        n = math.prod(len(v) for v in self.grid.values())
        if self.random is not None and self.random.fields:
            n *= self.random.samples
        return n

    def base_dict(self) -> dict[str, Any]:
        """The validated base scenario as a full dict (every default filled in)."""
        if self.base_scenario is not None:
            sc = load_scenario(self.base_scenario)
        elif self.base is None or self.base.startswith("paper:"):
            ctrl = "proposed" if self.base is None else self.base.split(":", 1)[1]
            sc = load_scenario(paper_scenario_dict(ctrl))
        else:
            path = Path(self.base)
            if not path.is_absolute():
                path = self.root / path
            sc = load_scenario(path)
        return sc.to_dict()


def sweep_from_dict(data: Mapping[str, Any], *, root: Path | None = None,
                    label: str = "sweep") -> SweepSpec:  # fmt: skip
    """Validate a sweep from a dict; raises :class:`SweepError`."""
    try:
        spec = SweepSpec.model_validate(dict(data))
    except ValidationError as exc:
        raise SweepError(format_validation_error(exc, label, model=SweepSpec, data=data)) from None
    return spec.with_root(root)


def _read_toml(path: Path, what: str) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"{path}: no such {what} file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML: {exc}") from None


def load_sweep(source: str | Path | Mapping[str, Any], *, root: Path | None = None) -> SweepSpec:
    """A sweep from a TOML file (relative paths resolved against its folder) or a dict
    (against ``root``, default the working directory); raises :class:`SweepError`."""
    if isinstance(source, Mapping):
        return sweep_from_dict(source, root=root)
    path = Path(source)
    return sweep_from_dict(_read_toml(path, "sweep"), root=path.parent, label=str(path))


# ---------------------------------------------------------------------------------------
# Expansion
# ---------------------------------------------------------------------------------------


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _sha(obj: Any) -> str:
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()


def _controller_preset(name: str, nominal: Any) -> dict[str, Any]:
    try:
        preset = controller_dict(name)
    except ValueError:
        preset = {"name": name}
    if nominal is not None:
        preset["nominal_sprung_mass"] = nominal
    return preset


def apply_updates(base: Mapping[str, Any], updates: Sequence[tuple[str, Any]]) -> dict[str, Any]:
    """``base`` (deep-copied) with the dotted ``updates`` applied in the given order; a
    string value of ``"controller"`` swaps in that controller's paper preset."""
    data = copy.deepcopy(dict(base))
    for key, value in updates:
        new = copy.deepcopy(value)
        if key == "controller" and isinstance(value, str):
            current = data.get("controller")
            nominal = current.get("nominal_sprung_mass") if isinstance(current, dict) else None
            new = _controller_preset(value, nominal)
        set_dotted(data, key, new)
    return data


def derive_road_seed(seed: int, scenario: Mapping[str, Any]) -> int:
    """The road seed of a scenario (full dict) for the master ``seed`` (63 bits): a hash
    of everything but the controller, the name, the description and the road seed."""
    rest = {k: v for k, v in scenario.items() if k not in ("controller", "name", "description")}
    road = dict(rest.get("road", {}))
    road.pop("seed", None)
    rest["road"] = road
    digest = hashlib.sha256(_canonical({"seed": seed, "scenario": rest}).encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def _dotted_get(data: Mapping[str, Any], dotted: str) -> Any:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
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
        return _canonical(value)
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

    def row_prefix(self, i: int) -> dict[str, Any]:
        """The identifying columns of scenario ``i``'s result row."""
        planned = self.scenarios[i]
        row: dict[str, Any] = {"scenario_index": planned.index, "scenario_id": planned.scenario_id}
        for key in self.varied_fields:
            row[key] = _cell(planned.values[key], self.column_kinds[key])
        for key in DESCRIPTOR_FIELDS:
            if key not in row:
                row[key] = planned.descriptors.get(key)
        row["road_seed"] = planned.road_seed
        return row

    def columns(self) -> list[str]:
        """Every column of the results table, in order."""
        prefix = ["scenario_index", "scenario_id", *self.varied_fields]
        prefix += [k for k in DESCRIPTOR_FIELDS if k not in prefix]
        return [*prefix, "road_seed", *metric_columns(), *STATUS_COLUMNS]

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
    derive = spec.road_seed == "derive" and not explicit_seed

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
            key = _canonical(values)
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
            full = sc.to_dict()
            road_seed: int | None = None
            road = full.get("road", {})
            if "seed" in road:
                road_seed = derive_road_seed(spec.seed, full) if derive else int(road["seed"])
            descriptors = {k: _dotted_get(full, k) for k in DESCRIPTOR_FIELDS}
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
    return SweepPlan(spec.name, spec.seed, spec.chunk_size, base, fixed, grid_fields,
                     random_fields, tuple(scenarios), spec_hash, kinds)  # fmt: skip


# ---------------------------------------------------------------------------------------
# Running scenarios
# ---------------------------------------------------------------------------------------


def _nan_metrics() -> dict[str, float]:
    return dict.fromkeys(metric_columns(), math.nan)


def _run_one(
    scenario_id: str, data: Mapping[str, Any], abort: npt.NDArray[np.float64] | None = None
) -> dict[str, Any]:
    """Run one scenario dict; every outcome is a row (metrics, status, error, times)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"scenario_id": scenario_id, **_nan_metrics()}
    try:
        sc = Scenario.model_validate(dict(data))
        result = run_scenario(sc, record=False, on_error="return", abort=abort)
    except Exception as exc:  # a failing scenario is a row, never a crash
        rejected = isinstance(exc, ValueError)
        row.update(
            status="rejected" if rejected else "error",
            failed=True,
            error=str(exc) if rejected else f"{type(exc).__name__}: {exc}",
            stop_time_s=0.0,
        )
    else:
        for window, metrics in result.online_metrics.items():
            for name, value in metrics.items():
                row[f"{window}.{name}"] = float(value)
        row.update(
            status=result.status,
            failed=result.status != "ok",
            error=result.message if result.status != "ok" else "",
            stop_time_s=float(result.stop_time),
        )
    row["runtime_s"] = time.perf_counter() - t0
    return row


def run_chunk(
    tasks: Sequence[tuple[str, Mapping[str, Any]]],
    abort: npt.NDArray[np.float64] | None = None,
) -> list[dict[str, Any]]:
    """Run the ``(scenario_id, scenario dict)`` pairs of one chunk, in order.

    Top-level and with plain arguments so that it pickles (Dask workers). Returns one
    dict per scenario: ``scenario_id``, the metric columns, ``status``, ``failed``,
    ``error``, ``stop_time_s`` (s) and ``runtime_s`` (wall s). ``abort``: a
    :func:`~pneumatic_suspension.simulator.new_abort_flag` that stops the chunk from
    another thread (``KeyboardInterrupt``; no row is returned then).
    """
    return [_run_one(sid, data, abort) for sid, data in tasks]


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


Payload = list[tuple[str, dict[str, Any]]]


class _Pool:
    """Where chunks run: a thread pool (``workers`` threads) or a Dask cluster."""

    def __init__(self, workers: int | None, scheduler: Any | None) -> None:
        if workers is not None and workers < 1:
            raise SweepError(f"workers = {workers}: must be >= 1")
        self.workers = workers if workers is not None else _default_workers()
        self.scheduler = scheduler
        self._threads: ThreadPoolExecutor | None = None
        self._client: Any = None
        self._pending: list[Any] = []
        self._started: list[Future[Any]] = []
        self._abort = new_abort_flag()  # this pool's own: set on Ctrl-C

    def __enter__(self) -> _Pool:
        if self.scheduler is not None:
            try:
                from distributed import Client
            except ImportError:
                raise SweepError(
                    "--scheduler needs dask.distributed: pip install 'pneumatic-suspension[dask]'"
                ) from None
            address = getattr(self.scheduler, "scheduler_address", self.scheduler)
            try:
                self._client = Client(address, timeout="20s", set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise SweepError(
                    f"cannot connect to the Dask scheduler {address!r}: {exc}"
                ) from None
        else:
            self._threads = ThreadPoolExecutor(self.workers, thread_name_prefix="sweep")
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.cancel()
        if self._threads is not None:
            interrupted = exc_type is not None and issubclass(exc_type, KeyboardInterrupt)
            if interrupted:  # stop the running scenarios now (their rows are discarded)
                self._abort[0] = 1.0
            threads, self._threads = self._threads, None
            threads.shutdown(wait=not interrupted, cancel_futures=True)
            # (only the running ones: a future cancelled in the queue counts as done but
            # would block concurrent.futures.wait for ever)
            running = [f for f in self._started if not f.done()] if interrupted else []
            while running:
                with contextlib.suppress(KeyboardInterrupt):  # a further Ctrl-C: still wait
                    wait(running)
                running = [f for f in running if not f.done()]
        if self._client is not None:
            if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
                # the client's event loop, cut off mid-call, logs tracebacks of its own
                # while closing; the user pressed Ctrl-C and needs none of them
                for name in ("tornado.application", "distributed", "asyncio"):
                    logging.getLogger(name).setLevel(logging.CRITICAL)
            with contextlib.suppress(Exception):
                self._client.close()
            self._client = None

    def cancel(self) -> None:
        """Cancel the chunks not started yet."""
        if self._client is not None and self._pending:
            with contextlib.suppress(Exception):
                self._client.cancel(self._pending)
        for fut in self._pending:
            if isinstance(fut, Future):
                fut.cancel()
        self._pending = []

    def run(self, payloads: Mapping[int, Payload]) -> Iterator[tuple[int, list[dict[str, Any]]]]:
        """Run the chunks; yields ``(chunk key, rows)`` as chunks finish (any order).

        With threads or Dask every scenario is its own task (``run_chunk`` of one
        scenario), so the workers stay busy whatever the chunk size and however long
        each run is; a chunk is yielded when all of its scenarios are done.
        """
        keys = [(k, j) for k, p in payloads.items() for j in range(len(p))]
        tasks = [[payloads[k][j]] for k, j in keys]
        rows: dict[int, list[dict[str, Any] | None]] = {
            k: [None] * len(p) for k, p in payloads.items()
        }
        left = {k: len(p) for k, p in payloads.items()}
        for index, result in self._completed(tasks):
            k, j = keys[index]
            rows[k][j] = result[0]
            left[k] -= 1
            if left[k] == 0:
                yield k, [r for r in rows.pop(k) if r is not None]
        self._pending = []

    def _completed(self, tasks: list[Payload]) -> Iterator[tuple[int, list[dict[str, Any]]]]:
        """Submit ``run_chunk(task)`` for every task; yield (task index, rows) as done."""
        if self._client is not None:
            from distributed import as_completed

            futures = self._client.map(run_chunk, tasks, pure=False)
            index = {fut.key: i for i, fut in enumerate(futures)}
            self._pending = list(futures)
            for fut in as_completed(futures, loop=self._client.loop):
                yield index[fut.key], fut.result()
                fut.release()
            return
        assert self._threads is not None
        owner = {
            self._threads.submit(run_chunk, task, self._abort): i for i, task in enumerate(tasks)
        }
        self._pending = list(owner)
        self._started = list(owner)
        remaining = set(owner)
        while remaining:
            done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=owner.__getitem__):
                yield owner[fut], fut.result()


def _frame(
    plan: SweepPlan, indices: Sequence[int], rows: Sequence[Mapping[str, Any]]
) -> pd.DataFrame:
    """The results rows of ``indices`` (``rows`` from :func:`run_chunk`, same order)."""
    records = []
    for i, row in zip(indices, rows, strict=True):
        rec = plan.row_prefix(i)
        if row["scenario_id"] != rec["scenario_id"]:  # pragma: no cover - internal error
            raise RuntimeError("chunk rows out of order")
        rec.update({k: v for k, v in row.items() if k != "scenario_id"})
        records.append(rec)
    columns = plan.columns()
    extra = sorted({k for r in records for k in r} - set(columns))
    df = pd.DataFrame.from_records(records, columns=[*columns, *extra])
    df["scenario_index"] = df["scenario_index"].astype("int64")
    df["road_seed"] = df["road_seed"].astype("Int64")
    df["failed"] = df["failed"].astype(bool)
    for key, kind in plan.column_kinds.items():
        if kind == "float":
            df[key] = df[key].astype("float64")
        elif kind == "int":
            df[key] = df[key].astype("int64")
    for key in ("plant.sprung_mass", "road.speed"):
        if key not in plan.column_kinds:
            df[key] = pd.to_numeric(df[key], errors="coerce").astype("float64")
    for key in metric_columns():
        df[key] = df[key].astype("float64")
    return df


# ---------------------------------------------------------------------------------------
# The batch runner
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepProgress:
    """Passed to a ``progress`` callable after each chunk is written."""

    chunk: int
    chunks_done: int
    n_chunks: int
    scenarios_done: int
    n_scenarios: int
    elapsed_s: float


def _chunk_path(out_dir: Path, k: int) -> Path:
    return out_dir / "chunks" / f"chunk-{k:06d}.parquet"


def _write_parquet(df: pd.DataFrame, path: Path) -> None:
    atomic_write(path, lambda f: df.to_parquet(f, index=False), mode="wb")


def _write_json(path: Path, data: Any) -> None:
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text))


def _chunk_done(path: Path, ids: Sequence[str]) -> bool:
    if not path.exists():
        return False
    try:
        got = pd.read_parquet(path, columns=["scenario_id"])["scenario_id"].tolist()
    except Exception:  # an unreadable file is recomputed
        return False
    return got == list(ids)


def _holds_this_sweep(out_dir: Path, plan: SweepPlan) -> bool:
    """Whether ``out_dir/sweep.json`` is this plan's manifest (read-only check)."""
    try:
        old = json.loads((out_dir / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(old, dict) and old.get("spec_hash") == plan.spec_hash


def _prepare_dir(out_dir: Path, plan: SweepPlan, force: bool) -> None:
    manifest_path = out_dir / "sweep.json"
    chunks = out_dir / "chunks"
    if manifest_path.exists():
        try:
            old = json.loads(manifest_path.read_text(encoding="utf-8"))
            old_hash = old.get("spec_hash")
        except (OSError, ValueError):
            old_hash = None
        if old_hash != plan.spec_hash:
            if not force:
                raise SweepError(
                    f"{out_dir} holds a different sweep (spec hash {str(old_hash)[:12]}, this "
                    f"one {plan.spec_hash[:12]}); use another --out folder or --force to "
                    "discard its results"
                )
            _clear(out_dir)
    elif chunks.exists() and any(chunks.glob("chunk-*.parquet")):
        if not force:
            raise SweepError(
                f"{out_dir}/chunks holds chunk files but {out_dir} has no sweep.json; "
                "use another --out folder or --force to discard them"
            )
        _clear(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    chunks.mkdir(exist_ok=True)
    for stale in chunks.glob(".*.tmp"):  # a write cut short by a killed process
        with contextlib.suppress(OSError):
            stale.unlink()
    _write_json(manifest_path, plan.manifest())


def _clear(out_dir: Path) -> None:
    shutil.rmtree(out_dir / "chunks", ignore_errors=True)
    for name in ("results.parquet", "sweep.json"):
        with contextlib.suppress(FileNotFoundError):
            (out_dir / name).unlink()


def _progress_bar(progress: Any, total: int, initial: int, desc: str) -> Any:
    if progress is False or callable(progress):
        return None
    if progress is None and not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="scenario", file=sys.stderr,
                dynamic_ncols=True)  # fmt: skip


def run_sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: Any | None = None,
    progress: bool | Callable[[SweepProgress], None] | None = None,
    force: bool = False,
) -> pd.DataFrame:
    """Run a sweep into ``out_dir``; returns the results table (one row per scenario).

    Args:
        spec: a :class:`SweepSpec`, a sweep TOML path or a dict.
        out_dir: folder of ``sweep.json``, ``chunks/`` and ``results.parquet``. Chunks of a
            previous run of the same spec are kept (resume); a different spec is an error
            unless ``force``.
        workers: local threads (default: all cores); ignored with ``scheduler``.
        scheduler: a Dask scheduler address ``"tcp://host:port"`` (or an object with
            ``scheduler_address``, e.g. a ``LocalCluster``): run the chunks there.
        progress: ``None``: a tqdm bar if stderr is a terminal; ``True``/``False``: always
            /never; a callable: called with a :class:`SweepProgress` after each chunk is
            written (raising from it stops the sweep; finished chunks are kept).
        force: discard the results of a different sweep in ``out_dir``.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    out = Path(out_dir)
    plan = expand_sweep(spec)
    ids = [s.scenario_id for s in plan.scenarios]

    def unfinished() -> list[int]:
        return [
            k
            for k in range(plan.n_chunks)
            if not _chunk_done(_chunk_path(out, k), [ids[i] for i in plan.chunk(k)])
        ]

    # a folder of this sweep keeps its chunks through _prepare_dir: check them once, here
    resumed = unfinished() if _holds_this_sweep(out, plan) else None
    if resumed == []:  # finished: no pool, no cluster
        return _combine(out, plan)
    # connect (to a scheduler) before anything is written: an unreachable one leaves no files
    with _Pool(workers, scheduler) as pool:
        _prepare_dir(out, plan, force)
        todo = unfinished() if resumed is None else resumed
        done_chunks = plan.n_chunks - len(todo)
        done = plan.n_scenarios - sum(len(plan.chunk(k)) for k in todo)
        bar = _progress_bar(progress, plan.n_scenarios, done, spec.name)
        t0 = time.perf_counter()
        try:
            if todo:
                payloads = {
                    k: [(ids[i], plan.scenario_dict(i)) for i in plan.chunk(k)] for k in todo
                }
                for k, rows in pool.run(payloads):
                    chunk = plan.chunk(k)
                    _write_parquet(_frame(plan, list(chunk), rows), _chunk_path(out, k))
                    done_chunks += 1
                    done += len(chunk)
                    if bar is not None:
                        bar.update(len(chunk))
                    if callable(progress):
                        progress(
                            SweepProgress(k, done_chunks, plan.n_chunks, done,
                                          plan.n_scenarios, time.perf_counter() - t0)
                        )  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
    return _combine(out, plan)


def _combine(out: Path, plan: SweepPlan) -> pd.DataFrame:
    frames = [pd.read_parquet(_chunk_path(out, k)) for k in range(plan.n_chunks)]
    df = pd.concat(frames, ignore_index=True) if frames else _frame(plan, [], [])
    df = df.sort_values("scenario_index", kind="stable").reset_index(drop=True)
    expected = [s.scenario_id for s in plan.scenarios]
    if df["scenario_id"].tolist() != expected:  # pragma: no cover - internal error
        raise SweepError(f"{out}: the chunks do not hold every scenario exactly once")
    _write_parquet(df, out / "results.parquet")
    return df


# ---------------------------------------------------------------------------------------
# Analysis
# ---------------------------------------------------------------------------------------

_SUMMARY_METRICS = (
    ("rms_acc_weighted", "weighted RMS acceleration", "m/s^2"),
    ("max_abs_rsd", "max|RSD|", "ratio to the limit (-)"),
    ("max_abs_rtf", "max|RTF|", "ratio to the limit (-)"),
)


def _controller_order(names: Sequence[str]) -> list[str]:
    known = [c for c in PAPER_CONTROLLERS if c in names]
    return known + sorted(set(names) - set(known))


def _controllers(df: pd.DataFrame) -> pd.Series:
    col = "controller.name" if "controller.name" in df else "controller"
    return df[col].astype(str)


def summarize_sweep(df: pd.DataFrame, window: str = "steady") -> pd.DataFrame:
    """Per controller: runs, failure and PPF-violation rates and the distribution of the
    weighted RMS acceleration (m/s^2), max|RSD| and max|RTF| over the runs that finished
    (metrics of ``window``)."""
    if window not in WINDOW_NAMES:
        raise ValueError(f"window = {window!r}: valid: {', '.join(WINDOW_NAMES)}")
    ctrl = _controllers(df)
    rows = []
    for name in _controller_order(ctrl.unique().tolist()):
        sub = df[ctrl == name]
        ok = sub[~sub["failed"]]
        n = len(sub)
        margin = sub["full.ppf_min_margin"]
        has_ppf = bool(np.isfinite(margin).any() or (sub["status"] == "ppf").any())
        row: dict[str, Any] = {
            "controller": name,
            "runs": n,
            "failed": int(sub["failed"].sum()),
            "failure_rate": float(sub["failed"].mean()) if n else math.nan,
            # stopped at a crossing, or crossed in the opt-in 'continue' mode (margin <= 0)
            "ppf_violation_rate": float(((sub["status"] == "ppf") | (margin <= 0.0)).mean())
            if has_ppf
            else math.nan,
            "rejected_rate": float((sub["status"] == "rejected").mean()) if n else math.nan,
        }
        for metric, _, _ in _SUMMARY_METRICS:
            values = ok[f"{window}.{metric}"].to_numpy(dtype=float)
            finite = values[np.isfinite(values)]
            row[f"{metric}_mean"] = float(finite.mean()) if finite.size else math.nan
            row[f"{metric}_median"] = float(np.median(finite)) if finite.size else math.nan
            row[f"{metric}_p95"] = float(np.percentile(finite, 95)) if finite.size else math.nan
            row[f"{metric}_max"] = float(finite.max()) if finite.size else math.nan
        for metric in ("max_abs_rsd", "max_abs_rtf"):
            values = ok[f"{window}.{metric}"].to_numpy(dtype=float)
            row[f"{metric}_below_1"] = float((values < 1.0).mean()) if values.size else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


class _HeatCells(NamedTuple):
    """Per controller, over road class (rows) x sprung mass (columns): the mean weighted
    RMS acceleration of the finished runs (m/s^2), and the run and failure counts."""

    mean: pd.DataFrame
    runs: pd.DataFrame
    failed: pd.DataFrame

    def label(self, i: int, j: int) -> str:
        """A cell's text: the mean, and 'k/n failed' when some run of it failed."""
        n = int(self.runs.to_numpy(float)[i, j])
        k = int(self.failed.to_numpy(float)[i, j])
        v = float(self.mean.to_numpy(float)[i, j])
        if n == 0:
            return "-"
        head = "all failed" if k == n else (f"{v:.3g}" if math.isfinite(v) else "n/a")
        return head if k == 0 or k == n else f"{head} ({k}/{n} failed)"


def _heat_table(df: pd.DataFrame, window: str) -> dict[str, _HeatCells]:
    """:class:`_HeatCells` by controller, road class x sprung mass."""
    ctrl = _controllers(df)
    mass: pd.Series[Any] = df["plant.sprung_mass"].astype(float)
    if mass.nunique() > 12:
        mass = pd.cut(mass, 8).astype(str)
    cls = df["road.road_class"].fillna("-").astype(str) if "road.road_class" in df else None
    value = df[f"{window}.rms_acc_weighted"].where(~df["failed"])
    frame = pd.DataFrame(
        {"controller": ctrl, "mass": mass, "road_class": cls if cls is not None else "-",
         "value": value, "failed": df["failed"].astype(float), "one": 1.0}
    )  # fmt: skip
    out = {}
    for name in _controller_order(ctrl.unique().tolist()):
        sub = frame[frame["controller"] == name]

        def pivot(
            column: str, how: Literal["mean", "sum"], sub: pd.DataFrame = sub
        ) -> pd.DataFrame:
            return sub.pivot_table(index="road_class", columns="mass", values=column,
                                   aggfunc=how, dropna=False)  # fmt: skip

        mean = pivot("value", "mean")
        runs = pivot("one", "sum").reindex_like(mean).fillna(0.0)
        failed = pivot("failed", "sum").reindex_like(mean).fillna(0.0)
        out[name] = _HeatCells(mean, runs, failed)
    return out


def _fmt(value: Any, spec: str = ".4g") -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def _pct(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100.0 * value:.1f} %"


def _summary_markdown(
    name: str, df: pd.DataFrame, summary: pd.DataFrame, heat: Mapping[str, _HeatCells],
    window: str, images: Sequence[str],
) -> str:  # fmt: skip
    lines = [
        f"# Sweep `{name}`",
        "",
        f"{len(df)} scenarios, {int(df['failed'].sum())} failed. Metrics of the `{window}` "
        "window; distributions over the runs that finished (`failed = False`).",
        "",
        "## Per controller",
        "",
        "| controller | runs | failed | PPF violations | rejected | RMS a_w mean (m/s^2) | "
        "RMS a_w median | RMS a_w p95 | max\\|RSD\\| median | max\\|RSD\\| max | RSD < 1 | "
        "max\\|RTF\\| median | max\\|RTF\\| max | RTF < 1 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in summary.to_dict("records"):
        lines.append(
            f"| {r['controller']} | {r['runs']} | {_pct(r['failure_rate'])} | "
            f"{_pct(r['ppf_violation_rate'])} | {_pct(r['rejected_rate'])} | "
            f"{_fmt(r['rms_acc_weighted_mean'])} | {_fmt(r['rms_acc_weighted_median'])} | "
            f"{_fmt(r['rms_acc_weighted_p95'])} | {_fmt(r['max_abs_rsd_median'])} | "
            f"{_fmt(r['max_abs_rsd_max'])} | {_pct(r['max_abs_rsd_below_1'])} | "
            f"{_fmt(r['max_abs_rtf_median'])} | {_fmt(r['max_abs_rtf_max'])} | "
            f"{_pct(r['max_abs_rtf_below_1'])} |"
        )
    lines += ["", "PPF violations: runs stopped because e1 left the funnel (n/a: the "
              "controller has no funnel); rejected: runs refused before the start (e.g. the "
              "initial error outside the funnel).", ""]  # fmt: skip
    lines += ["## Mean weighted RMS acceleration (m/s^2) by road class x sprung mass (kg)", ""]
    for ctrl, cells in heat.items():
        cols = [str(c) for c in cells.mean.columns]
        lines += [f"### {ctrl}", "", "| class | " + " | ".join(cols) + " |",
                  "|---|" + "---:|" * len(cols)]  # fmt: skip
        for i, cls in enumerate(cells.mean.index):
            row = [cells.label(i, j) for j in range(len(cols))]
            lines.append(f"| {cls} | " + " | ".join(row) + " |")
        lines.append("")
    status = df["status"].value_counts()
    lines += ["## Status", "", "| status | runs |", "|---|---:|"]
    lines += [f"| {s} | {int(c)} |" for s, c in status.items()]
    lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in images] + [""]
    return "\n".join(lines)


def plot_sweep(out_dir: str | Path, *, window: str = "steady") -> dict[str, Path]:
    """Analyse ``DIR/results.parquet``: box plots by controller (weighted RMS
    acceleration, max|RSD|, max|RTF|), heat maps of the mean weighted RMS acceleration
    over sprung mass x road class per controller, and ``DIR/summary.md`` with the table
    of failure / PPF-violation rates and distributions. Returns the written files."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out_dir)
    path = out / "results.parquet"
    if not path.exists():
        raise SweepError(f"{out}: no results.parquet (run the sweep first)")
    df = pd.read_parquet(path)
    manifest = out / "sweep.json"
    name = out.name
    if manifest.exists():
        with contextlib.suppress(OSError, ValueError):
            name = json.loads(manifest.read_text(encoding="utf-8")).get("name", name)
    summary = summarize_sweep(df, window)
    heat = _heat_table(df, window)
    ctrl = _controllers(df)
    order = _controller_order(ctrl.unique().tolist())
    written: dict[str, Path] = {}

    def save(fig: Figure, file: str) -> None:
        FigureCanvasAgg(fig)
        target = out / file
        atomic_write(target, lambda f: fig.savefig(f, format="png", dpi=110), mode="wb")
        written[file] = target

    fig = Figure(figsize=(4.2 * len(_SUMMARY_METRICS), 4.2), layout="constrained")
    axes = fig.subplots(1, len(_SUMMARY_METRICS))
    for ax, (metric, title, unit) in zip(np.atleast_1d(axes), _SUMMARY_METRICS, strict=True):
        data = []
        for c in order:
            v = df.loc[(ctrl == c) & ~df["failed"], f"{window}.{metric}"].to_numpy(float)
            data.append(v[np.isfinite(v)])
        ax.boxplot(data, tick_labels=order)
        if metric != "rms_acc_weighted":
            ax.axhline(1.0, color="red", lw=0.8, ls="--")
        ax.set_title(f"{title} ({window})")
        ax.set_ylabel(unit)
        ax.tick_params(axis="x", labelrotation=20)
    save(fig, "boxplots.png")

    # one colour scale per controller: their levels differ by orders of magnitude, and a
    # shared scale would hide the load and road effect within each
    fig = Figure(figsize=(4.4 * max(1, len(heat)), 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(heat))))
    for ax, (c, cells) in zip(axes, heat.items(), strict=False):
        arr = cells.mean.to_numpy(float)
        ok = arr[np.isfinite(arr)]
        vmin, vmax = (float(ok.min()), float(ok.max())) if ok.size else (0.0, 1.0)
        image = ax.imshow(np.ma.masked_invalid(arr), aspect="auto", origin="lower",
                          vmin=vmin, vmax=vmax, cmap="viridis")  # fmt: skip
        ax.set_xticks(range(arr.shape[1]), [str(x) for x in cells.mean.columns], rotation=30)
        ax.set_yticks(range(arr.shape[0]), [str(y) for y in cells.mean.index])
        ax.set_xlabel("sprung mass (kg)")
        ax.set_ylabel("ISO 8608 class")
        ax.set_title(c)
        ax.set_facecolor("0.85")
        for (i, j), v in np.ndenumerate(arr):
            light = math.isfinite(v) and (v - vmin) > 0.6 * (vmax - vmin)
            text = cells.label(i, j).replace(" (", "\n(")
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color="black" if light or not math.isfinite(v) else "white")  # fmt: skip
        fig.colorbar(image, ax=ax, label=f"mean weighted RMS acc. ({window}) m/s^2")
    save(fig, "heatmap_rms_acc_weighted.png")

    text = _summary_markdown(name, df, summary, heat, window, list(written))
    atomic_write(out / "summary.md", lambda f: f.write(text))
    written["summary.md"] = out / "summary.md"
    return written


# ---------------------------------------------------------------------------------------
# Gain tuning
# ---------------------------------------------------------------------------------------


class ParameterRange(_Strict):
    """A tuned parameter: ``bounds = [lo, hi]`` (its unit), ``integer`` for whole values."""

    bounds: tuple[float, float]
    integer: bool = False

    @model_validator(mode="after")
    def _check(self) -> ParameterRange:
        if not self.bounds[0] < self.bounds[1]:
            raise ValueError(f"bounds = {list(self.bounds)}: needs lo < hi")
        return self

    def value(self, x: float) -> float | int:
        """The field value for the optimiser's ``x``: rounded if ``integer``."""
        return int(round(x)) if self.integer else float(x)


class CostSpec(_Strict):
    """The cost: ``aggregate`` (mean or max over the scenarios) of a metric column."""

    metric: str = "steady.rms_acc_weighted"
    aggregate: Literal["mean", "max"] = "mean"

    @field_validator("metric")
    @classmethod
    def _metric(cls, value: str) -> str:
        return _check_metric_name(value)


class OptimizerSpec(_Strict):
    """``scipy.optimize.differential_evolution`` settings (run with ``workers=1``)."""

    maxiter: int = Field(5, ge=1, le=10_000, description="generations")
    popsize: int = Field(5, ge=1, le=1000, description="population = popsize x parameters")
    tol: float = Field(0.01, ge=0.0, description="relative convergence tolerance")
    mutation: float | tuple[float, float] = (0.5, 1.0)
    recombination: float = Field(0.7, ge=0.0, le=1.0)
    strategy: Literal[
        "best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp",
        "randtobest1bin", "randtobest1exp", "currenttobest1bin", "currenttobest1exp",
        "best2bin", "best2exp",
    ] = Field("best1bin", description="scipy differential_evolution strategy")  # fmt: skip
    init: Literal["latinhypercube", "sobol", "halton", "random"] = "latinhypercube"
    polish: bool = False


class TuneSpec(_Strict):
    """A tuning file::

        name = "tune-proposed"
        seed = 7                                  # differential evolution's seed
        penalty = 10.0                            # cost units per unit of relative excess
        failure_cost = 1.0e6                      # cost of a candidate with failed runs
        [sweep]                                   # the scenarios each candidate runs:
        base = "paper:proposed"                   #   a sweep (same keys as a sweep file)
        [sweep.grid]
        "plant.sprung_mass" = [450.0, 650.0]
        [parameters]                              # dotted field -> [lo, hi] or
        "controller.k1" = [20.0, 300.0]           #   {bounds = [lo, hi], integer = true}
        [cost]
        metric = "steady.rms_acc_weighted"
        aggregate = "mean"                        # or "max"
        [constraints]                             # metric -> limit on its max over runs
        "steady.max_abs_rsd" = 1.0
        [optimizer]
        maxiter = 5
        popsize = 5

    Candidate cost ``J = cost + penalty * sum_k max(0, max_runs(m_k) / limit_k - 1)``; a
    candidate with a failed run (or an invalid scenario) is infeasible:
    ``J = failure_cost * (1 + failed fraction)``.
    """

    name: str = Field("tune", min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    seed: int = Field(0, ge=0, le=2**32 - 1)
    sweep: SweepSpec
    parameters: dict[str, tuple[float, float] | ParameterRange] = Field(min_length=1)
    cost: CostSpec = Field(default_factory=CostSpec)
    constraints: dict[str, Annotated[float, Field(gt=0.0)]] = Field(default_factory=dict)
    penalty: float = Field(10.0, ge=0.0)
    failure_cost: float = Field(1.0e6, gt=0.0)
    optimizer: OptimizerSpec = Field(default_factory=OptimizerSpec)

    @model_validator(mode="before")
    @classmethod
    def _quoted(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            _no_nested_tables("parameters", data.get("parameters"), lambda item: "bounds" in item)
            _no_nested_tables("constraints", data.get("constraints"), lambda item: False)
        return data

    @field_validator("parameters")
    @classmethod
    def _parameters(
        cls, value: dict[str, tuple[float, float] | ParameterRange]
    ) -> dict[str, tuple[float, float] | ParameterRange]:
        _check_keys("parameters", list(value))
        for key, item in value.items():
            if isinstance(item, tuple) and not item[0] < item[1]:
                raise ValueError(f"[parameters] {key!r} = {list(item)}: needs lo < hi")
        return value

    @field_validator("constraints")
    @classmethod
    def _constraints(cls, value: dict[str, float]) -> dict[str, float]:
        for key in value:
            try:
                _check_metric_name(key)
            except ValueError as exc:
                raise ValueError(f"[constraints] {exc}") from None
        return value

    @model_validator(mode="after")
    def _check(self) -> TuneSpec:
        varied = set(self.sweep.varied_fields())
        for key in self.parameters:
            if key in varied:
                raise ValueError(f"{key!r} is tuned and also varied in the sweep")
        return self

    def ranges(self) -> dict[str, ParameterRange]:
        """Every parameter as a :class:`ParameterRange`."""
        return {
            k: v if isinstance(v, ParameterRange) else ParameterRange(bounds=v)
            for k, v in self.parameters.items()
        }


def load_tune(source: str | Path | Mapping[str, Any], *, root: Path | None = None) -> TuneSpec:
    """A tuning spec from a TOML file or a dict; raises :class:`SweepError`."""
    if isinstance(source, Mapping):
        data, label = dict(source), "tune"
    else:
        path = Path(source)
        data, label, root = _read_toml(path, "tuning"), str(path), path.parent
    try:
        spec = TuneSpec.model_validate(data)
    except ValidationError as exc:
        raise SweepError(format_validation_error(exc, label, model=TuneSpec, data=data)) from None
    out = spec.model_copy(update={"sweep": spec.sweep.with_root(root)})
    _check_bounds(out, label)
    return out


def _check_bounds(spec: TuneSpec, label: str) -> None:
    """Each parameter's bounds must be valid values of its field (the others at their
    midpoints, integers rounded as the search rounds them): a bound outside the field's
    range is an error now, not a silent infeasible candidate later."""
    ranges = spec.ranges()
    mid = {k: r.value(0.5 * (r.bounds[0] + r.bounds[1])) for k, r in ranges.items()}
    try:
        expand_sweep(spec.sweep, extra_fixed=mid)
    except ScenarioError as exc:
        for key, r in ranges.items():  # which one: each alone at its middle
            try:
                expand_sweep(spec.sweep, extra_fixed={key: mid[key]})
            except ScenarioError as alone:
                raise SweepError(
                    f"{label}: parameters.{key} = [{r.bounds[0]:g}, {r.bounds[1]:g}]: its "
                    f"middle {mid[key]:g} is not a valid value of {key}: "
                    + str(alone).splitlines()[-1]
                ) from None
        detail = str(exc).splitlines()[-1]
        raise SweepError(f"{label}: [parameters] at the middle of their bounds: {detail}") from None
    for key, r in ranges.items():
        lo, hi = r.bounds
        for bound in (lo, hi):
            try:  # the midpoint is valid, so a failure here is this parameter's
                expand_sweep(spec.sweep, extra_fixed={**mid, key: r.value(bound)})
            except ScenarioError as exc:
                detail = str(exc).splitlines()[-1]
                raise SweepError(
                    f"{label}: parameters.{key} = [{lo:g}, {hi:g}]: the bound {bound:g} is "
                    f"not a valid value of {key}: {detail}"
                ) from None


def _evaluate(spec: TuneSpec, pool: _Pool, params: Mapping[str, Any]) -> dict[str, Any]:
    """Run the tuning sweep with ``params``; the candidate's cost and its parts."""
    entry: dict[str, Any] = {"params": dict(params)}
    try:
        plan = expand_sweep(spec.sweep, extra_fixed=params)
    except ScenarioError as exc:
        entry.update(cost=2.0 * spec.failure_cost, objective=math.nan, n_failed=-1,
                     feasible=False, error=str(exc).splitlines()[-1])  # fmt: skip
        return entry
    n = plan.n_scenarios
    payload = [(s.scenario_id, plan.scenario_dict(i)) for i, s in enumerate(plan.scenarios)]
    table = pd.DataFrame([row for _, rows in pool.run({0: payload}) for row in rows])
    n_failed = int(table["failed"].sum())
    values = table[spec.cost.metric].to_numpy(float)
    objective = float(values.mean() if spec.cost.aggregate == "mean" else values.max())
    constraints: dict[str, dict[str, Any]] = {}
    excess = 0.0
    for key, limit in spec.constraints.items():
        column = np.abs(table[key].to_numpy(float))
        worst = float(column.max()) if np.isfinite(column).all() else math.nan
        constraints[key] = {"limit": limit, "value": worst, "met": worst <= limit}
        excess += max(0.0, worst / limit - 1.0) if math.isfinite(worst) else 1.0
    if n_failed or not math.isfinite(objective):
        cost = spec.failure_cost * (1.0 + (n_failed or n) / n)
        first = table.loc[table["failed"], "error"]
        entry["error"] = str(first.iloc[0]) if len(first) else "non-finite cost"
    else:
        cost = objective + spec.penalty * excess
    entry.update(
        cost=float(cost),
        objective=objective,
        n_failed=n_failed,
        constraints=constraints,
        feasible=n_failed == 0 and all(c["met"] for c in constraints.values()),
    )
    return entry


def run_tune(
    spec: TuneSpec | str | Path | Mapping[str, Any],
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: Any | None = None,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Tune the parameters of ``spec`` with seeded differential evolution.

    Every candidate runs the spec's sweep (threads or Dask as in :func:`run_sweep`, in
    memory). Writes ``DIR/best_scenario.toml`` (the sweep's base scenario with the best
    parameters) and ``DIR/tuning.json`` (history, best cost, constraints met); returns
    the content of ``tuning.json``.
    """
    from scipy.optimize import differential_evolution

    if not isinstance(spec, TuneSpec):
        spec = load_tune(spec)  # checks the bounds
    else:
        _check_bounds(spec, spec.name)  # fail early
    ranges = spec.ranges()
    names = list(ranges)

    def to_params(x: Sequence[float] | npt.NDArray[np.float64]) -> dict[str, Any]:
        return {k: ranges[k].value(v) for k, v in zip(names, x, strict=True)}

    base = spec.sweep.base_dict()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    history: list[dict[str, Any]] = []
    cache: dict[str, dict[str, Any]] = {}
    show = progress if progress is not None else sys.stderr.isatty()
    bar = None
    if show:
        from tqdm import tqdm

        total = (spec.optimizer.maxiter + 1) * spec.optimizer.popsize * len(names)
        bar = tqdm(total=total, desc=spec.name, unit="candidate", file=sys.stderr)
    t0 = time.perf_counter()
    with _Pool(workers, scheduler) as pool:

        def objective(x: npt.NDArray[np.float64]) -> float:
            params = to_params(x)
            key = _canonical(params)
            if key not in cache:
                entry = _evaluate(spec, pool, params)
                entry["evaluation"] = len(history)
                history.append(entry)
                cache[key] = entry
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(best=min(h["cost"] for h in history))
            return float(cache[key]["cost"])

        opt = spec.optimizer
        result = differential_evolution(
            objective,
            [r.bounds for r in ranges.values()],
            strategy=opt.strategy,
            maxiter=opt.maxiter,
            popsize=opt.popsize,
            tol=opt.tol,
            mutation=opt.mutation,
            recombination=opt.recombination,
            rng=spec.seed,
            polish=opt.polish,
            init=opt.init,
            workers=1,
            integrality=[r.integer for r in ranges.values()],
        )
        best_params = to_params(result.x)
        best = cache.get(_canonical(best_params))
        if best is None:
            objective(np.asarray(result.x, dtype=float))
            best = cache[_canonical(best_params)]
    if bar is not None:
        bar.close()
    scenario = load_scenario(apply_updates(base, list(best_params.items())))
    scenario = scenario.replace(
        name=f"{spec.name}-best",
        description=f"{scenario.description} Tuned by `tune` ({spec.name}): "
        + ", ".join(f"{k} = {v:.6g}" for k, v in best_params.items()),
    )
    atomic_write(out / "best_scenario.toml", lambda f: f.write(scenario.to_toml()))
    report = {
        "name": spec.name,
        "parameters": {
            k: {"bounds": list(r.bounds), "integer": r.integer} for k, r in ranges.items()
        },  # fmt: skip
        "cost": spec.cost.model_dump(),
        "best_parameters": best_params,
        "best_cost": best["cost"],
        "best_objective": best["objective"],
        "constraints": best.get("constraints", {}),
        "constraints_met": bool(best["feasible"]),
        "n_scenarios": spec.sweep.n_scenarios(),
        "n_evaluations": len(history),
        "optimizer": {
            **spec.optimizer.model_dump(),
            "seed": spec.seed,
            "nit": int(result.nit),
            "nfev": int(result.nfev),
            "message": str(result.message),
        },  # fmt: skip
        "runtime_s": time.perf_counter() - t0,
        "history": history,
    }
    report = jsonable(report)
    _write_json(out / "tuning.json", report)
    return report
