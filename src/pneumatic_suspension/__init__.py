"""pneumatic-suspension: a quarter car with a pneumatic active suspension.

Compiled (numba) plant, roads, observer and controllers; one entry function,
:func:`simulate`; validated scenarios; comfort and safety metrics.
"""

from . import _numba_cache  # noqa: F401  (first: keys numba's cache on all the sources)
from .controllers import (
    BacksteppingConfig,
    ControllerConfig,
    EsoBacksteppingConfig,
    PassiveConfig,
    PrescribedPerformance,
    ProposedConfig,
    controller_names,
    register_controller,
)
from .parameters import QuarterCarParameters, paper_parameters
from .result import SimulationResult
from .scenario import Scenario, ScenarioError, load_scenario, paper_scenario
from .simulator import SimulationError, check_scenario, run_scenario, simulate

__version__ = "0.1.0"

__all__ = [
    "BacksteppingConfig",
    "ControllerConfig",
    "EsoBacksteppingConfig",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
    "QuarterCarParameters",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationResult",
    "check_scenario",
    "controller_names",
    "load_scenario",
    "paper_parameters",
    "paper_scenario",
    "register_controller",
    "run_scenario",
    "simulate",
]
