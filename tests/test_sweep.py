"""Tests of sweeps: the sweep file, its expansion, the batch runner (threads, Dask,
resume, failures), tuning and the commands (pneumatic_suspension.sweeps,
pneumatic_suspension.commands.sweep). Short runs (0.5 s at dt = 1e-3 s) keep it fast."""

from __future__ import annotations

import json
import math
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pneumatic_suspension import sweeps
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.sweeps import (
    SweepError,
    SweepProgress,
    check_scenario_field,
    expand_sweep,
    load_sweep,
    load_tune,
    plot_sweep,
    run_sweep,
    run_tune,
)
from pneumatic_suspension.sweeps import execute as sweep_mod

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"simulation.duration": 0.5, "simulation.dt": 1.0e-3, "metrics.steady_start": 0.2}


def small_spec(**changes: Any) -> dict[str, Any]:
    """2 controllers x 2 masses x 2 LHS speeds = 8 scenarios of 0.5 s, chunks of 3."""
    spec: dict[str, Any] = {
        "name": "small",
        "base": "paper:proposed",
        "seed": 42,
        "chunk_size": 3,
        "grid": {"controller": ["passive", "proposed"], "plant.sprung_mass": [500.0, 550.0]},
        "random": {"samples": 2, "method": "latin_hypercube",
                   "road.speed": {"uniform": [10.0, 30.0]}},
        "fixed": {
            "disturbances.mass_variation": {"type": "zero"},
            "road": {"type": "iso8608", "road_class": "B", "speed": 20.0, "seed": 0},
            **SHORT,
        },
    }  # fmt: skip
    spec.update(changes)
    return spec


def without_runtime(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns="runtime_s")


# -- the sweep file and its expansion ------------------------------------------------------


def test_expansion_is_grid_times_samples_with_shared_draws_and_roads() -> None:
    plan = expand_sweep(load_sweep(small_spec()))
    assert plan.n_scenarios == 8 and plan.n_chunks == 3
    assert plan.varied_fields == ("controller", "plant.sprung_mass", "road.speed")
    speeds = [s.values["road.speed"] for s in plan.scenarios]
    # every grid point gets the same two draws, one in each half of [10, 30] (LHS)
    assert speeds[0:2] == speeds[2:4] == speeds[4:6] == speeds[6:8]
    assert sorted(int((v - 10.0) // 10.0) for v in speeds[0:2]) == [0, 1]
    ids = [s.scenario_id for s in plan.scenarios]
    assert len(set(ids)) == 8
    assert [s.scenario_id for s in expand_sweep(load_sweep(small_spec())).scenarios] == ids
    # one road (class B): the same for every controller, mass and speed
    seeds = [s.road_seed for s in plan.scenarios]
    assert len(set(seeds)) == 1
    assert isinstance(seeds[0], int) and 0 <= seeds[0] < 2**63
    # another master seed: other draws, other roads, other ids
    other = expand_sweep(load_sweep(small_spec(seed=43)))
    assert other.scenarios[0].values["road.speed"] != speeds[0]
    assert other.scenarios[0].road_seed != seeds[0]
    assert other.scenarios[0].scenario_id != ids[0]


def test_derived_road_seeds_per_road_and_per_scenario() -> None:
    """``derive``: one road per road definition (class, band, length, ...; not the
    speed), whatever else differs; ``per_scenario``: one per scenario but for its
    controller (the speed and the load give other roads)."""
    grid = {"controller": ["passive", "proposed"], "plant.sprung_mass": [500.0, 550.0],
            "road.road_class": ["A", "C"]}  # fmt: skip
    plan = expand_sweep(load_sweep(small_spec(grid=grid)))
    by_class: dict[str, set[int]] = {}
    for s in plan.scenarios:
        by_class.setdefault(s.descriptors["road.road_class"], set()).add(s.road_seed)
    assert len(by_class["A"]) == len(by_class["C"]) == 1 and by_class["A"] != by_class["C"]
    # a road field other than the speed (its length) is another road
    longer = small_spec(grid=grid)
    longer["fixed"] = {**longer["fixed"], "road.length": 1500.0}
    assert expand_sweep(load_sweep(longer)).scenarios[0].road_seed != plan.scenarios[0].road_seed
    # the seed is a hash of the road without its seed and speed, and the master seed
    road = load_scenario(plan.scenario_dict(0)).to_dict()["road"]
    assert plan.scenarios[0].road_seed == sweeps.derive_road_seed(42, {"road": road})

    per = expand_sweep(load_sweep(small_spec(road_seed="per_scenario")))
    seeds = [s.road_seed for s in per.scenarios]
    # same road for both controllers at the same mass and speed, another for another mass
    assert seeds[0:4] == seeds[4:8]
    assert len(set(seeds[0:4])) == 4
    full = load_scenario(per.scenario_dict(5)).to_dict()
    assert seeds[5] == sweeps.derive_road_seed(42, full, per="scenario")


def test_controller_name_swaps_in_the_paper_preset() -> None:
    base = {"controller": {"name": "passive", "nominal_sprung_mass": 500.0}}
    spec = small_spec(base_scenario=base, base=None)
    plan = expand_sweep(load_sweep(spec))
    data = plan.scenario_dict(plan.n_scenarios - 1)
    sc = load_scenario(data)
    assert sc.controller.name == "proposed"
    assert sc.controller.model_dump()["k1"] == 100.0  # Table 2
    assert sc.controller.nominal_sprung_mass == 500.0  # kept from the base
    assert sc.road.model_dump()["seed"] == plan.scenarios[-1].road_seed
    assert sc.name == f"small-{plan.scenarios[-1].scenario_id}"


def test_base_scenario_file_is_relative_to_the_sweep_file(tmp_path: Path) -> None:
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "base.toml").write_text(
        'name = "mine"\n[plant]\nsprung_mass = 480.0\n[controller]\nname = "passive"\n',
        encoding="utf-8",
    )
    (tmp_path / "sweeps").mkdir()
    path = tmp_path / "sweeps" / "s.toml"
    path.write_text(
        'name = "rel"\nbase = "../scenarios/base.toml"\n[grid]\n"road.amplitude" = [0.01, 0.02]\n',
        encoding="utf-8",
    )
    plan = expand_sweep(load_sweep(path))
    assert plan.n_scenarios == 2
    sc = load_scenario(plan.scenario_dict(1))
    assert sc.plant.sprung_mass == 480.0 and sc.road.model_dump()["amplitude"] == 0.02
    assert plan.scenarios[0].road_seed is None  # a sine road has no seed


def test_explicit_road_seed_is_kept_and_other_distributions() -> None:
    spec = small_spec(
        grid={"road.seed": [3, 4]},
        random={"samples": 3, "method": "random", "plant.sprung_mass": {"normal": [550.0, 10.0]},
                "road.road_class": {"choice": ["A", "C"]}, "sensors.seed": {"integers": [1, 2]}},
    )  # fmt: skip
    plan = expand_sweep(load_sweep(spec))
    assert plan.n_scenarios == 6
    assert [s.road_seed for s in plan.scenarios] == [3, 3, 3, 4, 4, 4]
    for s in plan.scenarios:
        assert s.values["road.road_class"] in ("A", "C")
        assert s.values["sensors.seed"] in (1, 2)
        assert 500.0 < s.values["plant.sprung_mass"] < 600.0


def error_of(spec: dict[str, Any]) -> str:
    with pytest.raises(SweepError) as exc:
        expand_sweep(load_sweep(spec))
    return str(exc.value)


def test_sweep_file_is_validated_like_a_scenario(tmp_path: Path) -> None:
    msg = error_of(small_spec(chunksize=4))
    assert "chunksize" in msg and "unknown field" in msg
    msg = error_of(small_spec(chunk_size=0))
    assert "chunk_size = 0" in msg and "greater than or equal to 1" in msg
    bad = small_spec()
    bad["random"]["road.speed"] = {"uniform": [30.0, 10.0]}
    msg = error_of(bad)
    assert "random.road.speed" in msg and "lo < hi" in msg
    bad = small_spec()
    bad["grid"]["plant.sprung_mas"] = [500.0]
    msg = error_of(bad)
    assert "'plant.sprung_mas' is not a scenario field" in msg
    assert "did you mean 'plant.sprung_mass'" in msg
    bad = small_spec()
    bad["fixed"]["controller.ppf.rho_zero"] = 0.1
    assert "'controller.ppf.rho_zero' is not a scenario field" in error_of(bad)
    bad = small_spec()
    bad["grid"]["plant"] = {"sprung_mass": [500.0]}  # an unquoted dotted key in TOML
    assert "must be quoted" in error_of(bad)
    bad = small_spec()
    bad["fixed"]["road.speed"] = 20.0
    bad["random"]["road.speed"] = {"uniform": [10.0, 30.0]}
    assert "'road.speed' is in both [fixed] and [random]" in error_of(bad)
    assert "paper:nonsense" in error_of(small_spec(base="paper:nonsense"))
    bad = small_spec()
    bad["random"]["sample"] = 3  # a misspelt own field, not a scenario field
    assert "sample = 3: unknown field (did you mean 'samples'?" in error_of(bad)
    # a file: its path names the source; an unreadable base is reported
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\nseed = -1\n', encoding="utf-8")
    with pytest.raises(SweepError, match=r"bad\.toml: seed = -1"):
        load_sweep(path)
    path.write_text('name = "x"\nbase = "missing.toml"\n', encoding="utf-8")
    with pytest.raises(SweepError, match="missing.toml: no such scenario file"):
        expand_sweep(load_sweep(path))


def test_invalid_expanded_scenarios_are_reported_before_running(tmp_path: Path) -> None:
    spec = small_spec()
    spec["grid"]["plant.sprung_mass"] = [500.0, -5.0]
    with pytest.raises(SweepError) as exc:
        run_sweep(load_sweep(spec), tmp_path / "out")
    msg = str(exc.value)
    assert "4 of 8 expanded scenarios are invalid" in msg
    assert "plant.sprung_mass = -5.0" in msg and "greater than 0" in msg
    assert "scenario " in msg and "controller='passive'" in msg
    assert not (tmp_path / "out").exists()
    spec = small_spec()
    spec["fixed"]["controller.k1"] = 50.0  # passive has no k1
    assert "controller.k1" in error_of(spec) and "unknown field" in error_of(spec)


def test_check_scenario_field() -> None:
    for ok in ("plant.sprung_mass", "road.road_class", "road.seed", "controller.k1",
               "controller.ppf.rho_0", "controller.network.learning_rate",
               "disturbances.body.amplitude", "simulation.duration", "road"):  # fmt: skip
        assert check_scenario_field(ok) == ok
    for bad in ("plant.sprung_mass.x", "plant.", "nothing", "controller.ppf.rho"):
        with pytest.raises(ValueError):
            check_scenario_field(bad)


# -- the batch runner ------------------------------------------------------------------------


def test_results_table_columns_and_files(tmp_path: Path) -> None:
    out = tmp_path / "run"
    df = run_sweep(load_sweep(small_spec()), out, workers=2, progress=False)
    assert len(df) == 8 and (out / "results.parquet").exists()
    assert sorted(p.name for p in (out / "chunks").iterdir()) == [
        f"chunk-{k:06d}.arrow" for k in range(3)
    ]
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["scenario_ids"] == df["scenario_id"].tolist()
    assert df["scenario_index"].tolist() == list(range(8))
    for col in ("scenario_id", "controller.name", "plant.sprung_mass", "road.speed", "road_seed",
                "road.road_class", "full.rms_acc_weighted",
                "steady.rms_acc_weighted", "full.max_abs_rsd", "steady.max_abs_rtf",
                "status", "failed", "error", "stop_time_s", "runtime_s"):  # fmt: skip
        assert col in df.columns, col
    assert df["failed"].dtype == bool and not df["failed"].any()
    assert (df["status"] == "ok").all() and (df["error"] == "").all()
    assert np.isfinite(df["steady.rms_acc_weighted"]).all()
    assert (df["stop_time_s"] == 0.5).all()
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), df)


def test_one_column_per_fact_with_its_dtype_and_every_field_that_made_the_row(
    tmp_path: Path,
) -> None:
    import pyarrow.parquet as pq

    from pneumatic_suspension import __version__
    from pneumatic_suspension.sweeps import load_results, results_metadata, tidy

    path = tmp_path / "small.toml"
    spec = small_spec()
    # one scenario refused before it starts: its flags and counts have no value
    spec["grid"]["initial_state.z_s"] = [0.05, 0.06]
    tomli_w = pytest.importorskip("tomli_w")
    path.write_text(tomli_w.dumps(spec), encoding="utf-8")
    out = tmp_path / "run"
    df = run_sweep(path, out, workers=2, progress=False)
    assert len(df) == 16
    # the controller given by name is the one column controller.name
    assert "controller" not in df and df["controller.name"].tolist()[:8] == ["passive"] * 8
    assert list(df.columns).count("controller.name") == 1
    # the fixed fields are columns too: a row says everything that produced it
    for key, value in SHORT.items():
        assert (df[key] == value).all() and df[key].dtype == "float64", key
    assert (df["disturbances.mass_variation"] == '{"type":"zero"}').all()
    assert df["road"].iloc[0] == json.dumps(spec["fixed"]["road"], sort_keys=True,
                                            separators=(",", ":"))  # fmt: skip
    # true dtypes: flags nullable booleans, counts nullable integers
    assert df["full.rsd_within_limit"].dtype == "boolean"
    assert df["steady.rtf_within_limit"].dtype == "boolean"
    assert df["full.n_samples"].dtype == "Int64" and df["road_seed"].dtype == "Int64"
    assert df["failed"].dtype == bool and df["initial_state.z_s"].dtype == "float64"
    refused = df["status"] == "rejected"
    assert refused.sum() == 4 and df.loc[refused, "full.rsd_within_limit"].isna().all()
    assert df.loc[refused, "full.n_samples"].isna().all()
    ok = df[~df["failed"]]
    assert (ok["full.n_samples"] == 501).all() and (ok["steady.n_samples"] == 301).all()
    assert ok["full.rsd_within_limit"].tolist() == (ok["full.max_abs_rsd"] < 1.0).tolist()
    # the file reads back the same in pandas and in polars, with the same types
    pd.testing.assert_frame_equal(load_results(out), df)
    pl = pytest.importorskip("polars")
    frame = pl.read_parquet(out / "results.parquet")
    assert frame.columns == list(df.columns)
    assert frame.schema["full.rsd_within_limit"] == pl.Boolean
    assert frame.schema["full.n_samples"] == pl.Int64
    assert frame.schema["failed"] == pl.Boolean
    assert frame["full.n_samples"].null_count() == 4
    assert frame["full.rms_acc"].to_list()[1] == df["full.rms_acc"].iloc[1]
    # the schema metadata carries the sweep file and the package version
    meta = results_metadata(out)
    assert meta["sweep"] == path.read_text(encoding="utf-8") and meta["version"] == __version__
    assert meta["spec_hash"] == json.loads((out / "sweep.json").read_text())["spec_hash"]
    assert load_scenario({**tomllib.loads(meta["base_scenario"])}).name == "paper"
    assert pq.read_schema(out / "results.parquet").metadata[b"pneumatic_suspension.version"]
    # the long view: one row per scenario x window x metric
    long = load_results(out, tidy=True)
    pd.testing.assert_frame_equal(long, tidy(df))
    n_metrics = len(sweeps.metric_columns())
    assert len(long) == 16 * n_metrics
    assert list(long.columns[-3:]) == ["window", "metric", "value"]
    assert set(long["window"]) == {"full", "steady"} and long["value"].dtype == "float64"
    row = long[(long["scenario_id"] == df["scenario_id"].iloc[1]) & (long["window"] == "steady")
               & (long["metric"] == "rms_acc_weighted")]  # fmt: skip
    assert row["value"].tolist() == [df["steady.rms_acc_weighted"].iloc[1]]
    assert row["controller.name"].tolist() == [df["controller.name"].iloc[1]]
    flags = long[(long["metric"] == "rsd_within_limit") & (long["window"] == "full")]
    assert flags["value"].tolist()[:2] == [float(v) for v in df["full.rsd_within_limit"][:2]]
    with pytest.raises(SweepError, match="no such file"):
        load_results(tmp_path / "nothing")


def test_a_sweep_synthesises_each_road_once_and_a_cold_cache_gives_the_same_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from pneumatic_suspension import roads

    grid = {"controller": ["passive", "proposed"], "plant.sprung_mass": [500.0, 550.0],
            "road.road_class": ["A", "C"]}  # fmt: skip
    spec = load_sweep(small_spec(grid=grid))  # 16 scenarios on 2 roads
    made: list[tuple[object, ...]] = []
    synthesise = roads.ISO8608Road._synthesise

    def counted(road: roads.ISO8608Road) -> tuple[np.ndarray, float]:
        made.append(road.profile_key())
        return synthesise(road)

    monkeypatch.setattr(roads.ISO8608Road, "_synthesise", counted)
    roads.PROFILE_CACHE.clear()
    cold = run_sweep(spec, tmp_path / "cold", workers=2, progress=False)
    assert len(made) == 2 and len(set(made)) == 2
    warm = run_sweep(spec, tmp_path / "warm", workers=2, progress=False)
    assert len(made) == 2  # every road from the cache
    pd.testing.assert_frame_equal(without_runtime(cold), without_runtime(warm))
    assert cold.groupby("road.road_class")["road_seed"].nunique().tolist() == [1, 1]


def test_chunk_tables_built_from_the_rows_are_the_pandas_ones(tmp_path: Path) -> None:
    """After the first chunk (through pandas: the definition of the column types) the
    chunk tables are built straight from the rows: the same table, metadata included,
    for runs that finished, stopped or were refused."""
    import pyarrow as pa

    from pneumatic_suspension.sweeps import store

    spec = small_spec(chunk_size=3)
    spec["grid"]["initial_state.z_s"] = [0.05, 0.06]  # 0.06 m: refused (outside the PPF)
    plan = expand_sweep(load_sweep(spec))
    tasks = [(s.scenario_id, plan.scenario_dict(i)) for i, s in enumerate(plan.scenarios)]
    rows = sweep_mod.run_chunk(tasks)
    assert {r["status"] for r in rows} == {"ok", "rejected"}
    tables = store._ChunkTables(plan)
    for k in range(plan.n_chunks):
        idx = list(plan.chunk(k))
        chunk_rows = [rows[i] for i in idx]
        table = tables.build(idx, chunk_rows)
        reference = pa.Table.from_pandas(store._frame(plan, idx, chunk_rows), preserve_index=False)
        assert table.equals(reference, check_metadata=True), k
        assert store._arrow_table(tables.schema, store._records(plan, idx, chunk_rows))
    # a value of another type than the first chunk's: through pandas again
    odd = [{**chunk_rows[0], "stop_time_s": "0.5"}, *chunk_rows[1:]]
    assert store._arrow_table(tables.schema, store._records(plan, idx, odd)) is None
    # results.parquet from the tables in memory is the one from the chunk files
    out = tmp_path / "run"
    df = run_sweep(load_sweep(spec), out, workers=2, progress=False)
    meta = store._metadata(load_sweep(spec), plan, None)
    pd.testing.assert_frame_equal(store._combine(out, plan, meta, {}), df)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), df)


def test_resume_upgrades_chunks_of_the_earlier_layout_and_format(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Chunks of an earlier version, Parquet files instead of Arrow IPC, are resumed:
    one in the current layout, one written with float flags and counts, no fixed
    columns and a ``controller`` column beside ``controller.name``, both read back in
    the current layout without running again; a chunk recomputed over a Parquet file
    replaces it."""
    spec = load_sweep(small_spec())
    out = tmp_path / "run"
    df = run_sweep(spec, out, workers=2, progress=False)
    chunks = out / "chunks"
    old = pd.read_feather(chunks / "chunk-000000.arrow")
    old = old.drop(columns=[*SHORT, "road", "disturbances.mass_variation"])
    old.insert(2, "controller", old["controller.name"])
    for column in sweeps.metric_columns():
        old[column] = old[column].astype("float64")
    old.to_parquet(chunks / "chunk-000000.parquet", index=False)
    pd.read_feather(chunks / "chunk-000001.arrow").to_parquet(
        chunks / "chunk-000001.parquet", index=False
    )
    for k in (0, 1):
        (chunks / f"chunk-{k:06d}.arrow").unlink()
    (out / "results.parquet").unlink()
    calls: list[Any] = []
    real = sweep_mod.run_chunk
    monkeypatch.setattr(sweep_mod, "run_chunk", lambda *a: calls.append(a) or real(*a))
    again = run_sweep(spec, out, workers=1, progress=False)
    assert calls == []  # every chunk was on disk
    pd.testing.assert_frame_equal(again, df)
    # a Parquet chunk that does not hold its ids is recomputed, as an Arrow file
    broken = pd.read_parquet(chunks / "chunk-000001.parquet").iloc[:1]
    broken.to_parquet(chunks / "chunk-000001.parquet", index=False)
    (out / "results.parquet").unlink()
    third = run_sweep(spec, out, workers=1, progress=False)
    ids = [s.scenario_id for s in expand_sweep(spec).scenarios]
    assert sorted(sid for tasks, *_ in calls for sid, _ in tasks) == sorted(ids[3:6])  # chunk 1
    assert sorted(p.name for p in chunks.iterdir()) == [
        "chunk-000000.parquet",
        "chunk-000001.arrow",
        "chunk-000002.arrow",
    ]
    pd.testing.assert_frame_equal(without_runtime(third), without_runtime(df))


def test_same_table_on_1_and_2_workers_and_on_dask(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    spec = load_sweep(small_spec())
    one = run_sweep(spec, tmp_path / "one", workers=1, progress=False)
    two = run_sweep(spec, tmp_path / "two", workers=2, progress=False)
    pd.testing.assert_frame_equal(without_runtime(one), without_runtime(two))
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:  # fmt: skip
        dask = run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address,
                         progress=False)  # fmt: skip
    pd.testing.assert_frame_equal(without_runtime(one), without_runtime(dask))
    for name in ("one", "dask"):
        manifest = json.loads((tmp_path / name / "sweep.json").read_text())
        assert manifest["spec_hash"] == expand_sweep(spec).spec_hash


class Stop(Exception):
    pass


def test_resume_after_an_interruption(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = load_sweep(small_spec(chunk_size=2))  # 4 chunks
    out = tmp_path / "run"
    calls: list[list[str]] = []
    real = sweep_mod.run_chunk

    def counting(tasks: Any, *rest: Any) -> Any:
        calls.append([sid for sid, _ in tasks])
        return real(tasks, *rest)

    monkeypatch.setattr(sweep_mod, "run_chunk", counting)

    def stop_after_two(p: SweepProgress) -> None:
        if p.chunks_done == 2:
            raise Stop

    ids = [s.scenario_id for s in expand_sweep(spec).scenarios]
    with pytest.raises(Stop):
        run_sweep(spec, out, workers=1, progress=stop_after_two)
    ran = [sid for c in calls for sid in c]  # one task per scenario; more may have started
    assert ran[:4] == ids[:4] and not (out / "results.parquet").exists()
    written = sorted((out / "chunks").glob("chunk-*.arrow"))
    assert len(written) == 2
    mtimes = {p.name: p.stat().st_mtime_ns for p in written}

    calls.clear()
    df = run_sweep(spec, out, workers=2, progress=False)
    assert sorted(sid for c in calls for sid in c) == sorted(ids[4:])  # the missing chunks
    assert {p.name: p.stat().st_mtime_ns for p in written} == mtimes
    assert df["scenario_id"].tolist() == ids  # every scenario once, in order

    # a lost chunk is recomputed, alone
    (out / "chunks" / "chunk-000001.arrow").unlink()
    calls.clear()
    again = run_sweep(spec, out, workers=1, progress=False)
    assert [sid for c in calls for sid in c] == ids[2:4]
    pd.testing.assert_frame_equal(without_runtime(again), without_runtime(df))

    # the whole table once more from the same dir: nothing runs
    calls.clear()
    run_sweep(spec, out, workers=2, progress=False)
    assert calls == []
    reference = run_sweep(spec, tmp_path / "fresh", workers=1, progress=False)
    pd.testing.assert_frame_equal(without_runtime(reference), without_runtime(df))


def test_a_different_spec_in_the_same_dir_needs_force(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run_sweep(load_sweep(small_spec()), out, workers=1, progress=False)
    other = load_sweep(small_spec(seed=7))
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep(other, out, workers=1, progress=False)
    df = run_sweep(other, out, workers=1, progress=False, force=True)
    ids = [s.scenario_id for s in expand_sweep(other).scenarios]
    assert df["scenario_id"].tolist() == ids
    assert json.loads((out / "sweep.json").read_text())["scenario_ids"] == ids


def test_a_failing_scenario_is_a_row(tmp_path: Path) -> None:
    # z_s(0) = 0.06 m is outside the paper's funnel (rho_0 = 0.058 m); a 0.3 m, 5 Hz road
    # collapses the air spring mid-run
    big_road = {"type": "sine", "amplitude": 0.3, "frequency": 5.0}
    spec = small_spec(
        grid={"initial_state.z_s": [0.05, 0.06],
              "road": [big_road, {"type": "sine", "amplitude": 0.005, "frequency": 1.0}]},
        random=None, chunk_size=1,
    )  # fmt: skip
    spec["fixed"].pop("road")
    df = run_sweep(load_sweep(spec), tmp_path / "run", workers=2, progress=False)
    assert df["failed"].tolist() == [True, False, True, True]
    assert df["road"].tolist()[0] == json.dumps(big_road, sort_keys=True, separators=(",", ":"))
    stopped = df.iloc[0]
    assert stopped["status"] == "volume"
    assert stopped["error"].startswith("simulation stopped at t = ")
    assert 0.0 < stopped["stop_time_s"] < 0.5
    assert stopped["full.n_samples"] > 0  # the metrics of the part that ran are kept
    for i in (2, 3):
        bad = df.iloc[i]
        assert bad["status"] == "rejected"
        assert "outside the prescribed performance funnel" in bad["error"]
        assert math.isnan(bad["full.rms_acc"])
    assert df.iloc[1]["status"] == "ok" and df.iloc[1]["error"] == ""


# -- analysis, tuning, commands -------------------------------------------------------------


def test_plot_sweep_writes_summary_and_plots(tmp_path: Path) -> None:
    spec = small_spec(grid={"controller": ["passive", "proposed"],
                            "plant.sprung_mass": [500.0, 550.0], "road.road_class": ["A", "C"]},
                      random=None, chunk_size=8)  # fmt: skip
    out = tmp_path / "run"
    run_sweep(load_sweep(spec), out, workers=2, progress=False)
    plain = {"summary.md", "boxplots.png", "heatmap_rms_acc_weighted.png"}
    assert set(plot_sweep(out, reference=None)) == plain
    written = plot_sweep(out)  # with passive in the sweep: also the table relative to it
    assert set(written) == plain | {
        "relative_to_passive.md", "relative_to_passive.csv", "relative_to_passive.json",
        "heatmap_ratio_to_passive.png", "ratio_to_passive.png",
    }  # fmt: skip
    for path in written.values():
        assert path.stat().st_size > 0
    text = (out / "summary.md").read_text()
    assert "| passive | 4 |" in text and "| proposed | 4 |" in text
    assert "PPF violations" in text
    assert "## Relative to `passive` on the same load, road and speed" in text


def tiny_tune(tmp_path: Path) -> Path:
    path = tmp_path / "tune.toml"
    path.write_text(
        """
name = "tiny"
seed = 3
[sweep]
base = "paper:proposed"
[sweep.grid]
"plant.sprung_mass" = [500.0, 550.0]
[sweep.fixed]
"disturbances.mass_variation" = {type = "zero"}
"road" = {type = "iso8608", road_class = "A"}
"simulation.duration" = 0.5
"simulation.dt" = 1.0e-3
[parameters]
"controller.k1" = [50.0, 150.0]
"controller.network.n_nodes" = {bounds = [5, 25], integer = true}
[cost]
metric = "full.rms_acc_weighted"
aggregate = "max"
[constraints]
"full.max_abs_u" = 1.0e6
[optimizer]
maxiter = 1
popsize = 2
""",
        encoding="utf-8",
    )
    return path


def test_tune_writes_a_valid_scenario(tmp_path: Path) -> None:
    out = tmp_path / "tune"
    report = run_tune(tiny_tune(tmp_path), out, workers=2, progress=False)
    sc = load_scenario(out / "best_scenario.toml")
    data = sc.controller.model_dump()
    assert 50.0 <= data["k1"] <= 150.0
    assert data["network"]["n_nodes"] == report["best_parameters"]["controller.network.n_nodes"]
    assert isinstance(report["best_parameters"]["controller.network.n_nodes"], int)
    saved = json.loads((out / "tuning.json").read_text())
    assert saved["best_cost"] == min(h["cost"] for h in saved["history"])
    assert saved["constraints_met"] is True
    assert saved["n_evaluations"] == len(saved["history"]) >= 4
    assert saved["best_parameters"]["controller.k1"] == data["k1"]


def test_tune_file_is_validated(tmp_path: Path) -> None:
    path = tiny_tune(tmp_path)
    text = path.read_text()
    path.write_text(text.replace('metric = "full.rms_acc_weighted"', 'metric = "full.rms"'))
    with pytest.raises(SweepError, match="'full.rms' is not a metric"):
        load_tune(path)
    path.write_text(text.replace('"controller.k1" = [50.0, 150.0]', '"controller.k1" = [9, 1]'))
    with pytest.raises(SweepError, match="needs lo < hi"):
        load_tune(path)
    # a bound outside the field's own range is refused up front, naming both
    path.write_text(text.replace('"controller.k1" = [50.0, 150.0]', '"controller.k1" = [-5, 1]'))
    with pytest.raises(SweepError, match=r"parameters\.controller\.k1 = \[-5, 1\].*0 < k1"):
        load_tune(path)
    path.write_text(text.replace("[optimizer]\n", '[optimizer]\nstrategy = "best9bin"\n'))
    with pytest.raises(SweepError, match="optimizer.strategy = 'best9bin'.*'best1bin'"):
        load_tune(path)


def test_shipped_sweep_files() -> None:
    spec = load_sweep(ROOT / "examples" / "sweeps" / "robustness.toml")
    plan = expand_sweep(spec)
    assert plan.n_scenarios >= 200
    values = pd.DataFrame([s.values for s in plan.scenarios])
    assert set(values["controller"]) == {"passive", "backstepping", "eso_backstepping",
                                         "proposed"}  # fmt: skip
    assert values["plant.sprung_mass"].min() == 450.0 and values["plant.sprung_mass"].max() == 650.0
    assert set(values["road.road_class"]) == {"A", "B", "C"}
    assert values["road.speed"].between(10.0, 30.0).all()
    sc = load_scenario(plan.scenario_dict(0))
    assert sc.disturbances.mass_variation.type == "zero"
    assert sc.simulation.duration == 10.0
    tune = load_tune(ROOT / "examples" / "sweeps" / "tune.toml")
    assert expand_sweep(tune.sweep).n_scenarios <= 8


def test_cli_sweep_and_plot_sweep(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cli = pytest.importorskip("pneumatic_suspension.cli")
    path = tmp_path / "small.toml"
    import tomli_w

    path.write_text(tomli_w.dumps(small_spec()), encoding="utf-8")
    out = tmp_path / "run"
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    captured = capsys.readouterr()
    assert "8 scenarios (0 failed)" in captured.out
    # progress on stderr (not a terminal here: one line per chunk written, the last 8/8)
    progress = captured.err.splitlines()
    assert progress[0] == f"running sweep {small_spec()['name']} -> {out} ..."
    n_chunks = -(-8 // small_spec().get("chunk_size", 16))
    assert progress[1:] and all(ln.startswith("chunk ") for ln in progress[1:])
    assert progress[-1].startswith(f"chunk {n_chunks}/{n_chunks}: 8/8 scenarios (")
    assert len(pd.read_parquet(out / "results.parquet")) == 8
    assert cli.main(["plot-sweep", str(out)]) == 0
    assert (out / "summary.md").exists()
    # a different sweep into the same folder: a clean error, exit code 2
    path.write_text(tomli_w.dumps(small_spec(seed=5)), encoding="utf-8")
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 2
    assert "error: " in capsys.readouterr().err
    assert cli.main(["sweep", str(path), "--out", str(out), "--force"]) == 0
    path.write_text('name = "x"\n[grid]\n"plant.mass" = [1.0]\n', encoding="utf-8")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "error: " in err and "plant.mass" in err and "Traceback" not in err
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "0"]) == 2


def test_blas_runs_on_one_thread_during_a_sweep_and_is_restored_after(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    threadpoolctl = pytest.importorskip("threadpoolctl")
    import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS as well)

    def blas_threads() -> set[int]:
        return {pool["num_threads"] for pool in threadpoolctl.threadpool_info()
                if pool["user_api"] == "blas"}  # fmt: skip

    seen: list[set[int]] = []

    def recording_run(*args: Any, **kwargs: Any) -> Any:
        seen.append(blas_threads())
        return real_run(*args, **kwargs)

    real_run = sweep_mod.run_scenario
    monkeypatch.setattr(sweep_mod, "run_scenario", recording_run)
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        assert blas_threads() == {2}
        spec = load_sweep(small_spec(random=None))
        df = run_sweep(spec, tmp_path / "r", workers=2, progress=False)
        assert blas_threads() == {2}  # the caller's setting, back
    assert len(seen) == len(df) == 4
    assert all(threads == {1} for threads in seen)


def test_no_dask_import_without_a_scheduler(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from pneumatic_suspension.sweeps import load_sweep, run_sweep\n"
        f"spec = load_sweep({small_spec(random=None, grid={})!r})\n"
        f"run_sweep(spec, {str(tmp_path / 'r')!r}, workers=2, progress=False)\n"
        "assert 'distributed' not in sys.modules and 'dask' not in sys.modules\n"
    )
    import subprocess
    import sys

    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=120)


def test_ctrl_c_and_kill_9_midway_then_resume_gives_every_scenario_once(tmp_path: Path) -> None:
    """The real signals, on the command line: Ctrl-C (SIGINT) stops a sweep at once with
    exit code 130 and no traceback, SIGKILL leaves no partial chunk, and rerunning the
    same command recomputes no finished chunk and ends with every scenario exactly once."""
    import signal
    import subprocess
    import sys
    import time

    sweep_file = tmp_path / "long.toml"
    sweep_file.write_text(
        'name = "long"\nbase = "paper:passive"\nchunk_size = 1\n'
        '[grid]\n"plant.sprung_mass" = [450.0, 500.0, 550.0, 600.0, 650.0, 700.0]\n'
        '[fixed]\n"simulation.duration" = 400.0\n"simulation.dt" = 1.0e-4\n'
        '"simulation.record_every" = 0\n',  # about 1 s of compute per scenario
        encoding="utf-8",
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pneumatic_suspension.cli", "sweep", str(sweep_file),
           "--out", str(out), "--workers", "2"]  # fmt: skip

    def chunks() -> dict[str, int]:
        return {p.name: p.stat().st_mtime_ns for p in (out / "chunks").glob("*.arrow")}

    def start_and_signal(sig: int, more_than: int) -> tuple[subprocess.Popen[str], float]:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120.0
        while (out / "chunks").is_dir() is False or len(chunks()) <= more_than:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr
            time.sleep(0.02)
        proc.send_signal(sig)
        return proc, time.monotonic()

    proc, sent = start_and_signal(signal.SIGINT, 0)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert time.monotonic() - sent < 5.0  # the running 1 s scenarios are aborted, not awaited
    first = chunks()
    assert 1 <= len(first) < 6

    proc, _ = start_and_signal(signal.SIGKILL, len(first))
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    second = chunks()
    assert all(second[name] == first[name] for name in first)  # not rewritten

    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    # no partial file: a write the kill cut short (a hidden temporary) is removed
    assert sorted(p.name for p in (out / "chunks").iterdir()) == sorted(chunks())
    assert all(chunks()[name] == mtime for name, mtime in second.items())  # resumed
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 6 and table["scenario_id"].is_unique and not table["failed"].any()
    assert sorted(table["plant.sprung_mass"]) == [450.0, 500.0, 550.0, 600.0, 650.0, 700.0]
