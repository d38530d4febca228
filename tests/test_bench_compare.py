"""benchmarks/bench_compare.py: its statistics, its bad input, and one paired round."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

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
        # the drift cancels in the pairs (the ratio of the medians, unpaired, would give
        # 0.88-1.37 from the 3 rounds)
        assert low > 1.05 and high < 1.15
    assert many[1] - many[0] <= few[1] - few[0]


@pytest.mark.parametrize("field", ["rounds", "repeat", "batch-repeat", "workers"])
def test_a_count_below_one_is_refused(field: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match=f"--{field} = 0: must be 1 or more"):
        bench.main(["--baseline", str(ROOT), f"--{field}", "0"])


def test_a_checkout_without_its_own_environment_is_named() -> None:
    with pytest.raises(SystemExit, match="no .venv/bin/python"):
        bench.make_side(ROOT / "docs", None, None)


def _one_round(extra: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    py = sys.executable
    code = bench.main(
        ["--baseline", str(ROOT), "--candidate", str(ROOT), "--candidate-python", py,
         "--baseline-python", py, "--rounds", "1", *extra]
    )  # fmt: skip
    assert code == 0
    return dict(json.loads(capsys.readouterr().out.strip().splitlines()[-1]))


def _check(figure: dict[str, Any]) -> None:
    low, high = figure["ratio_ci95"]
    assert 0.0 < low <= figure["ratio"] <= high
    for side in ("candidate", "baseline"):
        lo, hi = figure[f"{side}_range"]
        assert 0.0 < lo <= figure[side] <= hi


def test_one_round_of_paired_single_runs(capsys: pytest.CaptureFixture[str]) -> None:
    summary = _one_round(["--only", "single", "--repeat", "2"], capsys)
    assert summary["repeat"] == {"nonrec": 2, "rec": 2}
    assert set(bench.SINGLE) <= set(summary) and "batch_rate" not in summary
    for metric in bench.SINGLE:
        _check(summary[metric])
    # a 10 s run of the proposed controller at dt = 1e-4 s takes 0.01-10 s here
    assert 0.01 < summary["single_rec_cpu_s"]["candidate"] < 10.0


def test_one_round_of_paired_batches(capsys: pytest.CaptureFixture[str]) -> None:
    summary = _one_round(["--only", "batch", "--batch-repeat", "1", "--workers", "1"], capsys)
    assert summary["repeat"] == {"batch": 1}
    for metric in ("batch_rate", "batch_rate_cpu"):
        _check(summary[metric])
        # 56 runs of 10 s simulated: at least as fast as real time, on any machine
        assert summary[metric]["candidate"] > 1.0
        assert summary[metric]["lower_is_better"] is False
