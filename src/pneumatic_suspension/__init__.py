"""pneumatic-suspension: cars with pneumatic (air-spring) active suspensions.

Compiled (numba) vehicles, actuators, roads, observer and controllers; one entry
function, :func:`simulate`; validated scenarios; comfort and safety metrics. A vehicle
model (:mod:`.vehicles`: the quarter car by default), an actuator model
(:mod:`.actuators`) and a controller (:mod:`.controllers`) are each one file.

Importing the package loads nothing heavy: each public name (``__all__``) and each
submodule (``pneumatic_suspension.metrics``, ...) is imported when it is first used
(PEP 562 ``__getattr__``), so ``import pneumatic_suspension`` takes milliseconds and
numba, pydantic, scipy, pandas, matplotlib and pyarrow are loaded by the code that
needs them. numba's cache locators (:mod:`._numba_cache`) are installed by
:mod:`._compiling`, which every module with compiled code imports first.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

from ._version import __version__ as __version__

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time __getattr__ imports them
    from .actuators import ActuatorConfig, IdealActuator, ValveActuator
    from .controllers import (
        MEASUREMENTS,
        STEP_SIGNATURE,
        VEHICLE_STEP_SIGNATURE,
        BacksteppingConfig,
        ControllerConfig,
        ControllerContractError,
        EsoBacksteppingConfig,
        FullLqrConfig,
        GroundhookConfig,
        HybridConfig,
        LearnedConfig,
        LqrConfig,
        ModalSkyhookConfig,
        MpcConfig,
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
    "FullLqrConfig",
    "GroundhookConfig",
    "HybridConfig",
    "IdealActuator",
    "LearnedConfig",
    "LqrConfig",
    "MetricWindowWarning",
    "ModalSkyhookConfig",
    "MpcConfig",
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

#: The module (relative to the package) of each public name not of ``.controllers``.
_MODULES = {
    "ActuatorConfig": ".actuators",
    "IdealActuator": ".actuators",
    "ValveActuator": ".actuators",
    "CornerParameters": ".vehicles",
    "QuarterCar": ".vehicles",
    "VehicleModel": ".vehicles",
    "check_controller": ".controllers.contract",
    "MetricWindowWarning": ".metric_registry",
    "QuarterCarParameters": ".parameters",
    "paper_parameters": ".parameters",
    "plot_comparison": ".plotting",
    "SimulationResult": ".result",
    "Scenario": ".scenario",
    "ScenarioError": ".scenario",
    "load_scenario": ".scenario",
    "paper_scenario": ".scenario",
    "SimulationError": ".simulator",
    "check_scenario": ".simulator",
    "run_scenario": ".simulator",
    "simulate": ".simulator",
}


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (then kept in the package's
    namespace), or a submodule (``ps.metrics``, ``ps.weighting``)."""
    if name in __all__:
        module = importlib.import_module(_MODULES.get(name, ".controllers"), __name__)
        value = getattr(module, name)
        globals()[name] = value
        return value
    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
