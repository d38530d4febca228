"""Saturation-aware ESO + RBF + PPF backstepping: the paper's design (eqs. 24-67) made
to live with a real, limited valve (docs/controllers.md, "saturation_aware").

The chain of eqs. 28-46 is kept (funnel transform z1 of e1, virtual controls alpha1,
alpha2, the voltage of eq. 46, the RBF network of eqs. 64-67 on f1, the ESO of eq. 24)
with four changes:

* **comfort target**: e1 = x1 - z_ref, where z_ref is the body of a *reference car*
  on the measured wheel: ``m z_ref'' = -k_ref (z_ref - z_u) - c_sky z_ref' -
  (1 - beta) c_a (z_ref' - z_u')`` (``k_ref`` = ``stiffness_ratio`` x the car's
  springs: the coil spring and, with ``static_pressure``, the air spring's gas stiffness
  ``kappa p_0 A / z_as0``). Tracked exactly, the actuator force is the skyhook force
  ``-c_sky z_s' + beta c_a (z_s' - z_u')`` (plus the spring change), a force the valve
  can make; the paper's target ``x1 -> 0`` asks it to cancel the road at every frequency.
  z_ref starts at the measured body, so e1(0) = 0;
* **anti-windup** (command-filtered backstepping's compensating signals): with
  ``delta = sat(u) - u``, ``xi3' = -k3 xi3 + g delta``, ``xi2' = -k2 xi2 + xi3``, and
  eq. 46's coupling term ``-z2`` replaced by ``-(z2 - xi2)``. Then the compensated
  errors ``zbar2 = z2 - xi2``, ``zbar3 = z3 - xi3`` obey the unsaturated closed loop
  ``zbar2' = -z1 zeta - k2 zbar2 + zbar3``, ``zbar3' = -zbar2 - k3 zbar3`` whatever the
  valve does; the price of the saturation is ``xi2``, which enters e1's dynamics only as
  an extra velocity ``xi2``;
* **a funnel that widens** while that price is paid: ``rho = rho_ppf(t) + rho_w`` with
  ``rho_w' = -lambda_w rho_w + gamma_w |xi2|`` (gamma_w >= 1/kappa lets the bound move
  at least as fast as xi2 can push e1), and, as a hard guarantee at the samples, an
  outward reset ``rho_w <- |e1| / (guard kappa) - rho_ppf`` whenever ``|e1|`` reaches
  ``guard`` of the bound. When the valve stops saturating, xi2 decays at k2 and rho_w at
  lambda_w: the funnel returns to its prescribed shape. ``rho_w`` is recorded;
* **the valve known to the design**: the compression term f2 on the absolute pressure
  (``static_pressure``), the start-up rate ``phi`` capped so that the prescribed funnel's
  third derivative stays within the jerk the valve can give (``feasible_phi``), and
  the spool overlap (``dead_band``) inverted. The states x2 (``z_s_dot``) and x5
  (``A p_as / m``, a pressure sensor) are measured: estimated by the ESO from x1 alone
  they carry its derivative noise into eq. 46 (measured: 12-100 Hz content worth
  ~400 V RMS of demand on a class A road; docs/paper-notes.md). The ESO still runs on x1
  and its lumped disturbance x6 is used with weight ``x6_weight``;
* **the corner's load** (a vehicle of several corners only): a corner's quarter car
  misses the body's coupling to the other corners and the load a manoeuvre moves onto
  it (in a turn or under braking the springs hold a force that accelerates nothing), so
  its model acceleration ``x5 + f1`` is biased and the loop drives the valve to a limit
  and the body away. The bias ``d = xhat5 - x5`` (the ESO's acceleration state less the
  measured pressure's) is low-passed at ``load_bandwidth`` and added to f1. Off
  (``load_bandwidth`` = 0) on the quarter car, whose runs are unchanged;
* **no funnel on a corner of a body** (``funnel_on_several_corners`` = false): there
  e1 is partly the body's pitch and roll under a manoeuvre, which one corner cannot
  hold inside its own bound; riding the bound, the transform's slope multiplies k1 and
  its derivatives drive the valve to a limit, the windup and the widening grow without
  bound and the run stops (docs/paper-notes.md, "The realistic study on a whole car").
  The quarter car keeps it (``use_funnel``);
* **stiffer compensated errors on a body** (``k2_several_corners`` 5 and
  ``k3_several_corners`` 2.5 in place of ``k2``, ``k3``): the load acceleration lags a
  manoeuvre's load transfer, and at the quarter car's 0.88 and 0.32 the loop's spring
  on e1 (``1 + k2 k3``, 1.3 s^-2) let that lag carry a corner 10-20 cm from its
  reference, the valves pumping the unloaded corners (pitch 14 deg/g in braking).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from .._compiling import inlined
from ..vehicles.interface import CornerParameters
from ._force_law import damper_cancellation_field, static_pressure_field, static_pressure_for
from ._jets import jscale
from ._law import (
    DIAGNOSTICS,
    backstepping_demand,
    funnel_virtual_control,
    limit_voltage,
    nominal_f1,
    nominal_f1_rate,
    nominal_f2,
    nominal_g,
)
from .eso_backstepping import FunnelConfig
from .interface import Y, register_controller
from .network import NetworkSettings, rbf_step
from .observer import N_HELD, N_OBSERVER, ObserverSettings, observer_step
from .ppf import PrescribedPerformance, rho, rho_dot

N_HEAD = N_OBSERVER + N_HELD
# own states after the observer's: z_ref, z_ref', xi2, xi3, rho_w, the corner's load
# acceleration d; then the weights
ZR, ZRD, XI2, XI3, RW, LD = range(N_HEAD, N_HEAD + 6)
N_OWN = 6

LOAD_BANDWIDTH_PER_CORNER = 7.0
"""rad/s: the load acceleration's bandwidth on a vehicle of several corners, where a
corner's model misses the body's coupling and the manoeuvres' load transfer (chosen on
the full car's realistic grid: 4 and 5 rad/s, 10 and 20 rad/s each lose a run or pass
passive there; docs/paper-notes.md, "The realistic study on a whole car")."""

K2_PER_CORNER = 5.0
K3_PER_CORNER = 2.5
"""1/s: k2 and k3 on a vehicle of several corners (the defaults of
``k2_several_corners`` and ``k3_several_corners``; the quarter car keeps its 0.88 and
0.32). With z1 = e1 (no funnel) the loop leaves e1 the dynamics
``e1'' + k3 e1' + (1 + k2 k3) e1`` = the model's acceleration error: at 0.88 and 0.32 a
spring of 1.3 s^-2, which lets the load a manoeuvre moves (tracked by the load
acceleration with a lag) carry a corner's body 10-20 cm from its reference; at 5 and 2.5
13.5 s^-2 (docs/paper-notes.md, "The realistic study on a whole car": 3 and 1.5, and 8
and 4, were also run)."""


def _default_ppf() -> PrescribedPerformance:
    return PrescribedPerformance(rho_0=0.058, rho_inf=0.017, phi=1.5)


def gas_stiffness(plant: CornerParameters, static_pressure: float) -> float:
    """The closed air spring's stiffness ``kappa p_0 A / z_as0`` (N/m) at the static
    charge ``p_0`` (Pa; 0: the paper's gauge-pressure model, no gas stiffness)."""
    return plant.polytropic_index * static_pressure * plant.effective_area / plant.air_spring_height


def valve_jerk_authority(plant: CornerParameters, voltage_limit: float) -> float:
    """``g u_max`` at rest (m/s^3): the fastest change of x5 = A p / m the valve gives
    (eq. 23's g at x1 = x3 = 0 times the voltage limit; inf without a limit)."""
    g = (plant.polytropic_index * plant.gas_constant * plant.gas_temperature * plant.valve_gain) / (
        plant.sprung_mass * plant.air_spring_height
    )
    return g * voltage_limit


def phi_limit(ppf: PrescribedPerformance, jerk_authority: float, share: float) -> float:
    """The largest funnel rate ``phi`` (1/s) whose prescribed funnel's largest third
    derivative ``phi^3 (rho_0 - rho_inf)`` (eq. 16, at t = 0) is ``share`` of the valve's
    jerk authority (m/s^3): an error riding the bound can then be followed (inf without
    a limit)."""
    if not math.isfinite(jerk_authority):
        return math.inf
    return float((share * jerk_authority / (ppf.rho_0 - ppf.rho_inf)) ** (1.0 / 3.0))


def feasible_phi(ppf: PrescribedPerformance, jerk_authority: float, share: float) -> float:
    """The funnel's rate ``phi`` (1/s) capped at :func:`phi_limit`."""
    return min(ppf.phi, phi_limit(ppf, jerk_authority, share))


class SaturationAwareConfig(FunnelConfig):
    """ESO + RBF + PPF backstepping with a comfort target, anti-windup and a widening
    funnel (module docstring); defaults tuned on the real valve (docs/controllers.md)."""

    name: Literal["saturation_aware"] = "saturation_aware"
    measures: ClassVar[tuple[str, ...]] = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")
    margin_diagnostic: ClassVar[str | None] = "ppf_margin"

    k1: float = Field(990.0, gt=0.0, le=1.0e6, description="z1 gain (1/s)")
    k2: float = Field(
        0.88,
        gt=0.0,
        le=1.0e6,
        description="z2 gain on a quarter car (1/s); a vehicle of several corners uses "
        "k2_several_corners",
    )
    k3: float = Field(
        0.32,
        gt=0.0,
        le=1.0e6,
        description="z3 gain on a quarter car (1/s); a vehicle of several corners uses "
        "k3_several_corners",
    )
    ppf: PrescribedPerformance = Field(default_factory=_default_ppf)
    observer: ObserverSettings = Field(
        default_factory=lambda: ObserverSettings(observer_bandwidth=47.0)
    )
    network: NetworkSettings = Field(default_factory=NetworkSettings)
    sky_damping: float = Field(
        10400.0, ge=0.0, le=1.0e6, description="the reference car's skyhook damping c_sky (N s/m)"
    )
    damper_cancellation: float = damper_cancellation_field(1.0)
    stiffness_ratio: float = Field(
        0.84, gt=0.0, le=10.0, description="the reference car's springs / the car's (-)"
    )
    reference_coupling: float = Field(
        3.9,
        ge=0.0,
        le=1.0e4,
        description="w_c: the reference car is pulled towards the measured body with "
        "w_c^2 (z_s - z_ref) + 2 w_c (z_s' - z_ref') (rad/s; 0: an open-loop reference)",
    )
    static_pressure: float | None = static_pressure_field()
    x6_weight: float = Field(
        0.0, ge=0.0, le=1.0, description="weight of the ESO's lumped disturbance x6 in eq. 46 (-)"
    )
    z1_weight: float = Field(
        0.32,
        gt=0.0,
        le=1.0,
        description="lambda_1 of V = lambda_1 z1^2/2 + z2^2/2 + z3^2/2: the weight of the "
        "cross term z1 zeta in alpha2 (1: the paper's eq. 40)",
    )
    widening_gain: float = Field(
        0.16, ge=0.0, le=1.0e3, description="gamma_w: funnel widening per unit |xi2| (-)"
    )
    widening_decay: float = Field(
        6.6, gt=0.0, le=1.0e3, description="lambda_w: return rate of the widening (1/s)"
    )
    widening_guard: float = Field(
        0.8, gt=0.0, lt=1.0, description="fraction of the bound at which the funnel resets outward"
    )
    load_bandwidth: float | None = Field(
        None,
        ge=0.0,
        le=1.0e3,
        description="bandwidth of the corner's load acceleration d = xhat5 - x5 (the ESO's "
        "acceleration less the measured pressure's) added to f1 (rad/s; 0: none); unset: 0 "
        f"on one corner, {LOAD_BANDWIDTH_PER_CORNER:g} on a vehicle of several corners",
    )
    jerk_share: float = Field(
        0.5, gt=0.0, le=1.0, description="share of the valve's jerk authority the funnel may ask"
    )
    dead_band: float | None = Field(
        None,
        ge=0.0,
        lt=1.0,
        description="the valve's spool overlap the command inverts (-); unset: "
        "actuator.dead_band with actuator.model = 'valve', else 0",
    )
    full_scale_voltage: float | None = Field(
        None,
        gt=0.0,
        le=1.0e3,
        description="voltage of the full spool stroke (V); unset: the actuator's (10 V for "
        "the ideal one)",
    )
    # the ablations (docs/paper-notes.md, "What the paper's parts add"): each part of the
    # paper's design can be switched off; the defaults are the full design
    use_eso: bool = Field(
        True,
        description="the ESO (eq. 24) runs and its lumped disturbance x6 enters eq. 46 with "
        "x6_weight; false: the design without it (x6 = 0, the observer not run)",
    )
    use_network: bool = Field(
        True,
        description="the RBF network (eqs. 64-67) adds its estimate to f1; false: the design "
        "without it (f1 nominal, the weights held)",
    )
    use_funnel: bool = Field(
        True,
        description="the prescribed-performance funnel (eqs. 16-21, 28, 33) and its "
        "widening; false: the identity transform z1 = e1, alpha1 = -k1 e1 (no funnel to "
        "leave)",
    )
    k2_several_corners: float = Field(
        K2_PER_CORNER,
        gt=0.0,
        le=1.0e6,
        description="z2 gain at each corner of a vehicle of several corners, in place of k2 (1/s)",
    )
    k3_several_corners: float = Field(
        K3_PER_CORNER,
        gt=0.0,
        le=1.0e6,
        description="z3 gain at each corner of a vehicle of several corners, in place of k3 (1/s)",
    )
    funnel_on_several_corners: bool = Field(
        False,
        description="keep the funnel (with use_funnel) at each corner of a vehicle of "
        "several corners; false: the identity transform there, as use_funnel = false (a "
        "corner's error is partly the body's pitch and roll, which no corner holds alone; "
        "docs/paper-notes.md). The quarter car follows use_funnel alone",
    )

    parameter_names: ClassVar[tuple[str, ...]] = (
        *FunnelConfig.parameter_names,
        "k_ref", "c_sky", "c_ref", "w_c", "x6_weight", "z1_weight", "gamma_w", "lambda_w", "guard",
        "dead_band", "load_bandwidth",
        "full_scale_voltage", "use_eso", "use_network",
        "network",
    )  # fmt: skip
    diagnostics: ClassVar[tuple[str, ...]] = (
        *DIAGNOSTICS, "W_norm", "z_ref", "rho_w", "xi2", "xi3", "u_demand",
    )  # fmt: skip

    def measurements(self) -> tuple[str, ...]:
        """The body and wheel displacements and velocities, and the chamber pressure."""
        return type(self).measures or ()

    def parameters(
        self, plant: CornerParameters, sample_period: float, voltage_limit: float
    ) -> dict[str, Any]:
        """The law's (with the static pressure and the feasible phi), the observer's,
        the reference car's, the anti-windup and widening settings, the network."""
        plant = self.designed_corner(plant)
        phi = feasible_phi(self.ppf, valve_jerk_authority(plant, voltage_limit), self.jerk_share)
        k2, k3 = self.gains_for(plant)
        cfg = self.model_copy(
            update={"ppf": self.ppf.model_copy(update={"phi": phi}), "k2": k2, "k3": k3}
        )
        base = FunnelConfig.parameters(cfg, plant, sample_period, voltage_limit)
        p0 = static_pressure_for(self.static_pressure, plant)
        base["static_pressure"] = p0
        if not self.funnel_for(plant):
            base["use_ppf"] = 0.0
        dead_band, full_scale = plant.actuator.spool_overlap()
        springs = plant.spring_stiffness + gas_stiffness(plant, p0)
        return {
            **base,
            "k_ref": self.stiffness_ratio * springs,
            "c_sky": self.sky_damping,
            "c_ref": (1.0 - self.damper_cancellation) * plant.damper_coefficient,
            "w_c": self.reference_coupling,
            "x6_weight": self.x6_weight,
            "z1_weight": self.z1_weight,
            "gamma_w": self.widening_gain,
            "lambda_w": self.widening_decay,
            "guard": self.widening_guard,
            "dead_band": dead_band if self.dead_band is None else self.dead_band,
            "load_bandwidth": self.load_bandwidth_for(plant),
            "full_scale_voltage": (
                full_scale if self.full_scale_voltage is None else self.full_scale_voltage
            ),
            "use_eso": float(self.use_eso),
            "use_network": float(self.use_network),
            "network": self.network.pack(),
        }

    def load_bandwidth_for(self, plant: CornerParameters) -> float:
        """The load acceleration's bandwidth (rad/s) on ``plant``'s vehicle: the set one,
        else 0 on a quarter car and :data:`LOAD_BANDWIDTH_PER_CORNER` on a vehicle of
        several corners."""
        if self.load_bandwidth is not None:
            return self.load_bandwidth
        return LOAD_BANDWIDTH_PER_CORNER if plant.corner_count > 1 else 0.0

    def gains_for(self, plant: CornerParameters) -> tuple[float, float]:
        """``(k2, k3)`` (1/s) on ``plant``'s vehicle: ``k2``, ``k3`` on a quarter car,
        ``k2_several_corners``, ``k3_several_corners`` on a vehicle of several corners."""
        if plant.corner_count == 1:
            return self.k2, self.k3
        return self.k2_several_corners, self.k3_several_corners

    def funnel_for(self, plant: CornerParameters) -> bool:
        """Whether the prescribed-performance funnel runs on ``plant``'s vehicle:
        ``use_funnel`` on a quarter car; on a vehicle of several corners also
        ``funnel_on_several_corners``."""
        return self.use_funnel and (plant.corner_count == 1 or self.funnel_on_several_corners)

    def check_initial(self, y0: npt.NDArray[np.float64]) -> None:
        """e1(0) = 0 (the reference starts at the body): every start is inside."""

    def initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The observer's (eq. 24), z_ref(0) = z_s(0) at rest, no windup, no widening,
        the network's initial weights."""
        own = np.zeros(N_OWN)
        own[0] = y0[Y.z_s]
        return np.concatenate([super().initial_state(y0), own, self.network.initial_weights()])


P = SaturationAwareConfig.P
D = SaturationAwareConfig.D


@inlined
def reference_acceleration(
    zr: float,
    zrd: float,
    x1: float,
    x2: float,
    x3: float,
    x4: float,
    k_ref: float,
    c_sky: float,
    c_ref: float,
    w_c: float,
    m: float,
) -> float:
    """z_ref'' of the reference car (m/s^2): its springs ``k_ref`` (N/m) to the wheel
    ``x3``, its skyhook ``c_sky`` and its share ``c_ref`` of the damper (N s/m) to the
    wheel velocity ``x4``, mass ``m`` (kg), and the pull ``w_c`` (rad/s) towards the body
    ``(x1, x2)``."""
    own = -(k_ref * (zr - x3) + c_sky * zrd + c_ref * (zrd - x4)) / m
    return own + w_c * w_c * (x1 - zr) + 2.0 * w_c * (x2 - zrd)


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def saturation_aware_step(t, y, state, p, sample_period, diag):
    h = sample_period
    x1 = y[Y.z_s]
    x2 = y[Y.z_s_dot]
    x3 = y[Y.z_u]
    x4 = y[Y.z_u_dot]
    m = p[P.nominal_mass]
    x5 = p[P.effective_area] * y[Y.p_as] / m  # eq. (9), the nominal mass
    use_eso = p[P.use_eso] != 0.0
    x6 = p[P.x6_weight] * state[3] if use_eso else 0.0  # the ESO's lumped disturbance (eq. 24)
    f1 = nominal_f1(p, x1, x2, x3, x4)  # eq. (23)
    w_d = p[P.load_bandwidth]
    if w_d > 0.0:  # the corner's load acceleration, low-passed (docs/paper-notes.md)
        f1 += state[LD]
        if use_eso:
            dec_d = math.exp(-w_d * h)
            state[LD] = dec_d * state[LD] + (1.0 - dec_d) * (state[2] - x5)
    a = x5 + f1  # x2' of the nominal model
    # the reference car on the measured wheel (x4' = 0 over a sample), pulled towards
    # the measured body at w_c
    kr, cs, cr, wc = p[P.k_ref], p[P.c_sky], p[P.c_ref], p[P.w_c]
    zr, zrd = state[ZR], state[ZRD]
    zrdd = reference_acceleration(zr, zrd, x1, x2, x3, x4, kr, cs, cr, wc, m)
    zrddd = -(kr * (zrd - x4) + (cs + cr) * zrdd) / m + wc * wc * (x2 - zrd) + 2.0 * wc * (a - zrdd)
    e = (x1 - zr, x2 - zrd, a - zrdd)
    xi2, xi3 = state[XI2], state[XI3]
    rw = state[RW]
    rw_dot = 0.0
    if p[P.use_ppf] != 0.0:
        # the funnel: prescribed (eq. 16) plus the widening, reset outward at the guard
        r0 = rho(t, p[P.rho_0], p[P.rho_inf], p[P.phi])
        rd0 = rho_dot(t, p[P.rho_0], p[P.rho_inf], p[P.phi])
        kap = p[P.kappa_upper] if e[0] > 0.0 else p[P.kappa_lower]
        guard = p[P.guard]
        if abs(e[0]) > guard * kap * (r0[0] + rw):
            rw = abs(e[0]) / (guard * kap) - r0[0]
        lam = p[P.lambda_w]
        rw_dot = -lam * rw + p[P.gamma_w] * abs(xi2)
        r = (r0[0] + rw, r0[1] + rw_dot, r0[2] - lam * rw_dot)
        rd = (rd0[0] + rw_dot, rd0[1] - lam * rw_dot, rd0[2] + lam * lam * rw_dot)
        alpha1, z1zeta, status = funnel_virtual_control(e, r, rd, p, diag)  # eq. (33)
        if status != 0:
            return math.nan, status
    else:  # no funnel: z1 = e1, alpha1 = -k1 e1 (the transform's slope at e1 = 0)
        alpha1, z1zeta = jscale(-p[P.k1], e), e
        diag[D.e1] = e[0]
        diag[D.rho] = math.inf
        diag[D.ppf_lower] = -math.inf
        diag[D.ppf_upper] = math.inf
        diag[D.ppf_margin] = math.inf
        diag[D.z1] = e[0]
    z2 = e[1] - alpha1[0]  # eq. (29)
    # eq. (66)-(67): the network on X = [x1, x2, x3, x4] adds to the nominal f1
    net, net_dot, w_norm = 0.0, 0.0, 0.0
    if p[P.use_network] != 0.0:
        net, net_dot, w_norm = rbf_step(
            p[P.network :], state[N_HEAD + N_OWN :], (x1, x2, x3, x4), (x2, a, x4, 0.0), z2, h
        )
    f1_dot = nominal_f1_rate(p, x2, a, x4, 0.0)
    comp = f1 + net - zrdd
    comp_dot = f1_dot + net_dot - zrddd
    f2 = nominal_f2(p, x1, x2, x3, x4, x5)
    g = nominal_g(p, x1, x3)
    cross = jscale(p[P.z1_weight], z1zeta)  # lambda_1 z1 zeta (eq. 40 with V weighted)
    u = backstepping_demand(alpha1, cross, e[1], e[2], x5, x6, f2, g, comp, comp_dot, xi2, p, diag)
    u_sat = limit_voltage(u, p)
    # the compensating signals, exact over the sample (inputs held)
    k2, k3 = p[P.k2], p[P.k3]
    dec2, dec3 = math.exp(-k2 * h), math.exp(-k3 * h)
    state[XI2] = dec2 * xi2 + (1.0 - dec2) / k2 * xi3
    state[XI3] = dec3 * xi3 + (1.0 - dec3) / k3 * g * (u_sat - u)
    state[RW] = max(rw + h * rw_dot, 0.0)
    # the reference car: one RK4 step, the wheel and the body extrapolated
    hh = 0.5 * h
    x1m, x2m, x3m = x1 + hh * x2, x2 + hh * a, x3 + hh * x4
    x1e, x2e, x3e = x1 + h * x2, x2 + h * a, x3 + h * x4
    k1a, k1b = zrd, zrdd
    k2a = zrd + hh * k1b
    k2b = reference_acceleration(zr + hh * k1a, k2a, x1m, x2m, x3m, x4, kr, cs, cr, wc, m)
    k3a = zrd + hh * k2b
    k3b = reference_acceleration(zr + hh * k2a, k3a, x1m, x2m, x3m, x4, kr, cs, cr, wc, m)
    k4a = zrd + h * k3b
    k4b = reference_acceleration(zr + h * k3a, k4a, x1e, x2e, x3e, x4, kr, cs, cr, wc, m)
    state[ZR] = zr + h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    state[ZRD] = zrd + h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    if use_eso:
        observer_step(
            state, x1, x3, x4, u_sat, p[P.observer_bandwidth], p[P.first_order_hold], p, h
        )
    # the spool overlap inverted: the opening is u_sat / full scale outside the overlap
    db = p[P.dead_band]
    u_out = u_sat
    if db > 0.0 and u_sat != 0.0:
        u_out = math.copysign(db * p[P.full_scale_voltage], u_sat) + (1.0 - db) * u_sat
    diag[D.xhat1] = x1
    diag[D.xhat2] = x2
    diag[D.xhat5] = x5
    diag[D.xhat6] = x6
    diag[D.W_norm] = w_norm
    diag[D.z_ref] = zr
    diag[D.rho_w] = rw
    diag[D.xi2] = xi2
    diag[D.xi3] = xi3
    diag[D.u_demand] = u
    return u_out, 0


register_controller(SaturationAwareConfig, step=saturation_aware_step)
