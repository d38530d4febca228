"""The closed loop around the plant: stops, recorded signals, metrics, JIT and pure
Python, user-written controllers."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import types
import warnings
from collections.abc import Iterator
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
import pytest

from conftest import STATE, number_after, scenario
from pneumatic_suspension import SimulationError, paper_scenario, simulate
from pneumatic_suspension.controllers import CompiledController, ControllerConfig
from pneumatic_suspension.controllers._law import P as LAW_P
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.experiments.paper import PAPER_CONTROLLERS
from pneumatic_suspension.result import SimulationResult
from pneumatic_suspension.scenario import Scenario, ScenarioError
from pneumatic_suspension.simulator import build_model, initial_measurement
from pneumatic_suspension.vehicles import CornerParameters

MODEL_BASED = ("backstepping", "eso_backstepping", "proposed")


def corner_controller(sc: Scenario) -> CompiledController:
    """The controller the simulator builds for the quarter car's one corner."""
    return compile_controller(sc, initial_measurement(sc, build_model(sc))).compiled[0]


# -- 6. the air-spring volume ------------------------------------------------------------

# A 0.5 m step up: the wheel follows the road, the body lags, the bellow (p = 0, no air
# force) is crushed: z_as0 + z_s - z_u reaches 0 at ~0.09 s.
CRUSH = scenario(
    road={"type": "step", "height": 0.5, "start_time": 0.05, "rise_time": 0.05},
    initial_state={"z_s": 0.0, "p_as": 0.0},
)


def _parse_state(message: str) -> dict[str, float]:
    return {n: number_after(f" {n}=", message) for n in STATE}


def test_volume_collapse_raises_naming_time_and_state() -> None:
    with pytest.raises(SimulationError) as info:
        simulate(CRUSH, duration=1.0)
    err = info.value
    res = err.result
    msg = str(err)
    assert "air-spring volume" in msg and "z_as0 + z_s - z_u <= 0" in msg
    t_stop = number_after("stopped at t = ", msg)
    assert t_stop == pytest.approx(res.stop_time, rel=1e-5)
    assert 0.05 < res.stop_time < 1.0
    state = _parse_state(msg)  # the offending state, 6 significant digits
    height = CRUSH.plant.air_spring_height + state["z_s"] - state["z_u"]
    assert height <= 1e-5, f"message state has a positive bellow height {height}"
    # signals are kept up to the last valid step
    dt = CRUSH.simulation.dt
    assert res.status == "volume"
    assert res.t.size == round(res.stop_time / dt)
    assert res.t[-1] == pytest.approx(res.stop_time - dt)
    heights = CRUSH.plant.air_spring_height + res["z_s"] - res["z_u"]
    assert np.all(heights > 0.0)
    assert heights[-1] < 0.01, "the recorded run should end just before the collapse"
    assert all(v.size == res.t.size for v in res.signals.values())


def test_volume_collapse_return_mode_keeps_the_partial_result() -> None:
    res = simulate(CRUSH, duration=1.0, on_error="return")
    assert res.status == "volume" and not res.completed
    assert "air-spring volume" in res.message
    with pytest.raises(SimulationError) as info:
        simulate(CRUSH, duration=1.0)
    assert res.message == info.value.result.message
    for name, values in res.signals.items():
        np.testing.assert_array_equal(values, info.value.result[name], err_msg=name)


def test_initial_state_with_non_positive_volume_is_rejected() -> None:
    with pytest.raises(ScenarioError) as info:
        simulate(CRUSH, initial_state=[-0.1, 0.0, 0.1, 0.0, 0.0])
    msg = str(info.value)
    assert "initial_state" in msg and "z_as0 + z_s - z_u" in msg
    assert "-0.02" in msg, msg  # 0.18 - 0.1 - 0.1


# -- 7. time-varying sprung mass, invisible to controllers -------------------------------


def test_recorded_sprung_mass_is_the_paper_variation() -> None:
    r = simulate(paper_scenario("passive"), duration=2.0, record_every=10)
    np.testing.assert_allclose(r["m_s"], 550.0 + 100.0 * np.sin(np.pi * r.t), rtol=1e-14)
    np.testing.assert_allclose(r["x5"], 0.0047 * r["p_as"] / r["m_s"], rtol=1e-14)


@pytest.mark.parametrize("name", MODEL_BASED)
def test_controllers_pack_the_nominal_mass_only(name: str) -> None:
    heavy = paper_scenario(name).with_updates(
        {"plant.sprung_mass": 650.0, "plant.bellow_stiffness": 2000.0}
    )
    light = paper_scenario(name).with_updates(
        {
            "plant.sprung_mass": 450.0,
            "plant.bellow_stiffness": 0.0,
            "disturbances.mass_variation": {"type": "zero"},
        }
    )
    packed = [corner_controller(sc) for sc in (heavy, light)]
    np.testing.assert_array_equal(packed[0].params, packed[1].params)
    np.testing.assert_array_equal(packed[0].initial_state, packed[1].initial_state)
    assert packed[0].params[LAW_P.nominal_mass] == 550.0
    for bad in (650.0, 450.0, 2000.0):
        assert bad not in packed[0].params, f"{bad} leaked into {name}'s parameters"
    other = heavy.with_updates({"controller.nominal_sprung_mass": 600.0})
    assert corner_controller(other).params[LAW_P.nominal_mass] == 600.0


# -- 8. online metrics equal offline metrics --------------------------------------------


def _assert_metrics_equal(online: dict[str, Any], offline: dict[str, Any], label: str) -> None:
    missing = set(offline) - set(online) - {"ppf_violated"}
    assert not missing, f"{label}: online metrics lack {missing}"
    for key in offline:
        if key == "ppf_violated":
            continue
        a, b = float(online[key]), float(offline[key])
        if math.isnan(b) or math.isinf(b):
            assert a == b or (math.isnan(a) and math.isnan(b)), f"{label} {key}: {a} vs {b}"
        else:
            assert a == pytest.approx(b, rel=1e-9, abs=1e-300), f"{label} {key}: {a} vs {b}"


@pytest.mark.parametrize("name", PAPER_CONTROLLERS)
def test_online_metrics_equal_offline_metrics(name: str) -> None:
    sc = paper_scenario(name)
    r = simulate(sc, duration=3.0)
    assert r.completed
    _assert_metrics_equal(r.online_metrics["full"], r.metrics(), f"{name} full")
    steady = (sc.metrics.steady_start, math.inf)
    _assert_metrics_equal(r.online_metrics["steady"], r.metrics(steady), f"{name} steady")
    # metrics only (nothing recorded) and sparse recording: the same accumulators
    for every in (0, 7):
        other = simulate(sc, duration=3.0, record_every=every)
        assert other.online_metrics == r.online_metrics, f"record_every={every}"


# -- 9. NUMBA_DISABLE_JIT=1 runs the same source as plain Python -----------------------

_PURE_PYTHON_RUN = """
import json, sys
import numba
assert numba.config.DISABLE_JIT
from pneumatic_suspension import paper_scenario, simulate
out = {}
for name in ("passive", "proposed"):
    r = simulate(paper_scenario(name), duration=0.02)
    out[name] = {"status": r.status, "signals": {k: v.tolist() for k, v in r.signals.items()},
                 "online": r.online_metrics}
json.dump(out, sys.stdout)
"""


def test_disable_jit_agrees_with_compiled() -> None:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", _PURE_PYTHON_RUN],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    pure = json.loads(proc.stdout)
    for name in ("passive", "proposed"):
        r = simulate(paper_scenario(name), duration=0.02)
        assert pure[name]["status"] == r.status == "ok"
        assert set(pure[name]["signals"]) == set(r.signals)
        for key, values in r.signals.items():
            other = np.array(pure[name]["signals"][key], dtype=float)
            scale = max(float(np.max(np.abs(values))), 1e-300)
            np.testing.assert_allclose(
                other, values, rtol=1e-9, atol=1e-9 * scale, err_msg=f"{name} {key}"
            )
        for window, metrics in r.online_metrics.items():
            for key, value in metrics.items():
                got = float(pure[name]["online"][window][key])
                assert got == pytest.approx(float(value), rel=1e-9, nan_ok=True), (
                    f"{name} {window} {key}"
                )


# -- 10. a user-written controller in plain Python --------------------------------------


def skyhook_step(t, y, state, params, sample_period, diagnostics):
    """u = -c z_s_dot (a proportional 'skyhook' on the body velocity), in plain Python."""
    u = -params[0] * y[1]
    diagnostics[0] = u
    return u, 0


_PYTHON_ONLY = types.SimpleNamespace(gain=40.0)  # numba cannot type this global


def skyhook_step_python_only(t, y, state, params, sample_period, diagnostics):
    u = -_PYTHON_ONLY.gain * y[1]
    diagnostics[0] = u
    return u, 0


class SkyhookConfig(ControllerConfig):
    name: Literal["test_skyhook"] = "test_skyhook"
    gain: float = 40.0
    python_only: bool = False
    measures: ClassVar = ("z_s_dot",)

    def build(
        self,
        plant: CornerParameters,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        step = skyhook_step_python_only if self.python_only else skyhook_step
        return CompiledController(
            self.name,
            step,
            np.array([self.gain]),
            np.zeros(1),
            diagnostic_names=("u_sky",),
            measures=self.measurements(),
        )


@pytest.fixture
def skyhook() -> Iterator[type[SkyhookConfig]]:
    from pneumatic_suspension import register_controller

    register_controller(SkyhookConfig)
    try:
        yield SkyhookConfig
    finally:
        ControllerConfig.registry.pop("test_skyhook", None)


def _check_skyhook(r: SimulationResult, gain: float) -> None:
    assert r.completed
    np.testing.assert_array_equal(r["u_sky"], -gain * r["z_s_dot"])
    np.testing.assert_array_equal(r["u"], r["u_sky"])
    assert np.max(np.abs(r["u"])) > 0.1 and np.max(np.abs(r["p_as"] - 5e4)) > 10.0


def test_plain_python_controller_is_compiled_by_the_simulator(skyhook: type[SkyhookConfig]) -> None:
    sc = paper_scenario("passive")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no fallback to the slow loop
        r = simulate(sc, controller={"name": "test_skyhook", "gain": 40.0}, duration=0.2)
    _check_skyhook(r, 40.0)
    assert r.scenario.controller.name == "test_skyhook"


def test_python_only_controller_falls_back_to_the_python_loop(
    skyhook: type[SkyhookConfig],
) -> None:
    """A step numba cannot compile runs as plain Python at each sample (with a
    RuntimeWarning), with the same result."""
    sc = paper_scenario("passive")
    with pytest.warns(RuntimeWarning, match="runs as plain Python"):
        slow = simulate(sc, controller=skyhook(python_only=True), duration=0.02)
    _check_skyhook(slow, 40.0)
    fast = simulate(sc, controller=skyhook(), duration=0.02)
    for name, values in fast.signals.items():
        np.testing.assert_allclose(slow[name], values, rtol=1e-12, atol=0, err_msg=name)


# -- the documented range of dt -----------------------------------------------------------


def test_the_largest_dt_the_scenario_accepts_runs_and_a_larger_one_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"simulation\.dt = 0\.004.*0 < dt < 0\.0025"):
        paper_scenario("passive").with_updates({"simulation.dt": 4e-3})
    for controller in ("passive", "proposed"):
        sc = paper_scenario(controller).with_updates({"simulation.dt": 2.49e-3})
        r = simulate(sc, duration=0.5)
        assert r.completed and np.all(np.isfinite(r["z_s"]))


def test_zero_order_hold_holds_the_voltage_over_each_sample_period() -> None:
    """sample_period = 10 dt: u changes only at the samples, and the controller sees the
    plant at those samples (the run differs from sampling every step)."""
    sc = paper_scenario("proposed")
    held = simulate(sc, duration=0.2, dt=1e-4, sample_period=1e-3)
    every = simulate(sc, duration=0.2, dt=1e-4)
    u = held["u"]
    k = np.arange(u.size)
    changes = np.flatnonzero(np.diff(u) != 0.0) + 1
    assert changes.size > 100
    assert np.all(k[changes] % 10 == 0), "u may change only at a sample (every 10 steps)"
    blocks = u[: (u.size - 1) // 10 * 10].reshape(-1, 10)
    assert np.all(blocks == blocks[:, :1])
    assert not np.allclose(u, every["u"])


def test_online_metric_keys_name_every_online_metric() -> None:
    from pneumatic_suspension.metric_registry import ONLINE_METRIC_KEYS

    r = simulate(paper_scenario("proposed"), duration=3.0, record_every=0)
    for window in ("full", "steady"):
        assert tuple(r.online_metrics[window]) == ONLINE_METRIC_KEYS, window


def test_sensor_noise_is_seeded_and_reaches_only_the_measurement() -> None:
    base = paper_scenario("proposed").with_updates({"simulation.duration": 0.5})
    noisy = base.with_updates({"sensors.z_s": 1e-4, "sensors.seed": 3})
    a, b = simulate(noisy), simulate(noisy)
    c = simulate(noisy.with_updates({"sensors.seed": 4}))
    clean = simulate(base)
    assert np.array_equal(a["u"], b["u"]) and np.array_equal(a["z_s"], b["z_s"])
    assert not np.array_equal(a["u"], c["u"])
    assert not np.array_equal(a["u"], clean["u"])
    # the passive controller reads no measurement: noise cannot change its run
    passive = paper_scenario("passive").with_updates({"simulation.duration": 0.5})
    p_noisy = simulate(passive.with_updates({"sensors.z_s": 1e-3, "sensors.p_as": 100.0}))
    assert np.array_equal(p_noisy["z_s"], simulate(passive)["z_s"])


def test_the_paper_specialisation_equals_the_general_loop_bit_for_bit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ideal sensors run a specialisation of the loop without the sensor models
    (``sensing=None``); the general loop, with every sensor model at zero, gives the same
    run, bit for bit. (The actuator is no specialisation any more: its laws are chosen
    by the type of the compiled model, so the ideal actuator compiles no valve.)"""
    from pneumatic_suspension import _core
    from pneumatic_suspension.sensors import Sensing, Sensors

    sc = paper_scenario("proposed").with_updates({"simulation.duration": 0.3})
    key = _core.model_key(build_model(sc))
    channels = sc.vehicle.channels()
    no_faults = np.zeros((0, 4))
    assert sc.sensors.build(channels, no_faults) is None  # the paper's: ideal sensors
    fast = simulate(sc)
    assert _core.loop_dispatcher(key, True).signatures == [_core.loop_signature(key, True).args]

    def zero_sensors(self: Sensors, channels: Any, faults: Any) -> Sensing:
        return Sensing(self.table(channels), int(self.delay), faults, int(self.seed))

    monkeypatch.setattr(Sensors, "build", zero_sensors)
    general = simulate(sc)
    loop = _core.loop_dispatcher(key, False)
    assert loop.signatures == [_core.loop_signature(key, False).args]
    assert fast.signals.keys() == general.signals.keys()
    for name, values in fast.signals.items():
        assert np.array_equal(values, general[name]), name
    assert fast.online_metrics == general.online_metrics


def test_valve_limit_clips_the_applied_voltage() -> None:
    sc = paper_scenario("backstepping").with_updates(
        {"simulation.duration": 0.5, "actuator.voltage_limit": 10.0}
    )
    r = simulate(sc)
    assert np.max(np.abs(r["u"])) <= 10.0
    assert np.max(np.abs(r["u"])) == pytest.approx(10.0)  # the limit is reached
    assert np.array_equal(r["u"], np.clip(r["u_cmd"], -10.0, 10.0))


def test_a_metrics_only_run_takes_the_same_memory_for_any_duration() -> None:
    """record=False on an ISO 8608 road: no array grows with the run's length (the road
    is a spatial profile, the metrics are accumulated online)."""
    import tracemalloc

    from pneumatic_suspension.simulator import run_scenario

    base = paper_scenario("proposed").with_updates(
        {"road": {"type": "iso8608", "road_class": "A", "speed": 10.0},
         "controller.ppf.rho_inf": 0.05}
    )  # fmt: skip
    peaks = []
    for duration in (1.0, 40.0):
        sc = base.with_updates({"simulation.duration": duration})
        run_scenario(sc, record=False)  # warm (compiled, caches filled)
        tracemalloc.start()
        run_scenario(sc, record=False)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    # 40x the steps; a table on the run's time grid would add 40 s / 5e-5 s * 16 B = 12.8 MB
    assert peaks[1] - peaks[0] < 200_000, peaks


def test_the_readmes_python_example_runs(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The README's ``From Python`` block, as a user would paste it (from the repo root)."""
    import re
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```python\n(.*?)```", text, re.S)
    assert block is not None
    monkeypatch.chdir(root)
    exec(compile(block.group(1), "README.md", "exec"), {})  # noqa: S102
    printed = capsys.readouterr().out.split()
    assert float(printed[0]) > 0.0 and printed[1] == "ppf"


def test_record_signals_keeps_only_the_chosen_signals_with_the_same_values() -> None:
    sc = paper_scenario("proposed").with_updates({"simulation.duration": 0.5})
    full = simulate(sc)
    chosen = simulate(sc, record_signals=["u", "z_s", "W_norm"])
    assert list(chosen.signals) == ["t", "z_s", "u", "W_norm"]  # recording order, t first
    for name in chosen.signals:
        np.testing.assert_array_equal(chosen[name], full[name])
    assert chosen.online_metrics == full.online_metrics  # the metrics see every step anyway
    with pytest.raises(ValueError, match="metrics need the recorded signals z_s_ddot"):
        chosen.metrics()
    with pytest.raises(ValueError, match=r"'W_norm' not recorded by this run.*valid: t, z_s"):
        simulate(paper_scenario("passive"), duration=0.1, record_signals=["W_norm"])


def test_the_stopping_sample_is_recorded_between_two_decimated_rows() -> None:
    """record_every = 1000 and a funnel crossing at step 1762: that row is kept too."""
    sc = paper_scenario("eso_backstepping").with_updates(
        {"plant.sprung_mass": 650.0, "disturbances.mass_variation": {"type": "zero"},
         "simulation.record_every": 1000}
    )  # fmt: skip
    r = simulate(sc, on_error="return")
    assert r.status == "ppf"
    k_stop = round(r.stop_time / sc.simulation.dt)
    assert k_stop % 1000 != 0
    np.testing.assert_allclose(r.t, [*np.arange(0, k_stop // 1000 + 1) * 0.1, r.stop_time])
    assert r["ppf_margin"][-1] <= 0.0


def test_interruptible_absorbs_a_second_ctrl_c_and_leaves_nothing_set() -> None:
    import signal
    import threading
    import time

    from pneumatic_suspension.interrupts import reinstall_sigint
    from pneumatic_suspension.simulator import interruptible

    # Python's handler at the C level, whatever an earlier test's solver left there (OSQP
    # swaps its own in around each solve): this test is of interruptible, and would
    # otherwise hang rather than fail (seen once in a run of several test files)
    reinstall_sigint()

    def ctrl_c() -> None:  # a real SIGINT, as a terminal sends it
        os.kill(os.getpid(), signal.SIGINT)

    seen: list[float] = []

    def slow_to_stop(flag: npt.NDArray[np.float64]) -> None:
        while flag[0] == 0.0:  # a compiled run polls its flag like this
            time.sleep(0.01)
        seen.append(flag[0])
        time.sleep(0.5)  # winding down: the second Ctrl-C lands here

    timers = [threading.Timer(d, ctrl_c) for d in (0.2, 0.4)]
    for timer in timers:
        timer.start()
    with pytest.raises(KeyboardInterrupt):
        interruptible(slow_to_stop)
    for timer in timers:
        timer.join()
    assert seen == [1.0]
    # no flag outlives the call: the next runs are not stopped
    assert simulate(paper_scenario("passive"), duration=0.05).completed
    assert interruptible(
        lambda flag: simulate(paper_scenario("passive"), duration=0.05, abort=flag)
    ).completed


def test_a_ctrl_c_the_kernel_hands_to_another_thread_still_stops_the_run() -> None:
    """A terminal's Ctrl-C is a signal to the process: the kernel may give it to any
    thread (here, deterministically, the worker's own). The main thread, waiting for the
    run, must still raise KeyboardInterrupt and set the flag (it wakes every 50 ms); a
    main thread in an untimed wait would not see it until the run ends (5 s here)."""
    import signal
    import threading
    import time
    from concurrent.futures import ThreadPoolExecutor

    from pneumatic_suspension.interrupts import completed
    from pneumatic_suspension.simulator import interruptible

    def ctrl_c_here_then_poll(flag: npt.NDArray[np.float64]) -> float:
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)
        t0 = time.monotonic()
        while flag[0] == 0.0 and time.monotonic() - t0 < 5.0:
            time.sleep(0.01)
        return time.monotonic() - t0

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        interruptible(ctrl_c_here_then_poll)
    assert time.monotonic() - t0 < 2.0

    go = threading.Event()

    def ctrl_c_here_then_sleep() -> None:
        go.wait()  # once the main thread waits in completed()
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)
        time.sleep(3.0)

    with ThreadPoolExecutor(1) as pool:
        futures = [pool.submit(ctrl_c_here_then_sleep)]
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            go.set()
            list(completed(futures))
        assert time.monotonic() - t0 < 2.0  # raised while the task still sleeps


def test_ctrl_c_still_reaches_python_after_mpc_solves_on_two_threads() -> None:
    """OSQP puts its own SIGINT handler in place around each solve; two solves at once on
    two threads can leave it installed (Ctrl-C then does nothing). A sweep's main thread
    (``interrupts.completed``) puts Python's back: the C-level handler is the one before."""
    import ctypes
    import signal
    from concurrent.futures import ThreadPoolExecutor

    from pneumatic_suspension.interrupts import completed

    pytest.importorskip("osqp")

    class Sigaction(ctypes.Structure):  # Linux's struct sigaction, its handler first
        _fields_ = [("handler", ctypes.c_void_p), ("rest", ctypes.c_byte * 152)]

    libc = ctypes.CDLL(None, use_errno=True)

    def c_handler() -> int | None:
        sa = Sigaction()
        assert libc.sigaction(signal.SIGINT, None, ctypes.byref(sa)) == 0
        return sa.handler

    before = c_handler()
    from pneumatic_suspension import load_scenario, run_scenario

    sc = load_scenario(
        {
            "controller": "mpc",
            "road": {"type": "iso8608", "road_class": "C", "speed": 20.0},
            "actuator": {"model": "valve", "voltage_limit": 10.0},
            "simulation": {"duration": 0.3, "dt": 1.0e-4, "sample_period": 1.0e-3},
        }
    )
    with ThreadPoolExecutor(2) as pool:
        futures = [pool.submit(run_scenario, sc, record=False) for _ in range(8)]
        for fut in completed(futures):
            assert fut.result().completed
    assert c_handler() == before


def test_the_one_corner_metrics_path_equals_the_general_one() -> None:
    """``online_metrics.accumulate`` runs the quarter car's layout (1 acceleration, 2 ratios, 1
    command, 1 settling displacement) with the counts as constants; the same inputs with
    the counts as run-time values must accumulate the same numbers, to the bit."""
    from numba import njit

    from pneumatic_suspension import online_metrics
    from pneumatic_suspension.online_metrics import OnlineMetrics

    @njit(cache=False)
    def both(metrics, general, ts, ms, ws, us, margins, counts):  # type: ignore[no-untyped-def]
        for k in range(ts.shape[0]):
            online_metrics.accumulate(metrics, ts[k], ms[k], ws[k], us[k], margins[k])
            online_metrics._accumulate_windows(
                general, ts[k], ms[k], ws[k], us[k], margins[k],
                counts[0], counts[1], counts[2], counts[3],
            )  # fmt: skip

    rng = np.random.default_rng(7)
    n = 400
    ts = np.linspace(0.0, 4.0, n)
    ms = rng.normal(size=(n, 4)) * np.array([3.0, 0.5, 0.5, 0.01])
    ws = rng.normal(size=(n, 1, 2))
    us = rng.normal(size=(n, 1)) * 5.0
    margins = rng.uniform(0.0, 1.0, n)
    width = 4 + 5 + 2 + 2 + 2

    def fresh() -> OnlineMetrics:
        acc = np.zeros((2, width))
        acc[:, 3] = np.inf
        windows = np.array([[0.0, np.inf], [2.0, np.inf]])
        sos = np.zeros((1, 1, 6))
        return OnlineMetrics(windows, acc, sos, sos, 2, 1, 0.005)

    fast, general = fresh(), fresh()
    both(fast, general, ts, ms, ws, us, margins, np.array([1, 2, 1, 1]))
    assert np.array_equal(fast.acc, general.acc)
    assert fast.acc[0, 0] == n and 0 < fast.acc[1, 0] < n  # both windows took steps
    assert fast.acc[0, 4] == pytest.approx(np.sum(ms[:, 0] ** 2))  # the sum of a^2
    assert fast.acc[0, 9] == pytest.approx(np.max(np.abs(ms[:, 1])))  # max |ratio 1|
