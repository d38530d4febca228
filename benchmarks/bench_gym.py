"""The Gymnasium environment's cost per step on the quarter, the half and the full car,
side by side in one run.

Run: ``python benchmarks/bench_gym.py [--episodes N] [--seconds S]`` (needs the ``gym``
extra). Each car: ``real_valve.toml`` (the quarter car: valve, noisy and quantised
sensors), the half car on the same valves and road, ``full_car_iso_c.toml`` (four
valves, noisy sensors); control period 0.01 s (100 RK4 steps of 1e-4 s per action),
random actions. A warm-up episode first (numba's compile or cache load), then the best
of ``--episodes`` timed episodes of ``--seconds`` simulated seconds. Prints, per car,
the environment steps per second, the microseconds per RK4 step and the real-time
factor, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

import pneumatic_suspension as ps
from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"


def cars() -> dict[str, ps.Scenario]:
    quarter = ps.load_scenario(str(SCENARIOS / "real_valve.toml"))
    half = quarter.with_updates({"vehicle": {"model": "half_car"}})
    full = ps.load_scenario(str(SCENARIOS / "full_car_iso_c.toml"))
    return {"quarter_car": quarter, "half_car": half, "full_car": full}


def episode(env: PneumaticSuspensionEnv, seed: int) -> tuple[float, int]:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    steps = 0
    start = time.perf_counter()
    while True:
        action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        *_, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    return time.perf_counter() - start, steps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args(argv)
    out: dict[str, Any] = {"benchmark": "gym", "seconds": args.seconds}
    print(
        f"{'car':<12}{'corners':>8}{'obs':>5}{'steps/s':>10}{'us/RK4 step':>13}{'x real time':>13}"
    )
    for name, sc in cars().items():
        env = PneumaticSuspensionEnv(sc, max_time=args.seconds)
        episode(env, 0)  # compile or load the cache
        best, steps = min(episode(env, k + 1) for k in range(args.episodes))
        rk4 = steps * env.n_sub
        row = {
            "corners": len(env.corners),
            "observations": env.observation_space.shape[0],
            "steps_per_s": steps / best,
            "us_per_rk4_step": 1e6 * best / rk4,
            "real_time_factor": steps * env.control_period / best,
        }
        out[name] = row
        print(f"{name:<12}{row['corners']:>13}{row['observations']:>13}"
              f"{row['steps_per_s']:>13.0f}{row['us_per_rk4_step']:>13.2f}"
              f"{row['real_time_factor']:>13.1f}")  # fmt: skip
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
