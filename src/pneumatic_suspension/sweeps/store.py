"""A sweep on disk: ``sweep.json``, atomic Parquet chunks, resume, ``results.parquet``,
and :func:`run_sweep`, which fills them (see ``docs/sweeps.md``, "Results")."""

from __future__ import annotations

import contextlib
import json
import shutil
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import atomic_write, write_json
from .columns import metric_columns
from .execute import Pool
from .plan import SweepPlan, expand_sweep
from .spec import SweepError, SweepSpec, load_sweep

__all__ = ["SweepProgress", "run_sweep"]


def _frame(
    plan: SweepPlan, indices: Sequence[int], rows: Sequence[Mapping[str, Any]]
) -> pd.DataFrame:
    """The results rows of ``indices`` (``rows`` from :func:`run_chunk`, same order)."""
    records = []
    for i, row in zip(indices, rows, strict=True):
        rec = plan.row_prefix(i)
        if row["scenario_id"] != rec["scenario_id"]:  # pragma: no cover - internal error
            raise RuntimeError("chunk rows out of order")
        rec.update({k: v for k, v in row.items() if k != "scenario_id"})
        records.append(rec)
    columns = plan.columns()
    extra = sorted({k for r in records for k in r} - set(columns))
    df = pd.DataFrame.from_records(records, columns=[*columns, *extra])
    df["scenario_index"] = df["scenario_index"].astype("int64")
    df["road_seed"] = df["road_seed"].astype("Int64")
    df["failed"] = df["failed"].astype(bool)
    for key, kind in plan.column_kinds.items():
        if kind == "float":
            df[key] = df[key].astype("float64")
        elif kind == "int":
            df[key] = df[key].astype("int64")
    for key in ("plant.sprung_mass", "road.speed"):
        if key not in plan.column_kinds:
            df[key] = pd.to_numeric(df[key], errors="coerce").astype("float64")
    for key in metric_columns():
        df[key] = df[key].astype("float64")
    return df


@dataclass(frozen=True)
class SweepProgress:
    """Passed to a ``progress`` callable after each chunk is written."""

    chunk: int
    chunks_done: int
    n_chunks: int
    scenarios_done: int
    n_scenarios: int
    elapsed_s: float


def _chunk_path(out_dir: Path, k: int) -> Path:
    return out_dir / "chunks" / f"chunk-{k:06d}.parquet"


def _write_parquet(df: pd.DataFrame, path: Path) -> None:
    atomic_write(path, lambda f: df.to_parquet(f, index=False), mode="wb")


def _chunk_done(path: Path, ids: Sequence[str]) -> bool:
    if not path.exists():
        return False
    try:
        got = pd.read_parquet(path, columns=["scenario_id"])["scenario_id"].tolist()
    except Exception:  # an unreadable file is recomputed
        return False
    return got == list(ids)


def _holds_this_sweep(out_dir: Path, plan: SweepPlan) -> bool:
    """Whether ``out_dir/sweep.json`` is this plan's manifest (read-only check)."""
    try:
        old = json.loads((out_dir / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(old, dict) and old.get("spec_hash") == plan.spec_hash


def _prepare_dir(out_dir: Path, plan: SweepPlan, force: bool) -> None:
    manifest_path = out_dir / "sweep.json"
    chunks = out_dir / "chunks"
    if manifest_path.exists():
        try:
            old = json.loads(manifest_path.read_text(encoding="utf-8"))
            old_hash = old.get("spec_hash")
        except (OSError, ValueError):
            old_hash = None
        if old_hash != plan.spec_hash:
            if not force:
                raise SweepError(
                    f"{out_dir} holds a different sweep (spec hash {str(old_hash)[:12]}, this "
                    f"one {plan.spec_hash[:12]}); use another --out folder or --force to "
                    "discard its results"
                )
            _clear(out_dir)
    elif chunks.exists() and any(chunks.glob("chunk-*.parquet")):
        if not force:
            raise SweepError(
                f"{out_dir}/chunks holds chunk files but {out_dir} has no sweep.json; "
                "use another --out folder or --force to discard them"
            )
        _clear(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    chunks.mkdir(exist_ok=True)
    for stale in chunks.glob(".*.tmp"):  # a write cut short by a killed process
        with contextlib.suppress(OSError):
            stale.unlink()
    write_json(manifest_path, plan.manifest())


def _clear(out_dir: Path) -> None:
    shutil.rmtree(out_dir / "chunks", ignore_errors=True)
    for name in ("results.parquet", "sweep.json"):
        with contextlib.suppress(FileNotFoundError):
            (out_dir / name).unlink()


def _progress_bar(progress: Any, total: int, initial: int, desc: str) -> Any:
    if progress is False or callable(progress):
        return None
    if progress is None and not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="scenario", file=sys.stderr,
                dynamic_ncols=True)  # fmt: skip


def run_sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: Any | None = None,
    progress: bool | Callable[[SweepProgress], None] | None = None,
    force: bool = False,
) -> pd.DataFrame:
    """Run a sweep into ``out_dir``; returns the results table (one row per scenario).

    Args:
        spec: a :class:`SweepSpec`, a sweep TOML path or a dict.
        out_dir: folder of ``sweep.json``, ``chunks/`` and ``results.parquet``. Chunks of a
            previous run of the same spec are kept (resume); a different spec is an error
            unless ``force``.
        workers: local threads (default: all cores); ignored with ``scheduler``.
        scheduler: a Dask scheduler address ``"tcp://host:port"`` (or an object with
            ``scheduler_address``, e.g. a ``LocalCluster``): run the chunks there.
        progress: ``None``: a tqdm bar if stderr is a terminal; ``True``/``False``: always
            /never; a callable: called with a :class:`SweepProgress` after each chunk is
            written (raising from it stops the sweep; finished chunks are kept).
        force: discard the results of a different sweep in ``out_dir``.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    out = Path(out_dir)
    plan = expand_sweep(spec)
    ids = [s.scenario_id for s in plan.scenarios]

    def unfinished() -> list[int]:
        return [
            k
            for k in range(plan.n_chunks)
            if not _chunk_done(_chunk_path(out, k), [ids[i] for i in plan.chunk(k)])
        ]

    # a folder of this sweep keeps its chunks through _prepare_dir: check them once, here
    resumed = unfinished() if _holds_this_sweep(out, plan) else None
    if resumed == []:  # finished: no pool, no cluster
        return _combine(out, plan)
    # connect (to a scheduler) before anything is written: an unreachable one leaves no files
    with Pool(workers, scheduler) as pool:
        _prepare_dir(out, plan, force)
        todo = unfinished() if resumed is None else resumed
        done_chunks = plan.n_chunks - len(todo)
        done = plan.n_scenarios - sum(len(plan.chunk(k)) for k in todo)
        bar = _progress_bar(progress, plan.n_scenarios, done, spec.name)
        t0 = time.perf_counter()
        try:
            if todo:
                payloads = {
                    k: [(ids[i], plan.scenario_dict(i)) for i in plan.chunk(k)] for k in todo
                }
                for k, rows in pool.run(payloads):
                    chunk = plan.chunk(k)
                    _write_parquet(_frame(plan, list(chunk), rows), _chunk_path(out, k))
                    done_chunks += 1
                    done += len(chunk)
                    if bar is not None:
                        bar.update(len(chunk))
                    if callable(progress):
                        progress(
                            SweepProgress(k, done_chunks, plan.n_chunks, done,
                                          plan.n_scenarios, time.perf_counter() - t0)
                        )  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
    return _combine(out, plan)


def _combine(out: Path, plan: SweepPlan) -> pd.DataFrame:
    frames = [pd.read_parquet(_chunk_path(out, k)) for k in range(plan.n_chunks)]
    df = pd.concat(frames, ignore_index=True) if frames else _frame(plan, [], [])
    df = df.sort_values("scenario_index", kind="stable").reset_index(drop=True)
    expected = [s.scenario_id for s in plan.scenarios]
    if df["scenario_id"].tolist() != expected:  # pragma: no cover - internal error
        raise SweepError(f"{out}: the chunks do not hold every scenario exactly once")
    _write_parquet(df, out / "results.parquet")
    return df
