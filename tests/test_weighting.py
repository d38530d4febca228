"""Tests of the comfort weighting filters (paper eq. 98 and ISO 2631-1 Wk)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from pneumatic_suspension.weighting import (
    apply_weighting,
    iso2631_wk_sos_analog,
    iso2631_wk_zpk,
    paper_magnitude,
    paper_weighting,
    paper_weighting_zpk,
    weighting_sos,
    wk_magnitude,
)

TWO_PI = 2.0 * np.pi

# eq. (98) of the paper, written out independently of the module.
EQ98_NUM = [80.03, 989.0, 0.02108]
EQ98_DEN = [1.0, 78.92, 2412.0, 5614.0]

# ISO 2631-1:1997, Table 3 ("Principal frequency weightings in one-third octaves"), column
# Wk, factor x 1000, at the NOMINAL one-third-octave centre frequencies (band numbers -10 to
# 26). Transcribed from the standard's table; cross-checked against two independent public
# transcriptions of Table 3 (identical values) and against the Annex A formulas at the
# nominal frequencies (agreement within 0.3 %, i.e. the table's 3-digit rounding).
ISO_TABLE3_WK = {
    0.1: 31.2,
    0.125: 48.6,
    0.16: 79.0,
    0.2: 121.0,
    0.25: 182.0,
    0.315: 263.0,
    0.4: 352.0,
    0.5: 418.0,
    0.63: 459.0,
    0.8: 477.0,
    1.0: 482.0,
    1.25: 484.0,
    1.6: 494.0,
    2.0: 531.0,
    2.5: 631.0,
    3.15: 804.0,
    4.0: 967.0,
    5.0: 1039.0,
    6.3: 1054.0,
    8.0: 1036.0,
    10.0: 988.0,
    12.5: 902.0,
    16.0: 768.0,
    20.0: 636.0,
    25.0: 513.0,
    31.5: 405.0,
    40.0: 314.0,
    50.0: 246.0,
    63.0: 186.0,
    80.0: 132.0,
    100.0: 88.7,
    125.0: 54.0,
    160.0: 28.5,
    200.0: 15.2,
    250.0: 7.90,
    315.0: 3.98,
    400.0: 1.95,
}


def _eq98_mag(f_hz: np.ndarray) -> np.ndarray:
    s = 1j * TWO_PI * np.asarray(f_hz, dtype=float)
    return np.abs(np.polyval(EQ98_NUM, s) / np.polyval(EQ98_DEN, s))


def _annex_a_wk(f_hz: np.ndarray) -> np.ndarray:
    """Complex Wk(j 2 pi f) written directly from the ISO 2631-1 Annex A (A.2) formulas."""
    s = 1j * TWO_PI * np.asarray(f_hz, dtype=float)
    w1, w2, w3, w4, w5, w6 = (TWO_PI * x for x in (0.4, 100.0, 12.5, 12.5, 2.37, 3.35))
    q4, q5, q6 = 0.63, 0.91, 0.91
    hh = 1.0 / (1.0 + np.sqrt(2.0) * w1 / s + (w1 / s) ** 2)
    hl = 1.0 / (1.0 + np.sqrt(2.0) * s / w2 + (s / w2) ** 2)
    ht = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + (s / w4) ** 2)
    hs = (1.0 + s / (q5 * w5) + (s / w5) ** 2) / (1.0 + s / (q6 * w6) + (s / w6) ** 2)
    return hh * hl * ht * hs * (w5 / w6) ** 2


def _digital_mag(sos: np.ndarray, f_hz: np.ndarray, fs: float) -> np.ndarray:
    _, h = signal.sosfreqz(sos, worN=np.asarray(f_hz, dtype=float), fs=fs)
    return np.abs(h)


# ---------------------------------------------------------------------------- paper (eq. 98)


def test_paper_coefficients_are_eq98() -> None:
    num, den = paper_weighting()
    np.testing.assert_array_equal(num, EQ98_NUM)
    np.testing.assert_array_equal(den, EQ98_DEN)
    assert num.dtype == np.float64 and den.dtype == np.float64


def test_paper_dc_gain() -> None:
    num, den = paper_weighting()
    w0 = np.polyval(num, 0.0) / np.polyval(den, 0.0)
    assert w0 == pytest.approx(0.02108 / 5614, rel=1e-12)
    # zpk form reproduces it
    z, p, k = paper_weighting_zpk()
    assert abs(k * np.prod(-z) / np.prod(-p)) == pytest.approx(0.02108 / 5614, rel=1e-9)
    # discrete filter at 10 kHz keeps the tiny DC gain (section-wise conversion)
    assert _digital_mag(weighting_sos("paper", 10_000.0), np.array([0.0]), 10_000.0)[
        0
    ] == pytest.approx(0.02108 / 5614, rel=1e-3)


def test_paper_magnitude_matches_polynomial() -> None:
    f = np.geomspace(0.01, 100.0, 41)
    np.testing.assert_allclose(paper_magnitude(f), _eq98_mag(f), rtol=1e-12)


@pytest.mark.parametrize("fs", [10_000.0, 20_000.0])
def test_paper_discrete_matches_eq98(fs: float) -> None:
    sos = weighting_sos("paper", fs)
    assert sos.shape == (2, 6)
    f = np.array([0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
    rel = np.abs(_digital_mag(sos, f, fs) / _eq98_mag(f) - 1.0)
    assert np.all(rel < 1e-3), rel


@pytest.mark.parametrize("name", ["paper", "wk"])
def test_discrete_complex_response_matches_analog(name: str) -> None:
    # magnitude alone cannot see a sign error that mirrors a zero into the right half-plane
    fs = 10_000.0
    f = np.array([0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
    s = 1j * TWO_PI * f
    eq98 = np.polyval(EQ98_NUM, s) / np.polyval(EQ98_DEN, s)
    h_a = eq98 if name == "paper" else _annex_a_wk(f)
    _, h_d = signal.sosfreqz(weighting_sos(name, fs), worN=f, fs=fs)  # type: ignore[arg-type]
    assert np.all(np.abs(h_d - h_a) / np.abs(h_a) < 1e-3)


def test_paper_minimum_phase() -> None:
    z, p, _ = paper_weighting_zpk()
    assert np.all(z.real < 0) and np.all(p.real < 0)


def test_paper_discrete_low_fs_warping_is_bounded() -> None:
    # at 1 kHz the bilinear warping is still below 1e-2 up to 20 Hz, and tiny at 1 Hz
    fs = 1000.0
    sos = weighting_sos("paper", fs)
    f = np.array([1.0, 20.0])
    rel = np.abs(_digital_mag(sos, f, fs) / _eq98_mag(f) - 1.0)
    assert rel[0] < 1e-4
    assert rel[1] < 1e-2


# ------------------------------------------------------------------------------- ISO 2631 Wk


def test_wk_magnitude_matches_iso_table3() -> None:
    f = np.array(list(ISO_TABLE3_WK))
    expected = np.array(list(ISO_TABLE3_WK.values())) / 1000.0
    rel = np.abs(wk_magnitude(f) / expected - 1.0)
    # table rounded to 3 significant digits; the formulas agree within 0.3 %
    assert np.all(rel < 0.01), dict(zip(f.tolist(), rel.tolist(), strict=True))


@pytest.mark.parametrize(
    ("f_hz", "wk"),
    [(0.5, 0.418), (1.0, 0.482), (2.0, 0.531), (4.0, 0.967), (5.0, 1.039), (6.3, 1.054)]
    + [(8.0, 1.036), (10.0, 0.988), (16.0, 0.768), (31.5, 0.405), (63.0, 0.186)],
)
def test_wk_selected_table_points(f_hz: float, wk: float) -> None:
    assert float(wk_magnitude(np.array([f_hz]))[0]) == pytest.approx(wk, rel=0.005)


def test_wk_asymptotes() -> None:
    # mid band, below the transition: upward-step low-frequency gain (f5/f6)^2
    # (high-pass and low-pass ~1 there, Ht ~1)
    assert float(wk_magnitude(np.array([1.0]))[0]) < (2.37 / 3.35) ** 2
    # high-pass: ~ (f/f1)^2 (f5/f6)^2 far below 0.4 Hz
    f_lo = 0.004
    assert float(wk_magnitude(np.array([f_lo]))[0]) == pytest.approx(
        (f_lo / 0.4) ** 2 * (2.37 / 3.35) ** 2, rel=1e-3
    )
    # far above 100 Hz: Ht ~ f4^2/(f3 f), Hl ~ (f2/f)^2  ->  12.5 * 100^2 / f^3
    f_hi = 20_000.0
    assert float(wk_magnitude(np.array([f_hi]))[0]) == pytest.approx(
        12.5 * 100.0**2 / f_hi**3, rel=1e-3
    )


def test_wk_matches_annex_a_formulas() -> None:
    f = np.geomspace(0.05, 1000.0, 60)
    s = 1j * TWO_PI * f
    h = np.ones_like(s)
    for row in iso2631_wk_sos_analog():
        h = h * np.polyval(row[:3], s) / np.polyval(row[3:], s)
    np.testing.assert_allclose(h, _annex_a_wk(f), rtol=1e-12)
    np.testing.assert_allclose(wk_magnitude(f), np.abs(_annex_a_wk(f)), rtol=1e-12)


def test_wk_structure() -> None:
    secs = iso2631_wk_sos_analog()
    assert secs.shape == (4, 6)
    z, p, k = iso2631_wk_zpk()
    assert z.size == 5 and p.size == 8
    assert np.count_nonzero(z == 0) == 2
    assert np.all(z[z != 0].real < 0)  # minimum phase apart from the DC double zero
    assert np.all(p.real < 0)
    w3 = w4 = TWO_PI * 12.5
    w2 = TWO_PI * 100.0
    assert k == pytest.approx(w2**2 * w4**2 / w3, rel=1e-12)
    # cascade of the zpk equals wk_magnitude
    f = np.geomspace(0.1, 400.0, 25)
    s = 1j * TWO_PI * f
    h = k * np.prod(s[:, None] - z[None, :], axis=1) / np.prod(s[:, None] - p[None, :], axis=1)
    np.testing.assert_allclose(np.abs(h), wk_magnitude(f), rtol=1e-9)


@pytest.mark.parametrize("fs", [1000.0, 10_000.0, 20_000.0])
def test_wk_discrete_matches_analog(fs: float) -> None:
    sos = weighting_sos("wk", fs)
    assert sos.shape == (4, 6)
    # stable
    poles = np.concatenate([np.roots(row[3:]) for row in sos])
    assert np.all(np.abs(poles) < 1.0)
    f = np.geomspace(0.5, 50.0, 31)
    rel = np.abs(_digital_mag(sos, f, fs) / wk_magnitude(f) - 1.0)
    tol = 0.01 if fs == 1000.0 else 1e-3
    assert np.all(rel < tol), rel.max()


def test_wk_discrete_10khz_table() -> None:
    fs = 10_000.0
    f = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 31.5])
    expected = np.array([ISO_TABLE3_WK[x] for x in f]) / 1000.0
    rel = np.abs(_digital_mag(weighting_sos("wk", fs), f, fs) / expected - 1.0)
    assert np.all(rel < 0.01)


# ---------------------------------------------------------------------------- validation/API


@pytest.mark.parametrize(
    ("name", "fs"),
    [("wk", 400.0), ("wk", 100.0), ("paper", 100.0), ("paper", 0.0), ("wk", float("nan"))]
    + [("paper", -5.0), ("wk", float("inf"))],
)
def test_fs_validation(name: str, fs: float) -> None:
    with pytest.raises(ValueError, match=r"fs") as info:
        weighting_sos(name, fs)  # type: ignore[arg-type]
    msg = str(info.value)
    assert repr(fs) in msg
    assert ("400" in msg) if name == "wk" else ("100" in msg)


def test_fs_just_above_limits_ok() -> None:
    assert weighting_sos("wk", 400.5).shape == (4, 6)
    assert weighting_sos("paper", 100.5).shape == (2, 6)


def test_unknown_name() -> None:
    with pytest.raises(ValueError, match="name"):
        weighting_sos("wd", 1000.0)  # type: ignore[arg-type]


def test_weighting_sos_returns_independent_copy() -> None:
    a = weighting_sos("wk", 1000.0)
    a[0, 0] = 123.0
    assert weighting_sos("wk", 1000.0)[0, 0] != 123.0


@pytest.mark.parametrize(("name", "f0"), [("paper", 2.0), ("wk", 5.0), ("wk", 0.8)])
def test_apply_weighting_sine_steady_state(name: str, f0: float) -> None:
    fs = 2000.0
    t = np.arange(int(12.0 * fs)) / fs
    x = 1.7 * np.sin(TWO_PI * f0 * t)
    y = apply_weighting(x, fs, name)  # type: ignore[arg-type]
    np.testing.assert_array_equal(y, signal.sosfilt(weighting_sos(name, fs), x))  # type: ignore[arg-type]
    tail = y[t >= 7.0]  # 5 s = whole periods of f0
    gain = _eq98_mag(np.array([f0]))[0] if name == "paper" else wk_magnitude(np.array([f0]))[0]
    assert np.sqrt(np.mean(tail**2)) == pytest.approx(gain * 1.7 / np.sqrt(2.0), rel=1e-3)


def test_apply_weighting_zero_state() -> None:
    y = apply_weighting(np.zeros(100), 1000.0, "wk")
    assert np.all(y == 0.0)
    impulse = np.zeros(50)
    impulse[0] = 1.0
    h = apply_weighting(impulse, 1000.0, "paper")
    sos = weighting_sos("paper", 1000.0)
    assert h[0] == pytest.approx(np.prod(sos[:, 0]), rel=1e-12)


# The design and the filter are scipy's arithmetic written out (importing scipy.signal
# costs more than a warm run): equal to scipy.signal's to the bit, at any rate.
_RATES = [100.5, 123.4, 401.0, 500.0, 1000.0, 1250.0, 2000.0, 2500.0, 3333.3333333, 4000.0,
          5000.0, 1e4, 2e4, 5e4, 1e5, 1e6]  # fmt: skip


@pytest.mark.parametrize("fs", _RATES)
def test_the_design_is_scipys_to_the_bit(fs: float) -> None:
    from pneumatic_suspension import weighting

    num, den = paper_weighting()
    ours, theirs = paper_weighting_zpk(), signal.tf2zpk(num, den)
    for a, b in zip(ours, theirs, strict=True):
        np.testing.assert_array_equal(a, b)
    for name in ("paper", "wk"):
        if fs <= weighting.min_sample_rate(name):  # type: ignore[arg-type]
            continue
        sections = (
            weighting._paper_sections_zpk() if name == "paper" else weighting._wk_sections_zpk()
        )
        expected = np.vstack(
            [signal.zpk2sos(*signal.bilinear_zpk(z, p, k, fs)) for z, p, k in sections]
        )
        np.testing.assert_array_equal(weighting_sos(name, fs), expected)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["paper", "wk"])
def test_the_filter_is_scipys_sosfilt_to_the_bit(name: str) -> None:
    from pneumatic_suspension.weighting import sosfilt

    rng = np.random.default_rng(7)
    x = np.cumsum(rng.standard_normal((3, 20_000)), axis=-1)  # a rough, drifting signal
    sos = weighting_sos(name, 1e4)  # type: ignore[arg-type]
    np.testing.assert_array_equal(sosfilt(sos, x), signal.sosfilt(sos, x, axis=-1))
    np.testing.assert_array_equal(sosfilt(sos, x[0]), signal.sosfilt(sos, x[0]))
    assert sosfilt(sos, np.empty(0)).shape == (0,)
    with pytest.raises(ValueError, match="sos"):
        sosfilt(sos[:, :5], x[0])


def test_computing_weighted_metrics_does_not_import_scipys_subpackages() -> None:
    import subprocess
    import sys

    code = (
        "import sys, numpy as np; from pneumatic_suspension import metrics, weighting; "
        "t = np.arange(30_000) * 1e-4; "
        "metrics.compute_metrics(t, body_acceleration=np.sin(t), rsd=t, rtf=t, "
        "valve_voltage=t, sprung_displacement=t, window=(0.0, 3.0)); "
        "print(sorted({m.split('.')[1] for m in sys.modules if m.startswith('scipy.')}))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # numba imports scipy and scipy.linalg itself (its LAPACK bindings), nothing else here
    loaded = set(eval(done.stdout))  # noqa: S307  (a list of names printed above)
    assert not loaded & {"signal", "stats", "interpolate", "fft", "special"}, loaded
