"""python-control with the road as an input: the zero road, the equilibrium, the
linearisation (names kept), the passive transmissibility against the closed form of the
linear quarter car, and the ``frequency-response`` command."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from conftest import quarter_car_transmissibility
from pneumatic_suspension import paper_scenario, simulate
from pneumatic_suspension.roads import SineRoad, ZeroRoad
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.simulator import build_model
from pneumatic_suspension.vehicles.compiled import dynamics
from pneumatic_suspension.vehicles.quarter_car import STATES

control = pytest.importorskip("control")
pc = pytest.importorskip("pneumatic_suspension.adapters.python_control")

FloatArray = npt.NDArray[np.float64]
STATE_NAMES = tuple(s.name for s in STATES)  # the quarter car's state
NO_DISTURBANCES = {
    "mass_variation": {"type": "zero"},
    "body": {"type": "zero"},
    "pressure": {"type": "zero"},
}
FREQS = np.logspace(-1.0, 2.0, 61)  # 0.1 .. 100 Hz
PAPER = "examples/scenarios/paper.toml"
REAL_VALVE = "examples/scenarios/real_valve.toml"


# ------------------------------------------------------------------------ zero road


def test_zero_road_is_flat_and_keeps_the_rest_state_at_rest() -> None:
    sig = ZeroRoad().build(1.0, 1e-3)
    from pneumatic_suspension._signals import evaluate

    z, zd = evaluate(sig, np.linspace(0.0, 1.0, 11))
    assert np.all(z == 0.0) and np.all(zd == 0.0)
    sc = load_scenario(
        {
            "road": {"type": "zero"},
            "disturbances": NO_DISTURBANCES,
            "initial_state": {"z_s": 0.0, "p_as": 0.0},
            "simulation": {"duration": 0.5},
        }
    )
    assert sc.road.type == "zero"
    res = simulate(sc)
    for name in STATE_NAMES:
        assert np.all(res.signals[name] == 0.0), name
    with pytest.raises(ValueError, match="road.amplitude = 0.01: unknown field"):
        load_scenario({"road": {"type": "zero", "amplitude": 0.01}})


# -------------------------------------------------------------------- the IO systems


def test_plant_system_is_the_plant_with_the_road_as_input() -> None:
    """The road inputs reach the plant exactly as the scenario's road does."""
    road = SineRoad(amplitude=0.01, frequency=3.0, phase=0.4)
    sc = paper_scenario("passive").replace(road=road)
    model = build_model(sc)
    sys_ = pc.plant_system(sc)
    assert sys_.input_labels == ["z_r", "z_r_dot", "u"]
    assert sys_.state_labels == list(STATE_NAMES)
    assert sys_.output_labels == list(pc.PLANT_OUTPUTS)
    t, u = 0.37, 1.5
    x = np.array([0.01, -0.2, 0.003, 0.5, 2.0e4])
    w = 2.0 * math.pi * road.frequency
    z_r = road.amplitude * math.sin(w * t + road.phase)
    z_r_dot = road.amplitude * w * math.cos(w * t + road.phase)
    dx = sys_.dynamics(t, x, [z_r, z_r_dot, u])
    np.testing.assert_allclose(dx, dynamics(t, x, u, model), rtol=1e-13, atol=1e-12)
    y = dict(zip(sys_.output_labels, sys_.output(t, x, [z_r, z_r_dot, u]), strict=True))
    p = sc.plant
    f_t = p.tire_stiffness * (x[2] - z_r) + p.tire_damping * (x[3] - z_r_dot)  # eq. (2)
    assert y["F_t"] == pytest.approx(f_t, rel=1e-13)
    assert y["deflection"] == pytest.approx(x[0] - x[2], rel=1e-15)
    assert y["RSD"] == pytest.approx((x[0] - x[2]) / p.rattle_space, rel=1e-15)
    static = (p.sprung_mass + p.unsprung_mass) * p.gravity
    assert y["RTF"] == pytest.approx(f_t / static, rel=1e-13)
    assert y["z_s_ddot"] == pytest.approx(dx[1], rel=1e-13)
    assert y["z_u_ddot"] == pytest.approx(dx[3], rel=1e-13)


def test_proposed_closed_loop_by_interconnect_is_the_scipy_closed_loop() -> None:
    """interconnect(plant, controller) has the right-hand side of the one-ODE closed loop."""
    from pneumatic_suspension.adapters.scipy_ivp import proposed_closed_loop

    sc = paper_scenario("proposed").replace(road=ZeroRoad())
    cl, x0 = pc.closed_loop_system(sc)
    rhs, z0 = proposed_closed_loop(sc)
    np.testing.assert_array_equal(x0, z0)
    assert cl.state_labels == list(rhs.state_names)
    assert cl.input_labels == ["z_r", "z_r_dot"]
    assert cl.output_labels == [*pc.PLANT_OUTPUTS, "u"]
    rng = np.random.default_rng(3)
    z = z0 + rng.normal(0.0, 1e-3, z0.size) * np.maximum(np.abs(z0), 1e-2)
    for t in (0.0, 0.02, 0.05):  # e1 = 0.05 m stays inside the funnel rho(t) up to here
        np.testing.assert_allclose(cl.dynamics(t, z, [0.0, 0.0]), rhs(t, z), rtol=1e-12, atol=1e-9)
        u = cl.output(t, z, [0.0, 0.0])[-1]
        assert u == pytest.approx(rhs.voltage(t, z)[0], rel=1e-12)


def test_sampled_only_controller_is_named() -> None:
    sc = paper_scenario("eso_backstepping")
    with pytest.raises(pc.NoContinuousForm, match="'eso_backstepping'.*sampled-only"):
        pc.closed_loop_system(sc)


def test_passive_input_output_response_matches_the_simulator() -> None:
    """python-control's own integrator, driven through the road inputs, against RK4."""
    road = SineRoad(amplitude=0.01, frequency=2.0)
    sc = paper_scenario(
        "passive", disturbances=NO_DISTURBANCES, road=road.model_dump(), simulation__duration=1.0
    )
    res = simulate(sc, record_every=10)
    t = res.signals["t"]
    cl, x0 = pc.closed_loop_system(sc)
    w = 2.0 * math.pi * road.frequency
    roads = np.vstack([road.amplitude * np.sin(w * t), road.amplitude * w * np.cos(w * t)])
    resp = control.input_output_response(
        cl, t, roads, x0, solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12}
    )
    # python-control holds the road linear between the 1 ms points: a relative error of
    # about (w h)^2 / 8 = 2e-5 on the road, far less on the filtered response
    for name in ("z_s", "z_u", "z_s_ddot", "F_t"):
        got = resp.outputs[cl.output_labels.index(name)]
        ref = res.signals[name]
        assert np.max(np.abs(got - ref)) < 2e-5 * np.ptp(ref), name


# ------------------------------------------------------------ equilibrium, linearize


def test_equilibrium_rhs_is_zero() -> None:
    # the proposed controller with the paper's disturbances frozen at t = 0 (a constant
    # pressure-rate error p0 = 1000 Pa/s: the valve must hold against it)
    sc = paper_scenario("proposed")
    eq = pc.equilibrium(sc, t=0.0)
    cl, _ = pc.closed_loop_system(sc)
    dx = cl.dynamics(eq.t, eq.states, eq.inputs)
    assert np.max(np.abs(dx)) < 1e-8 * (1.0 + np.max(np.abs(eq.states)))
    assert abs(eq.valve_voltage) > 1e-3  # the valve does work against p0
    np.testing.assert_array_equal(eq.inputs, [0.0, 0.0])
    # the passive suspension rests at any height: P_as = (k_s + k_ap) z_s / A_as
    ps = paper_scenario("passive", disturbances=NO_DISTURBANCES)
    eq = pc.equilibrium(ps, z_s=0.01)
    p = ps.plant
    np.testing.assert_allclose(
        eq.plant_state,
        [0.01, 0.0, 0.0, 0.0, (p.spring_stiffness + p.bellow_stiffness) * 0.01 / p.effective_area],
        rtol=1e-10,
        atol=1e-15,
    )
    flat = build_model(ps.replace(road=ZeroRoad()))
    assert np.max(np.abs(dynamics(0.0, eq.plant_state, 0.0, flat))) < 1e-9
    with pytest.raises(ValueError, match="z_s = 0.01 can only be chosen for the passive"):
        pc.equilibrium(sc, z_s=0.01)


def test_linearize_keeps_the_signal_names() -> None:
    sc = paper_scenario("proposed", disturbances=NO_DISTURBANCES)
    cl, _ = pc.closed_loop_system(sc, disturbances=False)
    eq = pc.equilibrium(sc, disturbances=False)
    lin = pc.linearize(cl, eq)
    assert lin.input_labels == ["z_r", "z_r_dot"]
    assert lin.output_labels == cl.output_labels
    assert lin.state_labels == cl.state_labels
    assert lin.state_labels[:5] == list(STATE_NAMES)
    # python-control's own default renames them (the reason for the wrapper)
    bare = control.linearize(cl, eq.states, eq.inputs, t=eq.t)
    assert bare.input_labels != lin.input_labels
    # the linearised active closed loop is stable, and python-control's functions apply
    assert np.all(np.linalg.eigvals(lin.A).real < 0.0)
    omega = 2.0 * np.pi * FREQS
    resp = control.frequency_response(lin[["z_s_ddot"], ["z_r"]], omega)
    assert resp.noutputs == 1
    fr = pc.road_frequency_response(lin, FREQS, outputs=["z_s_ddot"])
    assert fr.input_labels == ["z_r"] and fr.output_labels == ["z_s_ddot"]
    # H = H_z_r + j w H_z_r_dot, the same as python-control's channels combined
    h_dot = control.frequency_response(lin[["z_s_ddot"], ["z_r_dot"]], omega)
    combined = np.asarray(resp.complex).ravel() + 1j * omega * np.asarray(h_dot.complex).ravel()
    np.testing.assert_allclose(np.asarray(fr.complex).ravel(), combined, rtol=1e-9)
    import matplotlib

    matplotlib.use("Agg")
    control.bode_plot(fr)


@pytest.mark.parametrize("z_s", [0.0, 0.01])
def test_passive_transmissibility_is_the_linear_quarter_car(z_s: float) -> None:
    sc = paper_scenario("passive", disturbances=NO_DISTURBANCES)
    p = sc.plant
    cl, _ = pc.closed_loop_system(sc, disturbances=False)
    eq = pc.equilibrium(sc, z_s=z_s, disturbances=False)
    lin = pc.linearize(cl, eq)
    fr = pc.road_frequency_response(lin, FREQS, outputs=["z_s_ddot", "deflection", "F_t"])
    got = np.asarray(fr.complex).reshape(3, FREQS.size)
    p_star = eq.plant_state[4]
    k_air = p.polytropic_index * p.effective_area * p_star / (p.air_spring_height + z_s)
    assert (k_air == 0.0) == (z_s == 0.0)
    expected = quarter_car_transmissibility(p, k_air, FREQS)
    for i, name in enumerate(("z_s_ddot", "deflection", "F_t")):
        err = np.abs(got[i] - expected[name]) / np.abs(expected[name])
        assert np.max(err) < 1e-6, (name, float(np.max(err)))
    if z_s != 0.0:  # the air spring's stiffness shows: without it the curve is off
        stiff = quarter_car_transmissibility(p, 0.0, FREQS)["z_s_ddot"]
        assert np.max(np.abs(got[0] - stiff) / np.abs(stiff)) > 1e-2


# ------------------------------------------------------------ the stepped sines


def test_fit_sine_reads_amplitude_and_phase() -> None:
    """y = 3 sin(w t + 0.7) + 0.2 + a harmonic: the fit gives 3 e^(0.7 j) (a phase of the
    wrong sign, or sin and cos swapped, gives another number)."""
    from pneumatic_suspension.frequency_response import fit_sine

    f = 2.5
    t = np.arange(0.0, 4.0 / f, 1e-3)
    w = 2.0 * math.pi * f
    y = 3.0 * np.sin(w * t + 0.7) + 0.2 + 0.5 * np.sin(2.0 * w * t)
    h, rest = fit_sine(t, y, f)
    assert abs(h - 3.0 * np.exp(0.7j)) < 1e-9
    assert rest == pytest.approx(0.5 / math.sqrt(2.0), rel=1e-6)  # the harmonic is left over


def _valve_k_air(sc: object) -> float:
    p = sc.plant  # type: ignore[attr-defined]
    act = sc.actuator  # type: ignore[attr-defined]
    if act.model != "valve":
        return 0.0
    return p.polytropic_index * p.effective_area * act.static_pressure / p.air_spring_height


@pytest.mark.parametrize("path", [PAPER, REAL_VALVE])
def test_simulated_passive_response_is_the_analytic_quarter_car(path: str) -> None:
    """Stepped sines on the nonlinear model of the passive car against the closed-form
    linear quarter car (conftest; the valve's closed chamber adds n p_abs A / z_as0) over
    0.5-20 Hz: within 1e-3 (the issue asks 2%; measured 4e-5 at 0.2 mm)."""
    from pneumatic_suspension.frequency_response import (
        DEFAULT_FREQUENCIES,
        OUTPUTS,
        passive_decay_rate,
        quiet_scenario,
        stepped_sines,
    )

    sc, notes = quiet_scenario(load_scenario(path).replace(controller={"name": "passive"}))
    assert sc.disturbances.mass_variation.type == "zero" and sc.initial_state.z_s == 0.0
    assert notes  # what was switched off is said
    freqs = np.array(DEFAULT_FREQUENCIES)
    assert freqs[0] == 0.5 and freqs[-1] == 20.0
    measured = stepped_sines(sc, freqs, 2.0e-4)
    expected = quarter_car_transmissibility(sc.plant, _valve_k_air(sc), freqs)
    for o in OUTPUTS:
        err = np.abs(measured.response(o) - expected[o]) / np.abs(expected[o])
        assert np.max(err) < 1e-3, (o, float(np.max(err)))
    assert all(p.ok and not p.saturated and not p.lifts_off for p in measured.points)
    assert measured.unsettled == []
    # the wait: nine e-folds of the slowest root of the same quarter car
    cl, _ = pc.closed_loop_system(sc, disturbances=False)
    poles = np.linalg.eigvals(pc.linearize(cl, pc.equilibrium(sc, disturbances=False)).A)
    rate = -poles.real[poles.real < -1e-9].max()
    assert passive_decay_rate(sc) == pytest.approx(rate, rel=1e-6)


def test_the_valve_at_its_limit_is_seen() -> None:
    """Skyhook on the real valve, 5 mm road: the valve holds 10 V at the wheel hop, not
    at 0.5 Hz; a tyre-lifting road (5 cm at 12 Hz) is flagged."""
    from pneumatic_suspension.frequency_response import quiet_scenario, stepped_sines

    shipped = load_scenario(REAL_VALVE).replace(controller={"name": "skyhook"})
    sc, notes = quiet_scenario(shipped)
    assert sc.sensors.noise_std().max() == 0.0 and any("sensor noise" in n for n in notes)
    assert quiet_scenario(shipped, sensors="scenario")[0].sensors == shipped.sensors
    low, hop = stepped_sines(sc, [0.5, 8.0], 5.0e-3).points
    assert not low.saturated and low.max_abs_u < 2.0
    assert hop.saturated and hop.max_abs_u == pytest.approx(10.0, rel=1e-12)
    lifted = stepped_sines(sc, [12.0], 0.05, retry=False).points[0]
    assert lifted.lifts_off and lifted.max_abs_rtf >= 1.0


SHIPPED = ("passive", "backstepping", "eso_backstepping", "proposed", "skyhook", "groundhook",
           "hybrid", "lqr", "saturation_aware")  # fmt: skip


@pytest.mark.parametrize("controller", SHIPPED)
def test_every_shipped_controller_on_paper_and_real_valve(controller: str) -> None:
    """Two frequencies each (1.2 Hz: the body mode, 8 Hz: the wheel hop). On the paper's
    ideal actuator every run finishes, and the linear forms agree with the runs (the ZOH's
    half sample is the gap); on the real valve (3 % dead band) the linearised loops of
    backstepping and proposed do not act while their simulated ones do: a mismatch."""
    from pneumatic_suspension.controllers import controller_names
    from pneumatic_suspension.frequency_response import frequency_response

    assert set(SHIPPED) <= set(controller_names())
    for path in (PAPER, REAL_VALVE):
        sc = load_scenario(path).replace(controller={"name": controller})
        study = frequency_response(sc, frequencies=[1.2, 8.0], curve_frequencies=[1.0, 10.0])
        names = [s.name for s in study.systems]
        assert names == (["passive"] if controller == "passive" else ["passive", controller])
        mine = study.systems[-1]
        assert (mine.linear is not None) == (controller in pc.CONTINUOUS_CONTROLLERS)
        if mine.linear is None:
            assert any(f"{controller} has no continuous-time form" in n for n in study.notes)
        if "paper" in path:
            assert all(p.ok for p in mine.measured.points)
            assert study.problems() == [], study.problems()
            if mine.linear is not None:
                assert mine.max_discrepancy < 0.02
        elif controller in ("backstepping", "proposed"):
            assert mine.max_discrepancy > 0.5  # the dead band: see docs/python-control.md
            assert study.problems()
        elif controller == "passive":
            assert mine.max_discrepancy < 1e-3


# -------------------------------------------------------------------------- command


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pneumatic_suspension.cli", *args],
        capture_output=True,
        text=True,
        check=False,
    )


def test_frequency_response_command_agrees_on_the_paper(tmp_path: Path) -> None:
    out = tmp_path / "fr"
    r = _cli(
        "frequency-response", "examples/scenarios/paper.toml", "--out", str(out),
        "--controller", "backstepping", "--points", "40", "--frequencies", "1.2", "10",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["systems"]) == ["passive", "backstepping"]
    assert summary["agree"] is True and summary["problems"] == []
    assert summary["controller"] == "backstepping"
    with (out / "frequency_response.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 40
    f = np.array([float(r["f_Hz"]) for r in rows])
    assert f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(100.0)
    with (out / "simulated_response.csv").open() as fh:
        runs = list(csv.DictReader(fh))
    assert len(runs) == 2 * 2 * 3  # systems x frequencies x outputs
    passive = [float(c["discrepancy"]) for c in runs if c["system"] == "passive"]
    assert max(passive) < 1e-4  # P_as stays 0, no lift-off at 0.2 mm: the linear model
    assert {c["saturated"] for c in runs} == {"false"}  # the paper's valve has no limit
    assert (out / "frequency_response.png").stat().st_size > 10_000
    assert "largest discrepancy to the linearised loop" in r.stdout


def test_frequency_response_command_a_mismatch_exits_non_zero(tmp_path: Path) -> None:
    """real_valve.toml as shipped: the linearised proposed loop does not act (the dead
    band), the simulated one does: the response differs several times over; the files
    are written and the exit code is 1."""
    out = tmp_path / "fr"
    r = _cli("frequency-response", "examples/scenarios/real_valve.toml", "--out", str(out),
             "--points", "10", "--frequencies", "0.5", "5")  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert "mismatch: proposed: the simulated suspension deflection response differs" in r.stderr
    assert "spool rests inside its dead band" in r.stderr and "Traceback" not in r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["agree"] is False and summary["problems"]
    assert summary["systems"]["proposed"]["max_discrepancy"] > 2.0
    # a tolerance that admits it: exit 0
    r = _cli("frequency-response", "examples/scenarios/real_valve.toml", "--out", str(out),
             "--points", "10", "--frequencies", "0.5", "5", "--tolerance", "10")  # fmt: skip
    assert r.returncode == 0, r.stderr


def test_frequency_response_command_any_controller_and_plugins(tmp_path: Path) -> None:
    out = tmp_path / "fr"
    r = _cli("frequency-response", "examples/scenarios/paper.toml", "--out", str(out),
             "--controller", "pd", "--plugin", "examples/controllers/pd.py", "--points", "10",
             "--frequencies", "1.2")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "pd has no continuous-time form" in r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["systems"]) == ["passive", "pd"]
    assert summary["systems"]["pd"]["linearised"] is False


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--fmax", "0.05"], "--fmax 0.05: must be in (--fmin = 0.1, 1e4] Hz"),
        (["--frequencies", "200"], "--frequencies 200.0: each frequency must be in (0, 100] Hz"),
        (["--amplitude", "0.5"], "--amplitude 0.5: must be a road amplitude in (0, 0.1] m"),
        (["--tolerance", "0"], "--tolerance 0.0: must be a relative discrepancy in (0, 10]"),
        (["--controller", "nope"], "--controller nope: not a known controller; valid: "),
    ],
)
def test_frequency_response_command_bad_input(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "fr"
    r = _cli("frequency-response", "examples/scenarios/paper.toml", "--out", str(out), *args)
    assert r.returncode == 2
    assert r.stderr.strip().startswith(f"error: {message}"), r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()
