"""``compare`` and the spectra: the PSD against Parseval and a sine, the table's % only
where a ratio means something, the page's figures and what is refused."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pneumatic_suspension import cli, metric_registry
from pneumatic_suspension.comparison import (
    COMPARE_FILES,
    _envelope,
    comparison_table,
    load_runs,
    read_signals,
)
from pneumatic_suspension.spectra import acceleration_psd, run_spectrum


def test_psd_integrates_to_the_variance_and_finds_a_sine() -> None:
    """Parseval: the one-sided PSD integrates to the variance (white noise and a sine);
    a sine of amplitude A at f0 puts A^2 / 2 within a few bins of f0."""
    rng = np.random.default_rng(1)
    fs, n = 1000.0, 40_000
    t = np.arange(n) / fs
    noise = rng.normal(0.0, 0.3, n)
    f, psd = acceleration_psd(t, noise)
    assert np.trapezoid(psd, f) == pytest.approx(np.var(noise), rel=0.02)
    # white noise: flat at 2 sigma^2 / fs
    assert np.mean(psd[(f > 10) & (f < 400)]) == pytest.approx(2 * 0.09 / fs, rel=0.05)
    sine = 2.0 * np.sin(2 * math.pi * 7.0 * t) + 5.0  # the mean is removed
    f, psd = acceleration_psd(t, sine)
    assert f[np.argmax(psd)] == pytest.approx(7.0, abs=f[1])
    near = np.abs(f - 7.0) <= 4 * f[1]
    assert np.trapezoid(psd[near], f[near]) == pytest.approx(2.0**2 / 2.0, rel=0.02)
    with pytest.raises(ValueError, match="not uniformly spaced"):
        acceleration_psd(np.r_[t[:100], t[101:200]], sine[:199])
    assert run_spectrum("x", t, sine, (39.99, math.inf)) is None  # too few samples


def test_envelope_keeps_the_peaks_and_the_end() -> None:
    t = np.linspace(0.0, 10.0, 100_003)
    y = np.sin(3.0 * t) + np.where(np.abs(t - 4.321) < 1e-4, 5.0, 0.0)  # one spike
    tt, yy = _envelope(t, y)
    assert yy.size < 9000 and yy.max() == y.max() and yy.min() == y.min()
    assert tt[-1] == t[-1] and np.all(np.diff(tt) >= 0.0)


def test_ratio_only_for_magnitudes() -> None:
    kinds = {m.name: m.kind for m in metric_registry.METRICS}
    assert set(metric_registry.RATIO_METRIC_KEYS) == {k for k, v in kinds.items() if v == "value"}
    assert "ppf_min_margin" in metric_registry.TABLE_METRIC_KEYS
    assert "ppf_min_margin" not in metric_registry.RATIO_METRIC_KEYS
    for name in ("ppf_violated", "rsd_within_limit", "n_samples", "window_start"):
        assert name not in metric_registry.TABLE_METRIC_KEYS


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("compare")
    sc = root / "sc.toml"
    sc.write_text(
        'base = "paper"\n[simulation]\nduration = 3.0\ndt = 5e-4\n[metrics]\nsteady_start = 0.5\n',
        encoding="utf-8",
    )
    out = []
    for ctrl in ("passive", "proposed", "skyhook"):
        folder = root / ctrl
        argv = ["simulate", str(sc), "--out", str(folder), "--controller", ctrl, "--no-plots"]
        assert cli.main(argv) == 0
        out.append(folder)
    return out


def test_table_against_the_metrics_files(runs: list[Path]) -> None:
    import json

    loaded = load_runs(runs)
    assert [r.label for r in loaded] == ["passive (passive)", "proposed (proposed)",
                                         "skyhook (skyhook)"]  # fmt: skip
    rows = {r[0]: r for r in comparison_table(loaded, "steady", "passive (passive)")}
    docs = [json.loads((p / "metrics.json").read_text())["metrics"]["steady"] for p in runs]
    base, prop = docs[0]["rms_acc_wk"], docs[1]["rms_acc_wk"]
    assert rows["rms_acc_wk"][:2] == ["rms_acc_wk", "m/s^2"]
    assert float(rows["rms_acc_wk"][3]) == pytest.approx(prop, rel=1e-3)
    assert float(rows["rms_acc_wk"][5]) == pytest.approx(100 * (prop - base) / base, rel=1e-3)
    assert rows["ppf_min_margin"][5:] == ["-", "-"]  # a margin: no ratio
    assert rows["rms_u"][5:] == ["n/a", "n/a"]  # passive's 0 V: no ratio either
    assert "ppf_violated" not in rows and "n_samples" not in rows


def test_compare_writes_the_page_all_or_nothing(
    runs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "page"
    assert cli.main(["compare", *map(str, runs), "--window", "steady", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| ppf_min_margin | m |" in printed and "Units:" in printed
    assert sorted(p.name for p in out.iterdir()) == sorted(COMPARE_FILES)
    page = (out / "report.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == 2 and 'data-table="comparison"' in page
    signals = read_signals(runs[0])
    assert signals is not None and signals["t"].size == 6001
    # a run that recorded nothing: its online metrics are in the table, it is in no figure
    quiet = tmp_path / "quiet"
    sc = runs[0].parent / "sc.toml"
    assert cli.main(["simulate", str(sc), "--out", str(quiet), "--record-every", "0"]) == 0
    assert read_signals(quiet) is None
    capsys.readouterr()
    code = cli.main(["compare", str(runs[0]), str(quiet), "--window", "full", "--out", str(out)])
    assert code == 0
    assert "| rms_acc | m/s^2 |" in capsys.readouterr().out
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Not in the spectrum (too few recorded samples): quiet (" in page
    code = cli.main(["compare", str(runs[0]), str(quiet), "--window", "0-1", "--out", str(out)])
    assert code == 2  # no online metrics for other windows
    assert "passive/metrics.json: no metrics for window '0-1'" in capsys.readouterr().err
    # a bad folder among them: an error naming it, nothing written
    bad = tmp_path / "bad"
    code = cli.main(["compare", str(runs[0]), str(tmp_path / "none"), "--out", str(bad)])
    assert code == 2 and not bad.exists()
    assert "none/metrics.json: no such file" in capsys.readouterr().err
