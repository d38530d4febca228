"""The ISO 8608 profile cache: the same heights as a fresh synthesis, bit for bit, and
bounded in memory."""

from __future__ import annotations

import numpy as np
import pytest

from pneumatic_suspension import roads
from pneumatic_suspension.roads import PROFILE_CACHE, ISO8608Road, ProfileCache


def _fresh(road: ISO8608Road) -> tuple[np.ndarray, float]:
    """The profile synthesised now, bypassing the cache."""
    return road._synthesise()


@pytest.mark.parametrize(
    "fields",
    [{"road_class": "B", "seed": 3}, {"road_class": "E", "seed": 2**62, "length": 321.5,
                                      "n_min": 0.05, "n_max": 7.0, "waviness": 2.5}],
)  # fmt: skip
def test_a_cached_road_has_the_heights_of_a_fresh_one_bit_for_bit(fields: dict) -> None:
    PROFILE_CACHE.clear()
    road = ISO8608Road(**fields)
    first = road.build(2.0, 1e-4)  # synthesised, stored
    again = ISO8608Road(**{**fields, "speed": 7.0, "lead_in": 1.0}).build(2.0, 1e-4)
    assert again.table is first.table  # speed and lead-in share the profile
    table, dx = _fresh(road)
    assert np.array_equal(first.table, table) and first.dt == dx
    h, slope, dx2 = road.heights()
    assert np.array_equal(h, table[:, 0]) and np.array_equal(slope, table[:, 1])
    assert dx2 == dx
    h[:] = 1.0  # heights() hands out copies: the shared table is untouched
    assert np.array_equal(road.build(2.0, 1e-4).table, table)


def test_another_seed_or_class_is_another_road() -> None:
    base = ISO8608Road(road_class="B", seed=1).build(1.0, 1e-4).table
    for other in (ISO8608Road(road_class="B", seed=2), ISO8608Road(road_class="C", seed=1)):
        assert not np.array_equal(other.build(1.0, 1e-4).table, base)


def test_the_cache_is_bounded_by_bytes_least_recently_used_first(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    one = ISO8608Road(length=100.0, seed=0)._synthesise()[0].nbytes  # 8000 points: 128 kB
    cache = ProfileCache(max_bytes=3 * one)
    monkeypatch.setattr(roads, "PROFILE_CACHE", cache)
    made = []
    for seed in range(6):
        road = ISO8608Road(length=100.0, seed=seed)
        road.build(1.0, 1e-4)
        made.append(road)
        assert cache.nbytes <= cache.max_bytes
    assert len(cache) == 3 and cache.nbytes == 3 * one
    keys = [r.profile_key() for r in made]
    assert list(cache._entries) == keys[3:]  # the oldest dropped
    made[3].build(1.0, 1e-4)  # a hit makes seed 3 the newest
    ISO8608Road(length=100.0, seed=99).build(1.0, 1e-4)
    assert list(cache._entries) == [
        keys[5],
        keys[3],
        ISO8608Road(length=100.0, seed=99).profile_key(),
    ]
    big = ISO8608Road(length=1000.0, seed=0)  # larger than the whole budget
    table = big.build(1.0, 1e-4).table
    assert table.nbytes > cache.max_bytes and big.profile_key() not in cache._entries
    assert np.array_equal(table, big._synthesise()[0])


def test_threads_asking_for_a_road_being_synthesised_wait_for_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two threads on one road: one synthesis, both get its table; a synthesis that
    fails lets the waiting thread synthesise the road itself."""
    import threading

    cache = ProfileCache(max_bytes=2**26)
    road = ISO8608Road(length=100.0, seed=5)
    started, release = threading.Event(), threading.Event()
    calls: list[int] = []

    def slow() -> tuple[np.ndarray, float]:
        calls.append(1)
        started.set()
        release.wait(10.0)
        return road._synthesise()

    got: list[tuple[np.ndarray, float]] = []
    first = threading.Thread(target=lambda: got.append(cache.get(road.profile_key(), slow)))
    first.start()
    assert started.wait(10.0)
    second = threading.Thread(target=lambda: got.append(cache.get(road.profile_key(), slow)))
    second.start()
    second.join(0.2)
    assert second.is_alive()  # waiting for the first thread's synthesis
    release.set()
    first.join(10.0)
    second.join(10.0)
    assert len(calls) == 1 and len(got) == 2 and got[0][0] is got[1][0]
    assert np.array_equal(got[0][0], road._synthesise()[0])

    def failing() -> tuple[np.ndarray, float]:
        started.set()
        release.wait(10.0)
        raise RuntimeError("synthesis failed")

    other = ISO8608Road(length=100.0, seed=6)
    started.clear()
    release.clear()
    errors: list[BaseException] = []

    def owner() -> None:
        try:
            cache.get(other.profile_key(), failing)
        except RuntimeError as exc:
            errors.append(exc)

    a = threading.Thread(target=owner)
    a.start()
    assert started.wait(10.0)
    waited: list[tuple[np.ndarray, float]] = []
    b = threading.Thread(target=lambda: waited.append(cache.get(other.profile_key(),
                                                                other._synthesise)))  # fmt: skip
    b.start()
    release.set()
    a.join(10.0)
    b.join(10.0)
    assert len(errors) == 1 and np.array_equal(waited[0][0], other._synthesise()[0])
    assert other.profile_key() in cache._entries and not cache._making
