"""Groundhook: a damper from the wheel to the ground. It would push the wheel with
``-c_gnd z_u_dot``; the air spring pushes the wheel with ``-F_a``, so
``F_des = +c_gnd z_u_dot`` (positive up on the body), made by the inner pressure loop
of :mod:`._force_law` (docs/controllers.md, "Baselines")."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ._force_law import ForceLawConfig, damper_cancellation_field, force_law_step
from .interface import register_controller


class GroundhookConfig(ForceLawConfig):
    """Groundhook: F_des = +c_gnd z_u_dot through the inner pressure loop."""

    name: Literal["groundhook"] = "groundhook"
    c_gnd: float = Field(500.0, ge=0.0, le=1.0e6, description="groundhook damping c_gnd (N s/m)")
    damper_cancellation: float = damper_cancellation_field(0.5)

    def damping(self) -> tuple[float, float]:
        return 0.0, self.c_gnd


register_controller(GroundhookConfig, step=force_law_step)
