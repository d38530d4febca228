"""ECU timing and the ablations (issue 18, items 2 and 5): the realistic study at 1 kHz
with a one-sample delay and its 10 kHz twin, the ``for_simulation`` hook that gives
``mpc`` the scenario's computation delay, the ablation switches of ``saturation_aware``
(each changes the run where its part acts; the defaults are today's design to the
bit), the design's nominal damper (a worn damper it does not know), and ``lqr``'s Kalman
filter at 1 kHz against scipy's Riccati solution."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.commands.sweep import robustness_sweep_path
from pneumatic_suspension.controllers import controller_from_dict
from pneumatic_suspension.controllers import saturation_aware as sa
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.simulator import build_model, initial_measurement, nominal_corner
from pneumatic_suspension.sweeps import expand_sweep, load_sweep

ROOT = Path(__file__).resolve().parents[1]
STUDY = robustness_sweep_path(realistic=True)
STUDY_10KHZ = ROOT / "examples" / "sweeps" / "robustness_real_10khz.toml"
REAL = ROOT / "examples" / "scenarios" / "real_valve.toml"
CONTROLLERS = ["passive", "skyhook", "groundhook", "hybrid", "lqr", "proposed",
               "saturation_aware", "mpc", "learned"]  # fmt: skip


# -- the shipped studies --------------------------------------------------------------------


def test_the_realistic_study_runs_every_controller_at_1_khz_with_a_one_sample_delay() -> None:
    plan = expand_sweep(load_sweep(STUDY))
    assert plan.n_scenarios == 9 * 5 * 4 * 3 == 540
    rows = [plan.scenario_dict(i) for i in range(plan.n_scenarios)]
    assert sorted({r["controller"]["name"] for r in rows}) == sorted(CONTROLLERS)
    for r in rows:
        sim = r["simulation"]
        assert (sim["dt"], sim["sample_period"], sim["command_delay"]) == (1e-4, 1e-3, 1)
        assert r["sensors"]["preview_noise"] == 2e-3
    sc = ps.load_scenario(next(r for r in rows if r["controller"]["name"] == "mpc"))
    assert sc.controller.preview and sc.controller.command_delay is None  # the scenario's


def test_the_10_khz_twin_is_the_study_without_the_ecu_timing_and_mpc() -> None:
    one, ten = (tomllib.loads(p.read_text()) for p in (STUDY, STUDY_10KHZ))
    assert one["base_scenario"]["simulation"].pop("sample_period") == 1e-3
    assert one["base_scenario"]["simulation"].pop("command_delay") == 1
    assert one["base_scenario"]["sensors"].pop("preview_noise") == 2e-3  # mpc's sensor
    assert one["grid"]["controller"][-2:] == ["mpc", "learned"]
    del one["grid"]["controller"][-2:]
    for key in ("name", "description"):
        assert one.pop(key) != ten.pop(key)
    assert one == ten
    plan = expand_sweep(load_sweep(STUDY_10KHZ))
    assert plan.n_scenarios == 420
    assert "sample_period" not in plan.scenario_dict(0)["simulation"]


# -- the for_simulation hook: mpc reads the scenario's delay --------------------------------


def _mpc_scenario(delay: int, **controller: Any) -> ps.Scenario:
    data = expand_sweep(load_sweep(STUDY)).scenario_dict(0)
    data["simulation"].update(duration=0.25, command_delay=delay)
    return ps.load_scenario(data).with_updates({"controller": {"name": "mpc", **controller}})


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_mpc_designs_for_the_scenarios_command_delay(delay: int) -> None:
    pytest.importorskip("osqp")
    sc = _mpc_scenario(delay)
    run = compile_controller(sc, initial_measurement(sc, build_model(sc)))
    assert run.config.command_delay == delay
    assert run.control.delay == delay
    ctrl = run.compiled[0].python  # the running MPC (with preview)
    assert len(ctrl.sent) == delay + 1  # the commands sent but not yet applied
    # the design model carries max(delay, 1) registers of the commands (docs/controllers.md)
    assert ctrl.design.model.delay == delay
    assert ctrl.design.model.n_register == max(delay, 1)
    # given explicitly, the design keeps its own (a design for a delay the loop lacks)
    own = _mpc_scenario(delay, command_delay=3)
    assert own.controller.for_simulation(own.simulation).command_delay == 3


def test_mpc_with_the_delay_unset_is_the_run_with_it_given() -> None:
    pytest.importorskip("osqp")
    unset = ps.simulate(_mpc_scenario(1))
    given = ps.simulate(_mpc_scenario(1, command_delay=1))
    wrong = ps.simulate(_mpc_scenario(1, command_delay=0))
    assert np.array_equal(unset["u"], given["u"])
    assert not np.allclose(unset["u"], wrong["u"], atol=1e-3)


def test_a_controller_without_the_hook_is_itself() -> None:
    cfg = controller_from_dict("skyhook")
    assert cfg.for_simulation(ps.load_scenario({}).simulation) is cfg


# -- the ablation switches of saturation_aware ----------------------------------------------


def _sa(**controller: Any) -> ps.SimulationResult:
    sc = ps.load_scenario(REAL).with_updates({
        "controller": {"name": "saturation_aware", **controller},
        "simulation.duration": 0.8, "simulation.sample_period": 1e-3,
        "simulation.command_delay": 1,
    })  # fmt: skip
    return ps.simulate(sc)


@pytest.fixture(scope="module")
def full() -> ps.SimulationResult:
    return _sa()


def test_the_switches_at_their_defaults_are_the_full_design(full: ps.SimulationResult) -> None:
    cfg = sa.SaturationAwareConfig()
    assert (cfg.use_eso, cfg.use_network, cfg.use_funnel) == (True, True, True)
    explicit = _sa(use_eso=True, use_network=True, use_funnel=True)
    for name in ("u", "z_s", "p_as", "W_norm", "rho", "xhat6"):
        assert np.array_equal(full[name], explicit[name]), name


def test_without_the_eso_x6_is_zero_and_the_run_changes_where_it_is_weighted() -> None:
    weighted = _sa(x6_weight=1.0)
    ablated = _sa(x6_weight=1.0, use_eso=False)
    assert np.any(weighted["xhat6"] != 0.0)
    assert np.all(ablated["xhat6"] == 0.0)
    assert np.max(np.abs(weighted["u"] - ablated["u"])) > 1e-3
    # at the tuned defaults (x6_weight = 0) the ESO feeds nothing: the same run to the bit
    assert np.array_equal(_sa()["u"], _sa(use_eso=False)["u"])


def test_without_the_network_its_weights_stay_and_the_run_changes(
    full: ps.SimulationResult,
) -> None:
    ablated = _sa(use_network=False)
    assert np.all(ablated["W_norm"] == 0.0) and np.max(full["W_norm"]) > 0.0
    assert not np.array_equal(full["u"], ablated["u"])


def test_without_the_funnel_alpha1_is_minus_k1_e1(full: ps.SimulationResult) -> None:
    ablated = _sa(use_funnel=False)
    assert np.all(np.isinf(ablated["rho"])) and np.all(ablated["rho_w"] == 0.0)
    assert np.array_equal(ablated["z1"], ablated["e1"])  # the identity transform
    assert np.all(np.isfinite(full["rho"]))
    assert np.max(np.abs(full["u"] - ablated["u"])) > 1e-3
    # a packed switch: the law's funnel flag (eq. 33's path of _law.virtual_control)
    sc = ps.load_scenario(REAL).with_updates(
        {"controller": {"name": "saturation_aware", "use_funnel": False}}
    )
    cfg = sc.controller.for_actuator(sc.actuator)
    assert cfg.parameters(nominal_corner(sc), 1e-3, 10.0)["use_ppf"] == 0.0


# -- the design's nominal damper ------------------------------------------------------------


@pytest.mark.parametrize("name", ["saturation_aware", "proposed", "eso_backstepping"])
def test_the_designs_damper_is_the_nominal_one_when_given(name: str) -> None:
    sc = ps.load_scenario(REAL).with_updates({"controller": {"name": name}})
    worn = sc.with_updates({"plant.damper_coefficient": 0.5 * sc.plant.damper_coefficient})
    told = worn.with_updates({"controller.nominal_damper_coefficient": sc.plant.damper_coefficient})

    def packed(s: ps.Scenario) -> dict[str, Any]:
        cfg = s.controller.for_actuator(s.actuator)
        return dict(cfg.parameters(nominal_corner(s), 1e-4, 10.0))

    new, unset, nominal = packed(sc), packed(worn), packed(told)
    assert unset["damper_coefficient"] == 0.5 * new["damper_coefficient"]  # the car's
    assert nominal["damper_coefficient"] == new["damper_coefficient"]
    if name == "saturation_aware":  # the reference car's share of the damper too
        assert nominal["c_ref"] == new["c_ref"] and unset["c_ref"] == 0.5 * new["c_ref"]
    with pytest.raises(ValueError, match="nominal_damper_coefficient"):
        sc.with_updates({"controller.nominal_damper_coefficient": -1.0})


# -- lqr at the ECU's rate ------------------------------------------------------------------


@pytest.mark.parametrize("h", [1e-4, 1e-3])
def test_lqrs_kalman_gain_solves_the_filter_riccati_equation(h: float) -> None:
    """The steady-state Kalman gain at 1 kHz (python-control refused the product
    G QN G' there as not symmetric) against scipy's DARE on the same matrices."""
    from scipy.linalg import solve_discrete_are
    from scipy.signal import cont2discrete

    sc = ps.load_scenario(REAL).with_updates({"controller": {"name": "lqr"}})
    cfg = sc.controller.for_actuator(sc.actuator)
    plant = nominal_corner(sc)
    ad, bd, c, m = cfg.estimator(plant, h)
    # the same noise model as the design, written out (lqr.py's estimator)
    from pneumatic_suspension.controllers.lqr import N_X, RELATIVE

    a, b, e = cfg.design_model(plant)
    t_inv = np.linalg.inv(RELATIVE)
    a_xi = RELATIVE @ a @ t_inv
    g = np.column_stack([RELATIVE @ e[:, 1] - np.eye(N_X)[2], np.eye(N_X)[1], np.eye(N_X)[4]])
    _, bgd, *_ = cont2discrete((a_xi, np.hstack([RELATIVE @ b, g]), c, 0.0), h)
    gd = bgd[:, 1:]
    qn = np.diag([cfg.road_intensity, cfg.body_noise, cfg.pressure_noise]) / h
    rn = np.diag([cfg.acc_noise, cfg.deflection_noise, cfg.pressure_noise_std]) ** 2
    w = gd @ qn @ gd.T
    p = solve_discrete_are(ad.T, c.T, 0.5 * (w + w.T), rn)
    expected = p @ c.T @ np.linalg.inv(c @ p @ c.T + rn)
    assert np.allclose(m, expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max())
    assert np.abs(m).max() > 1e-3


def test_lqr_applies_its_law_to_the_state_when_the_command_acts() -> None:
    """At 1 kHz with a one-sample delay: each command is ``-K xi_(k+1|k)``, the corrected
    estimate carried one sample by ``Ad, Bd`` under the command applied over it (the
    previous sample's); without the delay, ``-K xi_k`` (the law before the ECU timing).
    The continuous design's (its five states are all recorded); the sampled design's
    (with the spool, the default at an ECU's timing) is checked at the step in
    tests/test_lqr_sampled.py."""
    from pneumatic_suspension.controllers import lqr

    for delay in (1, 0):
        sc = ps.load_scenario(REAL).with_updates({
            "controller": {"name": "lqr", "sampled_design": False},
            "simulation.duration": 0.3,
            "simulation.sample_period": 1e-3, "simulation.command_delay": delay,
        })  # fmt: skip
        run = compile_controller(sc, initial_measurement(sc, build_model(sc)))
        assert run.config.command_delay == delay
        g = run.compiled[0].params[lqr.LqrConfig.P.design :]
        k = g[lqr.K_AT : lqr.K_AT + lqr.N_X]
        ad = g[lqr.AD_AT : lqr.BD_AT].reshape(lqr.N_X, lqr.N_X)
        bd = g[lqr.BD_AT : lqr.C_AT]
        r = ps.simulate(sc, record_every=10)  # one row per sample
        names = ("deflection_hat", "z_s_dot_hat", "tire_deflection_hat", "z_u_dot_hat",
                 "p_as_hat")  # fmt: skip
        xi = np.column_stack([r[n] for n in names])[1:]
        demand = r["u_demand"][1:]
        sent = np.clip(demand, -10.0, 10.0)
        assert np.abs(sent).max() > 0.5
        ahead = xi[1:] @ ad.T + np.outer(sent[:-1], bd) if delay else xi[1:]
        expected = -(ahead @ k)
        assert np.allclose(demand[1:], expected, rtol=1e-9, atol=1e-9)
        other = -((xi[1:] @ ad.T + np.outer(sent[:-1], bd)) @ k) if not delay else -(xi[1:] @ k)
        assert not np.allclose(demand[1:], other, rtol=1e-3, atol=1e-3)
