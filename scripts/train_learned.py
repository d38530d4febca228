"""Train the `learned` controller's policy: stable-baselines3 PPO on the Gymnasium
environment (``pneumatic_suspension.adapters.gym_env``, through its public constructor) on
the real valve of ``examples/scenarios/real_valve.toml`` with the realistic study's sensor
noise, over ISO 8608 roads of a random class, load, speed and seed per episode; then export
the policy to the ``.npz`` the controller reads and check the export against SB3.

Two phases (docs/controllers.md, "learned"): the policy network is first fitted to
skyhook's commands (behaviour cloning: ``BC_RUNS`` simulated skyhook runs on the same valve
and sensors, MSE, a warm start), then trained by PPO on the reward below. PPO from a random
network did not learn to hold the suspension's travel within the budget (500k steps: the
policy rode to the bump stop beyond the 2 s episodes; passive-level comfort otherwise).

Needs the ``learn`` extra (``pip install -e '.[learn]'``: stable-baselines3, torch 2.13.0
CPU, gymnasium). Run from the repository root::

    python scripts/train_learned.py --out runs/learned            # the shipped policy
    python scripts/train_learned.py --out runs/smoke --timesteps 256 --n-steps 64 --envs 2 \
        --bc-runs 2 --check-steps 300 --no-plot                     # a smoke run

It writes ``policy.npz`` (copy it to src/pneumatic_suspension/data/learned_policy.npz to
ship it), ``learning_curve.csv`` (per PPO episode: timesteps, wall time, road, load, speed,
seed, return, RMS body acceleration, the passive car's on that road, steps),
``learning_curve.png`` and ``training.json`` (hyperparameters, seeds, versions, training
time, the export check), and prints the training time and the export check as a JSON line.

Environment (per step = one 1 ms ECU sample, the valve command held over it):

* the command is applied one sample late (:class:`EcuDelay`, the realistic study's
  ``command_delay = 1`` at 1 kHz) and the policy sees its previous command beside the
  channels (``COMMAND_INPUT``), as the controller does from its state;
* inputs: deflection, z_s_dot, z_u_dot, p_as, z_s_ddot, z_u_ddot (noisy) and the
  previous command, each divided by the environment's scale and clipped to +-10;
* reward (per step, from the true state; :meth:`TrainingRoads.step`)::

      r = -[ (z_s_ddot / a_passive)^2 + W_TRAVEL RSD^2 + W_TYRE RTF^2 + W_EFFORT (u/u_max)^2
             + P_LIFT_OFF [|RTF| > 1] ]

  with ``a_passive`` the passive car's RMS body acceleration on that class, load and
  speed (one episode, measured when the environment is built), so that every road weighs
  alike (passive: about 1.2 a step). Past the suspension's travel (|RSD| > 1) or when the
  environment fails (chamber volume or pressure) the episode ends and costs
  ``FAILURE_COST`` for every step it had left: ending early never pays;

  the body acceleration is unweighted (ISO 2631-1 weighting would need a filter state the
  policy does not see; the study's metric is weighted, docs/paper-notes.md "learned").
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "scenarios" / "real_valve.toml"

# -- the written-down set-up -------------------------------------------------------------
SEED = 2027  # torch, numpy, the episode draws and the roads
SAMPLE_PERIOD = 1.0e-3  # s: the ECU's 1 kHz
EPISODE_TIME = 2.0  # s per episode (2000 steps)
ROAD_CLASSES = ("A", "B", "C", "D")
SPRUNG_MASSES = (400.0, 500.0, 600.0, 700.0)  # kg
SPEEDS = (10.0, 20.0, 30.0)  # m/s
#: the realistic study's sensor noise (std per sample); its quantisation is left out
#: (the environment refuses sensor resolution for now).
SENSOR_NOISE = {"z_s": 2.0e-4, "z_s_dot": 5.0e-3, "z_u": 2.0e-4, "z_u_dot": 5.0e-3,
                "p_as": 100.0, "z_u_ddot": 0.05, "z_s_ddot": 0.05,
                "deflection": 2.0e-4}  # fmt: skip
CHANNELS = ("deflection", "z_s_dot", "z_u_dot", "p_as", "z_s_ddot", "z_u_ddot")
COMMAND_INPUT = "command"
INPUT_CLIP = 10.0
# reward weights
W_TRAVEL = 1.0
W_TYRE = 1.0
W_EFFORT = 0.05
P_LIFT_OFF = 5.0  # per step with the tyre off the road
FAILURE_COST = 3.0  # per step left when the travel is exceeded (passive: about 1.2)
#: PPO (stable-baselines3 2.x); everything else at SB3's defaults.
PPO_HYPERPARAMETERS: dict[str, Any] = {
    "learning_rate": 1.0e-4,  # a fine-tune of the cloned policy
    "n_steps": 512,  # per environment: N_ENVS x 512 = 4096 steps per rollout
    "batch_size": 256,
    "n_epochs": 5,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "max_grad_norm": 0.5,
    # exploration: white Gaussian noise of std exp(-2.3) = 0.1 (1 V, past the 3 % dead
    # band); the valve integrates it into a small random walk of the pressure. (gSDE, its
    # noise held for 250 steps, drove the chamber away: a held offset is a pressure ramp.)
    "policy_kwargs": {"net_arch": [32, 32], "log_std_init": -2.3},  # tanh activations
}
VECNORMALIZE = {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0, "gamma": 0.99}
N_ENVS = 8  # environments stepped together (one process): one policy call for all
TIMESTEPS = 200_000


def base_scenario() -> dict[str, Any]:
    """real_valve.toml with the study's sensor noise and no controller of its own."""
    import tomllib

    sc = tomllib.loads(SCENARIO.read_text())
    sc["controller"] = {"name": "passive"}
    sc["sensors"] = {**SENSOR_NOISE, "seed": 3}
    return sc


def passive_rms_acc(env: Any) -> float:
    """RMS body acceleration (m/s^2) of the passive car (valve shut) over one episode of
    ``env`` on its road seed 1: the scale of the comfort term on that road."""
    env.reset(seed=0)
    acc2, n = 0.0, 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(1))
        acc2, n = acc2 + info["z_s_ddot"] ** 2, n + 1
        if terminated or truncated:
            return math.sqrt(acc2 / n)


class EcuDelay(gym.Wrapper):  # type: ignore[type-arg]
    """One-sample command delay: the action of step k is applied over step k + 1; the
    observation gets the pending (previous) action as its last input."""

    def __init__(self, env: gym.Env) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        self.pending = 0.0

    def reset(self, **kwargs: Any) -> Any:
        self.pending = 0.0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        applied, self.pending = self.pending, float(np.clip(np.asarray(action).ravel()[0], -1, 1))
        return self.env.step(np.array([applied]))


class TrainingRoads(gym.Env):  # type: ignore[type-arg]
    """Each episode a random ISO 8608 class, load and speed (a PneumaticSuspensionEnv each,
    built on first use) and a random road seed; observation, reward as the module says."""

    def __init__(self, seed: int = SEED) -> None:
        from pneumatic_suspension.adapters.gym_env import OBSERVATION_SCALES

        scales = dict((n, s) for n, s, _ in OBSERVATION_SCALES)
        self.inputs = (*CHANNELS, COMMAND_INPUT)
        self.input_scale = np.array([scales[c] for c in CHANNELS] + [1.0])
        self.observation_space = gym.spaces.Box(-INPUT_CLIP, INPUT_CLIP, (len(self.inputs),))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self._base = base_scenario()
        self._envs: dict[tuple[str, float, float], EcuDelay] = {}
        self._draw = np.random.default_rng(seed)
        self.env: EcuDelay | None = None
        self.episode: dict[str, Any] = {}
        self.measurement = np.zeros(8)  # the last SI measurement behind the observation
        self.finished: dict[str, Any] = {}  # the last finished episode
        self._acc_ref: dict[tuple[str, float, float], float] = {}  # passive RMS acc, m/s^2
        self.acc_ref = 1.0

    def _env(self, key: tuple[str, float, float]) -> EcuDelay:
        from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

        if key not in self._envs:
            road_class, mass, speed = key
            sc = {**self._base, "plant": {**self._base.get("plant", {}), "sprung_mass": mass},
                  "road": {"type": "iso8608", "road_class": road_class, "speed": speed,
                           "seed": 1}}  # fmt: skip
            env = PneumaticSuspensionEnv(sc, control_period=SAMPLE_PERIOD, max_time=EPISODE_TIME)
            self._envs[key] = EcuDelay(env)
            self._acc_ref[key] = passive_rms_acc(env)
        return self._envs[key]

    def observe(self, measurement: np.ndarray, pending: float) -> np.ndarray:
        """The policy's input (the controller's ``o``) from the SI measurement vector."""
        from pneumatic_suspension.controllers.interface import MEASUREMENTS

        self.measurement = np.array(measurement, dtype=np.float64)
        y = [measurement[MEASUREMENTS.index(c)] for c in CHANNELS]
        return np.clip(np.array([*y, pending]) / self.input_scale, -INPUT_CLIP, INPUT_CLIP)

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        key = (str(self._draw.choice(ROAD_CLASSES)), float(self._draw.choice(SPRUNG_MASSES)),
               float(self._draw.choice(SPEEDS)))  # fmt: skip
        self.env = self._env(key)
        self.acc_ref = self._acc_ref[key]
        road_seed = int(self._draw.integers(0, 2**31 - 1))
        _, info = self.env.reset(seed=road_seed)
        self.episode = {"road_class": key[0], "sprung_mass": key[1], "speed": key[2],
                        "road_seed": road_seed, "return": 0.0, "acc2": 0.0, "steps": 0,
                        "passive_rms_acc": self.acc_ref}  # fmt: skip
        return self.observe(info["measurement"], 0.0), {}

    def step(self, action: Any) -> Any:
        assert self.env is not None
        _, env_reward, terminated, truncated, info = self.env.step(action)
        a_s, rsd, rtf = info["z_s_ddot"], info["rsd"], info["rtf"]
        u_n = info["u"] / self.env.unwrapped.voltage_limit  # type: ignore[attr-defined]
        cost = (a_s / self.acc_ref) ** 2 + W_TRAVEL * rsd**2 + W_TYRE * rtf**2
        cost += W_EFFORT * u_n**2 + P_LIFT_OFF * (abs(rtf) > 1.0)
        out = terminated or not (abs(rsd) <= 1.0) or not math.isfinite(cost)
        if out:  # past the travel (or failed): the rest of the episode at FAILURE_COST
            remaining = round(EPISODE_TIME / SAMPLE_PERIOD) - self.episode["steps"] - 1
            cost = (cost if math.isfinite(cost) else 0.0) + FAILURE_COST * max(remaining, 0)
            terminated, truncated = True, False
        reward = -cost
        self.episode["return"] += reward
        self.episode["acc2"] += a_s * a_s if math.isfinite(a_s) else 0.0
        self.episode["steps"] += 1
        if terminated or truncated:
            self.finished = dict(self.episode)
        obs = self.observe(info["measurement"], self.env.pending)
        return obs, reward, terminated, truncated, {}  # no info: SB3 deep-copies it


def export(model: Any, vecnorm: Any, inputs: tuple[str, ...], input_scale: np.ndarray,
           path: Path, training: dict[str, Any]) -> None:  # fmt: skip
    """Write the PPO policy's deterministic mean as the controller's .npz."""
    import torch

    from pneumatic_suspension.controllers.learned import POLICY_FORMAT

    layers = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    layers.append(model.policy.action_net)
    arrays: dict[str, Any] = {
        "format": np.array(POLICY_FORMAT),
        "inputs": np.array(inputs),
        "input_scale": input_scale,
        "input_clip": np.array(INPUT_CLIP),
        "obs_mean": vecnorm.obs_rms.mean,
        "obs_var": vecnorm.obs_rms.var,
        "obs_epsilon": np.array(vecnorm.epsilon),
        "obs_clip": np.array(vecnorm.clip_obs),
        "output_activation": np.array("identity"),
        "sample_period": np.array(SAMPLE_PERIOD),
        "voltage_limit": np.array(10.0),  # V: real_valve.toml's +-10 V
        "training": np.array(json.dumps(training)),
    }
    for i, layer in enumerate(layers):
        arrays[f"weight_{i}"] = layer.weight.detach().numpy().astype(np.float64)
        arrays[f"bias_{i}"] = layer.bias.detach().numpy().astype(np.float64)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)


def check_export(model: Any, vecnorm: Any, env: TrainingRoads, path: Path, n: int = 2000) -> float:
    """Max |SB3 deterministic action - the exported numpy policy's| over ``n`` states of
    a rollout of the trained policy (fresh roads)."""
    from pneumatic_suspension.controllers.interface import MEASUREMENTS
    from pneumatic_suspension.controllers.learned import load_policy

    policy = load_policy(path)
    picks = [MEASUREMENTS.index(c) for c in CHANNELS]
    rows, ours = [], []
    obs, _ = env.reset()
    pending = 0.0
    for _ in range(n):
        action, _ = model.predict(vecnorm.normalize_obs(obs[None, :]), deterministic=True)
        rows.append(np.asarray(action, dtype=np.float64).ravel()[0])
        si = np.array([*env.measurement[picks], pending])  # the controller's inputs
        ours.append(float(np.clip(policy.forward(si)[0], -1.0, 1.0)))
        obs, _, terminated, truncated, _ = env.step(action)
        pending = float(np.clip(np.asarray(action).ravel()[0], -1, 1))
        if terminated or truncated:
            obs, _ = env.reset()
            pending = 0.0
    return float(np.max(np.abs(np.array(rows) - np.array(ours))))


# -- the warm start: behaviour cloning of skyhook ------------------------------------------
#: skyhook (its tuned defaults) driven by the simulator on the same valve and sensors, at
#: 1 kHz with the one-sample delay: BC_RUNS runs of BC_TIME s, random class, load, speed
BC_RUNS = 24
BC_TIME = 6.0  # s
BC_EPOCHS = 20
BC_LEARNING_RATE = 1.0e-3
BC_BATCH = 256


def expert_data(seed: int, runs: int = BC_RUNS) -> tuple[np.ndarray, np.ndarray]:
    """(inputs in SI, the expert's normalised command) at every 1 ms sample of ``runs``
    skyhook runs (the study's sensor noise drawn on the true signals, ``deflection = z_s -
    z_u``, ``command`` the previous sample's command)."""
    import pneumatic_suspension as ps

    rng = np.random.default_rng(seed)
    base = base_scenario()
    rows, labels = [], []
    for _ in range(runs):
        sc = {**base, "controller": {"name": "skyhook"},
              "plant": {**base.get("plant", {}), "sprung_mass": float(rng.choice(SPRUNG_MASSES))},
              "road": {"type": "iso8608", "road_class": str(rng.choice(ROAD_CLASSES)),
                       "speed": float(rng.choice(SPEEDS)), "seed": int(rng.integers(1, 2**31))},
              "simulation": {**base["simulation"], "duration": BC_TIME,
                             "sample_period": SAMPLE_PERIOD, "command_delay": 1}}  # fmt: skip
        r = ps.simulate(ps.load_scenario(sc))
        every = round(SAMPLE_PERIOD / ps.load_scenario(sc).simulation.dt)
        names = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_s_ddot", "z_u_ddot", "u_cmd")
        sig = {k: np.asarray(r[k])[::every] for k in names}
        sig["deflection"] = sig["z_s"] - sig["z_u"]
        n = len(sig["u_cmd"])
        x = np.column_stack([sig[c] + SENSOR_NOISE[c] * rng.standard_normal(n) for c in CHANNELS])
        command = sig["u_cmd"] / 10.0
        previous = np.concatenate([[0.0], command[:-1]])
        rows.append(np.column_stack([x, previous])[1:])
        labels.append(command[1:])
    return np.concatenate(rows), np.concatenate(labels)


def behaviour_clone(model: Any, vecnorm: Any, scale: np.ndarray, seed: int,
                    runs: int = BC_RUNS) -> dict[str, Any]:  # fmt: skip
    """Fit the PPO policy's mean to skyhook's command (MSE, Adam), with the normalisation's
    statistics set from the same data (and its count, so that PPO moves them little)."""
    import torch

    x, y = expert_data(seed, runs)
    o = np.clip(x / scale, -INPUT_CLIP, INPUT_CLIP)
    vecnorm.obs_rms.mean = o.mean(axis=0)
    vecnorm.obs_rms.var = o.var(axis=0)
    vecnorm.obs_rms.count = float(len(o))
    inputs = torch.as_tensor(vecnorm.normalize_obs(o), dtype=torch.float32)
    target = torch.as_tensor(y[:, None], dtype=torch.float32)
    net = torch.nn.Sequential(model.policy.mlp_extractor.policy_net, model.policy.action_net)
    optimiser = torch.optim.Adam(net.parameters(), lr=BC_LEARNING_RATE)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(BC_EPOCHS):
        for idx in torch.randperm(len(inputs), generator=gen).split(BC_BATCH):
            optimiser.zero_grad()
            loss = torch.mean((net(inputs[idx]) - target[idx]) ** 2)
            loss.backward()
            optimiser.step()
    with torch.no_grad():
        mse = float(torch.mean((net(inputs) - target) ** 2))
    return {"samples": len(x), "mse": mse, "target_variance": float(np.var(y))}


def plot_curve(curve: list[dict[str, Any]], path: Path) -> None:
    """The learning curve: per PPO episode (exploration on) its return and its RMS body
    acceleration over the passive car's on the same road, by ISO class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    steps = np.array([float(r["timesteps"]) for r in curve])
    ratio = [float(r["rms_acc"]) / float(r["passive_rms_acc"]) for r in curve]
    for cls in ROAD_CLASSES:
        sel = [i for i, r in enumerate(curve) if r["road_class"] == cls]
        axes[0].plot(steps[sel], [float(curve[i]["return"]) for i in sel], ".", ms=4, label=cls)
        axes[1].plot(steps[sel], [ratio[i] for i in sel], ".", ms=4, label=cls)
    axes[0].set_ylabel("episode return")
    axes[1].axhline(1.0, color="grey", lw=0.8)
    axes[1].set_ylabel("RMS body acc. / passive")
    axes[1].set_xlabel("PPO timesteps (1 ms each), after the behaviour cloning")
    axes[0].legend(title="ISO class", ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--timesteps", type=int, default=TIMESTEPS, help="PPO timesteps")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--n-steps", type=int, default=PPO_HYPERPARAMETERS["n_steps"],
                        help="PPO rollout length (smaller for a smoke run)")  # fmt: skip
    parser.add_argument("--envs", type=int, default=N_ENVS, help="environments stepped together")
    parser.add_argument("--check-steps", type=int, default=2000,
                        help="states the export is checked on")  # fmt: skip
    parser.add_argument("--bc-runs", type=int, default=BC_RUNS, help="skyhook runs to clone")
    parser.add_argument("--no-plot", action="store_true", help="no learning_curve.png")
    args = parser.parse_args(argv)

    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    roads = [TrainingRoads(args.seed + 1000 * i) for i in range(args.envs)]
    vec = DummyVecEnv([lambda r=r: r for r in roads])  # type: ignore[misc]
    vec.seed(args.seed)
    vecnorm = VecNormalize(vec, **VECNORMALIZE)
    batch = min(PPO_HYPERPARAMETERS["batch_size"], args.envs * args.n_steps)
    hyper = {**PPO_HYPERPARAMETERS, "n_steps": args.n_steps, "batch_size": batch}
    model = PPO("MlpPolicy", vecnorm, seed=args.seed, device="cpu", verbose=0, **hyper)
    start_bc = time.perf_counter()
    clone = behaviour_clone(model, vecnorm, roads[0].input_scale, args.seed, args.bc_runs)
    clone["time_s"] = round(time.perf_counter() - start_bc, 1)
    print(f"behaviour cloning of skyhook: {clone}", flush=True)

    curve: list[dict[str, Any]] = []
    start = time.perf_counter()

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            for i in np.flatnonzero(self.locals["dones"]):
                ep = roads[i].finished
                curve.append({"timesteps": self.num_timesteps,
                              "wall_time_s": round(time.perf_counter() - start, 2),
                              "road_class": ep["road_class"], "sprung_mass": ep["sprung_mass"],
                              "speed": ep["speed"], "road_seed": ep["road_seed"],
                              "return": ep["return"],
                              "rms_acc": math.sqrt(ep["acc2"] / max(ep["steps"], 1)),
                              "passive_rms_acc": ep["passive_rms_acc"],
                              "steps": ep["steps"]})  # fmt: skip
                if len(curve) % 20 == 0:
                    c = curve[-20:]
                    print(
                        f"{self.num_timesteps:8d} steps {curve[-1]['wall_time_s']:7.0f} s  "
                        f"mean return {np.mean([r['return'] for r in c]):9.1f}",
                        flush=True,
                    )
            return True

    model.learn(total_timesteps=args.timesteps, callback=Curve())
    train_time = time.perf_counter() - start + clone["time_s"]

    training = {"algorithm": "PPO", "stable_baselines3": stable_baselines3.__version__,
                "torch": torch.__version__, "seed": args.seed, "timesteps": args.timesteps,
                "training_time_s": round(train_time, 1), "hyperparameters": hyper,
                "vecnormalize": VECNORMALIZE, "behaviour_cloning": {**clone, "runs": args.bc_runs,
                "run_time_s": BC_TIME, "epochs": BC_EPOCHS, "learning_rate": BC_LEARNING_RATE,
                "batch": BC_BATCH, "expert": "skyhook (defaults)"}, "sample_period": SAMPLE_PERIOD,
                "episode_time": EPISODE_TIME, "n_envs": args.envs, "road_classes": ROAD_CLASSES,
                "sprung_masses": SPRUNG_MASSES, "speeds": SPEEDS, "sensor_noise": SENSOR_NOISE,
                "reward": {"w_travel": W_TRAVEL, "w_tyre": W_TYRE, "w_effort": W_EFFORT,
                           "p_lift_off": P_LIFT_OFF, "failure_cost": FAILURE_COST},
                "command_delay": 1, "scenario": str(SCENARIO.relative_to(ROOT))}  # fmt: skip
    path = args.out / "policy.npz"
    export(model, vecnorm, roads[0].inputs, roads[0].input_scale, path, training)
    check_env = TrainingRoads(args.seed + 1)
    max_diff = check_export(model, vecnorm, check_env, path, args.check_steps)
    training["export_max_abs_diff"] = max_diff
    (args.out / "training.json").write_text(json.dumps(training, indent=2) + "\n")
    with open(args.out / "learning_curve.csv", "w", newline="") as f:
        fields = ["timesteps", "wall_time_s", "road_class", "sprung_mass", "speed",
                  "road_seed", "return", "rms_acc", "passive_rms_acc", "steps"]  # fmt: skip
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(curve)
    if not args.no_plot and curve:
        plot_curve(curve, args.out / "learning_curve.png")
    print(json.dumps({"training_time_s": round(train_time, 1), "timesteps": args.timesteps,
                      "episodes": len(curve), "export_max_abs_diff": max_diff,
                      "policy": str(path)}))  # fmt: skip
    if max_diff > 1e-5:
        print(f"export check failed: max |diff| = {max_diff:.3g}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
