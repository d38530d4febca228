"""Controllers written in plain Python (controllers/plain.py) and the ECU's timing: a
sample period and a computation delay (``simulation.command_delay``).

Oracles: the compiled PD of examples/controllers/pd.py and its numpy twin
examples/controllers/numpy_pd.py give the same run to the bit (the same arithmetic, one
compiled, one in Python); a delayed command is the command asked one sample earlier."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.sweeps import run_sweep

ROOT = Path(__file__).resolve().parents[1]
PD = str(ROOT / "examples" / "controllers" / "pd.py")
NUMPY_PD = str(ROOT / "examples" / "controllers" / "numpy_pd.py")
ps.load_plugin(PD)
ps.load_plugin(NUMPY_PD)


def scenario(**updates: Any) -> ps.Scenario:
    base = ps.paper_scenario("passive").with_updates(
        {"simulation.duration": 1.0, "disturbances.mass_variation": {"type": "zero"}}
    )
    return base.with_updates(updates) if updates else base


def same_run(a: ps.SimulationResult, b: ps.SimulationResult) -> None:
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert a.online_metrics == b.online_metrics


@pytest.mark.parametrize("period", [None, 1.0e-3])
def test_numpy_pd_is_the_compiled_pd_to_the_bit(period: float | None) -> None:
    sc = scenario(**({"simulation.sample_period": period} if period else {}))
    compiled = ps.simulate(sc, controller="pd")
    plain = ps.simulate(sc, controller="numpy_pd")
    same_run(compiled, plain)
    assert np.max(np.abs(plain["u"])) > 1.0  # it acts


def test_a_step_function_and_an_uncompilable_step_run_as_plain_python() -> None:
    """``step(t, y)`` and a step of the compiled signature that numba cannot compile
    (it calls a Python object) give the compiled PD's run."""
    gains = {"kp": 50.0, "kd": 30.0}

    class FnConfig(ps.ControllerConfig):
        name: Literal["pd_function"] = "pd_function"
        measures: ClassVar[Any] = ("z_s", "z_s_dot")

    def pd_function(t: float, y: np.ndarray) -> float:
        return min(max(-gains["kp"] * y[0] - gains["kd"] * y[1], -10.0), 10.0)

    class FullConfig(ps.ControllerConfig):
        name: Literal["pd_full_python"] = "pd_full_python"
        measures: ClassVar[Any] = ("z_s", "z_s_dot")
        diagnostics: ClassVar[Any] = ("u_p", "u_d")

    def pd_full(t, y, state, params, ts, diag):  # type: ignore[no-untyped-def]
        u_p = -gains["kp"] * y[0]  # a dict: numba cannot type it
        u_d = -gains["kd"] * y[1]
        diag[0], diag[1] = u_p, u_d
        return min(max(u_p + u_d, -10.0), 10.0), 0

    ps.register_controller(FnConfig, step=pd_function)
    ps.register_controller(FullConfig, step=pd_full)
    sc = scenario()
    compiled = ps.simulate(sc, controller="pd")
    for name in ("pd_function", "pd_full_python"):
        if name == "pd_full_python":  # warned once: the step runs as plain Python
            with pytest.warns(RuntimeWarning, match="does not compile with numba"):
                run = ps.simulate(sc, controller=name)
        else:
            run = ps.simulate(sc, controller=name)
        np.testing.assert_array_equal(run["u"], compiled["u"], err_msg=name)
        np.testing.assert_array_equal(run["z_s"], compiled["z_s"], err_msg=name)
    full = ps.simulate(sc, controller="pd_full_python")
    np.testing.assert_array_equal(full["u_p"], compiled["u_p"])
    ps.check_controller("pd_function")
    ps.check_controller("pd_full_python")


def test_a_plain_python_whole_vehicle_controller_and_its_status() -> None:
    """A controller object's diagnostics are recorded; an exception in it stops the run
    with the exception (it is the user's code), keeping nothing half-done."""

    class Counting:
        def __init__(self) -> None:
            self.calls = 0

        def step(self, t: float, y: np.ndarray) -> tuple[float, list[float]]:
            self.calls += 1
            if t > 0.5:
                raise RuntimeError("my controller broke")
            return 0.0, [float(self.calls)]

    class CountingConfig(ps.ControllerConfig):
        name: Literal["counting"] = "counting"
        measures: ClassVar[Any] = ()
        diagnostics: ClassVar[Any] = ("calls",)

        def controller(self, plant: Any, sample_period: float, y0: np.ndarray) -> Any:
            return Counting()

    ps.register_controller(CountingConfig)
    sc = scenario(**{"simulation.duration": 0.4, "simulation.sample_period": 1.0e-3})
    run = ps.simulate(sc, controller="counting")
    calls = run["calls"]
    assert calls[-1] == 401  # one call per sample: t = 0, 1 ms, ..., 0.4 s
    assert np.all(np.diff(calls[::10]) == 1.0)  # held (ZOH) between the samples
    with pytest.raises(RuntimeError, match="my controller broke"):
        ps.simulate(scenario(), controller="counting")


def test_the_contract_names_an_undeclared_channel_a_plain_controller_reads() -> None:
    class Sneaky(ps.ControllerConfig):
        name: Literal["sneaky_plain"] = "sneaky_plain"
        measures: ClassVar[Any] = ("z_s",)

        def controller(self, plant: Any, sample_period: float, y0: np.ndarray) -> Any:
            class Step:
                def step(self, t: float, y: np.ndarray) -> float:
                    return -10.0 * y[0] - 5.0 * y[1]  # y[1] (z_s_dot) is not declared

            return Step()

    ps.register_controller(Sneaky)
    with pytest.raises(ps.ControllerContractError, match="z_s_dot"):
        ps.check_controller("sneaky_plain")


def test_a_plain_controller_in_a_sweep_and_from_a_plugin_file(tmp_path: Path) -> None:
    spec = {
        "name": "plain",
        "base_scenario": {
            "base": "paper:passive",
            "plugins": [NUMPY_PD, PD],
            "simulation": {"duration": 0.5, "dt": 1.0e-4},
            "metrics": {"steady_start": 0.2},
        },
        "grid": {"controller": ["pd", "numpy_pd"], "plant.sprung_mass": [500.0, 600.0]},
    }
    df = run_sweep(spec, tmp_path / "s", workers=2, progress=False)
    assert not df["failed"].any()
    pd_rows = df[df["controller.name"] == "pd"].sort_values("plant.sprung_mass")
    np_rows = df[df["controller.name"] == "numpy_pd"].sort_values("plant.sprung_mass")
    np.testing.assert_array_equal(pd_rows["full.rms_acc"].to_numpy(),
                                  np_rows["full.rms_acc"].to_numpy())  # fmt: skip


def test_a_command_delay_applies_each_command_one_sample_late() -> None:
    sc = scenario(**{"simulation.sample_period": 1.0e-3, "simulation.command_delay": 1})
    run = ps.simulate(sc, controller="pd")
    t = run.t
    samples = np.flatnonzero(np.isclose(np.mod(t + 1e-9, 1.0e-3), 0.0, atol=2e-9))
    u, asked = run["u"][samples], run["u_cmd"][samples]
    assert u[0] == 0.0  # nothing asked before the first sample
    np.testing.assert_array_equal(u[1:], asked[:-1])  # each applied one sample late
    no_delay = ps.simulate(sc.with_updates({"simulation.command_delay": 0}), controller="pd")
    assert not np.array_equal(no_delay["z_s"], run["z_s"])  # and it changes the motion
    # two samples late: the command of sample n is applied at n + 2
    two = ps.simulate(sc.with_updates({"simulation.command_delay": 2}), controller="pd")
    u2, asked2 = two["u"][samples], two["u_cmd"][samples]
    np.testing.assert_array_equal(u2[2:], asked2[:-2])
    np.testing.assert_array_equal(u2[:2], 0.0)


def test_a_command_delay_is_validated() -> None:
    with pytest.raises(ps.ScenarioError, match="simulation.command_delay"):
        scenario(**{"simulation.command_delay": -1})
    assert math.isfinite(ps.simulate(scenario(), controller="pd").online_metrics["full"]["rms_u"])


def test_a_plain_controller_reads_the_road_ahead() -> None:
    """``step(t, y, preview)``: the height the look-ahead sensor gives d metres ahead at
    t is the road under the wheel at t + d / speed; its noise is the sensor's."""

    class Ahead(ps.ControllerConfig):
        name: Literal["reads_ahead"] = "reads_ahead"
        measures: ClassVar[Any] = ()
        diagnostics: ClassVar[Any] = ("ahead_5m",)

        def controller(self, plant: Any, sample_period: float, y0: np.ndarray) -> Any:
            class Step:
                def step(self, t: float, y: np.ndarray, preview: Any) -> tuple[float, Any]:
                    return 0.0, (float(preview.ahead(t, [5.0])[0]),)

            return Step()

    ps.register_controller(Ahead)
    road = {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 4}
    sc = ps.load_scenario({"road": road, "simulation": {"duration": 1.0, "sample_period": 1e-3}})
    run = ps.simulate(sc, controller="reads_ahead")
    t = run.t
    k = np.flatnonzero((t > 0.1) & (t < 0.7) & np.isclose(np.mod(t + 1e-9, 1e-3), 0.0, atol=2e-9))
    later = np.searchsorted(t, t[k] + 5.0 / 20.0 - 1e-9)
    # the same road at the same time (t + 0.25 s and step k' * dt differ in their last bit)
    np.testing.assert_allclose(run["ahead_5m"][k], run["z_r"][later], rtol=1e-12, atol=1e-15)
    noisy = ps.simulate(sc.with_updates({"sensors.preview_noise": 0.003}), controller="reads_ahead")
    err = noisy["ahead_5m"][k] - run["ahead_5m"][k]
    assert 0.0025 < float(np.std(err)) < 0.0035  # the sensor's 3 mm
    ps.check_controller("reads_ahead", scenario=sc)
