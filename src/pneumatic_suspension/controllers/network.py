"""The adaptive radial-basis-function network of the paper (eqs. 64-67).

``f(X) ~ W_hat^T S(X)`` with Gaussian nodes ``S_i(X) = exp(-||X - c_i||^2 / sigma^2)``
(eq. 65) and the leaky adaptive law ``W_hat' = Lambda_h (S(X) z2 - delta_h W_hat)``
(eq. 67). Input ``X = [x1, x2, x3, x4]`` (m, m/s, m, m/s).

Centres: the paper gives "n = 21, zeta = [-2, 0.1, 2]". This project reads it as 21
centres evenly spaced from -2 to 2 (step 0.2), each the same in every input dimension,
``c_i = c_i * [1, 1, 1, 1]`` (see docs/paper-notes.md, "RBF centres and width").
Between samples the weights are advanced exactly for inputs held (zero-order hold):
the law is linear in W_hat, so ``W(t+h) = e^(-L d h) W + (1 - e^(-L d h))/d * S z2``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .._compiling import inlined

N_INPUTS = 4
# packed layout: [n, Lambda_h, delta_h, sigma, c_0 (4 values), c_1, ...]
_N, _LAMBDA, _DELTA, _SIGMA, _CENTRES = 0, 1, 2, 3, 4


class NetworkSettings(BaseModel):
    """RBF network (paper: n = 21, Lambda_h = 50, delta_h = 30, sigma = 0.01)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    n_nodes: int = Field(21, ge=1, le=10000, description="number of Gaussian nodes n")
    centre_min: float = Field(-2.0, ge=-1.0e3, le=1.0e3, description="first centre")
    centre_max: float = Field(2.0, ge=-1.0e3, le=1.0e3, description="last centre")
    width: float = Field(0.01, gt=0.0, le=1.0e3, description="sigma of eq. (65)")
    learning_rate: float = Field(50.0, gt=0.0, le=1.0e7, description="Lambda_h of eq. (67)")
    leakage: float = Field(30.0, ge=0.0, le=1.0e7, description="delta_h of eq. (67)")
    initial_weight: float = Field(0.0, ge=-1.0e6, le=1.0e6, description="W_hat(0) entries")

    @model_validator(mode="after")
    def _check(self) -> NetworkSettings:
        if self.n_nodes > 1 and not self.centre_max > self.centre_min:
            raise ValueError(
                f"network: centre_max = {self.centre_max} must exceed centre_min = "
                f"{self.centre_min}"
            )
        return self

    def centres(self) -> npt.NDArray[np.float64]:
        """Centres, shape (n_nodes, 4)."""
        c = np.linspace(self.centre_min, self.centre_max, self.n_nodes)
        return np.repeat(c[:, None], N_INPUTS, axis=1)

    def pack(self) -> npt.NDArray[np.float64]:
        head = [float(self.n_nodes), self.learning_rate, self.leakage, self.width]
        return np.concatenate([head, self.centres().ravel()])

    def initial_weights(self) -> npt.NDArray[np.float64]:
        return np.full(self.n_nodes, self.initial_weight)


@inlined
def _inverse_width2(net: npt.NDArray[np.float64]) -> float:
    """``1 / sigma^2`` (1/unit of X squared), the same for every node: computed once per
    call of the network, not once per node (21 divisions a sample in the paper's run;
    the weights' stores may alias ``net``, so the compiler cannot hoist it itself)."""
    return 1.0 / (net[_SIGMA] * net[_SIGMA])


@inlined
def _activation(
    net: npt.NDArray[np.float64],
    i: int,
    x: tuple[float, float, float, float],
    x_dot: tuple[float, float, float, float],
    inv_s2: float,
) -> tuple[float, float]:
    """Node i's activation S_i(X) (eq. 65) and its time derivative along x_dot;
    ``inv_s2``: :func:`_inverse_width2`."""
    base = _CENTRES + N_INPUTS * i
    d2 = 0.0
    proj = 0.0
    for j in range(N_INPUTS):
        diff = x[j] - net[base + j]
        d2 += diff * diff
        proj += diff * x_dot[j]
    arg = d2 * inv_s2
    # exp underflows to exactly 0 beyond 745: skip its slow denormal path
    s = math.exp(-arg) if arg < 745.0 else 0.0
    return s, -2.0 * inv_s2 * proj * s


@inlined
def rbf_step(
    net: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    x: tuple[float, float, float, float],
    x_dot: tuple[float, float, float, float],
    z2: float,
    h: float,
) -> tuple[float, float, float]:
    """Network output, its exact time derivative, and one adaptive-law step.

    Returns ``(W^T S(X), d/dt (W^T S(X)), ||W||)`` at the current weights (the time
    derivative includes ``W_hat'`` of eq. 67 and ``dS/dt`` along ``x_dot``), then
    advances ``weights`` in place over ``h`` seconds with ``S`` and ``z2`` held.
    """
    n = int(net[_N])
    lam = net[_LAMBDA]
    delta = net[_DELTA]
    if delta > 0.0:
        decay = math.exp(-lam * delta * h)
        gain = (1.0 - decay) / delta
    else:
        decay = 1.0
        gain = lam * h
    inv_s2 = _inverse_width2(net)
    out = 0.0
    out_dot = 0.0
    norm2 = 0.0
    for i in range(n):
        s, s_dot = _activation(net, i, x, x_dot, inv_s2)
        w = weights[i]
        w_dot = lam * (s * z2 - delta * w)  # eq. (67)
        out += w * s
        out_dot += w_dot * s + w * s_dot
        norm2 += w * w
        weights[i] = decay * w + gain * s * z2
    return out, out_dot, math.sqrt(norm2)


@inlined
def rbf_weight_rate(
    net: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    x: tuple[float, float, float, float],
    z2: float,
    out: npt.NDArray[np.float64],
) -> None:
    """``W_hat' = Lambda_h (S(X) z2 - delta_h W_hat)`` (eq. 67) written into ``out`` (n,).

    The continuous-time form of the law :func:`rbf_step` integrates exactly over a
    sample (used by the continuous closed loop of the scipy/python-control adapters).
    """
    n = int(net[_N])
    lam = net[_LAMBDA]
    delta = net[_DELTA]
    inv_s2 = _inverse_width2(net)
    for i in range(n):
        s, _ = _activation(net, i, x, x, inv_s2)
        out[i] = lam * (s * z2 - delta * weights[i])
