"""Controllers. Each is one file: a registered, validated config and its compiled step,
written against the public :mod:`.interface` (re-exported here: its ``__all__``)."""

from . import interface
from .backstepping import BacksteppingConfig
from .eso_backstepping import EsoBacksteppingConfig
from .interface import *  # noqa: F403  (the public interface, as listed in its __all__)
from .passive import PassiveConfig
from .ppf import PrescribedPerformance
from .proposed import ProposedConfig

__all__ = [
    *interface.__all__,
    "BacksteppingConfig",
    "EsoBacksteppingConfig",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
]
