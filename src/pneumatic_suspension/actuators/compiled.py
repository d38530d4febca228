"""The compiled actuator interface: what a vehicle's dynamics ask of the actuator at
one corner.

Each actuator model (:mod:`.ideal`, :mod:`.valve`) implements these for its compiled
parameters (a ``NamedTuple`` class of its own, the first argument ``act``); a vehicle
calls them and numba picks the implementation by that type when it compiles the
vehicle (``_compiling.dispatched``). The actuator's own states (the valve's spool)
sit in the plant state ``x`` from index ``j``; ``aexo`` is the tuple of
:func:`actuator_exogenous` at the same time.
"""

from __future__ import annotations

from typing import Any

from .._compiling import dispatched


@dispatched
def actuator_exogenous(act: Any, t: float) -> Any:
    """The actuator's time-dependent inputs at t (s) (a tuple; its faults)."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def compression_pressure(act: Any, p_as: float) -> float:
    """The pressure (Pa) the chamber's polytropic law (eq. 8) acts on, given the state
    ``p_as``: ``p_as`` itself for the paper's model, the absolute pressure for a valve
    charged to its static pressure."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def chamber_inflow(
    act: Any,
    p_chamber: float,
    x: Any,
    j: int,
    u: float,
    aexo: Any,
    gas_constant: float,
    gas_temperature: float,
    area: float,
) -> float:
    """``R T m_dot / A_as`` (Pa m/s): the mass flow the actuator puts into the chamber
    under the command ``u`` (V), as eq. 8's volume-rate term; ``p_chamber`` from
    :func:`compression_pressure`."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def actuator_rates(act: Any, x: Any, j: int, u: float, aexo: Any, dx: Any) -> None:
    """The time derivatives of the actuator's own states ``x[j:]`` into ``dx[j:]``."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def actuator_check(act: Any, p_as: float) -> int:
    """A status (``status.OK`` or why the state left the actuator's valid region)."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def actuator_record(act: Any, p_as: float, x: Any, j: int, aexo: Any, vals: Any, i: int) -> int:
    """Write the actuator's recorded columns into ``vals[i:]``; returns the index
    after them."""
    raise NotImplementedError  # each model type registers its implementation
