"""The plant (eqs. 1-11) and its RK4 integration against closed forms.

Every reference here is built in the test from the parameters, independently of the
quarter car's compiled model (``vehicles/quarter_car.py``): the linear 2-DOF quarter
car's state-space matrices, its frequency response and matrix exponential, the pressure
equation (8), the tire force (2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import STATE, end_state, scenario
from pneumatic_suspension import paper_scenario, simulate
from pneumatic_suspension.result import SimulationResult
from pneumatic_suspension.simulator import build_model
from pneumatic_suspension.vehicles.compiled import dynamics

# Table 1 with the paper's k_ap (bellow stiffness): a missing k_ap would show.
PLANT = {
    "sprung_mass": 550.0,
    "unsprung_mass": 60.0,
    "spring_stiffness": 16000.0,
    "damper_coefficient": 2300.0,
    "tire_stiffness": 145000.0,
    "tire_damping": 1100.0,
    "bellow_stiffness": 2000.0,
}
ZERO_ROAD = {"type": "step", "height": 0.0}
NO_DISTURBANCES = {
    "body": {"type": "zero"},
    "pressure": {"type": "zero"},
    "mass_variation": {"type": "zero"},
}


def linear_quarter_car() -> tuple[np.ndarray, np.ndarray]:
    """``x' = A x + B [z_r, z_r_dot]`` for ``x = (z_s, z_s_dot, z_u, z_u_dot)``, p = 0."""
    ms, mu = PLANT["sprung_mass"], PLANT["unsprung_mass"]
    k = PLANT["spring_stiffness"] + PLANT["bellow_stiffness"]
    c = PLANT["damper_coefficient"]
    kt, ct = PLANT["tire_stiffness"], PLANT["tire_damping"]
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k / ms, -c / ms, k / ms, c / ms],
            [0.0, 0.0, 0.0, 1.0],
            [k / mu, c / mu, -(k + kt) / mu, -(c + ct) / mu],
        ]
    )
    b = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [kt / mu, ct / mu]])
    return a, b


def static_load(result: SimulationResult) -> float:
    """The contact force at the state 0 (N): the preload of the *mean* sprung mass.

    The coordinates are measured from the mean mass's equilibrium, so the contact force
    is ``static_load - F_t`` whatever the mass variation does.
    """
    p = result.scenario.plant
    return (p.sprung_mass + p.unsprung_mass) * p.gravity


def linear_tire_force(result: SimulationResult) -> np.ndarray:
    p = result.scenario.plant
    return p.tire_stiffness * (result["z_u"] - result["z_r"]) + p.tire_damping * (
        result["z_u_dot"] - result["z_r_dot"]
    )


# -- 1. linear passive quarter car: steady state against its transfer function --------


@pytest.mark.parametrize("frequency", [1.0, 2.0, 8.0, 12.0])
def test_sine_steady_state_matches_transfer_function(frequency: float) -> None:
    amplitude = 0.005
    w = 2.0 * math.pi * frequency
    sc = scenario(
        plant=PLANT,
        road={"type": "sine", "amplitude": amplitude, "frequency": frequency},
        initial_state={"z_s": 0.0, "p_as": 0.0},  # p(0) = 0, u = 0: p stays 0
    )
    r = simulate(sc, duration=12.0)
    assert r.completed
    assert np.all(r["p_as"] == 0.0), "the pressure left 0 with u = 0 and p(0) = 0"
    assert np.max(r["F_t"]) < static_load(r), "lift-off would make it nonlinear"
    np.testing.assert_array_equal(r["F_t"], linear_tire_force(r))

    a, b = linear_quarter_car()
    # z_r = amp sin(wt) = Re(-j amp e^{jwt}), z_r_dot = Re(jw (-j amp) e^{jwt})
    x_hat = np.linalg.solve(1j * w * np.eye(4) - a, b @ np.array([1.0, 1j * w])) * (-1j * amplitude)

    window = r.t >= 10.0  # 2 s: whole periods at every frequency, transients < 1e-8
    t = r.t[window]
    design = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    for index, name in ((0, "z_s"), (2, "z_u")):
        (s, c, _), *_ = np.linalg.lstsq(design, r[name][window], rcond=None)
        fitted = c - 1j * s  # y = s sin + c cos = Re((c - js) e^{jwt})
        amp_err = abs(fitted) / abs(x_hat[index]) - 1.0
        phase_err = float(np.angle(fitted / x_hat[index]))
        assert abs(amp_err) < 1e-4, f"{name} at {frequency} Hz: amplitude error {amp_err:.3g}"
        assert abs(phase_err) < 1e-3, f"{name} at {frequency} Hz: phase error {phase_err:.3g}"


# -- 2. free response against the matrix exponential -----------------------------------


def test_free_response_matches_matrix_exponential() -> None:
    x0 = np.array([0.05, -0.1, 0.01, 0.2])
    sc = scenario(
        plant=PLANT,
        road=ZERO_ROAD,
        initial_state=dict(zip(STATE, [*x0, 0.0], strict=True)),
    )
    r = simulate(sc, duration=1.0, record_every=10)
    assert r.completed
    assert np.max(r["F_t"]) < static_load(r)
    a, _ = linear_quarter_car()
    sim = np.column_stack([r[n] for n in STATE[:4]])
    exact = np.array([expm(a * t) @ x0 for t in r.t])
    err = np.max(np.abs(sim - exact))
    assert err < 1e-8, f"max |x_rk4 - expm(A t) x0| = {err:.3g}"
    assert np.all(r["p_as"] == 0.0)


# -- 3. RK4 is 4th order on the nonlinear plant (pressure active) ------------------------


def test_rk4_convergence_order() -> None:
    sc = paper_scenario("passive")  # pressure, mass variation, d(t), p(t): all smooth
    ref = simulate(sc, duration=1.0, dt=2.5e-5)
    assert np.max(ref["F_t"]) < static_load(ref), "lift-off kink would spoil order"
    scale = np.array([np.max(np.abs(ref[n])) for n in STATE])
    dts = (2e-3, 1e-3, 5e-4)
    errors = []
    for dt in dts:
        r = simulate(sc, duration=1.0, dt=dt)
        assert r.t[-1] == pytest.approx(1.0)
        errors.append(float(np.max(np.abs(end_state(r) - end_state(ref)) / scale)))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(dts) - 1)]
    print(f"RK4 scaled end-state errors {errors}, observed orders {orders}")
    for order in orders:
        assert 3.8 <= order <= 4.2, f"observed orders {orders} (errors {errors})"


# -- 4. static equilibrium ---------------------------------------------------------------


def test_static_equilibrium_stays_still() -> None:
    sc = paper_scenario("passive").with_updates(
        {
            "road": ZERO_ROAD,
            "disturbances.body": {"type": "zero"},
            "disturbances.pressure": {"type": "zero"},
            # the mass still varies: in the paper's model (no weight change) it only
            # scales the inertia, so the equilibrium stays an equilibrium
            "initial_state": dict.fromkeys(STATE, 0.0),
        }
    )
    r = simulate(sc, duration=2.0)
    assert r.completed
    for name in (*STATE, "z_s_ddot", "z_u_ddot", "F_t"):
        assert np.max(np.abs(r[name])) < 1e-12, name


# -- the recorded accelerations are eq. (1) with k_ap, F_a, d(t), lift-off -------------


@pytest.mark.parametrize("weight_change", [False, True])
def test_recorded_accelerations_follow_equation_1(weight_change: bool) -> None:
    sc = paper_scenario("passive").with_updates({"plant.load_weight_change": weight_change})
    r = simulate(sc, duration=1.0)
    p = sc.plant
    m_s = r["m_s"]
    deflection = r["z_s"] - r["z_u"]
    susp = (p.spring_stiffness + p.bellow_stiffness) * deflection + p.damper_coefficient * (
        r["z_s_dot"] - r["z_u_dot"]
    )
    f_air = p.effective_area * r["p_as"]
    d = 0.1 * np.sin(2.0 * math.pi * r.t)  # the paper preset's body disturbance (m/s^2)
    a_s = (f_air - susp) / m_s + d
    if weight_change:
        a_s -= (m_s - p.sprung_mass) * p.gravity / m_s
    a_u = (susp - f_air - r["F_t"]) / p.unsprung_mass
    np.testing.assert_allclose(r["z_s_ddot"], a_s, rtol=0, atol=1e-12 * np.max(np.abs(a_s)))
    np.testing.assert_allclose(r["z_u_ddot"], a_u, rtol=0, atol=1e-12 * np.max(np.abs(a_u)))
    np.testing.assert_allclose(r["RSD"], deflection / p.rattle_space, rtol=1e-14, atol=0)
    # RTF: dynamic load over the static load of the weight the tire carries (eq. 12)
    dw = (m_s - p.sprung_mass) * p.gravity if weight_change else 0.0
    rtf = (r["F_t"] + dw) / (static_load(r) + dw)
    np.testing.assert_allclose(r["RTF"], rtf, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r["x5"], f_air / m_s, rtol=1e-14, atol=1e-300)


def test_plant_rhs_is_equations_1_to_11() -> None:
    """``dynamics`` at random states and voltages against an independent eq. (1)-(11)."""
    sc = paper_scenario("passive").with_updates({"plant.tire_liftoff": False})
    model = build_model(sc)
    p = sc.plant
    rng = np.random.default_rng(7)
    for _ in range(50):
        t = float(rng.uniform(0.0, 5.0))
        x = rng.normal(size=5) * np.array([0.05, 0.5, 0.02, 0.5, 5e4])
        u = float(rng.normal() * 5.0)
        m_s = 550.0 + 100.0 * math.sin(math.pi * t)
        z_r, z_r_dot = (
            0.02 * math.sin(4 * math.pi * t),
            0.02 * 4 * math.pi * math.cos(4 * math.pi * t),
        )
        d = 0.1 * math.sin(2 * math.pi * t)
        p_dist = 1000.0 + 2000.0 * math.sin(math.pi * t)
        k = p.spring_stiffness + p.bellow_stiffness
        susp = k * (x[0] - x[2]) + p.damper_coefficient * (x[1] - x[3])
        tire = p.tire_stiffness * (x[2] - z_r) + p.tire_damping * (x[3] - z_r_dot)
        height = p.air_spring_height + x[0] - x[2]
        # eq. (8): P' = kappa/h (R T sigma q u / A - P (z_s_dot - z_u_dot)) + p0 + p(t)
        rt = p.gas_constant * p.gas_temperature
        p_dot = (
            p.polytropic_index
            / height
            * (rt * p.valve_gain * u / p.effective_area - x[4] * (x[1] - x[3]))
        )
        expected = np.array(
            [
                x[1],
                (p.effective_area * x[4] - susp) / m_s + d,
                x[3],
                (susp - p.effective_area * x[4] - tire) / p.unsprung_mass,
                p_dot + p_dist,
            ]
        )
        got = dynamics(t, x, u, model)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


# -- 5. tire lift-off -------------------------------------------------------------------

# at t = 0.4 s the paper's sprung mass is 550 + 100 sin(0.4 pi) = 645 kg, far from its
# mean: the contact force must still be measured against the mean mass's preload
POTHOLE = {"type": "step", "height": -0.1, "start_time": 0.4, "rise_time": 0.02}


@pytest.mark.parametrize("weight_change", [False, True])
def test_tire_liftoff_caps_the_dynamic_force_at_the_static_load(weight_change: bool) -> None:
    sc = paper_scenario("passive").with_updates(
        {"road": POTHOLE, "plant.load_weight_change": weight_change}
    )
    r = simulate(sc, duration=1.0)
    assert r.completed
    load = static_load(r)
    linear = linear_tire_force(r)
    lifted = linear > load  # the contact force load - F_lin would be negative
    assert 50 < np.count_nonzero(lifted) < r.t.size - 50, "need both contact and lift-off"
    contact = load - r["F_t"]
    assert np.min(contact) == 0.0, "the contact force is never negative and 0 in the air"
    # exactly the linear force while in contact, exactly the static load when lifted
    np.testing.assert_array_equal(r["F_t"][~lifted], linear[~lifted])
    np.testing.assert_array_equal(r["F_t"][lifted], load)
    # the relative tire force reaches its limit 1 exactly at lift-off
    np.testing.assert_allclose(r["RTF"][lifted], 1.0, rtol=0, atol=1e-14)
    assert np.all(r["RTF"][~lifted] < 1.0)


def test_without_liftoff_the_tire_force_is_linear() -> None:
    sc = paper_scenario("passive").with_updates({"road": POTHOLE, "plant.tire_liftoff": False})
    r = simulate(sc, duration=0.6)
    linear = linear_tire_force(r)
    np.testing.assert_array_equal(r["F_t"], linear)
    assert np.count_nonzero(linear > static_load(r)) > 50, "the tire should pull the wheel down"
