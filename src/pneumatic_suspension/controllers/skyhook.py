"""Skyhook: a damper from the body to the sky, ``F_des = -c_sky z_s_dot``, made by the
inner pressure loop of :mod:`._force_law` (docs/controllers.md, "Baselines")."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ._force_law import (
    ForceLawConfig,
    damper_cancellation_field,
    force_law_step,
    pressure_gain_field,
)
from .interface import register_controller


class SkyhookConfig(ForceLawConfig):
    """Skyhook: F_des = -c_sky z_s_dot through the inner pressure loop."""

    name: Literal["skyhook"] = "skyhook"
    # defaults tuned on the real valve (examples/sweeps/tune_skyhook_real.toml)
    c_sky: float = Field(2500.0, ge=0.0, le=1.0e6, description="skyhook damping c_sky (N s/m)")
    damper_cancellation: float = damper_cancellation_field(0.9)
    pressure_gain: float = pressure_gain_field(175.0)

    def damping(self) -> tuple[float, float]:
        return self.c_sky, 0.0


register_controller(SkyhookConfig, step=force_law_step)
