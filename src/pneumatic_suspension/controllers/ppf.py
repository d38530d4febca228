"""Prescribed performance (paper section 3.1, eqs. 15-21).

``rho(t) = (rho_0 - rho_inf) exp(-phi t) + rho_inf`` (eq. 16) bounds the tracking error,
``-kappa_lower rho < e1 < kappa_upper rho`` (eq. 17). The error transformation
``z1 = 1/2 ln((mu + kappa_lower) / (kappa_upper - mu))``, ``mu = e1/rho`` (eq. 21) is the
inverse of ``S(z1)`` (eq. 18). The functions here are compiled and work on jets, so the
same code gives values and exact time derivatives.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .._compiling import inlined
from ..paper_preset import PAPER_RHO_INF
from ._jets import Jet, jdiv, jinv, jlog, jscale, jshift


class PrescribedPerformance(BaseModel):
    """PPF parameters (paper section 4.1: rho0 = 0.058, rho_inf = 0.0029, phi = 1.5,
    kappa = 0.98). ``on_violation``: ``"stop"`` the run when e1 leaves the funnel, or
    ``"continue"`` (recorded as ``ppf_violated``, the transformation saturated just
    inside the bound)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    rho_0: float = Field(0.058, gt=0.0, le=10.0, description="initial funnel width (m)")
    rho_inf: float = Field(PAPER_RHO_INF, gt=0.0, le=10.0, description="final funnel width (m)")
    phi: float = Field(1.5, gt=0.0, le=1000.0, description="convergence rate (1/s)")
    kappa_lower: float = Field(0.98, gt=0.0, le=100.0, description="undershoot factor (-)")
    kappa_upper: float = Field(0.98, gt=0.0, le=100.0, description="overshoot factor (-)")
    on_violation: Literal["stop", "continue"] = "stop"

    @model_validator(mode="after")
    def _check(self) -> PrescribedPerformance:
        if not self.rho_0 > self.rho_inf:
            raise ValueError(
                f"ppf: rho_0 = {self.rho_0} must be greater than rho_inf = {self.rho_inf} "
                "(eq. 16: a decreasing funnel)"
            )
        return self

    def pack(self) -> list[float]:
        return [
            self.rho_0,
            self.rho_inf,
            self.phi,
            self.kappa_lower,
            self.kappa_upper,
            1.0 if self.on_violation == "continue" else 0.0,
        ]

    def width(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Vectorised rho(t) of eq. (16) (m) at times t (s)."""
        t_arr = np.asarray(t, dtype=np.float64)
        return (self.rho_0 - self.rho_inf) * np.exp(-self.phi * t_arr) + self.rho_inf

    def bounds(self, t: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The funnel of eq. (17), ``(-kappa_lower rho, kappa_upper rho)`` (m), at t (s)."""
        r = self.width(t)
        return -self.kappa_lower * r, self.kappa_upper * r

    def check_initial(self, e1: float, t: float = 0.0) -> None:
        """Refuse an initial error outside the funnel (Remark 3)."""
        r = float(rho(t, self.rho_0, self.rho_inf, self.phi)[0])
        lo, hi = -self.kappa_lower * r, self.kappa_upper * r
        if not lo < e1 < hi:
            raise ValueError(
                f"initial tracking error e1(0) = {e1:.6g} m is outside the prescribed "
                f"performance funnel ({lo:.6g}, {hi:.6g}) m = (-kappa_lower*rho_0, "
                "kappa_upper*rho_0); widen ppf.rho_0 or the kappas (Remark 3)"
            )


@inlined
def rho(t: float, rho_0: float, rho_inf: float, phi: float) -> Jet:
    """rho(t) of eq. (16) and its first two time derivatives."""
    e = (rho_0 - rho_inf) * math.exp(-phi * t)
    return e + rho_inf, -phi * e, phi * phi * e


@inlined
def rho_dot(t: float, rho_0: float, rho_inf: float, phi: float) -> Jet:
    """d rho/dt and its first two time derivatives."""
    e = (rho_0 - rho_inf) * math.exp(-phi * t)
    return -phi * e, phi * phi * e, -phi * phi * phi * e


@inlined
def transform(mu: Jet, kappa_lower: float, kappa_upper: float) -> tuple[Jet, Jet]:
    """``z1 = S^-1(mu)`` (eq. 21) and ``dz1/dmu``, both as jets along the path."""
    up = jscale(-1.0, jshift(mu, -kappa_upper))  # kappa_upper - mu
    lo = jshift(mu, kappa_lower)  # mu + kappa_lower
    z1 = jscale(0.5, jlog(jdiv(lo, up)))
    a = jinv(lo)
    b = jinv(up)
    dz1 = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))
    return z1, dz1


@njit(cache=True)
def error_from_z1(z1: float, kappa_lower: float, kappa_upper: float) -> float:
    """``S(z1)`` of eq. (18): the normalised error mu for a transformed error z1."""
    ep = math.exp(z1)
    em = math.exp(-z1)
    return (kappa_upper * ep - kappa_lower * em) / (ep + em)


def z1_of_error(
    e1: npt.ArrayLike, t: npt.ArrayLike, ppf: PrescribedPerformance
) -> npt.NDArray[np.float64]:
    """Vectorised eq. (20)-(21): z1 for errors e1 (m) at times t (s)."""
    mu = np.asarray(e1, dtype=np.float64) / ppf.width(t)
    return 0.5 * np.log((mu + ppf.kappa_lower) / (ppf.kappa_upper - mu))
