"""The `learned` controller: an MLP policy from an .npz, evaluated by a compiled step.

Oracles: an independent numpy forward pass of the file's arrays (written out here, not the
module's ``Policy.forward``), the valve limit, the passive car on the same road, and for
training: stable-baselines3's own deterministic action (checked by the script)."""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.controllers.interface import MEASUREMENTS
from pneumatic_suspension.controllers.learned import (
    POLICY_FORMAT,
    LearnedConfig,
    default_policy_path,
    learned_step,
    load_policy,
)

ROOT = Path(__file__).resolve().parents[1]
REAL_VALVE = ROOT / "examples" / "scenarios" / "real_valve.toml"
SHIPPED = default_policy_path()


def ecu(controller: Any, **updates: Any) -> ps.Scenario:
    """real_valve.toml at 1 kHz with the one-sample command delay, 20 m/s, 6 s."""
    return ps.load_scenario(REAL_VALVE).with_updates(
        {"controller": controller, "road.speed": 20.0, "simulation.duration": 6.0,
         "simulation.sample_period": 1.0e-3, "simulation.command_delay": 1, **updates}
    )  # fmt: skip


def raw(path: Path) -> dict[str, Any]:
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def numpy_forward(arrays: dict[str, Any], y: np.ndarray, command: float) -> float:
    """The policy written out from the file's arrays: scale, clip, normalise, clip, the
    layers with tanh between them; the normalised command before its [-1, 1] clip."""
    x = []
    for name, scale in zip(arrays["inputs"], arrays["input_scale"], strict=True):
        value = command if str(name) == "command" else y[MEASUREMENTS.index(str(name))]
        x.append(np.clip(value / scale, -arrays["input_clip"], arrays["input_clip"]))
    std = np.sqrt(arrays["obs_var"] + arrays["obs_epsilon"])
    h = np.clip((np.array(x) - arrays["obs_mean"]) / std, -arrays["obs_clip"], arrays["obs_clip"])
    n = sum(1 for k in arrays if k.startswith("weight_"))
    for i in range(n):
        h = arrays[f"weight_{i}"] @ h + arrays[f"bias_{i}"]
        if i < n - 1 or str(arrays["output_activation"]) == "tanh":
            h = np.tanh(h)
    return float(h[0])


def write_policy(path: Path, **changes: Any) -> Path:
    """A small random policy file (3 inputs, 2 tanh layers of 5), fields overridable."""
    rng = np.random.default_rng(7)
    arrays: dict[str, Any] = {
        "format": np.array(POLICY_FORMAT),
        "inputs": np.array(["z_s_dot", "deflection", "command"]),
        "input_scale": np.array([1.0, 0.1, 1.0]),
        "input_clip": np.array(10.0),
        "obs_mean": np.array([0.01, -0.02, 0.0]),
        "obs_var": np.array([0.04, 0.5, 0.2]),
        "obs_epsilon": np.array(1e-8),
        "obs_clip": np.array(10.0),
        "output_activation": np.array("identity"),
        "sample_period": np.array(1e-3),
        "voltage_limit": np.array(10.0),
        "weight_0": rng.normal(size=(5, 3)), "bias_0": rng.normal(size=5),
        "weight_1": rng.normal(size=(5, 5)), "bias_1": rng.normal(size=5),
        "weight_2": rng.normal(size=(1, 5)), "bias_2": rng.normal(size=1),
    }  # fmt: skip
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(path, **arrays)
    return path


def step_of(config: LearnedConfig, limit: float) -> Any:
    p = config.pack_parameters(config.parameters(None, 1e-3, limit))
    diag = np.zeros(len(LearnedConfig.diagnostics))

    def step(y: np.ndarray, command: float) -> tuple[float, float]:
        state = np.array([command])
        u, status = learned_step(0.0, y, state, p, 1e-3, diag)
        assert status == 0
        assert state[0] == pytest.approx(np.clip(diag[0], -1, 1), abs=0)  # the command kept
        return u, diag[0]

    return step


# -- the step against the file ---------------------------------------------------------------
@pytest.mark.parametrize("which", ["shipped", "random"])
def test_the_compiled_step_is_the_numpy_forward_pass(tmp_path: Path, which: str) -> None:
    path = SHIPPED if which == "shipped" else write_policy(tmp_path / "p.npz")
    arrays = raw(path)
    config = LearnedConfig(policy=None if which == "shipped" else str(path))
    step = step_of(config, 10.0)
    rng = np.random.default_rng(1)
    scales = np.array([0.02, 0.3, 0.02, 0.5, 3e3, 30.0, 3.0, 0.03])
    worst = 0.0
    for k in range(300):
        y = rng.normal(size=8) * scales * (30.0 if k % 10 == 0 else 1.0)  # some past the clip
        command = float(rng.uniform(-1.0, 1.0))
        u, action = step(y, command)
        expected = numpy_forward(arrays, y, command)
        worst = max(worst, abs(action - expected))
        assert u == pytest.approx(10.0 * np.clip(expected, -1.0, 1.0), abs=1e-9)
    assert worst < 1e-9
    # the loaded file says what it reads: no undeclared channel
    assert set(config.measurements()) <= {str(n) for n in arrays["inputs"]}


def test_the_command_is_clipped_to_the_valve_limit(tmp_path: Path) -> None:
    big = write_policy(tmp_path / "big.npz", bias_2=np.array([50.0]))
    step = step_of(LearnedConfig(policy=str(big)), 3.0)
    y = np.zeros(8)
    u, action = step(y, 0.0)
    assert action > 1.0 and u == 3.0
    small = write_policy(tmp_path / "small.npz", bias_2=np.array([-50.0]))
    u, action = step_of(LearnedConfig(policy=str(small)), 3.0)(y, 0.0)
    assert action < -1.0 and u == -3.0
    # no scenario limit (the ideal valve): the limit the policy was trained on
    u, _ = step_of(LearnedConfig(policy=str(small)), float("inf"))(y, 0.0)
    assert u == -10.0


def test_the_contract_and_determinism() -> None:
    ps.check_controller({"name": "learned"}, scenario=ecu({"name": "learned"}))
    a = ps.simulate(ecu({"name": "learned"}, **{"simulation.duration": 1.0}))
    b = ps.simulate(ecu({"name": "learned"}, **{"simulation.duration": 1.0}))
    assert np.array_equal(a["u"], b["u"]) and np.all(np.isfinite(a["u"]))
    assert np.max(np.abs(a["u"])) <= 10.0


@pytest.mark.parametrize(
    ("changes", "what"),
    [
        ({"format": np.array("something/else")}, "format = 'something/else'"),
        ({"bias_1": None}, "'bias_1' is missing"),
        ({"weight_1": np.ones((5, 4))}, "weight_1 (5, 4)"),
        ({"weight_2": np.ones((2, 5)), "bias_2": np.ones(2)}, "2 outputs"),
        ({"inputs": np.array(["z_s_dot", "speed", "command"])}, "'speed'"),
        ({"obs_var": np.ones(2)}, "obs_var has shape (2,)"),
        ({"input_scale": np.array([1.0, 0.0, 1.0])}, "input_scale must be > 0"),
        ({"output_activation": np.array("relu")}, "'relu'"),
    ],
)
def test_a_malformed_policy_file_is_named(tmp_path: Path, changes: dict, what: str) -> None:
    path = write_policy(tmp_path / "bad.npz", **changes)
    with pytest.raises(ps.ScenarioError) as err:
        ps.load_scenario({"controller": {"name": "learned", "policy": str(path)}})
    assert "controller.policy" in str(err.value) and str(path) in str(err.value)
    assert what in str(err.value), str(err.value)


def test_a_missing_or_unreadable_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ps.ScenarioError, match=r"controller.policy.*nope.npz.*no such file"):
        ps.load_scenario({"controller": {"name": "learned", "policy": "nope.npz"}})
    text = tmp_path / "policy.npz"
    text.write_text("not a zip")
    with pytest.raises(ps.ScenarioError, match=r"not a readable \.npz.*expected an \.npz"):
        ps.load_scenario({"controller": {"name": "learned", "policy": str(text)}})


# -- the shipped policy on the real valve ------------------------------------------------------
def test_the_shipped_policy_rides_better_than_passive_on_iso_c() -> None:
    learned = ps.simulate(ecu({"name": "learned"}))
    passive = ps.simulate(ecu({"name": "passive"}))
    assert learned.status == "ok"
    ml, mp = learned.metrics("steady"), passive.metrics("steady")
    ratio = ml["rms_acc_weighted"] / mp["rms_acc_weighted"]
    assert ratio < RATIO_BOUND, ratio
    assert ml["max_abs_rsd"] < 1.6 and ml["max_abs_rtf"] < 1.0
    training = load_policy().training
    assert training["algorithm"] == "PPO" and training["training_time_s"] < 30 * 60


#: measured 0.774 on this road (skyhook 0.764; docs/controllers.md, "learned"): a real
#: margin below passive, above the measurement
RATIO_BOUND = 0.85


def test_it_runs_per_corner_on_the_full_car() -> None:
    sc = ps.load_scenario(ROOT / "examples" / "scenarios" / "full_car_iso_c.toml")
    sc = sc.with_updates({"controller": {"name": "learned"}, "simulation.duration": 0.5,
                          "simulation.sample_period": 1e-3})  # fmt: skip
    result = ps.simulate(sc)
    assert result.status == "ok"
    commands = [f"{corner}.u_cmd" for corner in ("FL", "FR", "RL", "RR")]
    assert all(np.all(np.isfinite(result[c])) and np.any(result[c] != 0) for c in commands)
    # each corner on its own channels: the left and right wheels see different roads
    assert not np.array_equal(result["FL.u_cmd"], result["FR.u_cmd"])


# -- the training script (stable-baselines3) ------------------------------------------------
def test_a_smoke_training_exports_a_policy_that_runs(tmp_path: Path) -> None:
    if importlib.util.find_spec("stable_baselines3") is None:
        reason = "stable-baselines3 is not installed (pip install -e '.[learn]')"
        if os.environ.get("CI"):
            pytest.fail(f"{reason} (CI is set: the smoke training must run)")
        pytest.skip(reason)
    spec = importlib.util.spec_from_file_location("train_learned", ROOT / "scripts" /
                                                  "train_learned.py")  # fmt: skip
    assert spec is not None and spec.loader is not None
    train = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(train)
    out = tmp_path / "run"
    args = ["--out", str(out), "--timesteps", "256", "--n-steps", "64", "--envs", "2",
            "--check-steps", "300", "--bc-runs", "2", "--no-plot"]  # fmt: skip
    assert train.main(args) == 0  # includes: SB3's actions == the export's to 1e-5
    training = json.loads((out / "training.json").read_text())
    assert training["export_max_abs_diff"] < 1e-5  # float32 torch against float64 numpy
    assert training["hyperparameters"]["gamma"] == train.PPO_HYPERPARAMETERS["gamma"]
    assert (out / "learning_curve.csv").read_text().startswith("timesteps,")
    result = ps.simulate(ecu({"name": "learned", "policy": str(out / "policy.npz")},
                             **{"simulation.duration": 0.5}))  # fmt: skip
    assert result.status == "ok" and np.all(np.isfinite(result["u"]))
