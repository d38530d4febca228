"""check-design: Gamma of eq. 56, the start-up demand and the funnel's feasibility."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from pneumatic_suspension import design_check
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.scenario import Scenario, load_scenario, paper_scenario
from pneumatic_suspension.simulator import build_model, initial_measurement

ROOT = Path(__file__).resolve().parents[1]


def test_gamma_matrix_entries_as_eq_56() -> None:
    k1, k2, k3, w0, xi = 3.0, 4.0, 5.0, 2.0, 7.0
    c = (0.1, 0.2, 0.3, 0.4, 0.5)
    g = design_check.gamma_matrix(k1, k2, k3, w0, xi, c)
    w = [c[0] + k2 * w0, c[1], c[2], (k1 * k2 + c[3] + 1) * w0, c[4] + k3 * w0**2, w0**3]
    want = np.array([
        [k1, 0, 0, 0, 0, 0, 0],
        [0, k2 - 0.5, 0, -w[0] / 2, -w[1] / 2, 0, 0],
        [0, 0, k3, -w[2] / 2, -w[3] / 2, -w[4] / 2, -w[5] / 2],
        [0, -w[0] / 2, -w[2] / 2, xi, 0, 0, 0],
        [0, -w[1] / 2, -w[3] / 2, 0, xi, 0, 0],
        [0, 0, -w[4] / 2, 0, 0, xi, 0],
        [0, 0, -w[5] / 2, 0, 0, 0, xi],
    ])  # fmt: skip
    np.testing.assert_array_equal(g, want)
    # small couplings: positive definite; large ones: not
    assert np.linalg.eigvalsh(design_check.gamma_matrix(1, 1, 1, 0.01, 10, (0,) * 5))[0] > 0
    assert np.linalg.eigvalsh(g)[0] < 0


def test_the_paper_design_against_its_own_condition() -> None:
    sc = paper_scenario("proposed")
    r = design_check.check_design(sc)
    s = r["stability"]
    w0, m, kappa = 150.0, 550.0, 1.4
    h_min = 0.18 - 0.04
    assert s["lipschitz"]["c1"] == pytest.approx(16000.0 / m, rel=1e-14)
    assert s["lipschitz"]["c2"] == pytest.approx(2300.0 * w0 / m, rel=1e-14)
    assert s["lipschitz"]["c5"] == pytest.approx(kappa * 1.0 * w0**2 / h_min, rel=1e-14)
    p = solve_continuous_lyapunov(design_check.ESO_A.T, -np.eye(4))
    np.testing.assert_allclose(design_check.ESO_A.T @ p + p @ design_check.ESO_A, -np.eye(4),
                               atol=1e-12)  # fmt: skip
    assert s["phi"]["phi1"] == pytest.approx(np.linalg.norm(p[:, 1]), rel=1e-12)
    g = np.array(s["gamma"])
    assert s["lambda_min"] == pytest.approx(np.linalg.eigvalsh(g)[0], rel=1e-12)
    # the z3-eps6 minor alone: k3 Xi < w0^6/4 by twelve orders of magnitude
    assert s["minor_z3_eps6"] == pytest.approx(5.0 * s["Xi"] - w0**6 / 4, rel=1e-12)
    assert not s["holds"] and not r["ok"]
    # no valve limit in the paper: |u|_max is the start-up demand
    assert s["bounds"]["u_max"] == pytest.approx(abs(r["startup"]["u0"]))
    assert r["funnel"]["on"] and r["funnel"]["inside"] and r["funnel"]["feasible"]


def test_startup_demand_is_the_step_at_t0_without_a_limit() -> None:
    sc = paper_scenario("eso_backstepping").with_updates({"actuator.voltage_limit": 10.0})
    u0 = design_check.startup_demand(sc)
    free = sc.with_updates({"actuator.voltage_limit": None})
    model = build_model(free)
    ctrl = compile_controller(free, initial_measurement(free, model)).compiled[0]
    diag = np.zeros(len(ctrl.diagnostic_names))
    u, _ = ctrl.step(0.0, ctrl.mask(initial_measurement(free, model)),
                     ctrl.initial_state.copy(), ctrl.params, 1e-4, diag)  # fmt: skip
    assert u0 == u and abs(u0) > 100.0
    r = design_check.check_design(sc)
    assert not r["startup"]["within_limit"] and not r["funnel"]["feasible"]


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pneumatic_suspension.cli", "check-design", *args],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip


def test_check_design_command() -> None:
    p = _cli("examples/scenarios/paper.toml")
    assert p.returncode == 1, p.stderr
    assert "Gamma > 0: FAILS" in p.stdout and "u(0) = -1141" in p.stdout
    p = _cli("examples/scenarios/paper.toml", "--json", "--velocity-bound", "0.5")
    assert p.returncode == 1
    data = json.loads(p.stdout)
    assert data["stability"]["bounds"]["relative_velocity"] == 0.5 and data["ok"] is False
    p = _cli("examples/scenarios/iso_c_baselines.toml")
    assert p.returncode == 2 and "funnel controllers" in p.stderr and not p.stdout
    p = _cli("examples/scenarios/paper.toml", "--deflection-bound", "0.5")
    assert p.returncode == 2 and "--deflection-bound 0.5" in p.stderr
    assert "Traceback" not in p.stderr
    p = _cli("examples/scenarios/paper.toml", "--velocity-bound", "-1")
    assert p.returncode == 2 and "--velocity-bound" in p.stderr and not p.stdout


def test_a_bound_out_of_range_is_refused() -> None:
    sc = load_scenario(ROOT / "examples" / "scenarios" / "paper.toml")
    with pytest.raises(ValueError, match="--x5-bound"):
        design_check.check_design(sc, x5_bound=-1.0)


def test_check_design_of_the_saturation_aware_controller() -> None:
    """No eq. 56 condition (measured states): the start-up and the funnel's rate against
    the valve's jerk authority g u_max, phi_max = (share g u_max / (rho_0 - rho_inf))^(1/3)."""
    p = _cli("examples/scenarios/real_valve_saturation_aware.toml", "--json")
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)
    f = data["funnel"]
    g = 1.4 * 287.5 * 293.15 * 2.0e-3 / (550.0 * 0.18)
    assert f["jerk_authority"] == pytest.approx(10.0 * g, rel=1e-9)
    width = f["rho_0"] - f["rho_inf"]
    assert f["phi_limit"] == pytest.approx((0.5 * 10.0 * g / width) ** (1 / 3), rel=1e-9)
    assert f["phi_used"] == min(f["phi"], f["phi_limit"])
    assert data["startup"]["within_limit"] and data["ok"]
    text = _cli("examples/scenarios/real_valve_saturation_aware.toml").stdout
    assert "compensated errors" in text and "design: ok" in text
    p = _cli("examples/scenarios/real_valve_saturation_aware.toml", "--velocity-bound", "-1")
    assert p.returncode == 2 and "--velocity-bound" in p.stderr and not p.stdout


# -- per corner: the half and the full car ------------------------------------------------


def _body_car(model: str, controller: str | dict[str, Any], **fields: Any) -> Scenario:
    return load_scenario({
        "vehicle": {"model": model},
        "road": {"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 1},
        "controller": controller,
        "simulation": {"duration": 1.0, "dt": 1.0e-4},
        **fields,
    })  # fmt: skip


def test_check_design_runs_at_each_corner_of_the_full_car() -> None:
    """saturation_aware at each corner of the full car on real valves: a report per
    corner, each from that corner's nominal quarter car (its jerk authority g u_max with
    the corner's share of the mass: front m b / 2L, rear m a / 2L)."""
    valve = {"model": "valve", "voltage_limit": 10.0, "supply_pressure": 1.0e6}
    sc = _body_car("full_car", "saturation_aware", actuator=valve)
    r = design_check.check_design(sc)
    v = sc.vehicle
    assert [c["corner"] for c in r["corners"]] == ["FL", "FR", "RL", "RR"]
    assert r["vehicle"] == "full_car" and r["ok"] == all(c["ok"] for c in r["corners"])
    m, a, b = v.sprung_mass, v.cg_to_front, v.cg_to_rear
    for c, share in zip(r["corners"], (b, b, a, a), strict=True):
        axle = v.front if c["corner"].startswith("F") else v.rear
        mass = m * share / (2 * (a + b))
        g = 1.4 * 287.5 * 293.15 * axle.valve_gain / (mass * axle.air_spring_height)
        assert c["funnel"]["jerk_authority"] == pytest.approx(10.0 * g, rel=1e-9)
        assert c["startup"]["u0"] == 0.0  # at rest
    # the front corners carry more: less jerk authority than the rear
    assert r["corners"][0]["funnel"]["jerk_authority"] < r["corners"][2]["funnel"]["jerk_authority"]
    text = design_check.format_check(r)
    assert text.splitlines()[0].startswith("check-design") and "full_car" in text.splitlines()[0]
    for name in ("FL", "FR", "RL", "RR"):
        assert f"corner {name}\n" in text and f"corner {name}: ok" in text
    assert "summary" in text and text.splitlines()[-1] == "design: ok"


def test_the_report_says_the_funnel_is_off_where_saturation_aware_runs_without_it() -> None:
    """On a car with several corners saturation_aware runs no funnel unless
    ``funnel_on_several_corners``: the report says so (text and summary), and prints
    the funnel's rate check only where the funnel runs (the quarter car keeps it)."""
    off = design_check.check_design(_body_car("full_car", "saturation_aware"))
    assert [c["funnel"]["on"] for c in off["corners"]] == [False] * 4
    text = design_check.format_check(off)
    assert text.count("funnel: off") == 4 and "jerk authority" not in text
    summary = text.splitlines()[text.splitlines().index("summary") + 2 :]
    assert all(line.split()[4] == "off" for line in summary[:4])
    keep = {"name": "saturation_aware", "funnel_on_several_corners": True}
    on = design_check.check_design(_body_car("full_car", keep))
    assert [c["funnel"]["on"] for c in on["corners"]] == [True] * 4
    text = design_check.format_check(on)
    assert "funnel: off" not in text and text.count("jerk authority") == 4
    quarter = design_check.check_design(
        load_scenario({"controller": "saturation_aware", "simulation": {"duration": 1.0}})
    )
    assert quarter["funnel"]["on"] is True


def test_check_design_gamma_per_corner_of_the_half_car() -> None:
    """eso_backstepping at each corner of the half car: eq. 56's Lipschitz constants from
    that corner's quarter car (c1 = k_s / m_i, the rattle space its bound), the start-up
    demand each corner's, e1(0) the body's initial height above it."""
    sc = _body_car("half_car", "eso_backstepping", initial_state={"z_s": 0.01},
                   actuator={"voltage_limit": 10.0})  # fmt: skip
    r = design_check.check_design(sc)
    v = sc.vehicle
    m, a, b = v.sprung_mass, v.cg_to_front, v.cg_to_rear
    front, rear = r["corners"]
    assert front["stability"]["lipschitz"]["c1"] == pytest.approx(
        v.front.spring_stiffness / (m * b / (a + b)), rel=1e-12
    )
    assert rear["stability"]["lipschitz"]["c1"] == pytest.approx(
        v.rear.spring_stiffness / (m * a / (a + b)), rel=1e-12
    )
    assert front["stability"]["bounds"]["deflection"] == v.front.rattle_space
    assert front["funnel"]["e1_0"] == pytest.approx(0.01) == rear["funnel"]["e1_0"]
    assert front["startup"]["u0"] != rear["startup"]["u0"]  # each corner's own law
    # the quarter car's own report is unchanged by the per-corner path: no corner table
    quarter = design_check.check_design(paper_scenario("eso_backstepping"))
    assert "corners" not in quarter and "corner" not in design_check.format_check(quarter)
    with pytest.raises(ValueError, match="corner front: --deflection-bound 0.5"):
        design_check.check_design(sc, deflection_bound=0.5)


def test_check_design_command_per_corner() -> None:
    p = _cli("examples/scenarios/full_car_iso_c.toml", "--json")
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)
    assert [c["corner"] for c in data["corners"]] == ["FL", "FR", "RL", "RR"] and data["ok"]
    p = _cli("examples/scenarios/full_car_iso_c.toml")
    assert "summary" in p.stdout and p.stdout.rstrip().endswith("design: ok")
