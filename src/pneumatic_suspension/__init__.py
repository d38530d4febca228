"""pneumatic-suspension: a quarter car with a pneumatic active suspension.

Compiled (numba) plant, roads, observer and controllers; one entry function,
:func:`simulate`; validated scenarios; comfort and safety metrics.
"""

from . import _numba_cache  # noqa: F401  (first: keys numba's cache on all the sources)
from ._version import __version__ as __version__
from .controllers import (
    MEASUREMENTS,
    STEP_SIGNATURE,
    BacksteppingConfig,
    ControllerConfig,
    ControllerContractError,
    EsoBacksteppingConfig,
    PassiveConfig,
    PrescribedPerformance,
    ProposedConfig,
    Y,
    controller_names,
    layout,
    load_plugin,
    register_controller,
)
from .controllers.contract import check_controller
from .metric_registry import MetricWindowWarning
from .parameters import QuarterCarParameters, paper_parameters
from .plotting import plot_comparison
from .result import SimulationResult
from .scenario import Scenario, ScenarioError, load_scenario, paper_scenario
from .simulator import SimulationError, check_scenario, run_scenario, simulate

__all__ = [
    "MEASUREMENTS",
    "STEP_SIGNATURE",
    "BacksteppingConfig",
    "ControllerConfig",
    "ControllerContractError",
    "EsoBacksteppingConfig",
    "MetricWindowWarning",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
    "QuarterCarParameters",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationResult",
    "Y",
    "check_controller",
    "check_scenario",
    "controller_names",
    "layout",
    "load_plugin",
    "load_scenario",
    "paper_parameters",
    "paper_scenario",
    "plot_comparison",
    "register_controller",
    "run_scenario",
    "simulate",
]
