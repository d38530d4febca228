"""python-control systems of a whole car (the half car, the full car): MIMO, every signal
named. Re-exported by :mod:`.python_control` (the ``control`` extra); the guide is
docs/python-control.md.

* :func:`passive_loop_system` - the passive car (every valve shut, ``CORNER_u = 0``)
  with the road under each wheel as its inputs (``WHEEL_z_r`` m, ``WHEEL_z_r_dot`` m/s),
  the outputs of :func:`.python_control.plant_system` and the (zero) commands: what
  :func:`.python_control.closed_loop_system` returns for a car with several corners and
  the passive controller;
* :func:`rest_equilibrium` - its operating point: the static equilibrium (the state at
  rest is the origin by construction: each corner charged for its own load), checked;
* :func:`linear_vehicle` - the linearised car at rest as a MIMO ``StateSpace``: inputs
  the road under each wheel and/or the valve commands (``CORNER_u``, V), outputs the body
  motions and each corner's suspension travel and tyre load (:data:`BODY_OUTPUTS`,
  :data:`CORNER_OUTPUTS`; any of :func:`.python_control.plant_outputs`), by central
  differences of the same compiled right-hand side as the simulator's.

The whole-vehicle controllers (modal skyhook, full LQR) and the per-corner ones on a car
with several corners are sampled-only here: :class:`.python_control.NoContinuousForm`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control
import numpy as np
import numpy.typing as npt

from ..scenario import Scenario
from ..simulator import initial_plant_state, plant_state_names
from .linearization import Equilibrium, linearize
from .road_plant import plant_inputs, plant_system, signal_name

__all__ = ["BODY_OUTPUTS", "CORNER_OUTPUTS", "linear_vehicle", "passive_loop_system",
           "rest_equilibrium"]  # fmt: skip

FloatArray = npt.NDArray[np.float64]

#: The body motions a whole-car response reports (those the vehicle has: the half car
#: no roll): heave acceleration (m/s^2), pitch and roll accelerations (rad/s^2).
BODY_OUTPUTS = ("heave_ddot", "pitch_ddot", "roll_ddot")
#: Per corner: the suspension travel ``CORNER_deflection`` (m) and the dynamic tyre load
#: ``CORNER_F_t`` (N, positive when the tyre unloads).
CORNER_OUTPUTS = ("deflection", "F_t")
#: The input groups of :func:`linear_vehicle`.
INPUT_GROUPS = ("road", "commands")


def _plant(scenario: Scenario, disturbances: bool) -> tuple[Any, int, tuple[str, ...]]:
    plant = plant_system(scenario, disturbances=disturbances)
    names = plant_inputs(scenario)
    n_commands = len(scenario.vehicle.corners)
    return plant, len(names) - n_commands, names


def passive_loop_system(
    scenario: Scenario, *, disturbances: bool = True, name: str | None = None
) -> tuple[control.NonlinearIOSystem, FloatArray]:
    """The passive car with the road as its only inputs: ``(system, x0)`` (module
    docstring); ``x0`` the plant's initial state. ``disturbances`` as in
    :func:`.python_control.plant_system`."""
    plant, n_road, inputs = _plant(scenario, disturbances)
    commands = list(inputs[n_road:])
    zeros = np.zeros(len(commands))

    def full(u: FloatArray) -> FloatArray:
        return np.concatenate([np.asarray(u, dtype=np.float64).reshape(-1), zeros])

    system = control.nlsys(
        lambda t, x, u, params: plant.dynamics(t, x, full(u)),
        lambda t, x, u, params: np.concatenate([plant.output(t, x, full(u)), zeros]),
        inputs=list(inputs[:n_road]),
        states=list(plant.state_labels),
        outputs=[*plant.output_labels, *commands],
        name=name or "passive_closed_loop",
    )
    return system, initial_plant_state(scenario)


def rest_equilibrium(scenario: Scenario, system: Any, *, t: float = 0.0) -> Equilibrium:
    """The static equilibrium of :func:`passive_loop_system` on the flat road: the rest
    state (the vehicle's states are measured from it; the spools closed), its residual
    ``max |dx/dt|`` checked (a ``ValueError`` beyond 1e-8 of the state's scale)."""
    rest = scenario.model_copy(update={"initial_state": type(scenario.initial_state)()})
    x0 = np.asarray(initial_plant_state(rest), dtype=np.float64)
    u0 = np.zeros(system.ninputs)
    residual = float(np.max(np.abs(system._rhs(t, x0, u0))))
    if residual > 1e-8 * (1.0 + float(np.max(np.abs(x0)))):
        raise ValueError(
            f"equilibrium: the {scenario.vehicle.model}'s rest state is not at rest "
            f"(max |dx/dt| = {residual:.3g})"
        )
    band = scenario.actuator.spool_overlap()[0] if "spool" in str(system.state_labels) else 0.0
    return Equilibrium(
        states=x0,
        inputs=u0,
        t=float(t),
        state_names=tuple(system.state_labels),
        valve_voltage=0.0,
        residual=residual,
        dead_band=float(band),
        n_plant=len(plant_state_names(scenario)),
    )


def _default_outputs(scenario: Scenario, available: Sequence[str]) -> list[str]:
    vehicle = scenario.vehicle
    body = [o for o in BODY_OUTPUTS if o in available] or ["z_s_ddot"]
    corners = [
        signal_name(vehicle.corner_name(c, o))
        for c in range(len(vehicle.corners))
        for o in CORNER_OUTPUTS
    ]
    return [*body, *corners]


def linear_vehicle(
    scenario: Scenario,
    *,
    inputs: Sequence[str] = INPUT_GROUPS,
    outputs: Sequence[str] | None = None,
    eps: float = 1e-6,
    name: str | None = None,
) -> control.StateSpace:
    """The car (any vehicle: the quarter car too) linearised at its static equilibrium,
    no disturbances, as a MIMO ``StateSpace`` with named signals.

    ``inputs``: input groups (:data:`INPUT_GROUPS`) or single inputs of
    :func:`.python_control.plant_inputs`: ``"road"`` the height and rate under each
    wheel (``WHEEL_z_r`` m, ``WHEEL_z_r_dot`` m/s; the quarter car ``z_r, z_r_dot``),
    ``"commands"`` each valve's voltage (``CORNER_u`` V; the quarter car ``u``).
    ``outputs`` (default: the body's accelerations ``heave_ddot, pitch_ddot,
    roll_ddot`` (m/s^2, rad/s^2; the quarter car's ``z_s_ddot``), then each corner's
    ``CORNER_deflection`` (m) and ``CORNER_F_t`` (N)): any of
    :func:`.python_control.plant_outputs`. States: every plant state (names of
    :func:`..simulator.plant_state_names`, ``.`` as ``_``). Linearised by
    :func:`.linearization.linearize` (central differences, ``valve="local"``: a spool
    at rest in its dead band has no gain); the scenario's road, disturbances, faults and
    sensor models are left out. The response to a road height under some
    wheels: :func:`.linearization.road_frequency_response` with ``wheels``.
    """
    ideal = type(scenario.sensors)(channels=scenario.sensors.channels)
    quiet = scenario.model_copy(update={"faults": (), "sensors": ideal})
    plant, n_road, names = _plant(quiet, False)
    groups = {"road": list(names[:n_road]), "commands": list(names[n_road:])}
    chosen: list[str] = []
    for item in inputs:
        for n in groups.get(item, [item]):
            if n not in names:
                raise ValueError(
                    f"linear_vehicle: input {item!r} is not one of {', '.join(INPUT_GROUPS)}, "
                    f"{', '.join(names)}"
                )
            if n not in chosen:
                chosen.append(n)
    out_names = (
        list(outputs) if outputs is not None else _default_outputs(scenario, plant.output_labels)
    )
    for o in out_names:
        if o not in plant.output_labels:
            raise ValueError(
                f"linear_vehicle: output {o!r} is not one of {', '.join(plant.output_labels)}"
            )
    eq = rest_equilibrium(scenario, plant)
    lin = linearize(plant, eq, eps=eps)
    cols = [list(lin.input_labels).index(n) for n in chosen]
    rows = [list(lin.output_labels).index(o) for o in out_names]
    a, b, c, d = (np.asarray(m, dtype=np.float64) for m in (lin.A, lin.B, lin.C, lin.D))
    return control.ss(
        a,
        b[:, cols],
        c[rows, :],
        d[np.ix_(rows, cols)],
        inputs=chosen,
        outputs=out_names,
        states=list(lin.state_labels),
        name=name or f"{scenario.vehicle.model}_linear",
    )
