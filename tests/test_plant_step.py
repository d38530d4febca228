"""The vehicle's one stepping routine (``vehicles.compiled.advance``), its measurement
(``vehicles.compiled.measurement``) on the quarter car and the one status enumeration
(``status.Status``), against the closed loop and the right-hand side they must agree
with bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import scenario
from pneumatic_suspension import paper_scenario, simulate
from pneumatic_suspension.controllers import MEASUREMENTS
from pneumatic_suspension.controllers.interface import Y_ZS_DDOT, Y_ZU_DDOT
from pneumatic_suspension.simulator import build_model
from pneumatic_suspension.status import (
    CONTROLLER,
    INTERRUPTED,
    NON_FINITE,
    OK,
    PRESSURE,
    VOLUME,
    Status,
    describe,
)
from pneumatic_suspension.vehicles.compiled import (
    advance,
    dynamics,
    exogenous_at,
    measurement,
)
from pneumatic_suspension.vehicles.quarter_car import CHANNELS, N_STATES, STATES

STATE_NAMES = tuple(s.name for s in STATES)
N_MEASUREMENTS = len(CHANNELS)
U0 = np.zeros(1)  # the one corner's command (V)

# the wheel follows a 0.5 m step, the body lags: the bellow is crushed at ~0.09 s
CRUSH = scenario(
    road={"type": "step", "height": 0.5, "start_time": 0.05, "rise_time": 0.05},
    initial_state={"z_s": 0.0, "p_as": 0.0},
)


def _scratch() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.empty((4, N_STATES)), np.empty(N_STATES), np.empty((1, 2))


def exogenous(t: float, model: object) -> tuple:
    """The quarter car's exogenous inputs at t on its own road."""
    return exogenous_at(model, t, np.empty((1, 2)))


def test_measurement_is_the_state_and_the_accelerations_of_the_rhs() -> None:
    sc = paper_scenario("passive")  # sine road, mass variation and both disturbances
    model = build_model(sc)
    assert MEASUREMENTS[:N_STATES] == STATE_NAMES and N_MEASUREMENTS == 8
    assert tuple(ch.name for ch in CHANNELS) == MEASUREMENTS
    assert (MEASUREMENTS[Y_ZU_DDOT], MEASUREMENTS[Y_ZS_DDOT]) == ("z_u_ddot", "z_s_ddot")
    rng = np.random.default_rng(3)
    for t in (0.0, 0.37, 1.91):
        x = np.array([0.03, -0.2, 0.004, 0.5, 2.0e4]) * rng.uniform(0.5, 1.5, N_STATES)
        y = np.full(N_MEASUREMENTS, np.nan)
        measurement(model, t, x, y)
        dx = dynamics(t, x, 0.0, model)
        assert np.array_equal(y[:N_STATES], x)
        assert y[Y_ZS_DDOT] == dx[1] and y[Y_ZU_DDOT] == dx[3]
        assert y[7] == x[0] - x[2] and MEASUREMENTS[7] == "deflection"
        assert dx[1] != 0.0 and dx[3] != 0.0 and dx[1] != dx[3]


def test_advance_is_the_closed_loop_plant_bit_for_bit() -> None:
    sc = paper_scenario("passive", simulation__duration=0.05)
    res = simulate(sc, record_every=1)
    model = build_model(sc)
    dt = sc.simulation.dt
    n = res.t.size - 1
    k, xs, w = _scratch()
    x = sc.initial_state.as_array()
    status, done, exo = advance(model, x, U0, 0, dt, n, exogenous(0.0, model), k, xs, w)
    assert (status, done) == (OK, n)
    ours = np.array([res.signals[name][-1] for name in STATE_NAMES])
    assert np.array_equal(x, ours)
    assert exo == exogenous(n * dt, model)
    # the same steps split in two calls, the second starting at step index 3
    x2 = sc.initial_state.as_array()
    _, d1, exo3 = advance(model, x2, U0, 0, dt, 3, exogenous(0.0, model), k, xs, w)
    _, d2, _ = advance(model, x2, U0, 3, dt, n - 3, exo3, k, xs, w)
    assert d1 + d2 == n and np.array_equal(x2, x)
    # zero steps: nothing moves, the exogenous inputs are the ones given
    x3 = x.copy()
    assert advance(model, x3, np.array([5.0]), n, dt, 0, exo, k, xs, w) == (OK, 0, exo)
    assert np.array_equal(x3, x)


def test_advance_stops_on_a_closed_volume_where_the_simulator_does() -> None:
    model = build_model(CRUSH)
    dt = CRUSH.simulation.dt
    n = round(1.0 / dt)
    k, xs, w = _scratch()
    x = CRUSH.initial_state.as_array()
    status, done, _ = advance(model, x, U0, 0, dt, n, exogenous(0.0, model), k, xs, w)
    assert status == VOLUME and 0 < done < n
    assert CRUSH.plant.air_spring_height + x[0] - x[2] <= 0.0
    res = simulate(CRUSH, duration=1.0, on_error="return")
    assert res.status == Status.VOLUME.label == "volume"
    assert res.stop_time == done * dt


def test_advance_stops_on_a_non_finite_state() -> None:
    sc = paper_scenario("passive")
    model = build_model(sc)
    k, xs, w = _scratch()
    x = sc.initial_state.as_array()
    exo = exogenous(0.0, model)
    assert advance(model, x, np.array([math.nan]), 0, sc.simulation.dt, 10, exo, k, xs, w)[:2] == (
        NON_FINITE,
        1,
    )
    assert math.isnan(x[4])


def test_one_status_enumeration() -> None:
    assert [int(s) for s in Status] == [OK, NON_FINITE, VOLUME, INTERRUPTED, PRESSURE, CONTROLLER]
    assert [s.label for s in Status] == [
        "ok", "non_finite", "volume", "interrupted", "pressure", "controller"
    ]  # fmt: skip
    assert describe(VOLUME) == ("volume", Status.VOLUME.message)
    assert "eq. 6" in Status.VOLUME.message
    assert describe(NON_FINITE)[0] == "non_finite"
    messages = {1: "ppf: e1 crossed the bound"}
    assert describe(CONTROLLER + 1, messages) == ("ppf", "ppf: e1 crossed the bound")
    assert describe(CONTROLLER + 2, messages) == (
        "controller_2",
        "controller status 2 (not one of its status_messages)",
    )
    with pytest.raises(ValueError):
        describe(7)
