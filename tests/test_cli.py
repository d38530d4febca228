"""Tests of the command line (pneumatic_suspension.cli and .commands)."""

from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w

from pneumatic_suspension import __version__, cli, controller_names, load_scenario
from pneumatic_suspension.comparison import COMPARE_FILES
from pneumatic_suspension.experiments import paper
from pneumatic_suspension.paper_preset import paper_preset
from pneumatic_suspension.scenario import Scenario, paper_scenario, set_dotted

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
SCRIPT = Path(sys.executable).parent / "pneumatic-suspension"
REQUIRED_COLUMNS = ("t", "z_s", "z_s_dot", "z_u", "z_u_dot", "p_as", "z_r", "z_s_ddot", "u",
                    "F_t", "RSD", "RTF")  # fmt: skip
SHORT = {"simulation.duration": 0.4, "simulation.dt": 5.0e-4, "metrics.steady_start": 0.2}


def write_scenario(path: Path, updates: dict[str, Any] | None = None) -> Path:
    """The paper's set-up (proposed controller), short, with dotted ``updates``."""
    data = paper_preset("proposed")
    for key, value in {**SHORT, **(updates or {})}.items():
        set_dotted(data, key, value)
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def run(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def strict_json(path: Path) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"{path}: invalid JSON constant {name}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def csv_header(path: Path) -> list[str]:
    with path.open(encoding="utf-8") as f:
        return f.readline().strip().split(",")


def read_series(out: Path) -> tuple[list[str], np.ndarray]:
    """The columns and the data (one row per sample) of ``out/timeseries.parquet``."""
    import pyarrow.parquet as pq

    table = pq.read_table(out / "timeseries.parquet")
    return table.column_names, np.column_stack([c.to_numpy() for c in table.columns])


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    return write_scenario(tmp_path / "paper.toml")


# -- simulate ------------------------------------------------------------------------------
def test_simulate_writes_every_file(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code, stdout, err = run(capsys, "simulate", scenario_file, "--out", out, "--report")
    assert code == 0, err
    for name in ("timeseries.parquet", "metrics.json", "scenario.toml", "response.png",
                 "spectrum.png", "controller.png", "report.html"):  # fmt: skip
        assert (out / name).is_file(), name
    assert not (out / "timeseries.csv").exists()
    assert (out / "response.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header, data = read_series(out)
    assert set(REQUIRED_COLUMNS) <= set(header)
    assert {"e1", "ppf_lower", "ppf_upper", "xhat2", "W_norm"} <= set(header)
    assert data.shape == (801, len(header))
    assert data[-1, 0] == pytest.approx(0.4)

    doc = strict_json(out / "metrics.json")
    assert doc["scenario"] == "paper" and doc["controller"] == "proposed"
    assert doc["status"] == "ok" and doc["message"] == ""
    assert doc["stop_time"] == pytest.approx(0.4)
    assert set(doc["metrics"]) == {"full", "steady"}
    assert doc["metrics"]["steady"]["window_start"] == pytest.approx(0.2)
    full = doc["metrics"]["full"]
    assert full["rms_acc"] == pytest.approx(doc["online_metrics"]["full"]["rms_acc"], rel=1e-9)
    assert isinstance(full["rsd_within_limit"], bool)
    assert "rms_acc" in stdout and "max |RSD|" in stdout and "max |RTF|" in stdout
    assert "ok" in stdout and str(out / "metrics.json") in stdout
    assert str(out / "report.html") in stdout
    # a 0.4 s run: both windows are shorter than one period of the weightings' 0.4 Hz
    # band limit, and say so (their numbers are still written)
    # (on a cold cache the first run also says what it compiles: those lines are left out)
    lines = [ln for ln in err.splitlines() if not ln.startswith(("compiling ", "compiled "))]
    assert lines == ["running paper ..."] + [
        f"warning: window {w} spans {s:g} s, less than one period (2.5 s) of the weightings' "
        "lowest band limit (0.4 Hz): its rms_acc_weighted, rms_acc_wk and vdv do not "
        "represent that band"
        for w, s in (("full", 0.4), ("steady", 0.2))
    ]


def test_simulate_writes_the_series_metrics_and_scenario_only_by_default(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, text = tmp_path / "run", tmp_path / "csv"
    code, stdout, err = run(capsys, "simulate", scenario_file, "--out", out)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json", "scenario.toml", "timeseries.parquet"
    ]  # fmt: skip
    header, data = read_series(out)
    # --csv: the same numbers as text (10 significant digits), instead of the Parquet file
    code, _, err = run(capsys, "simulate", scenario_file, "--out", text, "--csv", "--no-plots")
    assert code == 0, err
    assert sorted(p.name for p in text.iterdir()) == [
        "metrics.json", "scenario.toml", "timeseries.csv"
    ]  # fmt: skip
    assert csv_header(text / "timeseries.csv") == header
    np.testing.assert_allclose(
        np.loadtxt(text / "timeseries.csv", delimiter=",", skiprows=1), data, rtol=1e-9, atol=0
    )
    assert (out / "metrics.json").read_text() == (text / "metrics.json").read_text()
    # the Parquet file carries the run's scenario and status
    import pyarrow.parquet as pq

    meta = pq.read_schema(out / "timeseries.parquet").metadata
    assert meta[b"pneumatic_suspension.status"] == b"ok"
    toml_text = meta[b"pneumatic_suspension.scenario_toml"].decode()
    assert toml_text == (out / "scenario.toml").read_text()


def test_scenario_toml_round_trip_repeats_the_run(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    assert run(capsys, "simulate", scenario_file, "--out", first, "--no-plots")[0] == 0
    saved = first / "scenario.toml"
    # every default filled in
    assert load_scenario(saved).to_dict() == tomllib.loads(saved.read_text(encoding="utf-8"))
    assert run(capsys, "simulate", saved, "--out", second, "--no-plots")[0] == 0
    (names, data), (names2, data2) = read_series(first), read_series(second)
    assert names == names2 and np.array_equal(data, data2)
    assert saved.read_text() == (second / "scenario.toml").read_text()
    assert not (first / "response.png").exists()


def test_overrides(scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code, _, err = run(
        capsys, "simulate", scenario_file, "--out", out, "--controller", "eso_backstepping",
        "--duration", "0.3", "--dt", "1e-4", "--record-every", "5", "--no-plots",
    )  # fmt: skip
    assert code == 0, err
    doc = strict_json(out / "metrics.json")
    assert doc["controller"] == "eso_backstepping"
    saved = load_scenario(out / "scenario.toml")
    assert saved.controller.name == "eso_backstepping"
    assert (saved.simulation.duration, saved.simulation.dt) == (0.3, 1e-4)
    assert saved.simulation.record_every == 5
    header, data = read_series(out)
    assert "W_norm" not in header and "xhat2" in header
    t = data[:, 0]
    assert t.size == 601 and t[1] == pytest.approx(5e-4)


def test_record_every_zero_writes_online_metrics_only(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code, stdout, err = run(
        capsys, "simulate", scenario_file, "--out", out, "--record-every", "0", "--report"
    )
    assert code == 0, err
    doc = strict_json(out / "metrics.json")
    assert doc["metrics"] == {"full": None, "steady": None}  # no signals: no offline metrics
    assert doc["online_metrics"]["full"]["rms_acc"] > 0.0
    assert "metrics[steady] not computed from the recorded signals" in err
    assert not (out / "response.png").exists()
    assert "no plots" in err and "rms_acc" in stdout


# -- user mistakes: exit 2, a message naming the field, no traceback, nothing written ---------
BAD_FIELDS = [
    ({"plant.sprung_mass": -5}, ["plant.sprung_mass", "-5", "greater than 0"]),
    ({"simulation.dt": 0}, ["simulation.dt", "= 0", "greater than 0"]),
    ({"simulation.duration": "long"}, ["simulation.duration", "'long'", "valid number"]),
    ({"simulation.dtt": 1e-4}, ["simulation.dtt", "unknown field"]),
    ({"plant.sprung_mas": 550.0}, ["plant.sprung_mas"]),
    ({"controller.ppf.kappa_upper": 0}, ["controller.ppf.kappa_upper", "greater than 0"]),
    ({"controller.name": "fuzzy"}, ["'fuzzy'", "not a known controller", "proposed"]),
    ({"initial_state.z_s": 0.2}, ["e1(0) = 0.2", "outside the prescribed performance funnel"]),
]


@pytest.mark.parametrize(("updates", "expected"), BAD_FIELDS, ids=lambda v: str(v)[:40])
def test_bad_scenario_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    updates: dict[str, Any],
    expected: list[str],
) -> None:
    path = write_scenario(tmp_path / "bad.toml", updates)
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "simulate", path, "--out", out)
    assert code == 2
    err = err.removeprefix("running paper ...\n")  # an error found in the run's set-up
    assert err.startswith("error: ")
    for text in expected:
        assert text in err
    assert "Traceback" not in err and stdout == ""
    assert not out.exists()
    # validate reports the same problem
    code, stdout, err2 = run(capsys, "validate", path)
    assert code == 2 and err2 == err and stdout == ""


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        # the option as written, what is wrong, its valid range and the field it sets
        (
            ["--dt", "0"],
            [
                "error: --dt 0: Input should be greater than 0 (valid: 0 < --dt < "
                "0.0025; RK4 step (s)",
                "sets simulation.dt)",
            ],
        ),
        (["--dt", "0.01"], ["error: --dt 0.01: Input should be less than 0.0025"]),
        (
            ["--duration", "-1"],
            [
                "error: --duration -1: Input should be greater than 0 "
                "(valid: 0 < --duration <= 36000; simulated time (s)"
            ],
        ),
        (
            ["--record-every", "-1"],
            [
                "error: --record-every -1: Input should be greater than "
                "or equal to 0 (valid: 0 <= --record-every <= 1000000"
            ],
        ),
        (
            ["--controller", "nope"],
            [
                "error: --controller nope: not a known controller; valid: ",
                "proposed",
                "--plugin FILE",
            ],
        ),
        # a window that starts at or after the end of the run: refused before the run
        (
            ["--window", "0.5", "0.6"],
            [
                "error: --window 0.5 0.6: starts at 0.5 s, not before "
                "the run ends (simulation.duration = 0.4 s in "
            ],
        ),
        (
            ["--duration", "0.2", "--window", "steady"],
            [
                "error: --window steady: starts at metrics.steady_start = 0.2 s, not before the "
                "run ends (--duration 0.2)"
            ],
        ),
    ],
)
def test_bad_override_exit_2(
    scenario_file: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    expected: list[str],
) -> None:
    out = tmp_path / "out"
    code, _, err = run(capsys, "simulate", scenario_file, "--out", out, *argv)
    assert code == 2
    for text in expected:
        assert text in err, err
    assert "simulation.dt" not in err.split("sets ")[0] and "Traceback" not in err
    assert "running" not in err and not out.exists()  # refused before the run


def test_a_check_across_fields_that_an_option_upsets_names_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_scenario(tmp_path / "sampled.toml", {"simulation.sample_period": 1e-3})
    code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "o", "--dt", "3e-4")
    assert code == 2 and not (tmp_path / "o").exists()
    assert err == (
        f"error: {path}: simulation: sample_period = 0.001 must be a whole multiple (>= 1) of "
        "dt = 0.0003 (with --dt 0.0003)\n"
    )


def test_a_steady_window_after_the_end_of_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    late = write_scenario(tmp_path / "late.toml", {"metrics.steady_start": 0.4})
    # asked for on the command line: refused before the run, naming the option and field
    code, _, err = run(capsys, "simulate", late, "--out", out, "--window", "steady")
    assert code == 2 and not out.exists()
    assert err == (
        "error: --window steady: starts at metrics.steady_start = 0.4 s, not before the run "
        f"ends (simulation.duration = 0.4 s in {late}); valid: a window starting before 0.4 s\n"
    )
    # the scenario's own steady window (always computed, not asked for): said before the
    # run, once; the run goes on without steady metrics
    code, _, err = run(capsys, "simulate", late, "--out", out)
    warning = (
        f"warning: the steady window starts at metrics.steady_start = 0.4 s ({late}), not "
        f"before the run ends (simulation.duration = 0.4 s in {late}): it has no metrics "
        "(valid: metrics.steady_start < 0.4 s)"
    )
    assert code == 0 and err.splitlines()[:2] == [warning, "running paper ..."], err
    assert "metrics[steady]" not in err
    assert strict_json(out / "metrics.json")["metrics"]["steady"] is None
    code, stdout, err = run(capsys, "validate", late)
    assert code == 0 and err == warning + "\n" and stdout.startswith("ok: ")
    # a short run asked for: the warning names the option
    code, _, err = run(capsys, "simulate", late, "--out", tmp_path / "short", "--duration", "0.2")
    assert code == 0 and "not before the run ends (--duration 0.2)" in err
    # the scenario.toml a shortened run wrote runs again as it ran
    again = tmp_path / "again"
    code, _, err = run(capsys, "simulate", tmp_path / "short" / "scenario.toml", "--out", again)
    assert code == 0, err
    assert (again / "metrics.json").read_text() == (tmp_path / "short" / "metrics.json").read_text()


def test_missing_and_invalid_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code, _, err = run(capsys, "simulate", tmp_path / "nowhere.toml", "--out", out)
    assert code == 2 and "nowhere.toml: no such scenario file" in err
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nsprung_mass = = 5\n", encoding="utf-8")
    code, _, err = run(capsys, "simulate", bad, "--out", out)
    assert code == 2 and "bad.toml: not valid TOML" in err and "line 2" in err
    assert not out.exists()
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    code, _, err = run(capsys, "simulate", write_scenario(tmp_path / "ok.toml"), "--out", a_file)
    assert code == 2 and "not a directory" in err


def test_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "simulate")
    assert code == 2 and "required" in err
    code, _, err = run(capsys)
    assert code == 2 and "COMMAND" in err
    code, out, _ = run(capsys, "--version")
    assert code == 0 and __version__ in out


# -- runs that leave their valid region: exit 1, partial files ---------------------------------
def test_run_stopping_midway_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # A 10 V valve cannot pull the body into the shrinking funnel: e1 crosses it later.
    path = write_scenario(
        tmp_path / "sat.toml", {"actuator.voltage_limit": 10.0, "simulation.duration": 1.0}
    )
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "simulate", path, "--out", out, "--report")
    assert code == 1
    match = re.search(r"simulation stopped at t = ([0-9.]+) s: ppf", err)
    assert match, err
    t_stop = float(match.group(1))
    assert 0.0 < t_stop < 1.0
    assert "Traceback" not in err and "ppf" in stdout
    for name in ("timeseries.parquet", "metrics.json", "scenario.toml", "response.png",
                 "controller.png", "report.html"):  # fmt: skip
        assert (out / name).is_file(), name
    doc = strict_json(out / "metrics.json")
    assert doc["status"] == "ppf" and doc["stop_time"] == pytest.approx(t_stop)
    assert f"t = {match.group(1)} s" in doc["message"]
    assert doc["metrics"]["full"]["ppf_violated"] is True
    _, data = read_series(out)
    assert data[-1, 0] == pytest.approx(t_stop, abs=1e-9)  # the crossing sample is kept


# -- validate, controllers, show-scenario -----------------------------------------------------
def test_validate_ok(scenario_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "validate", scenario_file)
    assert (code, out, err) == (0, "ok: paper (controller proposed)\n", "")


def test_controllers(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "controllers")
    assert code == 0
    lines = out.splitlines()
    assert [ln.split()[0] for ln in lines] == sorted(controller_names())
    assert any(ln.startswith("proposed") and "PPF" in ln for ln in lines)


def test_show_scenario(scenario_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "show-scenario", "--paper", "eso_backstepping")
    assert code == 0
    assert load_scenario(tomllib.loads(out)) == paper_scenario("eso_backstepping")
    code, out, _ = run(capsys, "show-scenario", scenario_file)
    assert code == 0 and tomllib.loads(out) == load_scenario(scenario_file).to_dict()
    code, out, _ = run(capsys, "show-scenario")
    assert code == 0 and tomllib.loads(out) == Scenario().to_dict()
    code, _, err = run(capsys, "show-scenario", "--paper", "nope")
    assert code == 2 and "nope" in err


# -- reproduce (the study itself is another module's; here only the command) -----------------
def test_reproduce_calls_the_study(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[Path, float, float]] = []

    def fake(out_dir: Path, *, duration: float, dt: float, log: Any) -> dict[str, Any]:
        calls.append((out_dir, duration, dt))
        log("running passive (1/4) ...")  # progress goes to stderr, the table to stdout
        out_dir.mkdir(parents=True)
        (out_dir / "metrics.md").write_text("| controller | rms_acc |\n")
        return {}

    monkeypatch.setattr(paper, "reproduce", fake, raising=False)
    out = tmp_path / "paper"
    code, stdout, stderr = run(capsys, "reproduce", "--out", out, "--duration", "0.5")
    assert code == 0 and calls == [(out, 0.5, 1e-4)]
    assert "| controller | rms_acc |" in stdout and "running passive" not in stdout
    assert stderr.splitlines() == ["running passive (1/4) ..."]
    code, _, err = run(capsys, "reproduce", "--dt", "0")
    assert code == 2 and "greater than 0" in err


# -- the central error policy and the command registry -----------------------------------------
def fake_command(exc: BaseException) -> types.SimpleNamespace:
    def register(subparsers: Any) -> None:
        p = subparsers.add_parser("boom")

        def func(args: Any) -> int:
            raise exc

        p.set_defaults(func=func)

    return types.SimpleNamespace(register=register)


@pytest.mark.parametrize(
    ("exc", "code", "text"),
    [
        (ValueError("bad value\nsecond line"), 2, "error: bad value\nerror: second line\n"),
        (KeyboardInterrupt(), 130, "interrupted\n"),
    ],
)
def test_error_policy(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    exc: BaseException,
    code: int,
    text: str,
) -> None:
    monkeypatch.setattr(cli, "_command_modules", lambda: [fake_command(exc)])
    assert run(capsys, "boom") == (code, "", text)


def test_a_bug_propagates(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli, "_command_modules", lambda: [fake_command(ZeroDivisionError("x"))])
    with pytest.raises(ZeroDivisionError):
        cli.main(["boom"])


def test_missing_command_module_is_skipped(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("simulate", "not_written_yet"))
    assert {m.__name__ for m in cli._command_modules()} == {
        "pneumatic_suspension.commands.simulate"
    }
    # ... but a module that exists and fails to import is a bug
    sys.modules.pop("pneumatic_suspension.commands.broken_for_test", None)
    real_import = cli.importlib.import_module

    def fake_import(name: str) -> Any:
        if name.endswith(".broken_for_test"):
            raise ModuleNotFoundError("No module named 'not_installed'", name="not_installed")
        return real_import(name)

    monkeypatch.setattr(cli.importlib, "import_module", fake_import)
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("simulate", "broken_for_test"))
    with pytest.raises(ModuleNotFoundError):
        cli._command_modules()


# -- examples --------------------------------------------------------------------------------
def test_paper_example_is_the_paper_preset() -> None:
    assert load_scenario(EXAMPLES / "paper.toml") == paper_scenario("proposed")


@pytest.mark.parametrize("name", ["paper", "iso_c_highway", "bump"])
def test_examples_validate(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "validate", EXAMPLES / f"{name}.toml")
    assert code == 0, err
    assert out.startswith(f"ok: {name} ")


def test_example_highway(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = load_scenario(EXAMPLES / "iso_c_highway.toml")
    assert (sc.road.type, sc.road.road_class, sc.road.speed) == ("iso8608", "C", 25.0)
    assert sc.plant.sprung_mass == 600.0 and sc.disturbances.mass_variation.type == "zero"
    assert sc.actuator.voltage_limit == 10.0 and sc.controller.name == "proposed"
    code, _, err = run(
        capsys, "simulate", EXAMPLES / "iso_c_highway.toml", "--out", tmp_path / "o",
        "--duration", "1", "--dt", "5e-4", "--no-plots",
    )  # fmt: skip
    assert code == 0, err


# -- the installed console script ---------------------------------------------------------------
def script(*argv: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SCRIPT), *map(str, argv)], capture_output=True, text=True, timeout=120
    )


def test_console_script(scenario_file: Path, tmp_path: Path) -> None:
    assert SCRIPT.is_file(), f"console script not installed at {SCRIPT}"
    out = tmp_path / "run"
    proc = script("simulate", scenario_file, "--out", out, "--duration", "0.5", "--csv",
                  "--report")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (out / "timeseries.csv").is_file() and (out / "response.png").is_file()
    assert (out / "report.html").is_file() and not (out / "timeseries.parquet").exists()
    assert strict_json(out / "metrics.json")["stop_time"] == pytest.approx(0.5)
    # it ends without the interpreter's teardown (cli.run): everything printed is there
    assert proc.stdout.rstrip().endswith(str(out / "report.html")), proc.stdout

    bad = write_scenario(tmp_path / "bad.toml", {"plant.sprung_mass": -5})
    proc = script("simulate", bad, "--out", tmp_path / "bad_out")
    assert proc.returncode == 2
    assert "plant.sprung_mass = -5" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "bad_out").exists()


def test_console_script_bump_example(tmp_path: Path) -> None:
    # In a subprocess: the passive controller (see tests/conftest.py) may corrupt the heap.
    proc = script("simulate", EXAMPLES / "bump.toml", "--out", tmp_path / "o", "--duration", "1")
    assert proc.returncode == 0, proc.stderr
    assert strict_json(tmp_path / "o" / "metrics.json")["controller"] == "passive"


# -- extra windows and compare ----------------------------------------------------------------
def test_window_option_and_compare(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    code, _, _ = run(capsys, "simulate", scenario_file, "--out", a, "--controller", "passive",
                     "--window", "0.1", "0.3", "--no-plots")  # fmt: skip
    assert code == 0
    code, _, _ = run(capsys, "simulate", scenario_file, "--out", b, "--window", "0.1", "0.3",
                     "--no-plots")  # fmt: skip
    assert code == 0
    doc_a, doc_b = strict_json(a / "metrics.json"), strict_json(b / "metrics.json")
    win = doc_b["metrics"]["0.1-0.3"]
    assert win["window_start"] == pytest.approx(0.1) and win["window_end"] == pytest.approx(0.3)
    page = tmp_path / "page"
    code, out, _ = run(capsys, "compare", a, b, "--window", "0.1-0.3", "--out", page)
    assert code == 0
    base, prop = doc_a["metrics"]["0.1-0.3"]["rms_acc"], win["rms_acc"]
    row = next(line for line in out.splitlines() if line.startswith("| rms_acc |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[-1]) == pytest.approx(100 * (prop - base) / abs(base), rel=1e-3)
    assert "baseline a (passive)" in out
    assert sorted(p.name for p in page.iterdir()) == sorted(COMPARE_FILES)
    # two folders of the same name and controller are both shown (by path)
    twin = tmp_path / "x" / "a"
    shutil.copytree(a, twin)
    code, out, _ = run(capsys, "compare", a, b, twin, "--window", "0.1-0.3", "--no-page")
    header = out.splitlines()[2]
    assert code == 0 and "| a (passive) |" in header and f"| {twin} (passive) |" in header


def test_window_and_compare_errors(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "w"
    code, _, err = run(capsys, "simulate", scenario_file, "--out", out, "--window", "2", "1")
    assert code == 2 and "--window 2 1" in err and not out.exists()
    code, _, err = run(capsys, "compare", tmp_path / "nothing", "--out", tmp_path / "page")
    assert code == 2 and "metrics.json: no such file" in err and "Traceback" not in err
    assert not (tmp_path / "page").exists()


def test_ctrl_c_stops_a_long_simulate_at_once_and_writes_nothing(tmp_path: Path) -> None:
    import queue
    import signal
    import threading
    import time

    path = tmp_path / "long.toml"
    path.write_text(
        'name = "long"\n[simulation]\nduration = 10000.0\nrecord_every = 0\n'
        '[controller]\nname = "passive"\n',
        encoding="utf-8",
    )  # about 25 s of compute
    warm = script("simulate", path, "--out", tmp_path / "warm", "--duration", "0.01")
    assert warm.returncode == 0, warm.stderr  # compiled: the next start loads the cache
    out = tmp_path / "out"
    cmd = [str(SCRIPT), "simulate", str(path), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    assert proc.stderr is not None
    reader = threading.Thread(target=lambda: [lines.put(ln) for ln in proc.stderr], daemon=True)
    reader.start()
    try:  # the CLI says when the run is under way (imports done, scenario validated)
        first = lines.get(timeout=120.0)
    except queue.Empty:
        proc.kill()
        pytest.fail("simulate printed nothing within 120 s")
    assert first == "running long ...\n" and proc.poll() is None, first
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    proc.wait(timeout=60)
    reader.join(timeout=10)
    elapsed = time.monotonic() - sent
    err = "".join(lines.queue)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert elapsed < 5.0  # of the ~25 s the run would take
    assert not out.exists()  # nothing half-written


def test_record_signals_in_a_scenario_still_gives_the_series_columns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_scenario(tmp_path / "sel.toml", {"simulation.record_signals": ["W_norm"]})
    out = tmp_path / "out"
    code, _, err = run(capsys, "simulate", path, "--out", out, "--no-plots")
    assert code == 0, err
    header, _ = read_series(out)
    assert set(REQUIRED_COLUMNS) <= set(header) and "W_norm" in header
    assert "xhat2" not in header  # not chosen, not recorded
    bad = write_scenario(tmp_path / "bad.toml", {"simulation.record_signals": ["nope"]})
    code, _, err = run(capsys, "validate", bad)
    assert code == 2 and "'nope' not recorded" in err and "Traceback" not in err


def test_more_bad_inputs_get_one_clear_line_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    cases = [
        # the field, its value and its valid range with the unit
        ({"plant.sprung_mass": -5.0},
         "plant.sprung_mass = -5.0: Input should be greater than 0 (valid: 0 < sprung_mass "
         "<= 100000; mean sprung mass m_s (kg))"),
        # a union member's field: the path leaves the tag out
        ({"road": {"type": "iso8608", "road_class": "C", "speed": -20.0}},
         "road.speed = -20.0: Input should be greater than 0 (valid: 0 < speed <= 60;"),
        # a mass variation that takes the true sprung mass to or below 0
        ({"disturbances.mass_variation": {"type": "sine", "amplitude": 600.0, "frequency": 0.5},
          "simulation.duration": 2.0},
         "disturbances.mass_variation: the true sprung mass plant.sprung_mass + variation "
         "reaches -50 kg"),
    ]  # fmt: skip
    for i, (updates, expected) in enumerate(cases):
        path = write_scenario(tmp_path / f"bad{i}.toml", updates)
        code, _, err = run(capsys, "simulate", path, "--out", out)
        assert code == 2 and expected in err and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1, err
        assert not out.exists()
    # --out below a file: refused before the run
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    code, _, err = run(capsys, "simulate", write_scenario(tmp_path / "ok.toml"), "--out",
                       a_file / "run")  # fmt: skip
    assert code == 2 and f"cannot create it, {a_file} is not a directory" in err
    # a recording larger than half the memory: refused, with the record_every to use
    monkeypatch.setattr("os.sysconf", lambda name: 4096 if name == "SC_PAGE_SIZE" else 10)
    code, _, err = run(capsys, "simulate", write_scenario(tmp_path / "ok.toml"), "--out", out)
    assert code == 2 and "more than half of this machine's" in err and "record_every" in err
    assert not out.exists()


def test_api_bad_arguments_name_what_is_wrong() -> None:
    from pneumatic_suspension import simulate

    sc = paper_preset("passive")
    with pytest.raises(ValueError, match=r"initial_state: expected 5 values .* got 4"):
        simulate(sc, duration=0.01, initial_state=[0.0, 0.0, 0.0, 0.0])
    r = simulate(sc, duration=0.05)
    with pytest.raises(ValueError, match=r"its start must not be after its end"):
        r.metrics((0.04, 0.01))


# -- every command's --help shows an example --------------------------------------------------
def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_every_subcommand_help_has_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    """``COMMAND --help`` ends with ``Example:`` and a copy-pasteable command line of that
    command (its own line, not re-wrapped), for every registered subcommand."""
    commands = _subcommands()
    assert {"simulate", "reproduce", "sweep", "robustness", "tune"} <= set(commands)
    for name in commands:
        code, out, _ = run(capsys, name, "--help")
        assert code == 0, name
        lines = out.splitlines()
        heads = [i for i, line in enumerate(lines) if line in ("Example:", "Examples:")]
        assert heads, f"{name} --help has no Example: section"
        shown = lines[heads[-1] + 1 :]
        assert shown and all(ln.startswith("  pneumatic-suspension ") for ln in shown), name
        assert any(ln.split()[1] == name for ln in shown), f"{name}: the example runs {shown}"
        for line in shown:  # each example is a valid invocation (parsed, not run)
            args = cli.build_parser().parse_args(shlex.split(line)[1:])
            assert args.command == line.split()[1]
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "\nExamples:\n  pneumatic-suspension reproduce" in out


def test_a_command_documents_its_example() -> None:
    """A command's docstring gives its help, description and examples; one without an
    ``Example:`` section is refused when the parser is built."""
    from pneumatic_suspension.commands import add_commands, command

    def cmd_bare(args: argparse.Namespace) -> int:
        """the help line

        Only a description.
        """
        return 0

    def cmd_shown(args: argparse.Namespace) -> int:
        """the % help line

        The description.

        Example:
          pneumatic-suspension shown --fast \
            --twice
        """
        return 0

    sub = argparse.ArgumentParser().add_subparsers()
    with pytest.raises(ValueError, match=r"command bare: .*cmd_bare needs .* Example: section"):
        add_commands(sub, command("bare", lambda p: None)(cmd_bare))
    shown = command("shown", lambda p: None)(cmd_shown)
    assert (shown.help, shown.description) == ("the %% help line", "The description.")
    assert shown.examples == ("shown --fast --twice",)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["reproduce", "--dt", "0.01"], "error: --dt 0.01: Input should be less than 0.0025"),
        (["robustness", "--duration", "1e6"],
         "error: --duration 1e+06: Input should be less than or equal to 36000"),
    ],
)  # fmt: skip
def test_the_study_commands_name_their_options_in_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], expected: str
) -> None:
    out = tmp_path / "out"
    code, _, err = run(capsys, *argv, "--out", out)
    assert code == 2 and err.startswith(expected) and len(err.splitlines()) == 1, err
    assert not out.exists()
