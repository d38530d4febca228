"""``frequency-response`` on the half and the full car: from the whole road, one track or
one wheel to the body's heave, pitch and roll accelerations, simulated (stepped sines on
the nonlinear car) and linearised (python-control). A symmetric input rolls the
symmetric car by nothing, in both; the simulated passive full car agrees with the
linearised one within a few per cent where the car is linear; a bad input is named."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pneumatic_suspension as ps
from pneumatic_suspension.frequency_response import frequency_response, road_input

ROOT = Path(__file__).resolve().parents[1]
FREQUENCIES = (1.0, 3.0, 10.0)


def car(model: str, **vehicle: Any) -> ps.Scenario:
    road = {"type": "iso8608", "road_class": "C", "speed": 15.0}
    return ps.load_scenario({"vehicle": {"model": model, **vehicle}, "road": road})


def test_the_inputs_resolve_on_each_vehicle() -> None:
    full = car("full_car")
    v = full.vehicle
    delay = v.wheelbase / 15.0  # the scenario road's speed
    left = road_input(full, "track:left")
    assert left.wheel_delays == {"FL": 0.0, "RL": pytest.approx(delay, rel=1e-12)}
    assert road_input(full, "road").wheel_delays == {"FL": 0.0, "FR": 0.0,
                                                     "RL": pytest.approx(delay),
                                                     "RR": pytest.approx(delay)}  # fmt: skip
    assert road_input(full, "wheel:RR").wheel_delays == {"RR": 0.0}
    assert road_input(full, "track:right", speed=30.0).speed == 30.0
    flat = full.model_copy(update={"road": ps.load_scenario({}).road.model_copy()})
    no_speed = road_input(flat.model_copy(update={"road": type(flat.road)()}), "road")
    assert no_speed.speed == 20.0 and "20 m/s" in no_speed.note
    with pytest.raises(ValueError, match=r"--input wheel:XX: not an input of the full_car; "
                       r"valid: road, track:left, track:right, wheel:FL, wheel:FR"):  # fmt: skip
        road_input(full, "wheel:XX")
    with pytest.raises(ValueError, match=r"--input track:left: the half_car's wheels are all "
                       r"on one track .*valid: road, wheel:front, wheel:rear"):  # fmt: skip
        road_input(car("half_car"), "track:left")
    with pytest.raises(ValueError, match="its only input is 'road'"):
        road_input(ps.paper_scenario("passive"), "wheel:FL")


def test_a_symmetric_road_gives_no_roll_and_one_track_agrees_with_the_linear_car() -> None:
    """The passenger car, passive, 1 mm stepped sines at 1, 3 and 10 Hz. Both tracks the
    same (``road``): the simulated roll is zero to the bit and the linearised one to
    1e-9 of the pitch; the left track alone: every simulated body motion within 1 % of
    the linearised car (the passive loop: measured 8e-5 at most), and the study
    agrees (no mismatch line)."""
    pytest.importorskip("control")
    sc = car("full_car")
    both = frequency_response(sc, frequencies=FREQUENCIES, amplitude=1e-3, input="road")
    (system,) = both.systems
    assert [o for o, _, _ in both.transmissibilities] == ["heave_ddot", "pitch_ddot", "roll_ddot"]
    roll = system.measured.response("roll_ddot")
    pitch = system.measured.response("pitch_ddot")
    assert np.all(roll == 0.0) and np.all(np.abs(pitch) > 1.0)
    assert system.linear is not None
    lin = system.linear.response(np.array(FREQUENCIES))
    assert np.max(np.abs(lin["roll_ddot"])) <= 1e-9 * np.max(np.abs(lin["pitch_ddot"]))
    assert both.problems() == []  # the unexcited roll is no mismatch
    left = frequency_response(sc, frequencies=FREQUENCIES, amplitude=1e-3, input="track:left")
    assert left.problems() == [] and left.input == "track:left"
    (system,) = left.systems
    assert system.linear is not None and system.linear.wheels is not None
    assert set(system.linear.wheels) == {"FL", "RL"}
    by_output: dict[str, list[float]] = {}
    for d in system.discrepancies:
        by_output.setdefault(d.output, []).append(d.relative)
    assert set(by_output) == {"heave_ddot", "pitch_ddot", "roll_ddot"}
    for o, rel in by_output.items():
        assert len(rel) == len(FREQUENCIES) and max(rel) < 0.01, (o, rel)
    # one track rolls the car as much as it heaves it (|roll''| / |heave''| ~ 1 / (t/2))
    sim_roll = system.measured.response("roll_ddot")
    assert np.all(np.abs(sim_roll) > 0.1 * np.abs(system.measured.response("heave_ddot")))


def test_one_wheel_on_the_half_car_through_the_command(tmp_path: Path) -> None:
    """``--input wheel:rear`` on the half car: the command runs, writes the body's
    responses (heave and pitch, no roll) and agrees with the linearised car."""
    pytest.importorskip("control")
    scenario = tmp_path / "half.toml"
    scenario.write_text('[vehicle]\nmodel = "half_car"\n[road]\ntype = "zero"\n')
    out = tmp_path / "fr"
    r = subprocess.run(
        [sys.executable, "-m", "pneumatic_suspension.cli", "frequency-response", str(scenario),
         "--out", str(out), "--input", "wheel:rear", "--frequencies", "1.5", "8",
         "--amplitude", "1e-3", "--points", "50"],
        capture_output=True, text=True, cwd=ROOT, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["input"] == "wheel:rear" and summary["agree"]
    assert summary["outputs"] == ["heave_ddot", "pitch_ddot"]
    assert summary["systems"]["passive"]["max_discrepancy"] < 0.01
    header = (out / "frequency_response.csv").read_text().splitlines()[0]
    assert "passive_pitch_ddot_mag" in header and "roll" not in header
    assert math.isfinite(summary["systems"]["passive"]["slowest_decay_rate"])
    bad = subprocess.run(
        [sys.executable, "-m", "pneumatic_suspension.cli", "frequency-response", str(scenario),
         "--out", str(tmp_path / "bad"), "--input", "track:left"],
        capture_output=True, text=True, cwd=ROOT, timeout=600,
    )  # fmt: skip
    assert bad.returncode != 0 and "--input track:left" in bad.stderr


def test_the_help_names_every_cars_wheels(capsys: pytest.CaptureFixture[str]) -> None:
    from pneumatic_suspension import cli
    from pneumatic_suspension.vehicles.interface import VehicleModel

    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["frequency-response", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--input WHERE" in text and "'track:left' or 'track:right'" in text
    for name, cls in VehicleModel.registry.items():
        if len(cls.corners) > 1:
            assert f"the {name}'s {', '.join(cls.corners)}" in text
