"""Right-hand sides for :func:`scipy.integrate.solve_ivp`.

Nothing here re-types the model: the plant is the vehicle's compiled dynamics
(:func:`..vehicles.compiled.dynamics`) and the proposed controller is its continuous form
:func:`..controllers.proposed.proposed_controller_rhs`, assembled from the same compiled
pieces its discrete step uses.

* :func:`passive_rhs` - the passive plant (valve shut, ``u = 0``), ``f(t, x)``; either
  actuator (the ISO 6358 valve adds the spool state);
* :func:`proposed_closed_loop` - the proposed controller's closed loop written as one
  continuous-time ODE (what a scipy user would write): the observer and the adaptive law
  are integrated together with the plant, and the valve voltage is computed from the
  augmented state at every call. The discrete controller of the simulator (sampled, zero-
  order hold) converges to it as its sample period goes to 0. The ideal actuator only
  (its state layout is the 5-state plant's); for the valve actuator the same closed loop
  is :func:`.python_control.closed_loop_system`.

Example::

    from scipy.integrate import solve_ivp
    from pneumatic_suspension import paper_scenario
    from pneumatic_suspension.adapters.scipy_ivp import proposed_closed_loop

    rhs, z0 = proposed_closed_loop(paper_scenario("proposed"))
    sol = solve_ivp(rhs, (0.0, 1.0), z0, method="DOP853", rtol=1e-8, atol=1e-10)
    z_s = sol.y[0]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from .._compiling import model_entry
from ..controllers.interface import MEASUREMENTS
from ..controllers.observer import N_OBSERVER as N_OBS
from ..controllers.proposed import N_HEAD, ProposedConfig, proposed_controller_rhs
from ..controllers.runtime import compile_controller
from ..scenario import Scenario
from ..simulator import (
    build_model,
    initial_measurement,
    initial_plant_state,
    plant_state_names,
    require_ideal_plant,
    require_ideal_sensors_and_no_faults,
)
from ..vehicles import compiled as vehicle

__all__ = [
    "OBSERVER_STATE_NAMES",
    "ClosedLoopError",
    "ProposedClosedLoop",
    "passive_rhs",
    "proposed_closed_loop",
]

FloatArray = npt.NDArray[np.float64]
OBSERVER_STATE_NAMES = ("xhat1", "xhat2", "xhat5", "xhat6")
_N_DIAG = len(ProposedConfig.diagnostics)


class ClosedLoopError(RuntimeError):
    """The closed loop left its valid region inside a right-hand-side call."""


def passive_rhs(scenario: Scenario) -> Callable[[float, FloatArray], FloatArray]:
    """``f(t, x)`` of the passive vehicle (valves shut, ``u = 0``) for ``solve_ivp``.

    The model (vehicle parameters, actuators, roads, mass variation, disturbances) is
    ``simulator.build_model(scenario)``; the scenario's controller is not used. State
    ``x`` as ``simulator.plant_state_names`` (the quarter car: z_s, z_s_dot, z_u,
    z_u_dot, p_as in m, m/s, m, m/s, Pa, and the spool after them for the valve
    actuator); the initial state is ``simulator.initial_plant_state(scenario)``. Faults
    and sensor settings are refused.
    """
    require_ideal_sensors_and_no_faults(scenario, "passive_rhs")
    model = build_model(scenario)
    u = np.zeros(len(scenario.vehicle.corners))

    def rhs(t: float, x: FloatArray) -> FloatArray:
        return vehicle.dynamics(t, x, u, model)

    return rhs


@model_entry()
def _proposed_rhs(
    t: float,
    z: FloatArray,
    model: Any,
    p: FloatArray,
    u_max: float,
    dz: FloatArray,
    diag: FloatArray,
    w: FloatArray,
    y: FloatArray,
    road: FloatArray,
    u: FloatArray,
    n_x: int,
) -> tuple[int, float]:
    """d/dt of ``z = [plant (n_x), observer (4), weights (n)]`` written into ``dz``.

    :func:`..controllers.proposed.proposed_controller_rhs` on the noise-free measurement
    ``y`` (scratch, (8,)) of the plant state at ``t``, then the plant under its voltage
    (``road`` (1, 2) and ``u`` (1,) scratch). Returns ``(status, u)`` as it does (``dz``
    is NaN when the status is not 0).
    """
    x = z[:n_x]
    exo = vehicle.exogenous_at(model, t, road)
    vehicle.measure(model, x, exo, y)
    status, volts = proposed_controller_rhs(t, y, z[n_x:], p, u_max, dz[n_x:], diag, w)
    if status != 0:
        for i in range(n_x):
            dz[i] = math.nan
        return status, volts
    u[0] = volts
    vehicle.rhs(model, x, u, exo, dz[:n_x])
    return 0, volts


class ProposedClosedLoop:
    """``f(t, z)`` of the proposed controller's continuous closed loop (callable).

    ``z = [z_s, z_s_dot, z_u, z_u_dot, p_as, xhat1, xhat2, xhat5, xhat6, W_0 .. W_n-1]``
    (:attr:`state_names`; the plant's part :attr:`plant_state_names`). Each call is one
    compiled function; the Python part is the call and the output array. Raises
    :class:`ClosedLoopError` when the tracking error leaves the prescribed-performance
    funnel with ``ppf.on_violation = "stop"``.
    """

    def __init__(
        self,
        model: Any,
        params: FloatArray,
        u_max: float,
        n_weights: int,
        plant_state_names: tuple[str, ...],
    ):
        self.model = model
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.u_max = float(u_max)
        self.n_weights = int(n_weights)
        self.plant_state_names = tuple(plant_state_names)
        self.n_plant = len(self.plant_state_names)
        self.n_states = self.n_plant + N_OBS + self.n_weights
        self.state_names: tuple[str, ...] = (
            *self.plant_state_names,
            *OBSERVER_STATE_NAMES,
            *(f"W_{i}" for i in range(self.n_weights)),
        )
        self.diagnostic_names: tuple[str, ...] = ProposedConfig.diagnostics
        self._diag = np.zeros(_N_DIAG)
        self._w = np.zeros(max(self.n_weights, 1))
        self._y = np.zeros(len(MEASUREMENTS))
        self._road = np.zeros((1, 2))
        self._u = np.zeros(1)

    def _evaluate(
        self, t: float, z: FloatArray, diag: FloatArray, w: FloatArray
    ) -> tuple[FloatArray, int, float]:
        """``(dz, status, u)`` of the compiled right-hand side at ``(t, z)``."""
        dz = np.empty(self.n_states)
        z = np.ascontiguousarray(z, dtype=np.float64)
        status, u = _proposed_rhs(
            float(t), z, self.model, self.params, self.u_max, dz, diag, w, self._y,
            self._road, self._u, self.n_plant,
        )  # fmt: skip
        return dz, status, u

    def __call__(self, t: float, z: FloatArray) -> FloatArray:
        dz, status, _ = self._evaluate(t, z, self._diag, self._w)
        if status != 0:
            raise ClosedLoopError(self._message(t, status))
        return dz

    def _message(self, t: float, status: int) -> str:
        text = ProposedConfig.status_messages.get(status, f"controller status {status}")
        return f"closed loop stopped at t = {t:.6g} s: {text}"

    def voltage(self, t: float, z: FloatArray) -> tuple[float, dict[str, float]]:
        """The valve voltage (V) at ``(t, z)`` and the controller's diagnostics."""
        diag = np.zeros(_N_DIAG)
        _, _, u = self._evaluate(t, z, diag, np.zeros(max(self.n_weights, 1)))
        return float(u), dict(zip(self.diagnostic_names, map(float, diag), strict=True))

    def ppf_margin(self, t: float, z: FloatArray) -> float:
        """The funnel margin (m, > 0 inside): a ``solve_ivp`` event function."""
        return self.voltage(t, z)[1]["ppf_margin"]

    def measurement(self, t: float, z: FloatArray) -> FloatArray:
        """The noise-free measurement vector (as ``controllers.MEASUREMENTS``) at
        ``(t, z)``."""
        y = np.empty(len(MEASUREMENTS))
        x = np.ascontiguousarray(z[: self.n_plant], dtype=np.float64)
        vehicle.measurement(self.model, float(t), x, y)
        return y


def proposed_closed_loop(scenario: Scenario) -> tuple[ProposedClosedLoop, FloatArray]:
    """The proposed controller's closed loop as one ODE: ``(rhs, z0)`` for ``solve_ivp``.

    The controller is ``scenario.controller`` (must be the ``"proposed"`` one), packed by
    its ``build`` exactly as for the simulator (same nominal model, gains, funnel,
    observer and network, the same initial observer state and weights, the valve limit
    ``scenario.actuator.voltage_limit``). Measurement noise has no continuous-time
    counterpart here: a scenario with sensor noise is refused.
    """
    if not isinstance(scenario.controller, ProposedConfig):
        raise ValueError(
            f"proposed_closed_loop needs the 'proposed' controller, the scenario has "
            f"{scenario.controller.name!r}"
        )
    if np.any(scenario.sensors.noise_std() > 0.0):
        raise ValueError("proposed_closed_loop: sensor noise is not supported (set it to 0)")
    require_ideal_plant(scenario, "proposed_closed_loop")
    if len(scenario.vehicle.corners) != 1:
        raise ValueError("proposed_closed_loop: a quarter car's closed loop (one corner)")
    model = build_model(scenario)
    # packed by scenario.controller.build(...) as for the simulator
    ctrl = compile_controller(scenario, initial_measurement(scenario, model)).compiled[0]
    n_weights = ctrl.initial_state.shape[0] - N_HEAD
    rhs = ProposedClosedLoop(
        model, ctrl.params, scenario.actuator.limit, n_weights, plant_state_names(scenario)
    )
    z0 = np.concatenate(
        [
            initial_plant_state(scenario),
            ctrl.initial_state[:N_OBS],  # the estimates (not the held samples)
            ctrl.initial_state[N_HEAD:],  # the weights
        ]
    )
    return rhs, z0
