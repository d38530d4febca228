"""Tests of the disturbance specifications (pneumatic_suspension.disturbances)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel, ValidationError

from pneumatic_suspension._signals import CONSTANT, SINE, TABLE, ZERO, evaluate
from pneumatic_suspension.disturbances import (
    ConstantDisturbance,
    Disturbance,
    NoDisturbance,
    SeriesDisturbance,
    SineDisturbance,
)

TIMES = np.array([0.0, 0.01, 0.25, 0.5, 1.3, 4.0])


def test_zero() -> None:
    sig = NoDisturbance().build(2.0, 1e-3)
    assert sig.kind == ZERO
    v, d = evaluate(sig, TIMES)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(d, 0.0)


def test_constant() -> None:
    sig = ConstantDisturbance(value=-3.5).build(2.0, 1e-3)
    assert sig.kind == CONSTANT
    v, d = evaluate(sig, TIMES)
    np.testing.assert_array_equal(v, -3.5)
    np.testing.assert_array_equal(d, 0.0)
    with pytest.raises(ValidationError) as exc:
        ConstantDisturbance.model_validate({})
    assert exc.value.errors()[0]["loc"] == ("value",)
    with pytest.raises(ValidationError):
        ConstantDisturbance(value=float("inf"))


def test_sine() -> None:
    dist = SineDisturbance(amplitude=2.0, frequency=1.5, phase=0.4, offset=-1.0)
    sig = dist.build(5.0, 1e-3)
    assert sig.kind == SINE
    v, d = evaluate(sig, TIMES)
    w = 2 * np.pi * 1.5
    np.testing.assert_allclose(v, -1.0 + 2.0 * np.sin(w * TIMES + 0.4), rtol=0, atol=1e-14)
    np.testing.assert_allclose(d, 2.0 * w * np.cos(w * TIMES + 0.4), rtol=0, atol=1e-13)


def test_sine_defaults_and_invalid() -> None:
    v, _ = evaluate(SineDisturbance(amplitude=1.0, frequency=1.0).build(1.0, 1e-3), [0.25])
    assert v[0] == pytest.approx(1.0)
    for kwargs, loc in [
        ({"amplitude": 1.0, "frequency": 0.0}, "frequency"),
        ({"amplitude": 1.0, "frequency": -2.0}, "frequency"),
        ({"amplitude": float("nan"), "frequency": 1.0}, "amplitude"),
    ]:
        with pytest.raises(ValidationError) as exc:
            SineDisturbance.model_validate(kwargs)
        assert [e["loc"] for e in exc.value.errors()] == [(loc,)]


def test_series_from_arrays() -> None:
    t = np.linspace(0.0, 3.0, 301)
    series = SeriesDisturbance.from_arrays(t, 50.0 * np.cos(np.pi * t))
    dt = 2e-3
    sig = series.build(4.0, dt)
    assert sig.kind == TABLE and sig.t0 == 0.0 and sig.dt == dt / 2
    # the table ends one point past the data, not at the end of the 4 s run
    assert sig.table.shape[0] == round(3.0 / (dt / 2)) + 2
    grid = np.arange(round(4.0 / (dt / 2)) + 1) * dt / 2  # every RK4 stage time of the run
    value, rate = evaluate(sig, grid)
    inside = grid <= 3.0
    np.testing.assert_allclose(
        value[inside], 50.0 * np.cos(np.pi * grid[inside]), rtol=0, atol=1e-5
    )
    np.testing.assert_allclose(
        rate[inside], -50.0 * np.pi * np.sin(np.pi * grid[inside]), rtol=0, atol=1e-3
    )
    # held after the end: value at t = 3 (cos(3 pi) = -1), derivative 0
    np.testing.assert_allclose(value[~inside], -50.0, atol=1e-9)
    np.testing.assert_array_equal(rate[grid > 3.0 + dt], 0.0)


def test_series_linear_data_exact() -> None:
    series = SeriesDisturbance(t=(0.0, 1.0, 2.5, 4.0), values=(1.0, 3.0, 6.0, 9.0))
    tab = series.build(4.0, 0.1).table
    grid = np.arange(tab.shape[0]) * 0.05
    inside = grid <= 4.0
    np.testing.assert_allclose(tab[inside, 0], 1.0 + 2.0 * grid[inside], atol=1e-12)
    np.testing.assert_allclose(tab[inside, 1], 2.0, atol=1e-12)


def test_series_csv(tmp_path: Path) -> None:
    t = np.linspace(0.0, 2.0, 41)
    lines = ["t,value"] + [f"{a:.17g},{b:.17g}" for a, b in zip(t, 3.0 * t**2, strict=True)]
    p = tmp_path / "d.csv"
    p.write_text("\n".join(lines) + "\n")
    tab = SeriesDisturbance(path=p).build(2.0, 1e-2).table
    grid = np.arange(tab.shape[0]) * 5e-3
    inside = grid <= 2.0
    np.testing.assert_allclose(tab[inside, 0], 3.0 * grid[inside] ** 2, atol=1e-12)
    np.testing.assert_allclose(tab[inside, 1], 6.0 * grid[inside], atol=1e-10)
    # same data in memory gives the same table
    mem = SeriesDisturbance.from_arrays(t, 3.0 * t**2).build(2.0, 1e-2).table
    np.testing.assert_allclose(mem, tab, rtol=0, atol=1e-15)


def test_series_csv_custom_columns(tmp_path: Path) -> None:
    p = tmp_path / "c.csv"
    p.write_text("time,dp\n0,0\n1,10\n2,20\n3,30\n")
    series = SeriesDisturbance(path=p, time_column="time", value_column="dp")
    t, v = series.load()
    np.testing.assert_array_equal(t, [0, 1, 2, 3])
    np.testing.assert_array_equal(v, [0, 10, 20, 30])
    with pytest.raises(ValueError, match=r"c\.csv.*column 'value' not found"):
        SeriesDisturbance(path=p, time_column="time")


def test_series_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"missing\.csv.*not found"):
        SeriesDisturbance(path=tmp_path / "missing.csv")
    p = tmp_path / "bad.csv"
    p.write_text("t,value\n0,0\n1,1\n0.5,2\n3,3\n")
    with pytest.raises(ValueError, match=r"bad\.csv.*'t' must be strictly increasing.*row 3"):
        SeriesDisturbance(path=p)
    with pytest.raises(ValueError, match=r"'t' must be strictly increasing.*index 2"):
        SeriesDisturbance(t=(0, 1, 1, 2), values=(0, 0, 0, 0))
    with pytest.raises(ValueError, match=r"at least 4 rows"):
        SeriesDisturbance(t=(0, 1, 2), values=(0, 0, 0))
    with pytest.raises(ValidationError) as exc:
        SeriesDisturbance(t=(0, 1, 2, 3), values=(0, float("nan"), 0, 0))
    assert exc.value.errors()[0]["loc"] == ("values", 1)
    with pytest.raises(ValueError, match=r"give either 'path'"):
        SeriesDisturbance(t=(0, 1, 2, 3))
    with pytest.raises(ValueError, match=r"not both"):
        SeriesDisturbance(path=p, t=(0, 1, 2, 3), values=(0, 0, 0, 0))


def test_build_validates_run() -> None:
    with pytest.raises(ValueError, match="dt"):
        ConstantDisturbance(value=1.0).build(1.0, -1e-3)
    with pytest.raises(ValueError, match="duration"):
        SeriesDisturbance(t=(0, 1, 2, 3), values=(0, 0, 0, 0)).build(0.0, 1e-3)


def test_disturbance_union() -> None:
    class Scenario(BaseModel):
        body: Disturbance = NoDisturbance()
        pressure: Disturbance = NoDisturbance()

    sc = Scenario.model_validate(
        {
            "body": {"type": "sine", "amplitude": 0.5, "frequency": 1.0},
            "pressure": {"type": "series", "t": [0, 1, 2, 3], "values": [0, 1, 0, 1]},
        }
    )
    assert isinstance(sc.body, SineDisturbance)
    assert isinstance(sc.pressure, SeriesDisturbance)
    assert Scenario.model_validate_json(sc.model_dump_json()) == sc
    assert isinstance(
        Scenario.model_validate({"body": {"type": "constant", "value": 2}}).body,
        ConstantDisturbance,
    )
    with pytest.raises(ValidationError):
        Scenario.model_validate({"body": {"type": "ramp"}})
