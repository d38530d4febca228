"""The passive suspension: the valve stays shut (u = 0)."""

from __future__ import annotations

from typing import ClassVar, Literal

from numba import njit

from .interface import ControllerConfig, register_controller


class PassiveConfig(ControllerConfig):
    """No control: the air spring is a closed, adiabatic volume (eq. 8 with u = 0)."""

    name: Literal["passive"] = "passive"
    measures: ClassVar[tuple[str, ...]] = ()


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def passive_step(t, y, state, params, sample_period, diagnostics):
    return 0.0, 0


register_controller(PassiveConfig, step=passive_step)
