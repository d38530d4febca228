"""Sweeps at scale: a TOML sweep file (:mod:`.spec`), its deterministic expansion into
validated scenarios (:mod:`.plan`), a resumable batch runner on threads or an existing
Dask cluster (:mod:`.execute`, :mod:`.store`), the analysis of a finished sweep
(:mod:`.analysis`) and gain tuning on top of it (:mod:`.tune`).

The sweep file format, the results table, resume, Dask and tuning are described in
``docs/sweeps.md``.
"""

from __future__ import annotations

from ..scenario import check_scenario_field
from .analysis import plot_sweep, relative_to_reference, summarize_sweep, write_relative
from .columns import DESCRIPTOR_FIELDS, METRIC_NAMES, STATUS_COLUMNS, metric_columns
from .execute import run_chunk
from .plan import PlannedScenario, SweepPlan, apply_updates, derive_road_seed, expand_sweep
from .spec import Distribution, RandomSpec, SweepError, SweepSpec, load_sweep, sweep_from_dict
from .store import SweepProgress, load_results, results_metadata, run_sweep, tidy
from .tune import CostSpec, OptimizerSpec, ParameterRange, TuneSpec, load_tune, run_tune

__all__ = [
    "DESCRIPTOR_FIELDS",
    "METRIC_NAMES",
    "STATUS_COLUMNS",
    "CostSpec",
    "Distribution",
    "OptimizerSpec",
    "ParameterRange",
    "PlannedScenario",
    "RandomSpec",
    "SweepError",
    "SweepPlan",
    "SweepProgress",
    "SweepSpec",
    "TuneSpec",
    "apply_updates",
    "check_scenario_field",
    "derive_road_seed",
    "expand_sweep",
    "load_results",
    "load_sweep",
    "load_tune",
    "metric_columns",
    "plot_sweep",
    "relative_to_reference",
    "results_metadata",
    "run_chunk",
    "run_sweep",
    "run_tune",
    "summarize_sweep",
    "sweep_from_dict",
    "tidy",
    "write_relative",
]
