"""The compiled closed loop: fixed-step RK4 on the plant, a sampled controller with
zero-order hold, recording and online (memory-free) metric accumulation.

One function, :func:`run_closed_loop`, serves single runs, batches and every adapter.
It is compiled once, with the controller step passed as a first-class function, so its
machine code is cached on disk and reused for every controller. With
``NUMBA_DISABLE_JIT=1`` the same source runs as plain Python.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numba
import numpy as np
import numpy.typing as npt
from numba import njit, types

from ._compiling import ensure_compiled, inlined
from ._signals import zero_signal
from .actuator import chamber_mass_flow, ideal_valve
from .controllers.interface import STEP_TYPE
from .parameters import PlantParams
from .plant import (
    N_MEASUREMENTS,
    N_STATES,
    SPOOL,
    PlantModel,
    exogenous_with,
    measure_at,
    relative_tire_force,
    rk4_checked,
)
from .sensors import delayed, sense
from .status import CONTROLLER, INTERRUPTED, NON_FINITE, OK

# Recorded columns (the controller's diagnostics follow them).
RECORD_COLUMNS = (
    "t",
    "z_s",
    "z_s_dot",
    "z_u",
    "z_u_dot",
    "p_as",
    "z_r",
    "z_r_dot",
    "z_s_ddot",
    "z_u_ddot",
    "u",
    "u_cmd",
    "F_t",
    "RSD",
    "RTF",
    "m_s",
    "x5",
)
N_RECORD = len(RECORD_COLUMNS)
# Recorded for the valve actuator only (rows -1 for the ideal one): spool position (-1..1),
# absolute chamber pressure (Pa), mass flow into the chamber (kg/s). The diagnostics
# follow them.
VALVE_COLUMNS = ("spool", "p_abs", "mass_flow")
PLANT_COLUMNS = RECORD_COLUMNS + VALVE_COLUMNS
N_PLANT_COLUMNS = len(PLANT_COLUMNS)

# Online accumulators, one row per metric window.
ACC_COUNT, ACC_SUM_A2, ACC_MAX_A, ACC_SUM_AW2, ACC_SUM_AWK2, ACC_SUM_AWK4 = range(6)
ACC_MAX_RSD, ACC_MAX_RTF, ACC_SUM_U2, ACC_MAX_U, ACC_LAST_VIOLATION = range(6, 11)
ACC_LAST_VIOLATED, ACC_FIRST_T, ACC_LAST_T, ACC_MIN_MARGIN = range(11, 15)
N_ACC = 15


@inlined
def sos_step(sos: npt.NDArray[np.float64], zi: npt.NDArray[np.float64], x: float) -> float:
    """One sample through second-order sections (transposed direct form II, as
    ``scipy.signal.sosfilt``). ``sos`` (n, 6) with a0 = 1, ``zi`` (n, 2) updated."""
    for s in range(sos.shape[0]):
        y = sos[s, 0] * x + zi[s, 0]
        zi[s, 0] = sos[s, 1] * x - sos[s, 4] * y + zi[s, 1]
        zi[s, 1] = sos[s, 2] * x - sos[s, 5] * y
        x = y
    return x


@inlined
def _accumulate(
    acc: npt.NDArray[np.float64],
    windows: npt.NDArray[np.float64],
    t: float,
    a: float,
    aw: float,
    awk: float,
    rsd: float,
    rtf: float,
    u: float,
    z_s: float,
    band: float,
    margin: float,
) -> None:
    for w in range(windows.shape[0]):
        if t < windows[w, 0] or t > windows[w, 1]:
            continue
        r = acc[w]
        if r[ACC_COUNT] == 0.0:
            r[ACC_FIRST_T] = t
        r[ACC_COUNT] += 1.0
        r[ACC_SUM_A2] += a * a
        r[ACC_MAX_A] = max(r[ACC_MAX_A], abs(a))
        r[ACC_SUM_AW2] += aw * aw
        r[ACC_SUM_AWK2] += awk * awk
        r[ACC_SUM_AWK4] += awk * awk * awk * awk
        r[ACC_MAX_RSD] = max(r[ACC_MAX_RSD], abs(rsd))
        r[ACC_MAX_RTF] = max(r[ACC_MAX_RTF], abs(rtf))
        r[ACC_SUM_U2] += u * u
        r[ACC_MAX_U] = max(r[ACC_MAX_U], abs(u))
        if abs(z_s) > band:
            r[ACC_LAST_VIOLATION] = t
            r[ACC_LAST_VIOLATED] = 1.0
        else:
            r[ACC_LAST_VIOLATED] = 0.0
        r[ACC_LAST_T] = t
        r[ACC_MIN_MARGIN] = min(r[ACC_MIN_MARGIN], margin)


@inlined
def _put(
    rec: npt.NDArray[np.float64], rows: npt.NDArray[np.int64], signal: int, j: int, value: float
) -> None:
    """``rec[rows[signal], j] = value`` unless the signal is not recorded (row -1)."""
    r = rows[signal]
    if r >= 0:
        rec[r, j] = value


def _loop(
    step,
    cparams,
    cstate,
    diag,
    model,
    valve,
    x,
    dt,
    n_steps,
    n_sub,
    record_every,
    rec,
    rows,
    u_min,
    u_max,
    sensor_table,
    sensor_delay,
    sensor_faults,
    measured,
    noise_seed,
    windows,
    settle_band,
    margin_index,
    sos_paper,
    sos_wk,
    acc,
    abort,
):
    """Integrate ``n_steps`` RK4 steps of ``dt`` from the state ``x`` at t = 0.

    The controller runs every ``n_sub`` steps (sample period ``n_sub*dt``), its voltage
    clipped to [u_min, u_max] and held. ``x`` has 5 entries (ideal actuator) or 6 (the
    valve's spool last). Column ``j`` of ``rec`` (one row per recorded
    signal, so each signal is contiguous) gets the signals at step ``j*record_every``
    (no recording if ``record_every <= 0``): signal ``i`` (``PLANT_COLUMNS`` then the
    diagnostics) into row ``rows[i]`` of ``rec``, or nowhere if ``rows[i] < 0``; each row
    of ``windows`` (t_start, t_end) accumulates metrics into the same row of ``acc``.
    The controller's measurement passes the sensor models (:mod:`.sensors`: the table
    (3, n) of noise std, bias and resolution, the fault rows, ``sensor_delay`` samples);
    then ``measured[i] == 0`` sets channel ``i`` to NaN (after the noise is drawn, so
    each channel's noise does not depend on the others). ``sensor_table=None``: ideal
    sensors (the controller gets the plant's measurement), a specialisation of its own
    that compiles none of the sensor models. ``valve`` is ``model.params.valve``, or None
    for the ideal actuator: likewise a specialisation without the valve model
    (:mod:`.plant`, ``v``).
    ``abort[0] != 0`` (set by another thread, e.g. a sweep on Ctrl-C) stops the run
    within 1024 steps (status ``INTERRUPTED``).

    Returns ``(status, k, n_rows)``: the status code, the step index ``k`` (time
    ``k*dt``) at which the run ended (``n_steps`` if it completed) and the number of
    recorded rows. A sample at which the controller stops the run (status, or a
    non-finite voltage) still enters the metrics and the record (the voltage held from
    before), so e.g. the funnel crossing shows in ``ppf_min_margin``. ``x`` holds the
    state at ``k*dt`` on return (the offending state if the run stopped).
    """
    p = model.params
    n_x = x.shape[0]
    kbuf = np.empty((4, n_x))
    xs = np.empty(n_x)
    y = np.empty(N_MEASUREMENTS)
    vals = np.empty(N_PLANT_COLUMNS)  # the recorded plant columns of one step
    zi_p = np.zeros((sos_paper.shape[0], 2))
    zi_k = np.zeros((sos_wk.shape[0], 2))
    # Counters start as int64, not as the literal 0: numba would otherwise compile the
    # helpers they are passed to once more for the literal (a cold-compile cost only).
    n_samples = np.int64(0)
    n_rows = np.int64(0)
    if sensor_table is not None:  # no sensor model: numba prunes every such branch
        noisy = sensor_table[0, 0] > 0.0
        plain_sensors = sensor_delay == 0 and sensor_faults.shape[0] == 0
        for i in range(N_MEASUREMENTS):
            noisy = noisy or sensor_table[0, i] > 0.0
            if sensor_table[1, i] != 0.0 or sensor_table[2, i] != 0.0:
                plain_sensors = False
        if noisy:
            np.random.seed(noise_seed)  # noqa: NPY002  (numba: per-thread legacy RNG)
        held = np.full(N_MEASUREMENTS, math.nan)
        delay_buffer = np.zeros((sensor_delay + 1, N_MEASUREMENTS))
    u = 0.0
    u_cmd = 0.0
    n_diag = min(diag.shape[0], rows.shape[0] - N_PLANT_COLUMNS)  # diag may be padded to 1
    sample_period = n_sub * dt
    exo = exogenous_with(0.0, model, valve)
    stop = OK
    for k in range(n_steps + 1):
        t = k * dt
        if (k & 1023) == 0 and abort[0] != 0.0:
            return INTERRUPTED, k, n_rows
        m_s = exo[0]
        f_t, a_s, a_u, _ = measure_at(x, p, exo, y)
        if k % n_sub == 0:
            if sensor_table is not None:
                if plain_sensors:  # noise only (or nothing): the same draws as sense()
                    if noisy:
                        for i in range(N_MEASUREMENTS):
                            if sensor_table[0, i] > 0.0:
                                y[i] += sensor_table[0, i] * np.random.standard_normal()  # noqa: NPY002
                else:
                    sense(y, t, sensor_table, noisy, sensor_faults, held)
                    delayed(y, delay_buffer, n_samples)  # type: ignore[arg-type]
                n_samples += 1
            for i in range(N_MEASUREMENTS):  # the controller gets only what it measures
                if measured[i] == 0.0:
                    y[i] = math.nan
            u_cmd, status = step(t, y, cstate, cparams, sample_period, diag)
            if status != 0:
                stop = CONTROLLER + status
            elif not math.isfinite(u_cmd):
                stop = NON_FINITE
            else:
                u = min(max(u_cmd, u_min), u_max)
        rsd = (x[0] - x[2]) / p.rattle_space
        rtf = relative_tire_force(f_t, exo[1], p)
        aw = sos_step(sos_paper, zi_p, a_s)
        awk = sos_step(sos_wk, zi_k, a_s)
        margin = diag[margin_index] if margin_index >= 0 else math.inf
        _accumulate(acc, windows, t, a_s, aw, awk, rsd, rtf, u, x[0], settle_band, margin)
        # a stopping sample (e.g. the funnel crossing) is kept: metrics and the last row
        if record_every > 0 and (k % record_every == 0 or stop != OK) and n_rows < rec.shape[1]:
            j = n_rows
            vals[0] = t
            for i in range(N_STATES):
                vals[1 + i] = x[i]
            vals[6] = exo[2]
            vals[7] = exo[3]
            vals[8] = a_s
            vals[9] = a_u
            vals[10] = u
            vals[11] = u_cmd
            vals[12] = f_t
            vals[13] = rsd
            vals[14] = rtf
            vals[15] = m_s
            vals[16] = p.effective_area * x[4] / m_s
            n_vals = N_RECORD
            if valve is not None and valve.model != 0.0:  # pruned for the ideal actuator
                p_abs = valve.static_pressure + x[4]
                vals[N_RECORD] = x[SPOOL]
                vals[N_RECORD + 1] = p_abs
                vals[N_RECORD + 2] = chamber_mass_flow(p_abs, x[SPOOL], valve, exo[6], exo[7])
                n_vals = N_PLANT_COLUMNS
            for i in range(n_vals):
                _put(rec, rows, i, j, vals[i])  # type: ignore[arg-type]
            for i in range(n_diag):
                _put(rec, rows, N_PLANT_COLUMNS + i, j, diag[i])  # type: ignore[arg-type]
            n_rows += 1
        if stop != OK:
            return stop, k, n_rows
        if k == n_steps:
            break
        # one step of plant.advance (written out: see plant.rk4_checked)
        exo_mid = exogenous_with(t + 0.5 * dt, model, valve)
        exo_next = exogenous_with((k + 1) * dt, model, valve)
        plant_status = rk4_checked(x, u, p, valve, exo, exo_mid, exo_next, dt, kbuf, xs)
        exo = exo_next
        if plant_status != OK:
            return plant_status, k + 1, n_rows
    return OK, n_steps, n_rows


def _model_type() -> types.Type:
    z = zero_signal()
    fields: dict[str, object] = dict.fromkeys(PlantParams._fields, 1.0)
    fields["valve"] = ideal_valve()
    sample = PlantModel(PlantParams(**fields), z, z, z, z)  # type: ignore[arg-type]
    return numba.typeof(sample)


_F8 = types.float64
_I8 = types.int64
_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
MODEL_TYPE = _model_type()
MEASURE_SIGNATURE = types.none(_F8, _A1, MODEL_TYPE, _A1)
"""Of :func:`plant.measure` (the controllers' first measurement), compiled on first use."""


def loop_signature(ideal_sensors: bool = False, ideal_actuator: bool = False) -> Any:
    """The loop's signature: ``sensor_table`` None (``ideal_sensors``) or an array,
    ``valve`` None (``ideal_actuator``) or the model's :class:`.actuator.ValveParams`.
    One object per specialisation, however it is asked for, so that
    :func:`compiled_loop` finds it compiled by its id (hashing its 27 argument types
    costs more than a short run's set-up)."""
    return _loop_signature(bool(ideal_sensors), bool(ideal_actuator))


@functools.cache
def _loop_signature(ideal_sensors: bool, ideal_actuator: bool) -> Any:
    return types.UniTuple(_I8, 3)(
        STEP_TYPE,
        _A1,
        _A1,
        _A1,
        MODEL_TYPE,
        types.none if ideal_actuator else VALVE_TYPE,
        _A1,
        _F8,
        _I8,
        _I8,
        _I8,
        _A2,
        types.int64[::1],
        _F8,
        _F8,
        types.none if ideal_sensors else _A2,
        _I8,
        _A2,
        _A1,
        _I8,
        _A2,
        _F8,
        _I8,
        _A2,
        _A2,
        _A2,
        _A1,
    )


VALVE_TYPE = numba.typeof(ideal_valve())
LOOP_SIGNATURE = loop_signature()
"""The loop with the sensor models and the valve model (any scenario)."""
PAPER_LOOP_SIGNATURE = loop_signature(ideal_sensors=True, ideal_actuator=True)
"""The loop for ideal sensors and the ideal actuator (the paper's runs): neither model
compiled."""

LOOPS = {
    (sensors, actuator): njit(cache=True, nogil=True)(_loop)
    for sensors in (False, True)
    for actuator in (False, True)
}
"""The compiled :func:`_loop` (releases the GIL, so batches run on threads), keyed by
``(ideal_sensors, ideal_actuator)``: a dispatcher per specialisation, each compiled for
its one :func:`loop_signature` on first use (:func:`compiled_loop`) and then frozen, so
a controller step passed as a first-class function never triggers another."""
run_closed_loop = LOOPS[False, False]
"""The general loop, for :data:`LOOP_SIGNATURE`."""


def compiled_loop(ideal_sensors: bool = False, ideal_actuator: bool = False) -> Any:
    """The compiled loop (loaded from numba's cache, or compiled, the first time) for
    ideal sensors (call it with ``sensor_table=None``) or with the sensor models, and for
    the ideal actuator (``valve=None``) or the model's valve."""
    loop = LOOPS[ideal_sensors, ideal_actuator]
    signature = loop_signature(ideal_sensors, ideal_actuator)
    ensure_compiled(loop, signature, "the closed loop", freeze=True)
    return loop
