"""``learned``'s cost in a run beside passive and skyhook, and its step against numpy.

    .venv/bin/python benchmarks/bench_learned.py [--duration 10] [--repeats 5]

The realistic study's valve (examples/scenarios/real_valve.toml) on its ISO 8608 class C
road at 20 m/s, every controller at 1 kHz with a one-sample command delay. Side by side in
one run: the wall time of a warm ``simulate`` (best of ``--repeats``, after a first run
that compiles) for passive, skyhook and learned (the compiled MLP step), and the time of
one learned step called alone, compiled against the same forward pass in numpy
(``Policy.forward``, what a plain-Python controller would run per sample). Printed: a
table and a last line with one JSON object of the same figures.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

import pneumatic_suspension as ps
from pneumatic_suspension.controllers.learned import LearnedConfig, learned_step, load_policy

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="run length (s)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    base = ps.load_scenario(ROOT / "examples" / "scenarios" / "real_valve.toml").with_updates(
        {"road.speed": 20.0, "simulation.duration": args.duration,
         "simulation.sample_period": 1e-3, "simulation.command_delay": 1}
    )  # fmt: skip
    out: dict[str, float] = {}
    for name in ("passive", "skyhook", "learned"):
        sc = base.with_updates({"controller": {"name": name}})
        ps.simulate(sc)  # compile
        best = min(_timed(lambda sc=sc: ps.simulate(sc)) for _ in range(args.repeats))
        out[f"simulate_{name}_s"] = best
    cfg = LearnedConfig()
    p = cfg.pack_parameters(cfg.parameters(None, 1e-3, 10.0))
    y, state, diag = np.full(8, 0.01), np.zeros(1), np.zeros(1)
    learned_step(0.0, y, state, p, 1e-3, diag)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        learned_step(0.0, y, state, p, 1e-3, diag)
    out["step_compiled_us"] = (time.perf_counter() - t0) / n * 1e6
    policy = load_policy()
    picks = [ps.MEASUREMENTS.index(c) for c in policy.inputs if c != "command"]
    t0 = time.perf_counter()
    for _ in range(n // 10):
        policy.forward(np.array([*y[picks], state[0]]))
    out["step_numpy_us"] = (time.perf_counter() - t0) / (n // 10) * 1e6
    out["load_average_1min"] = os.getloadavg()[0]
    print(f"{args.duration:g} s runs at 1 kHz with a one-sample delay (best of {args.repeats}):")
    for name in ("passive", "skyhook", "learned"):
        print(f"  simulate {name:<8} {out[f'simulate_{name}_s'] * 1e3:8.1f} ms")
    print(f"  learned step alone: compiled {out['step_compiled_us']:.2f} us (a Python call "
          f"from the interpreter), numpy forward {out['step_numpy_us']:.1f} us")  # fmt: skip
    print(f"  load average {out['load_average_1min']:.1f}")
    print(json.dumps(out))


def _timed(run: object) -> float:
    t0 = time.perf_counter()
    run()  # type: ignore[operator]
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
