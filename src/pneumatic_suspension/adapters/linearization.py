"""Linearisation of the python-control systems of :mod:`.python_control`.

:class:`Equilibrium` (an operating point, from :func:`.python_control.equilibrium`),
:func:`linearize` (a named ``StateSpace`` by central differences of the system's own
right-hand side) and :func:`road_frequency_response` (the response to the road height).
Re-exported by :mod:`.python_control`; the guide is docs/python-control.md.

**Linearising the valve.** The valve's laws are piecewise smooth, and :func:`linearize`
says what it does at their seams. It differences the right-hand side centrally (``x_i
+- eps max(1, |x_i|)``), so at a kink it returns the mean of the two one-sided slopes,
which is the gain a small sinusoid sees (its describing function). At rest the spool is
at 0 and:

* no dead band (the default valve): the opening is ``s``; filling gives the flow slope
  ``dm/ds = C_s rho0 sqrt(T0/T) p_s phi(p0/p_s)``, venting ``C_e rho0 sqrt(T0/T) p0
  phi(p_atm/p0)`` (ISO 6358). The default ports are sized so both are ``valve_gain U_fs``
  (the slope is then continuous and the linear valve is the ideal model behind the spool
  lag); with other conductances the two differ and the mean is used;
* a dead band ``d > 0``: no flow while ``|s| <= d``, so the small-signal valve gain at
  rest is exactly **zero**: the pressure cannot be moved by a small ``u``, and a
  controller's linearised loop is open (the passive car with the closed chamber's
  stiffness). That is what small road inputs see in the simulator too. ``valve="open"``
  instead takes the spool's column just outside the overlap (the mean of the slopes
  past ``+d`` and ``-d``, opening ``(|s| - d)/(1 - d)``): the large-signal limit of the
  dead band's describing function, what a linear design with a dead-band inverse in
  front of the valve sees. An equilibrium with the valve open (against a constant
  pressure-rate disturbance, :func:`.python_control.equilibrium` with disturbances) is
  smooth and needs neither.

The closed chamber's own stiffness ``n p_abs A_as^2 / V`` (absolute pressure) is in the
linearisation of the valve plant (``dp_as'/dz_s_dot = -n p_abs / (z_as0 + z_s - z_u)``);
the ideal model has none at ``p_as = 0``. The choked/subsonic switch of ISO 6358 is C1
(no seam); the laminar branch (a chamber within 0.1% of the supply or the atmosphere),
the voltage clip at the full-scale voltage and the slew-rate limit are seams too: none is
active at rest (the spool's rate is 0, far inside the slew limit).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import control
import numpy as np
import numpy.typing as npt

__all__ = [
    "ROAD_INPUTS",
    "VALVE_LINEARIZATIONS",
    "Equilibrium",
    "linearize",
    "road_frequency_response",
]

FloatArray = npt.NDArray[np.float64]

ROAD_INPUTS = ("z_r", "z_r_dot")
"""The road inputs: height (m) and its time derivative (m/s)."""


@dataclasses.dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of :func:`closed_loop_system` on a flat road.

    ``states``: the closed-loop state (plant, then controller; names ``state_names``);
    ``inputs``: the road inputs ``(z_r, z_r_dot) = (0, 0)``; ``t`` (s): the time it holds
    at (the system may be time varying); ``valve_voltage`` (V): ``u`` there;
    ``residual``: ``max |dx/dt|`` there (SI units of each state's rate); ``dead_band``:
    the valve's spool overlap (fraction of the stroke; 0 for the ideal actuator), which
    :func:`linearize` needs for ``valve="open"``; ``n_plant``: how many of the states are
    the plant's (the vehicle's and its actuators'; the controller's follow).
    """

    states: FloatArray
    inputs: FloatArray
    t: float
    state_names: tuple[str, ...]
    valve_voltage: float
    residual: float
    dead_band: float
    n_plant: int

    @property
    def plant_state(self) -> FloatArray:
        """The plant's part of the state (the quarter car's ``z_s, z_s_dot, z_u, z_u_dot,
        p_as`` in m, m/s, m, m/s, Pa, and ``spool`` (-) for the valve actuator)."""
        return self.states[: self.n_plant]


VALVE_LINEARIZATIONS = ("local", "open")
"""What :func:`linearize` takes for the valve's spool: the Jacobian at the point, or the
spool's column just outside the dead band."""


def linearize(
    system: control.NonlinearIOSystem,
    point: Equilibrium,
    *,
    eps: float = 1e-6,
    name: str | None = None,
    valve: Literal["local", "open"] = "local",
) -> control.StateSpace:
    """The linearisation of ``system`` at ``point`` (its state, inputs and time) with
    every signal name kept: the inputs, states and outputs of the ``StateSpace`` are
    those of ``system``.

    Central differences of the system's own ``dynamics`` and ``output`` (for the plant,
    the compiled right-hand side): variable ``i`` is stepped by ``+-eps max(1,
    |x_i|)`` in its own unit (m, m/s, Pa, -, V), so a pressure of 1e5 Pa is stepped by
    0.1 Pa and round-off stays below 1e-9 relative; at a kink the result is the mean of
    the two one-sided slopes (the gain of a small sinusoid through it). At a point far
    from an equilibrium (rates of 1e6 Pa/s with an open valve) raise ``eps``: the
    round-off is about ``|dx/dt| 1e-16 / eps``.

    ``valve`` (valve actuator, a state named ``spool``): ``"local"`` (default) is the
    Jacobian at the point, in which a spool resting inside the dead band
    (``|s| <= point.dead_band``) has zero valve gain; ``"open"`` takes the spool's
    column (its effect on the other states and the outputs) as the mean of the slopes
    just past ``+dead_band`` and ``-dead_band``: the valve as it acts once the spool has
    crossed the overlap (the module docstring says when each applies). Without a spool
    or a dead band, or with the spool outside it, both are the same.
    """
    if valve not in VALVE_LINEARIZATIONS:
        raise ValueError(
            f"linearize: valve = {valve!r}; valid: {', '.join(map(repr, VALVE_LINEARIZATIONS))}"
        )
    if not (math.isfinite(eps) and eps > 0.0):
        raise ValueError(f"linearize: eps = {eps} must be a finite step > 0")
    x0 = np.asarray(point.states, dtype=np.float64)
    u0 = np.asarray(point.inputs, dtype=np.float64)

    def jacobian(v0: FloatArray, at: Any) -> tuple[FloatArray, FloatArray]:
        """d(dx/dt)/dv and dy/dv by central differences, ``at(v)`` -> ``(dx/dt, y)``."""
        cols_f, cols_y = [], []
        for i in range(v0.size):
            h = eps * max(1.0, abs(float(v0[i])))
            hi, lo = v0.copy(), v0.copy()
            hi[i] += h
            lo[i] -= h
            (f_hi, y_hi), (f_lo, y_lo) = at(hi), at(lo)
            cols_f.append((f_hi - f_lo) / (hi[i] - lo[i]))
            cols_y.append((y_hi - y_lo) / (hi[i] - lo[i]))
        n_f, n_y = at(v0)[0].size, at(v0)[1].size
        return (
            np.column_stack(cols_f) if cols_f else np.zeros((n_f, 0)),
            np.column_stack(cols_y) if cols_y else np.zeros((n_y, 0)),
        )

    def rhs_out(x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        return (
            np.asarray(system.dynamics(point.t, x, u), dtype=np.float64).reshape(-1),
            np.asarray(system.output(point.t, x, u), dtype=np.float64).reshape(-1),
        )

    a, c = jacobian(x0, lambda x: rhs_out(x, u0))
    b, d = jacobian(u0, lambda u: rhs_out(x0, u))
    labels = list(system.state_labels)
    if valve == "open" and "spool" in labels:
        i = labels.index("spool")
        band = float(point.dead_band)
        if band > 0.0 and abs(float(x0[i])) <= band:
            a_col, c_col = _spool_column_past_dead_band(system, point, i, band, eps)
            a_col[i] = a[i, i]  # the spool's own lag is the same inside and out
            a[:, i] = a_col
            c[:, i] = c_col
    return control.ss(
        a,
        b,
        c,
        d,
        inputs=list(system.input_labels),
        outputs=list(system.output_labels),
        states=labels,
        name=name or f"{system.name}_linearized",
    )


def _spool_column_past_dead_band(
    system: control.NonlinearIOSystem, point: Equilibrium, i: int, band: float, eps: float
) -> tuple[FloatArray, FloatArray]:
    """d(dx/dt)/ds and dy/ds of ``system`` (spool state ``i``) just outside its dead band
    ``band``: the one-sided slopes past ``+band`` and ``-band`` averaged, the other
    states and the inputs held at ``point`` (the same compiled right-hand side)."""

    def at(s: float) -> tuple[FloatArray, FloatArray]:
        x = np.array(point.states, dtype=np.float64)
        x[i] = s
        return (
            np.asarray(system.dynamics(point.t, x, point.inputs), dtype=np.float64),
            np.asarray(system.output(point.t, x, point.inputs), dtype=np.float64),
        )

    f_out, y_out = at(band + eps)
    f_edge, y_edge = at(band)
    g_edge, z_edge = at(-band)
    g_out, z_out = at(-band - eps)
    return (
        ((f_out - f_edge) + (g_edge - g_out)) / (2.0 * eps),
        ((y_out - y_edge) + (z_edge - z_out)) / (2.0 * eps),
    )


def road_frequency_response(
    linear: control.StateSpace,
    frequencies: npt.ArrayLike,
    *,
    outputs: Sequence[str] | None = None,
    name: str | None = None,
    wheels: Mapping[str, float] | None = None,
    input_name: str | None = None,
) -> control.FrequencyResponseData:
    """The response of ``outputs`` to the road height, at ``frequencies`` (Hz).

    One wheel (``wheels`` None: the quarter car's inputs ``z_r`` and ``z_r_dot``): a
    road of height ``Z e^(j w t)`` has the velocity ``j w Z e^(j w t)``, so ``H(j w) =
    H_z_r(j w) + j w H_z_r_dot(j w)`` (per metre of road: the body acceleration in
    1/s^2, the deflection in m/m, F_t in N/m). Several wheels (``wheels``: wheel name ->
    delay in s, the inputs ``WHEEL_z_r`` and ``WHEEL_z_r_dot`` of
    :func:`.python_control.plant_inputs`): one road height ``Z e^(j w t)`` under each of
    them, the wheel of delay ``d`` meeting it ``d`` s later, ``H = sum_wheels e^(-j w d)
    (H_WHEEL_z_r + j w H_WHEEL_z_r_dot)`` (the other wheels on a flat road). Returns a
    ``FrequencyResponseData`` with one input (``input_name``, default ``z_r`` for one
    wheel, ``road`` for several) and the named outputs (for :func:`control.bode_plot`);
    its ``omega`` is in rad/s.
    """
    f = np.asarray(frequencies, dtype=np.float64).ravel()
    if f.size == 0 or not np.all(np.isfinite(f) & (f > 0.0)):
        raise ValueError("road_frequency_response: frequencies must be finite and > 0 Hz")
    names = list(outputs) if outputs is not None else list(linear.output_labels)
    for out in names:
        if out not in linear.output_labels:
            raise ValueError(
                f"road_frequency_response: output {out!r} is not one of "
                f"{', '.join(linear.output_labels)}"
            )
    pairs = {"": 0.0} if wheels is None else {f"{w}_": float(d) for w, d in wheels.items()}
    if not pairs:
        raise ValueError("road_frequency_response: wheels is empty; name at least one wheel")
    for prefix, delay in pairs.items():
        if not (math.isfinite(delay) and delay >= 0.0):
            raise ValueError(f"road_frequency_response: wheel {prefix[:-1]!r} delay {delay} s")
        for inp in ROAD_INPUTS:
            if prefix + inp not in linear.input_labels:
                raise ValueError(
                    f"road_frequency_response: the system has no input {prefix + inp!r} "
                    f"(inputs: {', '.join(linear.input_labels)})"
                )
    omega = 2.0 * np.pi * f
    rows = [linear.output_labels.index(o) for o in names]
    cols = [linear.input_labels.index(p + i) for p in pairs for i in ROAD_INPUTS]
    delays = np.array(list(pairs.values()))
    # G(j w) = C (j w I - A)^-1 B + D for the road columns, solved per frequency
    a, b, c, d = (np.asarray(m, dtype=np.float64) for m in (linear.A, linear.B, linear.C, linear.D))
    b = b[:, cols]
    c = c[rows, :]
    d = d[np.ix_(rows, cols)]
    eye = np.eye(a.shape[0])
    h = np.zeros((len(rows), f.size), dtype=np.complex128)
    for k, w in enumerate(omega):
        g = c @ np.linalg.solve(1j * w * eye - a, b.astype(np.complex128)) + d
        for j, delay in enumerate(delays):
            h[:, k] += np.exp(-1j * w * delay) * (g[:, 2 * j] + 1j * w * g[:, 2 * j + 1])
    label = input_name or ("z_r" if wheels is None else "road")
    return control.FrequencyResponseData(
        h[:, None, :],
        omega,
        inputs=[label],
        outputs=names,
        name=name or f"{linear.name}_road",
    )
