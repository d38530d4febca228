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
from ..observer import N_HELD, N_OBSERVER, eso_rhs, observer_step
from ..parameters import QuarterCarParameters
from ._base import (
    STEP_SIGNATURE,
    Y_ZS,
    Y_ZU,
    Y_ZU_DDOT,
    Y_ZU_DOT,
    CompiledController,
    register_controller,
)
from ._law import (
    D_MARGIN,
    D_XHAT1,
    D_XHAT2,
    D_XHAT5,
    D_XHAT6,
    DIAGNOSTICS,
    N_LAW_PARAMS,
    P_USE_WHEEL_ACC,
    STATUS_MESSAGES,
    backstepping_voltage,
    nominal_f2,
    nominal_g,
    virtual_control,
)
from .eso_backstepping import FunnelConfig

P_W0, P_HOLD = N_LAW_PARAMS, N_LAW_PARAMS + 1  # observer bandwidth, first-order hold
P_NET = N_LAW_PARAMS + 2  # the network's packed parameters start here
N_OBS = N_OBSERVER  # state: the observer's estimates, its held samples, then the weights
N_HEAD = N_OBSERVER + N_HELD
DIAG_W_NORM = len(DIAGNOSTICS)


@njit(STEP_SIGNATURE, cache=True)
def proposed_step(t, y, state, p, sample_period, diag):
    y1 = y[Y_ZS]
    x3 = y[Y_ZU]
    x4 = y[Y_ZU_DOT]
    x4d = y[Y_ZU_DDOT] if p[P_USE_WHEEL_ACC] != 0.0 else 0.0
    w0 = p[P_W0]
    xh = (state[0], state[1], state[2], state[3])
    d = eso_rhs(xh, y1, x3, x4, 0.0, w0, p)  # xhat1', xhat2' do not depend on u
    alpha1, z1zeta, status = virtual_control(t, y1, xh[1], d[1], p, diag)
    if status != 0:
        return math.nan, status
    z2 = xh[1] - alpha1[0]
    net = p[P_NET:]
    weights = state[N_HEAD:]
    # X = [x1, x2, x3, x4] and its time derivative (x1' ~ xhat2, x2' ~ xhat2')
    # eq. (66)'s W^T S(X) with its derivative; the weights advance by eq. (67)
    comp, comp_dot, w_norm = rbf_step(
        net, weights, (y1, xh[1], x3, x4), (xh[1], d[1], x4, x4d), z2, sample_period
    )
    f2 = nominal_f2(p, xh[0], xh[1], x3, x4, xh[2])
    g = nominal_g(p, xh[0], x3)
    u = backstepping_voltage(
        alpha1, z1zeta, xh[1], d[1], xh[2], xh[3], f2, g, comp, comp_dot, p, diag
    )
    diag[D_XHAT1] = xh[0]
    diag[D_XHAT2] = xh[1]
    diag[D_XHAT5] = xh[2]
    diag[D_XHAT6] = xh[3]
    diag[DIAG_W_NORM] = w_norm
    observer_step(state, y1, x3, x4, u, w0, p[P_HOLD], p, sample_period)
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
                self.observer.pack(),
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
