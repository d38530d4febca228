"""A Gymnasium rollout of the pneumatic suspension: no training, just the loop.

Run: ``python examples/gym_rollout.py [--steps N] [--seed S]`` (needs the ``gym``
extra). One episode on an ISO 8608 class C road at 20 m/s, the valve driven by a naive
velocity-feedback rule on the scaled observation (action = -2 * z_s_dot / (1 m/s),
clipped to [-1, 1], i.e. to the valve's +-limit), against the same episode with the
valve at 0 V. The rule does worse than 0 V (the valve sets the rate of the bellow
pressure, not a force, so a skyhook gain alone does not damp the body): what an agent
would have to learn.
It prints the return and its parts: the comfort term -sum(z_s_ddot^2) and the
rattle-space / tire-load / failure penalties (the reward is documented in
``pneumatic_suspension.adapters.gym_env``).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import pneumatic_suspension.adapters.gym_env  # noqa: F401  (registers PneumaticSuspension-v0)
from pneumatic_suspension import paper_scenario

ROAD = {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 3}


def rollout(policy: str, steps: int, seed: int) -> dict[str, float]:
    """One episode of at most ``steps`` control periods; the return and its parts."""
    scenario = paper_scenario("passive", road=ROAD, actuator__voltage_limit=10.0)
    env = gym.make("PneumaticSuspension-v0", scenario=scenario, max_episode_steps=steps)
    obs, info = env.reset(seed=seed)
    parts = {"return": 0.0, "comfort": 0.0, "penalties": 0.0, "steps": 0.0}
    while True:
        # obs[1]: z_s_dot / (1 m/s); the zero policy leaves the valve at 0 V
        action = np.clip([-2.0 * obs[1]], -1.0, 1.0) if policy == "velocity" else np.zeros(1)
        obs, reward, terminated, truncated, info = env.step(action)
        comfort = -(info["z_s_ddot"] ** 2)
        parts["return"] += float(reward)
        parts["comfort"] += comfort
        parts["penalties"] += float(reward) - comfort
        parts["steps"] += 1
        if terminated or truncated:
            break
    env.close()
    parts["t_end"] = info["t"]
    return parts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="control periods (0.01 s each)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (road and noise)")
    args = parser.parse_args(argv)
    print(f"{'policy':<8} {'steps':>5} {'t_end [s]':>9} {'return':>12} {'comfort':>12} "
          f"{'penalties':>10}")  # fmt: skip
    for policy in ("zero", "velocity"):
        p = rollout(policy, args.steps, args.seed)
        print(f"{policy:<8} {p['steps']:>5.0f} {p['t_end']:>9.2f} {p['return']:>12.4g} "
              f"{p['comfort']:>12.4g} {p['penalties']:>10.4g}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
