"""Roads under every wheel (pneumatic_suspension.roads.wheel_signals, roads/tracks.py):
the rear wheels' delay, the two coherent tracks of an ISO 8608 road, one-sided bumps,
profiles with a column per track, the quarter car's road unchanged, the errors."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numba import njit
from pydantic import BaseModel, ValidationError
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.signal import coherence, welch
from scipy.special import k1

from pneumatic_suspension import sweeps
from pneumatic_suspension._signals import SPATIAL, Signal, evaluate
from pneumatic_suspension.roads import (
    PROFILE_CACHE,
    BumpRoad,
    ISO8608Road,
    ProfileRoad,
    SineRoad,
    StepRoad,
    ZeroRoad,
    check_wheels,
    wheel_layout,
    wheel_signals,
)
from pneumatic_suspension.roads import coherence as model_coherence
from pneumatic_suspension.roads.tracks import Coherence
from pneumatic_suspension.scenario import load_scenario
from pneumatic_suspension.vehicles import Wheel

A, B_, TF, TR = 1.2, 1.6, 1.5, 1.5  # CG to axles, front and rear track (m)
QUARTER = (Wheel("wheel", 0.0, 0.0),)
HALF = (Wheel("front", A, 0.0), Wheel("rear", -B_, 0.0))
FULL = (
    Wheel("fl", A, TF / 2),
    Wheel("fr", A, -TF / 2),
    Wheel("rl", -B_, TR / 2),
    Wheel("rr", -B_, -TR / 2),
)
WHEELBASE = A + B_


def same_signal(a: Signal, b: Signal) -> bool:
    return (
        a.kind == b.kind
        and a.p == b.p
        and a.t0 == b.t0
        and a.dt == b.dt
        and a.table.tobytes() == b.table.tobytes()
    )


# ------------------------------------------------------------------ where wheels run


def test_layout_front_wheels_lead_and_y_picks_the_track() -> None:
    layout = wheel_layout(FULL)
    assert [(w.track, w.behind) for w in layout.wheels] == [
        ("left", 0.0), ("right", 0.0), ("left", WHEELBASE), ("right", WHEELBASE)
    ]  # fmt: skip
    assert layout.track_width == TF
    # unequal tracks share two tracks at the mean width; the half car has one track
    wide = (*FULL[:2], Wheel("rl", -B_, 0.8), Wheel("rr", -B_, -0.8))
    assert wheel_layout(wide).track_width == pytest.approx((TF + 1.6) / 2)
    half = wheel_layout(HALF)
    assert [w.track for w in half.wheels] == ["centre", "centre"] and half.track_width is None
    assert wheel_layout(QUARTER).one_place_on_centre


# ------------------------------------------------------------ the quarter car's road


def _today_spatial(sig: Signal, ts: np.ndarray) -> np.ndarray:
    return _today_spatial_jit(sig.table, sig.p[0], sig.p[1], sig.p[2], ts)


@njit(cache=False)
def _today_spatial_jit(table, speed, dx, lead_in, ts):
    """The SPATIAL evaluation before the wheel offset (signal_eval and _spatial_eval of
    the commit before roads under every wheel), copied operation for operation."""
    out = np.empty((ts.size, 2))
    for i in range(ts.size):
        t = ts[i]
        x = speed * t if t > 0.0 else 0.0
        m = table.shape[0]
        pos = x / dx
        jf = math.floor(pos)
        f = pos - jf
        j0 = int(jf) % m
        j1 = (j0 + 1) % m
        h0, s0 = table[j0, 0], table[j0, 1]
        h1, s1 = table[j1, 0], table[j1, 1]
        f2 = f * f
        f3 = f2 * f
        v = (2.0 * f3 - 3.0 * f2 + 1.0) * h0 + (f3 - 2.0 * f2 + f) * dx * s0
        v += (3.0 * f2 - 2.0 * f3) * h1 + (f3 - f2) * dx * s1
        d = (6.0 * f2 - 6.0 * f) * (h0 - h1) / dx
        d += (3.0 * f2 - 4.0 * f + 1.0) * s0 + (3.0 * f2 - 2.0 * f) * s1
        if x < lead_in:
            sl = x / lead_in
            w = sl * sl * (3.0 - 2.0 * sl)
            d = 6.0 * sl * (1.0 - sl) / lead_in * v + w * d
            v = w * v
        out[i, 0] = v
        out[i, 1] = speed * d
    return out


@pytest.mark.parametrize("lead_in", [5.0, 0.0])
def test_the_quarter_car_road_is_todays_to_the_bit(lead_in: float) -> None:
    """Offset 0 evaluates as the evaluator before the offset did, bit for bit (lead-in,
    the profile, past its period, t = 0); the quarter car's wheel gets road.build()."""
    road = ISO8608Road(road_class="D", seed=5, speed=17.0, lead_in=lead_in, length=300.0)
    with pytest.warns(UserWarning, match="repeats"):  # past its period on purpose
        sig = road.build(30.0, 1e-3)
    assert sig.p[3] == 0.0
    rng = np.random.default_rng(1)
    ts = np.concatenate([[0.0, 1e-300, 0.05, lead_in / 17.0], rng.uniform(0.0, 30.0, 4000)])
    z, zd = evaluate(sig, ts)
    today = _today_spatial(sig, ts)
    assert z.tobytes() == today[:, 0].tobytes() and zd.tobytes() == today[:, 1].tobytes()
    profile = ProfileRoad.from_arrays([0.0, 1.0, 2.0, 3.0, 4.0], [0.0, 0.01, 0.0, -0.01, 0.0])
    roads = [road, ZeroRoad(), SineRoad(phase=0.3), BumpRoad(height=-0.03),
             StepRoad(rise_time=0.1), profile]  # fmt: skip
    for r in roads:
        for wheels in (QUARTER, (Wheel("a", 0.0, 0.0), Wheel("b", 0.0, 0.0))):
            signals = wheel_signals(r, wheels, 5.0, 1e-3)
            assert len(signals) == len(wheels)
            assert all(same_signal(s, r.build(5.0, 1e-3)) for s in signals), type(r).__name__


def test_new_fields_at_their_defaults_leave_scenario_dicts_and_road_seeds_as_before() -> None:
    """The fields added for several wheels are left out of a dump at their default: a
    scenario's dict, its TOML and a sweep's derived road seeds are those of before
    (the seeds below were computed with the code before these fields)."""
    before = {
        "iso8608": (["lead_in", "length", "n0", "n_max", "n_min", "road_class", "seed", "speed",
                     "type", "waviness"], 404565134012626404),
        "bump": (["height", "length", "speed", "start_time", "type"], 2989564897004899020),
        "step": (["height", "rise_time", "start_time", "type"], 3682697076652376893),
        "sine": (["amplitude", "frequency", "phase", "type"], 8784016807886695073),
    }  # fmt: skip
    for kind, (keys, seed) in before.items():
        sc = load_scenario({"controller": "passive", "road": {"type": kind}})
        road = sc.to_dict()["road"]
        assert sorted(road) == keys
        assert sweeps.derive_road_seed(42, {"road": road}) == seed
        assert "coherence" not in sc.to_toml() and "track" not in sc.to_toml()
    # a non-default value is written and read back
    sc = load_scenario(
        {"controller": "passive", "road": {"type": "iso8608", "coherence": "bogsjo",
                                           "coherence_rho": 4.5}}
    )  # fmt: skip
    assert sc.to_dict()["road"]["coherence"] == "bogsjo"
    assert load_scenario(sc.to_dict()).road == sc.road
    bump = sc.with_updates({"road": {"type": "bump", "track": "right", "height": -0.04}}).road
    assert isinstance(bump, BumpRoad) and bump.track == "right" and bump.height == -0.04
    assert load_scenario({"controller": "passive", "road": bump.model_dump()}).road == bump


# ----------------------------------------------------------------- the rear is delayed


def test_iso_rear_wheel_is_the_front_delayed_exactly() -> None:
    """Rear = front at t - wheelbase/speed: bit for bit where the times and distances
    are exact in binary, to rounding elsewhere; flat before it reaches the road (faded
    in) or the periodic profile's end (lead_in = 0)."""
    speed, wheelbase = 16.0, 2.5  # delay 5/32 s
    wheels = (Wheel("f", 1.0, 0.0), Wheel("r", 1.0 - wheelbase, 0.0))
    for lead_in in (5.0, 0.0):
        road = ISO8608Road(road_class="C", seed=2, speed=speed, lead_in=lead_in, length=500.0)
        front, rear = wheel_signals(road, wheels, 20.0, 1e-3)
        assert rear.table is front.table and rear.p[3] == wheelbase
        t = np.arange(1, 8000) / 1024.0  # dyadic: t + 5/32 and 16 t are exact
        zf, zdf = evaluate(front, t)
        zr, zdr = evaluate(rear, t + wheelbase / speed)
        assert zr.tobytes() == zf.tobytes() and zdr.tobytes() == zdf.tobytes()
        t = np.random.default_rng(0).uniform(0.0, 19.0, 2000)
        zf, zdf = evaluate(front, t)
        zr, zdr = evaluate(rear, t + wheelbase / speed)
        np.testing.assert_allclose(zr, zf, rtol=0, atol=1e-12 * np.std(zf))
        np.testing.assert_allclose(zdr, zdf, rtol=0, atol=1e-9 * np.std(zdf))
        before = np.linspace(0.0, wheelbase / speed, 50, endpoint=False)
        zb, zdb = evaluate(rear, before)
        if lead_in > 0.0:
            assert np.all(zb == 0.0) and np.all(zdb == 0.0)
        else:
            z_end, slope_end = road.at_distance(speed * before - wheelbase + road.length)
            np.testing.assert_allclose(zb, z_end, rtol=0, atol=1e-12 * np.std(zf))
            np.testing.assert_allclose(zdb, speed * slope_end, rtol=0, atol=1e-9 * np.std(zdf))


def test_closed_form_rear_wheels_are_the_front_delayed() -> None:
    speed = 12.5
    delay = WHEELBASE / speed
    t = np.linspace(0.0, 4.0, 4001)
    roads = [SineRoad(speed=speed, phase=0.4), BumpRoad(speed=speed, length=2.0),
             StepRoad(speed=speed, rise_time=0.2), StepRoad(speed=speed)]  # fmt: skip
    for road in roads:
        signals = wheel_signals(road, HALF, 5.0, 1e-3)
        assert same_signal(signals[0], road.build(5.0, 1e-3))
        zf, zdf = evaluate(signals[0], t)
        zr, zdr = evaluate(signals[1], t + delay)
        scale = max(np.max(np.abs(zf)), 1e-3)
        name = type(road).__name__
        np.testing.assert_allclose(zr, zf, rtol=0, atol=1e-12 * scale, err_msg=name)
        np.testing.assert_allclose(zdr, zdf, rtol=0, atol=1e-8 * scale, err_msg=name)
        zb, zdb = evaluate(signals[1], np.linspace(0.0, delay, 40, endpoint=False))
        assert np.all(zb == 0.0) and np.all(zdb == 0.0), name  # flat before
    assert all(s.kind == 0 for s in wheel_signals(ZeroRoad(), FULL, 1.0, 1e-3))


def test_one_sided_bump_hits_its_side_only_and_a_pothole_is_a_negative_bump() -> None:
    speed, dt = 10.0, 1e-3
    t = np.arange(0.0, 2.0, dt / 2)
    for side, height in (("left", 0.04), ("right", -0.06)):
        road = BumpRoad(track=side, height=height, speed=speed, length=1.0, start_time=0.2)
        z = [evaluate(s, t)[0] for s in wheel_signals(road, FULL, 2.0, dt)]
        hit = {"left": (0, 2), "right": (1, 3)}[side]
        for i, zi in enumerate(z):
            if i in hit:
                assert np.min(zi) == pytest.approx(min(height, 0.0), rel=1e-6)
                assert np.max(zi) == pytest.approx(max(height, 0.0), rel=1e-6)
            else:
                assert np.all(zi == 0.0), (side, FULL[i].name)
        # the rear wheel of that side meets it wheelbase/speed later
        peak_f, peak_r = (t[np.argmax(np.abs(z[j]))] for j in hit)
        assert peak_r - peak_f == pytest.approx(WHEELBASE / speed, abs=dt)
    # a vehicle with one track meets a one-sided bump; a one-sided step too
    for wheels in (QUARTER, HALF):
        road = BumpRoad(track="right", speed=speed)
        assert all(evaluate(s, np.array([0.75]))[0][0] != 0.0
                   for s in wheel_signals(road, wheels, 2.0, dt)[:1])  # fmt: skip
    kerb = wheel_signals(StepRoad(track="left", speed=speed, height=0.1), FULL, 3.0, dt)
    assert [float(evaluate(s, np.array([2.5]))[0][0]) for s in kerb] == [0.1, 0.0, 0.1, 0.0]


# ------------------------------------------------------------- ISO 8608: two tracks

COH_LENGTH, COH_N_MAX, COH_WIDTH, COH_SEEDS = 30000.0, 1.5, 1.5, (0, 1)
# dx = 1/(8 n_max) = 1/12 m: segments of 341 m, bins of 0.0029 cycles/m, 175 segments
# overlapping by half per 30 km track
NPERSEG = 4096
COH_BANDS = np.array([0.02, 0.04, 0.08, 0.15, 0.25, 0.4, 0.7])


def _coherence_estimate(
    model: Coherence,
) -> tuple[ISO8608Road, list[tuple[float, float, float, float]], float]:
    """Per band of COH_BANDS, averaged over COH_SEEDS: (estimated gamma^2, the model's
    gamma^2, the estimator's bias, its standard deviation), and ``n_d``, the equivalent
    number of independent segments of one track's Welch estimate."""
    est = []
    for seed in COH_SEEDS:
        road = ISO8608Road(seed=seed, length=COH_LENGTH, n_max=COH_N_MAX, coherence=model)
        hl, hr, dx = road.track_heights(COH_WIDTH)
        f, c = coherence(hl, hr, fs=1.0 / dx, nperseg=NPERSEG)
        est.append(c)
    c_mean = np.mean(est, axis=0)
    # K Hann segments overlapping by half average like 9K/11 independent ones (Welch 1967)
    n_d = (2.0 * COH_LENGTH / (NPERSEG * dx) - 1.0) * 9.0 / 11.0
    out = []
    for lo, hi in zip(COH_BANDS[:-1], COH_BANDS[1:], strict=True):
        band = (f >= lo) & (f < hi)
        g2 = float(np.mean(road.coherence_of(f[band], COH_WIDTH) ** 2))
        # the magnitude-squared coherence estimate (Bendat & Piersol, Random Data, ch. 9):
        # bias (1 - g2)^2 / n_d (the seeds' mean keeps it), standard deviation
        # sqrt(2) (1 - g2) sqrt(g2) / sqrt(n_d) per bin (about 1/n_d near g2 = 0), less
        # by the root of the seeds and of the band's independent bins (b/2: adjacent
        # Hann bins overlap)
        bias = (1.0 - g2) ** 2 / n_d
        per_bin = math.sqrt(2.0) * (1.0 - g2) * math.sqrt(g2) / math.sqrt(n_d) + 1.0 / n_d
        std = per_bin / math.sqrt(len(COH_SEEDS) * max(1.0, band.sum() / 2.0))
        out.append((float(np.mean(c_mean[band])), g2, bias, std))
    return road, out, n_d


@pytest.mark.parametrize("model", ["isotropic", "bogsjo"])
def test_iso_tracks_have_the_coherence_of_the_model(model: Coherence) -> None:
    """scipy.signal.coherence of the two tracks (30 km, two seeds) against the model's
    gamma^2 per band, within 4 standard deviations of the estimator (plus its bias); the
    other model, 0.11 to 0.13 away in the bands below 0.08 cycles/m, is outside."""
    _, bands, n_d = _coherence_estimate(model)
    other: Coherence = "bogsjo" if model == "isotropic" else "isotropic"
    for (lo, hi), (c, g2, bias, std) in zip(
        zip(COH_BANDS[:-1], COH_BANDS[1:], strict=True), bands, strict=True
    ):
        assert abs(c - (g2 + bias)) <= 4.0 * std, (model, lo, hi, c, g2, std)
        assert std < 0.02
        if hi <= 0.08:
            g2_other = float(
                np.mean(model_coherence(other, np.linspace(lo, hi, 50), COH_WIDTH, 2.0, 3.6) ** 2)
            )
            assert abs(c - (g2_other + bias)) > 4.0 * std, (other, lo, hi, c, g2_other)
    assert 100 < n_d < 200


def test_iso_each_track_has_the_psd_of_its_class() -> None:
    """Welch PSD of each track over distance against Gd(n) in bands, within the
    estimate's spread: a band holds >= 540 spectral lines of the 30 km track; the right
    track's line power (1 + 2 gamma sqrt(1 - gamma^2) cos(phase difference) times the
    left's) has a variance <= 1/2, so its band mean spreads by <= sqrt(0.5/540) = 3 %
    (the left track's amplitudes are the PSD's own: it spreads far less); 0.12 is 4 of
    those. A wrong mix (1 - gamma^2 for its root) is 0.75 where gamma = 0.7."""
    road = ISO8608Road(seed=3, length=COH_LENGTH, n_max=COH_N_MAX, coherence="bogsjo")
    hl, hr, dx = road.track_heights(COH_WIDTH)
    edges = np.geomspace(0.02, 1.0, 7)
    for h in (hl, hr):
        f, p = welch(h, fs=1.0 / dx, nperseg=NPERSEG)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            band = (f >= lo) & (f < hi)
            ratio = float(np.mean(p[band] / road.gd(f[band])))
            assert ratio == pytest.approx(1.0, abs=0.12), (lo, hi, ratio)
        band = (f >= 0.02) & (f < 1.0)
        assert float(np.mean(p[band] / road.gd(f[band]))) == pytest.approx(1.0, abs=0.05)
    # a wrong mix (1 - gamma^2 for its square root) would lose up to a quarter of the
    # power where gamma ~ 0.7: the total variance of the right track is the left's
    assert np.var(hr) == pytest.approx(np.var(hl), rel=0.1)


def test_isotropic_coherence_is_the_isotropic_surface_integral() -> None:
    """gamma(n) of the isotropic model against the cross-spectrum of two tracks of an
    isotropic surface with the 2-D spectrum |k|^-(w+1), integrated numerically, and
    x K1(x) for w = 2 (the values of the reference note at B = 1.5 m)."""
    width = 1.5
    for w in (2.0, 2.5, 3.0):
        for n in (0.02, 0.1, 0.3, 0.6):
            dens = lambda m, n=n, w=w: (n * n + m * m) ** (-(w + 1) / 2)  # noqa: E731
            cross = quad(dens, 0.0, np.inf, weight="cos", wvar=2 * np.pi * width)[0]
            auto = quad(dens, 0.0, np.inf)[0]
            got = float(model_coherence("isotropic", n, width, w, 0.0))
            assert got == pytest.approx(cross / auto, rel=1e-6, abs=1e-9), (w, n)
    x = 2 * np.pi * np.array([0.1, 0.5]) * width
    np.testing.assert_allclose(model_coherence("isotropic", [0.1, 0.5], width, 2.0, 0), x * k1(x))
    note: dict[Coherence, list[float]] = {"isotropic": [0.63, 0.026], "bogsjo": [0.58, 0.067]}
    for name, values in note.items():  # the reference note's, to its 2 digits
        gammas = model_coherence(name, [0.1, 0.5], width, 2.0, 3.6)
        np.testing.assert_allclose(gammas, values, rtol=0.02)
    assert float(model_coherence("isotropic", 0.0, width, 2.0, 0)) == 1.0


def test_iso_tracks_are_seeded_cached_and_the_left_is_the_quarter_car_road() -> None:
    road = ISO8608Road(road_class="B", seed=8, speed=20.0, length=400.0)
    signals = wheel_signals(road, FULL, 5.0, 1e-3)
    left = road.build(5.0, 1e-3).table
    assert signals[0].table is left and signals[2].table is left  # cached, shared
    right = signals[1].table
    assert signals[3].table is right and right is not left
    assert all(s.kind == SPATIAL for s in signals)
    # another speed: the same tables from the cache; the same seed: the same tracks
    faster = wheel_signals(road.model_copy(update={"speed": 30.0}), FULL, 5.0, 1e-3)
    assert faster[0].table is left and faster[1].table is right
    PROFILE_CACHE.clear()
    again = wheel_signals(ISO8608Road(road_class="B", seed=8, length=400.0), FULL, 5.0, 1e-3)
    assert again[0].table.tobytes() == left.tobytes()
    assert again[1].table.tobytes() == right.tobytes()
    other = wheel_signals(ISO8608Road(road_class="B", seed=9, length=400.0), FULL, 5.0, 1e-3)
    assert not np.allclose(other[0].table, left) and not np.allclose(other[1].table, right)
    # the right track depends on the coherence and the width, the left on neither
    bogsjo = road.model_copy(update={"coherence": "bogsjo"})
    _, hr_b, _ = bogsjo.track_heights(TF)
    hl_w, hr_w, _ = road.track_heights(2 * TF)
    assert not np.allclose(hr_b, right[:, 0]) and not np.allclose(hr_w, right[:, 0])
    np.testing.assert_array_equal(hl_w, left[:, 0])
    # the half car: one track, the rear on it delayed
    half = wheel_signals(road, HALF, 5.0, 1e-3)
    assert half[0].table is again[0].table and half[1].table is again[0].table
    assert half[0].p[3] == 0.0 and half[1].p[3] == WHEELBASE


# ---------------------------------------------------------------- profiles per track


def _write(path: Path, header: str, columns: list[np.ndarray]) -> Path:
    rows = [",".join(f"{v:.17g}" for v in row) for row in zip(*columns, strict=True)]
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("axis", ["time", "distance"])
def test_profile_with_a_column_per_track(tmp_path: Path, axis: str) -> None:
    speed, dt = 10.0, 1e-3
    s = np.linspace(0.0, 40.0 if axis == "distance" else 4.0, 801)
    scale = 1.0 if axis == "time" else speed
    left = 0.01 * np.sin(2 * np.pi * s / (4.0 * scale)) * np.sin(s / scale)
    right = 0.02 * np.cos(2 * np.pi * s / (3.0 * scale))
    centre = 0.5 * (left + right)
    name = "t" if axis == "time" else "x"
    path = _write(tmp_path / "tracks.csv", f"{name},z,L,R", [s, centre, left, right])
    # a time axis needs the vehicle's speed for the rear wheels; a distance axis has it
    one_kw: dict[str, Any] = {"axis": axis} if axis == "time" else {"axis": axis, "speed": speed}
    kw = {**one_kw, "vehicle_speed": speed} if axis == "time" else one_kw
    road = ProfileRoad(path=path, left_column="L", right_column="R", **kw)
    signals = wheel_signals(road, FULL, 3.0, dt)
    # the front wheels: the one-track profile of their column, bit for bit
    for i, column in ((0, "L"), (1, "R")):
        one = ProfileRoad(path=path, height_column=column, **one_kw)
        assert same_signal(signals[i], one.build(3.0, dt))
    # the rear wheels: that track wheelbase / speed later, against a spline of its own
    grid = np.arange(signals[2].table.shape[0]) * dt / 2
    delay = WHEELBASE / speed
    for i, track in ((2, left), (3, right)):
        spline = CubicSpline(s / scale, track)
        tab = signals[i].table
        late = (grid >= delay) & (grid - delay <= s[-1] / scale)
        np.testing.assert_allclose(tab[late, 0], spline(grid[late] - delay), rtol=0, atol=1e-12)
        np.testing.assert_allclose(tab[late, 1], spline(grid[late] - delay, 1), rtol=0, atol=1e-10)
        np.testing.assert_array_equal(tab[grid < delay, 0], track[0])  # first height held
        np.testing.assert_array_equal(tab[grid < delay, 1], 0.0)
    # a vehicle on the centre line runs on the height column; in memory, the same
    quarter = wheel_signals(road, QUARTER, 3.0, dt)[0]
    assert same_signal(quarter, ProfileRoad(path=path, **one_kw).build(3.0, dt))
    mem = ProfileRoad.from_arrays(s, left=left, right=right, **kw)
    for a, b in zip(wheel_signals(mem, FULL, 3.0, dt), signals, strict=True):
        np.testing.assert_allclose(a.table, b.table, rtol=0, atol=1e-15)
    # a one-track profile is the road under every wheel, the rear ones delayed
    one_track = wheel_signals(ProfileRoad(path=path, **kw), FULL, 3.0, dt)
    assert same_signal(one_track[0], one_track[1]) and same_signal(one_track[2], one_track[3])
    assert same_signal(one_track[0], quarter)


# ---------------------------------------------------------------------------- errors


def test_errors_name_the_field(tmp_path: Path) -> None:
    for road in (SineRoad(), StepRoad()):
        with pytest.raises(ValueError, match=r"road\.speed \(m/s, > 0\) is required.*'rear'"):
            wheel_signals(road, HALF, 1.0, 1e-3)
        with pytest.raises(ValueError, match=r"road\.speed"):
            check_wheels(road, FULL)
    timed = ProfileRoad.from_arrays([0, 1, 2, 3], [0, 1, 0, 1])
    with pytest.raises(ValueError, match=r"road\.vehicle_speed .* required.*2\.8 m behind"):
        wheel_signals(timed, HALF, 1.0, 1e-3)
    mixed = (*FULL, Wheel("spare", 0.0, 0.0))
    for two_sided in (ISO8608Road(), BumpRoad(track="left"),
                      ProfileRoad.from_arrays([0, 1, 2, 3], left=[0, 1, 0, 1],
                                              right=[1, 0, 1, 0], vehicle_speed=5.0)):  # fmt: skip
        with pytest.raises(ValueError, match=r"left and a right track: wheel 'spare' is at y = 0"):
            wheel_signals(two_sided, mixed, 1.0, 1e-3)
        with pytest.raises(ValueError, match=r"wheel 'spare'"):
            check_wheels(two_sided, mixed)
    wheel_signals(BumpRoad(), mixed, 1.0, 1e-3)  # both sides: every wheel meets it
    with pytest.raises(ValueError, match=r"wheel 'w': x = nan m"):
        wheel_signals(ZeroRoad(), (Wheel("w", math.nan, 0.0),), 1.0, 1e-3)
    with pytest.raises(ValueError, match=r"at least one wheel"):
        wheel_signals(ZeroRoad(), (), 1.0, 1e-3)
    # a two-track profile in memory has no centre track for a vehicle on the centre line
    two = ProfileRoad.from_arrays([0, 1, 2, 3], left=[0, 1, 0, 1], right=[1, 0, 1, 0])
    with pytest.raises(ValueError, match=r"heights is not given"):
        wheel_signals(two, QUARTER, 1.0, 1e-3)
    with pytest.raises(ValueError, match=r"heights is not given"):
        check_wheels(two.model_copy(update={"vehicle_speed": 5.0}), HALF)
    # fields
    p = _write(tmp_path / "p.csv", "t,z,L", [np.arange(5.0)] * 3)
    bad_fields: list[tuple[dict[str, Any], str]] = [
        ({"path": p, "left_column": "L"}, r"left_column and right_column go together"),
        ({"axis_values": (0, 1, 2, 3), "left_heights": (0, 0, 0, 0)},
         r"left_heights and right_heights go together"),
        ({"axis_values": (0, 1, 2, 3), "heights": (0, 0, 0, 0), "left_column": "L",
          "right_column": "R"}, r"CSV columns and need path"),
        ({"path": p, "left_heights": (0, 0, 0, 0, 0), "right_heights": (0, 0, 0, 0, 0)},
         r"in-memory tracks; with path give left_column"),
        ({"path": p, "left_column": "L", "right_column": "R"}, r"column 'R' not found"),
        ({"path": p, "axis": "distance", "speed": 5.0, "axis_column": "t",
          "vehicle_speed": 5.0}, r"vehicle_speed = 5\.0 m/s is for axis='time'"),
        ({"axis_values": (0, 1, 2, 3), "left_heights": (0, 0, 0), "right_heights": (0, 0, 0, 0)},
         r"'left_heights' has 3"),
    ]  # fmt: skip
    for kwargs, message in bad_fields:
        with pytest.raises(ValueError, match=message):
            ProfileRoad(**kwargs)
    bad_values: list[tuple[type[BaseModel], dict[str, Any], str]] = [
        (ISO8608Road, {"coherence": "gaussian"}, "coherence"),
        (ISO8608Road, {"coherence_rho": 0.0}, "coherence_rho"),
        (BumpRoad, {"track": "middle"}, "track"),
        (StepRoad, {"speed": 0.0}, "speed"),
        (SineRoad, {"speed": 61.0}, "speed"),
        (ProfileRoad, {"axis_values": (0, 1, 2, 3), "heights": (0, 0, 0, 0),
                       "vehicle_speed": -1.0}, "vehicle_speed"),
    ]  # fmt: skip
    for cls, kwargs, loc in bad_values:
        with pytest.raises(ValidationError) as exc:
            cls.model_validate(kwargs)
        assert [tuple(e["loc"]) for e in exc.value.errors()] == [(loc,)]
    assert BumpRoad(height=-0.5).height == -0.5  # the deepest pothole
    with pytest.raises(ValidationError, match="nonzero"):
        BumpRoad(height=0.0)
