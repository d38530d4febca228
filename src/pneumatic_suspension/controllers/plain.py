"""Controllers written in plain Python: run at each sample while the compiled plant
steps between the samples.

Three forms (``ControllerConfig`` docs):

* **an object**: the config overrides ``controller(plant, sample_period, y0)`` and
  returns an object whose ``step(t, y)`` returns the command (V; a whole-vehicle
  controller: one per actuator) or ``(command, diagnostics)``; a per-corner controller
  gets one object per corner;
* **a function** ``step(t, y) -> command`` registered as the step (two parameters);
* **a step of the compiled signature** (``t, y, state, params, sample_period,
  diagnostics``) that numba cannot compile: called as the compiled one would be.

A ``step(t, y, preview)`` (three parameters, object or function) is also given the
road ahead: a :class:`Preview` (a look-ahead sensor: the profile ahead of each wheel at
the distances it asks, with that sensor's noise).

The closed loop (``_core._run_samples``) yields at each sample (``_core.SAMPLE``);
:class:`Samples` runs the step(s) on the sensed measurement (each corner's channels
gathered, the undeclared ones NaN), writes the commands and the status back, and the
loop goes on from that sample:
the plant, the sensors, the recording and the metrics are the compiled ones. The cost
per sample beyond the user's code is in ``docs/controllers.md`` (``benchmarks/
bench_controllers.py``).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .interface import CompiledController, ControllerContractError

FloatArray = npt.NDArray[np.float64]

# step(t, y) / step(t, y, preview) / step(t, y, state, params, ts, diag[, u])
SIMPLE, PREVIEW, FULL = "simple", "preview", "full"


def step_form(step: Callable[..., Any]) -> str:
    """:data:`SIMPLE` for ``step(t, y)`` (two positional parameters), :data:`PREVIEW`
    for ``step(t, y, preview)`` (three), else :data:`FULL`."""
    try:
        params = inspect.signature(step).parameters.values()
    except (TypeError, ValueError):  # a builtin or an extension: the full form
        return FULL
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return {2: SIMPLE, 3: PREVIEW}.get(len(positional), FULL)


class Preview:
    """The road ahead of each wheel, as a look-ahead sensor (a camera reading the road
    15-20 m ahead) gives it to a controller at a sample.

    ``roads``: the compiled road signal under each wheel; ``speed`` (m/s) the car's
    speed (None: the road has no speed; then only :meth:`at_times`); ``noise_std`` (m)
    the sensor's Gaussian noise on each height, drawn from a stream seeded by ``seed``.
    """

    def __init__(
        self, roads: Sequence[Any], speed: float | None, noise_std: float = 0.0, seed: int = 0
    ) -> None:
        self.roads = tuple(roads)
        self.speed = None if speed is None else float(speed)
        self.noise_std = float(noise_std)
        self._rng = np.random.default_rng(seed)

    def at_times(self, times: npt.ArrayLike, wheel: int = 0) -> FloatArray:
        """The road heights (m) under ``wheel`` at the given (future) times (s), with the
        sensor's noise."""
        from .._signals import evaluate

        z, _ = evaluate(self.roads[wheel], times)
        if self.noise_std > 0.0:
            z = z + self.noise_std * self._rng.standard_normal(z.shape)
        return z

    def ahead(self, t: float, distances: npt.ArrayLike, wheel: int = 0) -> FloatArray:
        """The road heights (m) ``distances`` (m, >= 0) ahead of ``wheel`` at time t (s)."""
        if self.speed is None:
            raise ValueError(
                "preview: this road has no speed (road.speed); read it by time with at_times"
            )
        d = np.asarray(distances, dtype=np.float64)
        return self.at_times(t + d / self.speed, wheel)


def _split(out: Any, n_diag: int, name: str) -> tuple[Any, Any]:
    """``(command, diagnostics or None)`` of what a simple step returned."""
    if isinstance(out, tuple):
        if len(out) != 2:
            raise ControllerContractError(
                f"controller {name!r}: step(t, y) returns a command or (command, "
                f"diagnostics), got a tuple of {len(out)}"
            )
        return out[0], out[1]
    return out, None


class Samples:
    """What runs a plain-Python controller at the loop's samples (``sample(k)``).

    ``compiled`` one :class:`CompiledController` per corner (or one for the vehicle),
    ``control`` and ``work`` the loop's tuples (the measurement is read from
    ``work.y``, the commands written into ``work.u_cmd`` and the status into
    ``work.feedback``), ``dt`` the RK4 step (s).
    """

    def __init__(
        self,
        compiled: Sequence[CompiledController],
        steps: Sequence[Any],
        control: Any,
        work: Any,
        dt: float,
        preview: Preview | None = None,
    ) -> None:
        self.compiled = tuple(compiled)
        self.preview = preview
        self.control = control
        self.work = work
        self.dt = float(dt)
        self.sample_period = control.n_sub * self.dt
        first = self.compiled[0]
        self.name = first.name
        self.vehicle = first.scope == "vehicle"
        self.n_diag = len(first.diagnostic_names)
        self.mask = control.measured != 0.0
        self.index = [np.asarray(row) for row in control.channel_index]
        if first.python is not None:
            self.calls = [c.python.step for c in self.compiled]
        else:
            self.calls = [steps[0]] * len(self.compiled)
        self.form = step_form(self.calls[0])
        if self.form == FULL and first.python is not None:
            raise ControllerContractError(
                f"controller {self.name!r}: its object's step takes t, y (and optionally "
                "preview), not the compiled step's arguments"
            )

    def measurement(self, c: int) -> FloatArray:
        """The sensed measurement controller ``c`` is given (undeclared channels NaN)."""
        y = self.work.y if self.vehicle else self.work.y[self.index[c]]
        return np.where(self.mask, y, math.nan)

    def __call__(self, k: int) -> None:
        t = k * self.dt
        work, control = self.work, self.control
        status = 0
        for c, call in enumerate(self.calls):
            y = self.measurement(c)
            if self.form == FULL:
                state, params, diag = control.state[c], control.params[c], control.diag[c]
                if self.vehicle:
                    status = int(call(t, y, state, params, self.sample_period, diag, work.u_cmd))
                else:
                    u, status = call(t, y, state, params, self.sample_period, diag)
                    work.u_cmd[c] = float(u)
            else:
                out = call(t, y) if self.form == SIMPLE else call(t, y, self.preview)
                u, diagnostics = _split(out, self.n_diag, self.name)
                if self.vehicle:
                    work.u_cmd[:] = np.asarray(u, dtype=np.float64).reshape(-1)
                else:
                    work.u_cmd[c] = float(u)
                if diagnostics is not None:
                    control.diag[c, : self.n_diag] = np.asarray(diagnostics, dtype=np.float64)
            if status != 0:
                break
        work.feedback[0] = float(status)


def check_plain(
    name: str,
    steps: Sequence[Callable[[float, FloatArray], Any]],
    y_true0: FloatArray,
    mask: npt.NDArray[np.bool_],
    channels: Sequence[str],
    ts: float,
    n_diag: int,
    n_u: int | None,
    n_samples: int,
    preview: Preview | None = None,
) -> None:
    """The contract of a ``step(t, y)`` controller (``check_controller``): two fresh
    copies (``steps``: the first two for the drive, a third for the diagnosis) fed the
    same slowly moving measurement give the same commands and diagnostics, bit for bit;
    the commands finite and shaped (a number, or ``n_u`` of them); the diagnostics as
    declared; an undeclared channel not read (a NaN output that the full measurement
    avoids names the channel); a ``step(t, y, preview)`` is given ``preview``. Raises
    ControllerContractError."""

    def fail(message: str) -> ControllerContractError:
        return ControllerContractError(f"check_controller({name!r}): {message}")

    def call(step: Callable[..., Any], t: float, y: FloatArray) -> Any:
        try:
            out = step(t, y.copy()) if preview is None else step(t, y.copy(), preview)
            u, diag = _split(out, n_diag, name)
        except ControllerContractError:
            raise
        except Exception as exc:
            raise fail(f"the step raised {type(exc).__name__}: {exc}") from exc
        shape = () if n_u is None else (n_u,)
        u = np.asarray(u, dtype=np.float64)
        if u.shape != shape and not (n_u is None and u.shape == (1,)):
            raise fail(f"step(t, y) must return {'a number' if n_u is None else f'{n_u} commands'}"
                       f", got shape {u.shape}")  # fmt: skip
        d = np.zeros(0) if diag is None else np.asarray(diag, dtype=np.float64).reshape(-1)
        if diag is not None and d.shape != (n_diag,):
            raise fail(f"step(t, y) gave {d.size} diagnostics; it declares {n_diag}")
        return u.reshape(-1), d

    first, second, fresh = steps
    for k in range(n_samples):
        t = k * ts
        drift = 1.0e-3 * np.sin(0.7 * k + np.arange(len(channels)))
        y_true = y_true0 + drift * np.maximum(np.abs(y_true0), 1.0e-2)
        y = np.where(mask, y_true, math.nan)
        u, d = call(first, t, y)
        u2, d2 = call(second, t, y)
        if not (np.array_equal(u, u2, equal_nan=True) and np.array_equal(d, d2, equal_nan=True)):
            raise fail(
                f"not deterministic: two fresh copies given the same measurements differ "
                f"at t = {t:.6g} s (keep its memory in the object controller() returns)"
            )
        if not np.all(np.isfinite(u)):
            full = call(fresh, t, y_true)[0] if k == 0 else None
            if full is not None and np.all(np.isfinite(full)):
                hidden = [m for m, on in zip(channels, mask, strict=True) if not on]
                raise fail(
                    f"u = {u.tolist()} is NaN at t = {t:.6g} s: the step reads a channel it "
                    f"does not declare (given NaN: {', '.join(hidden)}); add it to measures"
                )
            raise fail(f"u = {u.tolist()} is not finite at t = {t:.6g} s")
        if np.any(np.isnan(d)):
            raise fail(f"diagnostics are NaN at t = {t:.6g} s")
