"""Command-line options that set scenario fields, with their errors named as typed.

``simulate --dt 0`` is refused as ``--dt 0: ...`` (the option the user wrote, its valid
range and what it sets), not as the ``simulation.dt`` the option stands for; a
``--window`` that starts at or after the end of the run is refused before the run, and
a scenario's steady window that does is said before it (:func:`check_windows`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from .._schema import locate, valid_range
from ..controllers.interface import ControllerConfig, controller_names
from ..metric_registry import Window, resolve_window
from ..scenario import Scenario

__all__ = ["FieldOption", "apply_options", "check_windows", "shown"]


@dataclasses.dataclass(frozen=True)
class FieldOption:
    """A command-line ``option`` (``"--dt"``) that sets the scenario ``field``
    (``"simulation.dt"``) to ``value`` (``None``: not given)."""

    option: str
    field: str
    value: Any


def shown(value: Any) -> str:
    """A value as the user would have typed it (``1e-04``, not ``0.0001`` or ``1e-4.0``)."""
    if isinstance(value, float):
        return f"{value:g}" if math.isfinite(value) else str(value)
    return str(value)


def _message(error: Any) -> str:
    msg = str(error["msg"])
    if error["type"] == "value_error" and msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    return msg


def apply_options(scenario: Scenario, source: str, options: Sequence[FieldOption]) -> Scenario:
    """``scenario`` (read from ``source``, a file name) with the fields the given
    ``options`` set, validated. A bad value is a ``ValueError`` whose lines name the
    option as written (``--dt 0: Input should be greater than 0 (valid: 0 < --dt <
    0.0025; RK4 step (s); ...)``); a problem the options cause elsewhere in the
    scenario names the scenario's field and the options given."""
    given = [o for o in options if o.value is not None]
    if not given:
        return scenario
    for o in given:
        # controller_names() also loads the installed packages' controllers
        if o.field == "controller" and o.value not in controller_names():
            raise ValueError(
                f"{o.option} {o.value}: not a known controller; valid: "
                f"{', '.join(sorted(ControllerConfig.registry))} (a controller of your "
                "own: --plugin FILE, or name its file in the scenario's plugins = [...])"
            )
    data = scenario.updated_data([(o.field, o.value) for o in given])
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ValueError(_describe(exc, data, source, given)) from None


def _describe(exc: ValidationError, data: Any, source: str, given: list[FieldOption]) -> str:
    by_field = {o.field: o for o in given}
    lines = []
    for error in exc.errors():
        path, info = locate(Scenario, tuple(error["loc"]), data)
        option = by_field.get(path)
        if option is None:  # e.g. a check across fields: name them and the options
            with_ = ", ".join(f"{o.option} {shown(o.value)}" for o in given)
            lines.append(f"{source}: {path or 'the scenario'}: {_message(error)} (with {with_})")
            continue
        extra = [x for x in (valid_range(option.option, info),) if x]
        if info is not None and info.description:
            extra.append(info.description)
        extra.append(f"sets {path}")
        head = f"{option.option} {shown(option.value)}: {_message(error)}"
        lines.append(f"{head} ({'; '.join(extra)})")
    return "\n".join(lines)


def check_windows(
    scenario: Scenario,
    windows: Sequence[tuple[str, Window]],
    *,
    source: str,
    duration_option: str | None,
) -> list[str]:
    """Before the run: refuse (``ValueError``) each of ``windows`` (the ``--window`` text
    as given and the window) that starts at or after the end of the run, and return the
    warning to show when the scenario's own ``steady`` window does (``metrics.steady_start``
    in ``source``; ``duration_option``: the option that set the run's end, e.g.
    ``"--duration"``, else ``None``).

    The steady window is always computed, not asked for: a short run to look at, or the
    ``scenario.toml`` a shortened run wrote (running it again repeats the run), runs, and
    its ``steady`` metrics are left out."""
    end = scenario.simulation.duration
    ends = (
        f"{duration_option} {shown(end)}"
        if duration_option
        else f"simulation.duration = {shown(end)} s in {source}"
    )
    steady_start = scenario.metrics.steady_start
    for given, window in windows:
        _, (start, _) = resolve_window(window, steady_start)
        if start >= end:
            what = f"metrics.steady_start = {shown(start)} s" if window == "steady" else ""
            raise ValueError(
                f"--window {given}: starts at {what or f'{shown(start)} s'}, not before the "
                f"run ends ({ends}); valid: a window starting before {shown(end)} s"
            )
    if steady_start < end:
        return []
    return [
        f"the steady window starts at metrics.steady_start = {shown(steady_start)} s "
        f"({source}), not before the run ends ({ends}): it has no metrics (valid: "
        f"metrics.steady_start < {shown(end)} s)"
    ]
