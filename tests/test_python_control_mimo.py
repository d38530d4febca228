"""The python-control adapter on the half and the full car (MIMO, named signals) against
an independent oracle: the linear car's mass, damping and stiffness matrices assembled
here from the equations of motion (the body at its corners, the tyres, the anti-roll
bars, the weight's moment), the ideal valve's pressure integrator written from eq. 8
at rest, and the passive car's transfer functions from the road under each wheel and
from each valve evaluated from both."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps

control = pytest.importorskip("control")

from pneumatic_suspension.adapters import python_control as pc  # noqa: E402


def full_car(**vehicle: Any) -> ps.Scenario:
    return ps.load_scenario({"vehicle": {"model": "full_car", **vehicle}, "road": {"type": "zero"}})


def assembly(v: Any) -> dict[str, Any]:
    """M, C, K of q = [z, theta, phi, z_u FL, FR, RL, RR], the road's columns (the
    tyres' stiffness and damping) and each valve's force direction and integrator gain
    (eq. 8 at rest, P = 0: ``p' = n R T k_v u / (A h0)``, the force ``A p`` along the
    corner's deflection), from the equations in the rigid-body docstring, not the code."""
    a, b = v.cg_to_front, v.cg_to_rear
    tf, tr = v.track_front / 2, v.track_rear / 2
    places = [(a, tf, v.front), (a, -tf, v.front), (-b, tr, v.rear), (-b, -tr, v.rear)]
    m = np.diag([v.sprung_mass, v.pitch_inertia, v.roll_inertia,
                 *(ax.unsprung_mass for *_, ax in places)])  # fmt: skip
    k, c = np.zeros((7, 7)), np.zeros((7, 7))
    kr, cr, valve = np.zeros((7, 4)), np.zeros((7, 4)), np.zeros((7, 4))
    for i, (x, y, ax) in enumerate(places):
        g = np.zeros(7)
        g[[0, 1, 2, 3 + i]] = 1.0, -x, y, -1.0  # d_i = z - x theta + y phi - z_u,i
        k += (ax.spring_stiffness + ax.bellow_stiffness) * np.outer(g, g)
        c += ax.damper_coefficient * np.outer(g, g)
        k[3 + i, 3 + i] += ax.tire_stiffness
        c[3 + i, 3 + i] += ax.tire_damping
        kr[3 + i, i], cr[3 + i, i] = ax.tire_stiffness, ax.tire_damping
        gain = (
            v.polytropic_index
            * v.gas_constant
            * v.gas_temperature
            * ax.valve_gain
            / (ax.effective_area * ax.air_spring_height)
        )
        valve[:, i] = ax.effective_area * gain * g  # force A p per V s of valve
    for kar, t, left, right in ((v.front.anti_roll_stiffness, v.track_front, 0, 1),
                                (v.rear.anti_roll_stiffness, v.track_rear, 2, 3)):  # fmt: skip
        g = np.zeros(7)
        g[[2, 3 + left, 3 + right]] = 1.0, -1.0 / t, 1.0 / t
        k += kar * np.outer(g, g)
    k[1, 1] -= v.sprung_mass * v.gravity * (v.cg_height - v.pitch_centre_height)
    k[2, 2] -= v.sprung_mass * v.gravity * (v.cg_height - v.roll_centre_height)
    return {"m": m, "c": c, "k": k, "kr": kr, "cr": cr, "valve": valve, "places": places}


def oracle(asm: dict[str, Any], s: complex, force: np.ndarray) -> np.ndarray:
    return np.linalg.solve(s * s * asm["m"] + s * asm["c"] + asm["k"], force)


def test_the_mimo_system_names_its_signals() -> None:
    lin = pc.linear_vehicle(full_car())
    assert lin.input_labels == [
        *(f"{w}_{r}" for w in ("FL", "FR", "RL", "RR") for r in ("z_r", "z_r_dot")),
        "FL_u", "FR_u", "RL_u", "RR_u",
    ]  # fmt: skip
    assert lin.output_labels == [
        "heave_ddot", "pitch_ddot", "roll_ddot",
        *(f"{c}_{o}" for c in ("FL", "FR", "RL", "RR") for o in ("deflection", "F_t")),
    ]  # fmt: skip
    half_car = ps.load_scenario({"vehicle": {"model": "half_car"}, "road": {"type": "zero"}})
    half = pc.linear_vehicle(half_car, inputs=["commands"])
    assert half.input_labels == ["front_u", "rear_u"]
    assert half.output_labels[:2] == ["heave_ddot", "pitch_ddot"] and "roll_ddot" not in (
        half.output_labels
    )
    quarter = pc.linear_vehicle(ps.paper_scenario("passive"), inputs=["road"])
    assert quarter.input_labels == ["z_r", "z_r_dot"]
    assert quarter.output_labels == ["z_s_ddot", "deflection", "F_t"]
    with pytest.raises(ValueError, match="input 'FL_x' is not one of road, commands"):
        pc.linear_vehicle(full_car(), inputs=["FL_x"])
    with pytest.raises(ValueError, match="output 'yaw_ddot'"):
        pc.linear_vehicle(full_car(), outputs=["yaw_ddot"])


@pytest.mark.parametrize("preset", ["passenger_car", "paper_car"])
def test_road_and_valve_columns_are_the_assembly(preset: str) -> None:
    """Every road column (a height under one wheel, H_z_r + s H_z_r_dot) and every
    valve column to the body accelerations, each corner's travel and tyre load, at
    five frequencies across the body and wheel-hop modes: to 1e-6 relative."""
    sc = full_car(preset=preset)
    lin = pc.linear_vehicle(sc)
    asm = assembly(sc.vehicle)
    names = ("FL", "FR", "RL", "RR")
    for f in (0.3, 1.1, 2.5, 9.0, 14.0):
        s = 2j * math.pi * f
        g = control.evalfr(lin, s)
        for i, w in enumerate(names):
            road = oracle(asm, s, (asm["kr"] + s * asm["cr"])[:, i])
            valve = oracle(asm, s, asm["valve"][:, i] / s)
            for q, col in ((road, None), (valve, f"{w}_u")):
                if col is None:
                    j0, j1 = (
                        lin.input_labels.index(f"{w}_z_r"),
                        lin.input_labels.index(f"{w}_z_r_dot"),
                    )
                    ours = g[:, j0] + s * g[:, j1]
                else:
                    ours = g[:, lin.input_labels.index(col)]
                ref = {"heave_ddot": s * s * q[0], "pitch_ddot": s * s * q[1],
                       "roll_ddot": s * s * q[2]}  # fmt: skip
                for c, (x, y, ax) in enumerate(asm["places"]):
                    d = q[0] - x * q[1] + y * q[2] - q[3 + c]
                    ref[f"{names[c]}_deflection"] = d
                    # the dynamic tyre force, positive when it unloads: (k_t + s c_t)(z_u - z_r)
                    z_r = 1.0 if (col is None and c == i) else 0.0
                    ref[f"{names[c]}_F_t"] = (ax.tire_stiffness + s * ax.tire_damping) * (
                        q[3 + c] - z_r
                    )
                for o, value in ref.items():
                    ours_o = ours[lin.output_labels.index(o)]
                    scale = max(abs(value), 1e-9 * max(abs(v) for v in ref.values()))
                    assert abs(ours_o - value) <= 1e-6 * scale, (f, w, col, o, ours_o, value)


def test_a_track_from_the_adapter_is_the_delayed_sum_of_its_wheels() -> None:
    """``road_frequency_response`` with a track's wheels: the rear wheel's column delayed
    by wheelbase / speed; the assembly of the same two columns gives the same; the
    road under both tracks rolls the symmetric car by nothing."""
    sc = full_car()
    lin = pc.linear_vehicle(sc, inputs=["road"])
    asm = assembly(sc.vehicle)
    speed = 15.0
    delay = sc.vehicle.wheelbase / speed
    f = np.array([0.7, 1.5, 4.0, 11.0])
    left = pc.road_frequency_response(lin, f, outputs=["heave_ddot", "pitch_ddot", "roll_ddot"],
                                      wheels={"FL": 0.0, "RL": delay})  # fmt: skip
    h = np.asarray(left.complex).reshape(3, f.size)
    for k, fk in enumerate(f):
        s = 2j * math.pi * fk
        col = asm["kr"] + s * asm["cr"]
        q = oracle(asm, s, col[:, 0] + np.exp(-s * delay) * col[:, 2])
        np.testing.assert_allclose(h[:, k], s * s * q[:3], rtol=1e-6)
    both = pc.road_frequency_response(
        lin, f, outputs=["heave_ddot", "pitch_ddot", "roll_ddot"],
        wheels={"FL": 0.0, "FR": 0.0, "RL": delay, "RR": delay},
    )  # fmt: skip
    hb = np.asarray(both.complex).reshape(3, f.size)
    assert np.max(np.abs(hb[2])) <= 1e-9 * np.max(np.abs(hb[1]))
    assert np.min(np.abs(h[2])) > 1e-3 * np.max(np.abs(h[1]))  # one track does roll it


def test_the_closed_loop_of_a_whole_car_is_the_passive_one_only() -> None:
    sc = full_car()
    system, x0 = pc.closed_loop_system(sc, disturbances=False)
    assert system.input_labels == [f"{w}_{r}" for w in ("FL", "FR", "RL", "RR")
                                   for r in ("z_r", "z_r_dot")]  # fmt: skip
    assert system.output_labels[-4:] == ["FL_u", "FR_u", "RL_u", "RR_u"]
    eq = pc.equilibrium(sc, disturbances=False)
    assert eq.residual <= 1e-9 and np.all(eq.states == 0.0) and x0.shape == eq.states.shape
    with pytest.raises(pc.NoContinuousForm, match="'modal_skyhook' on the full_car"):
        pc.closed_loop_system(sc.replace(controller={"name": "modal_skyhook"}))
    with pytest.raises(ValueError, match="z_s = 0.01 is the quarter car's"):
        pc.equilibrium(sc, z_s=0.01)
