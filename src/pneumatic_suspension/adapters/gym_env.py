"""A Gymnasium environment: the agent drives the air-spring valve of the quarter car.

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
``max_time`` itself as well).

* **action** - the normalised valve voltage ``a`` in ``Box(-1, 1, (1,), float64)``; the
  valve gets ``u = a * limit`` (V), ``limit`` the scenario's ``actuator.voltage_limit``
  or 10 V if it has none. Out-of-range actions are clipped to [-1, 1]. The voltage is
  held over one control period.
* **observation** - the eight channels of the measurement vector ``z_s, z_s_dot,
  z_u, z_u_dot, p_as, z_u_ddot, z_s_ddot, deflection`` at the end of the control
  period, with the scenario's sensor noise (drawn from the environment's
  ``np_random``), each divided by its scale in :data:`OBSERVATION_SCALES` (0.1 m,
  1 m/s, 0.1 m, 1 m/s, 1e5 Pa, 100 m/s^2, 10 m/s^2, 0.1 m, so that typical values are
  O(1)) and clipped to ``[-OBSERVATION_BOUND,
  OBSERVATION_BOUND]`` = [-10, 10]: ``Box(-10, 10, (8,), float64)``. ``info["measurement"]``
  is the same vector in SI units, unscaled and unclipped; ``info["clipped"]`` says whether
  any entry was clipped.
* **reward** (per control period, from the true state at its end)::

      r = -z_s_ddot^2 - rsd_penalty * [|RSD| > 1] - rtf_penalty * [|RTF| > 1]
          - failure_penalty * [terminated]

  (``z_s_ddot`` in m/s^2, so the comfort term is in (m/s^2)^2.) ``RSD = (z_s -
  z_u)/z_R`` (rattle-space use, eq. 13), RTF the relative dynamic tire load (eq. 12,
  ``vehicles.quarter_car.relative_tire_force``: 1 at lift-off); defaults 10, 10 and
  1000. A non-finite reward is ``-failure_penalty``. ``info`` holds ``z_s_ddot``,
  ``rsd``, ``rtf`` and ``u`` (V) to split it.
* **terminated** - the air-spring volume left its valid region (``z_as0 + z_s - z_u <=
  0``, eq. 6), for the valve actuator the absolute chamber pressure is not positive
  (status ``pressure``), or the state became non-finite (the last finite state is
  returned); **truncated** - ``max_time`` (s) reached.
* **reset(seed=...)** - if the scenario's road is ISO 8608 its seed becomes
  ``road.seed + offset`` with ``offset = seed`` (or, without a seed, drawn from
  ``np_random``), so the same seed gives the same road, noise and episode.

The plant is stepped and measured as the simulator does it
(:func:`..vehicles.compiled.advance`, :func:`..vehicles.compiled.measure`) at the
scenario's ``simulation.dt``; ``control_period``
must be a whole multiple of it. Both actuators (``[actuator] model``): with the ISO 6358
valve the state (``info["state"]``) has the spool position as a sixth entry, starting
closed (0), and the voltage drives the spool; the observation is the same measurement
vector. Faults and sensor delay, bias and resolution are refused (sensor noise is
drawn here, as documented above).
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
from ..controllers.interface import MEASUREMENTS, Y
from ..roads import ISO8608Road
from ..scenario import Scenario, load_scenario, paper_scenario
from ..simulator import (
    build_model,
    initial_plant_state,
    plant_state_names,
    require_ideal_sensors_and_no_faults,
)
from ..status import NON_FINITE, OK, Status
from ..vehicles import compiled as vehicle

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "OBSERVATION_BOUND", "OBSERVATION_SCALES",
           "PneumaticSuspensionEnv", "register_env"]  # fmt: skip

ENV_ID = "PneumaticSuspension-v0"
DEFAULT_VOLTAGE_LIMIT = 10.0  # V
#: The registered TimeLimit: the default max_time (10 s) over the default control period.
MAX_EPISODE_STEPS = 1000

#: (measurement, scale, unit): the observation is the measurement divided by its scale.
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
#: The scaled observation is clipped to [-OBSERVATION_BOUND, OBSERVATION_BOUND].
OBSERVATION_BOUND = 10.0
_SCALES = np.array([scale for _, scale, _ in OBSERVATION_SCALES])

FloatArray = npt.NDArray[np.float64]


N_MEASUREMENTS = len(MEASUREMENTS)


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
    ``y`` gets the noise-free measurement and ``m`` the metric inputs (the quarter car's
    body acceleration, RSD, RTF, z_s) at the returned state (``w`` scratch). Returns
    ``(status, steps_done)``. ``x`` has 5 entries, or 6 (the spool) for the valve
    actuator.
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


class PneumaticSuspensionEnv(gym.Env[FloatArray, FloatArray]):
    """The quarter car with the valve voltage as the action (see the module docstring).

    Args:
        scenario: a :class:`Scenario`, a dict or a TOML path (default: the paper's
            section 4.1 set-up); its plant, road, disturbances, initial state, ``dt``,
            valve limit and sensor noise are used, its controller is not.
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
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
        self.observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, shape=(N_MEASUREMENTS,), dtype=np.float64
        )
        self._noise_std = sc.sensors.noise_std()
        self._iso_road = isinstance(self.scenario.road, ISO8608Road)
        require_ideal_sensors_and_no_faults(self.scenario, "PneumaticSuspensionEnv")
        if len(self.scenario.vehicle.corners) != 1:
            raise ValueError("PneumaticSuspensionEnv: a quarter car (one valve) only")
        self._model = build_model(self.scenario)
        self._m = np.zeros(self.scenario.vehicle.metric_layout().n_inputs)
        self._w = np.zeros((len(self._model.roads), 2))
        self._ua = np.zeros(1)
        self._model_seed: int | None = None
        self._x = initial_plant_state(self.scenario)
        self._y = np.zeros(N_MEASUREMENTS)
        self._k = 0  # RK4 steps done
        self._steps = 0  # control periods done
        self._u = 0.0
        self._rsd = 0.0
        self._rtf = 0.0
        self._status = OK
        self._measurement = np.zeros(N_MEASUREMENTS)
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

    def _observation(self) -> FloatArray:
        """The scaled, clipped observation; keeps the SI measurement for ``info``."""
        y = self._y.copy()
        if np.any(self._noise_std > 0.0):
            y += self._noise_std * self.np_random.standard_normal(N_MEASUREMENTS)
        self._measurement = y
        scaled = y / _SCALES
        obs = np.clip(scaled, -OBSERVATION_BOUND, OBSERVATION_BOUND)
        self._clipped = bool(np.any(obs != scaled))
        return obs

    def _info(self) -> dict[str, Any]:
        return {
            "t": self._k * self.dt,
            "u": self._u,
            "rsd": self._rsd,
            "rtf": self._rtf,
            "z_s_ddot": float(self._y[Y.z_s_ddot]),
            "state": self._x.copy(),
            "measurement": self._measurement.copy(),
            "clipped": self._clipped,
            "status": Status(self._status).label,
        }

    def _advance(self, n: int) -> tuple[int, int]:
        status, done = _advance(
            self._model, self._x, self._ua, self._k, self.dt, n, self._y, self._m, self._w
        )
        self._rsd, self._rtf = float(self._m[1]), float(self._m[2])  # RSD, RTF
        return status, done

    # -- the Gymnasium API ------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Start an episode at ``scenario.initial_state`` (or ``options["initial_state"]``:
        ``z_s, z_s_dot, z_u, z_u_dot, p_as``, and for the valve actuator optionally the
        spool position after them; without it the spool starts closed)."""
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
        self._u = 0.0
        self._status = OK
        self._ua[0] = 0.0
        self._advance(0)
        obs = self._observation()
        return obs, self._info()

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold the voltage ``action * limit`` (V; ``action`` in [-1, 1]) over one
        control period."""
        if self._status != OK:
            raise RuntimeError("step() after the episode terminated; call reset()")
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        u = self.voltage_limit * min(max(a, -1.0), 1.0) if math.isfinite(a) else a
        self._u = u
        self._ua[0] = u
        status, done = self._advance(self.n_sub)
        self._k += done
        self._steps += 1
        self._status = int(status)
        terminated = self._status != OK
        truncated = not terminated and self._steps >= self.max_steps
        a_s = float(self._y[Y.z_s_ddot])
        reward = -a_s * a_s
        if abs(self._rsd) > 1.0:
            reward -= self.rsd_penalty
        if abs(self._rtf) > 1.0:
            reward -= self.rtf_penalty
        if terminated:
            reward -= self.failure_penalty
        if not math.isfinite(reward):
            reward = -self.failure_penalty
        obs = self._observation()
        return obs, reward, terminated, truncated, self._info()

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        x = self._x
        return (
            f"t={self._k * self.dt:8.4f} s  z_s={x[0]: .5f} m  z_u={x[2]: .5f} m  "
            f"p_as={x[4]: .4g} Pa  u={self._u: .3f} V  a_s={self._y[Y.z_s_ddot]: .3f} m/s^2  "
            f"RSD={self._rsd: .3f}  RTF={self._rtf: .3f}"
        )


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
