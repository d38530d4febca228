"""The compiled vehicle interface, and the RK4 stepping written once for every vehicle.

A vehicle model implements the dispatched functions below for its compiled model (a
``NamedTuple`` class of its own, the first argument ``model``; numba picks the
implementation by that type when the caller is compiled: ``_compiling.dispatched``).
Shapes: ``x`` the plant state (vehicle states, then the actuators' of every corner),
``u`` (n_corners,) the commands (V) held over the step, ``w`` (n_wheels, 2) the road
height (m) and rate (m/s) under each wheel (:func:`road_inputs`: every compiled model
has a field ``roads``, one compiled road signal per wheel), ``y`` the measurement (the
model's channel table), ``m`` the metric inputs (the model's :class:`~.interface.MetricLayout`),
``vals`` the recorded columns after ``t``. ``exo`` is the model's tuple of exogenous
inputs at one time and ``aux`` what its measurement computes on the way (forces), both
passed back to it untouched.

Every user of a vehicle steps it with :func:`advance` (or the closed loop with
:func:`rk4_checked`): classical RK4 (:func:`rk4_step`), the exogenous inputs evaluated
once per distinct stage time, then the finite and the model's own checks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from .._compiling import dispatched, generic, model_entry
from .._signals import signal_eval
from ..status import NON_FINITE, OK


@dispatched
def exogenous(model: Any, t: float, w: Any) -> Any:
    """The time-dependent inputs at t (s) given the road ``w`` at t (a tuple)."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def rhs(model: Any, x: Any, u: Any, exo: Any, dx: Any) -> None:
    """dx/dt at state ``x`` under the commands ``u`` (V) into ``dx``."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def check(model: Any, x: Any) -> int:
    """A status after a step: ``OK`` or why ``x`` left the valid region (a volume, a
    pressure); the finite check is :func:`rk4_checked`'s."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def measure(model: Any, x: Any, exo: Any, y: Any) -> Any:
    """The noise-free measurement at state ``x`` into ``y``; returns ``aux``."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def metric_inputs(model: Any, x: Any, exo: Any, aux: Any, m: Any) -> None:
    """The metric inputs (accelerations, ratios, settling displacements) into ``m``."""
    raise NotImplementedError  # each model type registers its implementation


@dispatched
def record(model: Any, x: Any, exo: Any, aux: Any, m: Any, u: Any, u_cmd: Any, vals: Any) -> None:
    """The recorded columns after ``t`` into ``vals`` (``u`` applied, ``u_cmd`` asked)."""
    raise NotImplementedError  # each model type registers its implementation


@generic
def road_inputs(model: Any, t: float, w: npt.NDArray[np.float64]) -> None:
    """The road under each wheel at t (s) into ``w`` (n_wheels, 2): height (m), rate
    (m/s), from the compiled model's ``roads`` (a tuple of ``Signal``, one per wheel:
    every compiled model has it)."""
    roads = model.roads
    for i in range(len(roads)):
        w[i, 0], w[i, 1] = signal_eval(roads[i], t)


@generic
def exogenous_at(model: Any, t: float, w: npt.NDArray[np.float64]) -> Any:
    """:func:`exogenous` at t with the model's own road (``w`` is scratch)."""
    road_inputs(model, t, w)
    return exogenous(model, t, w)


@generic
def rk4_step(
    model: Any,
    x: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    exo0: Any,
    exo_mid: Any,
    exo1: Any,
    h: float,
    k: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
) -> None:
    """Classical RK4 step of size h (s) in place on x, u held.

    ``exo0``, ``exo_mid``, ``exo1``: the exogenous inputs at t, t + h/2 and t + h
    (evaluated once each); ``k`` (4, n) and ``xs`` (n,) are scratch, n = ``x.shape[0]``.
    """
    n = x.shape[0]
    rhs(model, x, u, exo0, k[0])
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k[0, i]
    rhs(model, xs, u, exo_mid, k[1])
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k[1, i]
    rhs(model, xs, u, exo_mid, k[2])
    for i in range(n):
        xs[i] = x[i] + h * k[2, i]
    rhs(model, xs, u, exo1, k[3])
    for i in range(n):
        x[i] += h / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])


@generic
def rk4_checked(
    model: Any,
    x: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    exo0: Any,
    exo_mid: Any,
    exo1: Any,
    h: float,
    k: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
) -> int:
    """One :func:`rk4_step`, then the state checks: ``NON_FINITE`` (a state not finite)
    or the model's :func:`check`; x holds the new state in every case."""
    rk4_step(model, x, u, exo0, exo_mid, exo1, h, k, xs)
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return NON_FINITE
    return check(model, x)


@generic
def advance(
    model: Any,
    x: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    k0: int,
    h: float,
    n_steps: int,
    exo: Any,
    k: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
) -> tuple[int, int, Any]:
    """Step the plant ``n_steps`` RK4 steps of h (s) in place on x, commands u held.

    The run starts at step index ``k0`` (time ``k0*h``; step ``i`` spans ``[i*h,
    (i+1)*h]``, so every caller evaluates the same times); ``exo`` is the exogenous
    input at ``k0*h``; ``k`` (4, n), ``xs`` (n,) and ``w`` (n_wheels, 2) are scratch.
    Each step is :func:`rk4_checked`; a status other than ``OK`` stops, x holding that
    state. Returns ``(status, steps_done, exogenous inputs at (k0 + steps_done)*h)``.
    """
    for i in range(n_steps):
        t = (k0 + i) * h
        exo_mid = exogenous_at(model, t + 0.5 * h, w)
        exo_next = exogenous_at(model, (k0 + i + 1) * h, w)
        status = rk4_checked(model, x, u, exo, exo_mid, exo_next, h, k, xs)
        exo = exo_next
        if status != OK:
            return status, i + 1, exo
    return OK, n_steps, exo


@model_entry()
def _plant_rhs(model: Any, t: float, x: Any, u: Any, dx: Any, w: Any) -> None:
    rhs(model, x, u, exogenous_at(model, t, w), dx)


@model_entry()
def _measurement(model: Any, t: float, x: Any, y: Any, w: Any) -> None:
    measure(model, x, exogenous_at(model, t, w), y)


def dynamics(t: float, x: npt.ArrayLike, u: npt.ArrayLike, model: Any) -> npt.NDArray[np.float64]:
    """``f(t, x, u, params)``: dx/dt of the compiled vehicle ``model`` at state ``x``
    under the commands ``u`` (V, one per actuator; a number for one), on its own road
    and disturbances; a new array."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    ua = np.ascontiguousarray(np.atleast_1d(u), dtype=np.float64)
    dx = np.empty(xa.shape[0])
    _plant_rhs(model, float(t), xa, ua, dx, np.empty((len(model.roads), 2)))
    return dx


def measurement(model: Any, t: float, x: npt.ArrayLike, y: npt.NDArray[np.float64]) -> None:
    """The noise-free measurement (every channel) at time t (s), state x into y."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    _measurement(model, float(t), xa, y, np.empty((len(model.roads), 2)))
