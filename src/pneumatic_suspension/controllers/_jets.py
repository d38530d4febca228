"""Second-order jets: exact time derivatives of the virtual controls.

A jet ``(f, f', f'')`` carries a signal with its first and second time derivatives
along the closed-loop path. Evaluating the law on jets gives alpha_1, d(alpha_1)/dt and
d2(alpha_1)/dt2 exactly (forward-mode differentiation of the same compiled code), so
eq. (41)'s partial derivatives are never approximated.
"""

from __future__ import annotations

import math

from .._compiling import inlined

Jet = tuple[float, float, float]


@inlined
def jadd(a: Jet, b: Jet) -> Jet:
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@inlined
def jsub(a: Jet, b: Jet) -> Jet:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@inlined
def jscale(c: float, a: Jet) -> Jet:
    return c * a[0], c * a[1], c * a[2]


@inlined
def jshift(a: Jet, c: float) -> Jet:
    return a[0] + c, a[1], a[2]


@inlined
def jmul(a: Jet, b: Jet) -> Jet:
    return a[0] * b[0], a[1] * b[0] + a[0] * b[1], a[2] * b[0] + 2.0 * a[1] * b[1] + a[0] * b[2]


@inlined
def jdiv(a: Jet, b: Jet) -> Jet:
    q0 = a[0] / b[0]
    q1 = (a[1] - q0 * b[1]) / b[0]
    q2 = (a[2] - 2.0 * q1 * b[1] - q0 * b[2]) / b[0]
    return q0, q1, q2


@inlined
def jinv(b: Jet) -> Jet:
    return jdiv((1.0, 0.0, 0.0), b)


@inlined
def jlog(a: Jet) -> Jet:
    r = a[1] / a[0]
    return math.log(a[0]), r, a[2] / a[0] - r * r
