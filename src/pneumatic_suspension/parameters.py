"""Physical parameters of the pneumatic quarter car (paper section 2, Table 1).

:class:`QuarterCarParameters` is a frozen, validated dataclass in SI units. The compiled
core does not see it: :func:`QuarterCarParameters.compiled` packs it into the plain
:class:`PlantParams` tuple that numba compiles over.

Sign conventions: every displacement is positive up and measured from the static
equilibrium (gravity is balanced by the static preload, as in the paper's eq. 1);
suspension deflection is ``z_s - z_u``; the dynamic tire force
``F_t = k_t (z_u - z_r) + c_t (z_u_dot - z_r_dot)`` is positive when the tire is
unloaded (eq. 2), so the physical contact force is ``(m_s + m_u) g - F_t`` with the mean
sprung mass ``m_s`` (``plant.static_tire_load``).
"""

from __future__ import annotations

from typing import NamedTuple

from pydantic import ConfigDict, Field
from pydantic.dataclasses import dataclass

# The valve gain sigma_pc * q_as (eqs. 7-8) and the bellow stiffness k_ap (eq. 10) are
# not in the paper: the values filled in live with the paper's preset.
from .paper_preset import PAPER_BELLOW_STIFFNESS, PAPER_VALVE_GAIN

__all__ = [
    "PAPER_BELLOW_STIFFNESS",
    "PAPER_VALVE_GAIN",
    "PlantParams",
    "QuarterCarParameters",
    "paper_parameters",
]


class PlantParams(NamedTuple):
    """The compiled form of :class:`QuarterCarParameters` (plain floats, SI units; the
    valve gain is the ideal actuator's: :mod:`.actuators.ideal`)."""

    sprung_mass: float
    unsprung_mass: float
    spring_stiffness: float
    damper_coefficient: float
    tire_stiffness: float
    tire_damping: float
    rattle_space: float
    air_spring_height: float
    gas_constant: float
    effective_area: float
    polytropic_index: float
    gas_temperature: float
    bellow_stiffness: float
    gravity: float
    tire_liftoff: float
    load_weight_change: float


@dataclass(frozen=True, config=ConfigDict(extra="forbid"))
class QuarterCarParameters:
    """Pneumatic quarter car, SI units (paper Table 1 unless stated).

    Attributes:
        sprung_mass: true mean sprung mass m_s (kg); a time variation is added by the
            scenario's ``mass_variation``. Controllers never see it: they use their own
            ``nominal_sprung_mass``.
        unsprung_mass: m_u (kg).
        spring_stiffness: mechanical spring k_s (N/m).
        damper_coefficient: passive damper c_a (N s/m).
        tire_stiffness: k_t (N/m).
        tire_damping: c_t (N s/m).
        rattle_space: z_R (m), the deflection that makes RSD = 1 (eq. 13).
        air_spring_height: z_as0 (m), the bellow height at rest (eq. 6).
        gas_constant: R (J/(kg K)).
        effective_area: A_as (m^2).
        polytropic_index: kappa (-).
        gas_temperature: T (K).
        valve_gain: sigma_pc * q_as (kg/(s V)): mass flow per volt (eqs. 7-8). Not in the
            paper; chosen so the steady valve voltage on the paper road stays within
            +-10 V (the initial transient asks far more; paper-notes "valve gain").
        bellow_stiffness: k_ap (N/m), the bellow's own stiffness (eq. 10), unknown to
            the controllers.
        gravity: g (m/s^2).
        tire_liftoff: if true the contact force never pulls the wheel down: the
            dynamic tire force is capped at the static load (paper-notes "lift-off").
        load_weight_change: if true a sprung-mass variation also changes the weight on
            the body (``-(m_s(t) - m_s) g``); the paper's model (false) lets the mass
            vary in the inertia only.
    """

    sprung_mass: float = Field(
        default=550.0, gt=0.0, le=1.0e5, description="mean sprung mass m_s (kg)"
    )
    unsprung_mass: float = Field(
        default=60.0, gt=0.0, le=1.0e4, description="unsprung mass m_u (kg)"
    )
    spring_stiffness: float = Field(
        default=16000.0, ge=0.0, le=1.0e8, description="mechanical spring k_s (N/m)"
    )
    damper_coefficient: float = Field(
        default=2300.0, ge=0.0, le=1.0e7, description="passive damper c_a (N s/m)"
    )
    tire_stiffness: float = Field(
        default=145000.0, gt=0.0, le=1.0e9, description="tire stiffness k_t (N/m)"
    )
    tire_damping: float = Field(
        default=1100.0, ge=0.0, le=1.0e7, description="tire damping c_t (N s/m)"
    )
    rattle_space: float = Field(default=0.04, gt=0.0, le=10.0, description="rattle space z_R (m)")
    air_spring_height: float = Field(
        default=0.18, gt=0.0, le=10.0, description="bellow height at rest z_as0 (m)"
    )
    gas_constant: float = Field(
        default=287.5, gt=0.0, le=1.0e5, description="gas constant R (J/(kg K))"
    )
    effective_area: float = Field(
        default=0.0047, gt=0.0, le=10.0, description="effective area A_as (m^2)"
    )
    polytropic_index: float = Field(
        default=1.4, ge=1.0, le=2.0, description="polytropic index kappa (-)"
    )
    gas_temperature: float = Field(
        default=293.15, gt=0.0, le=2000.0, description="gas temperature T (K)"
    )
    valve_gain: float = Field(
        default=PAPER_VALVE_GAIN, gt=0.0, le=10.0, description="valve gain sigma_pc q_as (kg/(s V))"
    )
    bellow_stiffness: float = Field(
        default=0.0, ge=-1.0e7, le=1.0e8, description="bellow stiffness k_ap (N/m)"
    )
    gravity: float = Field(default=9.81, gt=0.0, le=100.0, description="gravity g (m/s^2)")
    tire_liftoff: bool = True
    load_weight_change: bool = False

    def compiled(self) -> PlantParams:
        """The plain-float tuple the compiled quarter car reads."""
        return PlantParams(
            float(self.sprung_mass),
            float(self.unsprung_mass),
            float(self.spring_stiffness),
            float(self.damper_coefficient),
            float(self.tire_stiffness),
            float(self.tire_damping),
            float(self.rattle_space),
            float(self.air_spring_height),
            float(self.gas_constant),
            float(self.effective_area),
            float(self.polytropic_index),
            float(self.gas_temperature),
            float(self.bellow_stiffness),
            float(self.gravity),
            1.0 if self.tire_liftoff else 0.0,
            1.0 if self.load_weight_change else 0.0,
        )


def paper_parameters() -> QuarterCarParameters:
    """Table 1 of the paper, with the documented choices for what it leaves out."""
    return QuarterCarParameters(bellow_stiffness=PAPER_BELLOW_STIFFNESS)
