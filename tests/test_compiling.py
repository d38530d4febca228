"""Compiling on first use: one frozen specialisation of the loop per sensor model, and a
cold compile logged and shown while it lasts."""

from __future__ import annotations

import io
import json
import logging
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from numba import njit, types

from pneumatic_suspension import _compiling, _core
from pneumatic_suspension.controllers.interface import STEP_SIGNATURE
from pneumatic_suspension.controllers.proposed import proposed_step
from pneumatic_suspension.scenario import Scenario, paper_scenario
from pneumatic_suspension.simulator import build_model, simulate


def _key(sc: Scenario) -> object:
    """The shape of the scenario's compiled vehicle (its loop's key)."""
    return _core.model_key(build_model(sc))


def test_the_loop_and_the_step_are_compiled_once_and_cached() -> None:
    simulate("examples/scenarios/paper.toml", duration=0.01)  # ideal sensors and actuator
    simulate("examples/scenarios/paper.toml", controller="passive", duration=0.01)
    ideal = _key(paper_scenario("passive"))
    paper = _core.loop_dispatcher(ideal, True)
    paper_signature = _core.loop_signature(ideal, True)
    assert paper.signatures == [paper_signature.args]  # one for every controller
    assert _compiling.is_cached(paper, paper_signature) is True
    modelled = {"sensors.z_s": 1e-4, "actuator.model": "valve"}
    simulate(paper_scenario("proposed").with_updates(modelled), duration=0.01)
    simulate(paper_scenario("passive").with_updates(modelled), duration=0.01)
    valve = _key(paper_scenario("passive").with_updates(modelled))
    assert valve != ideal  # the actuator is part of the compiled model's type
    loop = _core.loop_dispatcher(valve, False)  # the general loop (sensor models)
    signature = _core.loop_signature(valve, False)
    assert loop is not paper
    assert loop.signatures == [signature.args]  # one for both controllers
    assert _compiling.is_cached(loop, signature) is True
    assert paper.signatures == [paper_signature.args]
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


def test_the_loop_entered_without_type_resolution_gives_the_dispatchers_result(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The loop's overload entry point with the step as a first-class function value (its
    machine-code address, found once) is the same compiled code as the dispatcher called
    with the step dispatcher: the same outputs to the bit; without an overload for the
    signature (or without numba's compile) each helper hands back the dispatcher."""
    import numpy as np

    from pneumatic_suspension import simulator

    sc = paper_scenario("proposed").with_updates({"simulation.duration": 0.2})
    seen: dict[str, object] = {}

    def spy(dispatcher: object, signature: object) -> object:
        seen["loop"], seen["signature"] = dispatcher, signature
        return _compiling.entry_point(dispatcher, signature)

    monkeypatch.setattr(simulator, "entry_point", spy)
    fast = simulator.run_scenario(sc)
    loop, signature = seen["loop"], seen["signature"]
    key = _core.model_key(build_model(sc))  # a fresh model of the same shape
    assert loop is _core.loop_dispatcher(key, True) and signature is _core.loop_signature(key, True)
    assert _core.loop_signature(key, ideal_sensors=True) is signature  # one object
    assert not _compiling.needs_compile(loop, signature)  # compiled here: known by id
    assert (id(loop), id(signature)) in _compiling._ready_by_id
    entry = _compiling.entry_point(loop, signature)
    assert entry is loop.overloads[signature.args].entry_point  # type: ignore[attr-defined]
    assert _compiling.entry_point(loop, signature) is entry  # found once
    wap = _compiling.first_class(proposed_step, STEP_SIGNATURE)
    assert isinstance(wap, types.CompileResultWAP) and wap.signature() == STEP_SIGNATURE
    cres = proposed_step.overloads[STEP_SIGNATURE.args]
    address = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)
    assert wap.__wrapper_address__() == address
    # the slow path: the dispatchers themselves, numba resolving every argument
    monkeypatch.setattr(simulator, "entry_point", lambda dispatcher, signature: dispatcher)
    monkeypatch.setattr(simulator, "first_class", lambda dispatcher, signature: dispatcher)
    slow = simulator.run_scenario(sc)
    assert fast.signals.keys() == slow.signals.keys()
    for name in fast.signals:
        np.testing.assert_array_equal(fast[name], slow[name], err_msg=name)
    assert fast.online_metrics == slow.online_metrics

    lazy = njit(lambda x: x)  # compiled for nothing yet: no overload to enter
    assert _compiling.entry_point(lazy, types.float64(types.float64)) is lazy
    assert _compiling.first_class(lazy, types.float64(types.float64)) is lazy

    def plain(x: float) -> float:  # NUMBA_DISABLE_JIT=1 leaves plain functions
        return x

    assert _compiling.entry_point(plain, STEP_SIGNATURE) is plain


def test_a_cold_start_compiles_the_step_in_a_helper_process_beside_the_loop(
    tmp_path: Path,
) -> None:
    """On an empty cache the controller's step compiles in a helper process while this
    one compiles the loop: the step is then loaded from numba's cache (a cache hit, no
    compile of it here), and the run is the warm run's to the bit."""
    script = textwrap.dedent(
        """
        import json, logging, sys
        from pneumatic_suspension import _compiling, _core, paper_scenario, simulate
        from pneumatic_suspension.controllers.interface import STEP_SIGNATURE
        from pneumatic_suspension.controllers.proposed import proposed_step
        from pneumatic_suspension.simulator import build_model
        records = []
        handler = logging.Handler()
        handler.emit = lambda r: records.append(r.getMessage())
        log = logging.getLogger("pneumatic_suspension")
        log.addHandler(handler)
        log.setLevel(logging.DEBUG)
        key = _core.model_key(build_model(paper_scenario("proposed")))
        cold = [_compiling.needs_compile(proposed_step, STEP_SIGNATURE),
                _compiling.needs_compile(_core.loop_dispatcher(key, True),
                                         _core.loop_signature(key, True))]
        r = simulate(paper_scenario("proposed"), duration=0.05)
        stats = proposed_step.stats  # loaded from numba's cache, or compiled here
        print(json.dumps({"cold": cold, "log": records, "z_s": r["z_s"].tolist(),
                          "hits": sum(stats.cache_hits.values()),
                          "misses": sum(stats.cache_misses.values())}))
        """
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, timeout=600, check=True)  # fmt: skip
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["cold"] == [True, True]
    log = got["log"]
    assert any("proposed_step in a helper process" in m for m in log), log
    assert "compiling the closed loop (first run only; cached for later runs)" in log
    # the step was loaded from the cache the helper filled (this process may have waited
    # for the helper: then one "compiling controller" line, never a compile of its own)
    assert (got["hits"], got["misses"]) == (1, 0), got
    assert sum(m.startswith("compiling controller") for m in log) <= 1, log
    warm = simulate(paper_scenario("proposed"), duration=0.05)
    assert got["z_s"] == warm["z_s"].tolist()


def test_a_failed_or_slow_helper_leaves_the_compile_to_this_process(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """ensure_compiled waits for a helper of the dispatcher it compiles; if the helper
    left nothing in the cache (failed, or killed after HELPER_TIMEOUT) it compiles
    here. Dispatchers that are not module-level with cache=True get no helper."""

    @njit
    def local(x: float) -> float:
        return x + 1.0

    sig = types.float64(types.float64)
    assert not _compiling.compile_in_helper(local, "numba.core.types", "float64")  # not importable
    assert not _compiling.compile_in_helper(
        proposed_step, "pneumatic_suspension.controllers.interface", "NO_SUCH_SIGNATURE"
    )
    assert not _compiling.compile_in_helper(  # compiled here already: nothing to do
        proposed_step, "pneumatic_suspension.controllers.interface", "STEP_SIGNATURE"
    )
    monkeypatch.setattr(_compiling, "is_cached", lambda d, s: False)
    failed = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    _compiling._helpers[id(local)] = (local, failed)
    _compiling.ensure_compiled(local, sig, "local")
    assert failed.returncode == 3 and local(1.0) == 2.0 and id(local) not in _compiling._helpers

    @njit
    def other(x: float) -> float:
        return x + 2.0

    monkeypatch.setattr(_compiling, "HELPER_TIMEOUT", 0.2)
    slow = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    _compiling._helpers[id(other)] = (other, slow)
    start = time.perf_counter()
    _compiling.ensure_compiled(other, sig, "other")
    assert time.perf_counter() - start < 30.0 and slow.returncode is not None  # killed
    assert other(1.0) == 3.0
