"""The real actuator (ISO 6358 valve, absolute chamber pressure), sensors and faults."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pytest
from numba import njit

from pneumatic_suspension import STEP_SIGNATURE, ControllerConfig, register_controller
from pneumatic_suspension.actuators import (
    REFERENCE_DENSITY,
    REFERENCE_TEMPERATURE,
    ValveActuator,
    chamber_mass_flow,
    orifice_flow,
)
from pneumatic_suspension.controllers import MEASUREMENTS
from pneumatic_suspension.scenario import Scenario, ScenarioError, load_scenario
from pneumatic_suspension.simulator import build_model, run_scenario
from pneumatic_suspension.vehicles.compiled import dynamics

T = 293.15
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
VALVE_GAIN = 2.0e-3


class ConstantConfig(ControllerConfig):
    """u = u1 until t_switch, then u2 (V); echoes every channel it is given."""

    name: Literal["test_constant"] = "test_constant"
    u1: float = 0.0
    u2: float = 0.0
    t_switch: float = 1.0e9

    measures: ClassVar = MEASUREMENTS
    diagnostics: ClassVar = tuple(f"seen_{m}" for m in MEASUREMENTS)


P = ConstantConfig.P


@njit(STEP_SIGNATURE, cache=True)
def constant_step(t, y, state, p, sample_period, diag):  # type: ignore[no-untyped-def]
    for i in range(y.shape[0]):
        diag[i] = y[i]
    return (p[P.u1] if t < p[P.t_switch] else p[P.u2]), 0


register_controller(ConstantConfig, step=constant_step)


def valve_scenario(**tables: Any) -> Scenario:
    """Flat road, no disturbance, the valve actuator; ``tables`` laid over it."""
    data: dict[str, Any] = {
        "road": {"type": "zero"},
        "controller": {"name": "test_constant"},
        "actuator": {"model": "valve"},
        "simulation": {"duration": 0.5, "dt": 1.0e-4},
        "metrics": {"steady_start": 0.0},
    }
    for key, value in tables.items():
        data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
    return load_scenario(data)


def phi_iso(r: float, b: float) -> float:
    """ISO 6358 written out again (no laminar region): the reference of the tests."""
    return 1.0 if r <= b else math.sqrt(1.0 - ((r - b) / (1.0 - b)) ** 2)


# ------------------------------------------------------------------ the flow law


def test_orifice_flow_matches_iso6358_at_tabulated_points() -> None:
    v = build_model(valve_scenario()).actuators[0]
    c, p1 = 2.0e-8, 8.0e5
    scale = REFERENCE_DENSITY * math.sqrt(REFERENCE_TEMPERATURE / T)
    assert scale == pytest.approx(1.185, rel=1e-15)
    for r in (0.0, 0.1, 0.3, 0.31, 0.5, 0.75, 0.9, 0.99, 0.9985):
        expected = c * 1.185 * p1 * phi_iso(r, 0.3)
        assert orifice_flow(c, p1, r * p1, v) == pytest.approx(expected, rel=1e-13), r
        # the flow reverses with the pressure difference: the law is odd
        assert orifice_flow(c, r * p1, p1, v) == pytest.approx(-expected, rel=1e-13), r
    # choked: 2e-8 * 1.185 * 8e5 = 0.01896 kg/s whatever the downstream pressure
    assert orifice_flow(c, p1, 1.0e5, v) == pytest.approx(0.01896, rel=1e-12)
    # laminar region r > 0.999: linear in (1 - r), matched in value at 0.999
    r_lam = 0.999
    at_lam = c * 1.185 * p1 * phi_iso(r_lam, 0.3)
    assert orifice_flow(c, p1, r_lam * p1, v) == pytest.approx(at_lam, rel=1e-12)
    r = 0.9995
    assert orifice_flow(c, p1, r * p1, v) == pytest.approx(at_lam * 0.5, rel=1e-9)
    assert orifice_flow(c, p1, p1, v) == 0.0


def test_default_conductances_give_the_ideal_valve_gain_at_the_static_charge() -> None:
    act = ValveActuator()
    c_in, c_out = act.conductances(VALVE_GAIN, T)
    # the notes' sizing: 8 bar -> 4 bar (r = 0.5, phi = 0.958) needs C ~ 2.2e-8
    phi = phi_iso(0.5, 0.3)
    assert phi == pytest.approx(0.9583, abs=1e-4)
    assert c_in == pytest.approx(0.02 / (1.185 * 8.0e5 * phi), rel=1e-13)
    assert c_in == pytest.approx(2.2e-8, rel=0.02)
    # venting 4 bar -> 1.01325 bar is choked (r = 0.253 < b)
    assert c_out == pytest.approx(0.02 / (1.185 * 4.0e5), rel=1e-13)
    v = build_model(valve_scenario()).actuators[0]
    assert chamber_mass_flow(4.0e5, 1.0, v, 8.0e5, 0.0) == pytest.approx(0.02, rel=1e-13)
    assert chamber_mass_flow(4.0e5, -1.0, v, 8.0e5, 0.0) == pytest.approx(-0.02, rel=1e-13)
    assert act.equivalent_valve_gain(VALVE_GAIN, T) == pytest.approx((2e-3, 2e-3), rel=1e-13)


# ------------------------------------------------- the chamber at a fixed volume


def fixed_volume(sc: Scenario, u: float, duration: float, p_as0: float = 0.0) -> np.ndarray:
    """RK4 on (p_as, spool) of the compiled plant with the body and wheel held at rest
    (the volume fixed): rows (t, p_abs, spool)."""
    model = build_model(sc)
    dt = sc.simulation.dt
    x = np.array([0.0, 0.0, 0.0, 0.0, p_as0, 0.0])

    def f(t: float, z: np.ndarray) -> np.ndarray:
        x[4:] = z
        return dynamics(t, x, u, model)[4:]

    z = np.array([p_as0, 0.0])
    n = int(round(duration / dt))
    out = np.empty((n + 1, 3))
    p0 = sc.actuator.static_pressure
    out[0] = (0.0, p0 + z[0], z[1])
    for k in range(n):
        t = k * dt
        k1 = f(t, z)
        k2 = f(t + dt / 2, z + dt / 2 * k1)
        k3 = f(t + dt / 2, z + dt / 2 * k2)
        k4 = f(t + dt, z + dt * k3)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = ((k + 1) * dt, p0 + z[0], z[1])
    return out


@pytest.mark.parametrize(
    ("u", "p_abs0", "bound"),
    [
        (10.0, 4.0e5, "supply"),  # filling stops at the supply
        (10.0, 0.5e5, "supply"),  # from below the atmosphere too
        (10.0, 9.0e5, "supply"),  # above the supply the flow reverses
        (-10.0, 4.0e5, "atmosphere"),  # venting stops at the atmosphere
        (-10.0, 0.5e5, "atmosphere"),  # below it, air flows in from outside
    ],
)
def test_fixed_volume_pressure_bounds(u: float, p_abs0: float, bound: str) -> None:
    sc = valve_scenario(simulation={"dt": 2.0e-4})
    act = sc.actuator
    target = act.supply_pressure if bound == "supply" else act.atmospheric_pressure
    run = fixed_volume(sc, u, 1.0, p_abs0 - act.static_pressure)
    p = run[:, 1]
    lo, hi = min(p_abs0, target), max(p_abs0, target)
    assert np.all(p >= lo * (1 - 1e-12)) and np.all(p <= hi * (1 + 1e-12))  # no overshoot
    assert np.all(np.diff(p) * np.sign(target - p_abs0) >= 0.0)  # monotone towards it
    assert p[-1] == pytest.approx(target, rel=1e-9)


def test_closed_valve_holds_the_pressure_exactly() -> None:
    run = fixed_volume(valve_scenario(), 0.0, 0.2, 1.0e4)
    assert np.all(run[:, 1] == 4.1e5) and np.all(run[:, 2] == 0.0)


def test_small_signal_valve_is_the_ideal_model() -> None:
    """With the volume fixed a small command gives the ideal model's ramp
    dp/dt = n R T valve_gain u / (A z_as0) (within the spool lag and the flow's slight
    pressure dependence)."""
    sc = valve_scenario()
    p = sc.plant
    for u in (0.1, -0.1):
        run = fixed_volume(sc, u, 0.5)
        rate = p.polytropic_index * p.gas_constant * T * VALVE_GAIN * u
        rate /= p.effective_area * p.air_spring_height
        # the ideal ramp behind a first-order spool lag of 5 ms
        tau = sc.actuator.spool_time_constant
        t = run[-1, 0]
        ideal = rate * (t - tau * (1 - math.exp(-t / tau)))
        # venting is choked: its flow falls with p_abs (-3.4% of p0 here: -1.7%)
        assert run[-1, 1] - 4.0e5 == pytest.approx(ideal, rel=0.02)
        assert abs(ideal) > 1.0e4  # a visible response (Pa)


def test_spool_lag_slew_and_dead_band() -> None:
    sc = valve_scenario(actuator={"spool_slew_rate": 50.0, "dead_band": 0.1})
    model = build_model(sc)
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert dynamics(0.0, x, 10.0, model)[5] == 50.0  # 1/0.005 = 200/s, slew-limited
    assert dynamics(0.0, x, 0.1, model)[5] == pytest.approx(0.01 / 0.005, rel=1e-14)
    x[5] = 0.1  # inside the overlap: no flow
    assert dynamics(0.0, x, 0.0, model)[4] == 0.0
    x[5] = 0.55  # opening (0.55 - 0.1)/0.9 = 0.5
    half = dynamics(0.0, x, 0.0, model)[4]
    x[5] = 1.0
    assert half == pytest.approx(0.5 * dynamics(0.0, x, 0.0, model)[4], rel=1e-13)
    x[5] = 0.0
    assert dynamics(0.0, x, 100.0, model)[5] == 50.0  # command clipped to 1


def test_air_spring_stiffness_emerges() -> None:
    """Closed valve: dp/dt = -n p_abs (z_s_dot - z_u_dot) / z_as0, the stiffness
    n p0 A^2 / V of the absolute charge (the ideal model has none at p_as = 0)."""
    sc = valve_scenario()
    model = build_model(sc)
    x = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0])
    p = sc.plant
    expected = -p.polytropic_index * 4.0e5 * 0.01 / p.air_spring_height
    assert dynamics(0.0, x, 0.0, model)[4] == pytest.approx(expected, rel=1e-14)
    ideal = build_model(valve_scenario(actuator={"model": "ideal"}))
    assert dynamics(0.0, x[:5], 0.0, ideal)[4] == 0.0


# ----------------------------------------------------------------- closed-loop runs


def test_integrated_mass_flow_is_the_chamber_air_mass() -> None:
    """Isothermal (n = 1): d(p_abs V)/dt = R T m_dot exactly, so the chamber's air mass
    p_abs V / (R T) changes by the integrated recorded mass flow, on a moving car."""
    sc = valve_scenario(
        plant={"polytropic_index": 1.0},
        road={"type": "sine", "amplitude": 0.02, "frequency": 2.0},
        controller={"name": "test_constant", "u1": 6.0, "u2": -8.0, "t_switch": 0.25},
    )
    r = run_scenario(sc)
    p = sc.plant
    volume = p.effective_area * (p.air_spring_height + r["z_s"] - r["z_u"])
    mass = r["p_abs"] * volume / (p.gas_constant * p.gas_temperature)
    flow = np.concatenate([[0.0], np.cumsum(0.5 * (r["mass_flow"][1:] + r["mass_flow"][:-1]))])
    flow *= sc.simulation.dt
    assert np.ptp(mass) > 1.0e-3  # kg: the valve moves a lot of air
    assert np.max(np.abs(mass - mass[0] - flow)) < 1.0e-6 * np.ptp(mass)
    assert np.all(np.abs(r["spool"]) <= 1.0) and r["spool"][2400] > 0.5 > -0.5 > r["spool"][-1]


def test_ideal_recordings_have_no_valve_columns_and_valve_runs_do() -> None:
    ideal = run_scenario(valve_scenario(actuator={"model": "ideal"}, simulation={"duration": 0.01}))
    assert not {"spool", "p_abs", "mass_flow"} & set(ideal.signals)
    valve = run_scenario(valve_scenario(simulation={"duration": 0.01}))
    assert {"spool", "p_abs", "mass_flow"} <= set(valve.signals)
    assert np.all(valve["p_abs"] == 4.0e5 + valve["p_as"])


# ----------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (
            {"actuator": {"model": "valve", "supply_pressure": 3e5}},
            "actuator.supply_pressure = 300000",
        ),
        (
            {"actuator": {"model": "valve", "static_pressure": 0.9e5}},
            "actuator.static_pressure = 90000",
        ),
        ({"actuator": {"model": "valve", "sonic_conductance": -1e-8}}, "greater than 0"),
        (
            {"actuator": {"model": "valve", "exhaust_conductance": -1e-8}},
            "actuator.exhaust_conductance",
        ),
        (
            {"actuator": {"model": "valve"}, "faults": [{"type": "valve_stuck", "time": 20.0}]},
            "faults[0].time = 20 s is outside the run (valid: 0 to simulation.duration = 10 s)",
        ),
        (
            {"faults": [{"type": "leak", "time": 1.0}]},
            "faults[0].type = 'leak' needs the real valve",
        ),
        ({"sensors": {"channels": ["z_s", "height"]}}, "unknown sensor channel 'height'"),
        ({"sensors": {"bias": {"height": 1.0}}}, "sensors.bias.height = 1.0: unknown field"),
        (
            {"faults": [{"type": "sensor_dropout", "time": 1.0, "duration": 1, "channel": "x"}]},
            "channel",
        ),
        (
            {"actuator": {"model": "valve"}, "initial_state": {"p_as": -5e5}},
            "initial_state.p_as = -500000",
        ),
    ],
)
def test_bad_input_is_refused_by_name(data: dict[str, Any], expected: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario(data)
    assert expected in str(err.value)
    assert "\n" not in str(err.value)


def test_a_controller_needing_a_sensor_the_car_lacks_is_refused() -> None:
    sc = load_scenario({"base": "paper:proposed", "sensors": {"channels": ["z_s_ddot", "p_as"]}})
    with pytest.raises(ValueError, match="controller 'proposed' measures 'z_s', 'z_u'"):
        run_scenario(sc)


# -------------------------------------------------------------------------- sensors


def echo(sc: Scenario) -> Any:
    """A run of the echo controller: what it was given per channel, and the truth."""
    return run_scenario(sc)


def sensor_scenario(
    sensors: dict[str, Any], faults: list[dict[str, Any]] | None = None
) -> Scenario:
    return load_scenario(
        {
            "road": {"type": "sine", "amplitude": 0.02, "frequency": 3.0},
            "controller": {"name": "test_constant"},
            "simulation": {"duration": 0.3, "dt": 1.0e-4, "sample_period": 5.0e-4},
            "sensors": sensors,
            "faults": faults or [],
        }
    )


def samples(r: Any, name: str) -> np.ndarray:
    """The recorded signal at the controller's samples (every 5th step)."""
    return np.asarray(r[name][::5])


def truth(r: Any, name: str) -> np.ndarray:
    if name == "deflection":
        return samples(r, "z_s") - samples(r, "z_u")
    return samples(r, name)


def test_deflection_channel_is_z_s_minus_z_u() -> None:
    r = echo(sensor_scenario({}))
    assert np.all(samples(r, "seen_deflection") == truth(r, "deflection"))
    assert np.ptp(truth(r, "deflection")) > 1e-4


def test_sensor_bias_quantisation_and_delay_are_exact() -> None:
    r = echo(
        sensor_scenario(
            {
                "bias": {"z_s_ddot": 0.25, "p_as": -40.0},
                "resolution": {"z_s_ddot": 0.05, "deflection": 1.0e-4},
                "delay": 3,
            }
        )
    )
    d = 3
    a = truth(r, "z_s_ddot")
    read = 0.05 * np.floor((a + 0.25) / 0.05 + 0.5)
    seen = samples(r, "seen_z_s_ddot")
    assert np.array_equal(seen[d:], read[:-d]) and np.all(seen[:d] == read[0])
    assert np.array_equal(samples(r, "seen_p_as")[d:], truth(r, "p_as")[:-d] - 40.0)
    dq = 1.0e-4 * np.floor(truth(r, "deflection") / 1.0e-4 + 0.5)
    assert np.array_equal(samples(r, "seen_deflection")[d:], dq[:-d])
    assert np.array_equal(samples(r, "seen_z_s")[d:], truth(r, "z_s")[:-d])


def test_sensor_noise_draws_do_not_depend_on_bias_or_delay() -> None:
    noisy = {"z_s_ddot": 0.1, "p_as": 50.0, "seed": 7}
    plain = echo(sensor_scenario(noisy))
    biased = echo(sensor_scenario({**noisy, "bias": {"z_s_ddot": 1.0}}))
    n_plain = samples(plain, "seen_z_s_ddot") - truth(plain, "z_s_ddot")
    n_biased = samples(biased, "seen_z_s_ddot") - truth(biased, "z_s_ddot") - 1.0
    assert np.allclose(n_plain, n_biased, rtol=0, atol=1e-12)
    assert 0.08 < np.std(n_plain) < 0.12
    again = echo(sensor_scenario(noisy))
    assert np.array_equal(samples(again, "seen_p_as"), samples(plain, "seen_p_as"))


def test_sensor_frozen_and_dropout_faults() -> None:
    r = echo(
        sensor_scenario(
            {},
            [
                {"type": "sensor_frozen", "channel": "z_s_ddot", "time": 0.1, "duration": 0.05},
                {"type": "sensor_dropout", "channel": "z_u_ddot", "time": 0.2, "duration": 0.03},
            ],
        )
    )
    t = samples(r, "t")
    seen, a = samples(r, "seen_z_s_ddot"), truth(r, "z_s_ddot")
    frozen = (t >= 0.1) & (t < 0.1 + 0.05)  # the loop's own comparison
    first = np.argmax(frozen)
    assert np.all(seen[frozen] == a[first - 1])  # the last reading before the fault
    assert np.array_equal(seen[~frozen], a[~frozen])
    dropped = (t >= 0.2) & (t < 0.2 + 0.03)
    au = samples(r, "seen_z_u_ddot")
    assert np.all(au[dropped] == 0.0)
    assert np.array_equal(au[~dropped], truth(r, "z_u_ddot")[~dropped])
    assert np.all(truth(r, "z_u_ddot")[dropped] != 0.0)


# --------------------------------------------------------------------------- faults


def test_valve_stuck_freezes_the_spool() -> None:
    sc = valve_scenario(
        controller={"name": "test_constant", "u1": 10.0, "u2": -10.0, "t_switch": 0.05},
        faults=[{"type": "valve_stuck", "time": 0.03}],
        simulation={"duration": 0.2},
    )
    r = run_scenario(sc)
    t, s = r["t"], r["spool"]
    k = int(round(0.03 / 1e-4))
    assert t[k] == pytest.approx(0.03) and 0.9 < s[k] < 1.0
    assert np.all(s[k:] == s[k])  # stuck open although the command reverses
    assert np.all(np.diff(s[: k + 1]) > 0.0)
    assert r.completed and np.all(r["mass_flow"][k:] * 0.0 == 0.0)


def test_supply_lost_decays_to_the_atmosphere() -> None:
    sc = valve_scenario(
        faults=[{"type": "supply_lost", "time": 0.5, "decay_time": 0.05}],
        simulation={"dt": 2.0e-4},
    )
    run = fixed_volume(sc, 10.0, 2.0)
    t, p = run[:, 0], run[:, 1]
    act = sc.actuator
    before = p[t < 0.5 - 1e-9]
    assert np.all(before <= act.supply_pressure) and before[-1] > 7.9e5
    # the chamber follows the supply down (flow reversed into the supply line)
    assert p[-1] == pytest.approx(act.atmospheric_pressure, rel=1e-3)
    assert np.all(np.diff(p[t > 0.52]) < 0.0)


def test_leak_drains_the_chamber_at_the_iso6358_rate() -> None:
    c = 5.0e-10
    sc = valve_scenario(faults=[{"type": "leak", "time": 0.1, "conductance": c}])
    p = sc.plant
    run = fixed_volume(sc, 0.0, 0.2)
    t, pa = run[:, 0], run[:, 1]
    assert np.all(pa[t < 0.1 - 1e-9] == 4.0e5)  # the step ending at 0.1 s sees it
    k = int(round(0.1 / 1e-4))
    # choked leak at 4 bar: dp/dt = -n R T C rho0 p_abs / V
    rate = -p.polytropic_index * p.gas_constant * T * c * 1.185 * 4.0e5
    rate /= p.effective_area * p.air_spring_height
    assert (pa[k + 1] - pa[k]) / 1e-4 == pytest.approx(rate, rel=1e-4)
    assert pa[-1] < 4.0e5 + 0.09 * rate


def test_faults_do_not_crash_a_closed_loop_run() -> None:
    sc = load_scenario(EXAMPLES / "faults.toml")
    assert [f.type for f in sc.faults] == ["sensor_frozen", "leak", "supply_lost"]
    r = run_scenario(sc, record=False, on_error="return")
    # it runs through the frozen sensor and the leak; with the supply lost the body
    # sinks until the tracking error leaves the funnel (the controller's usual status)
    assert r.status in ("ok", "volume", "pressure", "ppf"), r.message
    assert r.stop_time > 7.5


def test_a_sweep_over_actuator_fields_and_faults(tmp_path: Path) -> None:
    from pneumatic_suspension.sweeps import expand_sweep, load_sweep, run_sweep

    spec = tmp_path / "valve.toml"
    spec.write_text(
        """
name = "valve"
base = "paper:passive"
[grid]
"actuator.static_pressure" = [3.0e5, 4.0e5]
"faults" = [[], [{type = "leak", time = 0.05, conductance = 1.0e-9}]]
[fixed]
"actuator.model" = "valve"
"plant.bellow_stiffness" = 0.0
"simulation.duration" = 0.1
"simulation.dt" = 5.0e-4
"metrics.steady_start" = 0.0
""",
        encoding="utf-8",
    )
    plan = expand_sweep(load_sweep(spec))
    assert plan.n_scenarios == 4
    df = run_sweep(load_sweep(spec), tmp_path / "out", workers=1)
    assert len(df) == 4 and set(df["status"]) == {"ok"}
    # every combination rides differently (the charge sets the gas stiffness)
    assert df["full.rms_acc"].nunique() == 4
