"""Tests of the comfort/safety metrics and the comparison table."""

from __future__ import annotations

import math
import sys

import numpy as np
import pandas as pd
import pytest

from pneumatic_suspension.metrics import (
    METRIC_KEYS,
    BaselineNotFoundError,
    comparison_markdown,
    comparison_table,
    compute_metrics,
    settling_time,
    vdv,
)
from pneumatic_suspension.weighting import apply_weighting, paper_magnitude, wk_magnitude

TWO_PI = 2.0 * math.pi
FS = 1000.0


def _time(duration: float, fs: float = FS) -> np.ndarray:
    return np.arange(round(duration * fs)) / fs


def _metrics(t: np.ndarray, **overrides: object) -> dict[str, float]:
    zeros = np.zeros_like(t)
    kwargs: dict[str, object] = {
        "body_acceleration": zeros,
        "rsd": zeros,
        "rtf": zeros,
        "valve_voltage": zeros,
        "sprung_displacement": zeros,
    }
    kwargs.update(overrides)
    return compute_metrics(t, **kwargs)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- basic metrics


def test_keys() -> None:
    m = _metrics(_time(1.0))
    assert tuple(m) == METRIC_KEYS


def test_sine_rms_and_peak() -> None:
    amp, f0 = 2.5, 1.0
    t = _time(4.0)  # 4 whole periods, endpoint excluded
    a = amp * np.sin(TWO_PI * f0 * t)
    m = _metrics(t, body_acceleration=a)
    assert m["rms_acc"] == pytest.approx(amp / math.sqrt(2.0), rel=1e-6)
    assert m["peak_acc"] == pytest.approx(amp, rel=1e-12)  # sample at t = 0.25 s
    assert m["n_samples"] == t.size
    assert m["window_start"] == 0.0
    assert m["window_end"] == t[-1]


@pytest.mark.parametrize("f0", [1.0, 2.0, 5.0, 8.0])
def test_weighted_rms_of_sine(f0: float) -> None:
    amp = 1.5
    t = _time(20.0)
    a = amp * np.sin(TWO_PI * f0 * t)
    # skip the first 10 s (filter transients, slowest pole tau ~ 0.56 s); whole periods
    m = _metrics(t, body_acceleration=a, window=(10.0, 20.0 - 0.5 / FS))
    assert m["n_samples"] == 10_000
    f = np.array([f0])
    assert m["rms_acc_weighted"] == pytest.approx(
        paper_magnitude(f)[0] * amp / math.sqrt(2.0), rel=1e-3
    )
    assert m["rms_acc_wk"] == pytest.approx(wk_magnitude(f)[0] * amp / math.sqrt(2.0), rel=1e-3)
    # the unweighted one is exact
    assert m["rms_acc"] == pytest.approx(amp / math.sqrt(2.0), rel=1e-9)


def test_weighting_runs_over_whole_signal_before_window() -> None:
    # a pulse before the window still rings through the filter into the window
    t = _time(3.0)
    a = np.zeros_like(t)
    a[100] = 50.0
    m = _metrics(t, body_acceleration=a, window=(0.5, math.inf))
    assert m["rms_acc"] == 0.0 and m["peak_acc"] == 0.0
    aw_wk = apply_weighting(a, FS, "wk")[t >= 0.5]
    aw_p = apply_weighting(a, FS, "paper")[t >= 0.5]
    assert m["rms_acc_wk"] > 0.0
    assert m["rms_acc_wk"] == pytest.approx(math.sqrt(np.mean(aw_wk**2)), rel=1e-12)
    assert m["rms_acc_weighted"] == pytest.approx(math.sqrt(np.mean(aw_p**2)), rel=1e-12)
    assert m["vdv"] == pytest.approx(vdv(aw_wk, 1.0 / FS), rel=1e-12)


def test_vdv_closed_form() -> None:
    amp, f0, duration = 0.8, 3.0, 7.0
    fs = 600.0
    t = _time(duration, fs)  # 21 whole periods, 200 samples per period
    aw = amp * np.sin(TWO_PI * f0 * t)
    # mean of sin^4 over whole periods = 3/8 (exact for >= 5 samples per period)
    assert vdv(aw, 1.0 / fs) == pytest.approx((amp**4 * 3.0 / 8.0 * duration) ** 0.25, rel=1e-9)
    # constant signal: (c^4 T)^(1/4) = c T^(1/4)
    assert vdv(np.full(1000, -2.0), 0.002) == pytest.approx(2.0 * 2.0**0.25, rel=1e-12)
    with pytest.raises(ValueError, match="dt"):
        vdv(aw, 0.0)


def test_vdv_in_metrics_matches_weighted_signal() -> None:
    t = _time(5.0)
    a = 0.7 * np.sin(TWO_PI * 4.0 * t) + 0.2 * np.sin(TWO_PI * 11.0 * t)
    m = _metrics(t, body_acceleration=a, window=(1.0, 4.0))
    sel = (t >= 1.0) & (t <= 4.0)
    aw = apply_weighting(a, FS, "wk")[sel]
    assert m["vdv"] == pytest.approx((np.sum(aw**4) * (t[1] - t[0])) ** 0.25, rel=1e-12)


def test_safety_and_input_metrics() -> None:
    t = _time(2.0)
    rsd = 0.9 * np.sin(TWO_PI * t)
    rtf = np.where(t > 1.5, -1.2, 0.1)
    u = 3.0 * np.cos(TWO_PI * 2.0 * t)
    m = _metrics(t, rsd=rsd, rtf=rtf, valve_voltage=u)
    assert m["max_abs_rsd"] == pytest.approx(0.9, rel=1e-12)
    assert m["rsd_within_limit"] is True
    assert m["max_abs_rtf"] == pytest.approx(1.2)
    assert m["rtf_within_limit"] is False
    assert m["rms_u"] == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-9)
    assert m["max_abs_u"] == pytest.approx(3.0, rel=1e-12)
    # exactly 1 is NOT within the limit
    m1 = _metrics(t, rsd=np.where(t == 1.0, -1.0, 0.0))
    assert m1["max_abs_rsd"] == 1.0 and m1["rsd_within_limit"] is False
    # the window excludes the rtf violation
    m2 = _metrics(t, rtf=rtf, window=(0.0, 1.5))
    assert m2["max_abs_rtf"] == pytest.approx(0.1) and m2["rtf_within_limit"] is True


# --------------------------------------------------------------------------- settling time


def test_settling_exponential_decay() -> None:
    z0, tau, band = 0.01, 0.5, 0.0029
    t = _time(3.0)
    z = -z0 * np.exp(-t / tau)  # sign must not matter
    t_cross = tau * math.log(z0 / band)  # |z(t_cross)| == band
    m = _metrics(t, sprung_displacement=z)
    ts = m["settling_time"]
    assert t_cross <= ts < t_cross + 1.0 / FS + 1e-12
    k = int(np.flatnonzero(np.abs(z) > band)[-1])
    assert ts == t[k + 1]


def test_settling_last_violation_not_first_crossing() -> None:
    t = _time(2.0)
    z = np.zeros_like(t)
    z[200] = 0.01  # t = 0.2
    z[700] = -0.003  # t = 0.7 (just outside the band)
    m = _metrics(t, sprung_displacement=z)
    assert m["settling_time"] == t[701]
    # a custom band that contains the second excursion
    m = _metrics(t, sprung_displacement=z, settling_band=0.005)
    assert m["settling_time"] == t[201]
    # values exactly on the band are within it
    z2 = np.zeros_like(t)
    z2[:500] = 0.0029
    assert _metrics(t, sprung_displacement=z2)["settling_time"] == 0.0


def test_settling_never_and_always() -> None:
    t = _time(1.0)
    never = _metrics(t, sprung_displacement=np.full_like(t, 0.01))
    assert math.isnan(never["settling_time"])
    # only the last sample violates -> never settled
    z = np.zeros_like(t)
    z[-1] = 0.01
    assert math.isnan(_metrics(t, sprung_displacement=z)["settling_time"])
    # never violating -> first window sample time
    assert _metrics(t)["settling_time"] == 0.0
    assert _metrics(t, window=(0.2505, 0.8))["settling_time"] == t[251]


def test_settling_time_uses_window_only() -> None:
    t = _time(2.0)
    z = np.where(t < 0.6, 0.05, 0.0)
    assert _metrics(t, sprung_displacement=z)["settling_time"] == t[600]
    assert _metrics(t, sprung_displacement=z, window=(1.0, 2.0))["settling_time"] == 1.0
    assert math.isnan(settling_time(t[:10], z[:10], 0.0029))


# ---------------------------------------------------------------------------------- window


def test_window_selection_inclusive() -> None:
    t = _time(2.0)
    a = np.where((t >= 0.5) & (t <= 1.0), 1.0, 0.0)
    a[400] = 100.0  # outside
    a[1200] = -100.0  # outside
    m = _metrics(t, body_acceleration=a, window=(0.5, 1.0))
    assert m["window_start"] == 0.5 and m["window_end"] == 1.0
    assert m["n_samples"] == 501
    assert m["peak_acc"] == 1.0 and m["rms_acc"] == 1.0
    # window edges between samples
    m = _metrics(t, window=(0.4995, 1.0005))
    assert m["window_start"] == 0.5 and m["window_end"] == 1.0 and m["n_samples"] == 501
    # window beyond the record is clipped to it
    m = _metrics(t, window=(-5.0, 50.0))
    assert m["window_start"] == 0.0 and m["window_end"] == t[-1] and m["n_samples"] == t.size
    # single-sample window
    m = _metrics(t, window=(1.0, 1.0))
    assert m["n_samples"] == 1 and m["window_start"] == 1.0


@pytest.mark.parametrize("window", [(5.0, 6.0), (1.0, 0.5), (0.1001, 0.1009)])
def test_empty_window(window: tuple[float, float]) -> None:
    with pytest.raises(ValueError, match="window"):
        _metrics(_time(2.0), window=window)


def test_bad_window_spec() -> None:
    with pytest.raises(ValueError, match="window"):
        _metrics(_time(1.0), window=(0.0,))
    with pytest.raises(ValueError, match="window"):
        _metrics(_time(1.0), window=(math.nan, 1.0))


# ------------------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    "arg", ["body_acceleration", "rsd", "rtf", "valve_voltage", "sprung_displacement"]
)
def test_length_mismatch_names_argument(arg: str) -> None:
    t = _time(1.0)
    with pytest.raises(ValueError, match=arg):
        _metrics(t, **{arg: np.zeros(t.size - 1)})


def test_two_d_rejected() -> None:
    t = _time(1.0)
    with pytest.raises(ValueError, match="rsd"):
        _metrics(t, rsd=np.zeros((t.size, 1)))
    with pytest.raises(ValueError, match="t must be 1-D"):
        _metrics(t.reshape(1, -1), **{k: np.zeros(t.size) for k in ("rsd",)})


def test_time_validation() -> None:
    with pytest.raises(ValueError, match="t must have at least 2 samples"):
        _metrics(np.array([0.0]))
    t = _time(1.0)
    bad = t.copy()
    bad[500] += 1e-7  # non-uniform
    with pytest.raises(ValueError, match="uniform"):
        _metrics(bad)
    with pytest.raises(ValueError, match="increasing"):
        _metrics(t[::-1].copy())
    rep = t.copy()
    rep[3] = rep[2]
    with pytest.raises(ValueError, match="increasing"):
        _metrics(rep)
    # floating-point spacing jitter of a long linspace record is accepted
    long_t = np.linspace(0.0, 100.0, 100_001)
    assert _metrics(long_t, window=(99.0, 100.0))["n_samples"] == 1001


def test_too_low_sample_rate() -> None:
    t = np.arange(100) / 200.0  # 200 Hz < 400 Hz required by Wk
    with pytest.raises(ValueError, match="fs"):
        _metrics(t)


def test_negative_band_rejected() -> None:
    with pytest.raises(ValueError, match="settling_band"):
        _metrics(_time(1.0), settling_band=-1.0)


# ------------------------------------------------------------------------ comparison table


def _cell(df: pd.DataFrame, row: str, col: str) -> float:
    return float(df[col].to_numpy(dtype=np.float64)[list(df.index).index(row)])


RUNS = {
    "passive": {"rms_acc": 2.0, "peak_acc": 4.0, "zero": 0.0, "ok": True, "n_samples": 10},
    "active": {"rms_acc": 1.5, "peak_acc": 5.0, "zero": 1.0, "ok": False, "n_samples": 10},
    "ppf": {"rms_acc": 1.0, "peak_acc": 3.0, "zero": 0.0, "ok": True},
}


def test_comparison_table_values() -> None:
    df = comparison_table(RUNS)
    assert isinstance(df, pd.DataFrame)
    assert list(df.index) == ["rms_acc", "peak_acc", "zero", "ok", "n_samples"]
    assert list(df.columns) == [
        "passive",
        "active",
        "ppf",
        "active vs passive [%]",
        "ppf vs passive [%]",
    ]
    assert df.loc["rms_acc", "active vs passive [%]"] == pytest.approx(-25.0)
    assert df.loc["rms_acc", "ppf vs passive [%]"] == pytest.approx(-50.0)
    assert df.loc["peak_acc", "active vs passive [%]"] == pytest.approx(25.0)
    assert math.isnan(_cell(df, "zero", "active vs passive [%]"))  # base == 0
    assert math.isnan(_cell(df, "ok", "active vs passive [%]"))  # non-numeric (bool)
    assert df.loc["ok", "active"] == 0.0 and df.loc["ok", "passive"] == 1.0
    assert math.isnan(_cell(df, "n_samples", "ppf"))  # missing
    assert math.isnan(_cell(df, "n_samples", "ppf vs passive [%]"))
    assert df.loc["n_samples", "active vs passive [%]"] == 0.0


def test_comparison_table_negative_base_and_keys() -> None:
    runs = {"a": {"x": -2.0, "y": 1.0}, "passive": {"x": -4.0, "y": 2.0}}
    df = comparison_table(runs, keys=["y", "x"])
    assert list(df.index) == ["y", "x"]
    assert list(df.columns) == ["a", "passive", "a vs passive [%]"]
    # 100 * (-2 - -4) / |-4| = +50
    assert df.loc["x", "a vs passive [%]"] == pytest.approx(50.0)
    df = comparison_table(runs, baseline="a")
    assert list(df.columns) == ["a", "passive", "passive vs a [%]"]
    assert df.loc["y", "passive vs a [%]"] == pytest.approx(100.0)


def test_comparison_table_missing_baseline() -> None:
    with pytest.raises(ValueError, match="baseline"):
        comparison_table({"active": {"x": 1.0}})
    with pytest.raises(KeyError):
        comparison_table({"active": {"x": 1.0}}, baseline="nope")
    assert issubclass(BaselineNotFoundError, ValueError)


def test_comparison_markdown(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "tabulate", None)  # any import of tabulate would fail
    df = comparison_table(
        {"passive": {"rms_acc": 1.23456, "vdv": 0.0}, "active": {"rms_acc": 0.987654, "vdv": 2.0}}
    )
    md = comparison_markdown(df)
    lines = md.strip().split("\n")
    assert lines[0] == "| metric | passive | active | active vs passive [%] |"
    assert lines[1] == "|:---|---:|---:|---:|"
    assert lines[2] == "| rms_acc | 1.235 | 0.9877 | -20 |"
    assert lines[3] == "| vdv | 0 | 2 | NaN |"
    assert len(lines) == 4
    assert all(line.count("|") == 5 for line in lines)


def test_markdown_from_compute_metrics() -> None:
    t = _time(1.0)
    a = np.sin(TWO_PI * 3.0 * t)
    runs = {
        "passive": _metrics(t, body_acceleration=a),
        "active": _metrics(t, body_acceleration=a / 2),
    }
    md = comparison_markdown(comparison_table(runs))
    assert md.count("\n") == 2 + len(METRIC_KEYS)
    row = next(line for line in md.splitlines() if line.startswith("| rms_acc |"))
    assert row.endswith("| -50 |")
