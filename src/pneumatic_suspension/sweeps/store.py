"""A sweep on disk: ``sweep.json``, atomic Arrow chunks, resume, ``results.parquet``,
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
from ..metric_registry import metric
from .columns import is_metric_column, metric_columns
from .execute import Pool
from .plan import SweepPlan, expand_sweep
from .spec import SweepError, SweepSpec, load_sweep

__all__ = ["SweepProgress", "load_results", "results_metadata", "run_sweep", "tidy"]


def _records(
    plan: SweepPlan, indices: Sequence[int], rows: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """The result records of ``indices`` (``rows`` from :func:`run_chunk`, same order)."""
    records = []
    for i, row in zip(indices, rows, strict=True):
        rec = plan.row_prefix(i)
        if row["scenario_id"] != rec["scenario_id"]:  # pragma: no cover - internal error
            raise RuntimeError("chunk rows out of order")
        rec.update({k: v for k, v in row.items() if k != "scenario_id"})
        records.append(rec)
    return records


def _frame(
    plan: SweepPlan, indices: Sequence[int], rows: Sequence[Mapping[str, Any]]
) -> pd.DataFrame:
    """The results rows of ``indices`` (``rows`` from :func:`run_chunk`, same order),
    each column with its dtype (:func:`_typed`: the definition of the table's types)."""
    records = _records(plan, indices, rows)
    columns = plan.columns()
    extra = sorted({k for r in records for k in r} - set(columns))
    return _typed(plan, pd.DataFrame.from_records(records, columns=[*columns, *extra]))


class _ChunkTables:
    """The Arrow tables of a run's chunks. The first is built through pandas
    (:func:`_frame`, then ``Table.from_pandas``), the definition of every column's type;
    the next ones straight from their records in its schema (the same table, without
    pandas' per-column conversions, which cost more than a short run), unless a value
    does not fit it (then through pandas again)."""

    def __init__(self, plan: SweepPlan) -> None:
        self.plan = plan
        self.schema: Any = None  # pa.Schema, once a chunk has typed every column

    def build(self, indices: Sequence[int], rows: Sequence[Mapping[str, Any]]) -> Any:
        import pyarrow as pa

        if self.schema is not None:
            table = _arrow_table(self.schema, _records(self.plan, indices, rows))
            if table is not None:
                return table
        table = pa.Table.from_pandas(_frame(self.plan, indices, rows), preserve_index=False)
        if self.schema is None and not any(pa.types.is_null(f.type) for f in table.schema):
            self.schema = table.schema  # a column of only None has no type yet
        return table


def _arrow_table(schema: Any, records: Sequence[Mapping[str, Any]]) -> Any:
    """``records`` as an Arrow table in ``schema`` (what ``Table.from_pandas`` of
    their :func:`_frame` gives: NaN and None as null, flags as booleans, counts as
    integers), or None if they have other columns or a value of another type."""
    import pyarrow as pa

    names = schema.names
    if any(len(r) != len(names) for r in records):
        return None
    arrays = []
    try:
        for f in schema:
            values = [r[f.name] for r in records]
            if pa.types.is_boolean(f.type) or pa.types.is_integer(f.type):
                cast = bool if pa.types.is_boolean(f.type) else int
                values = [None if v is None or v != v else cast(v) for v in values]
            arrays.append(pa.array(values, type=f.type, from_pandas=True))
    except (KeyError, TypeError, ValueError, pa.ArrowException):
        return None
    return pa.Table.from_arrays(arrays, schema=schema)


#: pandas dtype of a metric column by its registry kind: flags are nullable booleans and
#: counts nullable integers (a failed run has no value), the rest float64.
_METRIC_DTYPES: dict[str, Any] = {
    "flag": "boolean", "count": "Int64", "value": "float64", "margin": "float64",
    "window": "float64",
}  # fmt: skip
#: pandas dtype of a varied or fixed column by its kind (text and JSON stay strings).
_FIELD_DTYPES: dict[str, Any] = {"float": "float64", "int": "int64", "bool": "bool"}


def _typed(plan: SweepPlan, df: pd.DataFrame) -> pd.DataFrame:
    """Each column with its true dtype (see ``docs/sweeps.md``, "Results"); also
    upgrades chunks written before the flags and counts were typed (resume). A column
    that already has its dtype is left as it is (a chunk read back, most of a new one)."""
    columns = plan.columns()
    missing = [c for c in columns if c not in df]
    if missing:  # a chunk of an earlier layout (no fixed columns): fill them from the plan
        prefixes = [plan.row_prefix(int(i)) for i in df["scenario_index"]]
        fill: dict[str, Any] = {column: [p.get(column) for p in prefixes] for column in missing}
        df = df.assign(**fill)
    renamed = {k for k in plan.varied_fields if plan.column_of(k) != k}
    df = df[[*columns, *(c for c in df.columns if c not in columns and c not in renamed)]]
    typed: dict[str, Any] = {}

    def cast(column: str, dtype: Any, coerce: bool = False) -> None:
        values = df[column]
        if values.dtype == dtype:
            return
        if coerce:
            values = pd.to_numeric(values, errors="coerce")
        typed[column] = values.astype(dtype)

    cast("scenario_index", "int64")
    cast("road_seed", "Int64")
    cast("failed", bool)
    kinds = plan.field_kinds()
    for key, kind in kinds.items():
        if kind in _FIELD_DTYPES:
            cast(key, _FIELD_DTYPES[kind])
    for key in ("plant.sprung_mass", "road.speed"):
        if key not in kinds:
            cast(key, "float64", coerce=True)
    for column in metric_columns(plan.metric_names):
        kind = metric(column.split(".", 1)[1]).kind
        cast(column, _METRIC_DTYPES[kind], coerce=kind in ("flag", "count"))
    return df.assign(**typed) if typed else df.copy()


def tidy(df: pd.DataFrame) -> pd.DataFrame:
    """The long ("tidy") view of a results table for plotting libraries (seaborn,
    plotnine, altair): one row per scenario x window x metric.

    Columns: every non-metric column of ``df`` (the scenario's fields, status, ...),
    then ``window`` (``full``, ``steady``), ``metric`` (a registry name) and ``value``
    (float64; flags as 1.0 / 0.0, a missing value as NaN).
    """
    metrics = [c for c in df.columns if is_metric_column(c)]
    ids = [c for c in df.columns if c not in set(metrics)]
    values = df[metrics].astype("float64")
    long = pd.concat([df[ids], values], axis=1).melt(
        id_vars=ids, value_vars=metrics, var_name="column", value_name="value"
    )
    parts = long.pop("column").str.split(".", n=1, expand=True)
    position = len(ids)
    long.insert(position, "window", parts[0])
    long.insert(position + 1, "metric", parts[1])
    long["value"] = long["value"].astype("float64")
    return long


def load_results(out_dir: str | Path, *, tidy: bool = False) -> pd.DataFrame:
    """``DIR/results.parquet`` of a finished sweep (its dtypes as written), or its
    :func:`tidy` view."""
    path = Path(out_dir) / "results.parquet"
    if not path.exists():
        raise SweepError(f"{path}: no such file (has the sweep in {out_dir} finished?)")
    df = pd.read_parquet(path)
    return _tidy(df) if tidy else df


_tidy = tidy


def results_metadata(out_dir: str | Path) -> dict[str, str]:
    """The sweep's own entries of ``DIR/results.parquet``'s schema metadata:
    ``sweep`` (the sweep file's text), ``version`` (the package's), ``spec_hash`` and
    ``base_scenario`` (the base scenario as TOML, every default filled in)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(Path(out_dir) / "results.parquet").metadata or {}
    prefix = _META_PREFIX.encode()
    return {k[len(prefix) :].decode(): v.decode() for k, v in meta.items() if k.startswith(prefix)}


_META_PREFIX = "pneumatic_suspension."


@dataclass(frozen=True)
class SweepProgress:
    """Passed to a ``progress`` callable after each chunk is written."""

    chunk: int
    chunks_done: int
    n_chunks: int
    scenarios_done: int
    n_scenarios: int
    elapsed_s: float


#: The files of a sweep's folder: its manifest, its results table (chunk_path: a chunk).
MANIFEST = "sweep.json"
RESULTS = "results.parquet"


def chunk_path(out_dir: Path, k: int) -> Path:
    """Where chunk ``k`` of the sweep in ``out_dir`` is written (Arrow IPC)."""
    return out_dir / "chunks" / f"chunk-{k:06d}.arrow"


_chunk_path = chunk_path


def _parquet_chunk_path(out_dir: Path, k: int) -> Path:
    """Where an earlier version wrote chunk ``k`` (Parquet): still read on resume."""
    return out_dir / "chunks" / f"chunk-{k:06d}.parquet"


def _with_metadata(table: Any, metadata: Mapping[str, str]) -> Any:
    """``table`` with ``metadata`` (prefixed ``pneumatic_suspension.``) beside pandas'
    own schema metadata (which keeps the nullable dtypes)."""
    extra = {f"{_META_PREFIX}{k}".encode(): v.encode() for k, v in metadata.items()}
    return table.replace_schema_metadata({**(table.schema.metadata or {}), **extra})


def _write_parquet(df: Any, path: Path, metadata: Mapping[str, str]) -> None:
    """``df`` (a DataFrame or its Arrow table) as Parquet with ``metadata``
    (:func:`_with_metadata`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False) if isinstance(df, pd.DataFrame) else df
    sink = pa.BufferOutputStream()  # in memory, then one write (not one per page)
    pq.write_table(_with_metadata(table, metadata), sink)
    data = memoryview(sink.getvalue())
    atomic_write(path, lambda f: f.write(data), mode="wb")


def _write_chunk(table: Any, out_dir: Path, k: int, metadata: Mapping[str, str]) -> None:
    """Chunk ``k``'s Arrow table as an Arrow IPC file (Feather v2) with ``metadata``:
    a twentieth of a Parquet write's cost, which a sweep of short runs pays per chunk
    in the thread that also feeds the workers. An earlier version's Parquet file of the
    same chunk (recomputed: its ids did not match) is removed."""
    import pyarrow as pa

    table = _with_metadata(table, metadata)
    sink = pa.BufferOutputStream()
    with pa.ipc.new_file(sink, table.schema) as writer:
        writer.write_table(table)
    data = memoryview(sink.getvalue())
    atomic_write(_chunk_path(out_dir, k), lambda f: f.write(data), mode="wb")
    with contextlib.suppress(FileNotFoundError):
        _parquet_chunk_path(out_dir, k).unlink()


def _read_chunk(out_dir: Path, k: int, columns: Sequence[str] | None = None) -> Any:
    """Chunk ``k``'s Arrow table (``columns`` only, if given): its IPC file, else the
    Parquet file of an earlier version; FileNotFoundError if neither is there."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = _chunk_path(out_dir, k)
    if path.exists():
        with pa.OSFile(str(path)) as source:  # read into memory (no map left open)
            table = pa.ipc.open_file(source).read_all()
        return table.select(list(columns)) if columns is not None else table
    return pq.read_table(_parquet_chunk_path(out_dir, k), columns=columns)


def _metadata(spec: SweepSpec, plan: SweepPlan, source: str | None) -> dict[str, str]:
    """The schema metadata of the sweep's Parquet files (see :func:`results_metadata`)."""
    import tomli_w

    from .._version import __version__
    from ..scenario import Scenario

    text = (
        source
        if source is not None
        else tomli_w.dumps(spec.model_dump(mode="json", exclude_none=True))
    )
    return {
        "sweep": text,
        "version": __version__,
        "spec_hash": plan.spec_hash,
        "base_scenario": Scenario.model_validate(plan.base).to_toml(),
    }


def _chunk_done(out_dir: Path, k: int, ids: Sequence[str]) -> bool:
    try:
        got = _read_chunk(out_dir, k, ["scenario_id"]).column("scenario_id").to_pylist()
    except Exception:  # a missing or unreadable file is recomputed
        return False
    return bool(got == list(ids))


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
    elif chunks.exists() and any(chunks.glob("chunk-*.*")):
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
    source = None
    if not isinstance(spec, SweepSpec):
        if isinstance(spec, str | Path):
            with contextlib.suppress(OSError, UnicodeDecodeError):
                source = Path(spec).read_text(encoding="utf-8")
        spec = load_sweep(spec)
    out = Path(out_dir)
    plan = expand_sweep(spec)
    metadata = _metadata(spec, plan, source)
    ids = [s.scenario_id for s in plan.scenarios]

    def unfinished() -> list[int]:
        return [
            k
            for k in range(plan.n_chunks)
            if not _chunk_done(out, k, [ids[i] for i in plan.chunk(k)])
        ]

    # a folder of this sweep keeps its chunks through _prepare_dir: check them once, here
    resumed = unfinished() if _holds_this_sweep(out, plan) else None
    written: dict[int, Any] = {}  # the chunk tables written by this call (not read back)
    if resumed == []:  # finished: no pool, no cluster
        return _combine(out, plan, metadata, written)
    # connect (to a scheduler) before anything is written: an unreachable one leaves no files
    with Pool(workers, scheduler) as pool:
        _prepare_dir(out, plan, force)
        # not this sweep's folder: _prepare_dir refused it, or left it without chunks
        todo = list(range(plan.n_chunks)) if resumed is None else resumed
        done_chunks = plan.n_chunks - len(todo)
        done = plan.n_scenarios - sum(len(plan.chunk(k)) for k in todo)
        bar = _progress_bar(progress, plan.n_scenarios, done, spec.name)
        t0 = time.perf_counter()
        try:
            if todo:
                tables = _ChunkTables(plan)
                for k, rows in pool.run(plan, {k: plan.chunk(k) for k in todo}):
                    chunk = plan.chunk(k)
                    written[k] = tables.build(list(chunk), rows)
                    _write_chunk(written[k], out, k, metadata)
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
    return _combine(out, plan, metadata, written)


def _combine(
    out: Path, plan: SweepPlan, metadata: Mapping[str, str], written: Mapping[int, Any]
) -> pd.DataFrame:
    """``results.parquet`` from the chunks: the tables ``written`` by this run as they
    are, the others read back. Chunks of one schema are concatenated as Arrow tables;
    otherwise (chunks of an earlier layout, a column typed in some chunks only) each is
    brought to this layout through pandas (:func:`_typed`)."""
    import pyarrow as pa

    tables = [written[k] if k in written else _read_chunk(out, k) for k in range(plan.n_chunks)]
    expected = [s.scenario_id for s in plan.scenarios]
    if tables and _one_schema(tables):
        table = pa.concat_tables(tables)
        if table.column("scenario_id").to_pylist() != expected:
            table = table.sort_by("scenario_index")
        df = table.to_pandas()
    else:
        frames = [_typed(plan, t.to_pandas()) for t in tables]
        df = pd.concat(frames, ignore_index=True) if frames else _frame(plan, [], [])
        df = df.sort_values("scenario_index", kind="stable").reset_index(drop=True)
        table = df
    if df["scenario_id"].tolist() != expected:  # pragma: no cover - internal error
        raise SweepError(f"{out}: the chunks do not hold every scenario exactly once")
    _write_parquet(table, out / "results.parquet", metadata)
    return df


def _one_schema(tables: Sequence[Any]) -> bool:
    """Whether the Arrow ``tables`` have one schema: the same columns, types and pandas
    metadata (so that their concatenation reads back as each of them does)."""
    first = tables[0].schema
    pandas_meta = (first.metadata or {}).get(b"pandas")
    return pandas_meta is not None and all(
        t.schema.remove_metadata().equals(first.remove_metadata())
        and (t.schema.metadata or {}).get(b"pandas") == pandas_meta
        for t in tables
    )
