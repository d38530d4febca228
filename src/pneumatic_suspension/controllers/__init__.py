"""Controllers. Each is one file: a registered, validated config and its compiled step
(or a step in plain Python: :mod:`.plain`), written against the public
:mod:`.interface` (re-exported here: its ``__all__``). Their shared parts: the
backstepping law ``_law``, the observer :mod:`.observer`, the RBF network
:mod:`.network`, the funnel :mod:`.ppf`, the force laws' pressure loop ``_force_law``."""

from . import interface
from .backstepping import BacksteppingConfig
from .eso_backstepping import EsoBacksteppingConfig
from .full_lqr import FullLqrConfig
from .groundhook import GroundhookConfig
from .hybrid import HybridConfig
from .interface import *  # noqa: F403  (the public interface, as listed in its __all__)
from .learned import LearnedConfig
from .lqr import LqrConfig
from .modal_skyhook import ModalSkyhookConfig
from .mpc import MpcConfig
from .passive import PassiveConfig
from .ppf import PrescribedPerformance
from .proposed import ProposedConfig
from .saturation_aware import SaturationAwareConfig
from .skyhook import SkyhookConfig

__all__ = [
    *interface.__all__,
    "BacksteppingConfig",
    "EsoBacksteppingConfig",
    "FullLqrConfig",
    "GroundhookConfig",
    "HybridConfig",
    "LearnedConfig",
    "LqrConfig",
    "ModalSkyhookConfig",
    "MpcConfig",
    "PassiveConfig",
    "PrescribedPerformance",
    "ProposedConfig",
    "SaturationAwareConfig",
    "SkyhookConfig",
]
