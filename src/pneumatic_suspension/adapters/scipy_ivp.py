"""Right-hand sides for :func:`scipy.integrate.solve_ivp`.

Nothing here re-types the model: the plant is :func:`..plant.plant_rhs` (through
:func:`..plant.dynamics`) and the proposed controller is assembled from the same compiled
pieces its discrete step uses (:func:`..observer.eso_rhs`,
:func:`..controllers._law.virtual_control`, :func:`..controllers._law.law_voltage`,
:func:`..network.rbf_step`, :func:`..network.rbf_weight_rate`).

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

import numpy as np
import numpy.typing as npt
from numba import njit

from ..controllers._law import STATUS_MESSAGES, law_voltage, virtual_control
from ..controllers.proposed import N_HEAD, ProposedConfig
from ..network import rbf_step, rbf_weight_rate
from ..observer import N_OBSERVER as N_OBS
from ..observer import eso_rhs
from ..plant import (
    N_MEASUREMENTS,
    N_STATES,
    STATE_NAMES,
    Y_ZU_DDOT,
    PlantModel,
    dynamics,
    measure,
    plant_rhs,
)
from ..scenario import Scenario
from ..simulator import (
    build_model,
    compile_controller,
    require_ideal_plant,
    require_ideal_sensors_and_no_faults,
)

P = ProposedConfig.P  # the proposed controller's parameter layout
D = ProposedConfig.D

__all__ = [
    "OBSERVER_STATE_NAMES",
    "ClosedLoopError",
    "ProposedClosedLoop",
    "passive_rhs",
    "proposed_closed_loop",
    "proposed_controller_rhs",
]

FloatArray = npt.NDArray[np.float64]
OBSERVER_STATE_NAMES = ("xhat1", "xhat2", "xhat5", "xhat6")
_N_DIAG = len(ProposedConfig.diagnostics)


class ClosedLoopError(RuntimeError):
    """The closed loop left its valid region inside a right-hand-side call."""


def passive_rhs(scenario: Scenario) -> Callable[[float, FloatArray], FloatArray]:
    """``f(t, x)`` of the passive quarter car (valve shut, ``u = 0``) for ``solve_ivp``.

    The model (plant parameters, actuator, road, mass variation, disturbances) is
    ``simulator.build_model(scenario)``; the scenario's controller is not used. State
    ``x`` as :data:`..plant.STATE_NAMES` (m, m/s, m, m/s, Pa), and the spool after them
    for the valve actuator (``simulator.plant_state_names``); the initial state is
    ``simulator.initial_plant_state(scenario)``. Faults and sensor settings are refused.
    """
    require_ideal_sensors_and_no_faults(scenario, "passive_rhs")
    model = build_model(scenario)

    def rhs(t: float, x: FloatArray) -> FloatArray:
        return dynamics(t, x, 0.0, model)

    return rhs


@njit(cache=True)
def proposed_controller_rhs(
    t: float,
    y: FloatArray,
    zc: FloatArray,
    p: FloatArray,
    u_max: float,
    dzc: FloatArray,
    diag: FloatArray,
    w: FloatArray,
) -> tuple[int, float]:
    """The proposed controller in continuous time: ``(status, u)``, d/dt of its state.

    ``y`` (8,): the measurement vector (as ``MEASUREMENTS``); ``zc = [observer (4),
    weights (n)]``, its derivative written into ``dzc``; ``w`` (n,) scratch for the
    weights. The same steps as ``controllers.proposed.proposed_step`` with the observer
    and the weights differentiated instead of advanced over a sample. Returns status 0,
    or the law's status (the tracking error left the funnel in "stop" mode; ``dzc`` and
    ``u`` are then NaN).
    """
    y1 = y[0]
    if p[P.wheels_measured] != 0.0:
        x3 = y[2]
        x4 = y[3]
        x4d = y[Y_ZU_DDOT] if p[P.use_wheel_acceleration] != 0.0 else 0.0
    else:  # wheel states unmeasured, as controllers.eso_backstepping.observer_front
        x3 = 0.0
        x4 = 0.0
        x4d = 0.0
    w0 = p[P.observer_bandwidth]
    xh = (zc[0], zc[1], zc[2], zc[3])
    d = eso_rhs(xh, y1, x3, x4, 0.0, w0, p)  # xhat1', xhat2' do not depend on u
    alpha1, z1zeta, status = virtual_control(t, y1, xh[1], d[1], p, diag)
    if status != 0:
        for i in range(dzc.shape[0]):
            dzc[i] = math.nan
        return status, math.nan
    z2 = xh[1] - alpha1[0]
    net = p[P.network :]
    n_w = zc.shape[0] - N_OBS
    for i in range(n_w):
        w[i] = zc[N_OBS + i]
    xin = (y1, xh[1], x3, x4)
    # h = 0: output, exact derivative and norm; the weights are left as they are
    comp, comp_dot, w_norm = rbf_step(net, w, xin, (xh[1], d[1], x4, x4d), z2, 0.0)
    u = law_voltage(
        alpha1, z1zeta, (xh[0], xh[1], x3, x4, xh[2], xh[3]), d[1], comp, comp_dot, p, diag
    )
    u = min(max(u, -u_max), u_max)
    diag[D.W_norm] = w_norm
    dxh = eso_rhs(xh, y1, x3, x4, u, w0, p)
    for i in range(N_OBS):
        dzc[i] = dxh[i]
    rbf_weight_rate(net, w, xin, z2, dzc[N_OBS:])
    return 0, u


@njit(cache=True)
def _proposed_rhs(
    t: float,
    z: FloatArray,
    model: PlantModel,
    p: FloatArray,
    u_max: float,
    dz: FloatArray,
    diag: FloatArray,
    w: FloatArray,
    y: FloatArray,
) -> tuple[int, float]:
    """d/dt of ``z = [plant (5), observer (4), weights (n)]`` written into ``dz``.

    :func:`proposed_controller_rhs` on the noise-free measurement ``y`` (scratch, (8,))
    of the plant state at ``t``, then the plant under its voltage. Returns ``(status,
    u)`` as it does (``dz`` is NaN when the status is not 0).
    """
    x = z[:N_STATES]
    measure(t, x, model, y)
    status, u = proposed_controller_rhs(t, y, z[N_STATES:], p, u_max, dz[N_STATES:], diag, w)
    if status != 0:
        for i in range(N_STATES):
            dz[i] = math.nan
        return status, u
    plant_rhs(t, x, u, model, dz[:N_STATES])
    return 0, u


class ProposedClosedLoop:
    """``f(t, z)`` of the proposed controller's continuous closed loop (callable).

    ``z = [z_s, z_s_dot, z_u, z_u_dot, p_as, xhat1, xhat2, xhat5, xhat6, W_0 .. W_n-1]``
    (:attr:`state_names`). Each call is one compiled function; the Python part is the
    call and the output array. Raises :class:`ClosedLoopError` when the tracking error
    leaves the prescribed-performance funnel with ``ppf.on_violation = "stop"``.
    """

    def __init__(self, model: PlantModel, params: FloatArray, u_max: float, n_weights: int):
        self.model = model
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.u_max = float(u_max)
        self.n_weights = int(n_weights)
        self.n_states = N_STATES + N_OBS + self.n_weights
        self.state_names: tuple[str, ...] = (
            *STATE_NAMES,
            *OBSERVER_STATE_NAMES,
            *(f"W_{i}" for i in range(self.n_weights)),
        )
        self.diagnostic_names: tuple[str, ...] = ProposedConfig.diagnostics
        self._diag = np.zeros(_N_DIAG)
        self._w = np.zeros(max(self.n_weights, 1))
        self._y = np.zeros(N_MEASUREMENTS)

    def _evaluate(
        self, t: float, z: FloatArray, diag: FloatArray, w: FloatArray
    ) -> tuple[FloatArray, int, float]:
        """``(dz, status, u)`` of the compiled right-hand side at ``(t, z)``."""
        dz = np.empty(self.n_states)
        z = np.ascontiguousarray(z, dtype=np.float64)
        status, u = _proposed_rhs(
            float(t), z, self.model, self.params, self.u_max, dz, diag, w, self._y
        )
        return dz, status, u

    def __call__(self, t: float, z: FloatArray) -> FloatArray:
        dz, status, _ = self._evaluate(t, z, self._diag, self._w)
        if status != 0:
            raise ClosedLoopError(self._message(t, status))
        return dz

    def _message(self, t: float, status: int) -> str:
        text = STATUS_MESSAGES.get(status, f"controller status {status}")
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
        """The noise-free measurement vector (as ``plant.MEASUREMENTS``) at ``(t, z)``."""
        y = np.empty(N_MEASUREMENTS)
        measure(float(t), np.ascontiguousarray(z[:N_STATES], dtype=np.float64), self.model, y)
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
    model = build_model(scenario)
    ctrl = compile_controller(scenario, model)  # calls scenario.controller.build(...)
    limit = scenario.actuator.voltage_limit
    u_max = math.inf if limit is None else float(limit)
    n_weights = ctrl.initial_state.shape[0] - N_HEAD
    rhs = ProposedClosedLoop(model, ctrl.params, u_max, n_weights)
    z0 = np.concatenate(
        [
            scenario.initial_state.as_array(),
            ctrl.initial_state[:N_OBS],  # the estimates (not the held samples)
            ctrl.initial_state[N_HEAD:],  # the weights
        ]
    )
    return rhs, z0
