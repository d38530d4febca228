"""How a run ended: the one status enumeration of the package.

The compiled code (the closed loop of :mod:`._core`, the plant's
:func:`~.plant.advance`, the Gymnasium adapter) returns these codes as plain ints
(:data:`OK`, :data:`NON_FINITE`, ...); :class:`Status` names them for Python, and
:func:`describe` turns a code into the short name a :class:`~.result.SimulationResult`
carries in ``status`` and the sentence its ``message`` gives.

A controller's own status ``s`` (``s != 0``, returned by its step) stops the run with
the code ``CONTROLLER + s``; its text is the controller's ``status_messages[s]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import IntEnum


class Status(IntEnum):
    """Status codes of a run (plain ints in the compiled code)."""

    OK = 0
    NON_FINITE = 1  # state or valve voltage not finite
    VOLUME = 2  # air-spring volume not positive (eq. 6)
    INTERRUPTED = 3  # the abort flag was set from outside
    PRESSURE = 4  # absolute chamber pressure not positive (valve actuator)
    CONTROLLER = 100  # + the controller's own status

    @property
    def label(self) -> str:
        """The short name, e.g. ``"non_finite"`` (``SimulationResult.status``)."""
        return self.name.lower()

    @property
    def message(self) -> str:
        """What the code means, one sentence."""
        return _MESSAGES[self]


_MESSAGES = {
    Status.OK: "completed",
    Status.NON_FINITE: "state or valve voltage not finite (NaN/inf)",
    Status.VOLUME: "air-spring volume not positive (z_as0 + z_s - z_u <= 0, eq. 6)",
    Status.INTERRUPTED: "interrupted (abort flag set)",
    Status.PRESSURE: "absolute air-spring pressure not positive (actuator.model = 'valve')",
    Status.CONTROLLER: "stopped by the controller",
}

# the codes as plain ints, for the compiled code (numba freezes them as constants)
OK = int(Status.OK)
NON_FINITE = int(Status.NON_FINITE)
VOLUME = int(Status.VOLUME)
INTERRUPTED = int(Status.INTERRUPTED)
PRESSURE = int(Status.PRESSURE)
CONTROLLER = int(Status.CONTROLLER)


def describe(code: int, controller_messages: Mapping[int, str] | None = None) -> tuple[str, str]:
    """``(short name, message)`` of a status code.

    A controller's code ``CONTROLLER + s`` is named by the part of
    ``controller_messages[s]`` before its first ``:`` (e.g. ``"ppf"``), or
    ``"controller_<s>"``.
    """
    if code < CONTROLLER:
        status = Status(code)
        return status.label, status.message
    sub = code - CONTROLLER
    text = (controller_messages or {}).get(
        sub, f"controller status {sub} (not one of its status_messages)"
    )
    short = text.split(":", 1)[0] if ":" in text else f"controller_{sub}"
    return short, text
