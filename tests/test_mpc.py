"""``mpc`` (controllers/mpc.py, controllers/mpc_model.py).

Oracles, each an independent path:

* the linear corner model is the Jacobian of the simulator's compiled plant (the valve:
  python-control's linearisation of ``plant_system``; the ideal actuator: ``lqr``'s
  central differences), in relative coordinates;
* its discrete form with the delay register reproduces a simulated pulse of the
  nonlinear plant (the valve's flow, the chamber's volume) within 2% of the peak;
* with no constraint active and no preview, the QP's first move is the infinite-horizon
  LQ gain of the same discrete problem (python-control ``dlqr`` on the model's
  matrices) for a long horizon, and for any horizon with the cost-to-go at its end;
* the hard limits hold in a run that saturates; the preview lowers a bump's weighted
  body acceleration and acts before the wheel reaches it; the contract check; the same
  seed gives the same run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar, Literal

import control
import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.adapters import python_control as pc
from pneumatic_suspension.adapters.linearization import Equilibrium
from pneumatic_suspension.controllers.lqr import linear_model
from pneumatic_suspension.controllers.mpc import MpcConfig, RoadAhead
from pneumatic_suspension.controllers.mpc_model import (
    corner_linear_model,
    discrete_design,
    move_blocks,
)
from pneumatic_suspension.simulator import nominal_corner

HALF_CAR_BUMP = (
    Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "half_car_bump.toml"
)
VALVE = {"model": "valve", "voltage_limit": 10.0, "dead_band": 0.03}
# z = z_s - z_u replaces z_s, delta = z_u - z_r replaces z_u (the road at zero)
RELATIVE = np.eye(5)
RELATIVE[0, 2] = -1.0


def real_valve(**updates: Any) -> ps.Scenario:
    """The realistic study's car (valve, noisy sensors) at 1 kHz with the ECU's delay."""
    base = {
        "actuator": VALVE,
        "sensors": {
            "z_s": 2e-4, "z_s_dot": 5e-3, "z_u": 2e-4, "z_u_dot": 5e-3, "p_as": 100.0,
            "z_u_ddot": 0.05, "z_s_ddot": 0.05, "deflection": 2e-4, "seed": 3,
            "resolution": {"p_as": 250.0, "deflection": 1e-4},
        },
        "road": {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 5},
        "simulation": {"duration": 1.0, "sample_period": 1e-3, "command_delay": 1},
        "metrics": {"steady_start": 0.2},
    }  # fmt: skip
    return ps.load_scenario(base).with_updates(updates) if updates else ps.load_scenario(base)


def samples(run: ps.SimulationResult, period: float) -> np.ndarray:
    """The indices of the recorded rows at the controller's samples."""
    t = run.t
    return np.flatnonzero(np.isclose(np.mod(t + 1e-9, period), 0.0, atol=2e-9))


# ----------------------------------------------------------------- the design model


def test_the_valve_model_is_the_compiled_plants_jacobian() -> None:
    """The analytic model (spool lag, ISO 6358 flow gain at the static charge, the gas
    stiffness on the absolute pressure) against python-control's central differences of
    the simulator's right-hand side, road included."""
    sc = ps.load_scenario({"actuator": {**VALVE, "dead_band": 0.0}})
    system = pc.plant_system(sc, disturbances=False)
    assert list(system.input_labels) == ["z_r", "z_r_dot", "u"]
    point = Equilibrium(np.zeros(6), np.zeros(3), 0.0, tuple(system.state_labels), 0.0, 0.0, 0.0, 6)
    lin = pc.linearize(system, point)
    a, b = np.asarray(lin.A), np.asarray(lin.B)
    t = np.eye(6)
    t[:5, :5] = RELATIVE
    model = corner_linear_model(nominal_corner(sc))
    np.testing.assert_allclose(model.a, t @ a @ np.linalg.inv(t), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(model.b, b[:, 2], rtol=1e-6)
    # the road's rate: through the tyre damping, and delta' = z_u_dot - z_r_dot
    np.testing.assert_allclose(model.e, t @ b[:, 1] - np.eye(6)[2], rtol=1e-6, atol=1e-12)
    # the gas stiffness n p_0 A / z_as0 in the pressure row: the valve's, not zero
    assert model.a[4, 1] == pytest.approx(-1.4 * 4.0e5 / 0.18, rel=1e-12)


def test_the_ideal_actuator_model_is_eq_8() -> None:
    sc = ps.load_scenario({})
    plant = nominal_corner(sc)
    a, b, e = linear_model(plant)  # lqr's: central differences, absolute coordinates
    model = corner_linear_model(plant)
    assert model.states == ("deflection", "z_s_dot", "tire_deflection", "z_u_dot", "p_as")
    np.testing.assert_allclose(model.a, RELATIVE @ a @ np.linalg.inv(RELATIVE), rtol=1e-6,
                               atol=1e-9)  # fmt: skip
    np.testing.assert_allclose(model.b, b[:, 0], rtol=1e-6)
    np.testing.assert_allclose(model.e, RELATIVE @ e[:, 1] - np.eye(5)[2], rtol=1e-6, atol=1e-12)


class PulseConfig(ps.ControllerConfig):
    """1 V for 20 ms, then 0: the input of the pulse test."""

    name: Literal["mpc_test_pulse"] = "mpc_test_pulse"
    measures: ClassVar[Any] = ()

    def controller(self, plant: Any, sample_period: float, y0: np.ndarray) -> Any:
        class Pulse:
            def step(self, t: float, y: np.ndarray) -> float:
                return 1.0 if t < 0.02 - 1e-9 else 0.0

        return Pulse()


ps.register_controller(PulseConfig)


def test_the_discrete_model_with_its_delay_is_a_simulated_pulse() -> None:
    """A 1 V, 20 ms command pulse on the valve (no dead band), applied one sample late:
    the ZOH model with its delay register against the nonlinear plant at the samples."""
    h = 1e-3
    sc = ps.load_scenario({
        "actuator": {**VALVE, "dead_band": 0.0}, "controller": {"name": "mpc_test_pulse"},
        "road": {"type": "zero"},
        "simulation": {"duration": 0.4, "sample_period": h, "command_delay": 1},
    })  # fmt: skip
    run = ps.simulate(sc)
    k = samples(run, h)
    design = discrete_design(
        nominal_corner(sc), h, delay=1, weighting="wk", weights=(1, 0, 0, 1, 0),
        command_scale=10.0,
    )  # fmt: skip
    xi = np.zeros(design.n)
    pred = np.empty((k.size, 6))
    for n in range(k.size):
        pred[n] = xi[:6]
        xi = design.a @ xi + design.b * (1.0 if n < 20 else 0.0)
    sim = {
        "deflection": run["z_s"][k] - run["z_u"][k], "z_s_dot": run["z_s_dot"][k],
        "p_as": run["p_as"][k], "opening": run["spool"][k],
    }  # fmt: skip
    for name, col in (("deflection", 0), ("z_s_dot", 1), ("p_as", 4), ("opening", 5)):
        peak = np.max(np.abs(sim[name]))
        assert peak > 0.0
        err = np.max(np.abs(pred[:, col] - sim[name]))
        assert err < 0.02 * peak, (name, err, peak)
    # one sample late: nothing moves at the first sample, the spool from the second on
    assert sim["opening"][1] == 0.0 and sim["opening"][2] > 0.0


def test_move_blocks_fill_the_horizon_from_one_sample() -> None:
    b = move_blocks(300, 12)
    assert b.sum() == 300 and b.size == 12 and b[0] == 1.0
    assert np.all(np.diff(b) >= 0.0) and b[-1] > 20.0
    np.testing.assert_array_equal(move_blocks(5, 12), np.ones(5))


# ----------------------------------------------------------------- the QP against LQ


def _first_move(cfg: MpcConfig, plant: Any, h: float) -> tuple[float, np.ndarray, Any]:
    """The QP's first move for a small state (no preview), the state it saw, the design."""
    ctrl = cfg.controller(plant, h, np.zeros(8))
    inner = ctrl.inner
    y = np.zeros(8)
    y[ps.Y.deflection], y[ps.Y.z_s_dot], y[ps.Y.z_u_dot] = 1e-3, 0.01, -0.02
    y[ps.Y.p_as], y[ps.Y.z_u_ddot] = 200.0, 0.5
    u, diag = ctrl.step(0.0, y)
    # the state the design sees: the tyre deflection from the wheel's equation
    f_t = (plant.spring_stiffness * 1e-3 + plant.damper_coefficient * 0.03
           - plant.effective_area * 200.0 - plant.unsprung_mass * 0.5)  # fmt: skip
    xi = np.zeros(inner.design.model.n)
    xi[:6] = [1e-3, 0.01, f_t / plant.tire_stiffness, -0.02, 200.0, 0.0]
    return float(diag[0]), xi, inner.design


@pytest.mark.parametrize("delay", [0, 1])
def test_the_unconstrained_first_move_is_the_lq_gain_for_a_long_horizon(delay: int) -> None:
    """4 s at 20 ms (200 moves, one per sample, no cost-to-go) against python-control's
    dlqr on the same discrete matrices (by the Riccati recursion the finite horizon's gain
    is within 1e-6 of the infinite one's there, at the default weights)."""
    sc = ps.load_scenario({"actuator": VALVE})
    plant, h = nominal_corner(sc), 0.02
    cfg = MpcConfig(
        preview=False, horizon=4.0, moves=200, terminal_cost=False, command_delay=delay,
        eps_abs=1e-10, eps_rel=1e-10, max_iter=100000,
    )  # fmt: skip
    v, xi, design = _first_move(cfg, plant, h)
    q, r, s = design.model.lq_matrices()
    k, _, _ = control.dlqr(design.model.a, design.model.b[:, None], q, r, s)
    v_lq = -float(np.asarray(k)[0] @ xi)
    assert 0.05 < abs(v_lq) < design.v_max  # it acts, within the limits
    assert v == pytest.approx(v_lq, rel=1e-4)


def test_with_the_cost_to_go_the_first_move_is_the_lq_gain_for_a_short_horizon() -> None:
    """At 1 kHz, 40 ms, one move per sample: the cost-to-go makes it the infinite horizon."""
    sc = ps.load_scenario({"actuator": VALVE})
    plant = nominal_corner(sc)
    cfg = MpcConfig(preview=False, horizon=0.04, moves=40, eps_abs=1e-10, eps_rel=1e-10,
                    max_iter=100000)  # fmt: skip
    v, xi, design = _first_move(cfg, plant, 1e-3)
    q, r, s = design.model.lq_matrices()
    k, _, _ = control.dlqr(design.model.a, design.model.b[:, None], q, r, s)
    v_lq = -float(np.asarray(k)[0] @ xi)
    assert abs(v_lq) > 0.05
    assert v == pytest.approx(v_lq, rel=1e-4)


# ----------------------------------------------------------------- runs


def test_the_hard_limits_hold_in_a_run_that_saturates() -> None:
    h, limit, rate = 1e-3, 4.0, 1000.0  # V, V/s: 1 V per sample
    sc = real_valve(**{"road.road_class": "D", "road.speed": 30.0, "simulation.duration": 0.6})
    cfg = {"name": "mpc", "voltage_limit": limit, "command_rate_limit": rate}
    run = ps.simulate(sc, controller=cfg)
    assert run.status == "ok"
    k = samples(run, h)
    u, v = run["u_cmd"][k], run["v_demand"][k]
    assert np.max(np.abs(u)) == pytest.approx(limit, rel=1e-12)  # it saturates ...
    assert np.all(np.abs(u) <= limit + 1e-12)  # ... and never beyond
    v_max = (limit - 0.03 * 10.0) / 0.97  # past the overlap the sent voltage is limit
    assert np.all(np.abs(v) <= v_max + 1e-12)
    assert np.max(np.abs(np.diff(v))) == pytest.approx(1.0, rel=1e-9)  # rate-limited
    assert np.all(np.abs(np.diff(v)) <= 1.0 + 1e-12)


def test_the_preview_lowers_a_bumps_body_acceleration_and_acts_before_it() -> None:
    bump = {"type": "bump", "height": 0.03, "length": 2.0, "speed": 10.0, "start_time": 0.5}
    sc = real_valve(road=bump, **{"simulation.duration": 3.0, "metrics.steady_start": 0.3})
    ahead = ps.simulate(sc, controller="mpc")
    blind = ps.simulate(sc, controller={"name": "mpc", "preview": False})
    acc_ahead = ahead.online_metrics["steady"]["rms_acc_weighted"]  # t >= 0.3 s
    acc_blind = blind.online_metrics["steady"]["rms_acc_weighted"]
    assert acc_ahead < 0.9 * acc_blind
    before = (ahead.t > 0.3) & (ahead.t < 0.5)  # the wheel is still on the flat road
    assert np.max(np.abs(ahead["u"][before])) > 3.0 * np.max(np.abs(blind["u"][before]))


def test_it_passes_the_contract_check() -> None:
    ps.check_controller("mpc", scenario=real_valve())
    ps.check_controller({"name": "mpc", "preview": False}, scenario=real_valve())
    ps.check_controller("mpc")  # the default scenario: ideal actuator, a road without speed


def test_the_same_seed_gives_the_same_run() -> None:
    sc = real_valve(**{"simulation.duration": 0.4, "sensors.preview_noise": 0.002})
    first = ps.simulate(sc, controller="mpc")
    again = ps.simulate(sc, controller="mpc")
    for name in ("u", "z_s", "v_demand", "osqp_iterations"):
        np.testing.assert_array_equal(first[name], again[name], err_msg=name)
    other = ps.simulate(sc.with_updates({"sensors.seed": 4}), controller="mpc")
    assert not np.array_equal(first["u"], other["u"])


def test_bad_settings_are_refused_with_the_field() -> None:
    with pytest.raises(ps.ScenarioError, match="controller.horizon"):
        real_valve(controller={"name": "mpc", "horizon": -1.0})
    with pytest.raises(ps.ScenarioError, match="controller.r_u"):
        real_valve(controller={"name": "mpc", "r_u": 0.0})
    sc = real_valve(controller={"name": "mpc", "horizon": 1e-4})
    with pytest.raises(ValueError, match=r"controller.horizon = 0.0001 s is shorter"):
        ps.simulate(sc)


# ----------------------------------------------------------------- the road ahead


def test_the_road_ahead_averages_the_readings_of_a_patch() -> None:
    """A linear road read with noise: the knots are the road, and averaging the samples
    that see a patch divides the noise by about the square root of their number."""
    rng = np.random.default_rng(1)
    period, window, h = 0.005, 0.2, 1e-3

    def reading(noise: float) -> Any:
        return lambda times: 0.1 * times + noise * rng.standard_normal(np.shape(times))

    ahead = np.arange(0.0, 0.3, period)
    exact = RoadAhead(period, window, averaging=True)
    exact.observe(0.5, reading(0.0))
    expected = 0.1 * np.minimum(0.5 + ahead, 0.5 + window)  # held beyond the window
    np.testing.assert_allclose(exact.knots(0.5, ahead), expected, rtol=1e-12)
    errors = {}
    for averaging in (False, True):
        road = RoadAhead(period, window, averaging)
        for n in range(500):
            road.observe(n * h, reading(0.003))
        t = 499 * h
        knots = road.knots(t, ahead[: int(0.15 / period)])
        errors[averaging] = np.std(knots - 0.1 * (t + ahead[: knots.size]))
    assert 0.002 < errors[False] < 0.004
    assert errors[True] < errors[False] / 4.0
    assert math.isfinite(errors[True])


def test_on_the_full_car_each_corner_previews_its_own_wheel() -> None:
    """Each corner's controller reads the road ahead of its own wheel (its
    ``CornerParameters.index``); with a bump under the left track only, the front-left
    corner acts before its wheel gets there, and far more than the front-right one does
    (whose wheel never meets it: it moves only with the body)."""
    sc = ps.Scenario.model_validate(
        {
            "vehicle": {"model": "full_car"},
            "road": {
                "type": "bump",
                "height": 0.03,
                "length": 1.0,
                "speed": 10.0,
                "start_time": 0.3,
                "track": "left",
            },  # fmt: skip
            "simulation": {"duration": 0.5, "dt": 1e-4, "sample_period": 1e-3},
            "metrics": {"steady_start": 0.1},
        }
    )

    class Reader:
        """A preview sensor that records whose road is read."""

        roads = (None,) * 4
        speed = 10.0

        def __init__(self) -> None:
            self.wheels: set[int] = set()

        def at_times(self, times: Any, wheel: int = 0) -> Any:
            self.wheels.add(wheel)
            return np.zeros(np.shape(times))

    cfg = ps.controllers.MpcConfig()
    y0 = np.zeros(len(ps.controllers.MEASUREMENTS))
    for c in range(4):
        plant = sc.vehicle.corner(sc, c, sc.vehicle.nominal_mass(sc))
        reader = Reader()
        cfg.controller(plant, 1e-3, y0).step(0.0, y0, reader)
        assert plant.index == c and reader.wheels == {c}

    seen = ps.simulate(sc, controller={"name": "mpc", "preview": True})
    blind = ps.simulate(sc, controller={"name": "mpc", "preview": False})
    assert seen.status == "ok" and blind.status == "ok"
    before = seen.t < 0.3  # the front wheels reach the bump at 0.3 s
    du = {c: np.abs(seen[f"{c}.u"] - blind[f"{c}.u"])[before].max() for c in ("FL", "FR")}
    assert du["FL"] > 1.0, du  # V: it acts on what it sees coming
    assert du["FR"] < 0.5 * du["FL"], du
