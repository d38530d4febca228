"""The baseline controllers (skyhook, groundhook, hybrid, lqr) against their closed forms,
the inner pressure loop's inverse against the quarter car's rhs, the LQR and Kalman gains against
independent Riccati solutions, the filter's convergence, the ride against passive, and
their use from a scenario file, the command line and a sweep."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are, solve_discrete_are
from scipy.signal import cont2discrete

import pneumatic_suspension as ps
from pneumatic_suspension.controllers import _force_law, lqr
from pneumatic_suspension.controllers.interface import controller_from_dict
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.simulator import build_model, initial_measurement, nominal_corner
from pneumatic_suspension.sweeps import load_sweep, run_sweep
from pneumatic_suspension.vehicles import compiled as vehicle
from pneumatic_suspension.vehicles.quarter_car import corner_model

ROOT = Path(__file__).resolve().parents[1]
ISO_C = ROOT / "examples" / "scenarios" / "iso_c_baselines.toml"
BASELINES = ("skyhook", "groundhook", "hybrid", "lqr")
# a state off the equilibrium: z_s, z_s_dot, z_u, z_u_dot, p_as, z_u_ddot, z_s_ddot, deflection
Y_TEST = np.array([0.012, 0.31, -0.004, -0.83, 2.1e4, 3.7, -1.9, 0.016])


def _built(controller: dict, **updates):
    sc = load_scenario(ISO_C).with_updates({"controller": controller, **updates})
    run = compile_controller(sc, initial_measurement(sc, build_model(sc)))
    return sc, run.compiled[0]  # the quarter car's one corner


def _step(ctrl, y=Y_TEST):
    diag = np.zeros(len(ctrl.diagnostic_names))
    state = ctrl.initial_state.copy()
    y = ctrl.mask(y)
    u, status = ctrl.step(0.0, y, state, ctrl.params, 1e-4, diag)
    return u, status, dict(zip(ctrl.diagnostic_names, diag, strict=True))


@pytest.mark.parametrize(
    ("controller", "f_expected"),
    [
        # F_des = -c_body z_s_dot + c_wheel z_u_dot + beta c_a (z_s_dot - z_u_dot), c_a = 2300
        ({"name": "skyhook", "c_sky": 2500.0, "damper_cancellation": 0.0}, -2500.0 * 0.31),
        ({"name": "skyhook", "c_sky": 2500.0, "damper_cancellation": 0.5},
         -2500.0 * 0.31 + 0.5 * 2300.0 * (0.31 + 0.83)),
        ({"name": "groundhook", "c_gnd": 800.0, "damper_cancellation": 0.0}, 800.0 * -0.83),
        ({"name": "hybrid", "c_sky": 2500.0, "c_gnd": 800.0, "alpha": 0.3,
          "damper_cancellation": 0.2},
         0.3 * -2500.0 * 0.31 + 0.7 * 800.0 * -0.83 + 0.2 * 2300.0 * (0.31 + 0.83)),
    ],
)  # fmt: skip
def test_force_laws_against_their_closed_forms(controller: dict, f_expected: float) -> None:
    _, ctrl = _built(controller, **{"actuator.voltage_limit": None})
    u, status, diag = _step(ctrl)
    assert status == 0
    assert diag["F_des"] == pytest.approx(f_expected, rel=1e-13)
    assert diag["p_des"] == pytest.approx(f_expected / 0.0047, rel=1e-13)
    assert u == diag["u_demand"]


def test_skyhook_pushes_against_the_body_velocity() -> None:
    _, ctrl = _built({"name": "skyhook", "damper_cancellation": 0.0})
    y = np.zeros(8)
    y[1] = 0.2  # body moving up, everything else at rest: force down, pressure to drop
    _, _, diag = _step(ctrl, y)
    assert diag["F_des"] < 0.0 and diag["u_demand"] < 0.0


@pytest.mark.parametrize("feedforward", [True, False])
def test_inner_loop_inverts_the_pressure_dynamics(feedforward: bool) -> None:
    """The computed u fed into the plant's rhs gives p_as' = p_des' + k_p (p_des - p_as)."""
    sc, ctrl = _built(
        {"name": "hybrid", "pressure_gain": 77.0, "rate_feedforward": feedforward},
        **{"actuator.voltage_limit": None},
    )
    u, _, diag = _step(ctrl)
    model = build_model(sc)
    dx = vehicle.dynamics(0.0, Y_TEST[:5], u, model)
    cfg = sc.controller
    c_b, c_w = (
        cfg.alpha * cfg.c_sky - cfg.damper_cancellation * 2300.0,
        ((1 - cfg.alpha) * cfg.c_gnd - cfg.damper_cancellation * 2300.0),
    )
    p_des_dot = (-c_b * Y_TEST[6] + c_w * Y_TEST[5]) / 0.0047 if feedforward else 0.0
    wanted = p_des_dot + 77.0 * (diag["p_des"] - Y_TEST[4])
    assert dx[4] == pytest.approx(wanted, rel=1e-12)


def test_inner_loop_with_a_static_pressure_inverts_its_compression_term() -> None:
    """static_pressure p0 adds p0 (z_s_dot - z_u_dot) to the inflow: checked against eq. 8
    evaluated with the pressure p_as + p0 (the quarter car's rhs, on the nominal corner
    with the paper's actuator, at the state with p_as + p0)."""
    p = nominal_corner(load_scenario(ISO_C))
    model = corner_model(p)
    p0, p_des, p_des_dot = 3.0e5, 1.5e4, -2.0e5
    defl, rate = Y_TEST[0] - Y_TEST[2], Y_TEST[1] - Y_TEST[3]
    u = _force_law.pressure_loop_voltage(
        p_des, p_des_dot, Y_TEST[4], defl, rate, 40.0, p0,
        p.polytropic_index, p.gas_constant * p.gas_temperature, p.valve_gain,
        p.air_spring_height, p.effective_area,
    )  # fmt: skip
    x = Y_TEST[:5].copy()
    x[4] += p0
    dx = np.empty(5)
    exo = (p.sprung_mass, 0.0, 0.0, 0.0, 0.0, 0.0, ())  # at rest, no disturbance
    vehicle.rhs(model, x, np.array([u]), exo, dx)
    assert dx[4] == pytest.approx(p_des_dot + 40.0 * (p_des - Y_TEST[4]), rel=1e-12)


def test_the_force_laws_clip_to_the_voltage_limit() -> None:
    _, ctrl = _built({"name": "skyhook", "c_sky": 1.0e5})
    u, _, diag = _step(ctrl)
    assert abs(diag["u_demand"]) > 10.0 and u == math.copysign(10.0, diag["u_demand"])


# -- lqr --------------------------------------------------------------------------------


def test_linear_model_matches_the_hand_linearisation() -> None:
    q = nominal_corner(load_scenario(ISO_C))
    a, b, e = lqr.linear_model(q)
    m, mu, ks, ca, kt, ct = 550.0, 60.0, 16000.0, 2300.0, 145000.0, 1100.0
    area = 0.0047
    want = np.array([
        [0, 1, 0, 0, 0],
        [-ks / m, -ca / m, ks / m, ca / m, area / m],
        [0, 0, 0, 1, 0],
        [ks / mu, ca / mu, -(ks + kt) / mu, -(ca + ct) / mu, -area / mu],
        [0, 0, 0, 0, 0],
    ])  # fmt: skip
    np.testing.assert_allclose(a, want, rtol=1e-8, atol=1e-9)
    g = 1.4 / 0.18 * 287.5 * 293.15 * q.valve_gain / area  # eq. 8: Pa/s per V
    np.testing.assert_allclose(b[:, 0], [0, 0, 0, 0, g], rtol=1e-9)
    np.testing.assert_allclose(e, [[0, 0], [0, 0], [0, 0], [kt / mu, ct / mu], [0, 0]],
                               rtol=1e-8, atol=1e-9)  # fmt: skip


def test_lqr_gain_against_scipy_riccati() -> None:
    cfg = controller_from_dict({"name": "lqr", "q_acc": 2.0, "q_susp": 50.0, "r_u": 1e-3})
    q = nominal_corner(load_scenario(ISO_C))
    a, b, _ = lqr.linear_model(q)
    cz = np.vstack([a[1], [1, 0, -1, 0, 0], [0, 0, 1, 0, 0]])
    qq = cz.T @ np.diag([2.0, 50.0, cfg.q_tire]) @ cz
    x = solve_continuous_are(a, b, qq, np.array([[1e-3]]))
    k = (b.T @ x) / 1e-3
    np.testing.assert_allclose(cfg.gain(q), k, rtol=1e-6)
    assert np.all(np.linalg.eigvals(a - b @ k).real < 0.0)


def test_kalman_gain_against_scipy_riccati() -> None:
    cfg = controller_from_dict("lqr")
    q = nominal_corner(load_scenario(ISO_C))
    ts = 1e-3
    ad, bd, c, m = cfg.estimator(q, ts)
    a, b, e = lqr.linear_model(q)
    t = lqr.RELATIVE
    a_xi = t @ a @ np.linalg.inv(t)
    g = np.column_stack([t @ e[:, 1] - np.eye(5)[2], np.eye(5)[1], np.eye(5)[4]])
    ad2, gd, *_ = cont2discrete((a_xi, g, c, 0.0), ts)
    np.testing.assert_allclose(ad, ad2, rtol=1e-12, atol=1e-14)
    qn = np.diag([cfg.road_intensity, cfg.body_noise, cfg.pressure_noise]) / ts
    rn = np.diag([cfg.acc_noise, cfg.deflection_noise, cfg.pressure_noise_std]) ** 2
    p = solve_discrete_are(ad.T, c.T, gd @ qn @ gd.T, rn)  # the prior covariance
    m2 = p @ c.T @ np.linalg.inv(c @ p @ c.T + rn)
    np.testing.assert_allclose(m, m2, rtol=1e-5, atol=1e-12)
    assert np.all(np.abs(np.linalg.eigvals(ad - ad @ m @ c)) < 1.0)


def test_kalman_estimate_converges_on_the_linear_plant() -> None:
    """The step driven by the discrete linear plant it was designed on (no noise, road at
    zero), from a wrong initial estimate: the estimate converges to the state."""
    sc, ctrl = _built({"name": "lqr"})
    cfg = sc.controller
    ts = 1e-4
    ad, bd, c, _ = cfg.estimator(nominal_corner(sc), ts)
    xi = np.array([0.01, 0.2, 0.003, -0.5, 5.0e3])  # true relative state
    state = np.zeros(5)  # the filter's prior: wrong
    diag = np.zeros(len(ctrl.diagnostic_names))
    err0 = None
    for k in range(10000):  # 1 s: the slowest estimator mode decays at 33 1/s
        y = np.full(7, np.nan)
        y[ps.Y.z_s], y[ps.Y.z_u], y[ps.Y.p_as] = xi[0], 0.0, xi[4]
        y[ps.Y.z_s_ddot] = c[0] @ xi
        u, _ = ctrl.step(k * ts, y, state, ctrl.params, ts, diag)
        est = diag[:5]
        if err0 is None:
            err0 = np.abs(est - xi)
        xi = ad @ xi + bd[:, 0] * u
    scale = np.array([1e-3, 1e-2, 1e-3, 1e-2, 1e2])
    assert np.all(np.abs(state - xi) / scale < 1e-6), (state, xi)
    assert np.any(err0 / scale > 1.0)  # it did start wrong


def test_lqr_without_python_control_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(ValueError, match=r"lqr.*python-control.*pip install"):
        _built({"name": "lqr"})


# -- ride, scenario file, command line, sweep -----------------------------------------------


def test_every_baseline_rides_better_than_passive_on_iso_c() -> None:
    """ISO 8608 class C at 20 m/s, ideal valve at +-10 V: steady weighted RMS body
    acceleration below the passive car's (the default gains)."""
    sc = load_scenario(ISO_C)

    def ride(name: str) -> float:
        r = ps.simulate(sc.with_updates({"controller": {"name": name}}), record_every=0)
        assert r.completed, r.message
        return r.online_metrics["steady"]["rms_acc_weighted"]

    passive = ride("passive")
    ratios = {name: ride(name) / passive for name in BASELINES}
    print(ratios)
    assert all(v < 0.9 for v in ratios.values()), ratios


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pneumatic_suspension.cli", *args],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip


def test_baselines_from_the_cli_a_scenario_file_and_a_sweep(tmp_path: Path) -> None:
    out = tmp_path / "sky"
    p = _cli("simulate", str(ISO_C), "--controller", "lqr", "--duration", "0.3",
             "--out", str(out), "--no-plots")  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert json.loads((out / "metrics.json").read_text())
    r = ps.simulate(ISO_C, duration=0.3)  # the file names skyhook
    assert r.completed and r.scenario.controller.name == "skyhook"
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'name = "baselines"\nbase = "{ISO_C}"\n[grid]\n'
        '"controller" = ["skyhook", "groundhook", "hybrid", "lqr"]\n'
        '[fixed]\n"simulation.duration" = 0.3\n"simulation.dt" = 1e-3\n'
    )
    df = run_sweep(load_sweep(sweep), tmp_path / "sweep", workers=1)
    assert sorted(df["controller.name"]) == sorted(BASELINES)
    assert (df["status"] == "ok").all()
