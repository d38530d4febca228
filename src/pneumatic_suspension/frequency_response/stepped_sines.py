"""The road transmissibility of any controller, measured on the nonlinear model.

Stepped sines: for each frequency ``f`` one run of :func:`~..simulator.simulate` on the
road ``z_r = A sin(2 pi f t)`` from rest (the compiled loop: nonlinear plant, either
actuator, the controller sampled with its zero-order hold), and the steady-state ratio
of each output to the road fitted over whole periods at its end (:func:`fit_sine`):

* the transient is waited out first (``settle`` s, :func:`settle_time`: the controller's
  funnel converged, then nine e-folds of the slowest mode), and the fit window is split
  in two halves whose fits must agree (``settled``); a run whose halves disagree by more
  than :data:`SETTLED_TOLERANCE` is run once more with twice the wait;
* what the linear picture leaves out is measured over the fit window: the largest valve
  voltage (and whether it sits at ``actuator.voltage_limit``: the valve saturates), the
  largest relative tyre force (``max |RTF| >= 1``: the tyre lifts off) and the share of
  each output that is not at the road's frequency (``distortion``).

Cost: one run per frequency of ``settle + window`` simulated seconds; the window is an
even number of periods, at least :data:`MIN_WINDOW` s. The recording is thinned to
about :data:`SAMPLES_PER_PERIOD` samples per period (the online metrics still see every
RK4 step).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .road_input import RoadInput

__all__ = [
    "MIN_WINDOW",
    "OUTPUTS",
    "SAMPLES_PER_PERIOD",
    "SETTLED_TOLERANCE",
    "SETTLE_E_FOLDS",
    "TRANSMISSIBILITIES",
    "BODY_TRANSMISSIBILITIES",
    "MeasuredResponse",
    "SinePoint",
    "fit_sine",
    "funnel_settle_time",
    "passive_decay_rate",
    "quiet_scenario",
    "settle_time",
    "sine_point",
    "stepped_sines",
    "transmissibilities",
]

FloatArray = npt.NDArray[np.float64]

#: (output, label, unit of |output / z_r|) of the three transmissibilities.
TRANSMISSIBILITIES: tuple[tuple[str, str, str], ...] = (
    ("z_s_ddot", "body acceleration", "1/s^2"),
    ("deflection", "suspension deflection", "m/m"),
    ("F_t", "dynamic tyre force", "N/m"),
)
OUTPUTS: tuple[str, ...] = tuple(o for o, _, _ in TRANSMISSIBILITIES)
#: (output, label, unit of |output / z_r|) of a car with a body that heaves and pitches
#: (and rolls): its body motions (those the vehicle has; the half car does not roll).
BODY_TRANSMISSIBILITIES: tuple[tuple[str, str, str], ...] = (
    ("heave_ddot", "heave acceleration", "1/s^2"),
    ("pitch_ddot", "pitch acceleration", "rad/(m s^2)"),
    ("roll_ddot", "roll acceleration", "rad/(m s^2)"),
)

#: The transient waited out: this many e-folds of the slowest mode (e^-9 ~ 1.2e-4).
SETTLE_E_FOLDS = 9.0
#: The funnel rho(t) (eq. 16) counts as converged once rho - rho_inf < this * rho_inf.
FUNNEL_CONVERGED = 1.0e-4
#: The shortest fit window (s); it is an even number of periods of the road.
MIN_WINDOW = 1.0
#: The recording is thinned to about this many samples per period of the road.
SAMPLES_PER_PERIOD = 200
#: The fits of the two halves of the window agree to this (relative): settled.
SETTLED_TOLERANCE = 2.0e-3
#: A run is at the voltage limit when max |u| >= (1 - this) * limit.
_AT_LIMIT = 1.0e-9
_RECORDED = ("z_s", "z_u", "z_s_ddot", "F_t")


def transmissibilities(scenario: Scenario) -> tuple[tuple[str, str, str], ...]:
    """The responses measured on ``scenario``'s vehicle: the quarter car's
    :data:`TRANSMISSIBILITIES`, a car with several corners its body motions
    (:data:`BODY_TRANSMISSIBILITIES` of its channels)."""
    vehicle = scenario.vehicle
    if len(vehicle.corners) == 1:
        return TRANSMISSIBILITIES
    names = {ch.name for ch in vehicle.channels()}
    return tuple(t for t in BODY_TRANSMISSIBILITIES if t[0] in names)


# -- the fit --------------------------------------------------------------------------------
def fit_sine(t: FloatArray, y: FloatArray, frequency: float) -> tuple[complex, float]:
    """Least squares ``y ~ a sin(w t) + b cos(w t) + c`` (``w = 2 pi frequency``):
    ``(a + j b, rms of the residual)``. ``a + j b`` is the complex amplitude ``Y`` of
    ``y = |Y| sin(w t + arg Y)``: over ``sin(w t)`` of unit amplitude it is the
    transfer function's value at ``w``."""
    w = 2.0 * math.pi * frequency
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones(t.size)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    residual = y - basis @ coef
    return complex(coef[0], coef[1]), float(np.sqrt(np.mean(residual**2)))


@dataclasses.dataclass(frozen=True)
class SinePoint:
    """One sine-road run: the steady-state ``output / z_r`` (complex, per output of
    :data:`OUTPUTS`) and what the run shows beside it.

    ``settle`` (s): the transient waited out; ``window`` (s): the fit's; ``settled``:
    the largest relative change between the fits of the window's two halves (-);
    ``distortion``: per output the RMS of what the fit leaves over the RMS of the
    fitted sine (-; harmonics of a nonlinearity, a cycle of its own); ``max_abs_u`` (V)
    and ``max_abs_rtf`` (-) over the window; ``saturated``: ``max_abs_u`` at the
    actuator's voltage limit; ``status``: the run's (``"ok"`` or why it stopped; the
    response is then NaN)."""

    frequency: float
    response: dict[str, complex]
    settle: float
    window: float
    settled: float
    distortion: dict[str, float]
    max_abs_u: float
    max_abs_rtf: float
    saturated: bool
    status: str = "ok"
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def lifts_off(self) -> bool:
        """The tyre leaves the road (``max |RTF| >= 1``) somewhere in the window."""
        return self.max_abs_rtf >= 1.0


@dataclasses.dataclass(frozen=True)
class MeasuredResponse:
    """The stepped-sine response of one closed loop (``system``: its controller's name)
    at road amplitude ``amplitude`` (m); ``voltage_limit`` (V) the actuator's, if any;
    ``outputs`` the responses measured (:func:`transmissibilities`)."""

    system: str
    amplitude: float
    voltage_limit: float | None
    points: tuple[SinePoint, ...]
    outputs: tuple[str, ...] = OUTPUTS

    @property
    def frequencies(self) -> FloatArray:
        return np.array([p.frequency for p in self.points])

    def response(self, output: str) -> npt.NDArray[np.complex128]:
        return np.array([p.response[output] for p in self.points], dtype=np.complex128)

    @property
    def failed(self) -> list[SinePoint]:
        return [p for p in self.points if not p.ok]

    @property
    def unsettled(self) -> list[SinePoint]:
        return [p for p in self.points if p.ok and not p.settled <= SETTLED_TOLERANCE]


# -- the scenario ---------------------------------------------------------------------------
def quiet_scenario(scenario: Scenario, *, sensors: str = "ideal") -> tuple[Scenario, list[str]]:
    """The scenario a frequency response is measured on, and notes of what changed: at
    rest (initial state 0, the spool closed), no disturbances, no mass variation, no
    faults and, with ``sensors="ideal"``, the ideal sensors (no noise, bias, resolution
    or delay; the channels the car has are kept); ``sensors="scenario"`` keeps the
    scenario's. The road is each run's sine."""
    from ..scenario import Disturbances, InitialState, Sensors

    if sensors not in ("ideal", "scenario"):
        raise ValueError(f"sensors = {sensors!r}: valid: 'ideal', 'scenario'")
    notes = []
    update: dict[str, Any] = {"initial_state": InitialState(), "disturbances": Disturbances()}
    if scenario.disturbances != Disturbances():
        notes.append("disturbances and mass variation switched off")
    if scenario.faults:
        notes.append(f"{len(scenario.faults)} fault(s) switched off")
        update["faults"] = ()
    ideal = Sensors(channels=scenario.sensors.channels)
    if sensors == "ideal":
        if scenario.sensors != ideal:
            notes.append("sensor noise, bias, resolution and delay switched off (ideal sensors)")
        update["sensors"] = ideal
    if scenario.initial_state != InitialState():
        notes.append("started at rest (the static equilibrium), not at the initial state")
    return scenario.model_copy(update=update), notes


def funnel_settle_time(scenario: Scenario) -> float:
    """When the controller's prescribed-performance funnel (eq. 16, a ``ppf`` table) has
    converged to :data:`FUNNEL_CONVERGED` of ``rho_inf`` (s); 0 without a funnel."""
    ppf = getattr(scenario.controller, "ppf", None)
    rho_0, rho_inf, phi = (getattr(ppf, k, None) for k in ("rho_0", "rho_inf", "phi"))
    if not all(isinstance(v, float) for v in (rho_0, rho_inf, phi)):
        return 0.0
    assert isinstance(rho_0, float) and isinstance(rho_inf, float) and isinstance(phi, float)
    if rho_0 <= rho_inf * (1.0 + FUNNEL_CONVERGED):
        return 0.0
    return math.log((rho_0 - rho_inf) / (FUNNEL_CONVERGED * rho_inf)) / phi


def passive_decay_rate(scenario: Scenario) -> float:
    """The slowest decay rate (1/s) of the scenario's passive car about rest: the roots
    of the linear two-mass quarter car's characteristic polynomial ``(m_u s^2 + T)(m_s
    s^2 + K) + m_s s^2 K`` (``K = k_s + k_ap + k_air + c_a s``, ``T = k_t + c_t s``;
    ``k_air = n A_as p_abs / z_as0``, the closed chamber's spring on the valve model,
    0 on the ideal one). A car with several corners: the slowest decaying mode of its
    compiled plant linearised at rest (:func:`_model_decay_rate`)."""
    if len(scenario.vehicle.corners) != 1:
        return _model_decay_rate(scenario)
    p = scenario.plant
    p_abs = scenario.actuator.static_pressure_offset()  # 0 on the ideal actuator
    k_air = p.polytropic_index * p.effective_area * p_abs / p.air_spring_height
    k = np.array([p.damper_coefficient, p.spring_stiffness + p.bellow_stiffness + k_air])
    tire = np.array([p.tire_damping, p.tire_stiffness])
    body = np.polyadd([p.sprung_mass, 0.0, 0.0], k)
    wheel = np.polyadd([p.unsprung_mass, 0.0, 0.0], tire)
    poly = np.polyadd(np.polymul(wheel, body), np.polymul([p.sprung_mass, 0.0, 0.0], k))
    return float(-np.max(np.roots(poly).real))


def _model_decay_rate(scenario: Scenario) -> float:
    """The slowest decay rate (1/s) of the compiled passive plant at rest on a flat road,
    the valves shut: the eigenvalues of its Jacobian by central differences (modes at
    rest, ``|Re| < 1e-9``, such as the ideal valve's closed chambers, left out)."""
    from ..roads import ZeroRoad
    from ..simulator import build_model, initial_plant_state
    from ..vehicles import compiled as vehicle

    flat = scenario.model_copy(update={"road": ZeroRoad()})
    model = build_model(flat)
    x0 = np.asarray(initial_plant_state(flat), dtype=np.float64) * 0.0
    u = np.zeros(len(scenario.vehicle.corners))
    n = x0.size
    jac = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(float(x0[j])))
        e = np.zeros(n)
        e[j] = h
        hi = vehicle.dynamics(0.0, x0 + e, u, model)
        lo = vehicle.dynamics(0.0, x0 - e, u, model)
        jac[:, j] = (hi - lo) / (2.0 * h)
    real = np.linalg.eigvals(jac).real
    decaying = -real[real < -1e-9]
    return float(decaying.min()) if decaying.size else math.nan


def settle_time(scenario: Scenario, decay_rate: float | None = None) -> float:
    """The transient to wait out before the fit (s): the funnel's convergence
    (:func:`funnel_settle_time`) plus :data:`SETTLE_E_FOLDS` over ``decay_rate`` (1/s;
    default the passive car's, :func:`passive_decay_rate`)."""
    rate = passive_decay_rate(scenario) if decay_rate is None else decay_rate
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f"decay_rate = {rate}: must be a positive rate (1/s)")
    return funnel_settle_time(scenario) + SETTLE_E_FOLDS / rate


# -- the runs -------------------------------------------------------------------------------
def _window(frequency: float) -> float:
    """An even number of periods, at least :data:`MIN_WINDOW` s (s)."""
    half = max(1, math.ceil(0.5 * MIN_WINDOW * frequency))
    return 2 * half / frequency


def sine_point(
    scenario: Scenario,
    frequency: float,
    amplitude: float,
    settle: float,
    road_input: RoadInput | None = None,
) -> SinePoint:
    """The run of :func:`stepped_sines` at one ``frequency`` (Hz): ``scenario`` (as
    :func:`quiet_scenario` gives it) on ``z_r = amplitude sin(2 pi f t)`` (m) for
    ``settle`` s plus the fit window. On a car with several corners the sine is under
    the wheels ``road_input`` drives (:mod:`.road_input`; default: every wheel, the
    rear ones delayed), a flat road under the others; the responses are the body's
    (:func:`transmissibilities`)."""
    from ..roads import SineRoad
    from ..simulator import run_scenario, simulate

    window = _window(frequency)
    dt = scenario.simulation.dt
    every = max(1, int(1.0 / (frequency * SAMPLES_PER_PERIOD * dt)))
    outputs = tuple(o for o, _, _ in transmissibilities(scenario))
    quarter = len(scenario.vehicle.corners) == 1
    if quarter:
        road: Any = SineRoad(amplitude=amplitude, frequency=frequency, phase=0.0)
        recorded: tuple[str, ...] = _RECORDED
    else:
        from .road_input import RigSineRoad
        from .road_input import road_input as resolve

        spec = road_input if road_input is not None else resolve(scenario)
        road = RigSineRoad(amplitude=amplitude, frequency=frequency, driven=spec.driven,
                           delays=spec.delays)  # fmt: skip
        recorded = outputs
    metrics = scenario.metrics.model_copy(update={"steady_start": settle})
    if quarter:
        sc = scenario.model_copy(update={"road": road, "metrics": metrics})
        res = simulate(sc, duration=settle + window, record_every=every,
                       record_signals=recorded, on_error="return")  # fmt: skip
    else:  # a rig road has no TOML form: set on the validated scenario, run from it
        simulation = scenario.simulation.model_copy(
            update={"duration": settle + window, "record_every": every,
                    "record_signals": recorded}
        )  # fmt: skip
        sc = scenario.model_copy(update={"road": road, "simulation": simulation,
                                         "metrics": metrics})  # fmt: skip
        res = run_scenario(sc, on_error="return")
    steady = res.online_metrics.get("steady", {})
    max_u = float(steady.get("max_abs_u", math.nan))
    max_rtf = float(steady.get("max_abs_rtf", math.nan))
    limit = scenario.actuator.voltage_limit
    saturated = limit is not None and max_u >= (1.0 - _AT_LIMIT) * limit
    nan = dict.fromkeys(outputs, complex(math.nan, math.nan))
    if not res.completed:
        return SinePoint(frequency, nan, settle, window, math.nan, dict.fromkeys(outputs, math.nan),
                         max_u, max_rtf, saturated, res.status, res.message)  # fmt: skip
    s = res.signals
    t = s["t"]
    end = t[-1]
    sel = t >= end - window * (1.0 - 1e-9)
    first = sel & (t < end - 0.5 * window)
    second = sel & ~first
    if quarter:
        series = {"z_s_ddot": s["z_s_ddot"], "deflection": s["z_s"] - s["z_u"], "F_t": s["F_t"]}
    else:
        series = {o: s[o] for o in outputs}
    response, distortion = {}, {}
    change = 0.0
    scale = max((float(np.max(np.abs(y[sel]))) for y in series.values()), default=0.0)
    for name, y in series.items():
        h, rest = fit_sine(t[sel], y[sel], frequency)
        h1, _ = fit_sine(t[first], y[first], frequency)
        h2, _ = fit_sine(t[second], y[second], frequency)
        response[name] = h / amplitude
        distortion[name] = rest / (abs(h) / math.sqrt(2.0)) if h != 0 else math.inf
        if quarter or abs(h) > 1e-9 * scale:  # a motion the input does not excite
            change = max(change, abs(h2 - h1) / abs(h) if h != 0 else math.inf)
    return SinePoint(frequency, response, settle, window, change, distortion, max_u, max_rtf,
                     saturated)  # fmt: skip


def stepped_sines(
    scenario: Scenario,
    frequencies: Sequence[float],
    amplitude: float,
    *,
    settle: float | None = None,
    retry: bool = True,
    road_input: RoadInput | None = None,
) -> MeasuredResponse:
    """The road transmissibility of ``scenario``'s closed loop at ``frequencies`` (Hz)
    and road amplitude ``amplitude`` (m), by one sine-road run each (:func:`sine_point`).

    ``scenario`` is taken as given (use :func:`quiet_scenario` first for the response
    about rest); ``settle`` (s) defaults to :func:`settle_time`. With ``retry``, a run
    whose two half-window fits disagree by more than :data:`SETTLED_TOLERANCE` is run
    again with twice the wait (once); it keeps ``settled`` to show it. ``road_input``:
    where the road enters a car with several corners (:func:`sine_point`)."""
    wait = settle_time(scenario) if settle is None else float(settle)
    points = []
    for f in frequencies:
        point = sine_point(scenario, float(f), amplitude, wait, road_input)
        if retry and point.ok and not point.settled <= SETTLED_TOLERANCE:
            again = sine_point(scenario, float(f), amplitude, 2.0 * wait, road_input)
            if not again.ok or again.settled <= point.settled or not math.isfinite(point.settled):
                point = again
        points.append(point)
    limit = scenario.actuator.voltage_limit
    outputs = tuple(o for o, _, _ in transmissibilities(scenario))
    return MeasuredResponse(scenario.controller.name, float(amplitude), limit, tuple(points),
                            outputs)  # fmt: skip
