"""Controllers. Each is one file: a compiled step and a registered, validated config."""

from ._base import (
    MEASUREMENTS,
    STEP_SIGNATURE,
    CompiledController,
    ControllerConfig,
    controller_from_dict,
    controller_names,
    register_controller,
)
from .backstepping import BacksteppingConfig
from .eso_backstepping import EsoBacksteppingConfig
from .passive import PassiveConfig
from .ppf import PrescribedPerformance
from .proposed import ProposedConfig

__all__ = [
    "MEASUREMENTS",
    "STEP_SIGNATURE",
    "BacksteppingConfig",
    "CompiledController",
    "ControllerConfig",
    "EsoBacksteppingConfig",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
    "controller_from_dict",
    "controller_names",
    "register_controller",
]
