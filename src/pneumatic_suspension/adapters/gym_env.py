"""A Gymnasium environment: the agent drives the air-spring valves of the car.

Needs the ``gym`` extra (``pip install pneumatic-suspension[gym]``); gymnasium is
imported by this module only. Importing it registers the environment, so::

    import gymnasium as gym
    import pneumatic_suspension.adapters.gym_env  # registers PneumaticSuspension-v0
    env = gym.make("PneumaticSuspension-v0", scenario=..., max_time=10.0)
    # or, importing the module on the way:
    env = gym.make("pneumatic_suspension.adapters.gym_env:PneumaticSuspension-v0")

``gymnasium.make`` wraps it in a ``TimeLimit`` of ``max_episode_steps = 1000`` steps
(the default ``max_time`` / ``control_period`` = 10 s / 0.01 s; pass
``max_episode_steps=`` with another episode length; the environment truncates at
``max_time`` itself as well). Any vehicle (``[vehicle] model``: the quarter car, the
half car, the full car), either actuator, the scenario's sensors and faults.

* **action** - one normalised valve voltage per corner, ``Box(-1, 1, (n_corners,),
  float32)`` (the quarter car: 1; the half car: 2, ``front, rear``; the full car: 4,
  ``FL, FR, RL, RR``: the vehicle's ``corners``); each valve gets ``u = a * limit`` (V),
  ``limit`` the scenario's ``actuator.voltage_limit`` or 10 V if it has none.
  Out-of-range actions are clipped to [-1, 1]. The voltages are held over one control
  period.
* **observation** - the vehicle's measurement channels (its channel table,
  ``VehicleModel.channels()``: the quarter car's eight ``z_s, z_s_dot, z_u, z_u_dot,
  p_as, z_u_ddot, z_s_ddot, deflection``; a half or full car's eight per corner,
  ``CORNER.z_s`` ..., then the body's ``heave, heave_dot, heave_ddot, pitch, ...``;
  :attr:`PneumaticSuspensionEnv.observation_names`), only those of the kinds the car has
  sensors for when ``sensors.channels`` is set, at the end of the control period,
  through the scenario's sensor models (below), each divided by the scale of its kind
  in :data:`OBSERVATION_SCALES` (the quarter car's channels: 0.1 m, 1 m/s, 0.1 m, 1
  m/s, 1e5 Pa, 100 m/s^2, 10 m/s^2, 0.1 m) or :data:`BODY_OBSERVATION_SCALES` (the
  body's: 0.1 m or rad, 1 m/s or rad/s, 10 m/s^2 or rad/s^2), so that typical values
  are O(1), and clipped to ``[-OBSERVATION_BOUND, OBSERVATION_BOUND]`` = [-10, 10]:
  ``Box(-10, 10, (n,), float32)``, returned as float32. ``info["measurement"]`` is
  the same vector in SI units (float64), unscaled and unclipped; ``info["clipped"]``
  says whether any entry was clipped.
* **sensor models** (``[sensors]``, as the simulator's loop applies them, at each
  observation): bias, Gaussian noise (drawn from the environment's ``np_random``, so
  ``reset(seed=...)`` fixes it; ``sensors.seed`` is not used), quantisation
  (``resolution``), the sensor faults active then (``sensor_frozen``: the last reading;
  ``sensor_dropout``: 0) and the delay: ``sensors.delay`` observations (the agent's
  samples are the control periods; the first reading until then).
* **faults** - the plant's faults (``valve_stuck``, ``supply_lost``, ``leak``) are in
  the compiled plant as in :func:`..simulator.simulate`.
* **reward** (per control period, from the true state at its end)::

      r = -sum_j k_j^2 a_j^2 - rsd_penalty * #[|RSD_c| > 1] - rtf_penalty * #[|RTF_c| > 1]
          - failure_penalty * [terminated]

  ``a_j`` the body's comfort accelerations of the vehicle's metric layout (the quarter
  car: ``z_s_ddot`` in m/s^2, ``k = 1``, so the comfort term is ``-z_s_ddot^2`` in
  (m/s^2)^2; the half car ``heave_ddot`` (m/s^2) and ``pitch_ddot`` (rad/s^2), the full
  car also ``roll_ddot``, with ISO 2631-1's vibration-total-value factors ``k`` = 1,
  0.40, 0.63 (m/rad) of the layout's ``total_factors``: unweighted in frequency);
  ``#[...]`` counts the corners whose rattle-space use ``RSD = (z_s - z_u)/z_R`` (eq.
  13) or relative dynamic tyre load RTF (eq. 12, ``vehicles.quarter_car.relative_tire_force``:
  1 at lift-off) exceeds 1; defaults 10, 10 and 1000. A non-finite reward is
  ``-failure_penalty``. ``info`` holds ``accelerations`` (the ``a_j`` by name),
  ``rsd``, ``rtf`` and ``u`` (V) to split it: numbers on the quarter car (and
  ``z_s_ddot``), one entry per corner (arrays) on a car with several.
* **terminated** - the plant left its valid region (an air-spring volume closed, eq. 6;
  for the valve actuator an absolute chamber pressure not positive, status
  ``pressure``), or the state became non-finite (the last finite state is returned);
  **truncated** - ``max_time`` (s) reached.
* **reset(seed=...)** - if the scenario's road is ISO 8608 its seed becomes
  ``road.seed + offset`` with ``offset = seed`` (or, without a seed, drawn from
  ``np_random``), so the same seed gives the same road, noise and episode.

The plant is stepped and measured as the simulator does it
(:func:`..vehicles.compiled.advance`, :func:`..vehicles.compiled.measure`) at the
scenario's ``simulation.dt``; ``control_period`` must be a whole multiple of it. With
the ISO 6358 valve the state (``info["state"]``) has each corner's spool position
after the vehicle's states, starting closed (0), and the voltage drives the spool.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from .._compiling import model_entry
from ..faults import sensor_fault_table
from ..roads import ISO8608Road
from ..scenario import Scenario, load_scenario, paper_scenario
from ..sensors import ROW_BIAS, ROW_NOISE, ROW_RESOLUTION, SENSOR_DROPOUT
from ..simulator import build_model, initial_plant_state, plant_state_names
from ..status import NON_FINITE, OK, Status
from ..vehicles import compiled as vehicle

__all__ = ["BODY_OBSERVATION_SCALES", "ENV_ID", "MAX_EPISODE_STEPS", "OBSERVATION_BOUND",
           "OBSERVATION_SCALES", "PneumaticSuspensionEnv", "register_env"]  # fmt: skip

ENV_ID = "PneumaticSuspension-v0"
DEFAULT_VOLTAGE_LIMIT = 10.0  # V
#: The registered TimeLimit: the default max_time (10 s) over the default control period.
MAX_EPISODE_STEPS = 1000

#: (channel kind, scale, unit) of a corner's channels (the quarter car's measurement
#: vector): the observation is the measurement divided by its kind's scale.
OBSERVATION_SCALES: tuple[tuple[str, float, str], ...] = (
    ("z_s", 0.1, "m"),
    ("z_s_dot", 1.0, "m/s"),
    ("z_u", 0.1, "m"),
    ("z_u_dot", 1.0, "m/s"),
    ("p_as", 1.0e5, "Pa"),
    ("z_u_ddot", 100.0, "m/s^2"),
    ("z_s_ddot", 10.0, "m/s^2"),
    ("deflection", 0.1, "m"),
)
#: (channel kind, scale, unit) of the body's channels (a half or a full car).
BODY_OBSERVATION_SCALES: tuple[tuple[str, float, str], ...] = tuple(
    (f"{dof}{suffix}", scale, unit + per)
    for dof, unit in (("heave", "m"), ("pitch", "rad"), ("roll", "rad"))
    for suffix, scale, per in (("", 0.1, ""), ("_dot", 1.0, "/s"), ("_ddot", 10.0, "/s^2"))
)
_SCALE_OF_KIND = {kind: scale for kind, scale, _ in (*OBSERVATION_SCALES, *BODY_OBSERVATION_SCALES)}
#: The scaled observation is clipped to [-OBSERVATION_BOUND, OBSERVATION_BOUND].
OBSERVATION_BOUND = 10.0

FloatArray = npt.NDArray[np.float64]
Float32Array = npt.NDArray[np.float32]


@model_entry()
def _advance(
    model: Any,
    x: FloatArray,
    u: FloatArray,
    k0: int,
    dt: float,
    n: int,
    y: FloatArray,
    m: FloatArray,
    w: FloatArray,
) -> tuple[int, int]:
    """``n`` RK4 steps of ``dt`` from step index ``k0`` (time ``k0*dt``) with ``u`` held.

    ``x`` is advanced in place; on a non-finite state it is restored to the last finite
    one (the finite steps are taken again from the start, which gives the same state).
    ``y`` gets the noise-free measurement (every channel) and ``m`` the metric inputs
    (the vehicle's :class:`~..vehicles.interface.MetricLayout`: accelerations, ratios,
    settling displacements) at the returned state (``w`` scratch). Returns ``(status,
    steps_done)``.
    """
    n_x = x.shape[0]
    kbuf = np.empty((4, n_x))
    xs = np.empty(n_x)
    x_start = x.copy()
    exo0 = vehicle.exogenous_at(model, k0 * dt, w)
    status, done, exo = vehicle.advance(model, x, u, k0, dt, n, exo0, kbuf, xs, w)
    if status == NON_FINITE:
        done -= 1
        x[:] = x_start
        _, _, exo = vehicle.advance(model, x, u, k0, dt, done, exo0, kbuf, xs, w)
    aux = vehicle.measure(model, x, exo, y)
    vehicle.metric_inputs(model, x, exo, aux, m)
    return status, done


class PneumaticSuspensionEnv(gym.Env[Float32Array, Float32Array]):
    """The car with its valve voltages as the action (see the module docstring).

    Args:
        scenario: a :class:`Scenario`, a dict or a TOML path (default: the paper's
            section 4.1 set-up); its vehicle, actuator, road, manoeuvres, disturbances,
            faults, sensors, initial state, ``dt`` and valve limit are used, its
            controller is not.
        control_period: time (s) each action is held; a multiple of ``simulation.dt``.
        max_time: episode length (s); the road and disturbances are built for it.
        render_mode: ``None`` or ``"ansi"`` (a one-line text summary).
        rsd_penalty, rtf_penalty, failure_penalty: reward penalties (see above).
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 100}

    def __init__(
        self,
        scenario: Scenario | Mapping[str, Any] | str | None = None,
        *,
        control_period: float = 0.01,
        max_time: float = 10.0,
        render_mode: str | None = None,
        rsd_penalty: float = 10.0,
        rtf_penalty: float = 10.0,
        failure_penalty: float = 1000.0,
    ) -> None:
        if scenario is None:
            sc = paper_scenario("passive")
        elif isinstance(scenario, Scenario):
            sc = scenario
        else:
            sc = load_scenario(scenario)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}; valid: None, "
                f"{', '.join(self.metadata['render_modes'])}"
            )
        if not (math.isfinite(max_time) and max_time > 0.0):
            raise ValueError(f"max_time = {max_time} s must be > 0")
        dt = sc.simulation.dt
        ratio = control_period / dt
        n_sub = int(round(ratio))
        if n_sub < 1 or abs(ratio - n_sub) > 1e-6 * max(1.0, ratio):
            raise ValueError(
                f"control_period = {control_period} s must be a whole multiple (>= 1) of "
                f"simulation.dt = {dt} s"
            )
        for name, value in (("rsd_penalty", rsd_penalty), ("rtf_penalty", rtf_penalty),
                            ("failure_penalty", failure_penalty)):  # fmt: skip
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value}: must be a finite penalty >= 0")
        # the road and the disturbances tabulated for the whole episode
        self.scenario = sc.with_updates({"simulation.duration": float(max_time)})
        self.dt = float(dt)
        self.n_sub = n_sub
        self.control_period = n_sub * self.dt
        self.max_steps = int(math.ceil(max_time / self.control_period - 1e-9))
        self.max_time = float(max_time)
        self.render_mode = render_mode
        self.rsd_penalty = float(rsd_penalty)
        self.rtf_penalty = float(rtf_penalty)
        self.failure_penalty = float(failure_penalty)
        limit = sc.actuator.voltage_limit
        self.voltage_limit = DEFAULT_VOLTAGE_LIMIT if limit is None else float(limit)
        car = self.scenario.vehicle
        self.corners: tuple[str, ...] = tuple(car.corners)
        self._quarter = len(self.corners) == 1
        channels = car.channels()
        have = self.scenario.sensors.channels
        #: the observed channels: indices into the vehicle's channel table
        self._observed = np.array(
            [i for i, ch in enumerate(channels) if have is None or ch.kind in have],
            dtype=np.int64,
        )
        self.observation_names: tuple[str, ...] = tuple(channels[i].name for i in self._observed)
        self.observation_units: tuple[str, ...] = tuple(channels[i].unit for i in self._observed)
        self._scales = np.array([_SCALE_OF_KIND[channels[i].kind] for i in self._observed])
        n_obs = self._observed.size
        self.action_space = spaces.Box(-1.0, 1.0, shape=(len(self.corners),), dtype=np.float32)
        self.observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, shape=(n_obs,), dtype=np.float32
        )
        sensors = self.scenario.sensors
        self._sensor_table = sensors.table(channels)
        self._noisy = bool(np.any(self._sensor_table[ROW_NOISE] > 0.0))
        self._sensor_faults = sensor_fault_table(self.scenario.faults, [c.name for c in channels])
        self._delay = int(sensors.delay)
        layout = car.metric_layout()
        self.acceleration_names: tuple[str, ...] = tuple(a for a, _ in layout.accelerations)
        factors = layout.total_factors or (1.0,) * len(self.acceleration_names)
        self._comfort_weights = np.square(np.array(factors[: len(self.acceleration_names)]))
        n_acc = len(self.acceleration_names)
        self._rsd_index = np.array(
            [n_acc + i for i, r in enumerate(layout.ratios) if r.split(".")[-1] == "RSD"]
        )
        self._rtf_index = np.array(
            [n_acc + i for i, r in enumerate(layout.ratios) if r.split(".")[-1] == "RTF"]
        )
        self._iso_road = isinstance(self.scenario.road, ISO8608Road)
        self._model = build_model(self.scenario)
        self._m = np.zeros(layout.n_inputs)
        self._w = np.zeros((len(self._model.roads), 2))
        self._ua = np.zeros(len(self.corners))
        self._model_seed: int | None = None
        self._x = initial_plant_state(self.scenario)
        n_y = len(channels)
        self._y = np.zeros(n_y)
        self._held = np.full(n_y, math.nan)
        self._delayed = np.zeros((self._delay + 1, n_y))
        self._n_readings = 0
        self._k = 0  # RK4 steps done
        self._steps = 0  # control periods done
        self._status = OK
        self._measurement = np.zeros(n_obs)
        self._clipped = False

    # -- helpers --------------------------------------------------------------------
    def _build_road(self, offset: int) -> None:
        road = self.scenario.road
        assert isinstance(road, ISO8608Road)
        seed = int(road.seed) + int(offset)
        if seed != self._model_seed:
            sc = self.scenario.with_updates({"road.seed": seed})
            self._model = build_model(sc)
            self._model_seed = seed

    def _sense(self) -> FloatArray:
        """Every channel's reading at the current time through the sensor models, in the
        order of :func:`..sensors.sense` and :func:`..sensors.delayed` (bias, noise,
        quantisation, faults, delay); the noise drawn from ``np_random``."""
        table = self._sensor_table
        y = self._y + table[ROW_BIAS]
        if self._noisy:
            y += table[ROW_NOISE] * self.np_random.standard_normal(y.size)
        q = table[ROW_RESOLUTION]
        quantised = q > 0.0
        y[quantised] = q[quantised] * np.floor(y[quantised] / q[quantised] + 0.5)
        t = self._k * self.dt
        for channel, kind, start, end in self._sensor_faults:
            if start <= t < end:
                c = int(channel)
                if kind == SENSOR_DROPOUT:
                    y[c] = 0.0
                elif not math.isnan(self._held[c]):  # frozen: the last reading
                    y[c] = self._held[c]
        self._held[:] = y
        if self._delay > 0:  # the reading `delay` observations ago (the first until then)
            j = self._n_readings
            ring = self._delayed
            ring[j % ring.shape[0]] = y
            y = ring[(j - self._delay) % ring.shape[0] if j >= self._delay else 0].copy()
        self._n_readings += 1
        return y

    def _observation(self) -> Float32Array:
        """The scaled, clipped observation (float32); keeps the SI measurement for
        ``info``."""
        y = self._sense()[self._observed]
        self._measurement = y
        scaled = y / self._scales
        obs = np.clip(scaled, -OBSERVATION_BOUND, OBSERVATION_BOUND)
        self._clipped = bool(np.any(obs != scaled))
        return obs.astype(np.float32)

    def _per_corner(self, values: FloatArray) -> float | FloatArray:
        return float(values[0]) if self._quarter else values.copy()

    def _info(self) -> dict[str, Any]:
        accelerations = self._m[: len(self.acceleration_names)]
        info: dict[str, Any] = {
            "t": self._k * self.dt,
            "u": self._per_corner(self._ua),
            "rsd": self._per_corner(self._m[self._rsd_index]),
            "rtf": self._per_corner(self._m[self._rtf_index]),
            "accelerations": dict(
                zip(self.acceleration_names, map(float, accelerations), strict=True)
            ),  # fmt: skip
            "state": self._x.copy(),
            "measurement": self._measurement.copy(),
            "clipped": self._clipped,
            "status": Status(self._status).label,
        }
        if self._quarter:
            info["z_s_ddot"] = float(accelerations[0])
        return info

    def _advance(self, n: int) -> tuple[int, int]:
        return _advance(
            self._model, self._x, self._ua, self._k, self.dt, n, self._y, self._m, self._w
        )

    # -- the Gymnasium API ------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Float32Array, dict[str, Any]]:
        """Start an episode at ``scenario.initial_state`` (or ``options["initial_state"]``:
        the vehicle's own states in order (the quarter car's ``z_s, z_s_dot, z_u,
        z_u_dot, p_as``), and for the valve actuator optionally each corner's spool
        position after them; without them the spools start closed)."""
        super().reset(seed=seed)
        if self._iso_road:
            offset = seed if seed is not None else int(self.np_random.integers(0, 2**31))
            self._build_road(offset)
        x0 = initial_plant_state(self.scenario)
        if options and "initial_state" in options:
            given = np.asarray(options["initial_state"], dtype=np.float64).ravel()
            names = plant_state_names(self.scenario)
            n_own = len(self.scenario.vehicle.vehicle_states())
            if given.size not in (n_own, x0.size):
                raise ValueError(
                    f"options['initial_state']: {given.size} values; expected {n_own} "
                    f"or {x0.size} ({', '.join(names)})"
                )
            x0[: given.size] = given
        self._x = np.ascontiguousarray(x0, dtype=np.float64).copy()
        self._k = 0
        self._steps = 0
        self._status = OK
        self._ua[:] = 0.0
        self._held[:] = math.nan
        self._delayed[:] = 0.0
        self._n_readings = 0
        self._advance(0)
        obs = self._observation()
        return obs, self._info()

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[Float32Array, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold the voltages ``action * limit`` (V; ``action`` in [-1, 1], one per
        corner) over one control period."""
        if self._status != OK:
            raise RuntimeError("step() after the episode terminated; call reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != len(self.corners):
            raise ValueError(
                f"action: {a.size} values; expected {len(self.corners)}, one per corner "
                f"({', '.join(self.corners)}), each in [-1, 1]"
            )
        # a NaN action stays NaN (the plant then stops, non-finite)
        self._ua[:] = np.where(np.isfinite(a), self.voltage_limit * np.clip(a, -1.0, 1.0), a)
        status, done = self._advance(self.n_sub)
        self._k += done
        self._steps += 1
        self._status = int(status)
        terminated = self._status != OK
        truncated = not terminated and self._steps >= self.max_steps
        accelerations = self._m[: len(self.acceleration_names)]
        reward = -float(np.sum(self._comfort_weights * accelerations * accelerations))
        reward -= self.rsd_penalty * int(np.sum(np.abs(self._m[self._rsd_index]) > 1.0))
        reward -= self.rtf_penalty * int(np.sum(np.abs(self._m[self._rtf_index]) > 1.0))
        if terminated:
            reward -= self.failure_penalty
        if not math.isfinite(reward):
            reward = -self.failure_penalty
        obs = self._observation()
        return obs, reward, terminated, truncated, self._info()

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        t = f"t={self._k * self.dt:8.4f} s"
        if self._quarter:
            x, a_s = self._x, self._m[0]
            return (
                f"{t}  z_s={x[0]: .5f} m  z_u={x[2]: .5f} m  p_as={x[4]: .4g} Pa  "
                f"u={self._ua[0]: .3f} V  a_s={a_s: .3f} m/s^2  "
                f"RSD={self._m[self._rsd_index[0]]: .3f}  RTF={self._m[self._rtf_index[0]]: .3f}"
            )
        volts = " ".join(f"{u: .3f}" for u in self._ua)
        acc = "  ".join(
            f"{n}={v: .3f}" for n, v in zip(self.acceleration_names, self._m, strict=False)
        )
        rsd = float(np.max(np.abs(self._m[self._rsd_index])))
        rtf = float(np.max(np.abs(self._m[self._rtf_index])))
        return f"{t}  u=[{volts}] V  {acc}  max|RSD|={rsd:.3f}  max|RTF|={rtf:.3f}"


def register_env() -> None:
    """Register :class:`PneumaticSuspensionEnv` with gymnasium as ``PneumaticSuspension-v0``
    with ``max_episode_steps = MAX_EPISODE_STEPS`` (idempotent; done when this module is
    imported); then ``gymnasium.make("PneumaticSuspension-v0", scenario=...)``."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="pneumatic_suspension.adapters.gym_env:PneumaticSuspensionEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )


register_env()
