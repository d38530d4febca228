"""A learned policy: a small MLP trained by reinforcement learning (``scripts/train_learned.py``,
stable-baselines3 PPO on the Gymnasium environment with the real valve and ISO 8608 roads),
exported to numpy and evaluated here by a numba-compiled step (docs/controllers.md,
"learned"). No torch or stable-baselines3 is needed to run it.

Per corner: the policy reads one corner's channels (and its own previous command) and
commands that corner's valve, so the same file runs on a quarter, a half or a full car.

The policy file (``.npz``, :data:`POLICY_FORMAT`) holds

* ``inputs``: the names of the policy's inputs, in order: channels of
  :data:`~.interface.MEASUREMENTS` and ``"command"`` (the controller's previous
  normalised command ``u / voltage_limit``: with an ECU's one-sample delay, the command
  being applied over the coming sample);
* ``input_scale`` (SI units of each input, ``command``: 1): ``o = clip(y / scale, -input_clip,
  input_clip)`` (the environment's scaled observation);
* ``obs_mean``, ``obs_var``, ``obs_epsilon``, ``obs_clip``: the running normalisation
  learned in training (stable-baselines3 ``VecNormalize``):
  ``n = clip((o - mean) / sqrt(var + epsilon), -obs_clip, obs_clip)``;
* ``weight_0, bias_0, ..., weight_L, bias_L``: the layers (``weight_i`` of shape
  (out, in)), ``tanh`` between them and ``output_activation`` (``"identity"``, PPO's
  Gaussian mean; ``"tanh"``, SAC's squashed mean) after the last; the output ``a`` is the
  normalised command, clipped to [-1, 1], and ``u = a * limit`` (V): the scenario's valve
  limit, or without one the file's ``voltage_limit`` (the limit it was trained on);
* ``sample_period`` (s): the period it was trained at (documentation: the step runs at
  the scenario's sample period), and ``training`` (JSON: hyperparameters, seeds, time).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field, field_validator

from .interface import MEASUREMENTS, ControllerConfig, register_controller

POLICY_FORMAT = "pneumatic_suspension.learned/1"
#: The policy shipped with the package (src/pneumatic_suspension/data/).
DEFAULT_POLICY = "learned_policy.npz"
COMMAND_INPUT = "command"
OUTPUT_ACTIVATIONS = ("identity", "tanh")
TRAINED_VOLTAGE_LIMIT = 10.0  # V: the default of an older file without ``voltage_limit``

# header of the packed design block (floats): n_in, n_layers, output tanh?, input clip,
# obs clip, then the sizes of the layers' inputs and the output (n_layers + 1), the input
# indices (n_in; -1 = the previous command), scale, mean, 1/sqrt(var + eps) (n_in each),
# then per layer its weights (out x in, row-major) and biases.
HEADER = 5


def default_policy_path() -> Path:
    """The shipped policy file."""
    return Path(str(resources.files("pneumatic_suspension") / "data" / DEFAULT_POLICY))


def _bad(path: str, what: str) -> ValueError:
    return ValueError(
        f"controller.policy = {path!r}: {what}; expected an .npz written by "
        f"scripts/train_learned.py (format {POLICY_FORMAT!r}: inputs, input_scale, "
        "obs_mean, obs_var, weight_0, bias_0, ...)"
    )


class Policy:
    """A loaded, checked policy file (see the module docstring)."""

    def __init__(self, path: str, data: dict[str, Any]) -> None:
        self.path = path
        self.inputs: tuple[str, ...] = tuple(str(s) for s in data["inputs"])
        self.input_scale = np.asarray(data["input_scale"], dtype=np.float64)
        self.input_clip = float(data["input_clip"])
        self.obs_mean = np.asarray(data["obs_mean"], dtype=np.float64)
        self.obs_var = np.asarray(data["obs_var"], dtype=np.float64)
        self.obs_epsilon = float(data["obs_epsilon"])
        self.obs_clip = float(data["obs_clip"])
        self.output_activation = str(data["output_activation"])
        self.sample_period = float(data["sample_period"])
        self.voltage_limit = float(data.get("voltage_limit", TRAINED_VOLTAGE_LIMIT))
        self.training: dict[str, Any] = json.loads(str(data.get("training", "{}")))
        self.weights: list[npt.NDArray[np.float64]] = []
        self.biases: list[npt.NDArray[np.float64]] = []
        i = 0
        while f"weight_{i}" in data:
            self.weights.append(np.asarray(data[f"weight_{i}"], dtype=np.float64))
            self.biases.append(np.asarray(data[f"bias_{i}"], dtype=np.float64))
            i += 1
        self._check()

    def _check(self) -> None:
        n = len(self.inputs)
        bad = [c for c in self.inputs if c not in MEASUREMENTS and c != COMMAND_INPUT]
        if n == 0 or bad:
            raise _bad(self.path, f"inputs {list(self.inputs)}: each must be one of "
                       f"{', '.join(MEASUREMENTS)} or {COMMAND_INPUT!r}")  # fmt: skip
        for name in ("input_scale", "obs_mean", "obs_var"):
            v = getattr(self, name)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise _bad(self.path, f"{name} has shape {v.shape}; {n} finite values expected")
        if np.any(self.input_scale <= 0.0) or np.any(self.obs_var < 0.0):
            raise _bad(self.path, "input_scale must be > 0 and obs_var >= 0")
        for name in ("input_clip", "obs_clip", "obs_epsilon", "sample_period", "voltage_limit"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise _bad(self.path, f"{name} = {getattr(self, name)} must be > 0")
        if self.output_activation not in OUTPUT_ACTIVATIONS:
            raise _bad(self.path, f"output_activation = {self.output_activation!r}; valid: "
                       f"{', '.join(OUTPUT_ACTIVATIONS)}")  # fmt: skip
        if not self.weights:
            raise _bad(self.path, "no layers (weight_0, bias_0)")
        width = n
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                raise _bad(self.path, f"weight_{i} {w.shape} / bias_{i} {b.shape} do not "
                           f"chain: (out, {width}) and (out,) expected")  # fmt: skip
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise _bad(self.path, f"weight_{i} or bias_{i} is not finite")
            width = w.shape[0]
        if width != 1:
            raise _bad(self.path, f"the last layer has {width} outputs; 1 expected (the valve)")

    def measurements(self) -> tuple[str, ...]:
        return tuple(c for c in MEASUREMENTS if c in self.inputs)

    def packed(self) -> npt.NDArray[np.float64]:
        """The design block the compiled step reads (``HEADER`` above)."""
        sizes = [len(self.inputs)] + [w.shape[0] for w in self.weights]
        index = [-1.0 if c == COMMAND_INPUT else float(MEASUREMENTS.index(c)) for c in self.inputs]
        head = [len(self.inputs), len(self.weights), self.output_activation == "tanh",
                self.input_clip, self.obs_clip]  # fmt: skip
        parts = [np.asarray(head + sizes + index, dtype=np.float64), self.input_scale,
                 self.obs_mean, 1.0 / np.sqrt(self.obs_var + self.obs_epsilon)]  # fmt: skip
        for w, b in zip(self.weights, self.biases, strict=True):
            parts += [w.ravel(), b]
        return np.ascontiguousarray(np.concatenate(parts))

    def forward(self, inputs: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The normalised command (before the [-1, 1] clip) for input rows ``inputs``
        (n, n_in) in SI units (numpy; the compiled step does the same)."""
        x = np.atleast_2d(np.asarray(inputs, dtype=np.float64))
        o = np.clip(x / self.input_scale, -self.input_clip, self.input_clip)
        h = (o - self.obs_mean) / np.sqrt(self.obs_var + self.obs_epsilon)
        h = np.clip(h, -self.obs_clip, self.obs_clip)
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w.T + b
            if i < len(self.weights) - 1 or self.output_activation == "tanh":
                h = np.tanh(h)
        return np.asarray(h[:, 0])


@lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int) -> Policy:
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError) as err:
        raise _bad(path, f"not a readable .npz ({type(err).__name__}: {err})") from None
    fmt = str(data.get("format", ""))
    if fmt != POLICY_FORMAT:
        raise _bad(path, f"format = {fmt!r}")
    try:
        return Policy(path, data)
    except KeyError as err:
        raise _bad(path, f"the key {err.args[0]!r} is missing") from None


def load_policy(policy: str | Path | None = None) -> Policy:
    """The policy in file ``policy`` (default: the shipped one), checked."""
    path = default_policy_path() if policy is None else Path(policy)
    if not path.is_file():
        raise _bad(str(policy if policy is not None else path), "no such file")
    return _load(str(path), path.stat().st_mtime_ns)


class LearnedConfig(ControllerConfig):
    """An MLP policy trained by reinforcement learning (PPO), per corner, from a file."""

    name: Literal["learned"] = "learned"
    policy: str | None = Field(
        None,
        description="the policy file (.npz written by scripts/train_learned.py); none: "
        "the shipped data/learned_policy.npz (PPO on the real valve, ISO 8608 A-D)",
    )

    measures: ClassVar[tuple[str, ...]] = MEASUREMENTS
    parameter_names: ClassVar[tuple[str, ...]] = ("voltage_limit", "design")
    diagnostics: ClassVar[tuple[str, ...]] = ("action",)

    @field_validator("policy")
    @classmethod
    def _policy_loads(cls, value: str | None) -> str | None:
        load_policy(value)  # raises a ValueError naming the field, the value, the format
        return value

    def loaded(self) -> Policy:
        return load_policy(self.policy)

    def measurements(self) -> tuple[str, ...]:
        return self.loaded().measurements()

    def parameters(self, plant: Any, sample_period: float, voltage_limit: float) -> dict[str, Any]:
        policy = self.loaded()
        limit = voltage_limit if math.isfinite(voltage_limit) else policy.voltage_limit
        return {"voltage_limit": limit, "design": policy.packed()}

    def initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The previous normalised command: 0 (the valve starts closed)."""
        return np.zeros(1)


P = LearnedConfig.P
D = LearnedConfig.D


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def learned_step(t, y, state, p, sample_period, diag):
    g = p[P.design :]
    n_in = int(g[0])
    n_layers = int(g[1])
    out_tanh = g[2] != 0.0
    input_clip = g[3]
    obs_clip = g[4]
    at = HEADER
    width = 0
    for i in range(n_layers + 1):
        width = max(width, int(g[at + i]))
    at += n_layers + 1
    idx_at = at
    scale_at = idx_at + n_in
    mean_at = scale_at + n_in
    inv_std_at = mean_at + n_in
    at = inv_std_at + n_in
    h = np.empty(width)
    h_next = np.empty(width)
    for j in range(n_in):  # eq.: o = clip(y/scale), n = clip((o - mean)/std)
        k = int(g[idx_at + j])
        x = state[0] if k < 0 else y[k]
        o = min(max(x / g[scale_at + j], -input_clip), input_clip)
        v = (o - g[mean_at + j]) * g[inv_std_at + j]
        h[j] = min(max(v, -obs_clip), obs_clip)
    n_prev = n_in
    for layer in range(n_layers):
        n_out = int(g[HEADER + layer + 1])
        for r in range(n_out):
            s = g[at + n_out * n_prev + r]  # the bias after the weights
            for c in range(n_prev):
                s += g[at + r * n_prev + c] * h[c]
            h_next[r] = math.tanh(s) if (layer < n_layers - 1 or out_tanh) else s
        at += n_out * n_prev + n_out
        for r in range(n_out):
            h[r] = h_next[r]
        n_prev = n_out
    a = h[0]
    diag[D.action] = a
    a = min(max(a, -1.0), 1.0)  # NaN passes through: an unread channel shows
    state[0] = a
    return a * p[P.voltage_limit], 0


register_controller(LearnedConfig, step=learned_step)
