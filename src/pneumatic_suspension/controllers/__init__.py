"""Controllers. Each is one file: a registered, validated config and its compiled step,
written against the public :mod:`.interface`."""

from .backstepping import BacksteppingConfig
from .eso_backstepping import EsoBacksteppingConfig
from .interface import (
    ENTRY_POINT_GROUP,
    MEASUREMENTS,
    STEP_SIGNATURE,
    CompiledController,
    ControllerConfig,
    ControllerContractError,
    Y,
    controller_from_dict,
    controller_names,
    layout,
    load_entry_points,
    load_plugin,
    register_controller,
)
from .passive import PassiveConfig
from .ppf import PrescribedPerformance
from .proposed import ProposedConfig

__all__ = [
    "ENTRY_POINT_GROUP",
    "MEASUREMENTS",
    "STEP_SIGNATURE",
    "BacksteppingConfig",
    "CompiledController",
    "ControllerConfig",
    "ControllerContractError",
    "EsoBacksteppingConfig",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
    "Y",
    "controller_from_dict",
    "controller_names",
    "layout",
    "load_entry_points",
    "load_plugin",
    "register_controller",
]
