"""The PD law of ``pd.py`` in plain Python and numpy: u = -(k_p z_s + k_d z_s_dot),
clipped to u_max. No numba: the config returns an object whose ``step(t, y)`` gives the
valve voltage, and the simulator calls it at each sample while its compiled plant steps
between the samples. Any Python works here (numpy, torch, OSQP, ...).

One file, public imports only. Use it with ``plugins = ["numpy_pd.py"]`` in a scenario,
or ``--plugin numpy_pd.py`` on the command line; it is registered as ``numpy_pd``. It
gives the same run as ``pd``, to the bit.
"""

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from pneumatic_suspension import ControllerConfig, Y, register_controller


class NumpyPD:
    """The running controller: its settings, and a step per sample."""

    def __init__(self, kp: float, kd: float, u_max: float) -> None:
        self.gains = np.array([kp, kd])
        self.u_max = u_max

    def step(self, t: float, y: np.ndarray) -> tuple[float, tuple[float, float]]:
        """The voltage (V) at time t (s) from the measurement y (by channel: y[Y.z_s]),
        and the diagnostics (u_p, u_d)."""
        u_p = -self.gains[0] * y[Y.z_s]
        u_d = -self.gains[1] * y[Y.z_s_dot]
        u = min(max(u_p + u_d, -self.u_max), self.u_max)
        return float(u), (float(u_p), float(u_d))


class NumpyPDConfig(ControllerConfig):
    """PD on the body displacement z_s, in plain numpy."""

    name: Literal["numpy_pd"] = "numpy_pd"
    kp: float = Field(50.0, ge=0.0, le=1.0e6, description="proportional gain (V/m)")
    kd: float = Field(30.0, ge=0.0, le=1.0e6, description="derivative gain (V s/m)")
    u_max: float = Field(10.0, gt=0.0, le=1.0e3, description="voltage limit (V)")

    measures: ClassVar = ("z_s", "z_s_dot")  # the step is given only these (others NaN)
    diagnostics: ClassVar = ("u_p", "u_d")  # returned by the step, recorded as signals

    def controller(self, plant, sample_period, y0):  # noqa: ANN001, ANN201
        """The object that runs at each sample (one per corner of the car)."""
        return NumpyPD(self.kp, self.kd, self.u_max)


register_controller(NumpyPDConfig)
