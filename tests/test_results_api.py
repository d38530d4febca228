"""A result as a user handles it: metric windows (one vocabulary, no silent numbers),
its printed summary, plots of several runs on one figure, and the MATLAB / Parquet export."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest

import pneumatic_suspension as ps
from conftest import scenario
from pneumatic_suspension.cli import main
from pneumatic_suspension.metric_registry import MIN_WINDOW_DURATION, resolve_window
from pneumatic_suspension.result import SimulationResult

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def run3() -> SimulationResult:
    """3 s of the passive car at dt = 1 ms on the default road; steady from 0.4 s."""
    return ps.simulate(scenario(metrics={"steady_start": 0.4}), duration=3.0, dt=1e-3)


@pytest.fixture(scope="module")
def run2() -> SimulationResult:
    """2 s with the steady window from 2 s: one recorded sample in it (t = 2 s)."""
    return ps.simulate(scenario(metrics={"steady_start": 2.0}), duration=2.0, dt=1e-3)


# -- windows ------------------------------------------------------------------------------
def test_named_windows_and_pairs_are_one_vocabulary(run3: SimulationResult) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 2.6 s and 3 s windows: long enough, no warning
        steady = run3.metrics("steady")
        assert steady == run3.metrics((0.4, math.inf))
        assert run3.metrics("full") == run3.metrics() == run3.metrics(None)
        assert run3.metrics("full") == run3.metrics((0.0, 3.0))
    assert steady["window_start"] == pytest.approx(0.4) and steady["window_end"] == 3.0
    assert steady["n_samples"] == 2601
    assert resolve_window("steady", 0.4) == ("steady", (0.4, math.inf))
    assert resolve_window((2, 3), 0.4) == ("2-3", (2.0, 3.0))
    bad_windows = [
        ("stead", "not a window"),
        ((3.0, 2.0), "its start must not be after"),
        ((1.0, 1.0), "empty"),
        ((-1.0, 2.0), "0 <= start"),
        ((1.0,), "not a"),
    ]
    for bad, why in bad_windows:
        with pytest.raises(ValueError, match=why):
            run3.metrics(bad)  # type: ignore[arg-type]


def test_a_window_of_one_sample_is_an_error_never_a_number(run2: SimulationResult) -> None:
    with pytest.raises(ValueError, match=r"window steady \(\[2, inf\] s\) holds 1 recorded"):
        run2.metrics("steady")
    with pytest.raises(ValueError, match="holds 0 recorded sample"):
        run2.metrics((2.5, 4.0))
    offline, notes = run2.metrics_by_window()
    assert offline["steady"] is None and offline["full"] is not None
    assert any("metrics[steady] not computed" in n for n in notes)
    # the compiled loop's steady window: the count, and no averages of one sample
    assert run2.online_metrics["steady"] == {"n_samples": 1.0}


def test_a_window_cut_short_by_the_run_warns(run2: SimulationResult) -> None:
    with pytest.warns(ps.MetricWindowWarning, match=r"window 0-5 is cut short: it ends at 5 s"):
        m = run2.metrics((0.0, 5.0))
    assert m["window_end"] == 2.0  # the numbers are those of the samples there are
    early = SimulationResult(run2.scenario, dict(run2.signals), status="ppf", stop_time=2.0)
    with pytest.warns(ps.MetricWindowWarning, match=r"full is cut short: the run stopped at"):
        early.metrics("full")


def test_a_window_shorter_than_the_weightings_band_warns(run3: SimulationResult) -> None:
    assert pytest.approx(2.5) == MIN_WINDOW_DURATION  # one period of Wk's f1 = 0.4 Hz
    with pytest.warns(ps.MetricWindowWarning, match=r"window 1-2 spans 1 s, less than one"):
        run3.metrics((1.0, 2.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run3.metrics((0.5, 3.0))  # 2.5 s: long enough


def _cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_every_command_takes_the_same_windows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        '[controller]\nname = "passive"\n[simulation]\nduration = 3.0\ndt = 1e-3\n'
        "[metrics]\nsteady_start = 0.5\n",
        encoding="utf-8",
    )
    a, b = tmp_path / "a", tmp_path / "b"
    for out, ctrl in ((a, "passive"), (b, "backstepping")):
        args = ("--controller", ctrl, "--window", "0.2", "2.9", "--window", "steady")
        code, _, err = _cli(capsys, "simulate", path, "--out", out, *args, "--no-plots")
        assert code == 0, err
    for window in (["0.2", "2.9"], ["0.2-2.9"], ["steady"], ["full"]):
        code, out, err = _cli(capsys, "compare", a, b, "--window", *window, "--no-page")
        assert code == 0, err
        assert out.startswith(f"window {'0.2-2.9' if '0.2' in window[0] else window[0]};")
    code, _, err = _cli(capsys, "compare", a, b, "--window", "2", "3", "--no-page")
    assert code == 2 and "no metrics for window '2-3'" in err and "simulate --window" in err
    code, _, err = _cli(capsys, "compare", a, b, "--window", "soon", "--no-page")
    assert code == 2 and "--window soon: not a window" in err and "steady" in err
    code, _, err = _cli(
        capsys, "simulate", path, "--out", tmp_path / "c", "--window", "1", "2", "3"
    )
    assert code == 2 and "--window 1 2 3: not a window" in err and not (tmp_path / "c").exists()


# -- the summary ----------------------------------------------------------------------------
def test_print_shows_a_summary_not_the_arrays(run3: SimulationResult) -> None:
    text = repr(run3)
    assert str(run3) == text and "\n" not in text and len(text) < 400
    full = run3.online_metrics["full"]
    assert text == (
        "SimulationResult(scenario='scenario', controller='passive', status='ok', "
        f"t = 0 .. 3 s, 3001 samples of {len(run3.signals)} signals; full: "
        f"rms_acc={full['rms_acc']:.4g}, rms_acc_weighted={full['rms_acc_weighted']:.4g}, "
        f"max_abs_rsd={full['max_abs_rsd']:.4g}, max_abs_rtf={full['max_abs_rtf']:.4g})"
    )
    assert "array" not in text


# -- several runs on one figure ---------------------------------------------------------------
def test_plot_comparison_overlays_runs_on_one_set_of_axes(
    run3: SimulationResult, run2: SimulationResult
) -> None:
    from matplotlib.figure import Figure

    fig = ps.plot_comparison([run3, run2], ["z_s", "u"], labels=["3 s", "2 s"], fig=Figure())
    assert len(fig.axes) == 2
    for ax in fig.axes:
        lines = ax.get_lines()
        assert [ln.get_label() for ln in lines] == ["3 s", "2 s"]
        np.testing.assert_array_equal(lines[0].get_xdata(), run3.t)
    np.testing.assert_array_equal(fig.axes[0].get_lines()[1].get_ydata(), run2["z_s"])
    # result.plot into the same figure or axes overlays instead of stacking new axes
    run3.plot(["z_s", "u"], fig=fig, label="again")
    run2.plot(["z_s", "u"], ax=fig.axes, label="and again")
    assert len(fig.axes) == 2 and len(fig.axes[1].get_lines()) == 4
    single = Figure()
    ax = single.add_subplot()
    run3.plot(["z_s"], ax=ax)
    run2.plot(["z_s"], ax=ax)
    assert single.axes == [ax] and len(ax.get_lines()) == 2
    with pytest.raises(ValueError, match="2 Axes given for 1 signals"):
        run3.plot(["z_s"], ax=fig.axes)
    with pytest.raises(ValueError, match="signals nope were not recorded"):
        ps.plot_comparison([run3], ["nope"], fig=Figure())
    default = ps.plot_comparison([run3, run2], ["z_s"], fig=Figure())
    assert [ln.get_label() for ln in default.axes[0].get_lines()] == [
        "scenario (passive)",
        "scenario (passive)",
    ]


# -- export -----------------------------------------------------------------------------------
def test_to_mat_round_trips_through_scipy_loadmat(run3: SimulationResult, tmp_path: Path) -> None:
    from scipy.io import loadmat

    path = run3.to_mat(tmp_path / "run.mat")
    mat = loadmat(path, squeeze_me=True, struct_as_record=False)
    for name, values in run3.signals.items():
        np.testing.assert_array_equal(mat[name], values)
    meta = mat["metadata"]
    assert meta.scenario == "scenario" and meta.controller == "passive" and meta.status == "ok"
    assert meta.stop_time == 3.0 and meta.version == ps.__version__
    assert ps.load_scenario(_toml(tmp_path, meta.scenario_toml)) == run3.scenario
    online = mat["online_metrics"]
    assert online.steady.rms_acc == run3.online_metrics["steady"]["rms_acc"]
    assert online.full.n_samples == 3001


def _toml(folder: Path, text: str) -> Path:
    path = folder / "from_mat.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_to_parquet_round_trips_with_metadata(run3: SimulationResult, tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    path = run3.to_parquet(tmp_path / "run.parquet")
    df = pd.read_parquet(path)
    assert list(df.columns) == list(run3.signals)
    for name, values in run3.signals.items():
        np.testing.assert_array_equal(df[name].to_numpy(), values)
    meta = pq.read_schema(path).metadata
    assert meta[b"pneumatic_suspension.version"].decode() == ps.__version__
    assert meta[b"pneumatic_suspension.status"] == b"ok"
    text = meta[b"pneumatic_suspension.scenario_toml"].decode()
    assert ps.load_scenario(_toml(tmp_path, text)) == run3.scenario
