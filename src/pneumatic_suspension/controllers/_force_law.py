"""What skyhook, groundhook and hybrid share: a desired actuator force from the body
and wheel velocities, and the inner pressure loop that turns it into a valve voltage.

Force law (positive up on the body; the air spring pushes the body up and the wheel
down with ``F_a = A_as p_as``, eqs. 1, 4)::

    F_des = -c_body z_s_dot + c_wheel z_u_dot + beta c_a (z_s_dot - z_u_dot)

(``beta`` = ``damper_cancellation``: the actuator sits in parallel with the passive damper
c_a of the nominal plant and may cancel that fraction of its force, which otherwise
carries the wheel's motion into the body above the body's resonance; 0 is the textbook
law on top of the passive car)

skyhook: ``c_body = c_sky``, ``c_wheel = 0`` (a damper from the body to the sky);
groundhook: ``c_body = 0``, ``c_wheel = c_gnd`` (a damper from the wheel to the ground:
it pushes the wheel with ``-c_gnd z_u_dot``, and the air spring pushes the wheel with
``-F_a``, so ``F_a = +c_gnd z_u_dot``); hybrid: ``alpha`` times the one plus
``1 - alpha`` times the other.

Inner pressure loop: eq. (8) of the nominal plant,
``p_as' = kappa/h (R T k_v u / A_as - p_c (z_s_dot - z_u_dot))`` with the bellow height
``h = z_as0 + z_s - z_u`` (eq. 6) and the pressure the compression acts on
``p_c = p_as + static_pressure`` (the paper's model: ``static_pressure = 0``; an
absolute-pressure air spring charged to p_0 above the working point: ``p_0``; unset, the
corner's actuator's: the valve's static charge, 0 for the ideal one), solved for
the voltage that gives the rate

    p_as'  =  p_des' + k_p (p_des - p_as),     p_des = F_des / A_as,

i.e. ``u = A_as/(R T k_v) [ h/kappa (p_des' + k_p (p_des - p_as)) + p_c (z_s_dot - z_u_dot) ]``,
clipped to the voltage limit. ``p_des'`` is ``F_des'/A_as`` from the measured
accelerations when ``rate_feedforward`` is on, else 0. On the nominal plant the pressure
error then decays as ``exp(-k_p t)`` (while the valve is not saturated).
"""

from __future__ import annotations

from typing import Any, ClassVar

from numba import njit
from pydantic import Field

from .._compiling import inlined
from ..vehicles.interface import CornerParameters
from .interface import ControllerConfig, Y

PRESSURE_LOOP_PARAMETERS = (
    "pressure_gain",  # k_p (1/s)
    "rate_feedforward",  # 1/0
    "static_pressure",  # Pa
    "polytropic_index",  # kappa (-)
    "gas_rt",  # R T (J/kg)
    "valve_gain",  # k_v = sigma_pc q_as (kg/(s V))
    "air_spring_height",  # z_as0 (m)
    "effective_area",  # A_as (m^2)
    "voltage_limit",  # V
)


@inlined
def pressure_loop_voltage(
    p_des: float,
    p_des_dot: float,
    p_as: float,
    deflection: float,
    deflection_rate: float,
    k_p: float,
    static_pressure: float,
    kappa: float,
    gas_rt: float,
    valve_gain: float,
    height0: float,
    area: float,
) -> float:
    """The voltage (V, not clipped) that makes eq. (8) of the nominal plant give
    ``p_as' = p_des' + k_p (p_des - p_as)``.

    Pressures in Pa, rates in Pa/s, deflection ``z_s - z_u`` (m) and its rate (m/s).
    """
    height = height0 + deflection  # eq. (6)
    rate = p_des_dot + k_p * (p_des - p_as)
    inflow = height / kappa * rate + (p_as + static_pressure) * deflection_rate  # eq. (8)
    return area / (gas_rt * valve_gain) * inflow


def pressure_gain_field(default: float) -> Any:
    """The ``pressure_gain`` field (k_p, 1/s) with a law's own default."""
    return Field(default, gt=0.0, le=1.0e5, description="inner pressure-loop gain k_p (1/s)")


def damper_cancellation_field(default: float) -> Any:
    """The ``damper_cancellation`` field (beta, in [0, 1]) with a law's own default."""
    return Field(
        default,
        ge=0.0,
        le=1.0,
        description="fraction beta of the passive damper's force c_a (z_s_dot - z_u_dot) "
        "the actuator cancels (-)",
    )


def static_pressure_field() -> Any:
    """The ``static_pressure`` field (Pa; unset: from the scenario's actuator, see
    :func:`static_pressure_for`) of the laws that invert eq. (8) of the nominal plant (the
    force laws' pressure loop, LQR)."""
    return Field(
        None,
        ge=0.0,
        le=1.0e7,
        description="pressure the compression term of eq. 8 adds to p_as (Pa): 0 for the "
        "paper's air spring; the static charge for an absolute-pressure one; unset: "
        "actuator.static_pressure with actuator.model = 'valve', else 0",
    )


def static_pressure_for(static_pressure: float | None, corner: CornerParameters) -> float:
    """The compression pressure p_0 (Pa) a law uses: ``static_pressure`` when given, else
    the corner's (``CornerParameters.static_pressure``: the static charge of a valve whose
    chamber works on the absolute pressure, eq. 8 with ``p_abs = p_0 + p_as``; 0 for the
    paper's ideal actuator)."""
    if static_pressure is not None:
        return float(static_pressure)
    return float(corner.static_pressure)


class ForceLawConfig(ControllerConfig):
    """A velocity-feedback force law with the inner pressure loop (module docstring)."""

    pressure_gain: float = pressure_gain_field(150.0)
    rate_feedforward: bool = Field(
        True,
        description="feed the rate p_des' forward (from the measured accelerations); "
        "off: the loop follows p_des through k_p alone",
    )
    damper_cancellation: float = damper_cancellation_field(0.0)
    static_pressure: float | None = static_pressure_field()

    measures: ClassVar[tuple[str, ...]] = (
        "z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_u_ddot", "z_s_ddot",
    )  # fmt: skip
    parameter_names: ClassVar[tuple[str, ...]] = ("c_body", "c_wheel", *PRESSURE_LOOP_PARAMETERS)
    diagnostics: ClassVar[tuple[str, ...]] = ("F_des", "p_des", "u_demand")

    def measurements(self) -> tuple[str, ...]:
        """The states the law and the loop read; the accelerations for the feedforward."""
        base = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")
        return (*base, "z_u_ddot", "z_s_ddot") if self.rate_feedforward else base

    def damping(self) -> tuple[float, float]:
        """``(c_body, c_wheel)`` of the force law (N s/m), without the damper
        cancellation (``parameters`` packs ``c_body - beta c_a``, ``c_wheel - beta c_a``)."""
        raise NotImplementedError

    def parameters(
        self, plant: CornerParameters, sample_period: float, voltage_limit: float
    ) -> dict[str, Any]:
        c_body, c_wheel = self.damping()
        c_cancel = self.damper_cancellation * plant.damper_coefficient
        return {
            "c_body": c_body - c_cancel,
            "c_wheel": c_wheel - c_cancel,
            "pressure_gain": self.pressure_gain,
            "rate_feedforward": 1.0 if self.rate_feedforward else 0.0,
            "static_pressure": static_pressure_for(self.static_pressure, plant),
            "polytropic_index": plant.polytropic_index,
            "gas_rt": plant.gas_constant * plant.gas_temperature,
            "valve_gain": plant.valve_gain,
            "air_spring_height": plant.air_spring_height,
            "effective_area": plant.effective_area,
            "voltage_limit": voltage_limit,
        }


P = ForceLawConfig.P
D = ForceLawConfig.D


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def force_law_step(t, y, state, p, sample_period, diag):
    zs_dot = y[Y.z_s_dot]
    zu_dot = y[Y.z_u_dot]
    f_des = -p[P.c_body] * zs_dot + p[P.c_wheel] * zu_dot
    f_des_dot = 0.0
    if p[P.rate_feedforward] != 0.0:
        f_des_dot = -p[P.c_body] * y[Y.z_s_ddot] + p[P.c_wheel] * y[Y.z_u_ddot]
    area = p[P.effective_area]
    u = pressure_loop_voltage(
        f_des / area, f_des_dot / area, y[Y.p_as], y[Y.z_s] - y[Y.z_u], zs_dot - zu_dot,
        p[P.pressure_gain], p[P.static_pressure], p[P.polytropic_index], p[P.gas_rt],
        p[P.valve_gain], p[P.air_spring_height], area,
    )  # fmt: skip
    diag[D.F_des] = f_des
    diag[D.p_des] = f_des / area
    diag[D.u_demand] = u
    lim = p[P.voltage_limit]
    return min(max(u, -lim), lim), 0
