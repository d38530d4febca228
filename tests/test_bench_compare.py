"""benchmarks/bench_compare.py: its statistics, its bad input, and one paired round."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "bench_compare", ROOT / "benchmarks" / "bench_compare.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_compare"] = module  # its dataclass looks its module up
    spec.loader.exec_module(module)
    return module


bench = _load()


def test_the_paired_interval_holds_the_ratio_and_shrinks_with_more_pairs() -> None:
    # candidate 10% slower in every pair, on a machine whose speed drifts 2x between pairs
    def rounds(n: int) -> list[list[tuple[float, float]]]:
        speeds = [1.5 + 0.5 * math.sin(1.3 * i) for i in range(n * 10)]
        return [
            [(1.1 * s * (1 + 0.02 * ((i + r) % 3 - 1)), s) for i, s in enumerate(speeds[r::n])]
            for r in range(n)
        ]

    few, many = bench.bootstrap_pairs(rounds(3)), bench.bootstrap_pairs(rounds(30))
    for low, high in (few, many):
        assert low <= 1.1 <= high
        assert low > 1.05 and high < 1.15  # the drift itself cancels in the pairs
    assert many[1] - many[0] <= few[1] - few[0]
    # unpaired, the same drift leaves a wide interval around the ratio of the medians
    cand = [c for r in rounds(30) for c, _ in r]
    base = [b for r in rounds(30) for _, b in r]
    low, high = bench.bootstrap_ratio(cand, base)
    assert low < 1.1 < high
    assert high - low > many[1] - many[0]


@pytest.mark.parametrize("field", ["rounds", "repeat", "workers"])
def test_a_count_below_one_is_refused(field: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match=f"--{field} = 0: must be 1 or more"):
        bench.main(["--baseline", str(ROOT), f"--{field}", "0"])


def test_a_checkout_without_its_own_environment_is_named() -> None:
    with pytest.raises(SystemExit, match="no .venv/bin/python"):
        bench.make_side(ROOT / "docs", None, None)


def test_one_round_of_paired_single_runs(capsys: pytest.CaptureFixture[str]) -> None:
    py = sys.executable
    code = bench.main(
        ["--baseline", str(ROOT), "--candidate", str(ROOT), "--candidate-python", py,
         "--baseline-python", py, "--only", "single", "--rounds", "1", "--repeat", "2"]
    )  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(bench.SINGLE) <= set(summary)
    for metric in bench.SINGLE:
        figure = summary[metric]
        low, high = figure["ratio_ci95"]
        assert 0.0 < low <= figure["ratio"] <= high
        assert 0.0 < figure["candidate_range"][0] <= figure["candidate"]
    # a 10 s run of the proposed controller at dt = 1e-4 s: recording costs time
    assert (
        summary["single_rec_cpu_s"]["candidate"] > 0.5 * summary["single_nonrec_cpu_s"]["candidate"]
    )
    assert summary["repeat"] == 2 and summary["rounds"] == 1
