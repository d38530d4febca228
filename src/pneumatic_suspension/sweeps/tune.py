"""Gain tuning over a sweep: a tuning file (:class:`TuneSpec`) and seeded differential
evolution (:func:`run_tune`); see ``docs/sweeps.md``, "Tuning"."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
import pandas as pd
from pydantic import Field, ValidationError, field_validator, model_validator

from .._io import atomic_write, jsonable, write_json
from ..scenario import ScenarioError, format_validation_error, load_scenario, read_toml
from .columns import check_metric_name
from .execute import Pool
from .plan import apply_updates, canonical_json, dotted_get, expand_sweep
from .spec import Strict, SweepError, SweepSpec, check_keys, no_nested_tables

__all__ = ["CostSpec", "OptimizerSpec", "ParameterRange", "TuneSpec", "load_tune", "run_tune"]


class ParameterRange(Strict):
    """A tuned parameter: ``bounds = [lo, hi]`` (its unit), ``integer`` for whole values."""

    bounds: tuple[float, float] = Field(description="[lo, hi] of the parameter, in its unit")
    integer: bool = Field(False, description="whole values only (rounded)")

    @model_validator(mode="after")
    def _check(self) -> ParameterRange:
        if not self.bounds[0] < self.bounds[1]:
            raise ValueError(f"bounds = {list(self.bounds)}: needs lo < hi")
        return self

    def value(self, x: float) -> float | int:
        """The field value for the optimiser's ``x``: rounded if ``integer``."""
        return int(round(x)) if self.integer else float(x)


class CostSpec(Strict):
    """The cost: ``aggregate`` (mean or max over the scenarios) of a metric column, or
    with ``reference`` (a controller name) of each run's metric over that controller's on
    the same scenario (the same road and noise: it runs the sweep once first)."""

    metric: str = Field(
        "steady.rms_acc_weighted",
        description="the metric column minimised: WINDOW.METRIC (window full or steady, a "
        "metric of metric_registry.METRICS)",
    )
    aggregate: Literal["mean", "max"] = Field(
        "mean", description="over the sweep's scenarios: their mean or their max"
    )
    reference: str | None = Field(
        None,
        min_length=1,
        description="controller whose metric on the same scenario each run's is divided by "
        "(e.g. 'passive'); none: the metric itself",
    )

    @field_validator("metric")
    @classmethod
    def _metric(cls, value: str) -> str:
        return check_metric_name(value)


class OptimizerSpec(Strict):
    """``scipy.optimize.differential_evolution`` settings (run with ``workers=1``)."""

    maxiter: int = Field(5, ge=1, le=10_000, description="generations")
    popsize: int = Field(5, ge=1, le=1000, description="population = popsize x parameters")
    tol: float = Field(0.01, ge=0.0, description="relative convergence tolerance")
    mutation: float | tuple[float, float] = Field(
        (0.5, 1.0), description="mutation constant, or [min, max] for dithering"
    )
    recombination: float = Field(0.7, ge=0.0, le=1.0, description="crossover probability")
    strategy: Literal[
        "best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp",
        "randtobest1bin", "randtobest1exp", "currenttobest1bin", "currenttobest1exp",
        "best2bin", "best2exp",
    ] = Field("best1bin", description="scipy differential_evolution strategy")  # fmt: skip
    init: Literal["latinhypercube", "sobol", "halton", "random"] = Field(
        "latinhypercube", description="how the first population is drawn"
    )
    polish: bool = Field(False, description="refine the best candidate with L-BFGS-B at the end")
    start: Literal["none", "base"] = Field(
        "none",
        description="base: one member of the first population is the base scenario's own "
        "values of the parameters (clipped to the bounds; scipy's x0), so the result is "
        "never worse than them on the tuning set",
    )


class TuneSpec(Strict):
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
        reference = "passive"                     # optional: ratios to that controller
        [constraints]                             # metric -> limit on its max over runs
        "steady.max_abs_rsd" = 1.0
        [optimizer]
        maxiter = 5
        popsize = 5

    ``cost = aggregate_runs(m)``, or with ``reference``
    ``aggregate_runs(m / m_reference)`` (``m_reference``: the reference controller's
    metric on the same scenario; the constraints stay absolute).
    Candidate cost ``J = cost + penalty * sum_k max(0, max_runs(m_k) / limit_k - 1)``; a
    candidate with a failed run (or an invalid scenario) is infeasible:
    ``J = failure_cost * (1 + failed fraction)``.
    """

    name: str = Field(
        "tune", min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$",
        description="the tuning's name",
    )  # fmt: skip
    description: str = Field("", description="free text")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="differential evolution's seed")
    sweep: SweepSpec = Field(
        description="the scenarios each candidate runs: a sweep (the keys of a sweep file)"
    )
    parameters: dict[str, tuple[float, float] | ParameterRange] = Field(
        min_length=1,
        description="what is tuned: a quoted dotted scenario field -> [lo, hi] or "
        "{bounds = [lo, hi], integer = true}",
    )
    cost: CostSpec = Field(default_factory=CostSpec, description="what is minimised")
    constraints: dict[str, Annotated[float, Field(gt=0.0)]] = Field(
        default_factory=dict,
        description="a metric column -> the limit on its max over the runs",
    )
    penalty: float = Field(
        10.0, ge=0.0, description="cost units per unit of relative excess over a limit"
    )
    failure_cost: float = Field(
        1.0e6,
        gt=0.0,
        description="the cost of a candidate with a failed run or an invalid scenario "
        "(times 1 + the failed fraction)",
    )
    optimizer: OptimizerSpec = Field(
        default_factory=OptimizerSpec, description="differential evolution's settings"
    )

    @model_validator(mode="before")
    @classmethod
    def _quoted(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            no_nested_tables("parameters", data.get("parameters"), lambda item: "bounds" in item)
            no_nested_tables("constraints", data.get("constraints"), lambda item: False)
        return data

    @field_validator("parameters")
    @classmethod
    def _parameters(
        cls, value: dict[str, tuple[float, float] | ParameterRange]
    ) -> dict[str, tuple[float, float] | ParameterRange]:
        check_keys("parameters", list(value))
        for key, item in value.items():
            if isinstance(item, tuple) and not item[0] < item[1]:
                raise ValueError(f"[parameters] {key!r} = {list(item)}: needs lo < hi")
        return value

    @field_validator("constraints")
    @classmethod
    def _constraints(cls, value: dict[str, float]) -> dict[str, float]:
        for key in value:
            try:
                check_metric_name(key)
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
        data, label, root = read_toml(path, "tuning", SweepError), str(path), path.parent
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


def _run_plan(pool: Pool, plan: Any) -> pd.DataFrame:
    chunks = pool.run(plan, {0: range(plan.n_scenarios)})
    return pd.DataFrame([row for _, rows in chunks for row in rows])


def _reference_plan(spec: TuneSpec) -> Any:
    """The sweep with the ``cost.reference`` controller (validated), or None."""
    ref = spec.cost.reference
    if ref is None:
        return None
    return expand_sweep(spec.sweep, extra_fixed={"controller": ref},
                        label=f"{spec.name}: cost.reference = {ref!r}")  # fmt: skip


def _reference_values(spec: TuneSpec, pool: Pool, plan: Any) -> pd.Series | None:
    """``cost.metric`` of the ``cost.reference`` controller on each scenario of the
    sweep (by scenario id: the ids do not depend on the controller), or None."""
    ref = spec.cost.reference
    if plan is None:
        return None
    table = _run_plan(pool, plan)
    if table["failed"].any():
        first = table.loc[table["failed"], "error"].iloc[0]
        raise SweepError(f"{spec.name}: cost.reference = {ref!r}: a run failed: {first}")
    values = table.set_index("scenario_id")[spec.cost.metric].astype(float)
    if not (np.isfinite(values) & (values > 0.0)).all():
        raise SweepError(
            f"{spec.name}: cost.reference = {ref!r}: {spec.cost.metric} is not positive and "
            "finite on every scenario (nothing to divide by)"
        )
    return values


def _evaluate(
    spec: TuneSpec, pool: Pool, params: Mapping[str, Any], reference: pd.Series | None = None
) -> dict[str, Any]:
    """Run the tuning sweep with ``params``; the candidate's cost and its parts
    (``reference``: :func:`_reference_values`, the divisors of the cost metric)."""
    entry: dict[str, Any] = {"params": dict(params)}
    try:
        plan = expand_sweep(spec.sweep, extra_fixed=params)
    except ScenarioError as exc:
        entry.update(cost=2.0 * spec.failure_cost, objective=math.nan, n_failed=-1,
                     feasible=False, error=str(exc).splitlines()[-1])  # fmt: skip
        return entry
    n = plan.n_scenarios
    table = _run_plan(pool, plan)
    n_failed = int(table["failed"].sum())
    values = table[spec.cost.metric].to_numpy(float)
    if reference is not None:
        values = values / table["scenario_id"].map(reference).to_numpy(float)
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


def _base_point(
    spec: TuneSpec, base: Mapping[str, Any], ranges: Mapping[str, Any]
) -> npt.NDArray[np.float64]:
    """The base scenario's values of the tuned fields (its defaults where it leaves them
    out), clipped to the bounds."""
    resolved = load_scenario(dict(base)).to_dict()
    x = []
    for name, r in ranges.items():
        value = dotted_get(resolved, name)
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise ValueError(
                f"{spec.name}: optimizer.start = 'base' needs a number at {name}, the base "
                f"scenario has {value!r}"
            )
        lo, hi = r.bounds
        x.append(min(max(float(value), lo), hi))
    return np.asarray(x)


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

    reference_plan = _reference_plan(spec)  # before anything is written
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
    with Pool(workers, scheduler) as pool:
        reference = _reference_values(spec, pool, reference_plan)

        def objective(x: npt.NDArray[np.float64]) -> float:
            params = to_params(x)
            key = canonical_json(params)
            if key not in cache:
                entry = _evaluate(spec, pool, params, reference)
                entry["evaluation"] = len(history)
                history.append(entry)
                cache[key] = entry
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(best=min(h["cost"] for h in history))
            return float(cache[key]["cost"])

        opt = spec.optimizer
        x0 = _base_point(spec, base, ranges) if opt.start == "base" else None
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
            x0=x0,
        )
        best_params = to_params(result.x)
        best = cache.get(canonical_json(best_params))
        if best is None:
            objective(np.asarray(result.x, dtype=float))
            best = cache[canonical_json(best_params)]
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
        "reference_values": None if reference is None else reference.to_dict(),
        "runtime_s": time.perf_counter() - t0,
        "history": history,
    }
    report = jsonable(report)
    write_json(out / "tuning.json", report)
    return report
