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
from typing import Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import Field

from ..network import NetworkSettings, rbf_step
from ..observer import N_HELD, N_OBSERVER
from ..parameters import QuarterCarParameters
from ._base import (
    STEP_SIGNATURE,
    CompiledController,
    register_controller,
)
from ._law import (
    D_MARGIN,
    DIAGNOSTICS,
    N_LAW_PARAMS,
    STATUS_MESSAGES,
)
from .eso_backstepping import FunnelConfig, observer_front, observer_voltage

P_NET = N_LAW_PARAMS + 3  # the network's packed parameters start here
N_OBS = N_OBSERVER  # state: the observer's estimates, its held samples, then the weights
N_HEAD = N_OBSERVER + N_HELD
DIAG_W_NORM = len(DIAGNOSTICS)


@njit(STEP_SIGNATURE, cache=True)
def proposed_step(t, y, state, p, sample_period, diag):
    y1, x3, x4, x4d, xh, d, alpha1, z1zeta, status = observer_front(t, y, state, p, diag)
    if status != 0:
        return math.nan, status
    z2 = xh[1] - alpha1[0]
    # eq. (66)'s W^T S(X) and its time derivative, X = [x1, x2, x3, x4] with
    # X' = [xhat2, xhat2', x4, x4']; the weights advance by eq. (67)
    comp, comp_dot, w_norm = rbf_step(
        p[P_NET:], state[N_HEAD:], (y1, xh[1], x3, x4), (xh[1], d[1], x4, x4d), z2, sample_period
    )
    diag[DIAG_W_NORM] = w_norm
    u = observer_voltage(
        alpha1, z1zeta, y1, x3, x4, xh, d, comp, comp_dot, state, p, sample_period, diag
    )
    return u, 0


@register_controller
class ProposedConfig(FunnelConfig):
    """Adaptive-NN ESO backstepping with PPF (Table 2 "Proposed")."""

    name: Literal["proposed"] = "proposed"
    network: NetworkSettings = Field(default_factory=NetworkSettings)

    def build(
        self,
        plant: QuarterCarParameters,
        sample_period: float,
        y0: npt.NDArray[np.float64],
        *,
        voltage_limit: float = math.inf,
    ) -> CompiledController:
        params = np.concatenate(
            [
                self.law_params(plant, self.ppf, voltage_limit),
                self.observer_params(),
                self.network.pack(),
            ]
        )
        state = np.concatenate([self.observer_initial_state(y0), self.network.initial_weights()])
        return CompiledController(
            name=self.name,
            step=proposed_step,
            params=params,
            initial_state=state,
            diagnostic_names=(*DIAGNOSTICS, "W_norm"),
            status_messages=STATUS_MESSAGES,
            margin_index=D_MARGIN,
        )
