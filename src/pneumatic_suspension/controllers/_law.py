"""The backstepping law the three model-based controllers share (paper section 3.3).

Written once, used by :mod:`.backstepping` (no funnel, measured states, nominal model),
:mod:`.eso_backstepping` (ESO estimates, eq. 40's model compensation) and
:mod:`.proposed` (ESO estimates, RBF-network compensation of eq. 66). They differ only in
what they feed it: which velocity, acceleration state and lumped disturbance they
know, and which term ``comp`` compensates ``f1`` in the virtual control alpha_2.

Steps (with e1 = x1, the reference being the static equilibrium):

* eq. (21)/(28): ``mu = e1/rho``, ``z1 = S^-1(mu)``, ``zeta = (dz1/dmu)/rho``
  (without a funnel: ``z1 = e1``, ``zeta = 1``, ``rho_dot/rho = 0``);
* eq. (33): ``alpha1 = x1 rho_dot/rho - k1 z1/zeta``;  eq. (29): ``z2 = v - alpha1``;
* eq. (40)/(66): ``alpha2c = -z1 zeta + alpha1_dot - comp``,
  ``alpha2 = alpha2c - k2 z2``;  eq. (35): ``z3 = x5 - alpha2``;
* eq. (46): ``u = [-f2 - z2 - x6 + alpha2c_dot - k3 z3] / g``.

``alpha1_dot`` and ``alpha2c_dot`` are exact derivatives along the path the law assumes:
it runs on jets along ``(x1, v, a)`` (eq. 41 with ``dx1/dt`` replaced by the velocity
``v`` the controller has, ``dv/dt = a``; the wheel moves with ``x3' = x4`` and, unless
``use_wheel_acceleration``, ``x4' = 0``, so the term ``c_a x4'/m`` that eq. 41 leaves out
is the main difference to the true time derivative along a run: docs/paper-notes.md).
By default (``full_alpha2_dot``) the feedforward is the whole
``d(alpha2)/dt = alpha2c_dot - k2 (a - alpha1_dot)``, as backstepping requires for
``z3' = x5' - alpha2'``; eq. 46 as printed feeds alpha2c_dot only (option off), which
diverges for light loads (docs/paper-notes.md).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..parameters import QuarterCarParameters
from ._base import ControllerConfig
from ._jets import Jet, jdiv, jmul, jscale, jsub
from .ppf import PrescribedPerformance, rho, rho_dot, transform

# -- parameter layout shared by the three controllers ---------------------------------
P_K1, P_K2, P_K3 = 0, 1, 2
P_USE_PPF, P_RHO0, P_RHO_INF, P_PHI, P_KL, P_KU, P_CONTINUE = 3, 4, 5, 6, 7, 8, 9
P_FULL_ALPHA2_DOT = 10
# nominal model the controller knows
P_MASS, P_KS, P_CA, P_KAPPA, P_RT, P_VALVE, P_Z0, P_AREA = 11, 12, 13, 14, 15, 16, 17, 18
P_USE_WHEEL_ACC, P_U_LIMIT = 19, 20
N_LAW_PARAMS = 21

# -- diagnostics layout shared by the three controllers -------------------------------
DIAGNOSTICS = (
    "e1",
    "rho",
    "ppf_lower",
    "ppf_upper",
    "ppf_margin",
    "ppf_violated",
    "z1",
    "z2",
    "z3",
    "alpha1",
    "alpha1_dot",
    "alpha2c",
    "alpha2c_dot",
    "alpha2",
    "xhat1",
    "xhat2",
    "xhat5",
    "xhat6",
    "compensation",
)
(
    D_E1,
    D_RHO,
    D_LOWER,
    D_UPPER,
    D_MARGIN,
    D_VIOLATED,
    D_Z1,
    D_Z2,
    D_Z3,
    D_ALPHA1,
    D_ALPHA1_DOT,
    D_ALPHA2C,
    D_ALPHA2C_DOT,
    D_ALPHA2,
    D_XHAT1,
    D_XHAT2,
    D_XHAT5,
    D_XHAT6,
    D_COMP,
) = range(len(DIAGNOSTICS))

STATUS_PPF = 1
STATUS_MESSAGES = {
    STATUS_PPF: "ppf: the tracking error e1 crossed the prescribed performance bound (eq. 17)",
}


def pack_law(
    *,
    gains: tuple[float, float, float],
    ppf: list[float] | None,
    full_alpha2_dot: bool,
    nominal_mass: float,
    spring_stiffness: float,
    damper_coefficient: float,
    polytropic_index: float,
    gas_constant: float,
    gas_temperature: float,
    valve_gain: float,
    air_spring_height: float,
    effective_area: float,
    use_wheel_acceleration: bool,
    voltage_limit: float,
) -> npt.NDArray[np.float64]:
    p = np.zeros(N_LAW_PARAMS)
    p[P_K1], p[P_K2], p[P_K3] = gains
    if ppf is not None:
        p[P_USE_PPF] = 1.0
        p[P_RHO0 : P_CONTINUE + 1] = ppf
    p[P_FULL_ALPHA2_DOT] = 1.0 if full_alpha2_dot else 0.0
    p[P_MASS] = nominal_mass
    p[P_KS] = spring_stiffness
    p[P_CA] = damper_coefficient
    p[P_KAPPA] = polytropic_index
    p[P_RT] = gas_constant * gas_temperature
    p[P_VALVE] = valve_gain
    p[P_Z0] = air_spring_height
    p[P_AREA] = effective_area
    p[P_USE_WHEEL_ACC] = 1.0 if use_wheel_acceleration else 0.0
    p[P_U_LIMIT] = voltage_limit
    return p


@njit(cache=True, inline="always")
def nominal_f1(p: npt.NDArray[np.float64], x1: float, x2: float, x3: float, x4: float) -> float:
    """f1 of eq. (23): the nominal suspension force per unit nominal mass (m/s^2)."""
    return -(p[P_KS] * (x1 - x3) + p[P_CA] * (x2 - x4)) / p[P_MASS]


@njit(cache=True, inline="always")
def nominal_f1_rate(
    p: npt.NDArray[np.float64], x1d: float, x2d: float, x4: float, x4d: float
) -> float:
    """d f1/dt for the time derivatives (x1d, x2d) of (x1, x2); x3' = x4, x4' = x4d."""
    return -(p[P_KS] * (x1d - x4) + p[P_CA] * (x2d - x4d)) / p[P_MASS]


@njit(cache=True, inline="always")
def nominal_f2(
    p: npt.NDArray[np.float64], x1: float, x2: float, x3: float, x4: float, x5: float
) -> float:
    """f2 of eq. (23): the adiabatic compression term of eq. (9) (m/s^3)."""
    return -p[P_KAPPA] / (p[P_Z0] + x1 - x3) * x5 * (x2 - x4)


@njit(cache=True, inline="always")
def nominal_g(p: npt.NDArray[np.float64], x1: float, x3: float) -> float:
    """g of eq. (23): the valve's input gain on x5 (m/s^3 per V)."""
    return p[P_KAPPA] * p[P_RT] * p[P_VALVE] / (p[P_MASS] * (p[P_Z0] + x1 - x3))


@njit(cache=True, inline="always")
def virtual_control(
    t: float,
    x1: float,
    v: float,
    a: float,
    p: npt.NDArray[np.float64],
    diag: npt.NDArray[np.float64],
) -> tuple[Jet, Jet, int]:
    """alpha1 of eq. (33) and z1*zeta, as jets along the path (x1, v, a); also writes
    the funnel diagnostics.

    ``x1``: measured body displacement (m); ``v``: the body velocity the controller has
    (m/s) and ``a`` its time derivative (m/s^2). Returns ``(alpha1, z1_zeta, status)``;
    status 1 when e1 left the funnel in "stop" mode. ``z2 = v - alpha1[0]`` (eq. 29).
    """
    x = (x1, v, a)
    k1 = p[P_K1]
    if p[P_USE_PPF] == 0.0:
        diag[D_E1] = x1
        diag[D_RHO] = math.inf
        diag[D_LOWER] = -math.inf
        diag[D_UPPER] = math.inf
        diag[D_MARGIN] = math.inf
        diag[D_Z1] = x1
        return jscale(-k1, x), x, 0
    kl = p[P_KL]
    ku = p[P_KU]
    r = rho(t, p[P_RHO0], p[P_RHO_INF], p[P_PHI])
    rd = rho_dot(t, p[P_RHO0], p[P_RHO_INF], p[P_PHI])
    margin = min(ku * r[0] - x1, x1 + kl * r[0])
    diag[D_E1] = x1
    diag[D_RHO] = r[0]
    diag[D_LOWER] = -kl * r[0]
    diag[D_UPPER] = ku * r[0]
    diag[D_MARGIN] = margin
    mu = jdiv(x, r)
    violated = 0.0
    if margin <= 0.0:
        if p[P_CONTINUE] == 0.0:
            return mu, mu, STATUS_PPF
        violated = 1.0
        # saturate just inside the funnel; the derivative along the bound is kept
        eps = 1.0e-6 * (kl + ku)
        mu = (min(max(mu[0], -kl + eps), ku - eps), mu[1], mu[2])
    diag[D_VIOLATED] = violated  # 1 at the samples where e1 is outside the funnel
    z1, dz1 = transform(mu, kl, ku)
    zeta = jdiv(dz1, r)  # eq. (28)
    alpha1 = jsub(jmul(x, jdiv(rd, r)), jscale(k1, jdiv(z1, zeta)))  # eq. (33)
    diag[D_Z1] = z1[0]
    return alpha1, jmul(z1, zeta), 0


@njit(cache=True, inline="always")
def backstepping_voltage(
    alpha1: Jet,
    z1zeta: Jet,
    v: float,
    a: float,
    x5: float,
    x6: float,
    f2: float,
    g: float,
    comp: float,
    comp_dot: float,
    p: npt.NDArray[np.float64],
    diag: npt.NDArray[np.float64],
) -> float:
    """Valve voltage of eq. (46), clipped to the valve's limit.

    Args:
        alpha1, z1zeta: from :func:`virtual_control`; v, a: as there; x5: the
        acceleration state A P/m (m/s^2); x6: the lumped pressure disturbance (m/s^3);
        f2, g: eq. (23) at the controller's states; comp, comp_dot: the compensation of
        f1 in alpha2 and its time derivative; p: the packed parameters; diag: written.
    """
    z2 = v - alpha1[0]  # eq. (29)
    alpha2c = -z1zeta[0] + alpha1[1] - comp  # eq. (40) / (66)
    alpha2 = alpha2c - p[P_K2] * z2
    alpha2c_dot = -z1zeta[1] + alpha1[2] - comp_dot  # eq. (41)
    ff = alpha2c_dot
    if p[P_FULL_ALPHA2_DOT] != 0.0:
        ff += -p[P_K2] * (a - alpha1[1])
    z3 = x5 - alpha2  # eq. (35)
    u = (-f2 - z2 - x6 + ff - p[P_K3] * z3) / g  # eq. (46)
    lim = p[P_U_LIMIT]
    u = min(max(u, -lim), lim)
    diag[D_Z2] = z2
    diag[D_Z3] = z3
    diag[D_ALPHA1] = alpha1[0]
    diag[D_ALPHA1_DOT] = alpha1[1]
    diag[D_ALPHA2C] = alpha2c
    diag[D_ALPHA2C_DOT] = alpha2c_dot
    diag[D_ALPHA2] = alpha2
    diag[D_COMP] = comp
    return u


class LawConfig(ControllerConfig):
    """Gains and options of the shared backstepping law (paper Table 2)."""

    k1: float = Field(100.0, gt=0.0, le=1.0e6, description="z1 gain (1/s)")
    k2: float = Field(20.0, gt=0.0, le=1.0e6, description="z2 gain (1/s)")
    k3: float = Field(5.0, gt=0.0, le=1.0e6, description="z3 gain (1/s)")
    full_alpha2_dot: bool = Field(
        True,
        description="feed forward d(alpha2)/dt in full; false: alpha2c_dot only, as eq. 46 "
        "is printed (diverges for light loads, see docs/paper-notes.md)",
    )
    use_wheel_acceleration: bool = Field(
        False,
        description="differentiate f1 through the measured wheel acceleration too "
        "(off, as eq. 41; on, it closes a fast loop through the unsprung mass)",
    )

    def law_params(
        self,
        plant: QuarterCarParameters,
        ppf: PrescribedPerformance | None,
        voltage_limit: float,
    ) -> npt.NDArray[np.float64]:
        """Pack the gains and the nominal model (no k_ap, nominal sprung mass)."""
        return pack_law(
            gains=(self.k1, self.k2, self.k3),
            ppf=None if ppf is None else ppf.pack(),
            full_alpha2_dot=self.full_alpha2_dot,
            nominal_mass=self.nominal_sprung_mass,
            spring_stiffness=plant.spring_stiffness,
            damper_coefficient=plant.damper_coefficient,
            polytropic_index=plant.polytropic_index,
            gas_constant=plant.gas_constant,
            gas_temperature=plant.gas_temperature,
            valve_gain=plant.valve_gain,
            air_spring_height=plant.air_spring_height,
            effective_area=plant.effective_area,
            use_wheel_acceleration=self.use_wheel_acceleration,
            voltage_limit=voltage_limit,
        )
