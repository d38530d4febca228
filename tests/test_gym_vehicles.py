"""The Gymnasium environment on a real car and on whole cars: the realistic scenarios
(the ISO 6358 valve, noisy and quantised sensors, faults) accepted, float32 spaces that
stable-baselines3's checker passes without a warning, one action per valve on the half
and the full car, the vehicle's channel table as the observation, and the sensor models
against what they must do to the noise-free measurement."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps

gym = pytest.importorskip("gymnasium")

from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
ROAD = {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 5}


def car(model: str, **fields: Any) -> ps.Scenario:
    """A passive car of ``model`` on an ISO 8608 class C road (10 s tabulated)."""
    data: dict[str, Any] = {"vehicle": {"model": model}, "road": ROAD,
                            "simulation": {"duration": 1.0, "dt": 1.0e-4}, **fields}  # fmt: skip
    return ps.load_scenario(data)


def episode(env: PneumaticSuspensionEnv, seed: int, actions: np.ndarray) -> tuple[Any, ...]:
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        observations.append(obs)
        rewards.append(float(reward))
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


def test_sb3_check_env_passes_on_the_real_valve_without_a_warning() -> None:
    """The issue's check: ``real_valve.toml`` (valve, dead band, noisy and quantised
    sensors) accepted, and stable-baselines3's ``check_env`` silent (float32 spaces,
    a symmetric normalised action, finite bounds, observations in the space)."""
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = PneumaticSuspensionEnv(str(SCENARIOS / "real_valve.toml"), max_time=0.5)
    assert env.observation_space.dtype == np.float32 and env.action_space.dtype == np.float32
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env_checker.check_env(env, warn=True)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    # the 12-bit pressure reading: a whole number of 250 Pa steps (the resolution)
    p = info["measurement"][env.observation_names.index("p_as")]
    assert p / 250.0 == round(p / 250.0)


def test_faults_are_accepted_and_the_frozen_channel_holds() -> None:
    """``faults.toml``: a frozen wheel accelerometer from 3 s for 1 s (here moved to
    0.2 s), a leak and the loss of supply: the environment runs them, and while the
    fault lasts the frozen channel repeats the reading it had when it froze."""
    sc = ps.load_scenario(str(SCENARIOS / "faults.toml"))
    faults = [f.model_copy(update={"time": 0.2 + 0.1 * i}) for i, f in enumerate(sc.faults)]
    sc = sc.model_copy(update={"faults": tuple(faults)})
    env = PneumaticSuspensionEnv(sc, max_time=0.5)
    _, info = env.reset(seed=1)
    i = env.observation_names.index("z_u_ddot")
    readings = []
    for _ in range(50):
        *_, info = env.step(np.zeros(1, dtype=np.float32))
        readings.append((info["t"], info["measurement"][i]))
    frozen = [y for t, y in readings if 0.2 <= t < 1.2]
    free = [y for t, y in readings if t < 0.2]
    assert len(frozen) > 20 and len(set(frozen)) == 1
    assert len(set(free)) == len(free)  # it moved (noisy) before


def test_the_delay_and_bias_are_the_noise_free_readings_shifted() -> None:
    """``sensors.delay = 3`` observations and a bias: each reading is the noise-free
    reading of three control periods earlier plus the bias (the first one until then);
    the noise-free readings from the same environment without sensor models."""
    base = car("quarter_car")
    plain = PneumaticSuspensionEnv(base, max_time=0.3)
    late = PneumaticSuspensionEnv(base.with_updates({"sensors.delay": 3, "sensors.bias.z_s": 0.01}),
                                  max_time=0.3)  # fmt: skip
    actions = np.random.default_rng(0).uniform(-1, 1, (30, 1))
    ref = [plain.reset(seed=2)[1]["measurement"]]
    ours = [late.reset(seed=2)[1]["measurement"]]
    for a in actions:
        ref.append(plain.step(a)[-1]["measurement"])
        ours.append(late.step(a)[-1]["measurement"])
    ref_a, ours_a = np.array(ref), np.array(ours)
    bias = np.zeros(ref_a.shape[1])
    bias[plain.observation_names.index("z_s")] = 0.01
    shifted = np.vstack([np.repeat(ref_a[:1], 3, axis=0), ref_a[:-3]]) + bias
    np.testing.assert_allclose(ours_a, shifted, rtol=0, atol=1e-15)
    assert np.max(np.abs(np.diff(ref_a[:, 0]))) > 0.0  # the car moves


@pytest.mark.parametrize("model", ["quarter_car", "half_car", "full_car"])
def test_the_contract_on_every_vehicle(model: str) -> None:
    """One action per valve, the vehicle's channel table as the observation, finite
    outputs, same seed same episode (road and noise), another seed another, and
    gymnasium's and stable-baselines3's checkers."""
    sc = car(model, sensors={"z_s_ddot": 0.05, "heave_ddot": 0.05})
    env = PneumaticSuspensionEnv(sc, max_time=0.3)
    v = sc.vehicle
    channels = [ch.name for ch in v.channels()]
    assert env.observation_names == tuple(channels)
    assert env.action_space.shape == (len(v.corners),)
    assert env.observation_space.shape == (len(channels),)
    n_corners = {"quarter_car": 1, "half_car": 2, "full_car": 4}[model]
    assert len(v.corners) == n_corners
    body = {"quarter_car": (), "half_car": ("heave", "pitch"),
            "full_car": ("heave", "pitch", "roll")}  # fmt: skip
    for dof in body[model]:
        assert f"{dof}_ddot" in env.observation_names
    actions = np.random.default_rng(3).uniform(-1, 1, (30, n_corners)).astype(np.float32)
    a_obs, a_rew = episode(env, 4, actions)
    b_obs, b_rew = episode(env, 4, actions)
    c_obs, _ = episode(env, 5, actions)
    assert a_obs.shape == (31, len(channels)) and a_obs.dtype == np.float32
    assert np.all(np.isfinite(a_obs)) and np.all(np.isfinite(a_rew)) and np.all(a_rew < 0.0)
    np.testing.assert_array_equal(a_obs, b_obs)
    np.testing.assert_array_equal(a_rew, b_rew)
    assert not np.array_equal(a_obs, c_obs)
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
        sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
        sb3.check_env(env, warn=True)


@pytest.mark.parametrize("model", ["half_car", "full_car"])
def test_the_reward_is_the_body_accelerations_and_the_corner_penalties(model: str) -> None:
    """The reward term by term from ``info`` (the weights ISO 2631-1's vibration total
    value gives heave, pitch and roll), the voltages per corner, and a corner's valve
    moving its own corner: the action reaches the valve it names."""
    sc = car(model, actuator={"voltage_limit": 8.0})
    env = PneumaticSuspensionEnv(sc, max_time=0.2, rsd_penalty=3.0, rtf_penalty=5.0)
    env.reset(seed=0)
    action = np.linspace(-1.0, 1.0, len(sc.vehicle.corners)).astype(np.float32)
    _, reward, *_, info = env.step(action)
    np.testing.assert_array_equal(info["u"], 8.0 * action.astype(np.float64))
    acc = info["accelerations"]
    k = {"heave_ddot": 1.0, "pitch_ddot": 0.40, "roll_ddot": 0.63}
    assert set(acc) == {"heave_ddot", "pitch_ddot", "roll_ddot"} - (
        {"roll_ddot"} if model == "half_car" else set()
    )
    expected = -sum(k[n] ** 2 * a**2 for n, a in acc.items())
    expected -= 3.0 * np.sum(np.abs(info["rsd"]) > 1) + 5.0 * np.sum(np.abs(info["rtf"]) > 1)
    assert float(reward) == pytest.approx(expected, rel=1e-12)
    # the heave acceleration in info is the measured channel's (noise-free here)
    i = env.observation_names.index("heave_ddot")
    assert info["measurement"][i] == pytest.approx(acc["heave_ddot"], rel=1e-12)
    # one valve open, the others shut: its own corner's pressure leads
    env.reset(seed=0)
    one = np.zeros(len(sc.vehicle.corners), dtype=np.float32)
    one[-1] = 1.0
    for _ in range(5):
        *_, info = env.step(one)
    names = env.observation_names
    pressures = [abs(info["measurement"][names.index(f"{c}.p_as")]) for c in sc.vehicle.corners]
    assert int(np.argmax(pressures)) == len(pressures) - 1 and pressures[-1] > 0.0


def test_a_wrong_action_size_names_the_corners() -> None:
    env = PneumaticSuspensionEnv(car("full_car"), max_time=0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected 4, one per corner \(FL, FR, RL, RR\)"):
        env.step(np.zeros(1))
    with pytest.raises(ValueError, match="rsd_penalty = -1.0"):
        PneumaticSuspensionEnv(car("half_car"), rsd_penalty=-1.0)


def test_only_the_channels_the_car_has_are_observed() -> None:
    """``sensors.channels``: the kinds the car has sensors for, at every corner."""
    sc = car("half_car", sensors={"channels": ["z_s_ddot", "deflection", "p_as"]})
    env = PneumaticSuspensionEnv(sc, max_time=0.1)
    assert env.observation_names == ("front.p_as", "front.z_s_ddot", "front.deflection",
                                     "rear.p_as", "rear.z_s_ddot", "rear.deflection")  # fmt: skip
    obs, info = env.reset(seed=0)
    assert obs.shape == (6,) and math.isfinite(float(np.sum(obs)))
