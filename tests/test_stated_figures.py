"""Every figure the README and the commands' ``--help`` state is the one the code produces:
controller and run counts, ranges, the files a command writes, limits.

The help texts that count things compute them (``robustness --help`` from the shipped sweep
files, ``sweep --help`` from the sweep store); these tests hold the wording to the code, and
the files a ``--help`` names to the files the command writes.
"""

from __future__ import annotations

import re
import tomllib
import typing
from pathlib import Path
from typing import Any

import pytest

from pneumatic_suspension import cli, metric_registry
from pneumatic_suspension.commands.sweep import describe_sweep, robustness_sweep_path
from pneumatic_suspension.controllers.interface import ControllerConfig
from pneumatic_suspension.experiments.paper_figures import FIGURES
from pneumatic_suspension.paper_preset import PAPER_CONTROLLERS
from pneumatic_suspension.roads import ISO8608Road
from pneumatic_suspension.sweeps import load_sweep
from pneumatic_suspension.weighting import WK_PARAMETERS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def help_text(capsys: pytest.CaptureFixture[str], *command: str) -> str:
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args([*command, "--help"])
    text = capsys.readouterr().out
    return " ".join(text.split())  # argparse's line breaks undone


# -- robustness: its controllers, grid and run counts, from the shipped sweep files ---------
@pytest.mark.parametrize("realistic", [False, True], ids=["robustness", "robustness_real"])
def test_robustness_help_states_what_the_sweep_files_run(
    capsys: pytest.CaptureFixture[str], realistic: bool
) -> None:
    spec = load_sweep(robustness_sweep_path(realistic))
    text = help_text(capsys, "robustness")
    described = " ".join(describe_sweep(spec).split())
    assert described in text
    controllers = spec.grid["controller"]
    assert f"{len(controllers)} controllers ({', '.join(controllers)})" in described
    runs = re.search(r"(\d+) runs of (\d+(?:\.\d+)?) s$", described)
    assert runs is not None
    assert int(runs.group(1)) == spec.n_scenarios()
    assert float(runs.group(2)) == spec.fixed.get(
        "simulation.duration", spec.base_dict()["simulation"]["duration"]
    )
    masses = spec.grid["plant.sprung_mass"]
    assert f"{len(masses)} constant sprung masses {min(masses):g}-{max(masses):g} kg" in described
    classes = spec.grid["road.road_class"]
    assert f"{len(classes)} ISO 8608 classes {classes[0]}-{classes[-1]}" in described


@pytest.mark.parametrize("realistic", [False, True], ids=["robustness", "robustness_real"])
def test_the_sweep_files_own_comments_count_what_they_run(realistic: bool) -> None:
    path = robustness_sweep_path(realistic)
    spec = load_sweep(path)
    comment = " ".join(
        ln.lstrip("# ").strip() for ln in path.read_text().splitlines() if ln.startswith("#")
    )
    stated = re.search(r"(\d+) controllers x (\d+) masses x (\d+) classes.*?= (\d+) runs", comment)
    assert stated is not None, comment
    n_controllers, n_masses, n_classes, n_runs = map(int, stated.groups())
    assert n_controllers == len(spec.grid["controller"])
    assert n_masses == len(spec.grid["plant.sprung_mass"])
    assert n_classes == len(spec.grid["road.road_class"])
    assert n_runs == spec.n_scenarios()


# -- the files each command's --help names are the files it writes --------------------------
SWEEP = """\
name = "tiny"
base = "paper:passive"
seed = 3
chunk_size = 1
[grid]
"controller" = ["passive", "skyhook"]
[fixed]
"road" = { type = "iso8608", road_class = "A", speed = 20.0 }
"disturbances.mass_variation" = { type = "zero" }
"simulation.duration" = 0.3
"simulation.dt" = 5e-4
"metrics.steady_start" = 0.1
"""

TUNE = """\
name = "tiny-tune"
seed = 1
[sweep]
name = "tiny-tune-eval"
base = "paper:skyhook"
[sweep.fixed]
"disturbances.mass_variation" = { type = "zero" }
"simulation.duration" = 0.2
"simulation.dt" = 5e-4
"metrics.steady_start" = 0.1
[parameters]
"controller.c_sky" = [1000.0, 3000.0]
[optimizer]
maxiter = 1
popsize = 1
"""


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, set[str]]:
    """What each command wrote (file names, relative to its folder, chunks as a glob)."""
    root = tmp_path_factory.mktemp("stated")
    (root / "tiny.toml").write_text(SWEEP, encoding="utf-8")
    # varying one field besides the controller (lines), then two (heat maps)
    one = SWEEP.replace("[fixed]", '"road.speed" = [10.0, 20.0]\n[fixed]')
    (root / "one.toml").write_text(one, encoding="utf-8")
    two = one.replace("[fixed]", '"plant.sprung_mass" = [500.0, 550.0]\n[fixed]')
    (root / "two.toml").write_text(two, encoding="utf-8")
    (root / "tune.toml").write_text(TUNE, encoding="utf-8")
    scenario = root / "short.toml"
    scenario.write_text(
        'base = "paper:proposed"\n[simulation]\nduration = 0.3\ndt = 5e-4\n'
        "[metrics]\nsteady_start = 0.1\n",
        encoding="utf-8",
    )
    full_car = root / "full_car.toml"
    full_car.write_text(
        '[vehicle]\nmodel = "full_car"\n[road]\ntype = "iso8608"\n'
        "[simulation]\nduration = 0.1\ndt = 5e-4\n"
        "[metrics]\nsteady_start = 0.05\n",
        encoding="utf-8",
    )
    runs: dict[str, list[list[Any]]] = {
        "simulate": [
            ["simulate", full_car, "--out", root / "simulate_full_car", "--report"],
            ["simulate", scenario, "--out", root / "simulate"],
            ["simulate", scenario, "--out", root / "simulate_report", "--report"],
            ["simulate", scenario, "--out", root / "simulate_csv", "--csv"],
        ],
        "sweep": [
            ["sweep", root / "tiny.toml", "--out", root / "sweep", "--report"],
            ["sweep", root / "one.toml", "--out", root / "sweep_one", "--report"],
            ["sweep", root / "two.toml", "--out", root / "sweep_two", "--report"],
        ],
        "reproduce": [["reproduce", "--out", root / "reproduce", "--duration", "0.3"]],
        "tune": [["tune", root / "tune.toml", "--out", root / "tune"]],
    }
    written: dict[str, set[str]] = {}
    for name, argvs in runs.items():
        files: set[str] = set()
        for argv in argvs:
            assert cli.main([str(a) for a in argv]) == 0, argv
            out = Path(argv[argv.index("--out") + 1])
            for path in out.rglob("*"):
                rel = path.relative_to(out).as_posix()
                if path.is_file() and not path.name.startswith("."):
                    files.add(re.sub(r"chunk-\d+\.", "*.", rel))  # chunks/chunk-000000.arrow
        written[name] = files
    written["plot-sweep"] = written["sweep"]
    return written


@pytest.mark.parametrize("name", ["simulate", "sweep", "plot-sweep", "reproduce", "tune"])
def test_the_files_a_help_names_are_the_files_the_command_writes(
    outputs: dict[str, set[str]], capsys: pytest.CaptureFixture[str], name: str
) -> None:
    text = help_text(capsys, name)
    named = set(re.findall(r"DIR/([A-Za-z0-9_*./-]*[A-Za-z0-9_*])", text))
    assert named, text
    assert named <= outputs[name], f"{name} --help names {sorted(named - outputs[name])}"


def test_simulate_by_default_writes_what_its_help_says(
    outputs: dict[str, set[str]], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    text = help_text(capsys, "simulate")
    assert "Figures are drawn only when asked: --report adds" in text
    default = tmp_path / "default"
    scenario = tmp_path / "s.toml"
    scenario.write_text('base = "paper:passive"\n[simulation]\nduration = 0.1\n', "utf-8")
    assert cli.main(["simulate", str(scenario), "--out", str(default)]) == 0
    assert {p.name for p in default.iterdir()} == {
        "timeseries.parquet", "metrics.json", "scenario.toml"
    }  # fmt: skip


# -- the README ------------------------------------------------------------------------------
def test_the_readme_names_every_built_in_controller() -> None:
    # the README's words for each controller (the paper's four, the baselines, the last one)
    words = {
        "passive": "passive", "traditional backstepping": "backstepping",
        "ESO backstepping": "eso_backstepping", "the proposed adaptive-NN": "proposed",
        "skyhook": "skyhook", "groundhook": "groundhook", "hybrid": "hybrid",
        "LQR with a Kalman filter": "lqr", "a preview MPC on OSQP": "mpc",
        "`saturation_aware`": "saturation_aware", "`modal_skyhook`": "modal_skyhook",
        "`full_lqr`": "full_lqr",
    }  # fmt: skip
    words["a learned policy (`learned`"] = "learned"
    listed = README.split("## What is in it", 1)[1].split("### ", 1)[0]
    assert all(w in listed for w in words), [w for w in words if w not in listed]
    built_in = {
        n for n, c in ControllerConfig.registry.items()
        if c.__module__.startswith("pneumatic_suspension.")
    }  # fmt: skip
    assert set(words.values()) == built_in


def test_the_readme_figures_are_the_codes() -> None:
    # the paper's study: its four controllers and Figures 3-13
    assert len(PAPER_CONTROLLERS) == 4 and "the four controllers" in README
    numbers = sorted(int(re.match(r"fig(\d+)_", stem).group(1)) for stem, _ in FIGURES)  # type: ignore[union-attr]
    assert numbers == list(range(3, 14)) and README.count("Figures 3-13") == 2
    # ISO 8608 classes A-H, a road of 2 km by default
    classes = typing.get_args(ISO8608Road.model_fields["road_class"].annotation)
    assert (classes[0], classes[-1], len(classes)) == ("A", "H", 8)
    assert "ISO 8608 classes A-H" in README
    assert ISO8608Road.model_fields["length"].default == 2000.0 and "2 km by default" in README
    # the metric windows' limits
    assert metric_registry.MIN_WINDOW_SAMPLES == 2 and "fewer than 2 recorded samples" in README
    assert metric_registry.MIN_WINDOW_DURATION == 2.5 and "shorter than 2.5 s" in README
    assert WK_PARAMETERS["f1"] == 0.4 and "0.4 Hz" in README
    # Python 3.11+
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["requires-python"] == ">=3.11" and "Python 3.11+" in README


def test_the_readme_names_the_files_simulate_writes(outputs: dict[str, set[str]]) -> None:
    sentence = README.split("`simulate` writes", 1)[1].split("\n\n", 1)[0]
    named = set(re.findall(r"`([a-z_]+\.[a-z]+)`", sentence))
    assert {"timeseries.parquet", "timeseries.csv", "metrics.json", "scenario.toml",
            "report.html"} <= named  # fmt: skip
    assert named <= outputs["simulate"], sorted(named - outputs["simulate"])
