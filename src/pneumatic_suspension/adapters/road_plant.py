"""The vehicle with the road as an input, for python-control: the compiled vehicle
evaluated at any state, commands and road (:class:`_Plant`), its signal names
(:func:`plant_inputs`, :func:`plant_outputs`, :func:`signal_name`) and
:func:`plant_system`. Re-exported by :mod:`.python_control` (which documents them);
:mod:`.vehicle_systems` builds the whole car's systems on it.
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np
import numpy.typing as npt

from .._compiling import model_entry
from ..roads import ZeroRoad
from ..scenario import Disturbances, Scenario
from ..simulator import build_model, plant_state_names, require_ideal_sensors_and_no_faults
from ..vehicles import compiled as vehicle
from .linearization import ROAD_INPUTS

__all__ = ["plant_inputs", "plant_outputs", "plant_system", "signal_name"]

FloatArray = npt.NDArray[np.float64]


@model_entry()
def _evaluate(model, t, x, u, w, own_road, dx, y, m, vals):
    """The vehicle at ``(t, x)`` under the commands ``u``: dx/dt into ``dx``, the
    measurement into ``y``, the recorded columns into ``vals``. The road under each
    wheel is ``w`` (n_wheels, 2), or the model's own when ``own_road``; the mass
    variation and the disturbances are the model's."""
    if own_road:
        vehicle.road_inputs(model, t, w)
    exo = vehicle.exogenous(model, t, w)
    vehicle.rhs(model, x, u, exo, dx)
    aux = vehicle.measure(model, x, exo, y)
    vehicle.metric_inputs(model, x, exo, aux, m)
    vehicle.record(model, x, exo, aux, m, u, u, vals)


def signal_name(name: str) -> str:
    """A vehicle's signal name as python-control allows it (no ``.``): ``FL.z_s`` is
    ``FL_z_s``; the quarter car's names are as they are."""
    return name.replace(".", "_")


class _Plant:
    """A scenario's compiled vehicle evaluated for python-control (one source with the
    simulator's: :mod:`..vehicles.compiled`)."""

    def __init__(self, scenario: Scenario, model: Any) -> None:
        vehicle_ = scenario.vehicle
        self.model = model
        self.channels = tuple(signal_name(ch.name) for ch in vehicle_.channels())
        self.n_channels = len(self.channels)
        columns = [c.name for c in vehicle_.record_columns(scenario.actuator)]
        picked = [vehicle_.corner_name(c, n) for c in range(len(vehicle_.corners))
                  for n in vehicle_.output_columns]  # fmt: skip
        self.picks = np.array([columns.index(n) for n in picked], dtype=np.int64)
        self.extra = tuple(signal_name(n) for n in picked)
        self.states = tuple(signal_name(n) for n in plant_state_names(scenario))
        self.n_x = len(plant_state_names(scenario))
        self.n_wheels = len(vehicle_.wheels(scenario))
        self.command_names = tuple(
            signal_name(vehicle_.corner_name(c, "u")) for c in range(len(vehicle_.corners))
        )
        self.road_names = tuple(
            f"{w.name}_{r}" if self.n_wheels > 1 else r
            for w in vehicle_.wheels(scenario)
            for r in ROAD_INPUTS
        )
        self._m = np.empty(vehicle_.metric_layout().n_inputs)
        self._vals = np.empty(len(columns))

    def evaluate(
        self, t: float, x: FloatArray, u: FloatArray, road: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """``(dx/dt, outputs)``: the outputs are the channels, then the picked columns;
        ``road`` (2 n_wheels,) the road inputs, None: the model's own road."""
        xa = np.ascontiguousarray(x, dtype=np.float64)
        ua = np.ascontiguousarray(np.atleast_1d(u), dtype=np.float64)
        w = np.zeros((self.n_wheels, 2)) if road is None else np.reshape(road, (-1, 2)).copy()
        dx = np.empty(self.n_x)
        y = np.empty(self.n_channels)
        _evaluate(self.model, float(t), xa, ua, w, road is None, dx, y, self._m, self._vals)
        return dx, np.concatenate([y, self._vals[self.picks]])


def plant_inputs(scenario: Scenario) -> tuple[str, ...]:
    """The inputs of :func:`plant_system`: the road height and rate under each wheel
    (``z_r``, ``z_r_dot``; ``WHEEL_z_r`` ... with several wheels), then each command
    (``u``; ``CORNER_u``: python-control's names have no ``.``, :func:`signal_name`)."""
    plant = _Plant(_flat(scenario, False), build_model(_flat(scenario, False)))
    return (*plant.road_names, *plant.command_names)


def plant_outputs(scenario: Scenario) -> tuple[str, ...]:
    """The outputs of :func:`plant_system`: the vehicle's channels, then its
    ``output_columns`` at each corner (the quarter car's: :data:`PLANT_OUTPUTS`)."""
    plant = _Plant(_flat(scenario, False), build_model(_flat(scenario, False)))
    return (*plant.channels, *plant.extra)


def _flat(scenario: Scenario, disturbances: bool) -> Scenario:
    """The scenario with the zero road (the road is an input) and, unless
    ``disturbances``, no mass variation and no lumped disturbances."""
    update: dict[str, Any] = {"road": ZeroRoad()}
    if not disturbances:
        update["disturbances"] = Disturbances()
    return scenario.model_copy(update=update)


def plant_system(
    scenario: Scenario, *, disturbances: bool = True, name: str = "quarter_car"
) -> control.NonlinearIOSystem:
    """The plant as a ``NonlinearIOSystem`` with the road as an input.

    Inputs :func:`plant_inputs` (the quarter car: :data:`PLANT_INPUTS`, ``z_r`` m,
    ``z_r_dot`` m/s, ``u`` V); states :func:`..simulator.plant_state_names` (the
    vehicle's, then the actuators': ``spool`` (-1..1) for the valve, when ``p_as`` is the
    absolute chamber pressure minus ``actuator.static_pressure``); outputs
    :func:`plant_outputs` (the quarter car: :data:`PLANT_OUTPUTS`). The scenario's road
    is not used. With ``disturbances`` the scenario's mass variation and lumped
    disturbances (eq. 11) stay inside as functions of ``t``; without, the system is time
    invariant (what a transfer function needs). Its initial state is
    :func:`..simulator.initial_plant_state`.
    """
    require_ideal_sensors_and_no_faults(scenario, "plant_system")
    flat = _flat(scenario, disturbances)
    plant = _Plant(flat, build_model(flat))
    n_road = len(plant.road_names)

    def evaluate(t: float, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        ua = np.asarray(u, dtype=np.float64)
        return plant.evaluate(t, x, ua[n_road:], ua[:n_road])

    return control.nlsys(
        lambda t, x, u, params: evaluate(t, x, u)[0],
        lambda t, x, u, params: evaluate(t, x, u)[1],
        inputs=[*plant.road_names, *plant.command_names],
        states=list(plant.states),
        outputs=[*plant.channels, *plant.extra],
        name=name,
    )
