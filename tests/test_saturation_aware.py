"""The saturation-aware controller: its reference car against an independent ODE
solution, the anti-windup signals (zero without saturation, the closed form of their
update with it), the widening funnel never crossed on a saturating run and returning to
its prescribed shape, the feasible start-up rate and the dead-band inverse in closed
form, and the ride against passive on the real valve."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pneumatic_suspension as ps
from pneumatic_suspension.actuators import port_opening
from pneumatic_suspension.controllers import saturation_aware as sa
from pneumatic_suspension.controllers.interface import CompiledController
from pneumatic_suspension.controllers.ppf import PrescribedPerformance
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.scenario import Scenario, load_scenario
from pneumatic_suspension.simulator import build_model, initial_measurement, nominal_corner

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / "examples" / "scenarios" / "real_valve.toml"
VALVE_CONTROLLER = {"name": "saturation_aware"}  # static charge, overlap from [actuator]
Y_TEST = np.array([0.012, 0.31, -0.004, -0.83, 2.1e4, 3.7, -1.9, 0.016])


def _real(**updates):
    return load_scenario(REAL).with_updates({"controller": VALVE_CONTROLLER, **updates})


def corner_controller(sc: Scenario) -> CompiledController:
    """The controller the simulator builds for the quarter car's one corner."""
    return compile_controller(sc, initial_measurement(sc, build_model(sc))).compiled[0]


def packed(sc: Scenario) -> dict:
    """The controller's parameters as the simulator packs them for the corner."""
    cfg = sc.controller.for_actuator(sc.actuator)
    ts = sc.simulation.dt * sc.simulation.steps_per_sample
    return cfg.parameters(nominal_corner(sc), ts, sc.actuator.limit)


def test_reference_car_matches_an_independent_ode_solution() -> None:
    """z_ref recorded in a run equals the reference car's ODE solved by scipy on the
    recorded wheel (held with its velocity over each sample, as the step assumes)."""
    sc = _real(**{
        "simulation.duration": 1.5, "sensors.z_u": 0.0, "sensors.z_u_dot": 0.0,
        "sensors.resolution.z_u": 0.0, "controller.reference_coupling": 0.0,
    })  # fmt: skip
    r = ps.simulate(sc, record_every=1)
    cfg = sc.controller
    plant = sc.plant
    k_ref = cfg.stiffness_ratio * (plant.spring_stiffness + sa.gas_stiffness(plant, 4.0e5))
    c_sky = cfg.sky_damping
    c_ref = (1.0 - cfg.damper_cancellation) * plant.damper_coefficient
    m = nominal_corner(sc).sprung_mass  # the mass the design is for (unset: the car's)
    ts = sc.simulation.dt * sc.simulation.steps_per_sample
    n = int(round(1.5 / ts))
    every = sc.simulation.steps_per_sample
    z_u, z_u_dot, z_ref = r["z_u"][::every], r["z_u_dot"][::every], r["z_ref"][::every]
    x = np.array([r["z_s"][0], 0.0])
    for k in range(n - 1):
        zu, zud = z_u[k], z_u_dot[k]

        def f(t, q, zu=zu, zud=zud):
            wheel = zu + t * zud
            acc = -(k_ref * (q[0] - wheel) + c_sky * q[1] + c_ref * (q[1] - zud)) / m
            return [q[1], acc]

        x = solve_ivp(f, (0.0, ts), x, rtol=1e-12, atol=1e-15).y[:, -1]
        assert z_ref[k + 1] == pytest.approx(x[0], rel=1e-7, abs=1e-12)
    assert np.max(np.abs(z_ref)) > 1e-4  # the reference moved


def test_reference_coupling_pulls_the_reference_onto_the_body() -> None:
    """w_c adds w_c^2 (z_s - z_ref) + 2 w_c (z_s' - z_ref'): a strong pull keeps z_ref on
    the body (a wrong sign would push it away), none leaves it on its own."""
    e = {}
    for wc in (0.0, 300.0):
        sc = _real(**{"simulation.duration": 2.0, "controller.reference_coupling": wc})
        r = ps.simulate(sc, record_every=10)
        e[wc] = np.max(np.abs(r["z_s"] - r["z_ref"])) / np.max(np.abs(r["z_s"]))
    assert e[300.0] < 0.02 < e[0.0]


def test_no_saturation_no_windup_and_the_paper_funnel() -> None:
    """Without a valve limit the compensating signals and the widening stay exactly 0."""
    sc = load_scenario(ROOT / "examples" / "scenarios" / "iso_c_baselines.toml").with_updates(
        {"controller": {"name": "saturation_aware"}, "actuator.voltage_limit": None,
         "simulation.duration": 2.0}
    )  # fmt: skip
    r = ps.simulate(sc, record_every=10)
    assert np.all(r["xi2"] == 0.0) and np.all(r["xi3"] == 0.0)
    assert np.all(r["rho_w"] == 0.0)
    ppf = sc.controller.ppf
    np.testing.assert_allclose(r["rho"], ppf.width(r.t), rtol=1e-12)


def test_anti_windup_update_in_closed_form() -> None:
    """One saturated step: xi3 grows by (1 - e^(-k3 h)) / k3 g (sat(u) - u), xi2 by
    its closed form, and eq. 46's -z2 is replaced by -(z2 - xi2)."""
    sc = _real(**{"actuator.voltage_limit": 0.5, "controller.widening_gain": 0.0})
    ctrl = corner_controller(sc)
    state = ctrl.initial_state.copy()
    xi2_0, xi3_0 = 0.01, -0.3
    state[sa.XI2], state[sa.XI3] = xi2_0, xi3_0
    diag = np.zeros(len(ctrl.diagnostic_names))
    h = 1e-3
    y = ctrl.mask(Y_TEST)
    u_out, status = ctrl.step(0.0, y, state, ctrl.params, h, diag)
    d = dict(zip(ctrl.diagnostic_names, diag, strict=True))
    assert status == 0
    u = d["u_demand"]
    assert abs(u) > 0.5  # it saturates
    cfg = sc.controller
    plant = sc.plant
    h_bellow = plant.air_spring_height + Y_TEST[0] - Y_TEST[2]
    g = (plant.polytropic_index * plant.gas_constant * plant.gas_temperature * plant.valve_gain) / (
        nominal_corner(sc).sprung_mass * h_bellow
    )
    k2, k3 = cfg.k2, cfg.k3
    expect3 = math.exp(-k3 * h) * xi3_0 + (1 - math.exp(-k3 * h)) / k3 * g * (
        math.copysign(0.5, u) - u
    )
    expect2 = math.exp(-k2 * h) * xi2_0 + (1 - math.exp(-k2 * h)) / k2 * xi3_0
    assert state[sa.XI3] == pytest.approx(expect3, rel=1e-12)
    assert state[sa.XI2] == pytest.approx(expect2, rel=1e-12)
    # the same state with xi2 = 0 (and no widening, gamma_w = 0) changes the demand by
    # exactly xi2 / g
    state2 = ctrl.initial_state.copy()
    state2[sa.XI3] = xi3_0
    diag2 = np.zeros_like(diag)
    ctrl.step(0.0, y, state2, ctrl.params, h, diag2)
    u2 = dict(zip(ctrl.diagnostic_names, diag2, strict=True))["u_demand"]
    assert u - u2 == pytest.approx(xi2_0 / g, rel=1e-9)


def test_dead_band_inverse_gives_the_commanded_opening() -> None:
    """Through the spool's overlap, the opening of the sent voltage is sat(u) / full scale."""
    sc = _real()
    ctrl = corner_controller(sc)
    for y in (Y_TEST, -Y_TEST):
        state = ctrl.initial_state.copy()
        diag = np.zeros(len(ctrl.diagnostic_names))
        u_out, _ = ctrl.step(0.0, ctrl.mask(y), state, ctrl.params, 1e-3, diag)
        u = dict(zip(ctrl.diagnostic_names, diag, strict=True))["u_demand"]
        u_sat = min(max(u, -10.0), 10.0)
        assert port_opening(u_out / 10.0, 0.03) == pytest.approx(u_sat / 10.0, rel=1e-12)
        assert abs(u_out) > abs(u_sat) or abs(u_sat) == 10.0


def test_feasible_phi_caps_the_start_up_jerk() -> None:
    plant = nominal_corner(load_scenario({}))  # the paper's car, designed for 550 kg
    ppf = PrescribedPerformance(rho_0=0.5, rho_inf=0.01, phi=20.0)
    jerk = sa.valve_jerk_authority(plant, 10.0)
    g = 1.4 * 287.5 * 293.15 * plant.valve_gain / (550.0 * 0.18)
    assert jerk == pytest.approx(10.0 * g, rel=1e-12)
    phi = sa.feasible_phi(ppf, jerk, 0.5)
    assert phi**3 * (0.5 - 0.01) == pytest.approx(0.5 * jerk, rel=1e-12)
    assert sa.feasible_phi(ppf, math.inf, 0.5) == 20.0
    loose = PrescribedPerformance(rho_0=0.06, rho_inf=0.05, phi=1.5)
    assert sa.feasible_phi(loose, jerk, 0.5) == 1.5


def test_widening_returns_at_its_decay_rate_without_saturation() -> None:
    """rho_w' = -lambda_w rho_w + gamma_w |xi2|: with xi2 = 0 it decays (one Euler step)."""
    sc = _real(**{"actuator.voltage_limit": 1.0e3})
    ctrl = corner_controller(sc)
    state = ctrl.initial_state.copy()
    state[sa.RW] = 0.1
    diag = np.zeros(len(ctrl.diagnostic_names))
    h = 1e-3
    ctrl.step(0.0, ctrl.mask(Y_TEST * 0.01), state, ctrl.params, h, diag)
    lam = sc.controller.widening_decay
    assert state[sa.RW] == pytest.approx(0.1 - h * lam * 0.1, rel=1e-12)
    assert state[sa.XI2] == 0.0


def test_funnel_widens_under_saturation_and_is_never_crossed() -> None:
    """A class D road at 30 m/s on a +-3 V valve saturates: the run completes and e1
    stays inside the (widened) funnel at every sample."""
    sc = _real(**{
        "road.road_class": "D", "road.speed": 30.0, "actuator.voltage_limit": 3.0,
        "simulation.duration": 4.0,
    })  # fmt: skip
    r = ps.simulate(sc, record_every=10)
    assert r.status == "ok"
    assert np.max(np.abs(r["u_demand"])) > 3.0  # saturated
    assert np.max(r["rho_w"]) > 0.0  # widened
    assert np.min(r["ppf_margin"]) > 0.0  # never crossed
    assert np.all(np.abs(r["e1"]) < r["ppf_upper"])


def test_rides_better_than_passive_on_the_real_valve() -> None:
    """Real valve, noisy sensors, ISO class C at 25 m/s: better than the closed valve."""
    sc = _real(**{"simulation.duration": 6.0})
    acc = ps.simulate(sc, record_every=0).online_metrics["steady"]["rms_acc_weighted"]
    passive = ps.simulate(sc, controller="passive", record_every=0)
    ref = passive.online_metrics["steady"]["rms_acc_weighted"]
    assert acc < 0.85 * ref


def test_scenario_round_trip_with_the_valve_settings_unset() -> None:
    """Unset static charge/overlap survive a dump and reload (sweeps and tune do that)."""
    sc = _real()
    again = load_scenario(sc.to_dict())
    assert again.controller == sc.controller and again.controller.static_pressure is None
    # unset: the design takes them from the corner's actuator (the valve)
    p = packed(again)
    assert (p["static_pressure"], p["dead_band"], p["full_scale_voltage"]) == (4.0e5, 0.03, 10.0)
    # set values are kept, also on the ideal actuator
    values = {"static_pressure": 4.0e5, "dead_band": 0.03, "full_scale_voltage": 10.0}
    ideal = load_scenario({"controller": {**again.controller.model_dump(), **values}})
    assert ideal.actuator.model == "ideal"
    assert packed(ideal)["static_pressure"] == 4.0e5
    fresh = load_scenario({"controller": {"name": "saturation_aware"}})
    assert packed(fresh)["dead_band"] == 0.0
