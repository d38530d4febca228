"""LQR on the plant linearised at the static equilibrium, with a steady-state Kalman
filter (docs/controllers.md, "Baselines").

Design model: the corner's nominal quarter car (its compiled dynamics,
:mod:`~pneumatic_suspension.vehicles.quarter_car`, eqs. 1-8) linearised at ``x = 0,
u = 0`` by central differences (exact here: the only nonlinear
terms of eq. 8 are products that vanish at the equilibrium), state
``x = [z_s, z_s_dot, z_u, z_u_dot, p_as]``, road at zero. The cost

    J = int  q_acc z_s_ddot^2 + q_susp (z_s - z_u)^2 + q_tire (z_u - z_r)^2 + r_u u^2  dt

is on outputs ``C_z x`` (``z_s_ddot`` is a row of the linear model and does not depend on
``u``: no cross term), so ``Q = C_z' W C_z``, ``R = r_u``, ``N = 0``: ``control.lqr``
gives ``u = -K x``.

Estimator: the road cannot be measured, so the filter runs on the relative state
``xi = [z_s - z_u, z_s_dot, z_u - z_r, z_u_dot, p_as]`` (``xi = T x`` when the road is
zero, so the gain is ``K T^-1``), where the road enters only through its velocity
``z_r_dot`` (white for an ISO 8608 road at constant speed: intensity
``4 pi^2 G_d(n0) n0^2 v``), with process noise on the body acceleration and the pressure
rate for what the nominal model leaves out. Measured: ``z_s_ddot``, the deflection
``z_s - z_u`` (from the ``z_s`` and ``z_u`` channels: a deflection sensor) and ``p_as``.
Discretised at the sample period (ZOH), the steady-state gain comes from
``control.dlqe``; each step corrects the prior with the measurement
(``xi = xi^- + M (y - C xi^-)``, ``M = P C' (C P C' + R)^-1``), applies
``u = -K T^-1 xi`` clipped to the valve limit, and predicts with the applied voltage.

The computation delay (``command_delay`` samples, unset: the scenario's
``simulation.command_delay``): a command computed now acts ``d`` samples later, so the
law is applied to the state the filter predicts for then, ``u = -K T^-1 xi_(k+d|k)``
(``xi`` carried ``d`` samples by ``Ad, Bd`` under the ``d`` commands still pending), and
the prior one sample on is predicted with the command applied over this sample (the
oldest pending one). Without a delay the law and the prediction are those above.

The sampled design (``sampled_design``, unset: on at an ECU's timing, a scenario with
``simulation.command_delay >= 1``; :mod:`._lqr_sampled`): the design model gets the
valve's spool lag as a sixth state (the opening ``o``, ``o' = (u/U_fs - o)/tau``, which
drives the pressure; no spool on the ideal actuator), the gain is the discrete LQR gain
of that model under the zero-order hold at the sample period with the cost above
integrated over the sample (Van Loan; the DARE), and the filter runs on the same model
(``xi`` gains ``o``, predicted from the applied command, never measured). With the delay
the law is that gain on the predicted state, as above: the LQ law of the model
augmented with the pending commands. Off, the design is the continuous one above, to
the bit (docs/paper-notes.md, "The realistic study at ECU timing").
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..vehicles import compiled as vehicle
from ..vehicles.interface import CornerParameters
from ..vehicles.quarter_car import corner_model
from . import _lqr_sampled
from ._force_law import static_pressure_field, static_pressure_for
from .interface import CompiledController, ControllerConfig, Y, register_controller

if TYPE_CHECKING:
    from ..scenario import SimulationSettings

N_X = 5  # the corner's states; the sampled design on the valve adds the spool's opening
N_Y = 3


def layout(n: int) -> tuple[int, int, int, int, int, int]:
    """Offsets in the packed design block of an ``n``-state design: ``(K, Ad, Bd, C, M,
    size)`` for K (n), Ad (n x n), Bd (n), C (3 x n), M (n x 3)."""
    ad_at = n
    bd_at = ad_at + n * n
    c_at = bd_at + n
    m_at = c_at + N_Y * n
    return 0, ad_at, bd_at, c_at, m_at, m_at + n * N_Y


K_AT, AD_AT, BD_AT, C_AT, M_AT, DESIGN_SIZE = layout(N_X)  # the continuous design's


def relative(n: int = N_X) -> npt.NDArray[np.float64]:
    """``T`` with ``xi = T x`` (road at zero): the deflection ``z_s - z_u`` replaces
    ``z_s``; the wheel's ``z_u`` is the tire deflection; the rest (the pressure, the
    spool's opening) as they are."""
    t = np.eye(n)
    t[0, 2] = -1.0
    return t


RELATIVE = relative()


def linear_model(
    plant: CornerParameters,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(A, B, E)`` of ``x' = A x + B u + E [z_r, z_r_dot]``: the corner's quarter car
    (:func:`~..vehicles.quarter_car.corner_model`, the paper's actuator) linearised at the
    equilibrium (x = 0, u = 0, road 0) by central differences (SI units)."""
    model = corner_model(plant)
    w = np.zeros((1, 2))

    def f(x: npt.NDArray[np.float64], u: float, z_r: float, z_r_dot: float) -> Any:
        dx = np.empty(N_X)
        w[0, 0], w[0, 1] = z_r, z_r_dot
        exo = vehicle.exogenous(model, 0.0, w)
        vehicle.rhs(model, np.ascontiguousarray(x), np.array([u]), exo, dx)
        return dx

    zero = np.zeros(N_X)
    a = np.empty((N_X, N_X))
    for i in range(N_X):
        step = 1.0 if i == 4 else 1.0e-6  # Pa for the pressure, m and m/s otherwise
        e = np.zeros(N_X)
        e[i] = step
        a[:, i] = (f(e, 0.0, 0.0, 0.0) - f(-e, 0.0, 0.0, 0.0)) / (2.0 * step)
    b = ((f(zero, 1.0e-3, 0.0, 0.0) - f(zero, -1.0e-3, 0.0, 0.0)) / 2.0e-3)[:, None]
    e_r = (f(zero, 0.0, 1e-6, 0.0) - f(zero, 0.0, -1e-6, 0.0)) / 2.0e-6
    e_rd = (f(zero, 0.0, 0.0, 1e-6) - f(zero, 0.0, 0.0, -1e-6)) / 2.0e-6
    return a, b, np.column_stack([e_r, e_rd])


def _control() -> Any:
    try:
        import control
    except ImportError:
        raise ValueError(
            "controller 'lqr' is designed with python-control, which is not installed: "
            "pip install 'pneumatic-suspension[control]'"
        ) from None
    return control


class LqrConfig(ControllerConfig):
    """LQR on the linearised plant (pressure included) with a steady-state Kalman filter."""

    name: Literal["lqr"] = "lqr"
    # weights tuned on the real valve (examples/sweeps/tune_lqr_real.toml)
    q_acc: float = Field(1.0, ge=0.0, le=1.0e9, description="weight on z_s_ddot^2 (s^4/m^2)")
    q_susp: float = Field(8.0, ge=0.0, le=1.0e12, description="weight on (z_s - z_u)^2 (1/m^2)")
    q_tire: float = Field(2.1e3, ge=0.0, le=1.0e12, description="weight on (z_u - z_r)^2 (1/m^2)")
    r_u: float = Field(5.2e-5, gt=0.0, le=1.0e9, description="weight on u^2 (1/V^2)")
    static_pressure: float | None = static_pressure_field()
    road_intensity: float = Field(
        2.0e-3,
        gt=0.0,
        le=1.0e3,
        description="intensity of the road velocity z_r_dot the filter expects (m^2/s); "
        "ISO 8608 class C at 20 m/s: 4 pi^2 G_d n0^2 v = 2.0e-3",
    )
    body_noise: float = Field(
        1.0, ge=0.0, le=1.0e6, description="process noise on z_s_ddot (m^2/s^3), model error"
    )
    pressure_noise: float = Field(
        1.0e6, ge=0.0, le=1.0e15, description="process noise on p_as' (Pa^2/s), model error"
    )
    acc_noise: float = Field(
        0.05, gt=0.0, le=1.0e3, description="std of the z_s_ddot measurement (m/s^2)"
    )
    deflection_noise: float = Field(
        1.0e-4, gt=0.0, le=1.0, description="std of the deflection measurement (m)"
    )
    pressure_noise_std: float = Field(
        50.0, gt=0.0, le=1.0e6, description="std of the p_as measurement (Pa)"
    )

    command_delay: int | None = Field(
        None,
        ge=0,
        le=100,
        description="samples between a command and its application the law compensates "
        "(the filter predicts the state at the sample the command acts); unset: the "
        "scenario's simulation.command_delay",
    )
    sampled_design: bool | None = Field(
        None,
        description="design the gain on the model sampled at the controller's period "
        "(zero-order hold, the cost integrated over the sample) with the valve's spool "
        "lag as a state, and the filter on that model; unset: on when the scenario runs "
        "the controller at an ECU's timing (simulation.command_delay >= 1), off "
        "otherwise (the continuous design without a spool)",
    )

    measures: ClassVar[tuple[str, ...]] = ("z_s", "z_u", "p_as", "z_s_ddot")
    parameter_names: ClassVar[tuple[str, ...]] = (
        "voltage_limit", "command_delay", "n_states", "design",
    )  # fmt: skip
    diagnostics: ClassVar[tuple[str, ...]] = (
        "deflection_hat", "z_s_dot_hat", "tire_deflection_hat", "z_u_dot_hat", "p_as_hat",
        "u_demand",
    )  # fmt: skip

    @property
    def design_delay(self) -> int:
        """The delay the law compensates (samples): ``command_delay``, unset 0 (the
        simulator fills it from ``simulation.command_delay``: :meth:`for_simulation`)."""
        return 0 if self.command_delay is None else self.command_delay

    @property
    def is_sampled(self) -> bool:
        """Whether the design is the sampled one (``sampled_design``, unset off: the
        simulator fills it from ``simulation.command_delay``: :meth:`for_simulation`)."""
        return bool(self.sampled_design)

    def for_simulation(self, simulation: SimulationSettings) -> LqrConfig:
        """With ``command_delay`` unset: the scenario's ``simulation.command_delay``;
        with ``sampled_design`` unset: on at an ECU's timing (a computation delay)."""
        update: dict[str, Any] = {}
        if self.command_delay is None:
            update["command_delay"] = int(simulation.command_delay)
        if self.sampled_design is None:
            update["sampled_design"] = simulation.command_delay >= 1
        return self.model_copy(update=update) if update else self

    # -- the design ------------------------------------------------------------------
    def design_model(
        self, plant: CornerParameters
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """``(A, B, E)`` of the linear model (:func:`linear_model`) with the compression
        stiffness of ``static_pressure`` (eq. 8: ``-kappa p0/z_as0 (z_s_dot - z_u_dot)``);
        the sampled design on the valve: with its spool (:func:`._lqr_sampled.with_spool`,
        a sixth state, the opening)."""
        a, b, e = linear_model(plant)
        p0 = static_pressure_for(self.static_pressure, plant)
        c = plant.polytropic_index * p0 / plant.air_spring_height
        a[4, 1] -= c
        a[4, 3] += c
        if self.is_sampled and _lqr_sampled.has_spool(plant):
            return _lqr_sampled.with_spool(a, b, e, plant)
        return a, b, e

    def output_map(self, a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``C_z``: rows z_s_ddot, z_s - z_u, z_u (the tire deflection, road at zero)."""
        n = a.shape[0]
        return np.vstack([a[1], relative(n)[0], np.eye(n)[2]])

    def cost(self, a: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], ...]:
        """``(Q, R)`` of the cost on the outputs (module docstring): ``Q = C_z' W C_z``."""
        cz = self.output_map(a)
        q = cz.T @ np.diag([self.q_acc, self.q_susp, self.q_tire]) @ cz
        return q, np.array([[self.r_u]])

    def gain(
        self, plant: CornerParameters, sample_period: float | None = None
    ) -> npt.NDArray[np.float64]:
        """The LQR gain ``K`` (1, n) on ``x``: continuous (``control.lqr``) or, with the
        sampled design and a ``sample_period`` (s), the sampled model's
        (:func:`._lqr_sampled.sampled_gain`)."""
        a, b, _ = self.design_model(plant)
        q, r = self.cost(a)
        if self.is_sampled and sample_period is not None:
            return _lqr_sampled.sampled_gain(a, b, q, r, sample_period)
        k, _, _ = _control().lqr(a, b, q, r)
        return np.asarray(k, dtype=np.float64)

    def estimator(
        self, plant: CornerParameters, sample_period: float
    ) -> tuple[npt.NDArray[np.float64], ...]:
        """``(Ad, Bd, C, M)`` of the discrete Kalman filter on ``xi`` (module docstring)."""
        from scipy.signal import cont2discrete

        control = _control()
        a, b, e = self.design_model(plant)
        n = a.shape[0]
        t = relative(n)
        a_xi = t @ a @ np.linalg.inv(t)
        b_xi = t @ b
        # the road height drops out in relative coordinates (translation invariance);
        # its velocity enters the tire deflection directly and through the tire damping
        e_xi = t @ e[:, 1] - np.eye(n)[2]
        g = np.column_stack([e_xi, np.eye(n)[1], np.eye(n)[4]])
        c = np.vstack([a_xi[1], np.eye(n)[0], np.eye(n)[4]])  # z_s_ddot, deflection, p
        ad, bgd, *_ = cont2discrete((a_xi, np.hstack([b_xi, g]), c, 0.0), sample_period)
        bd, gd = bgd[:, :1], bgd[:, 1:]
        qn = np.diag([self.road_intensity, self.body_noise, self.pressure_noise]) / sample_period
        rn = np.diag([self.acc_noise, self.deflection_noise, self.pressure_noise_std]) ** 2
        try:
            _, p_prior, _ = control.dlqe(ad, gd, c, qn, rn)
        except control.ControlArgument:
            # python-control refuses its own G QN G' when it is not symmetric within its
            # tolerance (at 1 ms): the same product, symmetrised
            w = gd @ qn @ gd.T
            _, p_prior, _ = control.dlqe(ad, np.eye(n), c, 0.5 * (w + w.T), rn)
        m = p_prior @ c.T @ np.linalg.inv(c @ p_prior @ c.T + rn)
        return ad, bd, c, m

    def parameters(
        self, plant: CornerParameters, sample_period: float, voltage_limit: float
    ) -> dict[str, Any]:
        k = self.gain(plant, sample_period)
        k_xi = k @ np.linalg.inv(relative(k.shape[1]))
        ad, bd, c, m = self.estimator(plant, sample_period)
        design = np.concatenate([k_xi.ravel(), ad.ravel(), bd.ravel(), c.ravel(), m.ravel()])
        return {
            "voltage_limit": voltage_limit,
            "command_delay": float(self.design_delay),
            "n_states": float(k.shape[1]),
            "design": design,
        }

    def initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The prior at t = 0: the measured deflection and pressure, the rest 0; then
        the ``command_delay`` commands pending (0 V: none sent yet), the oldest first.
        The continuous design's 5 states (:meth:`build` adds the spool's opening, shut,
        for the sampled design on the valve)."""
        xi = np.zeros(N_X + self.design_delay)
        xi[0] = y0[Y.z_s] - y0[Y.z_u]
        xi[4] = y0[Y.p_as]
        return xi

    def build(
        self,
        plant: CornerParameters | Any,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        """The default packing; with the spool in the design, its opening (0: shut at
        rest) joins the prior after the corner's states."""
        ctrl = super().build(plant, sample_period, y0, voltage_limit=voltage_limit)
        extra = int(ctrl.params[P.n_states]) - N_X
        if extra == 0:
            return ctrl
        x0 = ctrl.initial_state
        state = np.concatenate([x0[:N_X], np.zeros(extra), x0[N_X:]])
        return dataclasses.replace(ctrl, initial_state=state)


P = LqrConfig.P
D = LqrConfig.D


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def lqr_step(t, y, state, p, sample_period, diag):
    n = int(p[P.n_states])
    ad_at = n
    bd_at = ad_at + n * n
    c_at = bd_at + n
    m_at = c_at + N_Y * n
    g = p[P.design :]
    meas = (y[Y.z_s_ddot], y[Y.z_s] - y[Y.z_u], y[Y.p_as])
    innov = np.empty(N_Y)
    for i in range(N_Y):
        s = meas[i]
        for j in range(n):
            s -= g[c_at + i * n + j] * state[j]
        innov[i] = s
    xi = np.empty(n)  # the corrected estimate
    for j in range(n):
        s = state[j]
        for i in range(N_Y):
            s += g[m_at + j * N_Y + i] * innov[i]
        xi[j] = s
    delay = int(p[P.command_delay])
    ahead = xi  # the state when the command acts: d samples on under the pending ones
    for k in range(delay):
        nxt = np.empty(n)
        for j in range(n):
            s = g[bd_at + j] * state[n + k]
            for i in range(n):
                s += g[ad_at + j * n + i] * ahead[i]
            nxt[j] = s
        ahead = nxt
    u = 0.0
    for j in range(n):
        u -= g[j] * ahead[j]
    diag[D.deflection_hat] = xi[0]
    diag[D.z_s_dot_hat] = xi[1]
    diag[D.tire_deflection_hat] = xi[2]
    diag[D.z_u_dot_hat] = xi[3]
    diag[D.p_as_hat] = xi[4]
    diag[D.u_demand] = u
    lim = p[P.voltage_limit]
    u = min(max(u, -lim), lim)
    applied = u if delay == 0 else state[n]  # the voltage over this sample
    for j in range(n):  # the prior one sample later, with the voltage applied
        s = g[bd_at + j] * applied
        for i in range(n):
            s += g[ad_at + j * n + i] * xi[i]
        state[j] = s
    for k in range(delay - 1):  # the pending commands move up; this one joins them
        state[n + k] = state[n + k + 1]
    if delay > 0:
        state[n + delay - 1] = u
    return u, 0


register_controller(LqrConfig, step=lqr_step)
