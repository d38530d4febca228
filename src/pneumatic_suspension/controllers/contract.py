"""``check_controller``: the controller contract, runnable by a user (as Gymnasium's
``check_env``).

It builds the controller for a scenario (default: the default scenario with this
controller), then calls its step over a few samples along a slowly moving measurement
and checks, raising :class:`~.interface.ControllerContractError` naming what is wrong:

* the declarations: ``measures`` from :data:`~.interface.MEASUREMENTS` (a whole-vehicle
  controller: from the vehicle's channels), diagnostics unique identifiers that are not
  recorded columns, status codes > 0 with messages;
* the packed data: ``params`` and ``initial_state`` 1-D float64 arrays, no NaN, the
  state finite; the diagnostics as declared;
* each call: returns ``(float, int)`` (a whole-vehicle step: an ``int``, the commands
  written into its ``u``); the commands finite; the status 0 or declared;
  the measurement not written; the new state finite and the state written in place
  (nothing past its end); nothing written past the declared diagnostics; an undeclared
  channel not read (the step is given NaN there: a NaN voltage or state that a full
  measurement avoids names the channel);
* determinism: the same ``(t, y, state)`` gives the same voltage, status, new state and
  diagnostics, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..scenario import Scenario, load_scenario
from ..simulator import build_model, initial_measurement
from .interface import (
    MEASUREMENTS,
    CompiledController,
    ControllerConfig,
    ControllerContractError,
    controller_from_dict,
)
from .plain import FULL, PREVIEW, Preview, check_plain, step_form
from .runtime import compile_controller, jit_step

_GUARD = 16
_SENTINEL = -1.2345678912345678e301

Floats = npt.NDArray[np.float64]


def _fail(name: str, message: str) -> ControllerContractError:
    return ControllerContractError(f"check_controller({name!r}): {message}")


def _check_array(name: str, label: str, a: Any, *, finite: bool) -> None:
    if not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.ndim != 1:
        shown = f"{type(a).__name__} {getattr(a, 'dtype', '')} {getattr(a, 'shape', '')}"
        raise _fail(name, f"{label} must be a 1-D float64 array, got {shown.strip()}")
    bad = ~np.isfinite(a) if finite else np.isnan(a)
    if np.any(bad):
        raise _fail(name, f"{label} has {'non-finite' if finite else 'NaN'} entries at "
                    f"{np.flatnonzero(bad).tolist()[:8]}")  # fmt: skip


def _check_declared(
    name: str, ctrl: CompiledController, columns: Sequence[str], channels: Sequence[str]
) -> None:
    diag = ctrl.diagnostic_names
    clash = sorted(set(diag) & {"t", *columns})
    if clash:
        raise _fail(name, f"diagnostics {clash} clash with recorded columns; rename them")
    if len(set(diag)) != len(diag):
        raise _fail(name, f"diagnostics repeat a name: {diag}")
    unknown = [m for m in ctrl.measures if m not in channels]
    if unknown:
        raise _fail(name, f"measures {unknown} not in {tuple(channels)}")
    if not -1 <= ctrl.margin_index < len(diag):
        raise _fail(name, f"margin_index {ctrl.margin_index} outside its diagnostics")


def _call(
    name: str,
    step: Any,
    t: float,
    y: Floats,
    state: Floats,
    params: Floats,
    ts: float,
    n_d: int,
    n_u: int | None = None,
) -> tuple[Floats, int, Floats, Floats]:
    """One step on guarded copies; returns (commands, status, new state, diagnostics).
    ``n_u``: a whole-vehicle step's command count (None: a per-corner step)."""
    n_s = state.shape[0]
    s_buf = np.full(n_s + _GUARD, _SENTINEL)
    s_buf[:n_s] = state
    d_buf = np.full(n_d + _GUARD, _SENTINEL)
    d_buf[:n_d] = 0.0
    y_in = y.copy()
    u_buf = np.full((n_u or 0) + _GUARD, _SENTINEL)
    try:
        if n_u is None:
            out = step(t, y_in, s_buf[:n_s], params, ts, d_buf[:n_d])
        else:
            out = step(t, y_in, s_buf[:n_s], params, ts, d_buf[:n_d], u_buf[:n_u])
    except Exception as exc:
        raise _fail(name, f"the step raised {type(exc).__name__}: {exc}") from exc
    if n_u is not None:
        if not isinstance(out, int | np.integer):
            raise _fail(name, f"the vehicle step must return its status (an int), got {out!r}")
        status = out
        if np.any(u_buf[n_u:] != _SENTINEL):
            raise _fail(name, f"the step wrote past its {n_u} commands")
        u = u_buf[:n_u].copy()
    else:
        if not (isinstance(out, tuple) and len(out) == 2):
            raise _fail(name, f"the step must return (u, status), got {out!r}")
        u0, status = out
        if not isinstance(u0, float | np.floating) or not isinstance(status, int | np.integer):
            raise _fail(name, f"the step must return (float, int), got ({u0!r}, {status!r})")
        u = np.array([float(u0)])
    if np.any(s_buf[n_s:] != _SENTINEL):
        raise _fail(name, f"the step wrote past the end of its state (length {n_s})")
    if np.any(d_buf[n_d:] != _SENTINEL):
        raise _fail(name, f"the step wrote diagnostics past its {n_d} declared ones; declare them")
    if not np.array_equal(y_in, y, equal_nan=True):
        raise _fail(name, "the step wrote into the measurement y (it is read-only)")
    return u, int(status), s_buf[:n_s].copy(), d_buf[:n_d].copy()


def _shown(u: Floats) -> str:
    return repr(float(u[0])) if u.shape == (1,) else repr(u.tolist())


def check_controller(
    config: ControllerConfig | dict[str, Any] | str,
    *,
    scenario: Scenario | dict[str, Any] | None = None,
    n_samples: int = 20,
) -> CompiledController:
    """Check that ``config`` keeps the controller contract; raise
    :class:`ControllerContractError` naming what is wrong, or return the compiled
    controller.

    ``scenario``: the set-up it is built for (default: the default scenario with this
    controller); ``n_samples``: the number of samples the step is driven over.
    """
    cfg = controller_from_dict(config)
    name = cfg.name
    if scenario is None:
        sc = load_scenario({"controller": cfg})
    else:
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        sc = sc.replace(controller=cfg)
    model = build_model(sc)
    y_all = initial_measurement(sc, model)
    run = compile_controller(sc, y_all)
    ctrl = run.compiled[0]  # a per-corner controller: checked at the first corner
    vehicle_scope = ctrl.scope == "vehicle"
    channels = [ch.name for ch in run.channels] if vehicle_scope else list(MEASUREMENTS)
    columns = [c.name for c in sc.vehicle.record_columns(sc.actuator)]
    _check_declared(name, ctrl, columns, channels)
    _check_array(name, "params", ctrl.params, finite=False)
    _check_array(name, "initial_state", ctrl.initial_state, finite=True)
    step, compiled = jit_step(ctrl)
    ts = sc.simulation.dt * sc.simulation.steps_per_sample
    y_true0 = y_all if vehicle_scope else y_all[run.control.channel_index[0]]
    mask = ctrl.measured_mask(channels) != 0.0
    state = ctrl.initial_state.copy()
    n_d = len(ctrl.diagnostic_names)
    n_u = len(sc.vehicle.corners) if vehicle_scope else None
    allowed = {0, *ctrl.status_messages}
    if not compiled and (ctrl.python is not None or step_form(step) != FULL):
        copies = [
            c.python.step if c.python is not None else step
            for c in (ctrl, *(compile_controller(sc, y_all).compiled[0] for _ in range(2)))
        ]
        preview = None
        if step_form(copies[0]) == PREVIEW:
            preview = Preview(model.roads, getattr(sc.road, "speed", None))
        check_plain(name, copies, y_true0, mask, channels, ts, n_d, n_u, n_samples, preview)
        return ctrl
    for k in range(n_samples):
        t = k * ts
        # a slowly moving measurement near the initial one (each channel its own rate)
        drift = 1.0e-3 * np.sin(0.7 * k + np.arange(len(channels)))
        y_true = y_true0 + drift * np.maximum(np.abs(y_true0), 1.0e-2)
        y = np.where(mask, y_true, math.nan)
        u, status, new_state, diag = _call(name, step, t, y, state, ctrl.params, ts, n_d, n_u)
        again = _call(name, step, t, y, state, ctrl.params, ts, n_d, n_u)
        same = (
            np.array_equal(u, again[0], equal_nan=True)
            and status == again[1]
            and np.array_equal(new_state, again[2], equal_nan=True)
            and np.array_equal(diag, again[3], equal_nan=True)
        )
        if not same:
            raise _fail(
                name,
                f"not deterministic: the same (t = {t:.6g} s, y, state) gave different "
                "outputs (keep all memory in `state`)",
            )
        if status not in allowed:
            raise _fail(
                name,
                f"the step returned status {status} at t = {t:.6g} s; declared: "
                f"{sorted(allowed)} (add it to status_messages)",
            )
        if status != 0:
            break  # a declared stop (e.g. a funnel crossing): the run would end here
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(new_state))):
            what = f"u = {_shown(u)}" if not np.all(np.isfinite(u)) else "its new state"
            full = _call(name, step, t, y_true, state, ctrl.params, ts, n_d, n_u)
            if np.all(np.isfinite(full[0])) and np.all(np.isfinite(full[2])):
                hidden = [m for m, on in zip(channels, mask, strict=True) if not on]
                raise _fail(
                    name,
                    f"{what} is NaN at t = {t:.6g} s: the step reads a channel it does not "
                    f"declare (given NaN: {', '.join(hidden)}); add it to measures",
                )
            raise _fail(name, f"{what} is not finite at t = {t:.6g} s")
        if np.any(np.isnan(diag)):
            bad = [d for d, v in zip(ctrl.diagnostic_names, diag, strict=True) if np.isnan(v)]
            raise _fail(name, f"diagnostics {bad} are NaN at t = {t:.6g} s")
        state = new_state
    return ctrl
