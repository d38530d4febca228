"""The compiled control law against the paper's equations, written out independently.

Every expected value here is computed in plain Python from the paper's formulas
(section 3.1-3.4): the funnel rho (eq. 16), the transformation z1 (eq. 21) and zeta
(eq. 28), the virtual control alpha1 (eq. 33), alpha2 = alpha2c + alpha2u (eq. 40, with
the network of eq. 66 in place of f1-hat for the proposed controller), the voltage u
(eq. 46), the observer's rates (eq. 24), the Gaussian nodes (eq. 65) and the adaptive
law (eq. 67) - never by calling the project's helper for the quantity under test.
The time derivatives of alpha1 and z1*zeta are differentiated by hand (chain rule along
the path ``x1' = v``, ``v' = a`` the law uses, docs/paper-notes.md "Exact virtual-control
derivatives"). The project's documented departures are taken as documented:

* eq. 46 feeds forward the whole ``d(alpha2)/dt = alpha2c_dot - k2 (v' - alpha1_dot)``
  by default (``full_alpha2_dot``), alpha2c_dot only as printed when the option is off;
* the network approximates f1 itself (eqs. 66, 67, 70; eq. 63 prints it negated), so
  ``alpha2 = -z1 zeta + alpha1_dot - W^T S(X) - k2 z2`` and
  ``W' = Lambda (S(X) z2 - delta W)`` with the sign printed in eq. 67;
* between samples the weights follow eq. 67 exactly with S and z2 held (zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pytest

from pneumatic_suspension import Y, paper_scenario, simulate
from pneumatic_suspension.controllers import CompiledController, PrescribedPerformance
from pneumatic_suspension.controllers._law import (
    DIAGNOSTICS,
    backstepping_demand,
    limit_voltage,
    pack_law,
    virtual_control,
)
from pneumatic_suspension.controllers._law import D as LAW_D
from pneumatic_suspension.controllers._law import P as LAW_P
from pneumatic_suspension.controllers.network import NetworkSettings, rbf_step, rbf_weight_rate
from pneumatic_suspension.controllers.observer import N_HELD, N_OBSERVER
from pneumatic_suspension.controllers.ppf import transform
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.scenario import Scenario
from pneumatic_suspension.simulator import build_model, initial_measurement

Floats = npt.NDArray[np.float64]
Jet3 = tuple[float, float, float]
X4 = tuple[float, float, float, float]

# -- an asymmetric funnel and distinct gains, so that a swapped kappa or gain shows ------


@dataclass(frozen=True)
class Funnel:
    rho_0: float = 0.058
    rho_inf: float = 0.0029
    phi: float = 1.5
    kappa_lower: float = 0.8
    kappa_upper: float = 0.9


FUNNEL = Funnel()
K1, K2, K3 = 37.0, 11.0, 4.0
PLANT = {  # Table 1 and the project's valve gain (docs/paper-notes.md)
    "m": 550.0,
    "ks": 16000.0,
    "ca": 2300.0,
    "kappa": 1.4,
    "RT": 287.5 * 293.15,
    "valve": 2.0e-3,
    "z0": 0.18,
    "area": 0.0047,
}
UPDATES = {
    "controller.k1": K1,
    "controller.k2": K2,
    "controller.k3": K3,
    "controller.ppf.kappa_lower": FUNNEL.kappa_lower,
    "controller.ppf.kappa_upper": FUNNEL.kappa_upper,
}
WIDE = {"controller.network.width": 0.8}  # wide nodes: activations are not negligible


def corner_controller(sc: Scenario) -> CompiledController:
    """The controller the simulator builds for the quarter car's one corner."""
    return compile_controller(sc, initial_measurement(sc, build_model(sc))).compiled[0]


def law_vector(*, full_alpha2_dot: bool = True, ppf: bool = True) -> Floats:
    f = FUNNEL
    return pack_law(
        gains=(K1, K2, K3),
        ppf=PrescribedPerformance(
            rho_0=f.rho_0,
            rho_inf=f.rho_inf,
            phi=f.phi,
            kappa_lower=f.kappa_lower,
            kappa_upper=f.kappa_upper,
        )
        if ppf
        else None,
        full_alpha2_dot=full_alpha2_dot,
        nominal_mass=PLANT["m"],
        spring_stiffness=PLANT["ks"],
        damper_coefficient=PLANT["ca"],
        polytropic_index=PLANT["kappa"],
        gas_constant=287.5,
        gas_temperature=293.15,
        valve_gain=PLANT["valve"],
        air_spring_height=PLANT["z0"],
        effective_area=PLANT["area"],
        use_wheel_acceleration=False,
        voltage_limit=math.inf,
    )


def diag_vector() -> Floats:
    return np.zeros(len(DIAGNOSTICS) + 1)


def assert_close(got: float, want: float, scale: float = 0.0, rel: float = 1e-9) -> None:
    """|got - want| <= rel * max(|want|, scale): ``scale`` is the size of the terms
    summed into ``want`` (a cancellation must not demand more than rel of them)."""
    tol = rel * max(abs(want), scale)
    assert abs(got - want) <= tol, f"got {got!r}, want {want!r}, diff {got - want:.3g} > {tol:.3g}"


# == the paper's formulas, in plain Python =============================================


def rho_of(t: float, f: Funnel = FUNNEL) -> tuple[float, float, float, float]:
    """eq. (16) rho(t) = (rho_0 - rho_inf) e^(-phi t) + rho_inf and rho', rho'', rho'''."""
    e = (f.rho_0 - f.rho_inf) * math.exp(-f.phi * t)
    return e + f.rho_inf, -f.phi * e, f.phi**2 * e, -(f.phi**3) * e


@dataclass(frozen=True)
class LawReference:
    mu: float
    z1: Jet3  # eq. (21) and its time derivatives
    dz1_dmu: Jet3  # (1/2)(1/(mu + kl) + 1/(ku - mu)) and its time derivatives
    zeta: float  # eq. (28)
    z1_zeta: Jet3  # z1 * zeta and its time derivatives
    alpha1: Jet3  # eq. (33) and its time derivatives


def law_reference(t: float, x1: float, v: float, a: float, k1: float = K1) -> LawReference:
    """z1, zeta, alpha1 and their derivatives along x1' = v, v' = a (eqs. 21, 28, 33)."""
    kl, ku = FUNNEL.kappa_lower, FUNNEL.kappa_upper
    r0, r1, r2, r3 = rho_of(t)
    mu = x1 / r0
    lo, up = mu + kl, ku - mu
    z = 0.5 * math.log((mu + kl) / (ku - mu))  # eq. (21)
    zeta = (1.0 / (mu + kl) - 1.0 / (mu - ku)) / (2.0 * r0)  # eq. (28), as printed
    # D = dz1/dmu = rho zeta and its mu-derivatives
    dd = 0.5 * (1.0 / lo + 1.0 / up)
    dd1 = 0.5 * (-1.0 / lo**2 + 1.0 / up**2)
    dd2 = 1.0 / lo**3 + 1.0 / up**3
    # mu = x1/rho along the path
    q = r1 / r0  # rho'/rho
    q1 = r2 / r0 - q * q
    q2 = r3 / r0 - r2 * r1 / r0**2 - 2.0 * q * q1
    mu1 = (v - x1 * q) / r0
    mu2 = (a - v * q - x1 * q1) / r0 - (v - x1 * q) * r1 / r0**2
    z1 = (z, dd * mu1, dd1 * mu1**2 + dd * mu2)
    dz1 = (dd, dd1 * mu1, dd2 * mu1**2 + dd1 * mu2)
    # z1 zeta = H(mu)/rho with H = z D
    hh = z * dd
    hh1 = dd * dd + z * dd1
    hh2 = 3.0 * dd * dd1 + z * dd2
    z1_zeta = (
        z * zeta,
        hh1 * mu1 / r0 - hh * r1 / r0**2,
        hh2 * mu1**2 / r0
        + hh1 * mu2 / r0
        - 2.0 * hh1 * mu1 * r1 / r0**2
        - hh * r2 / r0**2
        + 2.0 * hh * r1**2 / r0**3,
    )
    # eq. (33): alpha1 = x1 rho'/rho - k1 z1/zeta = x1 q - k1 rho G(mu), G = z/D
    gg = z / dd
    gg1 = 1.0 - z * dd1 / dd**2
    gg2 = -(dd1 / dd + z * dd2 / dd**2 - 2.0 * z * dd1**2 / dd**3)
    alpha1 = (
        x1 * r1 / r0 - k1 * z / zeta,
        v * q + x1 * q1 - k1 * (r1 * gg + gg1 * (v - x1 * q)),
        a * q
        + 2.0 * v * q1
        + x1 * q2
        - k1 * (r2 * gg + r1 * gg1 * mu1 + gg2 * mu1 * (v - x1 * q) + gg1 * (a - v * q - x1 * q1)),
    )
    return LawReference(mu, z1, dz1, zeta, z1_zeta, alpha1)


def f1_of(x1: float, x2: float, x3: float, x4: float) -> float:
    """f1 of eq. (23) with the nominal mass."""
    return (-PLANT["ks"] * (x1 - x3) - PLANT["ca"] * (x2 - x4)) / PLANT["m"]


def f2_of(x1: float, x2: float, x3: float, x4: float, x5: float) -> float:
    """f2 of eq. (23)."""
    return -PLANT["kappa"] / (PLANT["z0"] + x1 - x3) * x5 * (x2 - x4)


def g_of(x1: float, x3: float) -> float:
    """g of eq. (23)."""
    return PLANT["kappa"] * PLANT["RT"] * PLANT["valve"] / (PLANT["m"] * (PLANT["z0"] + x1 - x3))


def voltage_eq46(
    *,
    f2: float,
    xhat2: float,
    xhat5: float,
    xhat6: float,
    g: float,
    alpha1: Jet3,
    z1_zeta: Jet3,
    comp: float,
    comp_dot: float,
    xhat2_dot: float,
    full: bool = True,
) -> tuple[float, dict[str, float], float]:
    """eq. (40)/(66), (41), (46) with the departure full_alpha2_dot. Returns u, the
    intermediate values and the size of the terms summed into g u (for tolerances)."""
    alpha2c = -z1_zeta[0] + alpha1[1] - comp  # eq. (40) (comp = f1-hat) / (66) (W^T S)
    alpha2u = -K2 * (xhat2 - alpha1[0])  # eq. (40)
    alpha2 = alpha2c + alpha2u
    alpha2c_dot = -z1_zeta[1] + alpha1[2] - comp_dot  # eq. (41), the exact derivative
    alpha2u_dot = -K2 * (xhat2_dot - alpha1[1])  # the departure (docs/paper-notes.md)
    feedforward = alpha2c_dot + (alpha2u_dot if full else 0.0)
    terms = (-f2, -(xhat2 - alpha1[0]), -xhat6, feedforward, -K3 * (xhat5 - alpha2))
    u = sum(terms) / g  # eq. (46)
    scale = (
        sum(abs(x) for x in terms)
        + abs(z1_zeta[1])
        + abs(alpha1[2])
        + abs(comp_dot)
        + K3 * (abs(xhat5) + abs(alpha2c) + abs(alpha2u))
    ) / g
    size = abs(z1_zeta[0]) + abs(alpha1[1]) + abs(comp) + K2 * (abs(xhat2) + abs(alpha1[0]))
    values = {
        "z2": xhat2 - alpha1[0],  # eq. (29)
        "z3": xhat5 - alpha2,  # eq. (35)
        "alpha1": alpha1[0],
        "alpha1_dot": alpha1[1],
        "alpha2c": alpha2c,
        "alpha2c_dot": alpha2c_dot,
        "alpha2": alpha2,
        "size": size + abs(xhat5) + abs(z1_zeta[1]) + abs(alpha1[2]) + abs(comp_dot),
    }
    return u, values, scale


def centres_of(net: NetworkSettings) -> list[float]:
    """c_i = c_min + i (c_max - c_min)/(n - 1), the same in each input (paper-notes)."""
    n = net.n_nodes
    return [net.centre_min + i * (net.centre_max - net.centre_min) / (n - 1) for i in range(n)]


def gaussian(x: tuple[float, ...], c: float, sigma: float) -> float:
    """eq. (65): S_i(X) = exp(-||X - c_i||^2 / sigma^2), c_i = c [1, 1, 1, 1]."""
    return math.exp(-sum((xj - c) ** 2 for xj in x) / sigma**2)


def gaussian_rate(x: tuple[float, ...], x_dot: tuple[float, ...], c: float, sigma: float) -> float:
    """d S_i/dt = -2/sigma^2 (X - c_i) . X' S_i."""
    proj = sum((xj - c) * vj for xj, vj in zip(x, x_dot, strict=True))
    return -2.0 / sigma**2 * proj * gaussian(x, c, sigma)


def weights_after(w: Floats, s: Floats, z2: float, lam: float, delta: float, h: float) -> Floats:
    """eq. (67) W' = Lambda (S z2 - delta W) solved exactly over h with S, z2 held."""
    if delta == 0.0:
        return w + lam * h * s * z2
    w_inf = s * z2 / delta
    return w_inf + (w - w_inf) * math.exp(-lam * delta * h)


# == random states inside the funnel ===================================================


def random_states(seed: int, n: int) -> list[tuple[float, float, float, float]]:
    """(t, x1, v, a) with t in [0, 4] s and x1 between 5% and 95% of the funnel."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        t = float(rng.uniform(0.0, 4.0))
        mu = float(rng.uniform(-0.95 * FUNNEL.kappa_lower, 0.95 * FUNNEL.kappa_upper))
        out.append((t, mu * rho_of(t)[0], float(rng.normal(0.0, 0.3)), float(rng.normal(0, 5))))
    return out


STATES = random_states(11, 25)


# == eq. (21) and eq. (28): the error transformation ===================================


def test_transform_is_eq_21_and_its_mu_derivative_with_exact_time_derivatives() -> None:
    """z1 = 1/2 ln((mu + kl)/(ku - mu)) (eq. 21) and dz1/dmu, on jets of mu (chain rule)."""
    kl, ku = FUNNEL.kappa_lower, FUNNEL.kappa_upper
    rng = np.random.default_rng(5)
    for _ in range(40):
        m0 = float(rng.uniform(-0.99 * kl, 0.99 * ku))
        m1, m2 = (float(x) for x in rng.normal(0.0, 20.0, size=2))
        z1, dz1 = transform((m0, m1, m2), kl, ku)
        lo, up = m0 + kl, ku - m0
        d = 0.5 * (1.0 / lo + 1.0 / up)  # d z1/d mu
        dd = 0.5 * (1.0 / up**2 - 1.0 / lo**2)  # d2 z1/d mu2
        ddd = 1.0 / lo**3 + 1.0 / up**3  # d3 z1/d mu3
        assert_close(z1[0], 0.5 * math.log((m0 + kl) / (ku - m0)), scale=1e-6)
        assert_close(z1[1], d * m1)
        assert_close(z1[2], dd * m1**2 + d * m2, scale=abs(dd) * m1**2 + d * abs(m2))
        assert_close(dz1[0], d)
        assert_close(dz1[1], dd * m1, scale=d * 1e-6)
        assert_close(dz1[2], ddd * m1**2 + dd * m2, scale=ddd * m1**2 + abs(dd * m2))


@pytest.mark.parametrize("state", STATES[:12])
def test_virtual_control_z1_zeta_and_funnel_are_eqs_16_17_21_28(
    state: tuple[float, float, float, float],
) -> None:
    """virtual_control's z1 (eq. 21), z1 zeta with zeta of eq. 28 and its derivatives,
    eq. 34 (V1' with eq. 28's z1'), and the funnel rho (eq. 16) and bounds (eq. 17)."""
    t, x1, v, a = state
    p = law_vector()
    diag = diag_vector()
    alpha1, z1zeta, status = virtual_control(t, x1, v, a, p, diag)
    ref = law_reference(t, x1, v, a)
    r0, r1, _, _ = rho_of(t)
    assert status == 0
    z1 = diag[LAW_D.z1]
    assert_close(z1, ref.z1[0], scale=1e-6)
    # eq. 34: with z1' = zeta (x2 - x1 rho'/rho) (eq. 28) and alpha1 of eq. 33,
    # V1' = z1 z1' = -k1 z1^2 + z1 zeta z2, z2 = x2 - alpha1 (eq. 29)
    v1_dot = z1 * ref.zeta * (v - x1 * r1 / r0)
    eq34 = -K1 * z1**2 + z1zeta[0] * (v - alpha1[0])
    assert_close(eq34, v1_dot, scale=K1 * z1**2 + abs(z1zeta[0] * (v - alpha1[0])))
    for order in range(3):
        assert_close(z1zeta[order], ref.z1_zeta[order], scale=ref.zeta * 1e-6)
    assert_close(diag[LAW_D.rho], r0, rel=1e-14)
    assert_close(diag[LAW_D.ppf_lower], -FUNNEL.kappa_lower * r0, rel=1e-14)
    assert_close(diag[LAW_D.ppf_upper], FUNNEL.kappa_upper * r0, rel=1e-14)
    want_margin = min(FUNNEL.kappa_upper * r0 - x1, x1 + FUNNEL.kappa_lower * r0)
    assert_close(diag[LAW_D.ppf_margin], want_margin, scale=r0 * 1e-3)


# == eq. (33): alpha1 ==================================================================


@pytest.mark.parametrize("state", STATES)
def test_alpha1_is_eq_33_with_its_exact_time_derivatives(
    state: tuple[float, float, float, float],
) -> None:
    """alpha1 = x1 rho'/rho - k1 z1/zeta (eq. 33), d/dt and d2/dt2 along x1' = v, v' = a."""
    t, x1, v, a = state
    alpha1, _, status = virtual_control(t, x1, v, a, law_vector(), diag_vector())
    ref = law_reference(t, x1, v, a)
    assert status == 0
    for order in range(3):
        assert_close(alpha1[order], ref.alpha1[order])


def test_alpha1_without_funnel_is_minus_k1_x1() -> None:
    """Traditional backstepping (no PPF): z1 = e1 = x1, zeta = 1, alpha1 = -k1 x1."""
    p = law_vector(ppf=False)
    for t, x1, v, a in STATES[:5]:
        alpha1, z1zeta, status = virtual_control(t, x1, v, a, p, diag_vector())
        assert status == 0
        assert alpha1 == pytest.approx((-K1 * x1, -K1 * v, -K1 * a), rel=1e-15)
        assert z1zeta == pytest.approx((x1, v, a), rel=1e-15)


# == eqs. (34)-(41), (46): alpha2 and the voltage ======================================


def random_jet(rng: np.random.Generator, sd: Jet3) -> Jet3:
    a, b, c = (float(x) for x in rng.normal(0.0, sd))
    return a, b, c


def random_voltage_inputs(rng: np.random.Generator) -> dict[str, float]:
    keys = ("v", "a", "x5", "x6", "f2", "comp", "comp_dot")
    sd = (0.3, 5.0, 2.0, 0.05, 3.0, 5.0, 50.0)
    out = {k: float(rng.normal(0.0, s)) for k, s in zip(keys, sd, strict=True)}
    out["g"] = float(rng.uniform(50.0, 200.0))
    return out


@pytest.mark.parametrize("full", [True, False])
def test_backstepping_demand_is_eq_46(full: bool) -> None:
    """u = g^-1 [-f2 - (xhat2 - alpha1) - xhat6 + alpha2c_dot - k3 (xhat5 - alpha2)]
    (eq. 46) with alpha2 = alpha2c + alpha2u (eq. 40) and, by default, the whole
    d(alpha2)/dt fed forward (the departure full_alpha2_dot)."""
    p = law_vector(full_alpha2_dot=full)
    rng = np.random.default_rng(17 + full)
    for _ in range(30):
        alpha1 = random_jet(rng, (1.0, 20.0, 300.0))
        z1zeta = random_jet(rng, (50.0, 500.0, 5000.0))
        inp = random_voltage_inputs(rng)
        diag = diag_vector()
        u = backstepping_demand(
            alpha1, z1zeta, inp["v"], inp["a"], inp["x5"], inp["x6"], inp["f2"], inp["g"],
            inp["comp"], inp["comp_dot"], 0.0, p, diag,
        )  # fmt: skip
        # the anti-windup state replaces -z2 by -(z2 - xi): the demand moves by xi / g
        xi = float(rng.normal(0.0, 0.1))
        u_xi = backstepping_demand(
            alpha1, z1zeta, inp["v"], inp["a"], inp["x5"], inp["x6"], inp["f2"], inp["g"],
            inp["comp"], inp["comp_dot"], xi, p, diag_vector(),
        )  # fmt: skip
        assert_close(u_xi - u, xi / inp["g"], scale=abs(u) + abs(u_xi))
        want, values, scale = voltage_eq46(
            f2=inp["f2"], xhat2=inp["v"], xhat5=inp["x5"], xhat6=inp["x6"], g=inp["g"],
            alpha1=alpha1, z1_zeta=z1zeta, comp=inp["comp"], comp_dot=inp["comp_dot"],
            xhat2_dot=inp["a"], full=full,
        )  # fmt: skip
        assert_close(u, want, scale=scale)
        for name, index in (
            ("z2", LAW_D.z2),
            ("z3", LAW_D.z3),
            ("alpha1", LAW_D.alpha1),
            ("alpha1_dot", LAW_D.alpha1_dot),
            ("alpha2c", LAW_D.alpha2c),
            ("alpha2c_dot", LAW_D.alpha2c_dot),
            ("alpha2", LAW_D.alpha2),
        ):
            assert_close(diag[index], values[name], scale=values["size"])
        assert diag[LAW_D.compensation] == inp["comp"]


def test_the_law_voltage_is_clipped_to_the_valve_limit() -> None:
    p = law_vector()
    p_lim = p.copy()
    p_lim[LAW_P.voltage_limit] = 3.0
    rng = np.random.default_rng(23)
    seen = 0
    for _ in range(20):
        alpha1 = random_jet(rng, (1.0, 20.0, 300.0))
        z1zeta = random_jet(rng, (50.0, 500.0, 5000.0))
        inp = random_voltage_inputs(rng)
        args = (inp["v"], inp["a"], inp["x5"], inp["x6"], inp["f2"], inp["g"])
        rest = (inp["comp"], inp["comp_dot"])
        free = backstepping_demand(alpha1, z1zeta, *args, *rest, 0.0, p, diag_vector())
        clipped = backstepping_demand(alpha1, z1zeta, *args, *rest, 0.0, p_lim, diag_vector())
        assert clipped == free  # the demand is before the limit
        assert limit_voltage(free, p_lim) == min(max(free, -3.0), 3.0)
        assert limit_voltage(free, p) == free  # no limit
        seen += abs(free) > 3.0
    assert 3 < seen < 17  # both clipped and unclipped samples


# == the whole step: ESO backstepping, proposed, traditional backstepping ==============


def controller(name: str, **updates: float) -> tuple[Scenario, CompiledController]:
    base = {k: v for k, v in UPDATES.items() if name != "backstepping" or "ppf" not in k}
    sc = paper_scenario(name).with_updates({**base, **updates})
    return sc, corner_controller(sc)


def random_measurement_and_estimates(
    rng: np.random.Generator,
) -> tuple[float, Floats, tuple[float, float, float, float]]:
    t, x1, _, _ = random_states(int(rng.integers(1 << 30)), 1)[0]
    y = np.zeros(7)
    y[Y.z_s] = x1
    y[Y.z_s_dot] = float(rng.normal(0.0, 0.3))
    y[Y.z_u], y[Y.z_u_dot] = (float(x) for x in rng.normal(0.0, [0.01, 0.3]))
    y[Y.p_as] = float(rng.normal(5e4, 1e4))
    y[Y.z_u_ddot] = float(rng.normal(0.0, 10.0))
    xh = (
        x1 + float(rng.normal(0.0, 1e-4)),
        float(rng.normal(0.0, 0.3)),
        float(rng.normal(0.0, 2.0)),
        float(rng.normal(0.0, 0.05)),
    )
    return t, y, xh


def observer_rates(
    xh: tuple[float, float, float, float], y: Floats, w0: float
) -> tuple[float, float]:
    """xhat1' and xhat2' of eq. (24) (neither depends on u)."""
    e = y[Y.z_s] - xh[0]
    return (
        xh[1] + 4.0 * w0 * e,
        xh[2] + f1_of(xh[0], xh[1], y[Y.z_u], y[Y.z_u_dot]) + 6.0 * w0**2 * e,
    )


def check_step(
    ctrl: CompiledController,
    t: float,
    y: Floats,
    state: Floats,
    want_u: float,
    values: dict[str, float],
    scale: float,
) -> Floats:
    diag = np.zeros(len(ctrl.diagnostic_names))
    u, status = ctrl.step(t, y, state, ctrl.params, 1e-4, diag)
    assert status == 0
    assert_close(u, want_u, scale=scale)
    size = values.pop("size")
    for name, want in values.items():
        got = diag[ctrl.diagnostic_names.index(name)]
        assert_close(got, want, scale=size)
    return diag


@pytest.mark.parametrize("full", [True, False])
def test_eso_backstepping_step_is_eqs_24_33_40_46(full: bool) -> None:
    """The whole ESO-backstepping law: alpha1 at (x1, xhat2) (eq. 33), f1-hat at
    (xhat1, xhat2, x3, x4) compensated in alpha2c (eq. 40), its derivative along
    xhat1' and xhat2' of eq. 24 (eq. 41), and u of eq. 46 at the estimates."""
    sc, ctrl = controller("eso_backstepping", **{"controller.full_alpha2_dot": full})
    w0 = sc.controller.observer.observer_bandwidth
    rng = np.random.default_rng(29)
    for _ in range(15):
        t, y, xh = random_measurement_and_estimates(rng)
        x1, x3, x4 = y[Y.z_s], y[Y.z_u], y[Y.z_u_dot]
        xh1_dot, xh2_dot = observer_rates(xh, y, w0)
        ref = law_reference(t, x1, xh[1], xh2_dot)
        f1 = f1_of(xh[0], xh[1], x3, x4)
        f1_dot = (-PLANT["ks"] * (xh1_dot - x4) - PLANT["ca"] * xh2_dot) / PLANT["m"]
        want, values, scale = voltage_eq46(
            f2=f2_of(xh[0], xh[1], x3, x4, xh[2]), xhat2=xh[1], xhat5=xh[2], xhat6=xh[3],
            g=g_of(xh[0], x3), alpha1=ref.alpha1, z1_zeta=ref.z1_zeta, comp=f1,
            comp_dot=f1_dot, xhat2_dot=xh2_dot, full=full,
        )  # fmt: skip
        state = np.array([*xh, x1, x4])
        values = {k: v for k, v in values.items() if k in ("z2", "z3", "alpha2", "size")}
        values["compensation"] = f1
        check_step(ctrl, t, y, state, want, values, scale)


def test_proposed_step_is_eqs_33_46_66_67() -> None:
    """The proposed law: alpha2 = -z1 zeta + alpha1_dot - W^T S(X) - k2 z2 (eq. 66),
    X = [x1, xhat2, x3, x4], the network's exact derivative along X' = [xhat2, xhat2',
    x4, 0], u of eq. 46, and the weights advanced by eq. 67 with z2 = xhat2 - alpha1."""
    sc, ctrl = controller("proposed", **WIDE)
    w0 = sc.controller.observer.observer_bandwidth
    net = sc.controller.network
    centres = centres_of(net)
    lam, delta, sigma, h = net.learning_rate, net.leakage, net.width, 1e-4
    rng = np.random.default_rng(31)
    n_head = N_OBSERVER + N_HELD
    for _ in range(10):
        t, y, xh = random_measurement_and_estimates(rng)
        x1, x3, x4 = y[Y.z_s], y[Y.z_u], y[Y.z_u_dot]
        w = rng.normal(0.0, 2.0, size=net.n_nodes)
        _, xh2_dot = observer_rates(xh, y, w0)
        ref = law_reference(t, x1, xh[1], xh2_dot)
        z2 = xh[1] - ref.alpha1[0]  # eq. (29) with xhat2
        big_x = (x1, xh[1], x3, x4)
        big_x_dot = (xh[1], xh2_dot, x4, 0.0)
        s = np.array([gaussian(big_x, c, sigma) for c in centres])
        s_dot = np.array([gaussian_rate(big_x, big_x_dot, c, sigma) for c in centres])
        w_dot = lam * (s * z2 - delta * w)  # eq. (67)
        comp = float(w @ s)
        comp_dot = float(w_dot @ s + w @ s_dot)
        assert max(s) > 0.5 and abs(comp) > 0.1  # the network matters here
        want, values, scale = voltage_eq46(
            f2=f2_of(xh[0], xh[1], x3, x4, xh[2]), xhat2=xh[1], xhat5=xh[2], xhat6=xh[3],
            g=g_of(xh[0], x3), alpha1=ref.alpha1, z1_zeta=ref.z1_zeta, comp=comp,
            comp_dot=comp_dot, xhat2_dot=xh2_dot,
        )  # fmt: skip
        state = np.concatenate([[*xh, x1, x4], w])
        values = {k: v for k, v in values.items() if k in ("z2", "z3", "alpha2", "size")}
        values["compensation"] = comp
        values["W_norm"] = float(np.linalg.norm(w))
        check_step(ctrl, t, y, state, want, values, scale)
        np.testing.assert_allclose(
            state[n_head:], weights_after(w, s, z2, lam, delta, h), rtol=1e-9, atol=1e-12
        )


def test_traditional_backstepping_step_is_eq_46_with_measured_states() -> None:
    """No funnel, no observer: alpha1 = -k1 x1, x5 = A P/m, v' = x5 + f1, x6 = 0, f1 of
    the measured states compensated (eq. 40), u of eq. 46."""
    _, ctrl = controller("backstepping")
    rng = np.random.default_rng(37)
    for _ in range(10):
        t, y, _ = random_measurement_and_estimates(rng)
        x1, x2, x3, x4 = y[Y.z_s], y[Y.z_s_dot], y[Y.z_u], y[Y.z_u_dot]
        x5 = PLANT["area"] * y[Y.p_as] / PLANT["m"]
        f1 = f1_of(x1, x2, x3, x4)
        acc = x5 + f1
        f1_dot = (-PLANT["ks"] * (x2 - x4) - PLANT["ca"] * acc) / PLANT["m"]
        want, values, scale = voltage_eq46(
            f2=f2_of(x1, x2, x3, x4, x5), xhat2=x2, xhat5=x5, xhat6=0.0, g=g_of(x1, x3),
            alpha1=(-K1 * x1, -K1 * x2, -K1 * acc), z1_zeta=(x1, x2, acc), comp=f1,
            comp_dot=f1_dot, xhat2_dot=acc,
        )  # fmt: skip
        values = {k: v for k, v in values.items() if k in ("z2", "z3", "alpha2", "size")}
        check_step(ctrl, t, y, np.zeros(1), want, values, scale)


# == eqs. (65), (67): the RBF network ==================================================

NET = NetworkSettings(n_nodes=7, centre_min=-0.6, centre_max=0.6, width=0.8)


def random_network_inputs(rng: np.random.Generator) -> tuple[X4, X4, float]:
    """X = [x1, x2, x3, x4], its rate X' and z2."""
    x0, x1, x2, x3 = (float(v) for v in rng.normal(0.0, [0.05, 0.5, 0.02, 0.5]))
    v0, v1, v2, v3 = (float(v) for v in rng.normal(0.0, [0.5, 5.0, 0.5, 5.0]))
    return (x0, x1, x2, x3), (v0, v1, v2, v3), float(rng.normal(0.0, 0.5))


def test_rbf_node_activations_are_eq_65() -> None:
    """With a one-hot weight vector e_i, the output is node i's S_i(X) (eq. 65) and its
    time derivative S_i' + W'^T S with W' of eq. 67."""
    net = NET.pack()
    centres = centres_of(NET)
    lam, delta, sigma = NET.learning_rate, NET.leakage, NET.width
    rng = np.random.default_rng(41)
    for _ in range(5):
        x, x_dot, z2 = random_network_inputs(rng)
        for i, c in enumerate(centres):
            w = np.zeros(NET.n_nodes)
            w[i] = 1.0
            out, out_dot, norm = rbf_step(net, w, x, x_dot, z2, 1e-4)
            s = gaussian(x, c, sigma)
            assert s > 1e-3  # wide nodes: every node is active
            assert_close(out, s, rel=1e-12)
            s_all = np.array([gaussian(x, cj, sigma) for cj in centres])
            # W' = Lambda (S z2 - delta e_i) moves every weight: d/dt (W^T S) at W = e_i
            w_dot_s = lam * (z2 * float(s_all @ s_all) - delta * s)
            want_dot = w_dot_s + gaussian_rate(x, x_dot, c, sigma)
            assert_close(out_dot, want_dot, scale=abs(w_dot_s) + lam * delta * s)
            assert norm == 1.0


@pytest.mark.parametrize(
    ("h", "delta"),
    [(1e-4, 30.0), (5e-3, 30.0), (2e-4, 0.0)],
)
def test_rbf_adaptive_law_is_eq_67_solved_exactly_over_a_sample(h: float, delta: float) -> None:
    """W' = Lambda (S(X) z2 - delta W) (eq. 67): output W^T S, its derivative
    W'^T S + W^T S', and the weights one zero-order-hold sample later in closed form."""
    settings = NET.model_copy(update={"leakage": delta})
    net = settings.pack()
    centres = centres_of(settings)
    lam, sigma = settings.learning_rate, settings.width
    rng = np.random.default_rng(43)
    for _ in range(10):
        x, x_dot, z2 = random_network_inputs(rng)
        w = rng.normal(0.0, 1.0, size=settings.n_nodes)
        s = np.array([gaussian(x, c, sigma) for c in centres])
        s_dot = np.array([gaussian_rate(x, x_dot, c, sigma) for c in centres])
        w_dot = lam * (s * z2 - delta * w)
        weights = w.copy()
        out, out_dot, norm = rbf_step(net, weights, x, x_dot, z2, h)
        assert_close(out, float(w @ s), scale=float(np.abs(w) @ s))
        want_dot = float(w_dot @ s + w @ s_dot)
        assert_close(out_dot, want_dot, scale=float(np.abs(w_dot) @ s + np.abs(w) @ np.abs(s_dot)))
        assert_close(norm, float(np.sqrt(np.sum(w**2))), rel=1e-13)
        np.testing.assert_allclose(
            weights, weights_after(w, s, z2, lam, delta, h), rtol=1e-11, atol=1e-14
        )
        # the continuous-time form used by the continuous closed loop
        rate = np.empty(settings.n_nodes)
        rbf_weight_rate(net, w, x, z2, rate)
        np.testing.assert_allclose(rate, w_dot, rtol=1e-11, atol=1e-12 * float(np.abs(w_dot).max()))


# == eq. (41): the exact derivatives at states of a short closed-loop run ==============

RUN_SAMPLES = np.arange(50, 3001, 150)  # t = 5 ms ... 0.3 s
RunStates = tuple[Scenario, CompiledController, dict[str, Floats]]


@pytest.fixture(scope="module", params=["eso_backstepping", "proposed"])
def run_states(request: pytest.FixtureRequest) -> RunStates:
    """Recorded states of a 0.3 s paper run (Table 2 gains; sigma = 0.8 for the network)."""
    name = request.param
    sc = paper_scenario(name).with_updates(WIDE if name == "proposed" else {})
    r = simulate(sc, duration=0.3)
    assert r.completed, r.message
    keys = ("z_s", "z_u", "z_u_dot", "xhat1", "xhat2", "xhat5", "xhat6", "alpha2c")
    signals = {k: r[k][RUN_SAMPLES] for k in keys}
    signals["t"] = r.t[RUN_SAMPLES]
    return sc, corner_controller(sc), signals


@dataclass(frozen=True)
class Path:
    """A straight line through a controller's inputs: ``(t, y, state) + tau * dir``."""

    ctrl: CompiledController
    t: float
    y: Floats
    state: Floats
    y_dir: Floats
    state_dir: Floats

    def step(self, tau: float) -> tuple[float, Floats]:
        """u and the diagnostics of one step at ``tau`` (on copies)."""
        diag = np.zeros(len(self.ctrl.diagnostic_names))
        state = self.state + tau * self.state_dir
        y = self.y + tau * self.y_dir
        u, status = self.ctrl.step(self.t + tau, y, state, self.ctrl.params, 1e-4, diag)
        assert status == 0
        return float(u), diag

    def rate(self, index: int, h: float = 2e-5) -> float:
        """Fourth-order central difference of diagnostic ``index`` along the line."""

        def f(tau: float) -> float:
            return float(self.step(tau)[1][index])

        return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


def test_alpha_derivatives_are_exact_at_states_of_a_run(run_states: RunStates) -> None:
    """At recorded states of a 0.3 s run, the step's alpha1_dot, alpha2c_dot (eq. 41)
    and the feedforward of eq. 46 (= d(alpha2)/dt, full_alpha2_dot) match 4th-order
    finite differences of the step's own alpha1, alpha2c, alpha2 along the path the
    law differentiates: t' = 1, x1' = xhat2, xhat1', xhat2' of eq. 24, x3' = x4, x4' = 0
    (and W' of eq. 67 for the proposed controller)."""
    sc, ctrl, sig = run_states
    name = sc.controller.name
    w0 = sc.controller.observer.observer_bandwidth
    k3 = sc.controller.k3
    rng = np.random.default_rng(47)
    n_head = N_OBSERVER + N_HELD
    n_w = ctrl.initial_state.size - n_head
    worst = {"alpha1": 0.0, "alpha2c": 0.0, "alpha2": 0.0}
    for k in range(RUN_SAMPLES.size):
        y = np.zeros(7)
        y[Y.z_s], y[Y.z_u], y[Y.z_u_dot] = sig["z_s"][k], sig["z_u"][k], sig["z_u_dot"][k]
        x3, x4 = float(y[Y.z_u]), float(y[Y.z_u_dot])
        xh = (
            float(sig["xhat1"][k]),
            float(sig["xhat2"][k]),
            float(sig["xhat5"][k]),
            float(sig["xhat6"][k]),
        )
        w = rng.normal(0.0, 2.0, size=n_w)
        xh1_dot, xh2_dot = observer_rates(xh, y, w0)
        y_dir = np.zeros(7)
        y_dir[Y.z_s], y_dir[Y.z_u] = xh[1], x4
        state_dir = np.zeros(n_head + n_w)
        state_dir[0], state_dir[1] = xh1_dot, xh2_dot
        path = Path(
            ctrl, float(sig["t"][k]), y, np.array([*xh, y[Y.z_s], x4, *w]), y_dir, state_dir
        )
        u, base = path.step(0.0)
        if name == "eso_backstepping":  # the recorded run went through this very state
            assert_close(base[LAW_D.alpha2c], float(sig["alpha2c"][k]), rel=1e-12)
        if n_w:  # W' of eq. 67 at this state
            net = sc.controller.network
            big_x = (float(y[Y.z_s]), xh[1], x3, x4)
            s = np.array([gaussian(big_x, c, net.width) for c in centres_of(net)])
            z2 = xh[1] - base[LAW_D.alpha1]
            state_dir[n_head:] = net.learning_rate * (s * z2 - net.leakage * w)
        # eq. 46 solved for its feedforward term: g u + f2 + z2 + xhat6 + k3 z3
        ff = g_of(xh[0], x3) * u + f2_of(xh[0], xh[1], x3, x4, xh[2])
        ff += base[LAW_D.z2] + xh[3] + k3 * base[LAW_D.z3]
        for label, index, exact in (
            ("alpha1", LAW_D.alpha1, base[LAW_D.alpha1_dot]),
            ("alpha2c", LAW_D.alpha2c, base[LAW_D.alpha2c_dot]),
            ("alpha2", LAW_D.alpha2, ff),
        ):
            fd = path.rate(index)
            err = abs(exact - fd) / max(abs(fd), 1.0)
            worst[label] = max(worst[label], err)
            assert err < 1e-9, (name, label, path.t, exact, fd)
    print(f"{name}: worst relative error of the exact derivatives vs FD: {worst}")


def test_eso_alpha_derivatives_along_a_run_miss_only_the_wheel_acceleration_term() -> None:
    """Along a 0.5 s ESO-backstepping run, alpha1_dot and alpha2c_dot against central
    differences of the recorded alpha1, alpha2c. The law differentiates f1-hat with
    x4' = 0 (eq. 41; ``use_wheel_acceleration`` off, docs/paper-notes.md), so the run's
    alpha2c moves faster by c_a x4''/m; with that term added back what remains is the
    path difference x1' = x2 (true) vs xhat2 (the law's), a fraction of a percent."""
    sc = paper_scenario("eso_backstepping")
    r = simulate(sc, duration=0.5)
    assert r.completed, r.message
    dt = sc.simulation.dt
    keep = r.t[1:-1] >= 0.005

    def rel_mismatch(rate: Floats, signal: Floats) -> float:
        fd = ((signal[2:] - signal[:-2]) / (2.0 * dt))[keep]
        return float(np.sqrt(np.mean((rate[1:-1][keep] - fd) ** 2) / np.mean(fd**2)))

    wheel_term = PLANT["ca"] * r["z_u_ddot"] / PLANT["m"]
    alpha1 = rel_mismatch(r["alpha1_dot"], r["alpha1"])
    as_run = rel_mismatch(r["alpha2c_dot"], r["alpha2c"])
    completed = rel_mismatch(r["alpha2c_dot"] - wheel_term, r["alpha2c"])
    x2_error = float(
        np.sqrt(np.mean((r["xhat2"] - r["z_s_dot"]) ** 2) / np.mean(r["z_s_dot"] ** 2))
    )
    msg = (
        f"rel RMS vs FD: alpha1_dot {alpha1:.3g}; alpha2c_dot {as_run:.3g}, with c_a x4''/m "
        f"{completed:.3g}; rel RMS(xhat2 - x2) {x2_error:.3g}"
    )
    print(msg)
    assert alpha1 < 0.02, msg
    assert as_run > 0.1, msg  # the left-out wheel-acceleration term is not small
    assert completed < 0.02, msg
