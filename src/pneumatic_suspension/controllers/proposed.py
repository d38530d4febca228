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

from ..vehicles.interface import CornerParameters
from ._law import DIAGNOSTICS, law_voltage, virtual_control
from .eso_backstepping import FunnelConfig, observer_front, observer_voltage
from .interface import Y, register_controller
from .network import NetworkSettings, rbf_step, rbf_weight_rate
from .observer import N_HELD, N_OBSERVER, eso_rhs

# state: the observer's estimates, its held samples, then the network's weights
N_HEAD = N_OBSERVER + N_HELD
FloatArray = npt.NDArray[np.float64]


class ProposedConfig(FunnelConfig):
    """Adaptive-NN ESO backstepping with PPF (Table 2 "Proposed")."""

    name: Literal["proposed"] = "proposed"
    network: NetworkSettings = Field(default_factory=NetworkSettings)

    # the network's packed settings and centres: a block at the end (network.pack())
    parameter_names: ClassVar[tuple[str, ...]] = (*FunnelConfig.parameter_names, "network")
    diagnostics: ClassVar[tuple[str, ...]] = (*DIAGNOSTICS, "W_norm")

    def parameters(
        self, plant: CornerParameters, sample_period: float, voltage_limit: float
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


@njit(cache=True)
def proposed_controller_rhs(
    t: float,
    y: FloatArray,
    zc: FloatArray,
    p: FloatArray,
    u_max: float,
    dzc: FloatArray,
    diag: FloatArray,
    w: FloatArray,
) -> tuple[int, float]:
    """The proposed controller in continuous time: ``(status, u)``, d/dt of its state.

    ``y`` (8,): the measurement vector (as ``MEASUREMENTS``); ``zc = [observer (4),
    weights (n)]``, its derivative written into ``dzc``; ``w`` (n,) scratch for the
    weights. The same steps as :func:`proposed_step` with the observer and the weights
    differentiated instead of advanced over a sample (the continuous closed loops of
    ``adapters.scipy_ivp`` and ``adapters.python_control``). Returns status 0,
    or the law's status (the tracking error left the funnel in "stop" mode; ``dzc`` and
    ``u`` are then NaN).
    """
    y1 = y[Y.z_s]
    if p[P.wheels_measured] != 0.0:
        x3 = y[Y.z_u]
        x4 = y[Y.z_u_dot]
        x4d = y[Y.z_u_ddot] if p[P.use_wheel_acceleration] != 0.0 else 0.0
    else:  # wheel states unmeasured, as controllers.eso_backstepping.observer_front
        x3 = 0.0
        x4 = 0.0
        x4d = 0.0
    w0 = p[P.observer_bandwidth]
    xh = (zc[0], zc[1], zc[2], zc[3])
    d = eso_rhs(xh, y1, x3, x4, 0.0, w0, p)  # xhat1', xhat2' do not depend on u
    alpha1, z1zeta, status = virtual_control(t, y1, xh[1], d[1], p, diag)
    if status != 0:
        for i in range(dzc.shape[0]):
            dzc[i] = math.nan
        return status, math.nan
    z2 = xh[1] - alpha1[0]
    net = p[P.network :]
    n_w = zc.shape[0] - N_OBSERVER
    for i in range(n_w):
        w[i] = zc[N_OBSERVER + i]
    xin = (y1, xh[1], x3, x4)
    # h = 0: output, exact derivative and norm; the weights are left as they are
    comp, comp_dot, w_norm = rbf_step(net, w, xin, (xh[1], d[1], x4, x4d), z2, 0.0)
    u = law_voltage(
        alpha1, z1zeta, (xh[0], xh[1], x3, x4, xh[2], xh[3]), d[1], comp, comp_dot, p, diag
    )
    u = min(max(u, -u_max), u_max)
    diag[D.W_norm] = w_norm
    dxh = eso_rhs(xh, y1, x3, x4, u, w0, p)
    for i in range(N_OBSERVER):
        dzc[i] = dxh[i]
    rbf_weight_rate(net, w, xin, z2, dzc[N_OBSERVER:])
    return 0, u
