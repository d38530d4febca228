"""Controllers: the ESO (eq. 24), the funnel (eqs. 15-21), the exact derivatives of the
virtual controls (eq. 41), the controller contract and robustness to the sprung mass."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import GuardedNumpy, number_after, rel_rms
from pneumatic_suspension import (
    SimulationError,
    check_controller,
    load_plugin,
    paper_scenario,
    simulate,
)
from pneumatic_suspension import _core as core
from pneumatic_suspension.controllers import (
    ControllerConfig,
    controller_from_dict,
    controller_names,
)
from pneumatic_suspension.controllers._jets import jdiv
from pneumatic_suspension.controllers._law import P as LAW_P
from pneumatic_suspension.controllers._law import virtual_control
from pneumatic_suspension.controllers.interface import CompiledController
from pneumatic_suspension.controllers.observer import eso_advance, eso_rhs
from pneumatic_suspension.controllers.ppf import (
    PrescribedPerformance,
    error_from_z1,
    rho,
    rho_dot,
    transform,
    z1_of_error,
)
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.experiments.paper import PAPER_CONTROLLERS
from pneumatic_suspension.result import SimulationResult
from pneumatic_suspension.scenario import Scenario, load_scenario
from pneumatic_suspension.simulator import build_model, initial_measurement

AREA = 0.0047  # A_as (m^2), Table 1
M_NOMINAL = 550.0
# what a run of the quarter car with the ideal actuator records before the diagnostics
RECORD_COLUMNS = (
    "t", "z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_r", "z_r_dot", "z_s_ddot",
    "z_u_ddot", "u", "u_cmd", "F_t", "RSD", "RTF", "m_s", "x5",
)  # fmt: skip


def corner_controller(sc: Scenario) -> CompiledController:
    """The controller the simulator builds for the quarter car's one corner."""
    return compile_controller(sc, initial_measurement(sc, build_model(sc))).compiled[0]


def central(x: np.ndarray, h: float) -> np.ndarray:
    """Second-order central difference at the interior samples."""
    return (x[2:] - x[:-2]) / (2.0 * h)


def d1(f: Callable[[float], float], t: float, h: float) -> float:
    """Fourth-order central first derivative."""
    return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)


def d2(f: Callable[[float], float], t: float, h: float) -> float:
    """Fourth-order central second derivative."""
    return (-f(t + 2 * h) + 16 * f(t + h) - 30 * f(t) + 16 * f(t - h) - f(t - 2 * h)) / (12 * h * h)


def law_params(**changes: float) -> np.ndarray:
    """The proposed controller's packed parameters for the paper scenario."""
    sc = paper_scenario("proposed")
    if changes:
        sc = sc.with_updates({f"controller.{k}": v for k, v in changes.items()})
    return corner_controller(sc).params


# == 11. the extended state observer ==================================================


def test_eso_rhs_is_equation_24() -> None:
    """eq. (24) with the nominal f1, f2, g of eq. (23), written out independently."""
    p = law_params()
    ks, ca, m = 16000.0, 2300.0, M_NOMINAL
    kappa, rt, valve, z0 = 1.4, 287.5 * 293.15, 2.0e-3, 0.18
    P = LAW_P
    got = (p[P.spring_stiffness], p[P.damper_coefficient], p[P.nominal_mass],
           p[P.polytropic_index], p[P.air_spring_height])  # fmt: skip
    assert got == (ks, ca, m, kappa, z0)
    assert p[LAW_P.gas_rt] == pytest.approx(rt, rel=1e-15) and p[LAW_P.valve_gain] == valve
    rng = np.random.default_rng(3)
    for _ in range(30):
        xh = tuple(float(v) for v in rng.normal(size=4) * [0.05, 0.5, 5.0, 20.0])
        y1, x3, x4 = (float(v) for v in rng.normal(size=3) * [0.05, 0.02, 0.5])
        u, w0 = float(rng.normal() * 5), float(rng.uniform(10.0, 500.0))
        e = y1 - xh[0]
        h = z0 + xh[0] - x3
        f1 = (-ks * (xh[0] - x3) - ca * (xh[1] - x4)) / m
        f2 = -kappa / h * xh[2] * (xh[1] - x4)
        g = kappa * rt * valve / (m * h)
        expected = (
            xh[1] + 4 * w0 * e,
            xh[2] + f1 + 6 * w0**2 * e,
            xh[3] + f2 + g * u + 4 * w0**3 * e,
            w0**4 * e,
        )
        got = eso_rhs(xh, y1, x3, x4, u, w0, p)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def _nominal(disturbance: dict[str, Any]) -> Scenario:
    """The ESO's model is exact (mass = nominal, k_ap = 0, d = 0) but x6 != 0."""
    return paper_scenario("eso_backstepping").with_updates(
        {
            "plant.bellow_stiffness": 0.0,
            "disturbances": {
                "body": {"type": "zero"},
                "mass_variation": {"type": "zero"},
                "pressure": disturbance,
            },
        }
    )


SINE_P = {"type": "sine", "amplitude": 20000.0, "frequency": 2.0}  # Pa/s: x6 = 0.17 sin
CONST_P0 = 5000.0  # Pa/s: x6 = A p0 / m = 0.0427 m/s^3
BANDWIDTHS = (50.0, 150.0, 450.0)
EsoRuns = dict[tuple[str, float], dict[str, float]]


@pytest.fixture(scope="module")
def eso_runs() -> EsoRuns:
    """RMS estimation errors over t in [1, 3] s of closed-loop ESO-backstepping runs."""
    out = {}
    for kind, dist in (("sine", SINE_P), ("constant", {"type": "constant", "value": CONST_P0})):
        base = _nominal(dist)
        for w0 in BANDWIDTHS:
            sc = base.with_updates({"controller.observer.observer_bandwidth": w0})
            r = simulate(sc, duration=3.0)
            assert r.completed, r.message
            m = r.t >= 1.0
            xh6 = r["xhat6"][m]
            out[kind, w0] = {
                "e2": float(np.sqrt(np.mean((r["xhat2"] - r["z_s_dot"])[m] ** 2))),
                "e5": float(np.sqrt(np.mean((r["xhat5"] - r["x5"])[m] ** 2))),
                "xhat6_mean": float(np.mean(xh6)),
                "xhat6_std": float(np.std(xh6)),
            }
    return out


def _eso_table(runs: EsoRuns, kind: str) -> str:
    return "; ".join(
        f"w0={w0:g}: rms(xhat2-x2)={runs[kind, w0]['e2']:.3g} m/s, "
        f"rms(xhat5-x5)={runs[kind, w0]['e5']:.3g} m/s^2"
        for w0 in BANDWIDTHS
    )


def test_eso_errors_shrink_from_w0_50_to_150(eso_runs: EsoRuns) -> None:
    lo, hi = eso_runs["sine", 50.0], eso_runs["sine", 150.0]
    table = _eso_table(eso_runs, "sine")
    print("ESO errors, sine pressure disturbance:", table)
    assert hi["e2"] < lo["e2"] / 5.0, table
    assert hi["e5"] < lo["e5"] / 2.0, table


def test_eso_errors_shrink_from_w0_150_to_450(eso_runs: EsoRuns) -> None:
    lo, hi = eso_runs["sine", 150.0], eso_runs["sine", 450.0]
    table = _eso_table(eso_runs, "sine")
    assert hi["e2"] < lo["e2"] and hi["e5"] < lo["e5"], table


@pytest.mark.parametrize(
    "w0",
    [
        50.0,
        150.0,
        450.0,
    ],
)
def test_eso_xhat6_converges_to_constant_pressure_disturbance(eso_runs: EsoRuns, w0: float) -> None:
    run = eso_runs["constant", w0]
    x6 = AREA * CONST_P0 / M_NOMINAL
    print(
        f"w0={w0:g}: mean xhat6 {run['xhat6_mean']:.5g} (std {run['xhat6_std']:.3g}), x6 {x6:.5g}"
    )
    assert run["xhat6_mean"] == pytest.approx(x6, rel=0.02), run


def test_eso_sampling_error_scales_with_w0_and_sample_period() -> None:
    """The ESO alone (offline, on a recorded passive run, u = 0, exact model, constant
    p0): the x6 error grows like w0^4 and falls like Ts^2 - a discretisation effect."""
    p = law_params()
    x6 = AREA * CONST_P0 / M_NOMINAL
    base = paper_scenario("passive").with_updates(
        {
            "plant.bellow_stiffness": 0.0,
            "road": {"type": "step", "height": 0.0},
            "disturbances": {
                "body": {"type": "zero"},
                "mass_variation": {"type": "zero"},
                "pressure": {"type": "constant", "value": CONST_P0},
            },
        }
    )
    err: dict[tuple[float, float], float] = {}
    for ts in (1e-4, 2.5e-5):
        r = simulate(base, duration=1.5, dt=ts)
        y1, x3, x4 = r["z_s"], r["z_u"], r["z_u_dot"]
        for w0 in (50.0, 150.0):
            xh = (float(y1[0]), 0.0, 0.0, 0.0)
            est = np.empty(y1.size)
            for k in range(y1.size):
                est[k] = xh[3]
                xh = eso_advance(xh, y1[k], x3[k], x4[k], 0.0, w0, p, ts)
            m = r.t >= 1.0
            err[ts, w0] = float(np.sqrt(np.mean((est[m] - x6) ** 2)))
    by_ts = err[1e-4, 150.0] / err[2.5e-5, 150.0]
    by_w0 = err[1e-4, 150.0] / err[1e-4, 50.0]
    msg = f"rms(xhat6 - x6): {err}; Ts 4x smaller -> /{by_ts:.3g}, w0 3x larger -> x{by_w0:.3g}"
    print(msg)
    assert 16.0 / 2 < by_ts < 16.0 * 2, msg
    assert 81.0 / 3 < by_w0 < 81.0 * 3, msg


# == 12. the prescribed performance funnel ============================================

PPF = PrescribedPerformance(kappa_lower=0.8, kappa_upper=0.9)  # asymmetric on purpose


def rho_closed(t: float) -> tuple[float, float, float, float]:
    e = (PPF.rho_0 - PPF.rho_inf) * math.exp(-PPF.phi * t)
    return e + PPF.rho_inf, -PPF.phi * e, PPF.phi**2 * e, -(PPF.phi**3) * e


def test_rho_and_its_derivatives_are_equation_16() -> None:
    for t in np.linspace(0.0, 6.0, 25):
        r0, r1, r2, r3 = rho_closed(float(t))
        got = rho(float(t), PPF.rho_0, PPF.rho_inf, PPF.phi)
        np.testing.assert_allclose(got, (r0, r1, r2), rtol=1e-14, atol=0)
        got_dot = rho_dot(float(t), PPF.rho_0, PPF.rho_inf, PPF.phi)
        np.testing.assert_allclose(got_dot, (r1, r2, r3), rtol=1e-14, atol=0)
    assert rho(0.0, PPF.rho_0, PPF.rho_inf, PPF.phi)[0] == pytest.approx(PPF.rho_0, rel=1e-15)


def test_z1_and_error_round_trip() -> None:
    kl, ku = PPF.kappa_lower, PPF.kappa_upper
    z1 = np.linspace(-3.0, 3.0, 61)
    t = np.linspace(0.0, 5.0, 61)
    mu = np.array([error_from_z1(float(z), kl, ku) for z in z1])
    assert np.all((-kl < mu) & (mu < ku))
    rho_t = np.array([rho_closed(float(s))[0] for s in t])
    np.testing.assert_allclose(z1_of_error(mu * rho_t, t, PPF), z1, rtol=0, atol=1e-12)
    e1 = np.linspace(-0.79, 0.89, 50) * PPF.rho_0
    back = [error_from_z1(float(z), kl, ku) * PPF.rho_0 for z in z1_of_error(e1, 0.0, PPF)]
    np.testing.assert_allclose(back, e1, rtol=1e-12, atol=1e-15)
    # S(z1) of eq. (18): S(0) = (ku - kl)/2, S -> ku and -> -kl
    assert error_from_z1(0.0, kl, ku) == pytest.approx((ku - kl) / 2, rel=1e-14)
    assert error_from_z1(40.0, kl, ku) == pytest.approx(ku, rel=1e-14)
    assert error_from_z1(-40.0, kl, ku) == pytest.approx(-kl, rel=1e-14)


def _path(t: float) -> tuple[float, float, float]:
    """e1(t) = rho(t) s(t), |s| <= 0.7: a smooth path inside the funnel, with e1', e1''."""
    r = rho_closed(t)
    s = (
        0.5 * math.sin(3 * t) + 0.2 * math.cos(7 * t + 0.3),
        1.5 * math.cos(3 * t) - 1.4 * math.sin(7 * t + 0.3),
        -4.5 * math.sin(3 * t) - 9.8 * math.cos(7 * t + 0.3),
    )
    return (
        r[0] * s[0],
        r[1] * s[0] + r[0] * s[1],
        r[2] * s[0] + 2 * r[1] * s[1] + r[0] * s[2],
    )


def test_z1_jets_match_finite_differences_along_a_path() -> None:
    def z1(t: float) -> float:
        return float(z1_of_error(_path(t)[0], t, PPF))

    worst = 0.0
    for t in np.linspace(0.01, 3.0, 30):
        t = float(t)
        mu = jdiv(_path(t), rho(t, PPF.rho_0, PPF.rho_inf, PPF.phi))
        jet, _ = transform(mu, PPF.kappa_lower, PPF.kappa_upper)
        assert jet[0] == pytest.approx(z1(t), rel=1e-13, abs=1e-15)
        for got, fd in ((jet[1], d1(z1, t, 1e-3)), (jet[2], d2(z1, t, 1e-3))):
            err = abs(got - fd) / max(abs(fd), 1.0)
            worst = max(worst, err)
            assert err < 1e-6, (t, got, fd)
    print(f"z1 jets vs 4th-order finite differences: worst relative error {worst:.2g}")


def test_alpha1_jets_match_finite_differences_along_a_path() -> None:
    """eq. (33)/(41): alpha1, d alpha1/dt, d2 alpha1/dt2 along (x1, x1', x1'')."""
    p = law_params()
    diag = np.zeros(32)
    path = _path  # |e1| <= 0.7 rho: inside the paper's (0.98, same rho) funnel packed in p

    def alpha1(t: float, order: int = 0) -> float:
        return float(virtual_control(t, *path(t), p, diag)[0][order])

    for t in np.linspace(0.01, 3.0, 30):
        t = float(t)
        jet, _, status = virtual_control(t, *path(t), p, diag)
        assert status == 0
        fd1 = d1(alpha1, t, 1e-3)
        fd2 = d2(alpha1, t, 1e-3)
        assert abs(jet[1] - fd1) <= 1e-6 * max(abs(fd1), 1.0), (t, jet[1], fd1)
        assert abs(jet[2] - fd2) <= 1e-6 * max(abs(fd2), 1.0), (t, jet[2], fd2)


def test_initial_error_outside_the_funnel_is_refused_before_the_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def never(*args: object) -> None:
        raise AssertionError("the closed loop ran")

    monkeypatch.setattr(core, "run_loop", never)  # what drives the loop, compiled or not
    monkeypatch.setattr(core, "_run", never)
    sc = paper_scenario("proposed")
    with pytest.raises(ValueError, match="outside the prescribed") as info:
        simulate(sc, initial_state=[0.06, 0.0, 0.0, 0.0, 5e4])
    msg = str(info.value)
    bound = 0.98 * 0.058
    assert "0.06" in msg and f"{bound:.6g}" in msg and f"-{bound:.6g}" in msg, msg
    assert not isinstance(info.value, SimulationError)


# A 10 V valve cannot hold the paper's funnel: e1 crosses it at ~0.64 s.
LIMITED = paper_scenario("proposed").with_updates({"actuator.voltage_limit": 10.0})


def test_a_funnel_crossing_stops_the_run_naming_time_and_margin() -> None:
    with pytest.raises(SimulationError) as info:
        simulate(LIMITED, duration=1.5)
    msg = str(info.value)
    res = info.value.result
    assert res.status == "ppf" and "prescribed performance bound" in msg
    t_stop = number_after("stopped at t = ", msg)
    assert t_stop == pytest.approx(res.stop_time, rel=1e-5) and 0.1 < t_stop < 1.5
    margin = number_after("ppf_margin=", msg)
    e1 = number_after(" e1=", msg)
    upper = number_after("ppf_upper=", msg)
    lower = number_after("ppf_lower=", msg)
    assert margin <= 0.0 and not lower < e1 < upper, msg
    # recorded up to and including the crossing sample, which the metrics count too
    assert res.t[-1] == pytest.approx(res.stop_time, abs=1e-12)
    last = res["ppf_margin"][-1]  # the message rounds it to 6 digits
    assert np.all(res["ppf_margin"][:-1] > 0.0) and last == pytest.approx(margin, rel=1e-5)
    assert res.online_metrics["full"]["ppf_min_margin"] == last < 0.0
    assert res.metrics()["ppf_min_margin"] == last and res.metrics()["ppf_violated"]


def test_with_on_violation_continue_the_run_goes_on_and_flags_it() -> None:
    sc = LIMITED.with_updates({"controller.ppf.on_violation": "continue"})
    r = simulate(sc, duration=3.0)
    assert r.completed
    outside = r["ppf_margin"] <= 0.0
    assert np.count_nonzero(outside) > 100
    assert np.all(r["ppf_violated"][outside] == 1.0)
    assert np.all(np.isfinite(r["z1"])) and np.all(np.isfinite(r["u"]))
    metrics = r.metrics()
    assert metrics["ppf_violated"] is True
    assert metrics["ppf_min_margin"] == r.online_metrics["full"]["ppf_min_margin"] < 0.0


def test_ppf_violated_is_zero_while_inside_the_funnel() -> None:
    sc = LIMITED.with_updates({"controller.ppf.on_violation": "continue"})
    r = simulate(sc, duration=3.0)
    inside = r["ppf_margin"] > 0.0
    assert np.any(r["ppf_margin"][r.t > r.t[np.argmin(r["ppf_margin"])]] > 0.0)
    assert np.all(r["ppf_violated"][inside] == 0.0)


# == 13. exact derivatives along a paper run ===========================================

PaperRun = tuple[Scenario, SimulationResult, np.ndarray]


@pytest.fixture(scope="module")
def paper_run() -> PaperRun:
    sc = paper_scenario("proposed")
    r = simulate(sc, duration=2.0, dt=1e-4)
    assert r.completed
    return sc, r, corner_controller(sc).params


def test_alpha1_dot_matches_the_finite_difference_of_alpha1(paper_run: PaperRun) -> None:
    sc, r, p = paper_run
    h = sc.simulation.dt
    t = r.t
    m = t[1:-1] >= 0.005
    fd = central(r["alpha1"], h)[m]
    recorded = r["alpha1_dot"][1:-1][m]
    mismatch = rel_rms(recorded, fd)
    # the same jets along the TRUE path (x1, x2, z_s_ddot), and d(alpha1')/dv at v
    diag = np.zeros(32)
    true_dot = np.empty(t.size)
    slope = np.empty(t.size)
    for k in range(t.size):
        x1 = float(r["z_s"][k])
        true_dot[k] = virtual_control(t[k], x1, r["z_s_dot"][k], r["z_s_ddot"][k], p, diag)[0][1]
        one = virtual_control(t[k], x1, 1.0, 0.0, p, diag)[0][1]
        slope[k] = one - virtual_control(t[k], x1, 0.0, 0.0, p, diag)[0][1]
    exact = rel_rms(true_dot[1:-1][m], fd)
    # alpha1 depends on (t, x1) only: alpha1' is linear in the velocity fed to the jets
    explained = slope * (r["xhat2"] - r["z_s_dot"])
    residual = float(np.max(np.abs(r["alpha1_dot"] - true_dot - explained)))
    msg = (
        f"rel RMS(alpha1_dot - FD(alpha1)) = {mismatch:.3g} after 5 ms; with the true "
        f"velocity x2 instead of xhat2 it is {exact:.3g}; rel RMS(xhat2 - x2) = "
        f"{rel_rms(r['xhat2'][t >= 0.005], r['z_s_dot'][t >= 0.005]):.3g}; "
        f"d(alpha1')/dx1 * (xhat2 - x2) explains the difference to {residual:.3g}"
    )
    print(msg)
    assert mismatch < 0.02, msg
    assert exact < 1e-4, msg
    assert residual < 1e-9 * float(np.max(np.abs(r["alpha1_dot"]))), msg


def test_alpha2c_dot_matches_the_finite_difference_of_alpha2c(paper_run: PaperRun) -> None:
    sc, r, p = paper_run
    h = sc.simulation.dt
    t = r.t
    m = t[1:-1] >= 0.005
    mismatch = rel_rms(r["alpha2c_dot"][1:-1][m], central(r["alpha2c"], h)[m])
    # the path acceleration the jets use is xhat2' at the sample start (the ESO rhs);
    # the estimate itself moves at its finite-difference rate
    w0 = sc.controller.observer.observer_bandwidth
    ks, ca, m_nom = p[LAW_P.spring_stiffness], p[LAW_P.damper_coefficient], p[LAW_P.nominal_mass]
    f1 = -(ks * (r["xhat1"] - r["z_u"]) + ca * (r["xhat2"] - r["z_u_dot"])) / m_nom
    a_jets = r["xhat5"] + f1 + 6 * w0**2 * (r["z_s"] - r["xhat1"])
    a_mismatch = rel_rms(a_jets[1:-1][m], central(r["xhat2"], h)[m])
    msg = (
        f"rel RMS(alpha2c_dot - FD(alpha2c)) = {mismatch:.3g} after 5 ms; the jets' "
        f"acceleration xhat2'(t_k) vs FD(xhat2): rel RMS {a_mismatch:.3g}"
    )
    print(msg)
    assert mismatch < 0.02, msg  # measured 0.0053; tests/test_law_equations.py checks it
    # exactly at frozen states, and for ESO backstepping (whose f1-hat term this misses)


# == 14. the contract every registered controller keeps ================================


def _config_for(name: str) -> ControllerConfig:
    return (
        paper_scenario(name).controller if name in PAPER_CONTROLLERS else controller_from_dict(name)
    )


FUNNEL_COLUMNS = ("rho", "ppf_lower", "ppf_upper", "ppf_margin")


# the documented example is registered too (docs/controllers.md)
load_plugin(str(Path(__file__).resolve().parents[1] / "examples" / "controllers" / "pd.py"))


def _contract_scenario(cfg: ControllerConfig) -> Scenario:
    """Where a controller's contract is checked: the paper's quarter car (passive set-up),
    or, for a whole-vehicle controller, the full car on a road under each of its wheels."""
    if type(cfg).scope == "vehicle":
        road = {"type": "iso8608", "road_class": "C", "speed": 20.0}
        base = load_scenario({"vehicle": {"model": "full_car"}, "road": road})
    else:
        base = paper_scenario("passive")
    return base.with_updates({"controller": cfg.model_dump()})


def _contract_names() -> list[str]:
    """Every controller the package ships and the documented example (registered above),
    not the toys that other test modules register for vehicles of their own (e.g.
    ``tests/test_vehicle_interface.py``): those run their contract on their own vehicle,
    and whether pytest imported them first must not change this list."""
    registry = ControllerConfig.registry
    return [
        n for n in controller_names()
        if not registry[n].__module__.startswith(("test_", "tests."))
    ]  # fmt: skip


@pytest.mark.parametrize("name", _contract_names())
def test_controller_contract(name: str, guarded_buffers: GuardedNumpy) -> None:
    cfg = _config_for(name)
    sc = _contract_scenario(cfg)
    if type(cfg).scope == "vehicle":
        check_controller(cfg, scenario=sc)  # the user-callable contract test
    else:
        check_controller(cfg)  # the user-callable contract test, on its default set-up
    runs = [simulate(sc, duration=0.2) for _ in range(2)]
    assert guarded_buffers.overwritten() == [0] * len(guarded_buffers.buffers), (
        "the loop wrote past a buffer's end"
    )
    run = compile_controller(sc, initial_measurement(sc, build_model(sc)))
    names = run.diagnostic_names
    assert all(isinstance(n, str) and n for n in names)
    columns = ("t", *(c.name for c in sc.vehicle.record_columns(sc.actuator)))
    if sc.vehicle.model == "quarter_car":
        assert columns == RECORD_COLUMNS
    assert len(set(names)) == len(names) and not set(names) & set(columns)
    first, second = runs
    assert first.completed, first.message
    assert tuple(first.signals) == columns + tuple(names)
    n = round(0.2 / sc.simulation.dt) + 1
    for key, values in first.signals.items():
        assert values.shape == (n,), key
        # bit-identical on a rerun
        np.testing.assert_array_equal(values, second[key], err_msg=key)
        if run.compiled[0].margin_index < 0 and key in FUNNEL_COLUMNS:
            assert not np.any(np.isnan(values)), key  # +-inf: no funnel
        else:
            assert np.all(np.isfinite(values)), key
    assert first.online_metrics == second.online_metrics


# == 15. the proposed controller and the sprung mass ==================================


@pytest.mark.parametrize(
    "mass",
    [
        450.0,
        500.0,
        550.0,
        600.0,
        650.0,
    ],
)
def test_proposed_keeps_e1_in_the_funnel_for_constant_masses(mass: float) -> None:
    sc = paper_scenario("proposed").with_updates(
        {"plant.sprung_mass": mass, "disturbances.mass_variation": {"type": "zero"}}
    )
    r = simulate(sc, record_every=0, on_error="return")
    margin = r.online_metrics["full"].get("ppf_min_margin", math.nan)
    print(f"m_s = {mass:g} kg: status {r.status}, min PPF margin {margin:.3g} m")
    assert r.completed, r.message
    assert margin > 0.0


# == measured signals ====================================================================


@pytest.mark.parametrize("name", ["eso_backstepping", "proposed"])
@pytest.mark.parametrize("wheels", ["measured", "unmeasured"])
def test_observer_controllers_read_only_their_measured_channels(name: str, wheels: str) -> None:
    """x1 always; x3, x4 only when the wheel states are measured; never x2, P_as, x2''."""
    sc = paper_scenario(name).with_updates({"controller.wheel_states": wheels})
    ctrl = corner_controller(sc)
    y = np.array([0.02, 0.1, 0.01, 0.2, 6.0e4, 1.0, 2.0])

    def u_of(yy: np.ndarray) -> float:
        state = ctrl.initial_state.copy()
        diag = np.zeros(len(ctrl.diagnostic_names))
        u, status = ctrl.step(0.3, yy, state, ctrl.params, 1e-4, diag)
        assert status == 0
        return float(u)

    base = u_of(y)
    never = {1: 0.7, 4: 9.0e4, 6: -3.0}  # z_s_dot, p_as, z_s_ddot: not measured
    wheel = {2: -0.01, 3: -0.4}  # z_u, z_u_dot
    for i, v in never.items():
        yy = y.copy()
        yy[i] = v
        assert u_of(yy) == base, (name, wheels, i)
    for i, v in wheel.items():
        yy = y.copy()
        yy[i] = v
        assert (u_of(yy) == base) == (wheels == "unmeasured"), (name, wheels, i)
    yy = y.copy()
    yy[0] = 0.021
    assert u_of(yy) != base  # x1 is always used


def test_controllers_are_built_from_the_nominal_plant(monkeypatch: pytest.MonkeyPatch) -> None:
    """The true mean mass and k_ap never reach a controller: it gets its nominal mass."""
    sc = paper_scenario("proposed").with_updates({"plant.sprung_mass": 640.0})
    assert sc.plant.bellow_stiffness == 2000.0
    cls = type(sc.controller)
    real = cls.build
    seen: list[Any] = []

    def spy(self: Any, plant: Any, *args: Any, **kwargs: Any) -> Any:
        seen.append(plant)
        return real(self, plant, *args, **kwargs)

    monkeypatch.setattr(cls, "build", spy)
    simulate(sc, duration=0.01)
    assert len(seen) == 1
    # unset, the design mass is the vehicle's nominal one: Table 1's 550 kg, not the true
    assert sc.controller.nominal_sprung_mass is None
    assert seen[0].sprung_mass == sc.vehicle.nominal_mass(sc) == 550.0 != sc.plant.sprung_mass
    assert seen[0].bellow_stiffness == 0.0
    assert seen[0].spring_stiffness == sc.plant.spring_stiffness  # the known model stays
