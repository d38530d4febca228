"""Comparing recomputed golden results with the saved ones: every difference, by path.

:func:`differences` walks two plain values (dicts, lists, numbers, strings) and lists
where they differ. Numbers are compared exactly (NaN equals NaN; ``-0.0`` equals
``0.0``: the same number) unless the path's :class:`Tolerance` says otherwise.
:func:`table_differences` does the same for two results tables (pandas).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

MAX_REPORTED = 30


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """``|actual - expected| <= rtol |expected| + floor * scale + atol`` for the numbers
    of a list, ``scale`` the largest ``|expected|`` of that list (a matrix row, one
    state's trajectory)."""

    rtol: float
    floor: float = 0.0
    atol: float = 0.0

    def allows(self, expected: float, actual: float, scale: float) -> bool:
        bound = self.rtol * abs(expected) + self.floor * scale + self.atol
        return abs(actual - expected) <= bound


SKIP = "skip"  # a rule's answer for a value that is not compared (informational)
Rule = Callable[[str], "Tolerance | str | None"]


def _exact() -> Rule:
    return lambda path: None


def _same_number(e: float, a: float) -> bool:
    return (math.isnan(e) and math.isnan(a)) or e == a


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def differences(
    expected: Any,
    actual: Any,
    path: str = "",
    rule: Rule | None = None,
    out: list[str] | None = None,
) -> list[str]:
    """Where ``actual`` differs from ``expected``: ``"path: expected X, got Y"`` lines.

    ``rule(path)`` gives the comparison of the value at ``path`` (``"a.b[3]"``):
    ``None`` (exact), a :class:`Tolerance` (for the numbers of a list below it) or
    :data:`SKIP`. Missing and added dict keys are differences too.
    """
    rule = rule or _exact()
    out = [] if out is None else out
    how = rule(path)
    if how == SKIP:
        return out
    if isinstance(expected, dict) and isinstance(actual, dict):
        for key in expected:
            sub = f"{path}.{key}" if path else str(key)
            if key not in actual:
                out.append(f"{sub}: missing (expected {_short(expected[key])})")
            else:
                differences(expected[key], actual[key], sub, rule, out)
        for key in actual:
            if key not in expected:
                sub = f"{path}.{key}" if path else str(key)
                out.append(f"{sub}: not in the baseline (got {_short(actual[key])})")
        return out
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            out.append(f"{path}: length {len(expected)} expected, got {len(actual)}")
            return out
        tol = how if isinstance(how, Tolerance) else None
        if tol is not None and all(_is_number(e) for e in expected):
            _numbers(expected, actual, path, tol, out)
            return out
        for i, (e, a) in enumerate(zip(expected, actual, strict=True)):
            differences(e, a, f"{path}[{i}]", rule, out)
        return out
    if _is_number(expected) and _is_number(actual):
        e, a = float(expected), float(actual)
        tol = how if isinstance(how, Tolerance) else None
        ok = _same_number(e, a) or (tol is not None and tol.allows(e, a, abs(e)))
        if not ok or isinstance(expected, int) != isinstance(actual, int):
            out.append(f"{path}: expected {expected!r}, got {actual!r}{_rel(e, a)}")
        return out
    if type(expected) is not type(actual) or expected != actual:
        out.append(f"{path}: expected {_short(expected)}, got {_short(actual)}")
    return out


def _numbers(
    expected: Sequence[Any], actual: Sequence[Any], path: str, tol: Tolerance, out: list[str]
) -> None:
    finite = [abs(float(e)) for e in expected if math.isfinite(float(e))]
    scale = max(finite, default=0.0)
    for i, (e, a) in enumerate(zip(expected, actual, strict=True)):
        if not _is_number(a):
            out.append(f"{path}[{i}]: expected {e!r}, got {_short(a)}")
            continue
        ef, af = float(e), float(a)
        if _same_number(ef, af):
            continue
        if not (math.isfinite(ef) and math.isfinite(af) and tol.allows(ef, af, scale)):
            where = f"{path}[{i}]: expected {e!r}, got {a!r}{_rel(ef, af)}"
            out.append(f"{where} (scale {scale:.3g}, {tol})")


def _rel(e: float, a: float) -> str:
    if math.isfinite(e) and math.isfinite(a) and e != 0.0:
        return f" (relative {abs(a - e) / abs(e):.3g})"
    return ""


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 120 else text[:117] + "..."


def report(diffs: Sequence[str], what: str) -> str:
    """An assertion message: how many differences and the first :data:`MAX_REPORTED`."""
    shown = "\n  ".join(diffs[:MAX_REPORTED])
    more = f"\n  ... and {len(diffs) - MAX_REPORTED} more" if len(diffs) > MAX_REPORTED else ""
    return f"{what}: {len(diffs)} differences from the baseline:\n  {shown}{more}"


def table_differences(
    expected: pd.DataFrame,
    actual: pd.DataFrame,
    key: str = "scenario_id",
    ignore: Sequence[str] = (),
) -> list[str]:
    """Where two results tables differ: the columns (names, order, dtypes), the rows
    (by ``key``, in order) and every cell, exactly (NaN equals NaN; missing values
    equal missing values); ``ignore``: columns left out of both."""
    exp = expected.drop(columns=[c for c in ignore if c in expected.columns])
    act = actual.drop(columns=[c for c in ignore if c in actual.columns])
    out: list[str] = []
    if list(exp.columns) != list(act.columns):
        missing = [c for c in exp.columns if c not in act.columns]
        added = [c for c in act.columns if c not in exp.columns]
        out.append(
            f"columns differ: missing {missing}, added {added}"
            + ("" if missing or added else " (order)")
        )
        return out
    if exp[key].tolist() != act[key].tolist():
        out.append(
            f"rows differ ({key}): expected {_short(exp[key].tolist())}, "
            f"got {_short(act[key].tolist())}"
        )
        return out
    for col in exp.columns:
        e, a = exp[col], act[col]
        if str(e.dtype) != str(a.dtype):
            out.append(f"{col}: dtype {e.dtype} expected, got {a.dtype}")
        e_na, a_na = e.isna().to_numpy(), a.isna().to_numpy()
        if pd.api.types.is_float_dtype(e.dtype) and pd.api.types.is_float_dtype(a.dtype):
            ev, av = e.to_numpy(np.float64), a.to_numpy(np.float64)
            same = (ev == av) | (np.isnan(ev) & np.isnan(av))
        else:
            ev, av = e.to_numpy(object), a.to_numpy(object)
            equal = [
                bool(xn and yn) or (not xn and not yn and type(x) is type(y) and bool(x == y))
                for x, y, xn, yn in zip(ev, av, e_na, a_na, strict=True)
            ]
            same = np.array(equal, dtype=bool)
        for i in np.flatnonzero(~same):
            out.append(
                f"{col} [{exp[key].iloc[i]}]: expected {ev[i]!r}, got {av[i]!r}"
                + (
                    _rel(float(ev[i]), float(av[i]))
                    if _is_number(ev[i]) and _is_number(av[i])
                    else ""
                )
            )
    return out
