"""python-control systems (:class:`control.NonlinearIOSystem`) of the quarter car.

Needs the ``control`` extra (``pip install pneumatic-suspension[control]``).

* :func:`passive_system` - the plant with the valve voltage as its one input ``u`` (V).
  The road, the sprung-mass variation and the disturbances stay inside the model: the
  system is time varying, ``x' = f(t, x, u)`` (:func:`..plant.plant_rhs`). Outputs: the
  measurement vector ``z_s, z_s_dot, z_u, z_u_dot, p_as, z_u_ddot, z_s_ddot``.
* :func:`proposed_closed_loop_system` - the proposed controller's continuous closed loop
  (:func:`.scipy_ivp.proposed_closed_loop`), no inputs; outputs the plant states and the
  valve voltage ``u``.

Simulate with :func:`control.input_output_response`::

    import control, numpy as np
    sys = passive_system(sc)
    T = np.linspace(0.0, 2.0, 2001)
    resp = control.input_output_response(sys, T, 0.0, sc.initial_state.as_array())
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np
import numpy.typing as npt

from ..controllers._base import MEASUREMENTS
from ..plant import N_STATES, STATE_NAMES, dynamics, plant_outputs
from ..scenario import Scenario
from ..simulator import build_model
from .scipy_ivp import proposed_closed_loop

__all__ = ["passive_system", "proposed_closed_loop_system"]

FloatArray = npt.NDArray[np.float64]


def passive_system(scenario: Scenario, *, name: str = "quarter_car") -> control.NonlinearIOSystem:
    """The quarter car as a time-varying ``NonlinearIOSystem`` with input ``u`` (V).

    States :data:`..plant.STATE_NAMES`; outputs the measurement vector (as
    ``controllers.MEASUREMENTS``). With ``u = 0`` it is the passive suspension. The
    scenario's controller is not used; its initial state is
    ``scenario.initial_state.as_array()``.
    """
    model = build_model(scenario)

    def updfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        return dynamics(t, x, u[0], model)

    def outfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        xa = np.ascontiguousarray(x, dtype=np.float64)
        out = plant_outputs(float(t), xa, model)
        return np.array([*xa, out[5], out[4]])

    return control.nlsys(
        updfcn,
        outfcn,
        inputs=["u"],
        states=list(STATE_NAMES),
        outputs=list(MEASUREMENTS),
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

    def outfcn(t: float, x: FloatArray, u: FloatArray, params: Any) -> FloatArray:
        volts, _ = rhs.voltage(t, x)
        return np.append(x[:N_STATES], volts)

    system = control.nlsys(
        updfcn,
        outfcn,
        inputs=[],
        states=list(rhs.state_names),
        outputs=[*STATE_NAMES, "u"],
        name=name,
    )
    return system, z0
