"""The proposed controller: adaptive RBF-network ESO backstepping with prescribed
performance (paper section 3.4: eqs. 33, 46, 66, 67).

As :mod:`.eso_backstepping`, but the model term f1 in alpha2 is replaced by an RBF
network ``W_hat^T S(X)`` (eq. 66) with input ``X = [x1, x2, x3, x4]`` (x2 from the
observer) whose weights follow ``W_hat' = Lambda_h (S(X) z2 - delta_h W_hat)`` (eq. 67).
The network approximates f1 itself (the sign that makes eqs. 66, 67 and 70 consistent;
eq. 63 prints it negated - see docs/paper-notes.md).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..network import NetworkSettings, rbf_step
from ..observer import N_HELD, N_OBSERVER
from ..parameters import QuarterCarParameters
from ._law import DIAGNOSTICS
from .eso_backstepping import FunnelConfig, observer_front, observer_voltage
from .interface import register_controller

# state: the observer's estimates, its held samples, then the network's weights
N_HEAD = N_OBSERVER + N_HELD


class ProposedConfig(FunnelConfig):
    """Adaptive-NN ESO backstepping with PPF (Table 2 "Proposed")."""

    name: Literal["proposed"] = "proposed"
    network: NetworkSettings = Field(default_factory=NetworkSettings)

    # the network's packed settings and centres: a block at the end (network.pack())
    parameter_names: ClassVar[tuple[str, ...]] = (*FunnelConfig.parameter_names, "network")
    diagnostics: ClassVar[tuple[str, ...]] = (*DIAGNOSTICS, "W_norm")

    def parameters(
        self, plant: QuarterCarParameters, sample_period: float, voltage_limit: float
    ) -> dict[str, Any]:
        return {
            **super().parameters(plant, sample_period, voltage_limit),
            "network": self.network.pack(),
        }

    def initial_state(self, y0: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.concatenate([super().initial_state(y0), self.network.initial_weights()])


P = ProposedConfig.P
D = ProposedConfig.D


@njit(cache=True)  # compiled for STEP_SIGNATURE when a run first needs it
def proposed_step(t, y, state, p, sample_period, diag):
    y1, x3, x4, x4d, xh, d, alpha1, z1zeta, status = observer_front(t, y, state, p, diag)
    if status != 0:
        return math.nan, status
    z2 = xh[1] - alpha1[0]
    # eq. (66)'s W^T S(X) and its time derivative, X = [x1, x2, x3, x4] with
    # X' = [xhat2, xhat2', x4, x4']; the weights advance by eq. (67)
    comp, comp_dot, w_norm = rbf_step(
        p[P.network :], state[N_HEAD:], (y1, xh[1], x3, x4), (xh[1], d[1], x4, x4d), z2,
        sample_period,
    )  # fmt: skip
    diag[D.W_norm] = w_norm
    u = observer_voltage(
        alpha1, z1zeta, y1, x3, x4, xh, d, comp, comp_dot, state, p, sample_period, diag
    )
    return u, 0


register_controller(ProposedConfig, step=proposed_step)
