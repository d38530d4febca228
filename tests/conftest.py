"""Shared helpers of the numerical tests (plant, simulator, controllers)."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from pneumatic_suspension.result import SimulationResult
from pneumatic_suspension.scenario import Scenario, load_scenario

STATE = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")


def scenario(**fields: Any) -> Scenario:
    """A passive scenario from top-level fields (dicts), every other field at its default."""
    return load_scenario({"controller": "passive", **fields})


def end_state(result: SimulationResult) -> npt.NDArray[np.float64]:
    """The recorded state at the last recorded time."""
    return np.array([result[name][-1] for name in STATE])


def rel_rms(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """RMS of ``a - b`` relative to the RMS of ``b``."""
    a_, b_ = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.sqrt(np.mean((a_ - b_) ** 2)) / np.sqrt(np.mean(b_**2)))


# -- out-of-bounds guard for the simulator's 2-D buffers -------------------------------

GUARD_ELEMENTS = 64
GUARD_VALUE = -1.234567e300


class GuardedNumpy:
    """Stands in for ``numpy`` inside :mod:`pneumatic_suspension.simulator`: every 2-D
    ``zeros`` (the record buffer and the metric accumulators) is a C-contiguous view on
    a larger buffer whose tail is a sentinel, so a compiled write past the end lands in
    memory the test owns and is detected by :meth:`overwritten` instead of corrupting
    the heap. Everything else is ``numpy`` itself."""

    def __init__(self) -> None:
        self.buffers: list[npt.NDArray[np.float64]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)

    def zeros(self, shape: Any, *args: Any, **kwargs: Any) -> Any:
        if isinstance(shape, tuple) and len(shape) == 2 and not args and not kwargs:
            n = int(shape[0]) * int(shape[1])
            big = np.full(n + GUARD_ELEMENTS, GUARD_VALUE)
            big[:n] = 0.0
            self.buffers.append(big)
            return big[:n].reshape(shape)
        return np.zeros(shape, *args, **kwargs)

    def overwritten(self) -> list[int]:
        """Number of guard elements overwritten, per guarded buffer."""
        return [int(np.sum(b[-GUARD_ELEMENTS:] != GUARD_VALUE)) for b in self.buffers]


@pytest.fixture
def guarded_buffers(monkeypatch: pytest.MonkeyPatch) -> GuardedNumpy:
    """Run simulations with out-of-bounds-guarded record buffers (see GuardedNumpy)."""
    import pneumatic_suspension.simulator as simulator_module

    guard = GuardedNumpy()
    monkeypatch.setattr(simulator_module, "np", guard)
    return guard


def number_after(label: str, text: str) -> float:
    """The number printed right after ``label`` in ``text`` (e.g. ``"t = "``)."""
    match = re.search(re.escape(label) + r"([-+0-9.eE]+)", text)
    assert match is not None, f"{label!r} not in {text!r}"
    return float(match.group(1))
