"""The backstepping law the model-based controllers share (paper section 3.3).

Written once, used by :mod:`.backstepping` (no funnel, measured states, nominal model),
:mod:`.eso_backstepping` (ESO estimates, eq. 40's model compensation),
:mod:`.proposed` (ESO estimates, RBF-network compensation of eq. 66) and
:mod:`.saturation_aware` (the same chain with a reference car, anti-windup and a
widening funnel). They differ only in what they feed it: which velocity, acceleration
state and lumped disturbance they know, and which term ``comp`` compensates ``f1`` in
the virtual control alpha_2.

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
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from pydantic import Field

from .._compiling import inlined
from ..vehicles.interface import CornerParameters
from ._jets import Jet, jdiv, jmul, jscale, jsub
from .interface import ControllerConfig, layout
from .ppf import PrescribedPerformance, rho, rho_dot, transform

# -- parameter layout shared by the backstepping laws (offsets generated) --------------
LAW_PARAMETERS = (
    "k1", "k2", "k3",  # gains (1/s)
    # the funnel (use_ppf 1/0, then eq. 16-17's parameters, on_violation continue 1/0)
    "use_ppf", "rho_0", "rho_inf", "phi", "kappa_lower", "kappa_upper", "ppf_continue",
    "full_alpha2_dot",  # 1/0
    # the nominal model the controller knows (kg, N/m, N s/m, -, J/kg, kg/(s V), m, m^2)
    "nominal_mass", "spring_stiffness", "damper_coefficient", "polytropic_index", "gas_rt",
    "valve_gain", "air_spring_height", "effective_area",
    "use_wheel_acceleration",  # 1/0
    "voltage_limit",  # V
    "static_pressure",  # Pa: what the compression term of eq. 9 adds to p_as (0: the paper)
)  # fmt: skip
P = layout(LAW_PARAMETERS, "LawParams")
"""Offsets of the law's parameters; every law controller's layout starts with them."""

# -- diagnostics layout shared by the backstepping laws ------------------------------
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
D = layout(DIAGNOSTICS, "LawDiagnostics")

STATUS_PPF = 1
STATUS_MESSAGES = {
    STATUS_PPF: "ppf: the tracking error e1 crossed the prescribed performance bound (eq. 17)",
}


def law_values(
    *,
    gains: tuple[float, float, float],
    ppf: PrescribedPerformance | None,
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
    static_pressure: float = 0.0,
) -> dict[str, float]:
    """The values of :data:`LAW_PARAMETERS`, in order (no funnel: ``ppf = None``)."""
    k1, k2, k3 = gains
    return {
        "k1": k1,
        "k2": k2,
        "k3": k3,
        "use_ppf": 0.0 if ppf is None else 1.0,
        "rho_0": 0.0 if ppf is None else ppf.rho_0,
        "rho_inf": 0.0 if ppf is None else ppf.rho_inf,
        "phi": 0.0 if ppf is None else ppf.phi,
        "kappa_lower": 0.0 if ppf is None else ppf.kappa_lower,
        "kappa_upper": 0.0 if ppf is None else ppf.kappa_upper,
        "ppf_continue": 1.0 if ppf is not None and ppf.on_violation == "continue" else 0.0,
        "full_alpha2_dot": 1.0 if full_alpha2_dot else 0.0,
        "nominal_mass": nominal_mass,
        "spring_stiffness": spring_stiffness,
        "damper_coefficient": damper_coefficient,
        "polytropic_index": polytropic_index,
        "gas_rt": gas_constant * gas_temperature,
        "valve_gain": valve_gain,
        "air_spring_height": air_spring_height,
        "effective_area": effective_area,
        "use_wheel_acceleration": 1.0 if use_wheel_acceleration else 0.0,
        "voltage_limit": voltage_limit,
        "static_pressure": static_pressure,
    }


def pack_law(**kwargs: Any) -> npt.NDArray[np.float64]:
    """:func:`law_values` packed as an array in the order of :data:`P`."""
    values = law_values(**kwargs)
    return np.array([float(values[n]) for n in LAW_PARAMETERS])


@inlined
def nominal_f1(p: npt.NDArray[np.float64], x1: float, x2: float, x3: float, x4: float) -> float:
    """f1 of eq. (23): the nominal suspension force per unit nominal mass (m/s^2)."""
    ks, ca = p[P.spring_stiffness], p[P.damper_coefficient]
    return -(ks * (x1 - x3) + ca * (x2 - x4)) / p[P.nominal_mass]


@inlined
def nominal_f1_rate(
    p: npt.NDArray[np.float64], x1d: float, x2d: float, x4: float, x4d: float
) -> float:
    """d f1/dt for the time derivatives (x1d, x2d) of (x1, x2); x3' = x4, x4' = x4d."""
    ks, ca = p[P.spring_stiffness], p[P.damper_coefficient]
    return -(ks * (x1d - x4) + ca * (x2d - x4d)) / p[P.nominal_mass]


@inlined
def nominal_f2(
    p: npt.NDArray[np.float64], x1: float, x2: float, x3: float, x4: float, x5: float
) -> float:
    """f2 of eq. (23): the adiabatic compression term of eq. (9) (m/s^3).

    The compression acts on ``p_as + static_pressure``: ``x5 + A p_0 / m`` (the paper's
    air spring: ``p_0 = 0``, f2 exactly as eq. 23; an absolute-pressure one charged to
    ``p_0``: its gas stiffness ``kappa p_0 A^2 / V``)."""
    x5c = x5 + p[P.effective_area] * p[P.static_pressure] / p[P.nominal_mass]
    return -p[P.polytropic_index] / (p[P.air_spring_height] + x1 - x3) * x5c * (x2 - x4)


@inlined
def nominal_g(p: npt.NDArray[np.float64], x1: float, x3: float) -> float:
    """g of eq. (23): the valve's input gain on x5 (m/s^3 per V)."""
    kappa, rt, valve = p[P.polytropic_index], p[P.gas_rt], p[P.valve_gain]
    return kappa * rt * valve / (p[P.nominal_mass] * (p[P.air_spring_height] + x1 - x3))


@inlined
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
    k1 = p[P.k1]
    if p[P.use_ppf] == 0.0:
        diag[D.e1] = x1
        diag[D.rho] = math.inf
        diag[D.ppf_lower] = -math.inf
        diag[D.ppf_upper] = math.inf
        diag[D.ppf_margin] = math.inf
        diag[D.z1] = x1
        return jscale(-k1, x), x, 0
    r = rho(t, p[P.rho_0], p[P.rho_inf], p[P.phi])
    rd = rho_dot(t, p[P.rho_0], p[P.rho_inf], p[P.phi])
    return funnel_virtual_control(x, r, rd, p, diag)


@inlined
def funnel_virtual_control(
    x: Jet, r: Jet, rd: Jet, p: npt.NDArray[np.float64], diag: npt.NDArray[np.float64]
) -> tuple[Jet, Jet, int]:
    """alpha1 of eq. (33) and z1*zeta for the tracking error ``x = (e1, e1', e1'')`` in a
    funnel of half-width ``r = (rho, rho', rho'')`` with ``rd`` its time derivative
    (eq. 16-17's shape for :func:`virtual_control`; a widened one for a controller that
    adapts it); writes the funnel diagnostics. Status as :func:`virtual_control`."""
    x1 = x[0]
    k1 = p[P.k1]
    kl = p[P.kappa_lower]
    ku = p[P.kappa_upper]
    margin = min(ku * r[0] - x1, x1 + kl * r[0])
    diag[D.e1] = x1
    diag[D.rho] = r[0]
    diag[D.ppf_lower] = -kl * r[0]
    diag[D.ppf_upper] = ku * r[0]
    diag[D.ppf_margin] = margin
    mu = jdiv(x, r)
    violated = 0.0
    if margin <= 0.0:
        if p[P.ppf_continue] == 0.0:
            return mu, mu, STATUS_PPF
        violated = 1.0
        # saturate just inside the funnel; the derivative along the bound is kept
        eps = 1.0e-6 * (kl + ku)
        mu = (min(max(mu[0], -kl + eps), ku - eps), mu[1], mu[2])
    diag[D.ppf_violated] = violated  # 1 at the samples where e1 is outside the funnel
    z1, dz1 = transform(mu, kl, ku)
    zeta = jdiv(dz1, r)  # eq. (28)
    alpha1 = jsub(jmul(x, jdiv(rd, r)), jscale(k1, jdiv(z1, zeta)))  # eq. (33)
    diag[D.z1] = z1[0]
    return alpha1, jmul(z1, zeta), 0


@inlined
def limit_voltage(u: float, p: npt.NDArray[np.float64]) -> float:
    """``u`` (V) clipped to the valve's limit ``p[P.voltage_limit]`` (inf: none)."""
    lim = p[P.voltage_limit]
    return min(max(u, -lim), lim)


@inlined
def backstepping_demand(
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
    xi: float,
    p: npt.NDArray[np.float64],
    diag: npt.NDArray[np.float64],
) -> float:
    """The valve voltage of eq. (46) before the valve's limit (V), with the coupling term
    ``-z2`` replaced by the compensated ``-(z2 - xi)``.

    Args:
        alpha1, z1zeta: from :func:`virtual_control`; v, a: as there; x5: the
        acceleration state A P/m (m/s^2); x6: the lumped pressure disturbance (m/s^3);
        f2, g: eq. (23) at the controller's states; comp, comp_dot: the compensation of
        f1 in alpha2 and its time derivative; xi: an anti-windup state in z2's units
        (m/s; 0: eq. 46 as it is); p: the packed parameters; diag: written.
    """
    z2 = v - alpha1[0]  # eq. (29)
    alpha2c = -z1zeta[0] + alpha1[1] - comp  # eq. (40) / (66)
    alpha2 = alpha2c - p[P.k2] * z2
    alpha2c_dot = -z1zeta[1] + alpha1[2] - comp_dot  # eq. (41)
    ff = alpha2c_dot
    if p[P.full_alpha2_dot] != 0.0:
        ff += -p[P.k2] * (a - alpha1[1])
    z3 = x5 - alpha2  # eq. (35)
    u = (-f2 - (z2 - xi) - x6 + ff - p[P.k3] * z3) / g  # eq. (46)
    diag[D.z2] = z2
    diag[D.z3] = z3
    diag[D.alpha1] = alpha1[0]
    diag[D.alpha1_dot] = alpha1[1]
    diag[D.alpha2c] = alpha2c
    diag[D.alpha2c_dot] = alpha2c_dot
    diag[D.alpha2] = alpha2
    diag[D.compensation] = comp
    return u


#: The states ``(x1, x2, x3, x4, x5, x6)`` a law controller has, measured or estimated
#: (m, m/s, m, m/s, m/s^2, m/s^3; x6: the lumped pressure disturbance, 0 without observer).
LawStates = tuple[float, float, float, float, float, float]


@inlined
def law_voltage(
    alpha1: Jet,
    z1zeta: Jet,
    x: LawStates,
    a: float,
    comp: float,
    comp_dot: float,
    p: npt.NDArray[np.float64],
    diag: npt.NDArray[np.float64],
) -> float:
    """Eq. (46) at the states ``x`` the controller has: f2 and g of eq. (23) there, the
    voltage of :func:`backstepping_demand`, clipped (``a``: the time derivative of x2 the law
    assumes, m/s^2; ``comp``, ``comp_dot``: as there), and the diagnostics xhat1, xhat2,
    xhat5, xhat6 (the states used)."""
    x1, x2, x3, x4, x5, x6 = x
    f2 = nominal_f2(p, x1, x2, x3, x4, x5)
    g = nominal_g(p, x1, x3)
    u = backstepping_demand(alpha1, z1zeta, x2, a, x5, x6, f2, g, comp, comp_dot, 0.0, p, diag)
    u = limit_voltage(u, p)
    diag[D.xhat1] = x1
    diag[D.xhat2] = x2
    diag[D.xhat5] = x5
    diag[D.xhat6] = x6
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

    parameter_names: ClassVar[tuple[str, ...]] = LAW_PARAMETERS
    diagnostics: ClassVar[tuple[str, ...]] = DIAGNOSTICS
    status_messages: ClassVar[dict[int, str]] = STATUS_MESSAGES
    status_diagnostics: ClassVar[tuple[str, ...]] = ("e1", "ppf_lower", "ppf_upper", "ppf_margin")

    def funnel(self) -> PrescribedPerformance | None:
        """The prescribed-performance funnel the law keeps e1 in (None: no funnel)."""
        return None

    def parameters(
        self, plant: CornerParameters, sample_period: float, voltage_limit: float
    ) -> dict[str, Any]:
        """The gains and the nominal model (no k_ap, nominal sprung mass)."""
        return law_values(
            gains=(self.k1, self.k2, self.k3),
            ppf=self.funnel(),
            full_alpha2_dot=self.full_alpha2_dot,
            nominal_mass=plant.sprung_mass,  # the corner's share of the nominal mass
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
