"""Where scenarios run: :func:`run_chunk` (one row per scenario, whatever happens) on a
thread pool or an existing Dask cluster (:class:`Pool`); see ``docs/sweeps.md``,
"Execution"."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt

from ..interrupts import completed
from ..scenario import Scenario
from ..simulator import new_abort_flag, run_scenario, wind_down
from .columns import metric_columns
from .plan import SweepPlan
from .spec import SweepError

__all__ = ["Pool", "run_chunk"]


def _nan_metrics() -> dict[str, float]:
    return dict.fromkeys(metric_columns(), math.nan)


def _run_one(
    scenario_id: str, data: Mapping[str, Any], abort: npt.NDArray[np.float64] | None = None
) -> dict[str, Any]:
    """Run one scenario dict; every outcome is a row (metrics, status, error, times)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"scenario_id": scenario_id, **_nan_metrics()}
    try:
        sc = Scenario.model_validate(dict(data))
        result = run_scenario(sc, record=False, on_error="return", abort=abort)
    except Exception as exc:  # a failing scenario is a row, never a crash
        rejected = isinstance(exc, ValueError)
        row.update(
            status="rejected" if rejected else "error",
            failed=True,
            error=str(exc) if rejected else f"{type(exc).__name__}: {exc}",
            stop_time_s=0.0,
        )
    else:
        for window, metrics in result.online_metrics.items():
            for name, value in metrics.items():
                row[f"{window}.{name}"] = float(value)
        row.update(
            status=result.status,
            failed=result.status != "ok",
            error=result.message if result.status != "ok" else "",
            stop_time_s=float(result.stop_time),
        )
    row["runtime_s"] = time.perf_counter() - t0
    return row


def run_chunk(
    tasks: Sequence[tuple[str, Mapping[str, Any]]],
    abort: npt.NDArray[np.float64] | None = None,
) -> list[dict[str, Any]]:
    """Run the ``(scenario_id, scenario dict)`` pairs of one chunk, in order.

    Top-level and with plain arguments so that it pickles (Dask workers). Returns one
    dict per scenario: ``scenario_id``, the metric columns, ``status``, ``failed``,
    ``error``, ``stop_time_s`` (s) and ``runtime_s`` (wall s). ``abort``: a
    :func:`~pneumatic_suspension.simulator.new_abort_flag` that stops the chunk from
    another thread (``KeyboardInterrupt``; no row is returned then).
    """
    return [_run_one(sid, data, abort) for sid, data in tasks]


def _one_blas_thread() -> Any:
    """Limit BLAS (OpenBLAS, MKL) to one thread while the pool runs; returns the
    ``threadpoolctl`` limiter whose ``restore_original_limits()`` undoes it.

    The runs' matrices are tiny (the designs' Riccati equations, the Kalman gains), so a
    BLAS thread pool never speeds them up; but after each call its idle threads spin,
    and on a sweep of 56 realistic 10 s runs that spinning was 15-20% of the process's
    CPU time and took cores from the sweep's own threads (``benchmarks/bench_compare.py``;
    ``docs/sweeps.md``, "Execution"). Dask's workers get the same from their nanny
    (``OPENBLAS_NUM_THREADS=1``).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class Pool:
    """Where chunks run: a thread pool (``workers`` threads) or a Dask cluster."""

    def __init__(self, workers: int | None, scheduler: Any | None) -> None:
        if workers is not None and workers < 1:
            raise SweepError(f"workers = {workers}: must be >= 1")
        self.workers = workers if workers is not None else _default_workers()
        self.scheduler = scheduler
        self._threads: ThreadPoolExecutor | None = None
        self._client: Any = None
        self._pending: list[Any] = []
        self._started: list[Future[Any]] = []
        self._abort = new_abort_flag()  # this pool's own: set on Ctrl-C
        self._blas: Any = None

    def __enter__(self) -> Pool:
        if self.scheduler is not None:
            try:
                from distributed import Client
            except ImportError:
                raise SweepError(
                    "--scheduler needs dask.distributed: pip install 'pneumatic-suspension[dask]'"
                ) from None
            address = getattr(self.scheduler, "scheduler_address", self.scheduler)
            try:
                self._client = Client(address, timeout="20s", set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise SweepError(
                    f"cannot connect to the Dask scheduler {address!r}: {exc}"
                ) from None
        else:
            self._blas = _one_blas_thread()
            self._threads = ThreadPoolExecutor(self.workers, thread_name_prefix="sweep")
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.cancel()
        if self._threads is not None:
            threads, self._threads = self._threads, None
            if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
                # stop the running scenarios now (their rows are discarded)
                wind_down(self._abort, self._started, threads)
            else:
                threads.shutdown(wait=True, cancel_futures=True)
        if self._blas is not None:
            blas, self._blas = self._blas, None
            blas.restore_original_limits()
        if self._client is not None:
            if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
                # the client's event loop, cut off mid-call, logs tracebacks of its own
                # while closing; the user pressed Ctrl-C and needs none of them
                for name in ("tornado.application", "distributed", "asyncio"):
                    logging.getLogger(name).setLevel(logging.CRITICAL)
            with contextlib.suppress(Exception):
                self._client.close()
            self._client = None

    def cancel(self) -> None:
        """Cancel the chunks not started yet."""
        if self._client is not None and self._pending:
            with contextlib.suppress(Exception):
                self._client.cancel(self._pending)
        for fut in self._pending:
            if isinstance(fut, Future):
                fut.cancel()
        self._pending = []

    def run(
        self, plan: SweepPlan, chunks: Mapping[int, Sequence[int]]
    ) -> Iterator[tuple[int, list[dict[str, Any]]]]:
        """Run the scenarios ``chunks[k]`` (indices into ``plan``) of each chunk ``k``;
        yields ``(k, rows)`` as chunks finish (any order), ``rows`` in the chunk's order.

        Every scenario is its own task (``run_chunk`` of one scenario), so the workers
        stay busy whatever the chunk size and however long each run is; a chunk is
        yielded when all of its scenarios are done. On threads each worker builds its
        scenario's dict itself (:meth:`SweepPlan.scenario_dict`: no serial start for a
        sweep of many short runs); for Dask they are built here, to be pickled.
        """
        keys = [(k, j) for k, indices in chunks.items() for j in range(len(indices))]
        rows: dict[int, list[dict[str, Any] | None]] = {
            k: [None] * len(indices) for k, indices in chunks.items()
        }
        left = {k: len(indices) for k, indices in chunks.items()}
        scenarios = [chunks[k][j] for k, j in keys]
        for index, result in self._completed(plan, scenarios):
            k, j = keys[index]
            rows[k][j] = result[0]
            left[k] -= 1
            if left[k] == 0:
                yield k, [r for r in rows.pop(k) if r is not None]
        self._pending = []

    def _completed(
        self, plan: SweepPlan, scenarios: Sequence[int]
    ) -> Iterator[tuple[int, list[dict[str, Any]]]]:
        """Run each of ``plan``'s ``scenarios`` as a task; yield (task index, rows) as done."""
        if self._client is not None:
            from distributed import as_completed as dask_completed

            tasks = [[_task(plan, i)] for i in scenarios]
            futures = self._client.map(run_chunk, tasks, pure=False)
            index = {fut.key: i for i, fut in enumerate(futures)}
            self._pending = list(futures)
            for fut in dask_completed(futures, loop=self._client.loop):
                yield index[fut.key], fut.result()
                fut.release()
            return
        assert self._threads is not None
        owner = {
            self._threads.submit(_run_planned, plan, i, self._abort): n
            for n, i in enumerate(scenarios)
        }
        self._pending = list(owner)
        self._started = list(owner)
        # waking every 50 ms: a Ctrl-C the kernel gave another thread is raised here
        for fut in completed(owner):
            yield owner[fut], fut.result()


def _task(plan: SweepPlan, i: int) -> tuple[str, dict[str, Any]]:
    """The ``(scenario_id, scenario dict)`` of ``plan``'s scenario ``i``."""
    return plan.scenarios[i].scenario_id, plan.scenario_dict(i)


def _run_planned(plan: SweepPlan, i: int, abort: npt.NDArray[np.float64]) -> list[dict[str, Any]]:
    """:func:`run_chunk` of ``plan``'s scenario ``i``, its dict built on this thread."""
    return run_chunk([_task(plan, i)], abort)
