"""Hybrid skyhook-groundhook: ``F_des = alpha (-c_sky z_s_dot) + (1 - alpha) c_gnd z_u_dot``,
made by the inner pressure loop of :mod:`._force_law` (docs/controllers.md, "Baselines")."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ._force_law import ForceLawConfig, damper_cancellation_field, force_law_step
from .interface import register_controller


class HybridConfig(ForceLawConfig):
    """Hybrid: alpha skyhook + (1 - alpha) groundhook through the inner pressure loop."""

    name: Literal["hybrid"] = "hybrid"
    # defaults tuned on the real valve (examples/sweeps/tune_hybrid_real.toml)
    c_sky: float = Field(3400.0, ge=0.0, le=1.0e6, description="skyhook damping c_sky (N s/m)")
    c_gnd: float = Field(1200.0, ge=0.0, le=1.0e6, description="groundhook damping c_gnd (N s/m)")
    alpha: float = Field(
        0.885, ge=0.0, le=1.0, description="blend: 1 is skyhook, 0 is groundhook (-)"
    )
    damper_cancellation: float = damper_cancellation_field(0.95)

    def damping(self) -> tuple[float, float]:
        return self.alpha * self.c_sky, (1.0 - self.alpha) * self.c_gnd


register_controller(HybridConfig, step=force_law_step)
