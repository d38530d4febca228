"""The passive suspension: the valve stays shut (u = 0)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
from numba import njit

from ..parameters import QuarterCarParameters
from ._base import STEP_SIGNATURE, CompiledController, ControllerConfig, register_controller


@njit(STEP_SIGNATURE, cache=True)
def passive_step(t, y, state, params, sample_period, diagnostics):
    return 0.0, 0


@register_controller
class PassiveConfig(ControllerConfig):
    """No control: the air spring is a closed, adiabatic volume (eq. 8 with u = 0)."""

    name: Literal["passive"] = "passive"

    def build(
        self,
        plant: QuarterCarParameters,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        return CompiledController("passive", passive_step, np.zeros(1), np.zeros(1))
