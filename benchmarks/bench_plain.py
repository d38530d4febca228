"""The cost of a controller in plain Python: the loop's overhead per sample beyond the
user's own code.

    .venv/bin/python benchmarks/bench_plain.py [--duration 5] [--repeat 5]

Side by side in one process, on the quarter car over an ISO 8608 class C road at 20 m/s
(ideal actuator, dt = 1e-4 s), at an ECU's 1 kHz and at the plant's 10 kHz:

* ``pd`` - ``examples/controllers/pd.py``, the compiled step (the reference: the loop
  never leaves machine code);
* ``numpy_pd`` - ``examples/controllers/numpy_pd.py``, the same law in plain numpy: the
  compiled loop stops at every sample and ``controllers.plain`` calls its
  ``step(t, y)``
  (the two give the same run to the bit);
* ``null`` - a plain-Python controller whose step returns 0.0 and does nothing else:
  what the plain path costs per sample with (almost) no user code;
* the user's own code: ``NumpyPD.step`` called directly as many times, on the same
  measurement.

The figures are CPU seconds of this process (``time.process_time``; the median of
``--repeat`` runs after one untimed run), so other load on a shared machine hardly moves
them. Overhead per sample = (plain run - compiled run) / samples - the user's step alone.
The last line is one JSON object with the same figures (us per sample).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

import pneumatic_suspension as ps
from pneumatic_suspension import ControllerConfig, register_controller
from pneumatic_suspension.controllers.plugins import load_plugin

HERE = Path(__file__).resolve().parents[1]


class _Null:
    def step(self, t: float, y: np.ndarray) -> float:
        return 0.0


class NullConfig(ControllerConfig):
    """A plain-Python controller that commands 0 V: the plain path's own cost."""

    name: Literal["bench_null"] = "bench_null"
    measures: ClassVar = ("z_s",)

    def controller(self, plant: Any, sample_period: float, y0: Any) -> _Null:
        return _Null()


def cpu(repeat: int, fn: Callable[[], Any]) -> float:
    """The median CPU time (s) of ``repeat`` calls of ``fn`` after one untimed call."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per figure")
    args = ap.parse_args()
    load_plugin(str(HERE / "examples/controllers/pd.py"))
    numpy_pd = load_plugin(str(HERE / "examples/controllers/numpy_pd.py"))
    register_controller(NullConfig)

    figures: dict[str, Any] = {"duration_s": args.duration}
    print(f"quarter car, ISO C at 20 m/s, dt 1e-4 s, {args.duration:g} s per run; CPU us")
    print(f"{'rate':>7}  {'pd (compiled)':>14}  {'numpy_pd':>9}  {'null':>7}  "
          f"{'user step':>9}  {'overhead':>8}  {'overhead, null':>14}")  # fmt: skip
    for rate, period in (("1 kHz", 1.0e-3), ("10 kHz", 1.0e-4)):
        base = ps.load_scenario(
            {
                "road": {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 1},
                "simulation": {
                    "duration": args.duration,
                    "dt": 1.0e-4,
                    "sample_period": period,
                },
            }
        )
        samples = round(args.duration / period) + 1
        run: dict[str, float] = {}
        for name in ("pd", "numpy_pd", "bench_null"):
            sc = base.replace(controller=ps.load_scenario({"controller": name}).controller)
            run[name] = cpu(args.repeat, lambda sc=sc: ps.run_scenario(sc, record=False))
        obj = numpy_pd.NumpyPD(50.0, 30.0, 10.0)
        y = np.full(len(ps.MEASUREMENTS), 1.0e-3)

        def user(obj: Any = obj, y: np.ndarray = y, n: int = samples) -> None:
            for k in range(n):
                obj.step(k * 1.0e-3, y)

        t_user = cpu(args.repeat, user)
        per = 1.0e6 / samples
        row = {
            "pd_us": run["pd"] * per,
            "numpy_pd_us": run["numpy_pd"] * per,
            "null_us": run["bench_null"] * per,
            "user_step_us": t_user * per,
            "overhead_us": (run["numpy_pd"] - run["pd"] - t_user) * per,
            "overhead_null_us": (run["bench_null"] - run["pd"]) * per,
        }
        figures[rate.replace(" ", "")] = row
        print(
            f"{rate:>7}  {row['pd_us']:>14.1f}  {row['numpy_pd_us']:>9.1f}  "
            f"{row['null_us']:>7.1f}  {row['user_step_us']:>9.1f}  {row['overhead_us']:>8.1f}  "
            f"{row['overhead_null_us']:>14.1f}"
        )
    print("us per controller sample; overhead = numpy_pd - pd - the user's step alone")
    print(json.dumps({"bench": "plain", **figures}))


if __name__ == "__main__":
    main()
