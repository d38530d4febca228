"""pneumatic-suspension: cars with pneumatic (air-spring) active suspensions.

Compiled (numba) vehicles, actuators, roads, observer and controllers; one entry
function, :func:`simulate`; validated scenarios; comfort and safety metrics. A vehicle
model (:mod:`.vehicles`: the quarter car by default), an actuator model
(:mod:`.actuators`) and a controller (:mod:`.controllers`) are each one file.
"""

from . import _numba_cache  # noqa: F401  (first: keys numba's cache on all the sources)
from ._version import __version__ as __version__
from .actuators import ActuatorConfig, IdealActuator, ValveActuator
from .controllers import (
    MEASUREMENTS,
    STEP_SIGNATURE,
    VEHICLE_STEP_SIGNATURE,
    BacksteppingConfig,
    ControllerConfig,
    ControllerContractError,
    EsoBacksteppingConfig,
    GroundhookConfig,
    HybridConfig,
    LqrConfig,
    PassiveConfig,
    PrescribedPerformance,
    ProposedConfig,
    SaturationAwareConfig,
    SkyhookConfig,
    VehicleDesign,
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
from .vehicles import CornerParameters, QuarterCar, VehicleModel

__all__ = [
    "MEASUREMENTS",
    "STEP_SIGNATURE",
    "VEHICLE_STEP_SIGNATURE",
    "ActuatorConfig",
    "BacksteppingConfig",
    "ControllerConfig",
    "ControllerContractError",
    "CornerParameters",
    "EsoBacksteppingConfig",
    "GroundhookConfig",
    "HybridConfig",
    "IdealActuator",
    "LqrConfig",
    "MetricWindowWarning",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
    "QuarterCar",
    "QuarterCarParameters",
    "SaturationAwareConfig",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationResult",
    "SkyhookConfig",
    "ValveActuator",
    "VehicleDesign",
    "VehicleModel",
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
