"""Adapters to the tools users already use; each calls the compiled plant and controller.

* :mod:`.scipy_ivp` - right-hand sides for :func:`scipy.integrate.solve_ivp`
  (:func:`passive_rhs`, :func:`proposed_closed_loop`);
* :mod:`.python_control` - :class:`control.NonlinearIOSystem` objects (needs the
  ``control`` extra): :func:`~.python_control.passive_system`,
  :func:`~.python_control.proposed_closed_loop_system`;
* :mod:`.gym_env` - a Gymnasium environment (needs the ``gym`` extra):
  :class:`~.gym_env.PneumaticSuspensionEnv`, :func:`~.gym_env.register_env`.

Only the scipy adapter is imported here; the others import their optional dependency
when their module is imported.
"""

from .scipy_ivp import ClosedLoopError, ProposedClosedLoop, passive_rhs, proposed_closed_loop

__all__ = ["ClosedLoopError", "ProposedClosedLoop", "passive_rhs", "proposed_closed_loop"]
