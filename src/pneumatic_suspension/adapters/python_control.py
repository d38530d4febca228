"""python-control systems (:class:`control.NonlinearIOSystem`) of the quarter car.

Needs the ``control`` extra (``pip install pneumatic-suspension[control]``). The guide
is docs/python-control.md.

The road as an input (what a control researcher analyses; the plant's evaluation lives
in :mod:`.road_plant`, the whole car's systems in :mod:`.vehicle_systems`, both
re-exported here):

* :func:`plant_system` - the plant with inputs ``z_r``, ``z_r_dot`` (road height, m, and
  velocity, m/s) and ``u`` (valve voltage, V); states ``simulator.plant_state_names``
  (the quarter car's five, and ``spool`` for the valve actuator); outputs
  :data:`PLANT_OUTPUTS` (the measurement vector, then the suspension deflection ``z_s -
  z_u`` (m), the dynamic tire force ``F_t`` (N, eq. 2), ``RTF`` (eq. 12) and ``RSD``
  (eq. 13)). Its update calls the compiled vehicle (:func:`..vehicles.compiled.rhs`).
* :func:`controller_system` - the scenario's controller in continuous time, inputs the
  measurement vector, output ``u``: ``passive`` (a zero gain), ``backstepping`` (its
  law is static in the measurement: the compiled step itself) and ``proposed`` (the
  observer and the adaptive law integrated,
  :func:`..controllers.proposed.proposed_controller_rhs`).
  ``eso_backstepping`` and user controllers are sampled-only (their state advances per
  sample): :class:`NoContinuousForm`.
* :func:`closed_loop_system` - both joined by :func:`control.interconnect`: inputs the
  road, outputs :data:`PLANT_OUTPUTS` and ``u``.
* :func:`equilibrium` - the closed loop's equilibrium on a flat road
  (:func:`control.find_eqpt`); :func:`linearize` - :func:`control.linearize` there with
  every signal name kept; :func:`road_frequency_response` - the response to the road
  *height* (the ``z_r_dot`` channel folded in as ``j w z_r``).

Both actuators (``[actuator] model``): the paper's ideal valve, and the ISO 6358 valve
(:mod:`..actuators.valve`: absolute chamber pressure, spool lag, slew-rate limit, dead
band), whose spool is the sixth plant state ``spool``. The same compiled right-hand side
as the simulator's (:func:`..vehicles.compiled.rhs`) in both. Faults and sensor delay,
bias and resolution are refused (the sampled loop applies them; a continuous system has
no room for them).

The linearisation (:func:`linearize`, :class:`Equilibrium`,
:func:`road_frequency_response`) lives in :mod:`.linearization`, which says what it does
at the valve's seams (the dead band makes the small-signal valve gain zero at rest).

Older, road-inside forms: :func:`passive_system` (input ``u`` only, the scenario's road
and disturbances inside, time varying) and :func:`proposed_closed_loop_system` (no
inputs).

Example::

    import control, numpy as np
    from pneumatic_suspension import paper_scenario
    from pneumatic_suspension.adapters import python_control as pc

    sc = paper_scenario("proposed")
    cl, x0 = pc.closed_loop_system(sc, disturbances=False)
    eq = pc.equilibrium(sc, disturbances=False)
    lin = pc.linearize(cl, eq)                       # names kept: lin.input_labels ...
    f = np.logspace(-1, 2, 300)
    body = pc.road_frequency_response(lin, f, outputs=["z_s_ddot"])
    control.bode_plot(body)
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np
import numpy.typing as npt

from ..controllers.backstepping import BacksteppingConfig
from ..controllers.eso_backstepping import FunnelConfig
from ..controllers.interface import MEASUREMENTS
from ..controllers.observer import N_OBSERVER as N_OBS
from ..controllers.passive import PassiveConfig
from ..controllers.proposed import N_HEAD, ProposedConfig
from ..controllers.runtime import compile_controller
from ..scenario import Scenario
from ..simulator import (
    build_model,
    initial_measurement,
    initial_plant_state,
    plant_state_names,
    require_ideal_sensors_and_no_faults,
)
from .linearization import (
    ROAD_INPUTS,
    VALVE_LINEARIZATIONS,
    Equilibrium,
    linearize,
    road_frequency_response,
)
from .road_plant import _flat, _Plant, plant_inputs, plant_outputs, plant_system, signal_name
from .scipy_ivp import (
    OBSERVER_STATE_NAMES,
    ClosedLoopError,
    proposed_closed_loop,
    proposed_controller_rhs,
)
from .vehicle_systems import (
    BODY_OUTPUTS,
    CORNER_OUTPUTS,
    linear_vehicle,
    passive_loop_system,
    rest_equilibrium,
)

__all__ = [
    "BODY_OUTPUTS",
    "CONTINUOUS_CONTROLLERS",
    "CORNER_OUTPUTS",
    "PLANT_INPUTS",
    "PLANT_OUTPUTS",
    "ROAD_INPUTS",
    "VALVE_LINEARIZATIONS",
    "Equilibrium",
    "NoContinuousForm",
    "closed_loop_system",
    "controller_system",
    "equilibrium",
    "linear_vehicle",
    "linearize",
    "passive_loop_system",
    "passive_system",
    "plant_inputs",
    "plant_outputs",
    "plant_system",
    "proposed_closed_loop_system",
    "rest_equilibrium",
    "road_frequency_response",
    "settled_time",
    "signal_name",
]

FloatArray = npt.NDArray[np.float64]


def passive_system(scenario: Scenario, *, name: str = "quarter_car") -> control.NonlinearIOSystem:
    """The vehicle as a time-varying ``NonlinearIOSystem`` with the commands as inputs.

    Inputs ``u`` (V; on a car with several corners ``CORNER.u``, one per actuator);
    states :func:`..simulator.plant_state_names` (the quarter car's ``z_s, z_s_dot,
    z_u, z_u_dot, p_as``, and ``spool`` for the valve actuator); outputs the measurement
    vector (the vehicle's channels). With ``u = 0`` it is the passive suspension. The
    scenario's road, disturbances and mass variation are inside; its controller is not
    used; its initial state is :func:`..simulator.initial_plant_state`.
    """
    require_ideal_sensors_and_no_faults(scenario, "passive_system")
    plant = _Plant(scenario, build_model(scenario))

    def updfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        return plant.evaluate(t, x, u, None)[0]

    def outfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        return plant.evaluate(t, x, u, None)[1][: plant.n_channels]

    return control.nlsys(
        updfcn,
        outfcn,
        inputs=list(plant.command_names),
        states=list(plant.states),
        outputs=list(plant.channels),
        name=name,
    )


def proposed_closed_loop_system(
    scenario: Scenario, *, name: str = "proposed_closed_loop"
) -> tuple[control.NonlinearIOSystem, FloatArray]:
    """The proposed controller's continuous closed loop: ``(system, x0)``.

    No inputs; states plant (5) + observer (4) + network weights (n) as
    :attr:`.scipy_ivp.ProposedClosedLoop.state_names`; outputs the plant states and
    the valve voltage ``u`` (V). ``x0`` is the initial augmented state.
    """
    rhs, z0 = proposed_closed_loop(scenario)

    def updfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        return rhs(t, x)

    n_plant = len(rhs.plant_state_names)

    def outfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        volts, _ = rhs.voltage(t, x)
        return np.append(x[:n_plant], volts)

    system = control.nlsys(
        updfcn,
        outfcn,
        inputs=[],
        states=list(rhs.state_names),
        outputs=[*rhs.plant_state_names, "u"],
        name=name,
    )
    return system, z0


# ---------------------------------------------------------------------------------------
# The road as an input
# ---------------------------------------------------------------------------------------

PLANT_INPUTS = (*ROAD_INPUTS, "u")
"""The quarter car's plant inputs: the road height (m) and its rate (m/s) under the
wheel, the valve voltage (V) (a car with several wheels and corners:
:func:`plant_inputs`)."""
PLANT_OUTPUTS = (*MEASUREMENTS, "F_t", "RTF", "RSD")
"""The quarter car's plant outputs: the measurement vector (m, m/s, m, m/s, Pa, m/s^2,
m/s^2, and the suspension deflection ``z_s - z_u`` in m), the dynamic tire force F_t (N,
eq. 2, positive when the tire unloads), RTF (-, eq. 12) and RSD (-, eq. 13); any vehicle:
:func:`plant_outputs`."""
CONTINUOUS_CONTROLLERS = ("passive", "backstepping", "proposed")
"""Controllers with a continuous-time form (:func:`controller_system`)."""


class NoContinuousForm(ValueError):
    """The controller is sampled-only: its state advances per sample (no ODE form)."""


def controller_system(
    scenario: Scenario, *, name: str | None = None
) -> tuple[control.InputOutputSystem, FloatArray]:
    """The scenario's controller in continuous time: ``(system, xc0)``.

    Inputs the measurement vector (``controllers.MEASUREMENTS``), output ``u`` (V, the
    valve limit ``actuator.voltage_limit`` applied); ``xc0`` its initial state (as the
    simulator's, from the scenario's initial measurement). Continuous forms
    (:data:`CONTINUOUS_CONTROLLERS`):

    * ``passive``: the zero gain (no state);
    * ``backstepping``: a static law of the measurement (no state); the compiled step
      evaluated at each call, which is exact in continuous time since it keeps no state;
    * ``proposed``: states ``xhat1, xhat2, xhat5, xhat6, W_0 .. W_n-1``, the observer
      (eq. 24) and the adaptive law (eq. 67) as ODEs
      (:func:`..controllers.proposed.proposed_controller_rhs`); the funnel makes it time varying
      until ``rho(t)`` has converged (:func:`settled_time`). A funnel violation in "stop"
      mode raises :class:`.scipy_ivp.ClosedLoopError`.

    Any other controller raises :class:`NoContinuousForm` (a ``ValueError``) naming it:
    ESO backstepping advances its observer per sample (a first-order hold), so the
    sampled simulator is its only form.
    """
    cfg = scenario.controller
    label = name or cfg.name
    if cfg.name not in CONTINUOUS_CONTROLLERS:
        raise NoContinuousForm(
            f"controller {cfg.name!r} has no continuous-time form (it is sampled-only: its "
            f"state advances once per sample); continuous forms: "
            f"{', '.join(CONTINUOUS_CONTROLLERS)}"
        )
    if np.any(scenario.sensors.noise_std() > 0.0):
        raise ValueError(
            "sensors: measurement noise has no continuous-time form here; set every noise "
            "std in [sensors] to 0"
        )
    if isinstance(cfg, PassiveConfig):
        gain = control.ss(
            np.zeros((0, 0)),
            np.zeros((0, len(MEASUREMENTS))),
            np.zeros((1, 0)),
            np.zeros((1, len(MEASUREMENTS))),
            inputs=list(MEASUREMENTS),
            outputs=["u"],
            name=label,
        )
        return gain, np.zeros(0)
    require_ideal_sensors_and_no_faults(scenario, "controller_system")
    if len(scenario.vehicle.corners) != 1:
        raise NoContinuousForm(
            f"controller_system: the continuous forms are of a quarter car's controller; "
            f"vehicle.model = {scenario.vehicle.model!r} has {len(scenario.vehicle.corners)} "
            "corners (run it with simulate, or take plant_system)"
        )
    flat = _flat(scenario, True)
    ctrl = compile_controller(flat, initial_measurement(flat, build_model(flat))).compiled[0]
    u_max = scenario.actuator.limit
    params = np.ascontiguousarray(ctrl.params, dtype=np.float64)

    def _raise(t: float, status: int) -> None:
        text = ctrl.status_messages.get(status, f"controller status {status}")
        raise ClosedLoopError(f"{cfg.name} controller stopped at t = {t:.6g} s: {text}")

    if isinstance(cfg, BacksteppingConfig):
        step = ctrl.step
        assert step is not None  # backstepping's compiled step
        state = np.ascontiguousarray(ctrl.initial_state, dtype=np.float64)
        diag = np.zeros(len(ctrl.diagnostic_names))
        ts = scenario.simulation.dt * scenario.simulation.steps_per_sample

        def static_law(t: float, x: FloatArray, y: FloatArray, params_: Any) -> FloatArray:
            ya = np.ascontiguousarray(y, dtype=np.float64)
            u, status = step(float(t), ya, state, params, ts, diag)
            if status != 0:
                _raise(t, status)
            return np.array([min(max(u, -u_max), u_max)])

        law = control.nlsys(None, static_law, inputs=list(MEASUREMENTS), outputs=["u"], name=label)
        return law, np.zeros(0)

    assert isinstance(cfg, ProposedConfig)
    n_w = ctrl.initial_state.shape[0] - N_HEAD
    states = [*OBSERVER_STATE_NAMES, *(f"W_{i}" for i in range(n_w))]
    diag = np.zeros(len(ctrl.diagnostic_names))
    w = np.zeros(max(n_w, 1))

    def evaluate(t: float, zc: FloatArray, y: FloatArray) -> tuple[FloatArray, float]:
        dzc = np.empty(len(states))
        ya = np.ascontiguousarray(y, dtype=np.float64)
        za = np.ascontiguousarray(zc, dtype=np.float64)
        status, u = proposed_controller_rhs(float(t), ya, za, params, u_max, dzc, diag, w)
        if status != 0:
            _raise(t, status)
        return dzc, u

    system = control.nlsys(
        lambda t, x, y, params_: evaluate(t, x, y)[0],
        lambda t, x, y, params_: np.array([evaluate(t, x, y)[1]]),
        inputs=list(MEASUREMENTS),
        outputs=["u"],
        states=states,
        name=label,
    )
    xc0 = np.concatenate([ctrl.initial_state[:N_OBS], ctrl.initial_state[N_HEAD:]])
    return system, xc0


def closed_loop_system(
    scenario: Scenario, *, disturbances: bool = True, name: str | None = None
) -> tuple[control.InterconnectedSystem, FloatArray]:
    """Plant and controller joined by :func:`control.interconnect`: ``(system, x0)``.

    Inputs :data:`ROAD_INPUTS`; outputs :data:`PLANT_OUTPUTS` and ``u`` (V); states the
    plant's then the controller's. A car with several corners (the passive controller
    only): :func:`.vehicle_systems.passive_loop_system`, inputs the road under each wheel,
    outputs :func:`plant_outputs` and the zero commands (names as in :func:`plant_system` and
    :func:`controller_system`); ``x0`` the plant's initial state
    (:func:`..simulator.initial_plant_state`) with the controller's initial state.
    ``disturbances`` as in :func:`plant_system`. Raises :class:`NoContinuousForm` for a
    sampled-only controller.
    """
    cfg = scenario.controller
    if len(scenario.vehicle.corners) != 1:
        if not isinstance(cfg, PassiveConfig):
            raise NoContinuousForm(
                f"controller {cfg.name!r} on the {scenario.vehicle.model} has no "
                "continuous-time form here (only the passive car has one on a car with "
                "several corners); run it with simulate"
            )
        return passive_loop_system(
            scenario, disturbances=disturbances, name=name or f"{cfg.name}_closed_loop"
        )
    plant = plant_system(scenario, disturbances=disturbances)
    ctrl, xc0 = controller_system(scenario)
    system = control.interconnect(
        [plant, ctrl],
        inputs=list(ROAD_INPUTS),
        outputs=[*PLANT_OUTPUTS, "u"],
        states=[*plant.state_labels, *ctrl.state_labels],
        name=name or f"{cfg.name}_closed_loop",
    )
    return system, np.concatenate([initial_plant_state(scenario), xc0])


def settled_time(scenario: Scenario) -> float:
    """When the closed loop is time invariant to 1e-12 (s): 0, or for a controller with
    the prescribed-performance funnel the time ``rho(t) - rho_inf`` (eq. 16) has decayed
    below ``1e-12 rho_inf``. The time :func:`equilibrium` linearises at by default."""
    cfg = scenario.controller
    if isinstance(cfg, FunnelConfig):
        ppf = cfg.ppf
        return math.log((ppf.rho_0 - ppf.rho_inf) / (1e-12 * ppf.rho_inf)) / ppf.phi
    return 0.0


def equilibrium(
    scenario: Scenario,
    *,
    z_s: float | None = None,
    t: float | None = None,
    disturbances: bool = True,
) -> Equilibrium:
    """The equilibrium of the scenario's closed loop on the zero road.

    Found with :func:`control.find_eqpt` from the rest state (``x = 0``, the controller's
    state as it starts there; for a valve with a dead band, if that fails, from the
    spool just past either edge of the overlap, where the valve has a gain). ``t`` (s):
    the time (default :func:`settled_time`); with ``disturbances`` the mass variation and
    lumped disturbances are taken at ``t``.

    ``z_s`` (m): the passive suspension (valve shut) rests wherever the air in the
    closed chamber puts it: one equilibrium per body height ``z_s`` (default 0: the
    static equilibrium, ``P_as = 0``), with ``P_as = (k_s + k_ap) z_s / A_as`` (eqs.
    1, 4, 10; the same for the valve actuator, its spool at 0). A controller regulates
    ``z_s`` to 0 itself: ``z_s`` is refused for it. Raises ``ValueError`` if no
    equilibrium is found.
    """
    cfg = scenario.controller
    passive = isinstance(cfg, PassiveConfig)
    if z_s is not None and not passive:
        raise ValueError(
            f"equilibrium: z_s = {z_s} can only be chosen for the passive suspension; "
            f"controller {cfg.name!r} regulates the body height to 0 itself"
        )
    t_eq = settled_time(scenario) if t is None else float(t)
    rest = scenario.model_copy(update={"initial_state": type(scenario.initial_state)()})
    system, x0 = closed_loop_system(rest, disturbances=disturbances)
    if len(scenario.vehicle.corners) != 1:
        if z_s is not None:
            raise ValueError(
                f"equilibrium: z_s = {z_s} is the quarter car's; the {scenario.vehicle.model} "
                "rests at its static equilibrium"
            )
        return rest_equilibrium(scenario, system, t=t_eq)
    u0 = np.zeros(len(ROAD_INPUTS))
    n = system.nstates
    labels = system.state_labels
    band = scenario.actuator.spool_overlap()[0] if "spool" in labels else 0.0

    def solve(x_start: FloatArray) -> tuple[Any, Any, Any]:
        if passive:  # the height is chosen; dP_as/dt = 0 holds at any pressure at rest
            i_zs = system.output_labels.index("z_s")
            i_pas = labels.index("p_as")
            y0 = np.zeros(system.noutputs)
            y0[i_zs] = 0.0 if z_s is None else float(z_s)
            return control.find_eqpt(
                system,
                x_start,
                u0,
                y0,
                t=t_eq,
                iu=[0, 1],
                iy=[i_zs],
                idx=[i for i in range(n) if i != i_pas],
                return_result=True,
            )
        return control.find_eqpt(system, x_start, u0, t=t_eq, return_result=True)

    # From rest, the spool closed. Inside a dead band the valve has no gain, so a Newton
    # step there cannot find a spool held open (against a pressure disturbance): then
    # start again just past each edge of the overlap.
    starts = [x0]
    if band > 0.0:
        for sign in (1.0, -1.0):
            x_edge = x0.copy()
            x_edge[labels.index("spool")] = sign * (band + 0.01 * (1.0 - band))
            starts.append(x_edge)
    for x_start in starts:
        x_eq, u_eq, result = solve(x_start)
        if x_eq is None or not result.success:
            continue
        x_eq = np.asarray(x_eq, dtype=np.float64)
        u_eq = np.asarray(u_eq, dtype=np.float64)
        residual = float(np.max(np.abs(system._rhs(t_eq, x_eq, u_eq))))
        if residual <= 1e-8 * (1.0 + float(np.max(np.abs(x_eq)))):
            break
    else:
        if x_eq is None or not result.success:
            raise ValueError(
                f"equilibrium: none found for controller {cfg.name!r} at t = {t_eq:g} s "
                f"({getattr(result, 'message', 'no solution')})"
            )
        raise ValueError(
            f"equilibrium: the solver stopped at max |dx/dt| = {residual:.3g} for controller "
            f"{cfg.name!r} at t = {t_eq:g} s; no equilibrium found"
        )
    y = system._out(t_eq, x_eq, u_eq)
    return Equilibrium(
        states=x_eq,
        inputs=u_eq,
        t=t_eq,
        state_names=tuple(system.state_labels),
        valve_voltage=float(y[system.output_labels.index("u")]),
        residual=residual,
        dead_band=band,
        n_plant=len(plant_state_names(scenario)),
    )
