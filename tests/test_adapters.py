"""The adapters (scipy, python-control, Gymnasium) against the simulator: two independent
integration paths must give the same answer."""

from __future__ import annotations

import math
import time
import warnings
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from scipy.integrate import solve_ivp

from pneumatic_suspension import paper_scenario, simulate
from pneumatic_suspension.adapters.scipy_ivp import (
    ClosedLoopError,
    passive_rhs,
    proposed_closed_loop,
)
from pneumatic_suspension.scenario import Scenario
from pneumatic_suspension.vehicles.quarter_car import STATES

control = pytest.importorskip("control")
gym = pytest.importorskip("gymnasium")

FloatArray = npt.NDArray[np.float64]
STATE_NAMES = tuple(s.name for s in STATES)  # the quarter car's state
NO_DISTURBANCES = {
    "mass_variation": {"type": "zero"},
    "body": {"type": "zero"},
    "pressure": {"type": "zero"},
}


def _rel_err(a: FloatArray, b: FloatArray, ref: FloatArray) -> float:
    return float(np.max(np.abs(a - b)) / np.ptp(ref))


# ----------------------------------------------------------------- (a) passive plant


@pytest.fixture(scope="module")
def passive_paths() -> tuple[Scenario, dict[str, FloatArray], FloatArray, FloatArray, object]:
    sc = paper_scenario("passive", simulation__duration=2.0, disturbances=NO_DISTURBANCES)
    res = simulate(sc, dt=1e-4, record_every=10)
    t = res.signals["t"]
    x0 = sc.initial_state.as_array()
    sol = solve_ivp(
        passive_rhs(sc), (0.0, 2.0), x0, method="RK45", rtol=1e-10, atol=1e-12, t_eval=t
    )
    assert sol.success
    from pneumatic_suspension.adapters.python_control import passive_system

    resp = control.input_output_response(
        passive_system(sc), t, 0.0, x0, solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12}
    )
    return sc, res.signals, sol.y, np.asarray(resp.states), resp


def test_passive_rk4_vs_solve_ivp_vs_python_control(passive_paths) -> None:
    _, ours, y_ivp, y_ct, resp = passive_paths
    for j, name in enumerate(STATE_NAMES):
        ref = ours[name]
        # RK4 at dt = 1e-4 has a global error ~ (w dt)^4 ~ 1e-11 (tire mode w ~ 50 rad/s)
        assert _rel_err(ours[name], y_ivp[j], ref) < 1e-8, name
        assert _rel_err(ours[name], y_ct[j], ref) < 1e-8, name
        assert _rel_err(y_ivp[j], y_ct[j], ref) < 1e-8, name
    # the python-control outputs are the measurement vector
    out = np.asarray(resp.outputs)
    assert out.shape == (8, ours["t"].size)
    assert _rel_err(out[6], ours["z_s_ddot"], ours["z_s_ddot"]) < 1e-7
    assert _rel_err(out[5], ours["z_u_ddot"], ours["z_u_ddot"]) < 1e-7


def test_passive_rhs_is_the_plant() -> None:
    from pneumatic_suspension.simulator import build_model
    from pneumatic_suspension.vehicles.compiled import dynamics

    sc = paper_scenario("passive")
    x = np.array([0.01, -0.2, 0.003, 0.5, 2.0e4])
    np.testing.assert_array_equal(passive_rhs(sc)(0.37, x), dynamics(0.37, x, 0.0, build_model(sc)))


# -------------------------------------------------------- (b) proposed closed loop

T_PROPOSED = 0.5


def _proposed_scenario() -> Scenario:
    # The paper's controller, mass variation and disturbances, from a smaller initial
    # error (the paper's x1(0) = 0.05 m starts 12% inside the funnel and, with the
    # observer starting at xhat5 = 0, drives |u| to ~3.7 kV and p_as to ~+-4 MPa).
    return paper_scenario(
        "proposed",
        simulation__duration=T_PROPOSED,
        initial_state__z_s=0.005,
        initial_state__p_as=0.0,
    )


class BudgetExceededError(RuntimeError):
    """An ODE solve took more right-hand-side evaluations or time than it may."""


def bounded(rhs: Any, *, max_evaluations: int, seconds: float) -> Any:
    """``rhs`` for ``solve_ivp`` that raises :class:`BudgetExceededError` after
    ``max_evaluations`` calls or ``seconds`` of wall time: a diverging (stiff) closed
    loop fails the test at once instead of being integrated with ever smaller steps."""
    calls = 0
    deadline = time.monotonic() + seconds

    def f(t: float, z: npt.NDArray[np.float64]) -> Any:
        nonlocal calls
        calls += 1
        if calls > max_evaluations or time.monotonic() > deadline:
            raise BudgetExceededError(
                f"solve_ivp stopped at t = {t:.6g} s after {calls} evaluations "
                f"(limits: {max_evaluations} evaluations, {seconds:g} s)"
            )
        return rhs(t, z)

    return f


def diverged(t: float, z: npt.NDArray[np.float64]) -> float:
    """Event: zero when |z_s|, |z_s_dot|, |z_u| or |z_u_dot| reaches 10 (m, m/s)."""
    return 10.0 - float(np.max(np.abs(z[:4])))


diverged.terminal = True  # type: ignore[attr-defined]


def test_proposed_discrete_converges_to_continuous_closed_loop() -> None:
    """The sampled controller (ZOH, sample period Ts = dt) against the continuous closed
    loop (observer, adaptive law and plant as one ODE) solved by DOP853 at rtol 1e-10.

    Sample-and-hold is first order in Ts: the discrete trajectory differs from the
    continuous one by C*Ts + O(Ts^2) (the plant's RK4 error, O(dt^4), is negligible).
    So the difference must shrink ~10x from Ts = 1e-4 to 1e-5, the first-order
    Richardson extrapolation (10 x_1e-5 - x_1e-4)/9 must be closer still, and at 1e-5
    the difference is bounded by the C*Ts measured at 1e-4 divided by 10 (5% of each
    signal's range holds it with a margin of 2: the closed loop is very sensitive to
    the sample period, ~20% of the z_s range at Ts = 1e-4).
    """
    sc = _proposed_scenario()
    rhs, z0 = proposed_closed_loop(sc)
    assert z0.shape == (5 + 4 + 21,)
    sol = solve_ivp(
        bounded(rhs, max_evaluations=200_000, seconds=120.0),  # ~5,000 are needed
        (0.0, T_PROPOSED),
        z0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
        events=diverged,
    )
    assert sol.status == 0, f"the continuous closed loop diverged at t = {sol.t[-1]:.4g} s"
    runs = {
        ts: simulate(sc, dt=ts, sample_period=ts, record_every=round(1e-3 / ts)).signals
        for ts in (1e-4, 1e-5)
    }
    t = runs[1e-4]["t"]
    np.testing.assert_allclose(runs[1e-5]["t"], t, rtol=0, atol=1e-12)
    zc = sol.sol(t)
    u_c = np.array([rhs.voltage(ti, zi)[0] for ti, zi in zip(t, zc.T, strict=True)])
    continuous = {name: zc[j] for j, name in enumerate(STATE_NAMES)} | {"u": u_c}
    for name, ref in continuous.items():
        d4 = _rel_err(runs[1e-4][name], ref, ref)
        d5 = _rel_err(runs[1e-5][name], ref, ref)
        rich = (10.0 * runs[1e-5][name] - runs[1e-4][name]) / 9.0
        d_rich = _rel_err(rich, ref, ref)
        assert d5 < 0.2 * d4, (name, d4, d5)  # first order: ~0.1
        assert d5 < 0.05, (name, d5)
        assert d_rich < 0.6 * d5, (name, d5, d_rich)
    # the observer's velocity estimate follows as well
    assert _rel_err(runs[1e-5]["xhat2"], zc[6], zc[6]) < 0.05


def test_proposed_closed_loop_python_control_matches_solve_ivp() -> None:
    from pneumatic_suspension.adapters.python_control import proposed_closed_loop_system

    sc = _proposed_scenario()
    rhs, z0 = proposed_closed_loop(sc)
    system, x0 = proposed_closed_loop_system(sc)
    np.testing.assert_array_equal(x0, z0)
    t = np.linspace(0.0, 0.1, 101)
    kw = {"method": "DOP853", "rtol": 1e-10, "atol": 1e-12}
    resp = control.input_output_response(system, t, 0.0, x0, solve_ivp_kwargs=kw)
    sol = solve_ivp(rhs, (0.0, 0.1), z0, t_eval=t, **kw)
    np.testing.assert_allclose(np.asarray(resp.states), sol.y, rtol=1e-12, atol=1e-12)
    u = np.asarray(resp.outputs)[5]
    assert np.all(np.isfinite(u)) and np.ptp(u) > 1.0


def test_proposed_closed_loop_refuses_other_controllers_and_noise() -> None:
    with pytest.raises(ValueError, match="proposed"):
        proposed_closed_loop(paper_scenario("eso_backstepping"))
    with pytest.raises(ValueError, match="noise"):
        proposed_closed_loop(paper_scenario("proposed", sensors__z_s=1e-4))


def test_proposed_closed_loop_reports_funnel_violation() -> None:
    rhs, z0 = proposed_closed_loop(paper_scenario("proposed"))
    z = z0.copy()
    z[0] = 0.2  # far outside the funnel (kappa_upper * rho_0 = 0.057 m)
    assert rhs.ppf_margin(0.0, z) < 0.0
    with pytest.raises(ClosedLoopError, match="prescribed performance"):
        rhs(0.0, z)


# --------------------------------------------------------------- (c) Gymnasium env


def _episode(env, seed: int, n: int) -> tuple[list[FloatArray], list[float]]:
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for i in range(n):
        obs, reward, terminated, truncated, _ = env.step(np.array([0.3 * math.sin(0.3 * i)]))
        observations.append(obs)
        rewards.append(float(reward))
        if terminated or truncated:
            break
    return observations, rewards


def test_gym_env_contract() -> None:
    from gymnasium.utils.env_checker import check_env

    from pneumatic_suspension.adapters.gym_env import OBSERVATION_BOUND, PneumaticSuspensionEnv

    env = PneumaticSuspensionEnv(max_time=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # normalised action, finite observation bounds
        check_env(env, skip_render_check=True)
        # what gymnasium.make returns: the registered id, with its TimeLimit
        check_env(gym.make("PneumaticSuspension-v0", max_time=1.0).unwrapped)
    obs, info = env.reset(seed=0)
    assert obs.shape == (8,) and obs.dtype == np.float32  # SB3 wants float32 spaces
    assert env.action_space.shape == (1,)
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0
    assert env.voltage_limit == 10.0  # the paper scenario has no valve limit
    assert np.all(env.observation_space.high == OBSERVATION_BOUND)
    steps = 0
    truncated = False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert not terminated
        assert np.all(np.isfinite(obs)) and math.isfinite(float(reward))
        assert env.observation_space.contains(obs)
    assert steps == 100 and info["t"] == pytest.approx(1.0)


def test_gym_action_is_normalised_and_observation_scaled() -> None:
    from pneumatic_suspension.adapters.gym_env import OBSERVATION_SCALES, PneumaticSuspensionEnv

    env = PneumaticSuspensionEnv(paper_scenario("passive", actuator__voltage_limit=4.0),
                                 max_time=0.1)  # fmt: skip
    obs, info = env.reset(seed=0)
    scales = np.array([s for _, s, _ in OBSERVATION_SCALES])
    assert [n for n, _, _ in OBSERVATION_SCALES] == [
        "z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_u_ddot", "z_s_ddot", "deflection"
    ]  # fmt: skip
    np.testing.assert_allclose(obs * scales, info["measurement"], rtol=1e-7)  # float32
    assert obs[4] == pytest.approx(info["state"][4] / 1e5, rel=1e-7)  # p_as in 1e5 Pa
    for action, volts in ((0.5, 2.0), (-1.0, -4.0), (3.0, 4.0), (-7.0, -4.0)):
        env.reset(seed=0)
        *_, info = env.step(np.array([action]))
        assert info["u"] == volts
    # the reward, term by term: -z_s_ddot^2 and the penalties
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.array([0.25]))
    expected = (
        -(info["z_s_ddot"] ** 2) - 10.0 * (abs(info["rsd"]) > 1) - 10.0 * (abs(info["rtf"]) > 1)
    )
    assert reward == expected
    # a measurement beyond the bound is clipped, and info says so
    obs, _ = env.reset(seed=0, options={"initial_state": [0.0, 0.0, 0.0, 0.0, 2.0e6]})
    assert obs[4] == 10.0 and env._info()["clipped"]


def test_gym_rollout_example_runs(capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "gym_rollout.py"
    spec = importlib.util.spec_from_file_location("gym_rollout", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--steps", "50"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["policy", "steps", "t_end", "[s]", "return", "comfort",
                                "penalties"]  # fmt: skip
    rows = {line.split()[0]: [float(v) for v in line.split()[1:]] for line in lines[1:]}
    assert set(rows) == {"zero", "velocity"}
    for steps, t_end, ret, comfort, penalties in rows.values():
        assert steps == 50 and t_end == pytest.approx(0.5)
        assert ret == pytest.approx(comfort + penalties, rel=1e-3) and ret < 0.0
    assert rows["zero"] != rows["velocity"]


def test_gym_env_steps_the_simulator_plant() -> None:
    from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

    sc = paper_scenario("passive", simulation__duration=0.5)
    env = PneumaticSuspensionEnv(sc, control_period=0.01, max_time=0.5)
    _, info = env.reset(seed=0)
    states = [info["measurement"][:5]]
    accelerations = [info["measurement"][6]]
    for _ in range(50):
        *_, info = env.step(np.zeros(1))
        states.append(info["measurement"][:5])
        accelerations.append(info["measurement"][6])
    ours = simulate(sc, record_every=100).signals
    x = np.array(states)
    for j, name in enumerate(STATE_NAMES):
        np.testing.assert_allclose(x[:, j], ours[name], rtol=1e-12, atol=1e-12 * np.ptp(ours[name]))
    np.testing.assert_allclose(accelerations, ours["z_s_ddot"], rtol=1e-12, atol=1e-12)


def test_gym_env_same_seed_same_episode() -> None:
    from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

    sc = paper_scenario(
        "passive",
        road={"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 7},
        sensors__z_s=1e-4,
        actuator__voltage_limit=5.0,
    )
    env = PneumaticSuspensionEnv(sc, control_period=0.005, max_time=0.5)
    assert env.voltage_limit == 5.0
    a_obs, a_rew = _episode(env, 11, 100)
    b_obs, b_rew = _episode(env, 11, 100)
    c_obs, _ = _episode(env, 12, 100)
    assert len(a_obs) == 101
    np.testing.assert_array_equal(np.array(a_obs), np.array(b_obs))
    assert a_rew == b_rew
    assert not np.array_equal(np.array(a_obs), np.array(c_obs))  # another road and noise


def test_gym_env_terminates_when_the_volume_closes() -> None:
    from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

    env = PneumaticSuspensionEnv(max_time=1.0)
    env.reset(seed=0, options={"initial_state": [0.0, 0.0, 0.17, 20.0, 0.0]})
    obs, reward, terminated, truncated, info = env.step(np.zeros(1))
    assert terminated and not truncated and info["status"] == "volume"
    assert np.all(np.isfinite(obs)) and float(reward) < -env.failure_penalty + 1.0


def test_gym_register_and_make() -> None:
    from pneumatic_suspension.adapters.gym_env import ENV_ID, register_env

    register_env()
    register_env()  # idempotent
    assert gym.spec(ENV_ID).max_episode_steps == 1000
    env = gym.make(ENV_ID, max_time=0.05)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (8,)
    n = 0
    while True:
        _, _, terminated, truncated, _ = env.step(np.zeros(1))
        n += 1
        if terminated or truncated:
            break
    assert n == 5 and truncated
    env.close()
