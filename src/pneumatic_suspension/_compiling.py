"""Compiling on first use, and saying so.

The closed loop and each controller step are compiled the first time a run needs them
(:func:`ensure_compiled`); numba stores the machine code in its on-disk cache
(:mod:`._numba_cache`), so later runs, in any process, load it in a fraction of a
second. On an empty cache (a fresh install, or after any edit of the package) the
compile takes seconds: it is logged on the ``pneumatic_suspension`` logger (INFO, when
it starts and when it is done, with the time), and a progress hook, if one is installed
(:func:`set_progress`; the command line installs :func:`stderr_progress`), is told the
elapsed time until it is done. A cold start compiles the controller step in a helper
process beside this one's compile of the loop (:func:`compile_in_helper`).
"""

from __future__ import annotations

import atexit
import logging
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Protocol, TextIO, TypeVar

from numba import njit
from numba.core import config as numba_config
from numba.core.dispatcher import Dispatcher
from numba.core.registry import CPUDispatcher
from numba.extending import overload

from . import _numba_cache  # noqa: F401  (before any compiled function: keys numba's cache)

LOG = logging.getLogger("pneumatic_suspension")

_F = TypeVar("_F", bound=Callable[..., Any])


class _CompiledOnly(CPUDispatcher):
    """A dispatcher of a helper that compiled code inlines (:func:`inlined`,
    :func:`generic`), compiled without the CPython wrapper that a call from Python needs.

    That wrapper unboxes and boxes every argument (a vehicle's compiled model: dozens of
    arrays in nested tuples), so building and optimising it was most of each helper's
    compile: without it the closed loop's cold compile took 14 s instead of 20. A call
    from Python (a test, a set-up check such as the funnel's at t = 0) goes to a twin
    compiled with the wrapper, on its first such call."""

    _twin: Any = None
    _twin_cached: bool = False

    def python_twin(self) -> Any:
        """The twin that runs this helper's calls from Python (made on first use)."""
        twin = self._twin
        if twin is None:
            options = {k: v for k, v in self.targetoptions.items() if k != "no_cpython_wrapper"}
            options.pop("nopython", None)
            twin = self._twin = njit(cache=self._twin_cached, **options)(self.py_func)
        return twin

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.python_twin()(*args, **kwargs)


def _compiled_only(func: Callable[..., Any], twin_cached: bool) -> Any:
    """``func`` as a :class:`_CompiledOnly` (forced inline, without NRT, without either
    wrapper); its twin for Python calls cached on disk when ``twin_cached``."""
    if numba_config.DISABLE_JIT:  # type: ignore[attr-defined]  # as njit: the plain function
        return func
    options = {
        "nopython": True, "forceinline": True, "_nrt": False,
        "no_cfunc_wrapper": True, "no_cpython_wrapper": True,
    }  # fmt: skip
    dispatcher = _CompiledOnly(py_func=func, locals={}, targetoptions=options)
    dispatcher._twin_cached = twin_cached
    return dispatcher


def inlined(func: _F) -> Dispatcher[_F]:
    """``@inlined``: a compiled helper that its callers inline, for the hot paths (the
    plant, the signals, the loop's pieces, the laws and their jets).

    ``forceinline=True`` inlines it at the LLVM level (machine code as fast as numba's
    own ``inline="always"``, which copies the helper's IR into every call site and
    re-types it there: most of the cold compile time); without NRT (``_nrt=False``),
    so the arrays it is handed cost no reference counting in the caller's hot loop (it
    may read and write arrays, not allocate them); without the C-callable wrapper that
    only a first-class function value needs, nor the CPython wrapper
    (:class:`_CompiledOnly`: a call from Python runs a twin that has one). Not cached on
    disk itself: it lives in its callers' machine code, which is (its twin is, too)."""
    return _compiled_only(func, twin_cached=True)


class DispatchedFunction(Protocol):
    """What :func:`dispatched` makes: the stub compiled callers call, with the
    implementations of each model type."""

    implementations: dict[type, Callable[..., Any]]

    def implement(self, cls: type, impl: Callable[..., Any]) -> None: ...

    def __call__(self, *args: Any) -> Any: ...


def dispatched(func: Callable[..., Any]) -> DispatchedFunction:
    """``@dispatched`` on a documented, empty ``def name(model, ...)``: a function of an
    interface that each model type implements (a vehicle's dynamics, an actuator's
    laws: :mod:`.vehicles.compiled`, :mod:`.actuators.compiled`).

    Calling it, in compiled code or in Python, runs the implementation registered for
    the type of its first argument (a ``NamedTuple`` class: a vehicle's compiled model,
    an actuator's compiled parameters) with ``name.implement(cls, compiled_function)``.
    In compiled code the choice is made when the caller is compiled (numba's
    ``@overload`` on that argument's type), so the implementation is called as directly
    (and inlined as well) as if the caller had named it; with ``NUMBA_DISABLE_JIT=1`` it
    is a dictionary lookup."""
    table: dict[type, Callable[..., Any]] = {}

    def stub(*args: Any) -> Any:
        return table[type(args[0])](*args)

    # the implementation inlined into its compiled callers, as every model function is
    # (without, each call was a real one: the quarter car's loop ran a fifth slower)
    @overload(stub, jit_options={"forceinline": True, "_nrt": False, "no_cfunc_wrapper": True})  # type: ignore[typeddict-unknown-key]
    def _typed(*args: Any) -> Any:
        impl = table.get(getattr(args[0], "instance_class", None))  # type: ignore[arg-type]
        if impl is None:
            return None

        def call(*args: Any) -> Any:
            return impl(*args)

        return call

    def implement(cls: type, impl: Callable[..., Any]) -> None:
        table[cls] = impl

    for attr in ("__name__", "__qualname__", "__doc__", "__module__"):
        setattr(stub, attr, getattr(func, attr))
    stub.implement = implement  # type: ignore[attr-defined]
    stub.implementations = table  # type: ignore[attr-defined]
    return stub  # type: ignore[return-value]


def generic(func: _F) -> Dispatcher[_F]:
    """``@generic``: an :func:`inlined` helper of *any* vehicle or actuator model (its
    argument types may be a user's), whose twin for Python calls is never cached on
    disk either. numba's cache index pickles the argument types of every entry; one of
    a model defined outside the package would make the index unreadable wherever that
    model's module is not importable. The helper is inlined into its callers, whose
    cache (for the package's own models) holds it."""
    return _compiled_only(func, twin_cached=False)


def in_package(cls: type) -> bool:
    """Whether ``cls`` (a compiled model's class) is defined in this package."""
    return cls.__module__.split(".")[0] == __name__.split(".")[0]


class ModelEntry:
    """A compiled entry point whose first argument is a vehicle's compiled model: cached
    on disk for the package's own models, compiled once per process for a model defined
    elsewhere (whose source the package's cache key does not see, and whose types must
    not enter the package's cache index: :func:`generic`). ``for_class(cls)`` is the
    dispatcher for models of class ``cls``; calling it picks by the model's class."""

    def __init__(self, func: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = func
        self.__name__ = func.__name__
        self.__doc__ = func.__doc__
        self._options = options
        self._cached = njit(cache=True, **options)(func)
        self._plain: Any = None

    def for_class(self, cls: type) -> Any:
        if in_package(cls):
            return self._cached
        if self._plain is None:
            self._plain = njit(cache=False, **self._options)(self.py_func)
        return self._plain

    def __call__(self, model: Any, *args: Any) -> Any:
        return self.for_class(type(model))(model, *args)


def model_entry(**options: Any) -> Callable[[Callable[..., Any]], ModelEntry]:
    """``@model_entry(nogil=True, ...)``: a :class:`ModelEntry` (njit options as given)."""
    return lambda func: ModelEntry(func, options)


ProgressHook = Callable[[str, float, bool], None]
"""``hook(what, elapsed_s, done)``: called when a compile starts (0 s), every
:data:`TICK` s while it runs, and once when it is done (``done=True``)."""
TICK = 0.25  # s

_hook: ProgressHook | None = None
_lock = threading.Lock()  # one compile at a time (threads of a sweep wait for it)
# The caches below are bounded by what this process compiles: one entry per dispatcher
# and signature (the package's few functions, a loop per vehicle and sensor kind).
_ready: set[tuple[int, Any]] = set()  # (id(dispatcher), argument types) compiled here
# the same by the signature object's id (hashing a signature's types costs more than a
# short run's set-up; the signature is kept, so that its id is not reused)
_ready_by_id: dict[tuple[int, int], Any] = {}


def set_progress(hook: ProgressHook | None) -> ProgressHook | None:
    """Install the progress hook (None: none); returns the previous one."""
    global _hook
    previous, _hook = _hook, hook
    return previous


def is_cached(dispatcher: Any, signature: Any) -> bool | None:
    """Whether numba's on-disk cache holds ``dispatcher`` for ``signature`` (None: not
    known, e.g. a numba whose private cache layout differs). Reads the cache index only."""
    try:
        cache = dispatcher._cache
        codegen = dispatcher.targetctx.codegen()
        index = cache._cache_file._load_index()
        # the entry's key holds the signature as it was compiled: whole or its arguments
        return any(cache._index_key(sig, codegen) in index for sig in (signature, signature.args))
    except Exception:  # pragma: no cover - numba internals changed
        return None


def ensure_compiled(dispatcher: Any, signature: Any, what: str, *, freeze: bool = False) -> None:
    """Compile ``dispatcher`` for ``signature`` (numba: loaded from the cache if there)
    unless that is done; ``freeze``: then allow no other specialisation (later calls
    convert their arguments to this one, as for a dispatcher given its signature, e.g.
    a controller step passed to the loop as a first-class function).

    ``what`` names it for the user ("the closed loop", "controller 'proposed'"); a
    compile that the cache does not spare is logged and shown (module docstring)."""
    if not hasattr(dispatcher, "overloads"):  # NUMBA_DISABLE_JIT=1: a plain function
        return
    fast = (id(dispatcher), id(signature))
    if fast in _ready_by_id:
        return
    key = (id(dispatcher), signature.args)
    if key in _ready:
        _ready_by_id[fast] = (dispatcher, signature)
        return
    with _lock:
        if key in _ready:  # another thread did it meanwhile
            return
        if signature.args not in dispatcher.overloads:
            helper = _take_helper(dispatcher)
            if helper is not None and helper.poll() is None:
                with _announced(what):  # compiling in the helper process: wait for it
                    _wait(helper)
            if is_cached(dispatcher, signature) is not False:  # then loaded from there
                dispatcher.compile(signature)
            else:
                with _announced(what):
                    dispatcher.compile(signature)
        if freeze:
            dispatcher.disable_compile()
        _ready.add(key)
        _ready_by_id[fast] = (dispatcher, signature)


def needs_compile(dispatcher: Any, signature: Any) -> bool:
    """Whether ``dispatcher`` is neither compiled here for ``signature`` nor known to be
    in numba's on-disk cache (a cold compile ahead). Known at once (by id) for what
    :func:`ensure_compiled` did: hashing a signature's types costs more than a short
    run's set-up."""
    if (id(dispatcher), id(signature)) in _ready_by_id:
        return False
    return (
        hasattr(dispatcher, "overloads")
        and signature.args not in dispatcher.overloads
        and is_cached(dispatcher, signature) is False
    )


HELPER_TIMEOUT = 600.0  # s, then the helper is killed and the compile done here
_helpers: dict[int, tuple[Any, subprocess.Popen[bytes]]] = {}  # id(dispatcher) -> helper
_helpers_lock = threading.Lock()
_HELPER_CODE = (
    "import importlib, sys\n"
    "from pneumatic_suspension._compiling import ensure_compiled\n"
    "fn_mod, fn_name, sig_mod, sig_name = sys.argv[1:5]\n"
    "fn = getattr(importlib.import_module(fn_mod), fn_name)\n"
    "sig = getattr(importlib.import_module(sig_mod), sig_name)\n"
    "ensure_compiled(fn, sig, fn_name)\n"
)


def compile_in_helper(dispatcher: Any, signature_module: str, signature_name: str) -> bool:
    """Start compiling ``dispatcher`` for the signature ``signature_module.signature_name``
    in a helper process, so that a cold start compiles it on the other core while this
    process compiles something else (numba's compiler lock lets one thread of a process
    compile at a time); numba's on-disk cache carries the machine code back: the
    :func:`ensure_compiled` that needs it waits for the helper (shown as compiling), then
    loads it, or compiles it itself if the helper failed. Only for a module-level
    dispatcher with ``cache=True`` that :func:`needs_compile`; returns whether a helper
    was started. Helpers still running when this process exits are stopped."""
    func = getattr(dispatcher, "py_func", None)
    module = getattr(func, "__module__", None)
    name = getattr(func, "__name__", None)
    if (
        module is None
        or name is None
        or getattr(sys.modules.get(module), name, None) is not dispatcher
        or type(getattr(dispatcher, "_cache", None)).__name__ == "NullCache"
    ):
        return False
    signature = getattr(sys.modules.get(signature_module), signature_name, None)
    if signature is None or not needs_compile(dispatcher, signature) or _cores() < 2:
        return False  # (on one core the helper would only add its import)
    # the helper imports this very package (its sources key numba's cache)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH")) if p)
    with _helpers_lock:
        if id(dispatcher) in _helpers:
            return False
        try:
            proc = subprocess.Popen(
                [sys.executable, "-c", _HELPER_CODE, module, name, signature_module,
                 signature_name],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, env=env,
            )  # fmt: skip
        except OSError:  # no process to spare: compile here, as without the helper
            return False
        if not _helpers:
            atexit.register(_stop_helpers)
        _helpers[id(dispatcher)] = (dispatcher, proc)
    LOG.debug("compiling %s.%s in a helper process (pid %d)", module, name, proc.pid)
    return True


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _take_helper(dispatcher: Any) -> subprocess.Popen[bytes] | None:
    with _helpers_lock:
        entry = _helpers.pop(id(dispatcher), None)
    return None if entry is None else entry[1]


def _wait(proc: subprocess.Popen[bytes]) -> None:
    """Wait for a helper; killed on a timeout or an interruption (Ctrl-C) of the wait."""
    try:
        proc.wait(timeout=HELPER_TIMEOUT)
    except subprocess.TimeoutExpired:  # then compiled here
        proc.kill()
        proc.wait()
    except BaseException:
        proc.kill()
        proc.wait()
        raise


def _stop_helpers() -> None:
    with _helpers_lock:
        procs = [proc for _, proc in _helpers.values()]
        _helpers.clear()
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


_fast: dict[tuple[str, int, int], tuple[Any, Any]] = {}  # by (kind, id(dispatcher), id(sig))


def _overload(dispatcher: Any, signature: Any) -> Any:
    """``dispatcher``'s compile result for ``signature`` (numba's ``CompileResult``), or
    None (not compiled for it, or not a dispatcher: NUMBA_DISABLE_JIT=1)."""
    overloads = getattr(dispatcher, "overloads", None)
    return None if overloads is None else overloads.get(signature.args)


def _cached(kind: str, dispatcher: Any, signature: Any, make: Callable[[Any], Any]) -> Any:
    key = (kind, id(dispatcher), id(signature))
    hit = _fast.get(key)
    if hit is None:
        cres = _overload(dispatcher, signature)
        # the dispatcher is kept beside the value, so that its id is not reused
        hit = _fast[key] = (dispatcher, dispatcher if cres is None else make(cres))
    return hit[1]


def entry_point(dispatcher: Any, signature: Any) -> Any:
    """The compiled entry of ``dispatcher``'s overload for ``signature`` (compile it
    first: :func:`ensure_compiled`), to be called with exactly that signature's argument
    types. It skips the dispatcher's type resolution of every argument at every call
    (about 60 us for the closed loop's 27, more than a tenth of a 2 s run's set-up);
    the dispatcher itself where it has no such overload. Found once per signature
    object (keep the signature: its id is the key)."""
    return _cached("entry", dispatcher, signature, lambda cres: cres.entry_point)


def first_class(dispatcher: Any, signature: Any) -> Any:
    """``dispatcher`` as a first-class function value of ``signature`` (an argument of a
    compiled function typed ``types.FunctionType(signature)``): numba's
    ``CompileResultWAP`` of its overload, which holds the machine-code address, so
    passing it costs no lookup; passing the dispatcher makes numba find the overload
    and ask LLVM for its address at every call (about 50 us). The dispatcher itself
    where it has no such overload."""
    from numba.core import types

    return _cached("first_class", dispatcher, signature, types.CompileResultWAP)


@contextmanager
def _announced(what: str) -> Iterator[None]:
    LOG.info("compiling %s (first run only; cached for later runs)", what)
    hook = _hook
    start = time.perf_counter()
    stop = threading.Event()
    ticker = None
    if hook is not None:
        hook(what, 0.0, False)

        def tick() -> None:
            while not stop.wait(TICK):
                hook(what, time.perf_counter() - start, False)

        ticker = threading.Thread(target=tick, name="compile-progress", daemon=True)
        ticker.start()
    try:
        yield
    finally:
        stop.set()
        if ticker is not None:
            ticker.join()
        elapsed = time.perf_counter() - start
        if hook is not None:
            hook(what, elapsed, True)
        LOG.info("compiled %s in %.1f s", what, elapsed)


def stderr_progress(stream: TextIO | None = None) -> ProgressHook:
    """A progress hook writing to ``stream`` (default stderr): on a terminal one line
    per compile, its elapsed time updated in place; otherwise a line when it starts and
    one when it is done."""

    def hook(what: str, elapsed: float, done: bool) -> None:
        out = stream if stream is not None else sys.stderr
        live = out.isatty()
        if done:
            line = f"compiled {what} in {elapsed:.1f} s"
            out.write(f"\r{line:<78}\n" if live else f"{line}\n")
        elif elapsed == 0.0 or live:
            text = f"compiling {what} (first run only) ... {elapsed:4.1f} s"
            out.write(f"\r{text:<78}" if live else f"compiling {what} (first run only) ...\n")
        out.flush()

    return hook
