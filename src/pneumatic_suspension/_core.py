"""The compiled closed loop: fixed-step RK4 on a vehicle, a sampled controller with
zero-order hold, recording and online (memory-free) metric accumulation.

One function, :func:`_run`, serves single runs, batches and every adapter, for every
vehicle model (its compiled functions, :mod:`.vehicles.compiled`, are chosen by the type
of its compiled model) and actuator. It is compiled once per combination of vehicle
model, actuator model and sensor model (ideal or not: :func:`loop_signature`), with the
controller's step passed as a first-class function, so its machine code is cached on
disk and reused for every controller. With ``NUMBA_DISABLE_JIT=1`` the same source runs
as plain Python.

The loop's inputs travel in a few tuples, each built by the part of the run it belongs
to: the vehicle's compiled model (``VehicleModel.compiled``), the controller's
``controllers.runtime.Control``, the ``sensors.Sensing``, the ``recording.Recording``,
the ``online_metrics.OnlineMetrics`` and this module's :class:`Workspace`;
``simulator.py`` assembles them.
"""

from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

import numba
import numpy as np
import numpy.typing as npt
from numba import njit, types

from ._compiling import ensure_compiled, in_package, inlined
from .controllers.interface import STEP_TYPE, VEHICLE_STEP_TYPE
from .controllers.runtime import Control
from .online_metrics import OnlineMetrics, accumulate, sos_step
from .recording import Recording
from .sensors import Sensing, delayed, sense
from .status import CONTROLLER, INTERRUPTED, NON_FINITE, OK
from .vehicles.compiled import exogenous_at, measure, metric_inputs, record, rk4_checked

FloatArray = npt.NDArray[np.float64]


class Workspace(NamedTuple):
    """What the loop and its caller exchange, and the state the loop keeps from one call
    to the next (:data:`SAMPLE`); the loop works on its own copies (:func:`_advance`).
    ``y`` (n_channels,) the measurement, ``vals`` (n_values,) the size of the recorded
    columns after ``t`` (the loop's own scratch), ``u`` / ``u_cmd`` (n_actuators,) the
    applied and the asked commands, ``pending`` (max(delay, 1), n_actuators) the
    commands waiting, ``feedback`` (1,) a plain-Python controller's status at a sample;
    kept between calls: ``held`` (n_channels,) and ``delay_buffer`` (sensor delay + 1,
    n_channels)
    the sensor models' memory, ``zi_paper`` / ``zi_weighted`` (n_acc, n_sections, 2) the
    weighting filters' states, ``progress`` (4,) int64 where a call stopped at a sample
    (step, recorded rows, samples taken, 1 while that sample waits for the caller),
    zeros for a new run (:func:`new_workspace`)."""

    y: FloatArray
    vals: FloatArray
    u: FloatArray
    u_cmd: FloatArray
    pending: FloatArray
    feedback: FloatArray
    held: FloatArray
    delay_buffer: FloatArray
    zi_paper: FloatArray
    zi_weighted: FloatArray
    progress: npt.NDArray[np.int64]


def new_workspace(
    n_channels: int,
    n_values: int,
    n_actuators: int,
    command_delay: int,
    sensor_delay: int,
    metrics: OnlineMetrics,
) -> Workspace:
    """A :class:`Workspace` for a new run of the given sizes (``sensor_delay`` in
    samples, 0 for ideal sensors)."""
    n_acc = metrics.sos_paper.shape[0]
    return Workspace(
        np.empty(n_channels),
        np.empty(n_values),
        np.zeros(n_actuators),
        np.zeros(n_actuators),
        np.zeros((max(command_delay, 1), n_actuators)),
        np.zeros(1),
        np.full(n_channels, math.nan),
        np.zeros((sensor_delay + 1, n_channels)),
        np.zeros((n_acc, metrics.sos_paper.shape[1], 2)),
        np.zeros((n_acc, metrics.sos_weighted.shape[1], 2)),
        np.zeros(4, dtype=np.int64),
    )


@inlined
def _put(rec: FloatArray, rows: npt.NDArray[np.int64], signal: int, j: int, value: float) -> None:
    """``rec[rows[signal], j] = value`` unless the signal is not recorded (row -1)."""
    r = rows[signal]
    if r >= 0:
        rec[r, j] = value


@inlined
def _control(
    corner_step: Any,
    vehicle_step: Any,
    control: Control,
    y: FloatArray,
    y_c: FloatArray,
    u_cmd: FloatArray,
    t: float,
    sample_period: float,
    whole: bool,
) -> int:
    """Run the controller at the sample at t on the measurement ``y`` (``y_c``: scratch
    for a corner's): the commands asked into ``u_cmd``; returns its status (0: fine).
    ``whole``: one corner whose channels are ``y`` in order (the quarter car): its step
    gets ``y`` itself, the unmeasured channels set to NaN there, as a vehicle step's
    are (no copy: 90 of the paper run's ~1470 loop instructions a step)."""
    if control.per_corner != 0 and not whole:
        idx = control.channel_index
        for c in range(idx.shape[0]):
            for i in range(y_c.shape[0]):  # the step gets only what it measures
                y_c[i] = y[idx[c, i]] if control.measured[i] != 0.0 else math.nan
            u_c, status = corner_step(
                t, y_c, control.state[c], control.params[c], sample_period, control.diag[c]
            )
            u_cmd[c] = u_c
            if status != 0:
                return status
        return 0
    for i in range(y.shape[0]):  # the step reads y itself: what it does not measure, NaN
        if control.measured[i] == 0.0:
            y[i] = math.nan
    if control.per_corner != 0:  # whole: one corner whose channels are y in order
        u_c, status = corner_step(
            t, y, control.state[0], control.params[0], sample_period, control.diag[0]
        )
        u_cmd[0] = u_c
        return status
    return vehicle_step(
        t, y, control.state[0], control.params[0], sample_period, control.diag[0], u_cmd
    )


@inlined
def _keep(work, y, u, u_cmd, pending, held, delay_buffer, zi_p, zi_k):
    """Write the loop's own copies back into the workspace (what a call that goes on
    from a sample reads, and what its caller reads: the measurement, the commands)."""
    _copy(y, work.y)
    _copy(u, work.u)
    _copy(u_cmd, work.u_cmd)
    _copy(held, work.held)
    for i in range(pending.shape[0]):
        _copy(pending[i], work.pending[i])
    for i in range(delay_buffer.shape[0]):
        _copy(delay_buffer[i], work.delay_buffer[i])
    for i in range(zi_p.shape[0]):
        for j in range(zi_p.shape[1]):
            _copy(zi_p[i, j], work.zi_paper[i, j])
        for j in range(zi_k.shape[1]):
            _copy(zi_k[i, j], work.zi_weighted[i, j])


@inlined
def _copy(src: FloatArray, dst: FloatArray) -> None:
    """``dst[:] = src`` (1-d, the same size)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


SAMPLE = -1
"""What :func:`_advance` returns (``(SAMPLE, k, n_rows)``) at a sample of a controller
written in plain Python (``Control.external``), and :func:`_run_samples` yields: its
measurement is in ``work.y``; the caller writes the commands into ``work.u_cmd`` and
the status into ``work.feedback[0]`` (the diagnostics into ``control.diag``), and the
next call goes on from that sample (``work.progress``)."""


def _run(
    corner_step,
    vehicle_step,
    control,
    model,
    sensing,
    x,
    dt,
    n_steps,
    work,
    recording,
    metrics,
    abort,
):
    """The closed loop for a compiled controller: :func:`_advance` to the run's end. A
    plain function, not the generator :func:`_run_samples`: a generator keeps its
    locals in memory that every store of the loop may alias, which cost the recorded
    loop a fifth of its speed."""
    return _advance(
        corner_step, vehicle_step, control, model, sensing, x, dt, n_steps, work, recording,
        metrics, abort,
    )  # fmt: skip


def _run_samples(
    corner_step,
    vehicle_step,
    control,
    model,
    sensing,
    x,
    dt,
    n_steps,
    work,
    recording,
    metrics,
    abort,
):
    """The closed loop for a controller in plain Python (a generator: :func:`run_loop`
    drives it): :func:`_advance` from sample to sample, yielding ``(SAMPLE, k, n_rows)``
    at each and, last, the run's ``(status, k, n_rows)``. Resuming a generator costs
    less than a call of the compiled :func:`_run` (whose arguments, every array of the
    model, are converted at each call): a plain-Python sample costs ~7 us, not ~20."""
    while True:
        out = _advance(
            corner_step, vehicle_step, control, model, sensing, x, dt, n_steps, work,
            recording, metrics, abort,
        )  # fmt: skip
        yield out
        if out[0] != SAMPLE:
            return


@njit(inline="always")  # its IR in each caller: compiled and optimised once, there
def _advance(
    corner_step,
    vehicle_step,
    control,
    model,
    sensing,
    x,
    dt,
    n_steps,
    work,
    recording,
    metrics,
    abort,
):
    """Integrate ``n_steps`` RK4 steps of ``dt`` from the state ``x`` at t = 0
    (:func:`run_loop` drives it; ``work`` new, :func:`new_workspace`).

    The controller (:class:`Control`; ``corner_step`` or ``vehicle_step``, the other a
    placeholder) runs every ``n_sub`` steps (sample period ``n_sub*dt``) on the
    vehicle's measurement after the sensor models (``sensing``, :mod:`.sensors`; None:
    ideal sensors, a specialisation that compiles none of them); its commands are
    clipped, held (ZOH) and, with a computation delay, applied that many samples late.
    A controller in plain Python (``control.external``) is run by the caller at each
    sample instead: the loop returns :data:`SAMPLE` there and goes on from that sample
    when called again (``work.progress``). Recording and online metrics
    as :class:`Recording` and :class:`OnlineMetrics`. ``abort[0] != 0`` (set by another
    thread, e.g. a sweep on Ctrl-C) stops the run within 1024 steps (status
    ``INTERRUPTED``).

    Returns ``(status, k, n_rows)``: the status code, the step index ``k`` (time
    ``k*dt``) at which the run ended (``n_steps`` if it completed) and the number of
    recorded rows. A sample at which the controller stops the run (status, or a
    non-finite command) still enters the metrics and the record (the commands held from
    before), so e.g. the funnel crossing shows in ``ppf_min_margin``. ``x`` holds the
    state at ``k*dt`` on return (the offending state if the run stopped).
    """
    n_x = x.shape[0]
    kbuf = np.empty((4, n_x))
    xs = np.empty(n_x)
    # The workspace's arrays copied into arrays of this call's own (written back at every
    # return): the compiler knows that these alias nothing, so it keeps their values in
    # registers between a store and a load; through the caller's arrays, which might
    # alias each other and the outputs, the recorded quarter car ran 30% slower.
    y = work.y.copy()
    n_y = y.shape[0]
    y_c = np.empty(control.channel_index.shape[1])  # one corner's channels
    w = np.empty((len(model.roads), 2))  # the road under each wheel
    m = np.empty(  # the metric inputs: accelerations, ratios, settling displacements
        metrics.sos_paper.shape[0] + metrics.n_ratios + metrics.n_settle
    )
    vals = np.empty(work.vals.shape[0])
    u = work.u.copy()
    u_cmd = work.u_cmd.copy()
    n_u = u.shape[0]
    pending = work.pending.copy()
    held = work.held.copy()
    delay_buffer = work.delay_buffer.copy()
    n_acc = metrics.sos_paper.shape[0]
    zi_p = work.zi_paper.copy()
    zi_k = work.zi_weighted.copy()
    weighted = np.empty((n_acc, 2))
    rec = recording.rec
    rows = recording.rows
    every = recording.every
    n_vals = vals.shape[0]
    diag = control.diag
    n_diag = rows.shape[0] - 1 - n_vals  # every corner's diagnostics
    n_diag_c = n_diag // diag.shape[0] if diag.shape[0] > 0 else 0
    # every signal recorded, in order (the default): no look-up of its row at each store
    # (which took 80 of the recorded quarter car's ~1850 loop instructions a step)
    in_order = rows.shape[0] == rec.shape[0]
    for i in range(rows.shape[0]):
        in_order = in_order and rows[i] == i
    progress = work.progress
    k_start = progress[0]  # int64 (not a literal 0: numba would compile helpers twice)
    n_rows = progress[1]
    n_samples = progress[2]
    waiting = progress[3] != 0  # the caller has run the controller at step k_start
    progress[3] = 0
    if sensing is not None:  # no sensor model: numba prunes every such branch
        table = sensing.table
        noisy = table[0, 0] > 0.0
        plain_sensors = sensing.delay == 0 and sensing.faults.shape[0] == 0
        for i in range(n_y):
            noisy = noisy or table[0, i] > 0.0
            if table[1, i] != 0.0 or table[2, i] != 0.0:
                plain_sensors = False
        if noisy and not waiting and k_start == 0:
            np.random.seed(sensing.seed)  # noqa: NPY002  (numba: per-thread legacy RNG)
    idx = control.channel_index
    whole = idx.shape[0] == 1 and idx.shape[1] == n_y
    for i in range(idx.shape[1]):
        whole = whole and idx[0, i] == i
    delay = control.delay
    n_sub = control.n_sub
    sample_period = n_sub * dt
    exo = exogenous_at(model, k_start * dt, w)
    stop = OK
    end, k_end = OK, n_steps  # the status and the step at which the run stops
    for k in range(k_start, n_steps + 1):
        t = k * dt
        if (k & 1023) == 0 and abort[0] != 0.0 and not waiting:
            end, k_end = INTERRUPTED, k
            break
        aux = measure(model, x, exo, y)  # (at a resumed sample for aux: y was used)
        sampled = waiting or k % n_sub == 0
        status = 0
        if waiting:  # the caller has run the plain-Python controller on this sample
            waiting = False
            status = int(work.feedback[0])  # its commands: in u_cmd, copied above
        elif sampled:
            if sensing is not None:
                if plain_sensors:  # noise only (or nothing): the same draws as sense()
                    if noisy:
                        for i in range(n_y):
                            if table[0, i] > 0.0:
                                y[i] += table[0, i] * np.random.standard_normal()  # noqa: NPY002
                else:
                    sense(y, t, table, noisy, sensing.faults, held)
                    delayed(y, delay_buffer, n_samples)
                n_samples += 1
            if control.external != 0:  # a controller in plain Python: the caller runs it
                progress[0] = k
                progress[1] = n_rows
                progress[2] = n_samples
                progress[3] = 1
                end, k_end = SAMPLE, k
                break
            status = _control(
                corner_step, vehicle_step, control, y, y_c, u_cmd, t, sample_period, whole
            )
        if sampled:
            if status != 0:
                stop = CONTROLLER + status
            else:
                for i in range(n_u):
                    if not math.isfinite(u_cmd[i]):
                        stop = NON_FINITE
                if stop == OK and delay > 0:  # apply the command asked `delay` samples ago
                    slot = (k // n_sub) % delay
                    for i in range(n_u):
                        u[i] = pending[slot, i]
                        pending[slot, i] = min(max(u_cmd[i], control.u_min), control.u_max)
                elif stop == OK:
                    for i in range(n_u):
                        u[i] = min(max(u_cmd[i], control.u_min), control.u_max)
        metric_inputs(model, x, exo, aux, m)
        for i in range(n_acc):
            weighted[i, 0] = sos_step(metrics.sos_paper[i], zi_p[i], m[i])
            weighted[i, 1] = sos_step(metrics.sos_weighted[i], zi_k[i], m[i])
        margin = math.inf
        if control.margin_index >= 0:
            for c in range(diag.shape[0]):
                margin = min(margin, diag[c, control.margin_index])
        accumulate(metrics, t, m, weighted, u, margin)
        # a stopping sample (e.g. the funnel crossing) is kept: metrics and the last row
        if every > 0 and (k % every == 0 or stop != OK) and n_rows < rec.shape[1]:
            j = n_rows
            if in_order:  # written out: a helper for both cases made this slower
                rec[0, j] = t
                # the vehicle's columns straight into the record's (no copy via vals:
                # 46 instructions and ~3% of a recorded quarter-car run)
                record(model, x, exo, aux, m, u, u_cmd, rec[1 : 1 + n_vals, j])
                for c in range(diag.shape[0]):
                    for i in range(n_diag_c):
                        rec[1 + n_vals + c * n_diag_c + i, j] = diag[c, i]
            else:
                record(model, x, exo, aux, m, u, u_cmd, vals)
                _put(rec, rows, 0, j, t)
                for i in range(n_vals):
                    _put(rec, rows, 1 + i, j, vals[i])
                for c in range(diag.shape[0]):
                    for i in range(n_diag_c):
                        _put(rec, rows, 1 + n_vals + c * n_diag_c + i, j, diag[c, i])
            n_rows += 1
        if stop != OK:
            end, k_end = stop, k
            break
        if k == n_steps:
            break
        exo_mid = exogenous_at(model, t + 0.5 * dt, w)
        exo_next = exogenous_at(model, (k + 1) * dt, w)
        plant_status = rk4_checked(model, x, u, exo, exo_mid, exo_next, dt, kbuf, xs)
        exo = exo_next
        if plant_status != OK:
            end, k_end = plant_status, k + 1
            break
    # one exit, so that the write-back is compiled once (not at each of five returns)
    _keep(work, y, u, u_cmd, pending, held, delay_buffer, zi_p, zi_k)
    return end, k_end, n_rows


def run_loop(loop: Any, args: tuple[Any, ...], sample: Any = None) -> tuple[int, int, int]:
    """Drive the loop (``loop``: compiled, its entry point, or the Python function) on
    ``args`` to its end: ``(status, k, n_rows)``. ``sample(k)``: what runs a plain-
    Python controller at the sample of step ``k`` (``Control.external``); then ``loop``
    is :func:`_run_samples`, otherwise :func:`_run`."""
    if sample is None:
        status, k, n_rows = loop(*args)
        return status, k, n_rows
    for status, k, n_rows in loop(*args):
        if status != SAMPLE:
            return status, k, n_rows
        sample(k)
    raise RuntimeError("the closed loop ended without a status")  # pragma: no cover


_F8 = types.float64
_I8 = types.int64
_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_A3 = types.float64[:, :, ::1]
CONTROL_TYPE = types.NamedTuple(
    (_I8, _I8, _A2, _A2, _A2, types.int64[:, ::1], _A1, _I8, _I8, _F8, _F8, _I8), Control
)
WORKSPACE_TYPE = types.NamedTuple(
    (_A1, _A1, _A1, _A1, _A2, _A1, _A1, _A2, _A3, _A3, types.int64[::1]), Workspace
)
SENSING_TYPE = types.NamedTuple((_A2, _I8, _A2, _I8), Sensing)
RECORDING_TYPE = types.NamedTuple((_I8, _A2, types.int64[::1]), Recording)
METRICS_TYPE = types.NamedTuple((_A2, _A2, _A3, _A3, _I8, _I8, _F8), OnlineMetrics)


def loop_signature(key: Any, ideal_sensors: bool, samples: bool = False) -> Any:
    """The loop's signature for a compiled vehicle model of shape ``key``
    (:func:`model_key`; its actuators are part of it) with the sensor models
    (``sensing`` a :class:`Sensing`) or ideal sensors (``None``); ``samples``: of
    :func:`_run_samples` (a plain-Python controller), not :func:`_run`. One object per
    specialisation, however it is asked for, so that :func:`compiled_loop` finds it
    compiled by its id (hashing its argument types costs more than a short run's
    set-up)."""
    return _loop_signature(key, bool(ideal_sensors), bool(samples))


@functools.cache  # bounded: one entry per (vehicle, actuator) model shape and sensor kind
def _loop_signature(key: Any, ideal_sensors: bool, samples: bool) -> Any:
    # a generator's return type is numba's to infer (none here)
    returns = types.none if samples else types.UniTuple(_I8, 3)
    return returns(
        STEP_TYPE,
        VEHICLE_STEP_TYPE,
        CONTROL_TYPE,
        _MODEL_TYPES[key],
        types.none if ideal_sensors else SENSING_TYPE,
        _A1,
        _F8,
        _I8,
        WORKSPACE_TYPE,
        RECORDING_TYPE,
        METRICS_TYPE,
        _A1,
    )


def _shape_key(obj: Any) -> Any:
    """What the numba type of ``obj`` depends on: the classes of its tuples and the
    kinds of its leaves (floats, ints, arrays by dtype, rank, layout and writability)."""
    if isinstance(obj, tuple):
        return (type(obj), *(_shape_key(v) for v in obj))
    if isinstance(obj, np.ndarray):
        f = obj.flags
        return (obj.dtype.str, obj.ndim, f.c_contiguous, f.f_contiguous, f.writeable)
    return type(obj)


_MODEL_TYPES: dict[Any, Any] = {}  # bounded: one per vehicle and actuator class and shape


def model_key(model: Any) -> Any:
    """The shape of a compiled vehicle model (:func:`_shape_key`), the key of its numba
    type (:func:`model_type`), its loop and its signatures: ``numba.typeof`` walks every
    signal (milliseconds, a short sweep run's whole set-up) and a numba type hashes
    slowly, so both are done once per shape."""
    key = _shape_key(model)
    if key not in _MODEL_TYPES:
        _MODEL_TYPES[key] = numba.typeof(model)
    return key


def model_type(model: Any) -> Any:
    """The numba type of a compiled vehicle model (once per shape: :func:`model_key`)."""
    return _MODEL_TYPES[model_key(model)]


@functools.cache  # bounded like _loop_signature
def measurement_signature(key: Any) -> Any:
    """The signature of ``vehicles.compiled._measurement`` (the first measurement) for a
    vehicle model of shape ``key`` (:func:`model_key`): ``(model, t, x, y, w)``."""
    return types.none(_MODEL_TYPES[key], _F8, _A1, _A1, _A2)


_LOOPS: dict[tuple[Any, bool, bool], Any] = {}  # bounded like _loop_signature


def loop_dispatcher(key: Any, ideal_sensors: bool, samples: bool = False) -> Any:
    """The compiled :func:`_run` (``samples``: :func:`_run_samples`; both release the
    GIL, so batches run on threads) for a vehicle model type and sensor kind: a
    dispatcher per specialisation, compiled for its one :func:`loop_signature` on first
    use (:func:`compiled_loop`) and then frozen, so a controller step passed as a
    first-class function never triggers another. Cached on disk for the package's own
    vehicles; a vehicle defined elsewhere (a user's file, whose changes the package's
    cache key does not see) compiles once per process."""
    which = (key, bool(ideal_sensors), bool(samples))
    loop = _LOOPS.get(which)
    if loop is None:
        cached = in_package(key[0])  # the model's NamedTuple class
        loop = _LOOPS[which] = njit(cache=cached, nogil=True)(_run_samples if samples else _run)
    return loop


def compiled_loop(key: Any, ideal_sensors: bool, samples: bool = False) -> Any:
    """The compiled loop (loaded from numba's cache, or compiled, the first time) for a
    vehicle model of shape ``key`` (:func:`model_key`), with ideal sensors (call it with
    ``sensing=None``) or the sensor models; ``samples``: the one for a controller in
    plain Python (:func:`_run_samples`)."""
    loop = loop_dispatcher(key, ideal_sensors, samples)
    signature = loop_signature(key, ideal_sensors, samples)
    ensure_compiled(loop, signature, "the closed loop", freeze=True)
    return loop
