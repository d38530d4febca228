"""Compiling on first use: one frozen specialisation of the loop per sensor model, and a
cold compile logged and shown while it lasts."""

from __future__ import annotations

import io
import logging
import time

import pytest
from numba import njit, types

from pneumatic_suspension import _compiling, _core
from pneumatic_suspension.controllers.interface import STEP_SIGNATURE
from pneumatic_suspension.controllers.proposed import proposed_step
from pneumatic_suspension.scenario import paper_scenario
from pneumatic_suspension.simulator import simulate


def test_the_loop_and_the_step_are_compiled_once_and_cached() -> None:
    simulate("examples/scenarios/paper.toml", duration=0.01)  # ideal sensors and actuator
    simulate("examples/scenarios/paper.toml", controller="passive", duration=0.01)
    paper = _core.LOOPS[True, True]
    assert paper.signatures == [_core.PAPER_LOOP_SIGNATURE.args]  # one for every controller
    assert _compiling.is_cached(paper, _core.PAPER_LOOP_SIGNATURE) is True
    modelled = {"sensors.z_s": 1e-4, "actuator.model": "valve"}
    simulate(paper_scenario("proposed").with_updates(modelled), duration=0.01)
    simulate(paper_scenario("passive").with_updates(modelled), duration=0.01)
    loop = _core.run_closed_loop
    assert loop is _core.LOOPS[False, False]
    assert loop.signatures == [_core.LOOP_SIGNATURE.args]
    assert _compiling.is_cached(loop, _core.LOOP_SIGNATURE) is True
    assert paper.signatures == [_core.PAPER_LOOP_SIGNATURE.args]
    assert _compiling.is_cached(proposed_step, STEP_SIGNATURE) is True
    assert proposed_step.signatures == [STEP_SIGNATURE.args]


def test_a_cold_compile_is_logged_and_shown_until_done(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    calls: list[tuple[str, float, bool]] = []

    @njit
    def slowly_compiled(x: float) -> float:
        return 2.0 * x

    real_compile = slowly_compiled.compile

    def compile_(sig: object) -> object:
        time.sleep(3 * _compiling.TICK)  # a compile long enough to tick
        return real_compile(sig)

    monkeypatch.setattr(slowly_compiled, "compile", compile_)
    monkeypatch.setattr(_compiling, "is_cached", lambda d, s: False)
    previous = _compiling.set_progress(lambda *a: calls.append(a))
    try:
        with caplog.at_level(logging.INFO, logger="pneumatic_suspension"):
            _compiling.ensure_compiled(slowly_compiled, types.float64(types.float64), "twice")
            _compiling.ensure_compiled(slowly_compiled, types.float64(types.float64), "twice")
    finally:
        _compiling.set_progress(previous)
    assert slowly_compiled(1.5) == 3.0
    assert calls[0] == ("twice", 0.0, False)
    assert calls[-1][0] == "twice" and calls[-1][2] is True and calls[-1][1] >= 3 * 0.25
    ticks = [c for c in calls[1:-1] if not c[2]]
    assert ticks and all(0.0 < c[1] <= calls[-1][1] for c in ticks)
    messages = [r.getMessage() for r in caplog.records]
    assert messages[0] == "compiling twice (first run only; cached for later runs)"
    assert messages[1].startswith("compiled twice in ") and len(messages) == 2  # once


def test_stderr_progress_writes_a_start_and_an_end_line_off_a_terminal() -> None:
    out = io.StringIO()
    hook = _compiling.stderr_progress(out)
    hook("the closed loop", 0.0, False)
    hook("the closed loop", 1.0, False)  # no ticks written off a terminal
    hook("the closed loop", 2.5, True)
    assert out.getvalue().splitlines() == [
        "compiling the closed loop (first run only) ...",
        "compiled the closed loop in 2.5 s",
    ]
