"""The adapters on the ISO 6358 valve actuator (``[actuator] model = "valve"``): the
python-control plant against the simulator, its linearisation against closed forms of
the valve and the closed chamber, the dead band's two linearisations, the
``frequency-response`` command, the scipy passive right-hand side and the Gymnasium env.

The closed forms are written out from the physics here (ISO 6358 again, the polytropic
chamber on its absolute pressure), not taken from the package.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
import pytest
from numba import njit

from conftest import quarter_car_transmissibility
from pneumatic_suspension import STEP_SIGNATURE, ControllerConfig, register_controller, simulate
from pneumatic_suspension.scenario import Scenario, load_scenario
from pneumatic_suspension.simulator import build_model, initial_plant_state, plant_state_names
from pneumatic_suspension.vehicles.compiled import dynamics

control = pytest.importorskip("control")
pc = pytest.importorskip("pneumatic_suspension.adapters.python_control")

FloatArray = npt.NDArray[np.float64]
FREQS = np.logspace(-1.0, 2.0, 61)  # 0.1 .. 100 Hz
RHO0_SQRT = 1.185  # ISO 8778 reference density (kg/m^3) at T = T0 = 293.15 K
# the quarter car's state on the valve: the spool after the five
VALVE_STATE_NAMES = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "spool")


class HoldConfig(ControllerConfig):
    """u = u1 (V) while t < t_switch (s), then u2: a given open-loop voltage."""

    name: Literal["test_hold_voltage"] = "test_hold_voltage"
    u1: float = 0.0
    u2: float = 0.0
    t_switch: float = 1.0e9

    measures: ClassVar = ("z_s",)


H = HoldConfig.P


@njit(STEP_SIGNATURE, cache=True)
def hold_step(t, y, state, p, sample_period, diag):  # type: ignore[no-untyped-def]
    return (p[H.u1] if t < p[H.t_switch] else p[H.u2]), 0


register_controller(HoldConfig, step=hold_step)


def valve_scenario(**tables: Any) -> Scenario:
    """Flat road, no disturbance, the default valve, the passive controller; ``tables``
    laid over it (a dict merges into the table, anything else replaces it)."""
    data: dict[str, Any] = {
        "road": {"type": "zero"},
        "controller": {"name": "passive"},
        "actuator": {"model": "valve"},
        "simulation": {"duration": 0.5, "dt": 1.0e-4},
    }
    for key, value in tables.items():
        data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
    return load_scenario(data)


def phi_iso(r: float, b: float) -> float:
    """ISO 6358 flow function (choked below b, subsonic above; no laminar region)."""
    return 1.0 if r <= b else math.sqrt(1.0 - ((r - b) / (1.0 - b)) ** 2)


def dphi_iso(r: float, b: float) -> float:
    """d phi / d r of :func:`phi_iso`."""
    if r <= b:
        return 0.0
    q = (r - b) / (1.0 - b)
    return -q / ((1.0 - b) * math.sqrt(1.0 - q * q))


def chamber(p: Any) -> tuple[float, float, float, float]:
    """``(n, R T, A_as, z_as0)`` of the plant parameters (-, J/kg, m^2, m)."""
    return (
        p.polytropic_index,
        p.gas_constant * p.gas_temperature,
        p.effective_area,
        p.air_spring_height,
    )


def point(system: Any, x: npt.ArrayLike, u: npt.ArrayLike, dead_band: float = 0.0) -> Any:
    """An operating point of ``system`` (not necessarily an equilibrium) for pc.linearize."""
    return pc.Equilibrium(
        states=np.asarray(x, dtype=np.float64),
        inputs=np.asarray(u, dtype=np.float64),
        t=0.0,
        state_names=tuple(system.state_labels),
        valve_voltage=0.0,
        residual=math.nan,
        dead_band=dead_band,
        n_plant=len(system.state_labels),  # a plant system: every state is the plant's
    )


def entry(lin: Any, row: str, col: str) -> float:
    """``A[row, col]`` of a linearisation, by state name."""
    s = lin.state_labels
    return float(np.asarray(lin.A)[s.index(row), s.index(col)])


# ------------------------------------------------------------------ the IO system


def test_valve_plant_system_is_the_compiled_plant() -> None:
    road = {"type": "sine", "amplitude": 0.01, "frequency": 3.0, "phase": 0.4}
    sc = valve_scenario(road=road)
    plant = pc.plant_system(sc)
    assert plant_state_names(sc) == VALVE_STATE_NAMES
    assert plant.state_labels == list(VALVE_STATE_NAMES)
    assert plant.input_labels == ["z_r", "z_r_dot", "u"]
    assert plant.output_labels == list(pc.PLANT_OUTPUTS)
    t, u = 0.37, 4.0
    w = 2.0 * math.pi * 3.0
    z_r, z_r_dot = 0.01 * math.sin(w * t + 0.4), 0.01 * w * math.cos(w * t + 0.4)
    for x in ([0.01, -0.2, 0.003, 0.5, 2.0e4, 0.1], [0.0, 0.1, 0.0, 0.0, -1.0e5, -0.7]):
        dx = plant.dynamics(t, x, [z_r, z_r_dot, u])
        np.testing.assert_array_equal(dx, dynamics(t, x, u, build_model(sc)))
        assert dx[5] != 0.0 and dx[4] != 0.0
    _, x0 = pc.closed_loop_system(sc)
    np.testing.assert_array_equal(x0, initial_plant_state(sc))
    assert x0.shape == (6,)


def test_valve_open_loop_response_matches_the_simulator() -> None:
    """python-control's integrator on plant_system (road and a voltage step as inputs)
    against the simulator's RK4, through the dead band, the slew-rate limit, filling
    (subsonic) and venting (choked, then subsonic)."""
    t_switch = 0.25
    sc = valve_scenario(
        road={"type": "sine", "amplitude": 0.01, "frequency": 2.0},
        controller={
            "name": "test_hold_voltage",
            "u1": 4.0,
            "u2": -9.0,
            "t_switch": t_switch - 2.5e-5,
        },  # fmt: skip
        actuator={"dead_band": 0.03, "spool_slew_rate": 50.0},
        simulation={"dt": 5.0e-5},
    )
    res = simulate(sc, record_every=20)
    t = res["t"]
    plant = pc.plant_system(sc)
    w = 2.0 * math.pi * 2.0
    x = initial_plant_state(sc)
    states: list[FloatArray] = []
    outputs: list[FloatArray] = []
    for lo, hi, u in ((0.0, t_switch, 4.0), (t_switch, 0.5, -9.0)):
        fine = np.linspace(lo, hi, round((hi - lo) / 5.0e-5) + 1)  # the road's samples
        inputs = np.vstack([0.01 * np.sin(w * fine), 0.01 * w * np.cos(w * fine),
                            np.full(fine.size, u)])  # fmt: skip
        keep = np.clip(t[(t >= lo - 1e-12) & (t <= hi + 1e-12)], lo, hi)
        resp = control.input_output_response(
            plant, fine, inputs, x, t_eval=keep,
            solve_ivp_kwargs={"method": "DOP853", "rtol": 1e-11, "atol": 1e-13},
        )  # fmt: skip
        sl = slice(0, None) if lo == 0.0 else slice(1, None)  # t_switch once
        states.append(np.asarray(resp.states)[:, sl])
        outputs.append(np.asarray(resp.outputs)[:, sl])
        x = np.asarray(resp.states)[:, -1]
    xs, ys = np.hstack(states), np.hstack(outputs)
    assert xs.shape[1] == t.size
    for j, name in enumerate(VALVE_STATE_NAMES):
        ref = res[name]
        err = np.max(np.abs(xs[j] - ref)) / np.ptp(ref)
        assert err < 1e-6, (name, err)
    for name in ("z_s_ddot", "F_t", "deflection"):
        ref = res["z_s"] - res["z_u"] if name == "deflection" else res[name]
        err = np.max(np.abs(ys[plant.output_labels.index(name)] - ref)) / np.ptp(ref)
        assert err < 1e-6, (name, err)
    # the run went through what it claims: the slew limit, both ports, both flow regimes
    spool, p_abs = res["spool"], res["p_abs"]
    assert np.max(np.abs(np.diff(spool))) / np.diff(t)[0] == pytest.approx(50.0, rel=1e-9)
    assert spool.max() > 0.35 and spool.min() < -0.8
    p_atm = sc.actuator.atmospheric_pressure
    assert p_abs.max() > 4.5e5 and p_abs.min() < p_atm / 0.3  # venting leaves choking


# ------------------------------------------------------------- the linearisation


def test_valve_linearisation_at_rest_is_the_closed_form() -> None:
    """At rest (spool closed, no dead band) the valve plant linearises to:

    * the chamber, eq. (8) on p_abs = p0 + p_as, dp'/dt = n/V (R T m_dot - p_abs V'),
      V = A (z_as0 + z_s - z_u): dp_as'/dz_s_dot = -n p0 / z_as0 = -dp_as'/dz_u_dot
      (the air spring of stiffness n p0 A^2 / V), dp_as'/dp_as = 0 (V' = 0, no flow);
    * the valve: dp_as'/ds = n R T / (A z_as0) dm/ds, dm/ds the ISO 6358 flow slope,
      filling C_s rho0 sqrt(T0/T) p_s phi(p0/p_s) and venting C_e rho0 sqrt(T0/T) p0
      phi(p_atm/p0); their mean (central differences) when they differ;
    * the spool: ds/dt = (u/U_fs - s)/tau.

    The default ports are sized so that both slopes are valve_gain U_fs: the small-signal
    gain u -> dp_as/dt is then the ideal model's n R T valve_gain / (A z_as0).
    """
    for conductances in ({}, {"sonic_conductance": 3.0e-8, "exhaust_conductance": 2.0e-8}):
        sc = valve_scenario(actuator=conductances)
        p, act = sc.plant, sc.actuator
        n, rt, area, h = chamber(p)
        p0, p_s, p_atm = act.static_pressure, act.supply_pressure, act.atmospheric_pressure
        b, u_fs, tau = act.critical_pressure_ratio, act.full_scale_voltage, act.spool_time_constant
        plant = pc.plant_system(sc, disturbances=False)
        lin = pc.linearize(plant, point(plant, np.zeros(6), np.zeros(3)))
        assert lin.state_labels == list(VALVE_STATE_NAMES)
        assert lin.input_labels == ["z_r", "z_r_dot", "u"]
        assert lin.output_labels == list(pc.PLANT_OUTPUTS)
        stiffness = n * p0 / h
        assert entry(lin, "p_as", "z_s_dot") == pytest.approx(-stiffness, rel=1e-9)
        assert entry(lin, "p_as", "z_u_dot") == pytest.approx(stiffness, rel=1e-9)
        assert entry(lin, "p_as", "p_as") == 0.0
        assert entry(lin, "z_s_dot", "p_as") == pytest.approx(area / p.sprung_mass, rel=1e-9)
        assert entry(lin, "z_u_dot", "p_as") == pytest.approx(-area / p.unsprung_mass, rel=1e-9)
        # the air spring: a body displacement dz_s compresses it to a force
        # A dp_as = -(n p0 / z_as0) A dz_s, i.e. a spring of n p0 A^2 / V
        k_air = -area * entry(lin, "p_as", "z_s_dot")
        assert k_air == pytest.approx(n * p0 * area**2 / (area * h), rel=1e-9)
        if conductances:
            c_s, c_e = conductances["sonic_conductance"], conductances["exhaust_conductance"]
            fill = c_s * RHO0_SQRT * p_s * phi_iso(p0 / p_s, b)
            vent = c_e * RHO0_SQRT * p0 * phi_iso(p_atm / p0, b)
            assert abs(fill - vent) > 0.1 * fill  # the two sides differ: the mean is used
            slope = 0.5 * (fill + vent)
        else:
            slope = p.valve_gain * u_fs
        assert entry(lin, "p_as", "spool") == pytest.approx(n * rt / (area * h) * slope, rel=1e-7)
        assert entry(lin, "spool", "spool") == pytest.approx(-1.0 / tau, rel=1e-9)
        b_u = np.asarray(lin.B)[5, 2]
        assert b_u == pytest.approx(1.0 / (u_fs * tau), rel=1e-9)
        assert np.all(np.asarray(lin.B)[:5, 2] == 0.0)  # u acts through the spool only
        # the DC gain u -> dp_as/dt with the body held (Pa/s per V)
        gain = entry(lin, "p_as", "spool") * b_u * tau
        assert gain == pytest.approx(n * rt * slope / u_fs / (area * h), rel=1e-7)
        if not conductances:  # the ideal model's B, linearised the same way
            ideal = pc.plant_system(valve_scenario(actuator={"model": "ideal"}))
            lin_i = pc.linearize(ideal, point(ideal, np.zeros(5), np.zeros(3)))
            assert gain == pytest.approx(np.asarray(lin_i.B)[4, 2], rel=1e-7)
            assert np.asarray(lin_i.A)[4, 1] == 0.0  # no air spring at p_as = 0


@pytest.mark.parametrize("side", ["fill", "vent"])
def test_valve_linearisation_with_the_valve_open(side: str) -> None:
    """At an open spool (past a 0.1 dead band) the flow's own slopes show: filling from
    8 bar into 5 bar is subsonic (r = 0.625), venting 4 bar to the atmosphere is choked
    (r = 0.25 < b = 0.3), so d m_dot / d p_abs is the subsonic phi' or C rho0 p_abs'."""
    d = 0.1
    sc = valve_scenario(actuator={"dead_band": d})
    p, act = sc.plant, sc.actuator
    n, rt, area, h = chamber(p)
    b, p_s, p_atm = act.critical_pressure_ratio, act.supply_pressure, act.atmospheric_pressure
    c_s, c_e = act.conductances(p.valve_gain, p.gas_temperature)
    s_star, p_abs = (0.5, 5.0e5) if side == "fill" else (-0.5, 4.0e5)
    opening = (abs(s_star) - d) / (1.0 - d)
    if side == "fill":
        flow = c_s * RHO0_SQRT * p_s * phi_iso(p_abs / p_s, b)
        dflow_dp = opening * c_s * RHO0_SQRT * dphi_iso(p_abs / p_s, b)  # d/dp of phi(p/p_s)
        dflow_ds = flow / (1.0 - d)
    else:
        assert p_atm / p_abs < b  # choked
        flow = -c_e * RHO0_SQRT * p_abs
        dflow_dp = -opening * c_e * RHO0_SQRT
        dflow_ds = -flow / (1.0 - d)  # s more negative: more venting
    plant = pc.plant_system(sc, disturbances=False)
    x = [0.0, 0.0, 0.0, 0.0, p_abs - act.static_pressure, s_star]
    u = [0.0, 0.0, s_star * act.full_scale_voltage]
    # far from an equilibrium (dp_as/dt ~ 1e6 Pa/s here), so a larger step than the
    # default keeps the round-off (1e6 x 1e-16 / eps) below the tolerance
    lin = pc.linearize(plant, point(plant, x, u, d), eps=1e-4)
    k = n * rt / (area * h)
    assert entry(lin, "p_as", "p_as") == pytest.approx(k * dflow_dp, rel=1e-6)
    assert entry(lin, "p_as", "spool") == pytest.approx(k * dflow_ds, rel=1e-7)
    assert entry(lin, "p_as", "z_s_dot") == pytest.approx(-n * p_abs / h, rel=1e-9)
    assert entry(lin, "p_as", "p_as") < 0.0  # either way the flow opposes the pressure
    # outside the dead band the two linearisations agree
    lin_open = pc.linearize(plant, point(plant, x, [0.0, 0.0, 0.0], d), valve="open")
    lin_zero_u = pc.linearize(plant, point(plant, x, [0.0, 0.0, 0.0], d))
    np.testing.assert_array_equal(np.asarray(lin_open.A), np.asarray(lin_zero_u.A))


def test_passive_valve_transmissibility_is_the_quarter_car_with_its_air_spring() -> None:
    """The closed chamber on its absolute pressure p* is a spring n A p* / (z_as0 + d*)
    (the closed form of tests/conftest.py): at the static equilibrium too (p* = p0), where
    the ideal model has none. A missing or wrong-signed air spring fails."""
    sc = valve_scenario()
    p, p0 = sc.plant, sc.actuator.static_pressure
    cl, _ = pc.closed_loop_system(sc, disturbances=False)
    for z_s in (0.0, 0.01):
        eq = pc.equilibrium(sc, z_s=z_s, disturbances=False)
        assert eq.state_names == VALVE_STATE_NAMES and eq.plant_state[5] == 0.0
        p_star = p0 + eq.plant_state[4]
        assert eq.plant_state[4] == pytest.approx(p.spring_stiffness * z_s / p.effective_area)
        k_air = p.polytropic_index * p.effective_area * p_star / (p.air_spring_height + z_s)
        lin = pc.linearize(cl, eq)
        fr = pc.road_frequency_response(lin, FREQS, outputs=["z_s_ddot", "deflection", "F_t"])
        got = np.asarray(fr.complex).reshape(3, FREQS.size)
        for kk, tol in ((k_air, 1e-6), (0.0, None), (-k_air, None)):
            expected = quarter_car_transmissibility(p, kk, FREQS)
            for i, name in enumerate(("z_s_ddot", "deflection", "F_t")):
                err = float(np.max(np.abs(got[i] - expected[name]) / np.abs(expected[name])))
                if tol is not None:
                    assert err < tol, (z_s, name, err)
                elif name == "z_s_ddot":
                    assert err > 0.05, (z_s, kk, err)


def test_dead_band_local_and_open_linearisations() -> None:
    """Inside the dead band the small-signal valve gain is zero ("local"): the
    backstepping loop linearises to the passive car's road response; "open" takes the
    slope past the overlap, (1/(1 - d)) times the valve's, and the controller acts."""
    d = 0.05
    sc = valve_scenario(controller={"name": "backstepping"}, actuator={"dead_band": d})
    p = sc.plant
    cl, _ = pc.closed_loop_system(sc, disturbances=False)
    eq = pc.equilibrium(sc, disturbances=False)
    assert eq.dead_band == d and eq.plant_state[5] == 0.0 and eq.valve_voltage == 0.0
    local = pc.linearize(cl, eq)
    open_ = pc.linearize(cl, eq, valve="open")
    for lin in (local, open_):
        assert lin.state_labels == cl.state_labels == list(VALVE_STATE_NAMES)
        assert lin.input_labels == ["z_r", "z_r_dot"] and lin.output_labels[-1] == "u"
    assert entry(local, "p_as", "spool") == 0.0
    k = (
        p.polytropic_index
        * p.gas_constant
        * p.gas_temperature
        / (p.effective_area * p.air_spring_height)
    )
    slope = p.valve_gain * sc.actuator.full_scale_voltage / (1.0 - d)
    assert entry(open_, "p_as", "spool") == pytest.approx(k * slope, rel=1e-7)
    a_l, a_o = np.asarray(local.A), np.asarray(open_.A)
    changed = np.argwhere(a_l != a_o)
    assert [tuple(ix) for ix in changed] == [(4, 5)]  # only the valve's gain differs
    k_air = p.polytropic_index * p.effective_area * sc.actuator.static_pressure
    k_air /= p.air_spring_height
    passive = quarter_car_transmissibility(p, k_air, FREQS)["z_s_ddot"]
    h_local = np.asarray(pc.road_frequency_response(local, FREQS, outputs=["z_s_ddot"]).complex)
    h_open = np.asarray(pc.road_frequency_response(open_, FREQS, outputs=["z_s_ddot"]).complex)
    assert np.max(np.abs(h_local.ravel() - passive) / np.abs(passive)) < 1e-6
    assert np.max(np.abs(h_open.ravel() - passive) / np.abs(passive)) > 0.1
    assert np.all(np.linalg.eigvals(a_o).real < 0.0)
    # without a dead band the two are the same linearisation
    sc0 = valve_scenario(controller={"name": "backstepping"})
    cl0, _ = pc.closed_loop_system(sc0, disturbances=False)
    eq0 = pc.equilibrium(sc0, disturbances=False)
    np.testing.assert_array_equal(
        np.asarray(pc.linearize(cl0, eq0).A), np.asarray(pc.linearize(cl0, eq0, valve="open").A)
    )
    with pytest.raises(ValueError, match="valve = 'shut'; valid: 'local', 'open'"):
        pc.linearize(cl0, eq0, valve="shut")  # type: ignore[arg-type]


def test_equilibrium_against_a_leak_holds_the_valve_open() -> None:
    """A constant pressure loss (-2000 Pa/s on dp_as/dt, eq. 11) makes the backstepping
    loop hold the spool open past the dead band: an operating point where the valve is
    smooth and both linearisations agree."""
    d = 0.02
    sc = valve_scenario(
        controller={"name": "backstepping"},
        actuator={"dead_band": d},
        disturbances={"pressure": {"type": "constant", "value": -2000.0}},
    )
    eq = pc.equilibrium(sc)
    spool = eq.plant_state[5]
    assert spool > d and eq.valve_voltage == pytest.approx(spool * 10.0, rel=1e-9)
    cl, _ = pc.closed_loop_system(sc)
    assert np.max(np.abs(cl.dynamics(eq.t, eq.states, eq.inputs))) < 1e-8
    local = pc.linearize(cl, eq)
    np.testing.assert_array_equal(
        np.asarray(local.A), np.asarray(pc.linearize(cl, eq, valve="open").A)
    )
    assert entry(local, "p_as", "spool") > 0.0


def test_proposed_closed_loop_on_the_valve_keeps_the_names() -> None:
    sc = valve_scenario(controller={"name": "proposed"})
    cl, x0 = pc.closed_loop_system(sc, disturbances=False)
    assert cl.state_labels[:6] == list(VALVE_STATE_NAMES)
    assert cl.state_labels[6:10] == ["xhat1", "xhat2", "xhat5", "xhat6"]
    assert x0.shape == (cl.nstates,)
    eq = pc.equilibrium(sc, disturbances=False)
    lin = pc.linearize(cl, eq)
    assert lin.state_labels == cl.state_labels and lin.output_labels == cl.output_labels


def test_faults_are_still_refused_and_scipy_closed_loop_needs_the_ideal_valve() -> None:
    from pneumatic_suspension.adapters.scipy_ivp import passive_rhs, proposed_closed_loop

    faulty = valve_scenario(faults=[{"type": "leak", "time": 0.1}])
    with pytest.raises(ValueError, match="plant_system: faults are not supported here"):
        pc.plant_system(faulty)
    with pytest.raises(ValueError, match="actuator.model = 'valve' is not supported here"):
        proposed_closed_loop(valve_scenario(controller={"name": "proposed"}))
    sc = valve_scenario()
    x = np.array([0.01, -0.2, 0.003, 0.5, 2.0e4, 0.3])
    np.testing.assert_array_equal(passive_rhs(sc)(0.1, x), dynamics(0.1, x, 0.0, build_model(sc)))
    assert pc.passive_system(sc).state_labels == list(VALVE_STATE_NAMES)


# ------------------------------------------------------------------- the command


@pytest.mark.parametrize(
    ("dead_band", "amplitude", "bound"),
    [
        (0.0, 2.0e-4, 2.0e-3),  # the valve linear: the sampled controller's ZOH is the gap
        (0.03, 1.0e-6, 1.0e-4),  # |u| stays in the overlap: the valve never opens
        (0.03, 2.0e-4, -0.1),  # u crosses the overlap: the local model fails, and says so
    ],
)
def test_frequency_response_command_on_the_valve(
    tmp_path: Path, dead_band: float, amplitude: float, bound: float
) -> None:
    """Backstepping on the valve: the stepped sines against the local linearisation.
    Inside the dead band the linearised loop is the passive car; that holds for roads
    small enough to keep |u| < dead_band U_fs (0.3 V), and the command exits 1 where not."""
    toml = tmp_path / "valve.toml"
    toml.write_text(
        f'[controller]\nname = "backstepping"\n[actuator]\nmodel = "valve"\n'
        f'dead_band = {dead_band}\n[road]\ntype = "zero"\n'
    )
    out = tmp_path / "fr"
    r = subprocess.run(
        [sys.executable, "-m", "pneumatic_suspension.cli", "frequency-response", str(toml),
         "--out", str(out), "--points", "20", "--frequencies", "1.2", "10",
         "--amplitude", str(amplitude)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert r.returncode == (0 if bound > 0.0 else 1), r.stderr
    assert ("spool rests inside its dead band" in r.stderr) == (dead_band > 0.0)
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["systems"]) == ["passive", "backstepping"]
    for entry in summary["systems"].values():
        assert list(entry["equilibrium"]["plant_state"]) == list(VALVE_STATE_NAMES)
    with (out / "simulated_response.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    passive = [float(c["discrepancy"]) for c in rows if c["system"] == "passive"]
    active = [float(c["discrepancy"]) for c in rows if c["system"] == "backstepping"]
    assert max(passive) < 1e-4  # the passive valve car is the linear model
    if bound > 0.0:
        assert max(active) < bound
    else:
        assert max(active) > -bound
        assert "mismatch: backstepping:" in r.stderr


# ------------------------------------------------------------------- Gymnasium


def test_gym_env_on_the_valve_is_the_simulator() -> None:
    gym = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

    sc = valve_scenario(
        road={"type": "sine", "amplitude": 0.01, "frequency": 2.0},
        actuator={"voltage_limit": 10.0, "dead_band": 0.03},
    )
    env = PneumaticSuspensionEnv(sc, control_period=0.01, max_time=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
        check_env(gym.make("PneumaticSuspension-v0", scenario=sc, max_time=0.2).unwrapped)
    _, info = env.reset(seed=0)
    assert info["state"].shape == (6,)
    states = [info["state"]]
    for _ in range(50):
        *_, info = env.step(np.array([0.3]))
        states.append(info["state"])
    ours = simulate(
        sc.with_updates({"controller": {"name": "test_hold_voltage", "u1": 3.0, "u2": 3.0}}),
        record_every=100,
    )
    x = np.array(states)
    for j, name in enumerate(VALVE_STATE_NAMES):
        np.testing.assert_allclose(x[:, j], ours[name], rtol=1e-12, atol=1e-12 * np.ptp(ours[name]))
    assert np.ptp(ours["spool"]) > 0.2
    with pytest.raises(ValueError, match=r"4 values; expected 5 or 6 \(z_s, .*, spool\)"):
        env.reset(options={"initial_state": [0.0, 0.0, 0.0, 0.0]})
    _, info = env.reset(options={"initial_state": [0.0, 0.0, 0.0, 0.0, 1.0e4, 0.5]})
    assert info["state"][5] == 0.5
