"""The sweep file: what varies (``[grid]``, ``[random]``), what is fixed and the base
scenario, validated like a scenario (see ``docs/sweeps.md`` for every key)."""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from ..scenario import (
    ScenarioError,
    check_base,
    check_scenario_field,
    format_validation_error,
    load_scenario,
    read_toml,
)

__all__ = ["Distribution", "RandomSpec", "SweepError", "SweepSpec", "load_sweep",
           "sweep_from_dict"]  # fmt: skip


class SweepError(ScenarioError):
    """A sweep that cannot be read, expanded or run (the message is user-facing)."""


def check_keys(section: str, keys: Sequence[str]) -> None:
    for key in keys:
        try:
            check_scenario_field(key)
        except ValueError as exc:
            raise ValueError(f"[{section}] {exc}") from None


def no_nested_tables(section: str, value: Any, allowed: Callable[[Any], bool]) -> None:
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


class Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


_DISTRIBUTIONS = ("uniform", "integers", "normal", "choice")


class Distribution(Strict):
    """One random field: exactly one of ``uniform = [lo, hi]`` (lo < hi),
    ``integers = [lo, hi]`` (inclusive, lo <= hi), ``normal = [mu, sd]`` (sd > 0) or
    ``choice = [v1, v2, ...]`` (equally likely), in the field's unit."""

    uniform: tuple[float, float] | None = Field(
        None, description="[lo, hi]: lo + U (hi - lo), U uniform in [0, 1)"
    )
    integers: tuple[int, int] | None = Field(
        None, description="[lo, hi], inclusive: each whole value equally likely"
    )
    normal: tuple[float, float] | None = Field(None, description="[mu, sd]: mu + sd Phi^-1(U)")
    choice: list[Any] | None = Field(
        None, min_length=1, description="[v1, v2, ...]: each value equally likely"
    )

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
        no_nested_tables("random", data, lambda item: any(k in item for k in _DISTRIBUTIONS))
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
        check_keys("random", list(self.fields))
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


class SweepSpec(Strict):
    """A sweep file (see ``docs/sweeps.md`` for every key)."""

    name: str = Field(
        "sweep", min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$",
        description="sweep name (also the prefix of the scenario names)",
    )  # fmt: skip
    description: str = Field("", description="free text (not part of the sweep's hash)")
    base: str | None = Field(
        None, min_length=1, description="'paper:NAME' or a scenario file relative to this file"
    )
    base_scenario: dict[str, Any] | None = Field(None, description="inline base scenario")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="master seed")
    chunk_size: int = Field(16, ge=1, le=100_000, description="scenarios per chunk")
    road_seed: Literal["derive", "per_scenario", "keep"] = Field(
        "derive",
        description="derive road seeds from (seed, road) or (seed, scenario), or keep them",
    )
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(
        default_factory=dict,
        description="the cartesian product: a quoted dotted scenario field -> its values "
        "(the last key varies fastest)",
    )
    random: RandomSpec | None = Field(
        None, description="random or Latin-hypercube draws of dotted scenario fields"
    )
    fixed: dict[str, Any] = Field(
        default_factory=dict,
        description='a quoted dotted scenario field, or a whole table ("road"), -> the value '
        "every scenario gets",
    )

    _root: Path | None = PrivateAttr(None)

    @field_validator("grid", mode="before")
    @classmethod
    def _grid_quoted(cls, value: Any) -> Any:
        no_nested_tables("grid", value, lambda item: False)
        return value

    @field_validator("grid")
    @classmethod
    def _grid_keys(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        check_keys("grid", list(value))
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
        if self.base is not None:
            check_base(self.base)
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
        data = self.base_scenario
        if data is None:  # resolved as a scenario's own base (scenario.load_scenario)
            data = {"base": self.base if self.base is not None else "paper:proposed"}
        return load_scenario(data, root=self.root).to_dict()


def sweep_from_dict(data: Mapping[str, Any], *, root: Path | None = None,
                    label: str = "sweep") -> SweepSpec:  # fmt: skip
    """Validate a sweep from a dict; raises :class:`SweepError`."""
    try:
        spec = SweepSpec.model_validate(dict(data))
    except ValidationError as exc:
        raise SweepError(format_validation_error(exc, label, model=SweepSpec, data=data)) from None
    return spec.with_root(root)


def load_sweep(source: str | Path | Mapping[str, Any], *, root: Path | None = None) -> SweepSpec:
    """A sweep from a TOML file (relative paths resolved against its folder) or a dict
    (against ``root``, default the working directory); raises :class:`SweepError`."""
    if isinstance(source, Mapping):
        return sweep_from_dict(source, root=root)
    path = Path(source)
    return sweep_from_dict(read_toml(path, "sweep", SweepError), root=path.parent, label=str(path))
