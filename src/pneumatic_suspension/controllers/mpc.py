"""``mpc``: linear model predictive control of a corner with its valve, with road preview
(docs/controllers.md, "mpc").

A controller in plain Python (:mod:`.plain`): at each sample it estimates the state,
reads the road ahead and solves a QP with OSQP (``pip install
'pneumatic-suspension[mpc]'``), warm-started from the previous sample's solution, the
matrix factorised once when the run is built; only ``q``, ``l`` and ``u`` change.

* **model** (:mod:`.mpc_model`): the corner's quarter car linearised at the static
  state with its actuator (the valve's spool lag, its ISO 6358 flow gain at the static
  charge and the chamber's gas stiffness at the absolute pressure; the ideal actuator
  of eq. 8), the comfort filter, the command delay (``command_delay`` samples; unset:
  the ECU's, ``simulation.command_delay``, read by :meth:`MpcConfig.for_simulation`),
  discretised by the zero-order hold at the sample period;
* **cost**: the weighted body acceleration, the travel, the dynamic tyre load, the
  command and its rate over ``horizon`` s (blocked into ``moves`` commands), then the
  infinite-horizon cost-to-go of the unconstrained problem (``terminal_cost``);
* **limits**: hard ``|u| <= voltage limit`` and ``|du| <= command_rate_limit h`` per
  sample; soft (slack) suspension travel ``|z_s - z_u| <= travel_limit z_R`` and chamber
  pressure (``pressure_headroom`` of the valve's range kept free at each end);
* **preview** (``preview = true``): the road ahead of the wheel over ``preview_distance``
  m from the look-ahead sensor (``step(t, y, preview)``, with the sensor's noise
  ``sensors.preview_noise``), kept on a grid of arrival times and averaged over the
  samples that see the same patch (``preview_averaging``); without it the road is held
  at its current height;
* **state**: measured ``deflection, z_s_dot, z_u_dot, p_as``; the tyre deflection from
  the wheel's equation (the measured ``z_u_ddot``: ``k_t delta + c_t delta' = F_t``
  integrated over the sample); the spool from the commands sent (its lag, slew rate and
  clip, with the delay); the comfort filter's state predicted by the model;
* **output**: the spool's overlap inverted (``v`` past the dead band, the sent voltage
  ``sign(v) d U_fs + (1 - d) v``), clipped to the voltage limit.

Per corner: each corner's own model and its own wheel's preview (``CornerParameters.index``
names the wheel). Whole-vehicle preview (the rear axle reusing what the front wheels
felt) needs a whole-vehicle controller: :class:`RoadAhead`
is the road a corner's QP reads, which a whole-vehicle variant feeds from the front
wheel's estimated road (``z_u - delta``) delayed by the wheelbase over the speed.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field

from ..vehicles.interface import CornerParameters
from .interface import ControllerConfig, Y, register_controller
from .mpc_model import (
    CondensedQP,
    DiscreteDesign,
    actuator_kind,
    condense,
    discrete_design,
    solve_dare,
)

if TYPE_CHECKING:
    from ..scenario import SimulationSettings

FloatArray = npt.NDArray[np.float64]


def _osqp() -> Any:
    try:
        import osqp
    except ImportError:
        raise ValueError(
            "controller 'mpc' solves its QP with OSQP, which is not installed: "
            "pip install 'pneumatic-suspension[mpc]'"
        ) from None
    return osqp


class MpcConfig(ControllerConfig):
    """Linear MPC of the corner with its valve (OSQP), optionally with road preview."""

    name: Literal["mpc"] = "mpc"
    horizon: float = Field(
        0.4, gt=0.0, le=10.0, description="prediction horizon (s), whole samples"
    )
    moves: int = Field(
        16, ge=1, le=2000,
        description="commands over the horizon (blocked: the first one sample long, then "
        "growing; >= the horizon's samples: one per sample)",
    )  # fmt: skip
    preview: bool = Field(True, description="read the road ahead (the look-ahead sensor)")
    preview_distance: float = Field(
        10.0, gt=0.0, le=200.0, description="how far ahead of the wheel the sensor reads (m)"
    )
    preview_averaging: bool = Field(
        True, description="average the readings of the same road patch over the samples"
    )
    road_knot_period: float = Field(
        0.005, gt=0.0, le=1.0,
        description="spacing of the road heights the QP is given, in arrival time (s); "
        "rounded to whole samples",
    )  # fmt: skip
    comfort_weighting: Literal["wk", "paper"] = Field(
        "wk", description="comfort filter of the body acceleration: 'wk' (ISO 2631-1 Wk "
        "without its 100 Hz band limit) or 'paper' (eq. 98)",
    )  # fmt: skip
    q_acc: float = Field(
        1.0, ge=0.0, le=1.0e9, description="weight on the weighted body acceleration^2 (s^4/m^2)"
    )
    q_travel: float = Field(
        0.1, ge=0.0, le=1.0e9, description="weight on (deflection / rattle space)^2 (-)"
    )
    q_tire: float = Field(
        0.1, ge=0.0, le=1.0e9, description="weight on (dynamic tyre load / static load)^2 (-)"
    )
    r_u: float = Field(
        1.0e-3, gt=0.0, le=1.0e9, description="weight on (command / voltage limit)^2 (-)"
    )
    r_du: float = Field(
        1.0e-7, ge=0.0, le=1.0e9,
        description="weight on (command rate / voltage limit)^2 (s^2)",
    )  # fmt: skip
    voltage_limit: float | None = Field(
        None, gt=0.0, le=1000.0,
        description="hard limit on |u| (V); unset: the actuator's (the valve: at most its "
        "full-scale voltage), 10 V if it has none",
    )  # fmt: skip
    command_rate_limit: float | None = Field(
        None, gt=0.0, le=1.0e9,
        description="hard limit on the command's rate (V/s); unset: the valve's spool slew "
        "rate x its full-scale voltage, none for the ideal actuator",
    )  # fmt: skip
    travel_limit: float = Field(
        0.8, gt=0.0, le=10.0, description="soft limit on |z_s - z_u| (fraction of rattle space)"
    )
    pressure_headroom: float = Field(
        0.25, ge=0.0, lt=1.0,
        description="soft limit on the chamber pressure: this fraction of the valve's range "
        "(atmosphere to charge, charge to supply) kept free at each end (-)",
    )  # fmt: skip
    slack_weight: float = Field(
        1.0e3, gt=0.0, le=1.0e12, description="weight of the soft limits' slack (-)"
    )
    terminal_cost: bool = Field(
        True, description="the unconstrained infinite-horizon cost-to-go at the horizon"
    )
    command_delay: int | None = Field(
        None, ge=0, le=100,
        description="samples between a command and its application the design assumes; "
        "unset: the scenario's simulation.command_delay (a design for a delay the loop "
        "does not have: set it)",
    )  # fmt: skip
    dead_band: float | None = Field(
        None, ge=0.0, lt=1.0,
        description="the spool overlap the command inverts (-); unset: the actuator's",
    )  # fmt: skip
    max_iter: int = Field(200, ge=1, le=100000, description="OSQP iterations per sample")
    eps_abs: float = Field(1.0e-4, gt=0.0, le=1.0, description="OSQP absolute tolerance")
    eps_rel: float = Field(1.0e-4, ge=0.0, le=1.0, description="OSQP relative tolerance")
    rho: float = Field(
        2.0e-3, gt=0.0, le=1.0e6, description="OSQP ADMM step (fixed: no refactorisation)"
    )
    warm_start: bool = Field(True, description="start OSQP from the previous sample's solution")

    measures: ClassVar[tuple[str, ...]] = (
        "z_s_dot", "z_u_dot", "p_as", "z_u_ddot", "deflection",
    )  # fmt: skip
    diagnostics: ClassVar[tuple[str, ...]] = (
        "v_demand", "osqp_iterations", "travel_slack", "pressure_slack",
        "tire_deflection_hat", "spool_hat", "road_rate_ahead",
    )  # fmt: skip

    @property
    def design_delay(self) -> int:
        """The command delay the design assumes (samples): ``command_delay``, unset 0 (the
        simulator fills it from ``simulation.command_delay``: :meth:`for_simulation`)."""
        return 0 if self.command_delay is None else self.command_delay

    def for_simulation(self, simulation: SimulationSettings) -> MpcConfig:
        """With ``command_delay`` unset: the scenario's ``simulation.command_delay``."""
        if self.command_delay is not None:
            return self
        return self.model_copy(update={"command_delay": int(simulation.command_delay)})

    def controller(self, plant: CornerParameters, sample_period: float, y0: FloatArray) -> Any:
        """The running MPC of this corner (:class:`MpcController`); with ``preview`` its
        step reads the road ahead (``step(t, y, preview)``)."""
        _osqp()
        design = mpc_design(self, plant, float(sample_period))
        ctrl = MpcController(self, design, plant)
        return ctrl if self.preview else _NoPreview(ctrl)


class MpcDesign:
    """What a run of ``mpc`` is built from (cached per config, corner and sample
    period): the discrete model, the condensed QP, the LQ gain, the limits."""

    def __init__(self, cfg: MpcConfig, plant: CornerParameters, h: float) -> None:
        kind = actuator_kind(plant)
        act = plant.actuator
        band, full_scale = act.spool_overlap()
        self.dead_band = band if cfg.dead_band is None else cfg.dead_band
        self.full_scale = full_scale
        limit = min(act.limit, math.inf if cfg.voltage_limit is None else cfg.voltage_limit)
        if kind == "valve":
            limit = min(limit, full_scale)
        self.u_limit = 10.0 if math.isinf(limit) else limit
        d = self.dead_band
        self.v_max = max((self.u_limit - d * full_scale) / (1.0 - d), 1.0e-6)
        rate = cfg.command_rate_limit
        if rate is None and kind == "valve" and getattr(act, "spool_slew_rate", None):
            rate = act.spool_slew_rate * full_scale  # type: ignore[attr-defined]
        self.dv_max = math.inf if rate is None else rate * h
        steps = int(round(cfg.horizon / h))
        if steps < 1:
            raise ValueError(
                f"controller.horizon = {cfg.horizon} s is shorter than the sample period "
                f"{h} s (valid: >= one sample)"
            )
        self.h, self.steps = h, steps
        self.knot_steps = max(1, int(round(cfg.road_knot_period / h)))
        weights = (cfg.q_acc, cfg.q_travel, cfg.q_tire, cfg.r_u, cfg.r_du)
        self.model: DiscreteDesign = discrete_design(
            plant, h, delay=cfg.design_delay, weighting=cfg.comfort_weighting,
            weights=weights, command_scale=self.u_limit,
        )  # fmt: skip
        self.terminal, self.gain = solve_dare(self.model)
        pressure = None
        if kind == "valve":
            p0, f = act.static_pressure, cfg.pressure_headroom  # type: ignore[attr-defined]
            p_atm, p_s = act.atmospheric_pressure, act.supply_pressure  # type: ignore[attr-defined]
            pressure = (-(1.0 - f) * (p0 - p_atm), (1.0 - f) * (p_s - p0))
        self.qp: CondensedQP = condense(
            self.model, horizon=steps, moves=cfg.moves, knot_steps=self.knot_steps,
            terminal=self.terminal if cfg.terminal_cost else None, v_max=self.v_max,
            dv_max=self.dv_max, travel=cfg.travel_limit * plant.rattle_space,
            pressure=pressure, slack_weight=cfg.slack_weight,
        )  # fmt: skip
        # the valve's spool, as the plant moves it (for the state estimate)
        self.spool = None
        if kind == "valve":
            slew = getattr(act, "spool_slew_rate", None)
            self.spool = (
                float(act.spool_time_constant),  # type: ignore[attr-defined]
                math.inf if slew is None else float(slew),
            )
        # the tyre deflection's filter k_t delta + c_t delta' = F_t (first-order hold)
        lam = plant.tire_stiffness / max(plant.tire_damping, 1.0e-12)
        decay = math.exp(-lam * h)
        self.tire = (decay, 1.0 - decay, 1.0 - (1.0 - decay) / (lam * h))


@functools.lru_cache(maxsize=32)
def mpc_design(cfg: MpcConfig, plant: CornerParameters, h: float) -> MpcDesign:
    """The design of ``cfg`` for the corner ``plant`` at the sample period ``h`` (s)."""
    return MpcDesign(cfg, plant, h)


class RoadAhead:
    """The road ahead of a wheel as the QP reads it: heights on a grid of arrival times
    (every ``period`` s), from readings up to ``window`` s ahead, each grid point the mean
    of every reading of it (``averaging``) or the latest. :meth:`knots` interpolates
    the heights at given times ahead, held beyond the window.

    A reading is ``read(times) -> heights`` (m) at absolute times (s): the look-ahead
    sensor's ``preview.at_times``, or for a rear wheel the front wheel's road estimate
    delayed by the wheelbase over the speed."""

    def __init__(self, period: float, window: float, averaging: bool) -> None:
        self.period = float(period)
        self.window = float(window)
        self.averaging = averaging
        self.size = int(math.ceil(window / period)) + 4
        self.sums = np.zeros(self.size)
        self.counts = np.zeros(self.size)
        self.top = -1  # the highest grid index read so far

    def observe(self, t: float, read: Callable[[FloatArray], FloatArray]) -> None:
        """Read the grid points from ``t`` to ``t + window`` (s)."""
        first = int(math.ceil(t / self.period - 1e-9))
        last = int(math.floor((t + self.window) / self.period + 1e-9))
        if last < first:
            return
        idx = np.arange(first, last + 1)
        slot = idx % self.size
        fresh = idx > self.top
        self.sums[slot[fresh]] = 0.0
        self.counts[slot[fresh]] = 0.0
        z = np.asarray(read(idx.astype(np.float64) * self.period), dtype=np.float64)
        if self.averaging:
            self.sums[slot] += z
            self.counts[slot] += 1.0
        else:
            self.sums[slot] = z
            self.counts[slot] = 1.0
        self.top = max(self.top, last)

    def knots(self, t: float, ahead: FloatArray) -> FloatArray:
        """The heights (m) at ``t + ahead`` (s): linear between the grid points, held
        beyond the last one read."""
        lo = int(math.floor(t / self.period + 1e-9))
        idx = np.arange(max(lo, self.top - self.size + 1), self.top + 1)
        slot = idx % self.size
        ok = self.counts[slot] > 0.0
        idx, slot = idx[ok], slot[ok]
        if idx.size == 0:
            return np.zeros_like(ahead)
        return np.interp(t + ahead, idx * self.period, self.sums[slot] / self.counts[slot])


class MpcController:
    """One corner's running MPC (module docstring): ``step(t, y, preview)`` -> ``(u,
    diagnostics)``. ``solve_times`` collects OSQP's solve time per sample (s) when
    ``record_times`` is set (the benchmark's)."""

    def __init__(self, cfg: MpcConfig, design: MpcDesign, plant: CornerParameters) -> None:
        import scipy.sparse as sp

        self.cfg, self.design, self.plant = cfg, design, plant
        qp = design.qp
        self.solver = _osqp().OSQP()
        self.solver.setup(
            sp.triu(sp.csc_matrix(qp.p), format="csc"), qp.q_0.copy(),
            sp.csc_matrix(qp.a), qp.l_0.copy(), qp.u_0.copy(),
            verbose=False, warm_starting=cfg.warm_start, polishing=False,
            adaptive_rho=False, rho=cfg.rho, max_iter=cfg.max_iter, eps_abs=cfg.eps_abs,
            eps_rel=cfg.eps_rel, check_termination=5,
        )  # fmt: skip
        # the compiled solver itself when the wrapper exposes it (its update and solve
        # methods add about 50 us per sample of Python), else the public interface
        self._ext = getattr(self.solver, "_solver", None)
        if not all(hasattr(self._ext, f) for f in ("update_data_vec", "solve", "solution")):
            self._ext = None
        self._infinity = float(_osqp().constant("OSQP_INFTY"))
        # theta -> [q, l, u] in one product
        self._theta_map = np.vstack([qp.q_theta, qp.l_theta, qp.u_theta])
        self._offset = np.concatenate([qp.q_0, qp.l_0, qp.u_0])
        self._split = (qp.q_0.size, qp.q_0.size + qp.l_0.size)
        m = design.model
        self.xi = np.zeros(m.n)  # the filter's states and the registers are kept here
        self.spool = 0.0
        self.sent: list[float] = [0.0] * (cfg.design_delay + 1)  # newest last
        self.delta = math.nan
        self.tire_force = 0.0
        self.road: RoadAhead | None = None
        self.record_times = False
        self.solve_times: list[float] = []
        self.last_qp: tuple[FloatArray, FloatArray, FloatArray] | None = None

    # -- the state ---------------------------------------------------------------------
    def _advance_spool(self, u: float) -> None:
        """The spool over one sample under the held voltage ``u`` (V): a first-order lag
        towards ``clip(u / U_fs)`` at most at the slew rate (exact)."""
        if self.design.spool is None:
            return
        tau, slew = self.design.spool
        h = self.design.h
        target = min(max(u / self.design.full_scale, -1.0), 1.0)
        gap = target - self.spool
        ramp = abs(gap) - slew * tau  # beyond this the slew rate limits the motion
        if ramp > 0.0:
            t_ramp = ramp / slew
            if t_ramp >= h:
                self.spool += math.copysign(slew * h, gap)
                return
            self.spool += math.copysign(ramp, gap)
            h -= t_ramp
        self.spool = target - (target - self.spool) * math.exp(-h / tau)

    def _opening(self) -> float:
        d = self.design.dead_band
        s = self.spool
        if s > d:
            return (s - d) / (1.0 - d)
        if s < -d:
            return (s + d) / (1.0 - d)
        return 0.0

    def _state(self, y: FloatArray) -> None:
        """``xi``'s corner part from the measurement (the filter's and the registers'
        are carried from the last sample)."""
        p = self.plant
        deflection, z_s_dot, z_u_dot = y[Y.deflection], y[Y.z_s_dot], y[Y.z_u_dot]
        # the tyre force from the wheel's equation, then k_t delta + c_t delta' = F_t
        f_t = (
            p.spring_stiffness * deflection + p.damper_coefficient * (z_s_dot - z_u_dot)
            - p.effective_area * y[Y.p_as] - p.unsprung_mass * y[Y.z_u_ddot]
        )  # fmt: skip
        if math.isnan(self.delta):
            self.delta = f_t / p.tire_stiffness
        else:
            decay, gain, ramp = self.design.tire
            f0 = self.tire_force
            self.delta = decay * self.delta + (gain * f0 + ramp * (f_t - f0)) / p.tire_stiffness
        self.tire_force = f_t
        xi = self.xi
        xi[0], xi[1], xi[2], xi[3], xi[4] = deflection, z_s_dot, self.delta, z_u_dot, y[Y.p_as]
        if self.design.spool is not None:
            xi[5] = self._opening()

    # -- a sample ----------------------------------------------------------------------
    def step(self, t: float, y: FloatArray, preview: Any = None) -> tuple[float, tuple[float, ...]]:
        """The valve voltage (V) at ``t`` (s) from the corner's measurement ``y`` and the
        road ahead ``preview`` (None: held), and the diagnostics."""
        design, qp = self.design, self.design.qp
        if t > 0.0:  # the spool moved under the command applied over the last sample
            self._advance_spool(self.sent[0])
        self._state(y)
        heights = self._road(t, preview)
        theta = np.concatenate([self.xi, heights])
        data = self._offset + self._theta_map @ theta
        i, j = self._split
        q = data[:i]
        lo = np.maximum(data[i:j], -self._infinity)
        hi = np.minimum(data[j:], self._infinity)
        if self._ext is not None:
            self._ext.update_data_vec(q=q, l=lo, u=hi)
            self._ext.solve()
            x, info = self._ext.solution.x, self._ext.info
        else:
            self.solver.update(q=q, l=lo, u=hi)
            res = self.solver.solve(raise_error=False)
            x, info = res.x, res.info
        if self.record_times:
            self.solve_times.append(float(info.solve_time))
            self.last_qp = (q, lo, hi)
        m = design.model
        last = float(self.xi[m.registers.start])
        if x is not None and x.size and np.all(np.isfinite(x[: qp.n_moves])):
            v = float(x[0])
            slacks = (float(x[qp.n_moves]), float(x[qp.n_moves + 1]))
        else:  # no solution: the unconstrained LQ law
            v = -float(design.gain @ self.xi)
            slacks = (math.nan, math.nan)
        # the hard limits, exactly
        v = min(max(v, last - design.dv_max), last + design.dv_max)
        v = min(max(v, -design.v_max), design.v_max)
        # the filter's states and the registers one sample on
        road_rate = (heights[1] - heights[0]) / (design.knot_steps * design.h)
        nxt = m.a @ self.xi + m.b * v + m.e * road_rate
        self.xi[m.filter_states] = nxt[m.filter_states]
        self.xi[m.registers] = nxt[m.registers]
        u = self._voltage(v)
        self.sent = [*self.sent[1:], u]
        diag = (
            v, float(info.iter), _finite(slacks[0]), _finite(slacks[1]), self.delta,
            self.spool, road_rate,
        )  # fmt: skip
        return u, diag

    def _road(self, t: float, preview: Any) -> FloatArray:
        qp = self.design.qp
        if preview is None:
            return np.zeros(qp.knot_times.size)
        if self.road is None:
            horizon = self.design.steps * self.design.h
            speed = getattr(preview, "speed", None)
            window = horizon if not speed else min(self.cfg.preview_distance / speed, horizon)
            self.road = RoadAhead(
                self.design.knot_steps * self.design.h, window, self.cfg.preview_averaging
            )
        wheel = self.plant.index  # the corner's own wheel
        self.road.observe(t, lambda times: preview.at_times(times, wheel))
        return self.road.knots(t, qp.knot_times)

    def _voltage(self, v: float) -> float:
        """The voltage to send for ``v`` (V past the overlap), within the voltage limit:
        ``sign(v) d U_fs + (1 - d) v``, the jump over the overlap a ramp for ``|v|`` below
        1% of the limit (a command near zero does not chatter across it)."""
        d = self.design.dead_band
        u = v
        if d > 0.0:
            ramp = 0.01 * self.design.v_max
            u = d * self.design.full_scale * min(max(v / ramp, -1.0), 1.0) + (1.0 - d) * v
        lim = self.design.u_limit
        return min(max(u, -lim), lim)


class _NoPreview:
    """:class:`MpcController` without the road ahead: ``step(t, y)``."""

    def __init__(self, inner: MpcController) -> None:
        self.inner = inner

    def step(self, t: float, y: FloatArray) -> tuple[float, tuple[float, ...]]:
        return self.inner.step(t, y, None)


def _finite(x: float) -> float:
    return x if math.isfinite(x) else -1.0


register_controller(MpcConfig)
