"""The whole-vehicle controllers (modal_skyhook, full_lqr) against independent oracles:
the contract on the half and the full car, the modal map's forces (equal shares of a pure
heave, antisymmetric ones of a pure roll, the moments they make), equal left and right
valves on a symmetric road to the bit, the design model against the python-control
adapter's linearisation of the compiled car, the LQR gain against scipy's Riccati
solution, a ride better than passive, and the quarter car refused."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.controllers.full_lqr import WARP_DECAY, linear_model
from pneumatic_suspension.controllers.interface import VehicleDesign
from pneumatic_suspension.controllers.modal_skyhook import corner_map, modal_matrix
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.simulator import build_model, initial_measurement, nominal_corner

VALVE = {"model": "valve", "voltage_limit": 10.0, "supply_pressure": 1.0e6}
#: the realistic study's sensors (examples/sweeps/robustness_real.toml) and an IMU's
NOISY = {
    "z_s": 2.0e-4, "z_s_dot": 5.0e-3, "z_u": 2.0e-4, "z_u_dot": 5.0e-3, "p_as": 100.0,
    "z_u_ddot": 0.05, "z_s_ddot": 0.05, "deflection": 2.0e-4,
    "heave_dot": 5.0e-3, "pitch_dot": 5.0e-3, "roll_dot": 5.0e-3,
    "heave_ddot": 0.05, "pitch_ddot": 0.05, "roll_ddot": 0.05, "seed": 3,
    "resolution": {"z_s": 1.0e-4, "z_u": 1.0e-4, "p_as": 250.0, "deflection": 1.0e-4},
}  # fmt: skip
ISO_C = {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 13}


def scenario(
    model: str | dict[str, Any], controller: Any = "passive", **fields: Any
) -> ps.Scenario:
    data: dict[str, Any] = {
        "vehicle": {"model": model} if isinstance(model, str) else model,
        "road": ISO_C,
        "actuator": VALVE,
        "controller": controller,
        "simulation": {"duration": 1.0, "dt": 1.0e-4},
        **fields,
    }
    return ps.load_scenario(data)


def design_of(sc: ps.Scenario) -> VehicleDesign:
    v = sc.vehicle
    corners = tuple(nominal_corner(sc, c) for c in range(len(v.corners)))
    return VehicleDesign(v, corners, v.channels())


# -- the contract ------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["half_car", "full_car"])
@pytest.mark.parametrize("name", ["modal_skyhook", "full_lqr"])
def test_the_contract_on_the_half_and_the_full_car(name: str, model: str) -> None:
    ctrl = ps.check_controller(name, scenario=scenario(model, sensors=NOISY))
    assert ctrl.scope == "vehicle"
    corners = ps.load_scenario({"vehicle": {"model": model}, "road": ISO_C}).vehicle.corners
    assert {m.split(".")[0] for m in ctrl.measures if "." in m} == set(corners)
    if model == "half_car":
        assert not any(m.startswith("roll") for m in ctrl.measures)


@pytest.mark.parametrize(("name", "instead"), [("modal_skyhook", "skyhook"), ("full_lqr", "lqr")])
def test_the_quarter_car_is_refused(name: str, instead: str) -> None:
    sc = ps.load_scenario({"controller": name})  # the default: the quarter car
    with pytest.raises(ValueError, match=rf"'half_car' or 'full_car'.*'{instead}'") as err:
        ps.run_scenario(sc)
    assert "\n" not in str(err.value)


# -- the modal map -----------------------------------------------------------------------


def _corner_forces(sc: ps.Scenario, channels: dict[str, float]) -> tuple[np.ndarray, Any]:
    """Each corner's force the compiled step asks for, from its voltage: with the chamber
    at its charge, no deflection and no feedforward, ``u = z_as0 k_p F / (kappa R T k_v)``
    (the pressure loop of _force_law inverted by hand; keep |u| below the 10 V limit)."""
    model = build_model(sc)
    y0 = initial_measurement(sc, model)
    run = compile_controller(sc, y0)
    ctrl = run.compiled[0]
    names = [ch.name for ch in run.channels]
    y = np.where(ctrl.measured_mask(names) != 0.0, 0.0, math.nan)
    for n, value in channels.items():
        y[names.index(n)] = value
    u = np.zeros(len(sc.vehicle.corners))
    diag = np.zeros(len(ctrl.diagnostic_names))
    status = ctrl.step(0.0, y, np.zeros(0), ctrl.params, 1e-4, diag, u)
    assert status == 0 and np.all(np.abs(u) < sc.actuator.voltage_limit)  # not clipped
    cfg = sc.controller
    forces = []
    for c in range(len(u)):
        p = nominal_corner(sc, c)
        gain = p.air_spring_height * cfg.pressure_gain
        gain /= p.polytropic_index * p.gas_constant * p.gas_temperature * p.valve_gain
        forces.append(u[c] / gain)
    return np.array(forces), sc.vehicle


MODAL = {"name": "modal_skyhook", "damper_cancellation": 0.0, "rate_feedforward": False,
         "c_heave": 1000.0, "c_pitch": 1500.0, "c_roll": 700.0}  # fmt: skip


def _moments(vehicle: Any, f: np.ndarray) -> tuple[float, float, float]:
    places = vehicle.corner_places()
    return (
        float(np.sum(f)),
        float(-sum(p.x * fi for p, fi in zip(places, f, strict=True))),
        float(sum(p.y * fi for p, fi in zip(places, f, strict=True))),
    )


def test_the_modal_map_of_a_symmetric_car() -> None:
    """The paper car (a = b, equal tracks, equal corner loads): a pure heave rate gives
    four equal forces summing to -c_heave z'; a pure roll rate antisymmetric ones
    (left = -right, front = rear) whose moment is -c_roll phi'; a pure pitch rate front =
    -rear, left = right, whose moment is -c_pitch theta'. Nothing else."""
    paper = {"model": "full_car", "preset": "paper_car"}  # the paper's ideal valves
    sc = scenario(paper, MODAL, sensors={}, actuator={"voltage_limit": 10.0})
    heave, v = _corner_forces(sc, {"heave_dot": 0.1})
    np.testing.assert_allclose(heave, -1000.0 * 0.1 / 4, rtol=1e-12)
    np.testing.assert_allclose(_moments(v, heave), (-100.0, 0.0, 0.0), atol=1e-9)
    roll, _ = _corner_forces(sc, {"roll_dot": 0.2})
    fl, fr, rl, rr = roll
    assert fl < 0.0 < fr  # the left side rising: pushed down
    np.testing.assert_allclose([fl + fr, rl + rr, fl - rl], 0.0, atol=1e-9)
    np.testing.assert_allclose(_moments(v, roll), (0.0, 0.0, -700.0 * 0.2), atol=1e-9)
    pitch, _ = _corner_forces(sc, {"pitch_dot": -0.1})  # nose up
    fl, fr, rl, rr = pitch
    assert fl < 0.0 < rl  # the nose rising (pitch is nose-down positive): pushed down
    np.testing.assert_allclose([fl - fr, rl - rr, fl + rl], 0.0, atol=1e-9)
    np.testing.assert_allclose(_moments(v, pitch), (0.0, -1500.0 * -0.1, 0.0), atol=1e-9)


def test_the_modal_map_of_the_passenger_car_follows_the_loads() -> None:
    """CG nearer the front (a 1.011, b 1.803 m): a pure heave goes to the corners as the
    static load each carries (front b/L, rear a/L), with no pitch or roll moment; each
    mode's corner forces make exactly the modal force and nothing else (T F = f)."""
    sc = scenario("full_car", MODAL, sensors={})
    f, v = _corner_forces(sc, {"heave_dot": 0.1})
    a, b = v.cg_to_front, v.cg_to_rear
    share = np.array([b, b, a, a]) / (2 * (a + b))
    np.testing.assert_allclose(f, -100.0 * share, rtol=1e-12)
    np.testing.assert_allclose(_moments(v, f), (-100.0, 0.0, 0.0), atol=1e-9)
    for chan, want in (("pitch_dot", (0.0, -150.0, 0.0)), ("roll_dot", (0.0, 0.0, -70.0))):
        f, _ = _corner_forces(sc, {chan: 0.1})
        np.testing.assert_allclose(_moments(v, f), want, atol=1e-9)
    # the map itself: a right inverse of T whose columns are the load-weighted ones
    masses = [c.sprung_mass for c in design_of(sc).corners]
    m = corner_map(v, masses)
    t = modal_matrix(v)
    np.testing.assert_allclose(t @ m, np.eye(3), atol=1e-12)
    warp = np.array([v.track_rear, -v.track_rear, -v.track_front, v.track_front])
    np.testing.assert_allclose(warp @ np.diag(1 / np.array(masses)) @ m, 0.0, atol=1e-12)


def test_the_half_cars_map_is_the_inverse() -> None:
    sc = scenario("half_car", MODAL, sensors={})
    f, v = _corner_forces(sc, {"heave_dot": 0.1, "pitch_dot": 0.05})
    front, rear = f
    a, b = v.cg_to_front, v.cg_to_rear
    # F_f + F_r = -c_h z', -(a F_f - b F_r) = -c_p theta'
    np.testing.assert_allclose([front + rear, -(a * front - b * rear)], [-100.0, -75.0],
                               rtol=1e-12)  # fmt: skip


def test_a_symmetric_road_gives_equal_left_and_right_valves_to_the_bit() -> None:
    rng = np.random.default_rng(1)
    z = np.cumsum(rng.standard_normal(1200)) * 1e-3
    z -= np.linspace(z[0], z[-1], z.size)
    from pneumatic_suspension.roads import ProfileRoad

    x = np.arange(z.size) * 0.05
    road = ProfileRoad.from_arrays(x, axis="distance", speed=20.0, left=z, right=z)
    sc = scenario("full_car", "modal_skyhook", road=road.model_dump(), actuator={
        "voltage_limit": 10.0}, simulation={"duration": 2.5, "dt": 1.0e-4})  # fmt: skip
    r = ps.simulate(sc)
    assert np.std(r["FL.u_cmd"]) > 0.1  # it works
    np.testing.assert_array_equal(r["FL.u_cmd"], r["FR.u_cmd"])
    np.testing.assert_array_equal(r["RL.u_cmd"], r["RR.u_cmd"])
    assert np.max(np.abs(r["roll"])) == 0.0


# -- the LQR's design --------------------------------------------------------------------


def _linearised(sc: ps.Scenario) -> tuple[Any, ...]:
    """``A, B (commands), E_h, E_v (road heights, rates)`` of the compiled car at rest
    (python-control adapter)."""
    from pneumatic_suspension.adapters import python_control as pc
    from pneumatic_suspension.adapters.linearization import Equilibrium

    system = pc.plant_system(sc, disturbances=False)
    n = system.nstates
    point = Equilibrium(np.zeros(n), np.zeros(system.ninputs), 0.0,
                        tuple(system.state_labels), 0.0, 0.0, 0.0, n)  # fmt: skip
    lin = pc.linearize(system, point)
    a, b = np.asarray(lin.A), np.asarray(lin.B)
    nr = 2 * len(sc.vehicle.corners)
    return a, b[:, nr:], b[:, 0:nr:2], b[:, 1:nr:2], list(system.state_labels)


def _relative_map(sc: ps.Scenario, labels: list[str], lin: Any) -> np.ndarray:
    """``M``: xi = M x on a flat road (d_i = z - x_i theta + y_i phi - z_u,i, e_i = z_u,i,
    the body's and wheels' rates, the pressures, the spools in volts)."""
    v = sc.vehicle
    body = ["heave", "pitch", "roll"][: lin.n_body]
    m = np.zeros((lin.a.shape[0], len(labels)))
    for i, p in enumerate(v.corner_places()):
        for j, (dof, g) in enumerate(zip(body, (1.0, -p.x, p.y), strict=False)):
            m[lin.d + i, labels.index(dof)] = g
            m[lin.v + j, labels.index(f"{dof}_dot")] = 1.0
        m[lin.d + i, labels.index(f"{p.name}_z_u")] = -1.0
        m[lin.tyre + i, labels.index(f"{p.name}_z_u")] = 1.0
        m[lin.w + i, labels.index(f"{p.name}_z_u_dot")] = 1.0
        m[lin.p + i, labels.index(f"{p.name}_p_as")] = 1.0
        if lin.n_spool:
            m[lin.s + i, labels.index(f"{p.name}_spool")] = sc.actuator.full_scale_voltage
    return m


@pytest.mark.parametrize(
    ("vehicle", "actuator"),
    [
        ({"model": "full_car"}, VALVE),
        ({"model": "full_car", "cg_height": 0.0}, VALVE),
        ({"model": "half_car", "cg_height": 0.0}, {"voltage_limit": 10.0}),
    ],
)
def test_the_design_model_is_the_compiled_cars_linearisation(
    vehicle: dict[str, Any], actuator: dict[str, Any]
) -> None:
    """On a flat road xi = M x and the design model is the compiled car's own (python-
    control's central differences): M A = A_xi M, M B = B_xi, and the road rates enter
    as E_xi = M E_v - S (e = z_u - z_r). The road heights: M E_h = -A_xi S, but for the
    weight's moment (the design's acts on the attitude over the contact plane; none with
    the CG on the ground) and the road's warp, which decays in the design at WARP_DECAY."""
    sc = scenario(vehicle, "full_lqr", actuator=actuator)
    a_x, b_x, e_h, e_v, labels = _linearised(sc)
    lin = linear_model(sc.vehicle, design_of(sc).corners)
    m = _relative_map(sc, labels, lin)
    n = len(sc.vehicle.corners)
    scale = np.max(np.abs(lin.a))
    np.testing.assert_allclose(m @ a_x, lin.a @ m, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(m @ b_x, lin.b, rtol=0, atol=1e-9 * np.max(np.abs(lin.b)))
    s = np.zeros((lin.a.shape[0], n))
    s[lin.tyre : lin.tyre + n] = np.eye(n)
    np.testing.assert_allclose(m @ e_v - s, lin.e, rtol=0, atol=1e-9 * np.max(np.abs(lin.e)))
    if vehicle.get("cg_height") == 0.0:
        want = -lin.a @ s
        if n == 4:  # the warp's decay, on the tyre deflections
            t = modal_matrix(sc.vehicle)
            w = np.linalg.svd(t)[2][3:].T
            want[lin.tyre : lin.tyre + n] -= WARP_DECAY * w @ w.T
        np.testing.assert_allclose(m @ e_h, want, rtol=0, atol=1e-9 * scale)
    # spool lag of the valve and its gain at each corner's own charge
    if lin.n_spool:
        tau = sc.actuator.spool_time_constant
        np.testing.assert_allclose(np.diag(lin.a[lin.s :, lin.s :]), -1.0 / tau, rtol=1e-12)


@pytest.mark.parametrize("weighting", [True, False])
def test_the_lqr_gain_is_the_riccati_solution(weighting: bool) -> None:
    from scipy.linalg import solve_continuous_are

    sc = scenario("full_car", {"name": "full_lqr", "frequency_weighting": weighting})
    design = design_of(sc)
    a, b, q, r = sc.controller.cost(design)
    x = solve_continuous_are(a, b, q, r)
    want = np.linalg.solve(r, b.T @ x)
    got = sc.controller.gain(design)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-8 * np.max(np.abs(want)))
    assert np.max(np.linalg.eigvals(a - b @ got).real) < 0.0
    # the body's three disturbances, the weighting's filters (4 states Wk, 2 each We) or none
    assert a.shape[0] == lin_size(sc) + 3 + (8 if weighting else 0)


def lin_size(sc: ps.Scenario) -> int:
    return int(linear_model(sc.vehicle, design_of(sc).corners).a.shape[0])


def test_the_weighting_filters_are_iso_2631() -> None:
    from pneumatic_suspension.controllers.full_lqr import comfort_filters
    from pneumatic_suspension.weighting import we_magnitude, wk_magnitude

    a, b, c, d = comfort_filters(3)
    f = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    s = 2j * np.pi * f
    h = np.array([c @ np.linalg.solve(si * np.eye(a.shape[0]) - a, b) + d for si in s])
    # no band limits in the design: the magnitudes agree where those are near 1
    np.testing.assert_allclose(np.abs(h[:, 0, 0]), wk_magnitude(f), rtol=0.03)
    np.testing.assert_allclose(np.abs(h[:, 1, 1]), we_magnitude(f), rtol=0.03)
    np.testing.assert_allclose(np.abs(h[:, 2, 2]), we_magnitude(f), rtol=0.03)
    assert np.abs(h[:, 0, 1]).max() == 0.0


# -- the ride ----------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "most"), [("modal_skyhook", 0.55), ("full_lqr", 0.45)])
def test_they_ride_better_than_passive_on_class_c(name: str, most: float) -> None:
    """Full car (passenger preset), four real valves, noisy sensors, ISO 8608 class C at
    20 m/s, 6 s (the window from 2 s): the vibration total value at most ``most`` of the
    passive car's (the margins: docs/controllers.md)."""
    fields = {"sensors": NOISY, "simulation": {"duration": 6.0, "dt": 1.0e-4},
              "metrics": {"steady_start": 2.0}}  # fmt: skip
    passive = ps.run_scenario(scenario("full_car", "passive", **fields)).metrics()
    active = ps.run_scenario(scenario("full_car", name, **fields)).metrics()
    ratio = active["vtv"] / passive["vtv"]
    assert ratio < most, ratio
    assert active["max_abs_rsd"] < 1.0


#: A steady 0.4 g turn from t = 0.5 s on a flat road, the steady window after 2.5 s.
STEADY_TURN = {
    "road": {"type": "zero"},
    "manoeuvres": [{"type": "steady_cornering", "lateral_acceleration": 3.924, "onset": 0.5}],
    "simulation": {"duration": 3.5, "dt": 1.0e-4},
    "metrics": {"steady_start": 2.5},
}


def roll_per_g_in_a_steady_turn(controller: Any) -> float:
    """The full car's steady roll per g (deg/g) with ``controller`` in :data:`STEADY_TURN`
    (the run must finish)."""
    with warnings.catch_warnings():  # a 1 s window: too short for the weighted RMS
        warnings.simplefilter("ignore", ps.MetricWindowWarning)
        run = ps.run_scenario(scenario("full_car", controller, **STEADY_TURN), on_error="return")
    assert run.status == "ok", run.status
    return float(run.metrics("steady")["roll_per_g"])


def test_modal_skyhook_keeps_the_passive_cars_roll_in_a_steady_turn() -> None:
    """A steady 0.4 g turn on a flat road, full car, real valves: holding p_des takes the
    air springs' gas stiffness away, so without its attitude term the modal skyhook rolls
    far more than the passive car; with it (the default, the gas springs' stiffness added
    back in pitch and roll) it rolls as much as the passive car (the same springs), and a
    term of the wrong sign would roll it more still."""
    passive = roll_per_g_in_a_steady_turn("passive")
    held = roll_per_g_in_a_steady_turn({"name": "modal_skyhook"})
    soft = roll_per_g_in_a_steady_turn({"name": "modal_skyhook", "attitude_stiffness": 0.0})
    assert 2.0 < passive < 8.0, passive  # deg/g: anti-roll bars, air and coil springs
    # measured: passive 3.38 deg/g, with the term 3.37, without it 5.12
    assert abs(held / passive - 1.0) < 0.05, (held, passive)
    assert soft > 1.3 * passive, (soft, passive)


def test_full_lqr_leans_against_a_steady_turn() -> None:
    """The steady 0.4 g turn on a flat road: the full-vehicle LQR with the body's
    disturbances in its model (the default) estimates the turn's roll moment and rolls
    the car less than the passive car; without them (``body_disturbance = 0``) its filter
    takes the roll for a tilted road and the loop rolls the car further than passive."""
    passive = roll_per_g_in_a_steady_turn("passive")
    leaning = roll_per_g_in_a_steady_turn({"name": "full_lqr"})
    plain = roll_per_g_in_a_steady_turn({"name": "full_lqr", "body_disturbance": 0.0})
    # measured: passive 3.38 deg/g, full_lqr 0.60, without the disturbances 22.6
    assert leaning < 0.5 * passive, (leaning, passive)
    assert plain > 2.0 * passive, (plain, passive)
