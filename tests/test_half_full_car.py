"""The half car and the full car against independent oracles: two quarter cars where
the body decouples, an independent assembly of the linear full car's mass, damping and
stiffness matrices, the quasi-static pitch and roll of the closed forms under steady
braking and cornering, and the symmetry of a symmetric car."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.simulator import build_model
from pneumatic_suspension.vehicles import compiled as vehicle

FLAT = {"type": "zero"}


def body(model: str, **vehicle_fields: Any) -> dict[str, Any]:
    return {"model": model, **vehicle_fields}


def scenario(vehicle_table: dict[str, Any], **fields: Any) -> ps.Scenario:
    data: dict[str, Any] = {"vehicle": vehicle_table, "road": FLAT, **fields}
    data.setdefault("simulation", {"duration": 2.0, "dt": 1.0e-4})
    return ps.load_scenario(data)


@pytest.mark.parametrize("controller", ["passive", "skyhook"])
def test_the_decoupled_half_car_is_two_quarter_cars(controller: str) -> None:
    """With I_yy = m a b (the paper car's), no pitch-centre offset and equal corners,
    each corner of the half car moves as a quarter car of mass m b / L (front) and
    m a / L (rear): here the paper's 550 kg quarter car, the per-corner controller
    designed for the corner's share (550 kg) as the quarter car's is for its 550 kg."""
    half = body("half_car", preset="paper_car", pitch_centre_height=0.5)
    start = {"z_s": 0.03, "z_s_dot": 0.1}
    hc = ps.simulate(scenario(half, initial_state=start, controller=controller))
    v = hc.scenario.vehicle
    assert v.sprung_mass * v.cg_to_rear / v.wheelbase == 550.0
    qc = ps.simulate(ps.load_scenario({"road": FLAT, "initial_state": start,
                                       "controller": controller,
                                       "simulation": {"duration": 2.0, "dt": 1.0e-4}}))  # fmt: skip
    for corner in ("front", "rear"):
        for name in ("z_s", "z_u", "p_as", "z_s_ddot", "u", "RSD", "RTF"):
            ours, ref = hc[f"{corner}.{name}"], qc[name]
            scale = max(float(np.max(np.abs(ref))), 1e-12)
            np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9 * scale, err_msg=name)
    # the body does not pitch: both corners the same
    np.testing.assert_allclose(hc["pitch"], 0.0, atol=1e-12)
    assert np.max(np.abs(hc["front.z_s"])) > 0.01


def test_the_paper_car_in_heave_is_four_quarter_cars() -> None:
    full = body("full_car", preset="paper_car", pitch_centre_height=0.5, roll_centre_height=0.5)
    start = {"z_s": 0.03}
    fc = ps.simulate(scenario(full, initial_state=start, controller="skyhook"))
    qc = ps.simulate(ps.load_scenario({"road": FLAT, "initial_state": start,
                                       "controller": "skyhook",
                                       "simulation": {"duration": 2.0, "dt": 1.0e-4}}))  # fmt: skip
    for corner in ("FL", "FR", "RL", "RR"):
        for name in ("z_s", "z_u", "p_as", "u"):
            ref = qc[name]
            np.testing.assert_allclose(fc[f"{corner}.{name}"], ref, rtol=0,
                                       atol=1e-9 * np.max(np.abs(ref)), err_msg=name)  # fmt: skip


def test_a_symmetric_car_braking_does_not_roll() -> None:
    """Braking on a flat road: left and right to the bit, no roll, and the nose dives
    (pitch > 0), the front tyres loaded (RTF < 0), the rear unloaded."""
    sc = scenario(body("full_car"), manoeuvres=[{"type": "braking", "deceleration": 5.0,
                                                 "start_time": 0.2, "hold": 1.0}])  # fmt: skip
    r = ps.simulate(sc)
    assert np.max(np.abs(r["roll"])) == 0.0
    for name in ("z_s", "z_u", "p_as", "RTF"):
        np.testing.assert_array_equal(r[f"FL.{name}"], r[f"FR.{name}"])
        np.testing.assert_array_equal(r[f"RL.{name}"], r[f"RR.{name}"])
    i = int(np.searchsorted(r.t, 1.0))
    assert r["pitch"][i] > 0.01 and r["FL.RTF"][i] < 0.0 < r["RL.RTF"][i]


# -- the linear full car against M, C, K assembled independently -------------------------


def mck(v: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K of q = [z, theta, phi, z_u FL, FR, RL, RR] from the energies, and the
    road's stiffness / damping columns (the tyres), written here from the equations of
    motion (reference note section 1), not from the package's code."""
    a, b = v.cg_to_front, v.cg_to_rear
    tf, tr = v.track_front / 2, v.track_rear / 2
    places = [(a, tf, v.front), (a, -tf, v.front), (-b, tr, v.rear), (-b, -tr, v.rear)]
    n = 7
    m = np.diag([v.sprung_mass, v.pitch_inertia, v.roll_inertia,
                 *(ax.unsprung_mass for _, _, ax in places)])  # fmt: skip
    k = np.zeros((n, n))
    c = np.zeros((n, n))
    kr = np.zeros((n, 4))
    cr = np.zeros((n, 4))
    for i, (x, y, ax) in enumerate(places):
        # deflection d_i = z - x theta + y phi - z_u,i: the spring and damper on it
        g = np.zeros(n)
        g[0], g[1], g[2], g[3 + i] = 1.0, -x, y, -1.0
        k += (ax.spring_stiffness + ax.bellow_stiffness) * np.outer(g, g)
        c += ax.damper_coefficient * np.outer(g, g)
        # the tyre between z_u,i and the road
        k[3 + i, 3 + i] += ax.tire_stiffness
        c[3 + i, 3 + i] += ax.tire_damping
        kr[3 + i, i] = ax.tire_stiffness
        cr[3 + i, i] = ax.tire_damping
    for kar, t, left, right in ((v.front.anti_roll_stiffness, v.track_front, 0, 1),
                                (v.rear.anti_roll_stiffness, v.track_rear, 2, 3)):  # fmt: skip
        g = np.zeros(n)
        g[2], g[3 + left], g[3 + right] = 1.0, -1.0 / t, 1.0 / t  # phi - (z_uL - z_uR)/t
        k += kar * np.outer(g, g)
    # the weight's moment once the CG has moved with the rotation
    k[1, 1] -= v.sprung_mass * v.gravity * (v.cg_height - v.pitch_centre_height)
    k[2, 2] -= v.sprung_mass * v.gravity * (v.cg_height - v.roll_centre_height)
    return m, c, k, kr, cr


def our_linear_full_car(sc: ps.Scenario) -> np.ndarray:
    """A of the package's compiled full car at rest by central differences (7 DOF: the
    ideal actuator's pressures are constants at rest and are dropped)."""
    model = build_model(sc)
    x0 = np.zeros(18)
    pos = [0, 2, 4, 6, 9, 12, 15]  # z, theta, phi, z_u of each corner
    vel = [1, 3, 5, 7, 10, 13, 16]
    idx = pos + vel
    a = np.zeros((14, 14))
    for j, col in enumerate(idx):
        h = 1e-6
        e = np.zeros(18)
        e[col] = h
        f = (vehicle.dynamics(0.0, x0 + e, np.zeros(4), model)
             - vehicle.dynamics(0.0, x0 - e, np.zeros(4), model)) / (2 * h)  # fmt: skip
        a[:, j] = f[idx]
    return a


@pytest.mark.parametrize("preset", ["passenger_car", "paper_car"])
def test_the_linear_full_car_is_the_independent_assembly(preset: str) -> None:
    sc = scenario(body("full_car", preset=preset))
    v = sc.vehicle
    m, c, k, _, _ = mck(v)
    minv = np.linalg.inv(m)
    ref = np.block([[np.zeros((7, 7)), np.eye(7)], [-minv @ k, -minv @ c]])
    ours = our_linear_full_car(sc)
    np.testing.assert_allclose(ours, ref, rtol=1e-6, atol=1e-6 * np.max(np.abs(ref)))
    ev_ours = np.sort_complex(np.linalg.eigvals(ours))
    ev_ref = np.sort_complex(np.linalg.eigvals(ref))
    np.testing.assert_allclose(ev_ours, ev_ref, rtol=1e-6)


def test_the_passenger_cars_modes_are_a_cars() -> None:
    """Undamped modes of the passenger car: body modes about 1-1.5 Hz, wheel hop about
    11 Hz (the note's Set A: heave 1.00, pitch 1.27, roll 1.46, hop 11.1 / 11.7 Hz on
    springs alone, without anti-roll bars and gravity terms)."""
    sc = scenario(body("full_car", cg_height=0.0, front={"anti_roll_stiffness": 0.0},
                       rear={"anti_roll_stiffness": 0.0}))  # fmt: skip
    m, _, k, _, _ = mck(sc.vehicle)
    f = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.inv(m) @ k).real)) / (2 * math.pi)
    np.testing.assert_allclose(f[:3], [1.00, 1.27, 1.46], atol=0.01)
    np.testing.assert_allclose(f[3:], [11.13, 11.13, 11.74, 11.74], atol=0.02)


def test_the_road_columns_are_the_tyres() -> None:
    """A bump under one wheel: the package's plant (python-control, the road an input)
    and the assembly give the same transfer function to the body's heave acceleration."""
    control = pytest.importorskip("control")
    from pneumatic_suspension.adapters import python_control as pc

    sc = scenario(body("full_car"))
    plant = pc.plant_system(sc, disturbances=False)
    eq = pc.Equilibrium(
        states=np.zeros(plant.nstates), inputs=np.zeros(plant.ninputs), t=0.0,
        state_names=tuple(plant.state_labels), valve_voltage=0.0, residual=0.0,
        dead_band=0.0, n_plant=plant.nstates,
    )  # fmt: skip
    lin = pc.linearize(plant, eq)
    fl = [lin.input_labels.index("FL_z_r"), lin.input_labels.index("FL_z_r_dot")]
    out = lin.output_labels.index("heave_ddot")
    m, c, k, kr, cr = mck(sc.vehicle)
    for f in (0.5, 1.3, 4.0, 11.0):
        w = 2 * math.pi * f
        s = 1j * w
        g = control.evalfr(lin, s)
        ours = g[out, fl[0]] + s * g[out, fl[1]]
        q = np.linalg.solve(-(w**2) * m + s * c + k, (kr + s * cr)[:, 0])
        ref = -(w**2) * q[0]
        assert abs(ours - ref) <= 1e-6 * abs(ref), f


# -- quasi-static pitch and roll -------------------------------------------------------


def series(k: float, kt: float) -> float:
    return k * kt / (k + kt)


def test_steady_braking_pitches_the_closed_form() -> None:
    """theta = m h a_x / (K_theta - 2 (a k_f - b k_r)^2/(k_f + k_r) - m g h) with each
    corner's spring in series with its tyre (heave and pitch coupled when k_f a != k_r b;
    the weight's moment softens it)."""
    decel = 4.0
    sc = scenario(body("full_car"), simulation={"duration": 8.0, "dt": 2.0e-4},
                  metrics={"steady_start": 5.0},
                  manoeuvres=[{"type": "braking", "deceleration": decel, "start_time": 0.0,
                               "onset": 1.0, "hold": 20.0}])  # fmt: skip
    r = ps.simulate(sc, record_every=50)
    v = sc.vehicle
    a, b, h, m = v.cg_to_front, v.cg_to_rear, v.cg_height, v.sprung_mass
    kf = series(v.front.spring_stiffness, v.front.tire_stiffness)
    kr = series(v.rear.spring_stiffness, v.rear.tire_stiffness)
    k_theta = 2 * (kf * a**2 + kr * b**2) - 2 * (a * kf - b * kr) ** 2 / (kf + kr)
    expected = m * h * decel / (k_theta - m * v.gravity * h)
    assert r["pitch"][-1] == pytest.approx(expected, rel=2e-3)
    # and the per-g figure (deg/g) of the steady window is the same closed form (over the
    # whole run it has the onset's overshoot in it)
    per_g = r.online_metrics["steady"]["pitch_per_g"]
    assert r.online_metrics["full"]["pitch_per_g"] > per_g
    assert per_g == pytest.approx(math.degrees(expected) / (decel / v.gravity), rel=5e-3)


def test_steady_cornering_rolls_the_closed_form() -> None:
    """phi = m h_r a_y / (sum_axles K_axle - m g h_r), each axle's roll stiffness its
    springs and anti-roll bar in series with its tyres."""
    ay = 3.0
    sc = scenario(body("full_car"), simulation={"duration": 6.0, "dt": 2.0e-4},
                  metrics={"steady_start": 4.0},
                  manoeuvres=[{"type": "steady_cornering", "lateral_acceleration": ay,
                               "onset": 1.0}])  # fmt: skip
    r = ps.simulate(sc, record_every=50)
    v = sc.vehicle
    m, h = v.sprung_mass, v.cg_height
    total = 0.0
    for ax, t in ((v.front, v.track_front), (v.rear, v.track_rear)):
        suspension = ax.spring_stiffness * t**2 / 2 + ax.anti_roll_stiffness
        tyres = ax.tire_stiffness * t**2 / 2
        total += suspension * tyres / (suspension + tyres)
    expected = m * h * ay / (total - m * v.gravity * h)
    assert r["roll"][-1] == pytest.approx(expected, rel=2e-3)
    assert r["roll"][-1] > 0.0  # a left turn lifts the left side
    assert r.online_metrics["steady"]["roll_per_g"] == pytest.approx(
        math.degrees(expected) / (ay / v.gravity), rel=5e-3
    )


# -- controllers and the contract on the full car ---------------------------------------


@pytest.mark.parametrize("name", ["skyhook", "saturation_aware", "lqr"])
def test_per_corner_controllers_on_the_full_car(name: str) -> None:
    sc = scenario(body("full_car"), initial_state={"z_s": 0.01},
                  actuator={"model": "valve", "voltage_limit": 10.0},
                  simulation={"duration": 1.0, "dt": 1.0e-4})  # fmt: skip
    ps.check_controller(name, scenario=sc)
    r = ps.simulate(sc, controller=name)
    assert r.completed, r.message
    assert math.isfinite(r.online_metrics["full"]["vtv"])
    # the front corners carry more load: their valves are charged higher
    assert r["FL.p_abs"][0] > r["RL.p_abs"][0] > 1.5e5


def test_each_corner_is_charged_for_its_load() -> None:
    sc = scenario(body("full_car"), actuator={"model": "valve"})
    v = sc.vehicle
    loads = v.corner_masses()
    model = build_model(sc)
    for i, act in enumerate(model.actuators):
        area = (v.front if i < 2 else v.rear).effective_area
        assert act.static_pressure == pytest.approx(1.01325e5 + loads[i] * v.gravity / area)
    with pytest.raises(ps.ScenarioError, match="supply_pressure"):
        scenario(body("full_car"), actuator={"model": "valve", "supply_pressure": 4.0e5})


def two_track(left: np.ndarray, right: np.ndarray, speed: float = 20.0) -> dict[str, Any]:
    """A measured road of two tracks over distance (m), heights in m."""
    from pneumatic_suspension.roads import ProfileRoad

    x = np.arange(left.size) * 0.05
    return ProfileRoad.from_arrays(x, axis="distance", speed=speed, left=left,
                                   right=right).model_dump()  # fmt: skip


def rough(seed: int, n: int = 1200) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.standard_normal(n)) * 1e-3
    return z - np.linspace(z[0], z[-1], n)


def test_a_symmetric_road_rolls_no_car_an_antisymmetric_one_heaves_none() -> None:
    """Both tracks the same: no roll, to the bit. One the other's negative: no heave and
    no pitch (the passive car on the paper's actuator is linear there: no lift-off, the
    chamber closed at its charge)."""
    z = rough(1)
    sim = {"duration": 2.5, "dt": 1.0e-4}
    same = ps.simulate(scenario(body("full_car"), road=two_track(z, z), simulation=sim))
    assert np.max(np.abs(same["heave"])) > 1e-3
    assert np.max(np.abs(same["roll"])) == 0.0
    np.testing.assert_array_equal(same["FL.z_u"], same["FR.z_u"])
    anti = ps.simulate(scenario(body("full_car"), road=two_track(z, -z), simulation=sim))
    assert np.max(np.abs(anti["roll"])) > 1e-4
    assert np.max(np.abs(anti["heave"])) <= 1e-15
    assert np.max(np.abs(anti["pitch"])) <= 1e-15
    np.testing.assert_array_equal(anti["FL.z_u"], -anti["FR.z_u"])


def test_a_multi_axle_car_needs_a_road_with_a_speed() -> None:
    with pytest.raises(ps.ScenarioError, match="road.speed"):
        ps.load_scenario({"vehicle": {"model": "half_car"}})  # the paper's sine, no speed
