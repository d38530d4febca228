"""Stopping a long compiled run from outside: an abort flag the loop polls (every 1024
RK4 steps), and Ctrl-C turned into it for command lines, notebooks and sweeps."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

T = TypeVar("T")


def new_abort_flag() -> npt.NDArray[np.float64]:
    """A fresh abort flag for :func:`~.simulator.run_scenario`: set ``flag[0] = 1`` (from any
    thread) to stop the runs given it within 1024 RK4 steps (they raise
    ``KeyboardInterrupt``). Each caller owns its flag, so nothing is left set for others."""
    return np.zeros(1)


#: How often (s) the main thread wakes while it waits for a run. A Ctrl-C is a signal to
#: the process, which the kernel may hand to any of its threads (numba's, OpenMP's,
#: torch's): Python then runs its handler only when the main thread next executes, so a
#: main thread blocked in an untimed wait would never see it.
_WAKE = 0.05


def _result(future: Future[T]) -> T:
    """``future.result()``, waking every ``_WAKE`` s so that a pending Ctrl-C is raised."""
    while True:
        try:
            return future.result(timeout=_WAKE)
        except TimeoutError:
            continue


def reinstall_sigint() -> None:
    """Put Python's Ctrl-C handler back at the C level (in the main thread; elsewhere a
    no-op). OSQP (``mpc``'s solver) installs its own SIGINT handler around each solve and
    puts the previous one back after it, but two solves on two threads at once can leave
    OSQP's installed for good: Ctrl-C would then only set OSQP's flag."""
    if threading.current_thread() is threading.main_thread():
        handler = signal.getsignal(signal.SIGINT)
        if handler is not None:
            signal.signal(signal.SIGINT, handler)


def completed(futures: Iterable[Future[T]]) -> Iterator[Future[T]]:
    """The ``futures`` as they finish (``concurrent.futures.as_completed``; those that
    finish between two wakes in the order given), the waiting thread waking every
    ``_WAKE`` s so that a pending Ctrl-C is raised."""
    position = {f: n for n, f in enumerate(futures)}
    pending = set(position)
    while pending:
        done, pending = wait(pending, timeout=_WAKE, return_when=FIRST_COMPLETED)
        if done:
            reinstall_sigint()
        yield from sorted(done, key=position.__getitem__)


def interruptible(run: Callable[[npt.NDArray[np.float64]], T]) -> T:
    """``run(flag)`` on a worker thread, so that Ctrl-C in the main thread stops a long
    compiled run at once (``flag``, a :func:`new_abort_flag`, is passed on to
    :func:`~.simulator.simulate` / :func:`~.simulator.run_scenario` as ``abort=``)
    instead of after it ends; the ``KeyboardInterrupt`` is re-raised. A further Ctrl-C
    while the run winds down is absorbed. For command lines and notebooks."""
    flag = new_abort_flag()
    futures: list[Future[T]] = []
    with ThreadPoolExecutor(1, thread_name_prefix="simulate") as pool:
        try:  # a Ctrl-C even while the run is being submitted sets the flag
            futures.append(pool.submit(run, flag))
            return _result(futures[0])
        except KeyboardInterrupt:
            wind_down(flag, futures)
            raise
        finally:
            reinstall_sigint()


def wind_down(
    flag: npt.NDArray[np.float64],
    futures: Iterable[Future[Any]],
    executor: ThreadPoolExecutor | None = None,
) -> None:
    """The Ctrl-C wind-down: set ``flag`` (the :func:`new_abort_flag` the runs were
    given: they stop within 1024 RK4 steps), cancel what waits in ``executor``'s queue,
    and wait for the ``futures`` still running; a further Ctrl-C meanwhile is absorbed."""
    flag[0] = 1.0
    if executor is not None:  # a future cancelled in the queue counts as done
        executor.shutdown(wait=False, cancel_futures=True)
    running = [f for f in futures if not f.done()]
    while running:
        with contextlib.suppress(KeyboardInterrupt):
            wait(running, timeout=_WAKE)
        running = [f for f in running if not f.done()]
