"""Tests of the road specifications (pneumatic_suspension.roads)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel, TypeAdapter, ValidationError
from scipy.signal import welch

from pneumatic_suspension._signals import SPATIAL, evaluate
from pneumatic_suspension.roads import (
    ISO8608_GD0,
    BumpRoad,
    ISO8608Road,
    ProfileRoad,
    Road,
    SineRoad,
    StepRoad,
)

TIMES = np.array([0.0, 0.013, 0.1, 0.37, 0.5, 1.234, 2.9])


def error_locs(exc: pytest.ExceptionInfo[ValidationError]) -> list[tuple[object, ...]]:
    return [tuple(e["loc"]) for e in exc.value.errors()]


# --------------------------------------------------------------------------- sine


def test_sine_default_is_paper_road() -> None:
    z, zd = evaluate(SineRoad().build(3.0, 1e-3), TIMES)
    np.testing.assert_allclose(z, 0.02 * np.sin(4 * np.pi * TIMES), rtol=0, atol=1e-15)
    np.testing.assert_allclose(zd, 0.02 * 4 * np.pi * np.cos(4 * np.pi * TIMES), rtol=0, atol=1e-14)


def test_sine_custom_fields() -> None:
    road = SineRoad(amplitude=0.05, frequency=1.5, phase=0.3)
    z, zd = evaluate(road.build(3.0, 1e-3), TIMES)
    w = 2 * np.pi * 1.5
    np.testing.assert_allclose(z, 0.05 * np.sin(w * TIMES + 0.3), atol=1e-15)
    np.testing.assert_allclose(zd, 0.05 * w * np.cos(w * TIMES + 0.3), atol=1e-14)


@pytest.mark.parametrize(
    ("field", "value"), [("amplitude", -0.01), ("amplitude", 0.0), ("frequency", 0.0)]
)
def test_sine_invalid(field: str, value: float) -> None:
    with pytest.raises(ValidationError) as exc:
        SineRoad.model_validate({field: value})
    assert error_locs(exc) == [(field,)]


# --------------------------------------------------------------------------- bump


def test_bump_closed_form() -> None:
    road = BumpRoad(height=0.05, length=2.0, speed=10.0, start_time=0.3)
    assert road.bump_duration == pytest.approx(0.2)
    t = np.array([0.0, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6])
    z, zd = evaluate(road.build(1.0, 1e-3), t)
    np.testing.assert_allclose(z, [0, 0, 0.025, 0.05, 0.025, 0, 0], atol=1e-15)
    peak_rate = 0.05 * np.pi / 0.2
    np.testing.assert_allclose(zd, [0, 0, peak_rate, 0, -peak_rate, 0, 0], atol=1e-13)


@pytest.mark.parametrize("height", [0.08, -0.03])
def test_bump_velocity_is_derivative(height: float) -> None:
    road = BumpRoad(height=height, length=3.0, speed=12.0, start_time=0.1)
    sig = road.build(1.0, 1e-3)
    t = np.array([0.12, 0.17, 0.2, 0.26, 0.31, 0.34])
    eps = 1e-6
    zp, _ = evaluate(sig, t + eps)
    zm, _ = evaluate(sig, t - eps)
    _, zd = evaluate(sig, t)
    np.testing.assert_allclose(zd, (zp - zm) / (2 * eps), rtol=1e-6)
    z, _ = evaluate(sig, t)
    assert np.all(np.sign(z) == np.sign(height))


def test_bump_invalid() -> None:
    with pytest.raises(ValidationError) as exc:
        BumpRoad(height=0.0)
    assert error_locs(exc) == [("height",)]
    for field, value in [("length", 0.0), ("speed", -1.0), ("start_time", -0.1)]:
        with pytest.raises(ValidationError) as exc:
            BumpRoad.model_validate({field: value})
        assert error_locs(exc) == [(field,)]


# --------------------------------------------------------------------------- step


def test_ideal_step() -> None:
    sig = StepRoad(height=0.04, start_time=0.5, rise_time=0.0).build(2.0, 1e-3)
    z, zd = evaluate(sig, np.array([0.0, 0.49, 0.5, 0.51, 1.5]))
    np.testing.assert_array_equal(z, [0, 0, 0.04, 0.04, 0.04])
    np.testing.assert_array_equal(zd, 0.0)


def test_smooth_step() -> None:
    sig = StepRoad(height=-0.04, start_time=0.5, rise_time=0.2).build(2.0, 1e-3)
    t = np.array([0.4, 0.55, 0.6, 0.65, 0.7, 1.0])
    z, zd = evaluate(sig, t)
    tau = np.clip(t - 0.5, 0, 0.2)
    np.testing.assert_allclose(z, -0.02 * (1 - np.cos(np.pi * tau / 0.2)), atol=1e-15)
    expect = np.where((t > 0.5) & (t < 0.7), -0.02 * np.pi / 0.2 * np.sin(np.pi * tau / 0.2), 0)
    np.testing.assert_allclose(zd, expect, atol=1e-14)
    assert z[2] == pytest.approx(-0.02)


def test_step_invalid() -> None:
    with pytest.raises(ValidationError) as exc:
        StepRoad(rise_time=-0.1)
    assert error_locs(exc) == [("rise_time",)]


# --------------------------------------------------------------------------- ISO 8608

ISO_SPEED = 20.0
ISO_DURATION = 300.0
ISO_DT = 0.005  # dx = speed*dt/2 = 0.05 m: Nyquist 10 cycles/m
ISO_LENGTH = 6000.0  # the road driven in ISO_DURATION: no repetition


@pytest.fixture(scope="module")
def iso_psd() -> tuple[np.ndarray, np.ndarray, ISO8608Road]:
    """Welch PSD over distance of a class-C road, averaged over 3 seeds."""
    dx = ISO_SPEED * ISO_DT / 2
    psds = []
    road = ISO8608Road(road_class="C", speed=ISO_SPEED, length=ISO_LENGTH)
    for seed in range(3):
        _, z, _ = road.model_copy(update={"seed": seed}).profile(ISO_DURATION, ISO_DT)
        f, p = welch(z, fs=1.0 / dx, nperseg=4096)
        psds.append(p)
    return f, np.mean(psds, axis=0), road


def test_iso_psd_matches_gd_in_bands(iso_psd: tuple[np.ndarray, np.ndarray, ISO8608Road]) -> None:
    f, p, road = iso_psd
    edges = np.geomspace(0.05, 5.0, 9)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        band = (f >= lo) & (f < hi)
        assert band.sum() >= 3
        ratio = np.mean(p[band] / road.gd(f[band]))
        assert ratio == pytest.approx(1.0, abs=0.2), f"band [{lo:.3g}, {hi:.3g}): {ratio:.3f}"


def test_iso_psd_slope(iso_psd: tuple[np.ndarray, np.ndarray, ISO8608Road]) -> None:
    f, p, road = iso_psd
    band = (f >= 0.05) & (f <= 5.0)
    slope, _ = np.polyfit(np.log(f[band]), np.log(p[band]), 1)
    assert slope == pytest.approx(-road.waviness, abs=0.1)


def test_iso_waviness_changes_slope() -> None:
    road = ISO8608Road(road_class="C", speed=ISO_SPEED, waviness=3.0, length=ISO_LENGTH)
    _, z, _ = road.profile(ISO_DURATION, ISO_DT)
    f, p = welch(z, fs=1.0 / (ISO_SPEED * ISO_DT / 2), nperseg=4096)
    band = (f >= 0.05) & (f <= 5.0)
    slope, _ = np.polyfit(np.log(f[band]), np.log(p[band]), 1)
    assert slope == pytest.approx(-3.0, abs=0.1)


def test_iso_band_limits() -> None:
    road = ISO8608Road(road_class="C", speed=ISO_SPEED, n_min=0.2, n_max=2.0, length=ISO_LENGTH)
    _, z, _ = road.profile(ISO_DURATION, ISO_DT)
    f, p = welch(z, fs=1.0 / (ISO_SPEED * ISO_DT / 2), nperseg=4096)
    inside = (f > 0.3) & (f < 1.5)
    outside = f > 3.0
    assert np.mean(p[inside] / road.gd(f[inside])) == pytest.approx(1.0, abs=0.2)
    assert np.max(p[outside] / road.gd(f[outside])) < 1e-3


def test_iso_gd_law() -> None:
    road = ISO8608Road(road_class="D")
    assert road.gd(0.1) == pytest.approx(1024e-6)
    assert road.gd(0.2) == pytest.approx(256e-6)
    assert road.gd(0.05) == pytest.approx(4096e-6)
    np.testing.assert_allclose(road.gd([0.1, 1.0]), [1024e-6, 10.24e-6])
    assert list(ISO8608_GD0) == list("ABCDEFGH")
    for a, b in zip("ABCDEFG", "BCDEFGH", strict=True):
        assert ISO8608_GD0[b] == pytest.approx(4 * ISO8608_GD0[a])
    assert ISO8608_GD0["A"] == pytest.approx(16e-6)


def test_iso_variance_and_class_ratio() -> None:
    """Variance = integral of Gd over [n_min, n_max]; class B is 4x class A."""
    var = {}
    for cls in "AB":
        v = []
        for seed in range(4):
            road = ISO8608Road.model_validate(
                {"road_class": cls, "speed": ISO_SPEED, "seed": seed, "length": ISO_LENGTH}
            )
            _, z, _ = road.profile(ISO_DURATION, ISO_DT)
            v.append(np.var(z))
        var[cls] = float(np.mean(v))
    road_a = ISO8608Road(road_class="A")
    # w = 2: integral of Gd0 (n/n0)^-2 dn = Gd0 n0^2 (1/n_min - 1/n_max)
    theory = road_a.gd0 * road_a.n0**2 * (1 / road_a.n_min - 1 / road_a.n_max)
    assert var["A"] == pytest.approx(theory, rel=0.05)
    assert var["B"] / var["A"] == pytest.approx(4.0, rel=0.05)
    # same seed: exactly twice the heights
    _, za, _ = ISO8608Road(road_class="A", seed=7).profile(50.0, 0.01)
    _, zb, _ = ISO8608Road(road_class="B", seed=7).profile(50.0, 0.01)
    np.testing.assert_allclose(zb, 2 * za, rtol=1e-12, atol=0)


def test_iso_velocity_is_derivative_of_height() -> None:
    speed, dt = 10.0, 1e-3
    road = ISO8608Road(road_class="C", speed=speed, seed=3)
    t, z, zd = road.profile(20.0, dt)
    h = t[1] - t[0]
    assert h == pytest.approx(dt / 2)
    # 4th-order central difference of the heights: its own error at n_max is
    # (2 pi n_max h)^4/30 ~ 3e-4 of a component, plus the jumps of z'' at the Hermite knots
    # (the profile is C1 between its 1/(8 n_max) grid points), ~ h^2 |z'' jump|
    fd = (-z[4:] + 8 * z[3:-1] - 8 * z[1:-3] + z[:-4]) / (12 * h)
    rms = np.sqrt(np.mean(zd**2))
    assert np.max(np.abs(fd - zd[2:-2])) < 5e-3 * rms
    assert np.sqrt(np.mean((fd - zd[2:-2]) ** 2)) < 1e-3 * rms
    # zd is a velocity (m/s), not a slope: var = speed^2 * integral of (2 pi n)^2 Gd(n) dn,
    # which for w = 2 is speed^2 (2 pi)^2 Gd0 n0^2 (n_max - n_min)
    var = speed**2 * (2 * np.pi) ** 2 * road.gd0 * road.n0**2 * (road.n_max - road.n_min)
    assert rms == pytest.approx(math.sqrt(var), rel=0.05)


def test_iso_profile_is_the_harmonic_sum() -> None:
    """Heights and slopes between the grid points against the sum of cosines itself."""
    road = ISO8608Road(road_class="C", seed=4, length=300.0, lead_in=0.0)
    h, _, dx = road.heights()
    k = np.arange(h.size // 2 + 1)
    n = k / road.length
    sel = (k > 0) & (n >= road.n_min) & (n <= road.n_max) & (k < h.size / 2)
    phases = np.random.default_rng(4).uniform(0.0, 2 * np.pi, size=int(sel.sum()))
    amp = np.sqrt(2.0 * road.gd(n[sel]) / road.length)
    x = np.random.default_rng(0).uniform(0.0, 2 * road.length, size=400)  # two periods
    arg = 2 * np.pi * np.outer(x, n[sel]) + phases
    exact_z = np.cos(arg) @ amp
    exact_slope = -np.sin(arg) @ (amp * 2 * np.pi * n[sel])
    z, slope = road.at_distance(x)
    np.testing.assert_allclose(z, exact_z, rtol=0, atol=2e-4 * np.std(exact_z))
    np.testing.assert_allclose(slope, exact_slope, rtol=0, atol=1e-2 * np.std(exact_slope))
    assert dx <= 1.0 / (8 * road.n_max)


def test_iso_seed_fixes_a_spatial_road() -> None:
    """Same seed: the same heights at the same distance whatever speed, duration and dt."""
    road = ISO8608Road(road_class="C", seed=11, speed=10.0)
    t10, z10, zd10 = road.profile(8.0, 1e-3)  # x = 10 t
    fast = road.model_copy(update={"speed": 20.0})
    t20, z20, zd20 = fast.profile(2.0, 5e-4)  # x = 20 t: the same distances, a shorter run
    m = t20.size
    np.testing.assert_allclose(20.0 * t20, 10.0 * t10[:m], rtol=1e-15, atol=0)
    np.testing.assert_allclose(z20, z10[:m], rtol=0, atol=1e-15)
    np.testing.assert_allclose(zd20, 2.0 * zd10[:m], rtol=1e-9, atol=1e-15)
    # a longer run drives the same road first
    _, z_long, _ = road.profile(16.0, 1e-3)
    np.testing.assert_array_equal(z_long[: z10.size - 1], z10[:-1])


def test_iso_road_starts_flat_at_zero_and_repeats_after_its_length() -> None:
    road = ISO8608Road(road_class="H", seed=3, speed=20.0, length=100.0)
    z, slope = road.at_distance(np.array([0.0, road.lead_in, 37.0, 137.0, 237.0]))
    assert z[0] == 0.0 and slope[0] == 0.0
    np.testing.assert_allclose(z[2:], z[2], rtol=1e-12)  # periodic with period length
    unfaded = road.model_copy(update={"lead_in": 0.0})
    z0, _ = unfaded.at_distance(np.array([0.0, road.lead_in, 37.0]))
    assert z0[0] != 0.0
    np.testing.assert_allclose(z[1:3], z0[1:3], rtol=1e-12)  # faded in by lead_in only
    with pytest.warns(UserWarning, match="repeats"):
        road.profile(6.0, 1e-3)  # 120 m of a 100 m road


def test_iso_build_is_a_spatial_signal_and_profile_samples_it() -> None:
    road = ISO8608Road(road_class="B", speed=15.0, seed=1)
    duration, dt = 2.0003, 1e-3
    t, z, zd = road.profile(duration, dt)
    last = math.ceil(duration / (dt / 2))  # last grid point covering the run
    assert t.size == last + 2  # plus one guard point
    assert t[last] >= duration > t[last - 1]
    np.testing.assert_array_equal(t, np.arange(t.size) * (dt / 2))
    sig = road.build(duration, dt)
    assert sig.kind == SPATIAL and sig.p[0] == 15.0
    h, slope, dx = road.heights()
    np.testing.assert_array_equal(sig.table[:, 0], h)  # the road, whatever the run length
    np.testing.assert_array_equal(sig.table[:, 1], slope)
    with pytest.warns(UserWarning, match="repeats"):  # 3000 m of a 2000 m road
        assert road.build(100 * duration, dt).table.shape == sig.table.shape
    ze, zde = evaluate(sig, t)
    np.testing.assert_array_equal(ze, z)
    np.testing.assert_array_equal(zde, zd)
    # on the road's own grid points (past the lead-in) the heights are the table's
    j = np.array([400, 401, 5000])
    ze, zde = evaluate(sig, j * dx / 15.0)
    np.testing.assert_allclose(ze, h[j], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(zde, 15.0 * slope[j], rtol=1e-6, atol=1e-12)


def test_iso_seed_reproducibility() -> None:
    a = ISO8608Road(road_class="C", seed=5).profile(10.0, 1e-3)
    b = ISO8608Road(road_class="C", seed=5).profile(10.0, 1e-3)
    c = ISO8608Road(road_class="C", seed=6).profile(10.0, 1e-3)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.allclose(a[1], c[1])
    assert not np.allclose(a[2], c[2])


@pytest.mark.parametrize(
    ("kwargs", "loc"),
    [
        ({"road_class": "I"}, "road_class"),
        ({"road_class": "a"}, "road_class"),
        ({"speed": -5.0}, "speed"),
        ({"speed": 0.0}, "speed"),
        ({"speed": 61.0}, "speed"),
        ({"seed": -1}, "seed"),
        ({"n_min": 1.0, "n_max": 0.5}, "n_max"),
        ({"n_min": 1.0, "n_max": 1.0}, "n_max"),
        ({"n_min": 0.0}, "n_min"),
        ({"waviness": 0.0}, "waviness"),
    ],
)
def test_iso_invalid(kwargs: dict[str, object], loc: str) -> None:
    with pytest.raises(ValidationError) as exc:
        ISO8608Road.model_validate(kwargs)
    assert error_locs(exc) == [(loc,)]
    assert loc in str(exc.value)


def test_iso_invalid_run() -> None:
    with pytest.raises(ValueError, match="dt"):
        ISO8608Road().build(1.0, 0.0)
    with pytest.raises(ValueError, match="duration"):
        ISO8608Road().build(-1.0, 1e-3)


# --------------------------------------------------------------------------- profile


def write_csv(path: Path, header: str, rows: Sequence[Sequence[object]]) -> Path:
    lines = [header] + [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def sine_csv(tmp_path: Path) -> Path:
    t = np.linspace(0.0, 2.0, 201)
    return write_csv(
        tmp_path / "sine.csv",
        "t,z",
        [(f"{a:.17g}", f"{b:.17g}") for a, b in zip(t, 0.01 * np.sin(2 * np.pi * t), strict=True)],
    )


def test_profile_time_axis(sine_csv: Path) -> None:
    road = ProfileRoad(path=sine_csv)
    dt = 1e-3
    sig = road.build(2.5, dt)
    assert sig.dt == dt / 2
    assert sig.table.shape[0] == round(2.0 / (dt / 2)) + 2  # one point past the data
    t = np.arange(round(2.5 / (dt / 2)) + 1) * dt / 2  # every RK4 stage time of the run
    z, z_dot = evaluate(sig, t)
    inside = t <= 2.0
    np.testing.assert_allclose(z[inside], 0.01 * np.sin(2 * np.pi * t[inside]), atol=1e-7)
    np.testing.assert_allclose(
        z_dot[inside], 0.01 * 2 * np.pi * np.cos(2 * np.pi * t[inside]), atol=1e-5
    )
    # after the measured range: end height held, zero velocity
    np.testing.assert_allclose(z[t > 2.0], 0.01 * np.sin(4 * np.pi), atol=1e-15)
    np.testing.assert_array_equal(z_dot[t > 2.0 + dt], 0.0)


def test_profile_hold_before_start(tmp_path: Path) -> None:
    t = np.linspace(0.5, 1.5, 11)
    path = write_csv(tmp_path / "p.csv", "t,z", list(zip(t, 0.1 * t**2, strict=True)))
    tab = ProfileRoad(path=path).build(2.0, 0.01).table
    grid = np.arange(tab.shape[0]) * 0.005
    before = grid < 0.5
    np.testing.assert_allclose(tab[before, 0], 0.1 * 0.25)
    np.testing.assert_array_equal(tab[before, 1], 0.0)
    mid = (grid >= 0.5) & (grid <= 1.5)
    # a quadratic is reproduced exactly by the not-a-knot cubic spline
    np.testing.assert_allclose(tab[mid, 0], 0.1 * grid[mid] ** 2, atol=1e-12)
    np.testing.assert_allclose(tab[mid, 1], 0.2 * grid[mid], atol=1e-11)


def test_profile_distance_axis(tmp_path: Path) -> None:
    x = np.linspace(0.0, 20.0, 401)  # wavelength 5 m
    path = write_csv(
        tmp_path / "d.csv", "x,height", list(zip(x, 0.01 * np.sin(2 * np.pi * x / 5), strict=True))
    )
    road = ProfileRoad(path=path, axis="distance", speed=10.0, height_column="height")
    tab = road.build(2.0, 1e-3).table
    t = np.arange(tab.shape[0]) * 5e-4
    inside = t <= 2.0  # x = speed*t <= 20 m
    assert inside.sum() == tab.shape[0] - 1  # only the guard point lies beyond
    w = 2 * np.pi * 10.0 / 5  # 2 Hz
    np.testing.assert_allclose(tab[inside, 0], 0.01 * np.sin(w * t[inside]), atol=1e-7)
    np.testing.assert_allclose(tab[inside, 1], 0.01 * w * np.cos(w * t[inside]), atol=1e-5)
    assert tab[-1, 1] == 0.0  # beyond the profile: end height held, velocity 0


def test_profile_custom_axis_column(tmp_path: Path) -> None:
    x = np.linspace(0.0, 3.0, 31)
    path = write_csv(tmp_path / "c.csv", "time_s , z_m", list(zip(x, x, strict=True)))
    road = ProfileRoad(path=path, axis_column="time_s", height_column="z_m")
    tab = road.build(1.0, 0.01).table
    np.testing.assert_allclose(tab[:, 0], np.arange(tab.shape[0]) * 0.005, atol=1e-12)
    np.testing.assert_allclose(tab[:, 1], 1.0, atol=1e-10)


def test_profile_from_arrays_matches_csv(sine_csv: Path) -> None:
    t = np.linspace(0.0, 2.0, 201)
    mem = ProfileRoad.from_arrays(t, 0.01 * np.sin(2 * np.pi * t))
    a = mem.build(2.0, 1e-3).table
    b = ProfileRoad(path=sine_csv).build(2.0, 1e-3).table
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    # serialisable round trip, through the discriminated union
    again = TypeAdapter(Road).validate_json(mem.model_dump_json())
    assert again == mem
    np.testing.assert_array_equal(again.build(2.0, 1e-3).table, a)


def test_profile_path_round_trip(sine_csv: Path) -> None:
    road = ProfileRoad(path=sine_csv)
    again = ProfileRoad.model_validate_json(road.model_dump_json())
    assert again == road


def test_profile_errors(tmp_path: Path) -> None:
    missing = tmp_path / "nope.csv"
    with pytest.raises(ValueError, match=r"nope\.csv.*not found"):
        ProfileRoad(path=missing)

    ok_rows = [(0, 0), (1, 1), (2, 0), (3, 1), (4, 0)]
    p = write_csv(tmp_path / "cols.csv", "t,height", ok_rows)
    with pytest.raises(ValueError, match=r"cols\.csv.*column 'z' not found"):
        ProfileRoad(path=p)

    p = write_csv(tmp_path / "order.csv", "t,z", [(0, 0), (1, 1), (2, 0), (2, 1), (4, 0)])
    with pytest.raises(ValueError, match=r"order\.csv.*'t' must be strictly increasing.*row 4"):
        ProfileRoad(path=p)

    p = write_csv(tmp_path / "nan.csv", "t,z", [(0, 0), (1, 1), (2, "nan"), (3, 1), (4, 0)])
    with pytest.raises(ValueError, match=r"nan\.csv.*column 'z' row 3 \(line 4\).*not finite"):
        ProfileRoad(path=p)

    p = write_csv(tmp_path / "txt.csv", "t,z", [(0, 0), (1, "abc"), (2, 0), (3, 1)])
    with pytest.raises(ValueError, match=r"txt\.csv.*column 'z' row 2.*'abc' is not a number"):
        ProfileRoad(path=p)

    p = write_csv(tmp_path / "short.csv", "t,z", [(0, 0), (1, 1), (2, 0)])
    with pytest.raises(ValueError, match=r"short\.csv.*at least 4 rows"):
        ProfileRoad(path=p)

    p = write_csv(tmp_path / "x.csv", "x,z", ok_rows)
    with pytest.raises(ValueError, match=r"speed.*required.*distance"):
        ProfileRoad(path=p, axis="distance")
    with pytest.raises(ValueError, match=r"speed must not be given"):
        ProfileRoad(path=write_csv(tmp_path / "t.csv", "t,z", ok_rows), speed=5.0)
    with pytest.raises(ValidationError) as exc:
        ProfileRoad(path=p, axis="distance", speed=-1.0)
    assert error_locs(exc) == [("speed",)]

    with pytest.raises(ValueError, match=r"not both"):
        ProfileRoad(path=p, axis_values=(0, 1, 2, 3), heights=(0, 0, 0, 0))
    with pytest.raises(ValueError, match=r"give either 'path'"):
        ProfileRoad()
    with pytest.raises(ValueError, match=r"'heights' has 3\b"):
        ProfileRoad(axis_values=(0, 1, 2, 3), heights=(0, 0, 0))
    with pytest.raises(ValueError, match=r"'axis_values' must be strictly increasing.*index 2"):
        ProfileRoad.from_arrays([0, 1, 1, 3], [0, 0, 0, 0])


def test_profile_skips_comments_and_blank_lines(tmp_path: Path) -> None:
    p = tmp_path / "c.csv"
    p.write_text("# measured 2024\nt,z\n0,0\n\n1,1\n# gap\n2,4\n3,9\n")
    t, z = ProfileRoad(path=p).load()
    np.testing.assert_array_equal(t, [0, 1, 2, 3])
    np.testing.assert_array_equal(z, [0, 1, 4, 9])


# --------------------------------------------------------------------------- union


def test_road_union_dispatch_and_round_trip(tmp_path: Path) -> None:
    class Scenario(BaseModel):
        road: Road = SineRoad()

    assert isinstance(Scenario().road, SineRoad)
    for spec, cls in [
        ({"type": "sine", "amplitude": 0.01}, SineRoad),
        ({"type": "bump", "height": -0.02}, BumpRoad),
        ({"type": "step", "rise_time": 0.1}, StepRoad),
        ({"type": "iso8608", "road_class": "D", "seed": 3}, ISO8608Road),
        ({"type": "profile", "axis_values": [0, 1, 2, 3], "heights": [0, 1, 0, 1]}, ProfileRoad),
    ]:
        sc = Scenario.model_validate({"road": spec})
        assert type(sc.road) is cls
        assert Scenario.model_validate_json(sc.model_dump_json()) == sc
    with pytest.raises(ValidationError):
        Scenario.model_validate({"road": {"type": "sine", "amplitde": 0.01}})
    with pytest.raises(ValidationError):
        Scenario.model_validate({"road": {"type": "gravel"}})


def test_models_are_frozen() -> None:
    road = SineRoad()
    with pytest.raises(ValidationError):
        road.amplitude = 0.1
    assert hash(road) == hash(SineRoad())
