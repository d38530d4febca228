"""What a run records: the signals it can record (``t``, the vehicle's columns, the
controller's diagnostics), the ones the scenario asks for, and the loop's
:class:`Recording` tuple."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from .scenario import Scenario

FloatArray = npt.NDArray[np.float64]


class Recording(NamedTuple):
    """Every ``every``-th step (0: none), signal ``i`` (``t``, the vehicle's columns,
    then the diagnostics of each corner) into row ``rows[i]`` of ``rec`` (one row per
    recorded signal, so each is contiguous; -1: not recorded)."""

    every: int
    rec: FloatArray
    rows: npt.NDArray[np.int64]


def available_signals(scenario: Scenario, diagnostic_names: Sequence[str]) -> tuple[str, ...]:
    """The signals a run can record: ``t``, the vehicle's columns (its actuator's
    included), then the controller's diagnostics."""
    columns = scenario.vehicle.record_columns(scenario.actuator)
    return ("t", *(c.name for c in columns), *diagnostic_names)


def recorded_signals(scenario: Scenario, available: Sequence[str]) -> tuple[str, ...]:
    """The signals a run of ``scenario`` records, in ``available`` order (``t`` first).

    ``available``: :func:`available_signals`. Raises ValueError naming an unknown entry
    of ``simulation.record_signals`` and the valid ones.
    """
    wanted = scenario.simulation.record_signals
    if wanted is None:
        return tuple(available)
    unknown = [n for n in wanted if n not in available]
    if unknown:
        raise ValueError(
            f"simulation.record_signals: {', '.join(map(repr, unknown))} not recorded by "
            f"this run (controller {scenario.controller.name!r}); valid: {', '.join(available)}"
        )
    chosen = {"t", *wanted}
    return tuple(n for n in available if n in chosen)


def _check_fits(n_signals: int, n_rows: int, n_steps: int) -> None:
    """Refuse (ValueError) a recording larger than half of this machine's memory."""
    need = 8.0 * n_signals * n_rows
    try:
        memory = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        memory = 16.0 * 2**30
    if need > 0.5 * memory:
        every = math.ceil(need / (0.1 * memory))
        raise ValueError(
            f"simulation: recording {n_signals} signals at {n_rows} time steps needs "
            f"{need / 2**30:.1f} GiB, more than half of this machine's "
            f"{memory / 2**30:.1f} GiB; record every n-th step (simulation.record_every = "
            f"{every} or more) or metrics only (record_every = 0); {n_steps} RK4 steps"
        )


def build_recording(
    scenario: Scenario, available: Sequence[str], record: bool = True
) -> tuple[Recording, tuple[str, ...]]:
    """The loop's :class:`Recording` for a run of ``scenario`` (``record=False``: metrics
    only) and the names of the signals it records."""
    sim = scenario.simulation
    n_steps = sim.n_steps
    every = sim.record_every if record else 0
    # every every-th step, plus room for a stopping sample between two of them
    n_rec = n_steps // every + 2 if every > 0 else 0
    kept = recorded_signals(scenario, available)
    rows = np.full(len(available), -1, dtype=np.int64)
    position = {name: i for i, name in enumerate(available)}
    for row, name in enumerate(kept):
        rows[position[name]] = row
    _check_fits(len(kept), n_rec, n_steps)
    return Recording(int(every), np.zeros((len(kept), n_rec)), rows), kept


def signals(recording: Recording, kept: Sequence[str], n_rows: int) -> dict[str, FloatArray]:
    """The recorded signals by name (views of the first ``n_rows`` samples)."""
    return {name: recording.rec[i, :n_rows] for i, name in enumerate(kept)}
