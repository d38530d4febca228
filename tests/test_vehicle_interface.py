"""A vehicle model of one's own, in one file with public imports only: a two-mass toy
with an air spring and an actuator under each mass, run through ``simulate``, a sweep
and the controller contract check, with a per-corner and a whole-vehicle controller.

The toy: two bodies ``a`` and ``b`` (mass m) on one road, each on a coil spring k, a
damper c and an air spring of area A (its chamber's polytropic law, eq. 8 of the paper,
the actuator's inflow), coupled to each other by a spring k_c::

    m z_i'' = A p_i - k (z_i - z_r) - c (z_i' - z_r') - k_c (z_i - z_j)
    p_i'    = n / (h0 + z_i - z_r) (inflow_i - p_c,i (z_i' - z_r'))

The oracle is the same equations written again below in numpy and integrated by scipy's
``solve_ivp`` (an independent path), and the symmetry of the two corners.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar, Literal, NamedTuple

import numpy as np
import pytest
from numba import njit
from pydantic import Field
from scipy.integrate import solve_ivp

import pneumatic_suspension as ps
from pneumatic_suspension.actuators import Column, CornerGas
from pneumatic_suspension.actuators import compiled as actuator
from pneumatic_suspension.controllers import VEHICLE_STEP_SIGNATURE
from pneumatic_suspension.sweeps import run_sweep
from pneumatic_suspension.vehicles import (
    CORNER_CHANNELS,
    ChannelSpec,
    CornerParameters,
    Equilibrium,
    MetricLayout,
    StateSpec,
    VehicleModel,
    Wheel,
)
from pneumatic_suspension.vehicles import compiled as vehicle

GAS_RT = 287.5 * 293.15
N_OWN = 6  # z_a, z_a_dot, p_a, z_b, z_b_dot, p_b


class ToyParams(NamedTuple):
    mass: float
    stiffness: float
    damping: float
    coupling: float
    area: float
    height: float
    kappa: float
    rattle: float


class ToyModel(NamedTuple):
    params: ToyParams
    roads: tuple[Any, ...]
    actuators: tuple[Any, ...]


class TwoMassToy(VehicleModel):
    """Two coupled bodies, each on its own air spring and actuator (module docstring)."""

    model: Literal["two_mass_toy"] = "two_mass_toy"
    mass: float = Field(300.0, gt=0.0, description="each body's mass (kg)")
    stiffness: float = Field(16000.0, ge=0.0, description="each coil spring (N/m)")
    damping: float = Field(1500.0, ge=0.0, description="each damper (N s/m)")
    coupling_stiffness: float = Field(5000.0, ge=0.0, description="between the bodies (N/m)")

    corners: ClassVar[tuple[str, ...]] = ("a", "b")
    output_columns: ClassVar[tuple[str, ...]] = ("RSD",)

    def vehicle_states(self) -> tuple[StateSpec, ...]:
        return tuple(
            StateSpec(f"{c}.{n}", u, f"{n} of body {c}")
            for c in self.corners
            for n, u in (("z_s", "m"), ("z_s_dot", "m/s"), ("p_as", "Pa"))
        )

    def channels(self) -> tuple[ChannelSpec, ...]:
        return tuple(
            ChannelSpec(f"{c}.{kind}", kind, spec.unit, i, spec.description)
            for i, c in enumerate(self.corners)
            for kind, spec in CORNER_CHANNELS.items()
        )

    def wheels(self, scenario: Any) -> tuple[Wheel, ...]:
        return (Wheel("a", 0.0, 0.0), Wheel("b", 0.0, 0.0))  # both on the one track

    def record_columns(self, actuator_config: Any) -> tuple[Column, ...]:
        own = [
            Column(f"{c}.{n}", u, f"{n} at {c}")
            for c in self.corners
            for n, u in (("z_s", "m"), ("z_s_ddot", "m/s^2"), ("p_as", "Pa"), ("u", "V"),
                         ("u_cmd", "V"), ("RSD", "-"))
        ]  # fmt: skip
        acts = [
            Column(f"{c}.{col.name}", col.unit, col.description)
            for c in self.corners
            for col in actuator_config.record_columns
        ]
        return (*own, *acts)

    def metric_layout(self) -> MetricLayout:
        return MetricLayout(
            accelerations=(("a.z_s_ddot", "wk"), ("b.z_s_ddot", "wk")),
            ratios=("a.RSD", "b.RSD"),
            commands=("a.u", "b.u"),
            settle=("a.z_s",),
            names=(
                ("rms_acc", "rms", 0),
                ("peak_acc", "peak", (0, 1)),
                ("rms_acc_weighted", "rms_paper", 0),
                ("rms_acc_wk", "rms_weighted", 0),
                ("vdv", "vdv", 0),
                ("max_abs_rsd", "max_abs", (0, 1)),
                ("rsd_within_limit", "within_limit", (0, 1)),
                ("rms_u", "rms_command", (0, 1)),
                ("max_abs_u", "max_abs_command", (0, 1)),
                ("ppf_min_margin", "min_margin", 0),
                ("settling_time", "settling_time", 0),
                ("b.rms_acc", "rms", 1),
                ("window_start", "window_start", 0),
                ("window_end", "window_end", 0),
                ("n_samples", "n_samples", 0),
            ),
        )

    def equilibrium(self, scenario: Any) -> Equilibrium:
        n = N_OWN + 2 * len(scenario.actuator.state_names)
        load = self.mass * scenario.plant.gravity
        return Equilibrium(np.zeros(n), (load, load), (self.mass, self.mass))

    def corner(self, scenario: Any, c: int, nominal_mass: float) -> CornerParameters:
        p = scenario.plant
        return CornerParameters(
            name=self.corners[c], sprung_mass=nominal_mass / 2.0, unsprung_mass=1.0,
            spring_stiffness=self.stiffness, damper_coefficient=self.damping,
            tire_stiffness=1.0e9, tire_damping=0.0, rattle_space=p.rattle_space,
            air_spring_height=p.air_spring_height, gas_constant=p.gas_constant,
            effective_area=p.effective_area, polytropic_index=p.polytropic_index,
            gas_temperature=p.gas_temperature, valve_gain=p.valve_gain, bellow_stiffness=0.0,
            gravity=p.gravity, tire_liftoff=False, load_weight_change=False,
            static_pressure=scenario.actuator.static_pressure_offset(),
            static_load=nominal_mass / 2.0 * p.gravity, actuator=scenario.actuator,
        )  # fmt: skip

    def corner_gas(self, scenario: Any, c: int) -> CornerGas:
        return CornerGas(scenario.plant.valve_gain, scenario.plant.gas_temperature)

    def initial_state(self, scenario: Any) -> np.ndarray:
        own = [0.0] * N_OWN
        return np.array(own + list(scenario.actuator.initial_state()) * 2, dtype=np.float64)

    def compiled(self, scenario: Any, roads: Any, actuators: Any) -> ToyModel:
        p = scenario.plant
        params = ToyParams(
            self.mass, self.stiffness, self.damping, self.coupling_stiffness,
            p.effective_area, p.air_spring_height, p.polytropic_index, p.rattle_space,
        )  # fmt: skip
        return ToyModel(params, tuple(roads), tuple(actuators))


@njit
def _exogenous(model: ToyModel, t: float, w: Any) -> Any:
    return (
        w[0, 0],
        w[0, 1],
        actuator.actuator_exogenous(model.actuators[0], t),
        actuator.actuator_exogenous(model.actuators[1], t),
    )


@njit
def _accelerations(model: ToyModel, x: Any, exo: Any) -> tuple[float, float]:
    p = model.params
    z_r, z_r_dot = exo[0], exo[1]
    za, va, pa, zb, vb, pb = x[0], x[1], x[2], x[3], x[4], x[5]
    fa = p.area * pa - p.stiffness * (za - z_r) - p.damping * (va - z_r_dot)
    fb = p.area * pb - p.stiffness * (zb - z_r) - p.damping * (vb - z_r_dot)
    fa -= p.coupling * (za - zb)
    fb -= p.coupling * (zb - za)
    return fa / p.mass, fb / p.mass


@njit
def _rhs(model: ToyModel, x: Any, u: Any, exo: Any, dx: Any) -> None:
    p = model.params
    aa, ab = _accelerations(model, x, exo)
    z_r_dot = exo[1]
    for c in range(2):
        act = model.actuators[c]
        aexo = exo[2] if c == 0 else exo[3]
        j = N_OWN + c * (x.shape[0] - N_OWN) // 2  # this corner's actuator states
        z, v, pres = x[3 * c], x[3 * c + 1], x[3 * c + 2]
        height = p.height + z - exo[0]
        p_c = actuator.compression_pressure(act, pres)
        inflow = actuator.chamber_inflow(act, p_c, x, j, u[c], aexo, 287.5, 293.15, p.area)
        dx[3 * c] = v
        dx[3 * c + 1] = aa if c == 0 else ab
        dx[3 * c + 2] = p.kappa / height * (inflow - p_c * (v - z_r_dot))
        actuator.actuator_rates(act, x, j, u[c], aexo, dx)


@njit
def _check(model: ToyModel, x: Any) -> int:
    for c in range(2):
        if model.params.height + x[3 * c] <= 0.0:
            return 2  # the volume
        status = actuator.actuator_check(model.actuators[c], x[3 * c + 2])
        if status != 0:
            return status
    return 0


@njit
def _measure(model: ToyModel, x: Any, exo: Any, y: Any) -> Any:
    aa, ab = _accelerations(model, x, exo)
    for c in range(2):
        k = 8 * c
        y[k + 0] = x[3 * c]  # z_s
        y[k + 1] = x[3 * c + 1]  # z_s_dot
        y[k + 2] = exo[0]  # z_u: the road (no wheel)
        y[k + 3] = exo[1]
        y[k + 4] = x[3 * c + 2]  # p_as
        y[k + 5] = 0.0  # z_u_ddot
        y[k + 6] = aa if c == 0 else ab
        y[k + 7] = x[3 * c] - exo[0]  # deflection
    return (aa, ab)


@njit
def _metric_inputs(model: ToyModel, x: Any, exo: Any, aux: Any, m: Any) -> None:
    m[0] = aux[0]
    m[1] = aux[1]
    m[2] = (x[0] - exo[0]) / model.params.rattle
    m[3] = (x[3] - exo[0]) / model.params.rattle
    m[4] = x[0]


@njit
def _record(model: ToyModel, x: Any, exo: Any, aux: Any, m: Any, u: Any, u_cmd: Any, vals: Any):
    for c in range(2):
        k = 6 * c
        vals[k] = x[3 * c]
        vals[k + 1] = aux[c]
        vals[k + 2] = x[3 * c + 2]
        vals[k + 3] = u[c]
        vals[k + 4] = u_cmd[c]
        vals[k + 5] = m[2 + c]
    i = 12
    n_act = (x.shape[0] - N_OWN) // 2
    for c in range(2):
        aexo = exo[2] if c == 0 else exo[3]
        i = actuator.actuator_record(model.actuators[c], x[3 * c + 2], x, N_OWN + c * n_act, aexo,
                                     vals, i)  # fmt: skip


for _fn, _impl in (
    (vehicle.exogenous, _exogenous),
    (vehicle.rhs, _rhs),
    (vehicle.check, _check),
    (vehicle.measure, _measure),
    (vehicle.metric_inputs, _metric_inputs),
    (vehicle.record, _record),
):
    _fn.implement(ToyModel, _impl)


# -- a whole-vehicle controller: a modal PD on the two bodies ---------------------------


class ModalPDConfig(ps.ControllerConfig):
    """Heave and twist of the two bodies fed back to both valves (V)."""

    name: Literal["toy_modal_pd"] = "toy_modal_pd"
    k_heave: float = Field(200.0, ge=0.0, description="heave gain (V/m)")
    k_twist: float = Field(100.0, ge=0.0, description="twist gain (V/m)")
    bias: float = Field(0.0, description="constant twist command (V): +a, -b")

    scope: ClassVar[Any] = "vehicle"
    measures: ClassVar[Any] = ("a.z_s", "b.z_s")
    diagnostics: ClassVar[Any] = ("heave", "twist")


P = ModalPDConfig.P
D = ModalPDConfig.D


@njit(VEHICLE_STEP_SIGNATURE, cache=True)
def modal_pd_step(t, y, state, p, sample_period, diag, u):  # type: ignore[no-untyped-def]
    heave = 0.5 * (y[0] + y[8])
    twist = 0.5 * (y[0] - y[8])
    diag[D.heave] = heave
    diag[D.twist] = twist
    u[0] = -p[P.k_heave] * heave - p[P.k_twist] * twist + p[P.bias]
    u[1] = -p[P.k_heave] * heave + p[P.k_twist] * twist - p[P.bias]
    return 0


ps.register_controller(ModalPDConfig, step=modal_pd_step)

BASE = {
    "vehicle": {"model": "two_mass_toy"},
    "road": {"type": "sine", "amplitude": 0.01, "frequency": 1.5},
    "simulation": {"duration": 1.0, "dt": 1.0e-4},
    "metrics": {"steady_start": 0.5},
}


def toy_scenario(**changes: Any) -> ps.Scenario:
    data = {**BASE, **changes}
    return ps.load_scenario(data)


def reference(scenario: ps.Scenario, t_eval: np.ndarray) -> np.ndarray:
    """The toy's passive motion by scipy on the same equations written again here."""
    v = scenario.vehicle
    p = scenario.plant
    road = scenario.road
    w = 2.0 * math.pi * road.frequency

    def f(t: float, x: np.ndarray) -> np.ndarray:
        zr, zr_dot = road.amplitude * math.sin(w * t), road.amplitude * w * math.cos(w * t)
        za, va, pa, zb, vb, pb = x
        fa = p.effective_area * pa - v.stiffness * (za - zr) - v.damping * (va - zr_dot)
        fb = p.effective_area * pb - v.stiffness * (zb - zr) - v.damping * (vb - zr_dot)
        fa -= v.coupling_stiffness * (za - zb)
        fb -= v.coupling_stiffness * (zb - za)
        ha, hb = p.air_spring_height + za - zr, p.air_spring_height + zb - zr
        return np.array([
            va, fa / v.mass, -p.polytropic_index / ha * pa * (va - zr_dot),
            vb, fb / v.mass, -p.polytropic_index / hb * pb * (vb - zr_dot),
        ])  # fmt: skip

    x0 = np.zeros(6)
    x0[0] = 0.01  # body a starts 1 cm up: the bodies move differently
    sol = solve_ivp(f, (0.0, float(t_eval[-1])), x0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    assert sol.success
    return sol.y


def test_the_toy_is_registered_and_validated() -> None:
    sc = toy_scenario()
    assert isinstance(sc.vehicle, TwoMassToy)
    assert ps.load_scenario(sc.to_dict()).vehicle == sc.vehicle  # it round-trips
    with pytest.raises(ps.ScenarioError, match="vehicle.mass"):
        toy_scenario(vehicle={"model": "two_mass_toy", "mass": -1.0})
    with pytest.raises(ps.ScenarioError, match="not a known vehicle"):
        toy_scenario(vehicle={"model": "three_mass_toy"})


def test_passive_toy_is_the_independent_reference() -> None:
    """Its RK4 run equals scipy on the equations written again (1e-6 of the motion)."""
    sc = toy_scenario()
    model = ps.simulator.build_model(sc)
    x0 = sc.vehicle.initial_state(sc)
    x0[0] = 0.01
    # simulate from the displaced state through the vehicle's own dynamics and advance
    t = np.linspace(0.0, 1.0, 11)
    xs = [x0.copy()]
    x = x0.copy()
    k = np.empty((4, x.size))
    xw = np.empty(x.size)
    w = np.empty((len(model.roads), 2))  # a road under each wheel
    u = np.zeros(2)
    for i in range(10):
        x_next = x.copy()
        exo = vehicle.exogenous_at(model, i * 0.1, w)
        status, _, _ = vehicle.advance(model, x_next, u, i * 1000, 1e-4, 1000, exo, k, xw, w)
        assert status == 0
        x = x_next
        xs.append(x.copy())
    ours = np.array(xs).T
    ref = reference(sc, t)
    scale = np.max(np.abs(ref), axis=1)
    assert np.all(np.abs(ours - ref) <= 1e-6 * scale[:, None]), np.abs(ours - ref).max(axis=1)
    # and the two bodies, started differently, do move differently (k_c couples them)
    assert not np.allclose(ours[0], ours[3])


@pytest.mark.filterwarnings("ignore::pneumatic_suspension.MetricWindowWarning")  # a 1 s run
def test_simulate_a_per_corner_controller_at_both_corners() -> None:
    """skyhook runs at each corner on that corner's channels; the same road under two
    identical corners gives the same commands at both, to the bit."""
    result = ps.simulate(toy_scenario(controller={"name": "skyhook"}))
    assert result.completed, result.message
    assert {"a.z_s", "b.z_s", "a.u", "b.u", "F_des", "b.F_des"} - set(result.signals) == {"F_des"}
    np.testing.assert_array_equal(result["a.u"], result["b.u"])
    np.testing.assert_array_equal(result["a.F_des"], result["b.F_des"])
    assert np.max(np.abs(result["a.u"])) > 0.1  # it acts
    m = result.online_metrics["full"]
    assert math.isfinite(m["rms_acc"]) and m["b.rms_acc"] == pytest.approx(m["rms_acc"], rel=0)
    off = result.metrics("full")
    for key in ("rms_acc", "peak_acc", "rms_acc_wk", "max_abs_rsd", "rms_u", "b.rms_acc"):
        assert off[key] == pytest.approx(m[key], rel=1e-12), key


def test_a_whole_vehicle_controller_commands_each_actuator() -> None:
    """A constant twist command reaches valve a with + and valve b with -: their
    pressures move in opposite directions, the heave feedback sees both bodies."""
    sc = toy_scenario(
        controller={"name": "toy_modal_pd", "k_heave": 0.0, "k_twist": 0.0, "bias": 1.0},
        road={"type": "zero"},
    )
    result = ps.simulate(sc)
    assert result.completed
    np.testing.assert_array_equal(result["a.u"][1:], 1.0)
    np.testing.assert_array_equal(result["b.u"][1:], -1.0)
    assert result["a.p_as"][-1] > 0.0 > result["b.p_as"][-1]
    # at first (small motion) antisymmetric: eq. 8's chamber heights h0 + z_i still equal
    i = int(np.searchsorted(result.t, 0.02))
    assert result["a.p_as"][i] == pytest.approx(-result["b.p_as"][i], rel=1e-3)
    assert {"heave", "twist"} <= set(result.signals)
    # with feedback only, a symmetric start stays symmetric: no twist
    fb = ps.simulate(toy_scenario(controller={"name": "toy_modal_pd"}))
    np.testing.assert_allclose(fb["twist"], 0.0, atol=1e-15)
    assert np.max(np.abs(fb["heave"])) > 1e-4


def test_the_toy_on_the_real_valve_has_a_spool_per_corner() -> None:
    sc = toy_scenario(actuator={"model": "valve", "voltage_limit": 10.0})
    assert ps.simulator.plant_state_names(sc)[-2:] == ("a.spool", "b.spool")
    result = ps.simulate(sc, controller="skyhook")
    assert result.completed
    assert {"a.spool", "b.spool", "a.p_abs", "b.mass_flow"} <= set(result.signals)
    assert np.max(np.abs(result["a.spool"])) > 0.0
    np.testing.assert_array_equal(result["a.spool"], result["b.spool"])


@pytest.mark.parametrize("name", ["passive", "skyhook", "toy_modal_pd"])
def test_the_contract_holds_on_the_toy(name: str) -> None:
    ps.check_controller(name, scenario=toy_scenario())


def test_the_contract_catches_a_vehicle_step_that_writes_past_its_commands() -> None:
    class Overrun(ModalPDConfig):
        name: Literal["toy_overrun"] = "toy_overrun"  # type: ignore[assignment]

    @njit(VEHICLE_STEP_SIGNATURE)
    def overrun(t, y, state, p, ts, diag, u):  # type: ignore[no-untyped-def]
        for i in range(u.shape[0] + 1):
            u[i] = 0.0  # one past the end: numba does not check bounds
        return 0

    ps.register_controller(Overrun, step=overrun)
    with pytest.raises(ps.ControllerContractError, match="wrote past its 2 commands"):
        ps.check_controller("toy_overrun", scenario=toy_scenario())


def test_a_sweep_over_a_vehicle_field(tmp_path: Path) -> None:
    spec = {
        "name": "toy",
        "base_scenario": {**BASE, "simulation": {"duration": 0.5, "dt": 2.0e-4}},
        "grid": {
            "controller": ["passive", "skyhook", "toy_modal_pd"],
            "vehicle.coupling_stiffness": [0.0, 20000.0],
        },
        "fixed": {"metrics.steady_start": 0.2},
    }
    df = run_sweep(spec, tmp_path / "toy", workers=2, progress=False)
    assert len(df) == 6 and not df["failed"].any()
    assert set(df["vehicle.coupling_stiffness"]) == {0.0, 20000.0}
    assert np.all(np.isfinite(df["full.rms_acc"])) and np.all(np.isfinite(df["full.b.rms_acc"]))
    # a run of the table is the run of simulate
    row = df[(df["controller.name"] == "skyhook") & (df["vehicle.coupling_stiffness"] == 0.0)]
    sc = toy_scenario(
        controller={"name": "skyhook"},
        vehicle={"model": "two_mass_toy", "coupling_stiffness": 0.0},
        simulation={"duration": 0.5, "dt": 2.0e-4},
        metrics={"steady_start": 0.2},
    )
    again = ps.simulate(sc, record_every=0).online_metrics["full"]["rms_acc"]
    assert float(row["full.rms_acc"].iloc[0]) == again
