"""Compiling on first use, and saying so.

The closed loop and each controller step are compiled the first time a run needs them
(:func:`ensure_compiled`); numba stores the machine code in its on-disk cache
(:mod:`._numba_cache`), so later runs, in any process, load it in a fraction of a
second. On an empty cache (a fresh install, or after any edit of the package) the
compile takes seconds: it is logged on the ``pneumatic_suspension`` logger (INFO, when
it starts and when it is done, with the time), and a progress hook, if one is installed
(:func:`set_progress`; the command line installs :func:`stderr_progress`), is told the
elapsed time until it is done.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TextIO, TypeVar

from numba import njit
from numba.core.dispatcher import Dispatcher

LOG = logging.getLogger("pneumatic_suspension")

_F = TypeVar("_F", bound=Callable[..., Any])


def inlined(func: _F) -> Dispatcher[_F]:
    """``@inlined``: a compiled helper that its callers inline, for the hot paths (the
    plant, the signals, the loop's pieces, the laws and their jets).

    ``forceinline=True`` inlines it at the LLVM level (machine code as fast as numba's
    own ``inline="always"``, which copies the helper's IR into every call site and
    re-types it there: most of the cold compile time); without NRT (``_nrt=False``),
    so the arrays it is handed cost no reference counting in the caller's hot loop (it
    may read and write arrays, not allocate them); without the C-callable wrapper that
    only a first-class function value needs (``no_cfunc_wrapper``: less to compile).
    Cached like every function here."""
    return njit(  # type: ignore[call-overload]
        cache=True, forceinline=True, _nrt=False, no_cfunc_wrapper=True
    )(func)


ProgressHook = Callable[[str, float, bool], None]
"""``hook(what, elapsed_s, done)``: called when a compile starts (0 s), every
:data:`TICK` s while it runs, and once when it is done (``done=True``)."""
TICK = 0.25  # s

_hook: ProgressHook | None = None
_lock = threading.Lock()  # one compile at a time (threads of a sweep wait for it)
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
            if is_cached(dispatcher, signature) is not False:
                dispatcher.compile(signature)
            else:
                with _announced(what):
                    dispatcher.compile(signature)
        if freeze:
            dispatcher.disable_compile()
        _ready.add(key)
        _ready_by_id[fast] = (dispatcher, signature)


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
