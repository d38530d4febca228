"""A PD law on the body displacement: u = -(k_p z_s + k_d z_s_dot), clipped to u_max.

One file, public imports only: a validated config (its fields are its settings), a
compiled step, and one line that registers them. Use it with
``plugins = ["pd.py"]`` in a scenario, or ``--plugin pd.py`` on the command line.
"""

from typing import ClassVar, Literal

from numba import njit
from pydantic import Field

from pneumatic_suspension import STEP_SIGNATURE, ControllerConfig, Y, register_controller


class PDConfig(ControllerConfig):
    """PD on the body displacement z_s (valve voltage from z_s and z_s_dot)."""

    name: Literal["pd"] = "pd"
    kp: float = Field(50.0, ge=0.0, le=1.0e6, description="proportional gain (V/m)")
    kd: float = Field(30.0, ge=0.0, le=1.0e6, description="derivative gain (V s/m)")
    u_max: float = Field(10.0, gt=0.0, le=1.0e3, description="voltage limit (V)")

    measures: ClassVar = ("z_s", "z_s_dot")  # the step is given only these (others NaN)
    diagnostics: ClassVar = ("u_p", "u_d")  # written by the step, recorded as signals


P = PDConfig.P  # parameter offsets, generated from the fields: P.kp, P.kd, P.u_max, ...
D = PDConfig.D  # diagnostic offsets: D.u_p, D.u_d


@njit(STEP_SIGNATURE, cache=True)
def pd_step(t, y, state, p, sample_period, diag):
    u_p = -p[P.kp] * y[Y.z_s]
    u_d = -p[P.kd] * y[Y.z_s_dot]
    diag[D.u_p] = u_p
    diag[D.u_d] = u_d
    u = min(max(u_p + u_d, -p[P.u_max]), p[P.u_max])
    return u, 0  # status 0: fine


register_controller(PDConfig, step=pd_step)
