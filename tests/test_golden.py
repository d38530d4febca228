"""Golden test: the results of today's code (commit d78617d), held fixed.

``tests/golden/cases.py`` recomputes, through the public API the refactor keeps, the
simulate runs of every example scenario with every controller, the paper study's
metrics, sub-grids of the shipped robustness sweeps (and the analysis of their saved
full tables), short tunes and the adapters' outputs; this file compares them with
``tests/golden/baseline_d78617d.json``, ``paper_metrics_d78617d.json`` and the
``sweep_*_d78617d.parquet`` tables written from that commit by ``scripts/make_golden.py``.

Exact, bit for bit, wherever the numbers come from the compiled fixed-step loop (RK4,
the sampled controller, the online metrics), from NumPy/pandas on its output (offline
metrics, sweep tables and their analysis) or from seeded searches over them (tuning),
and for the adapters' right-hand sides, outputs and the Gymnasium env (fixed-step
RK4) at given points: the same inputs give the same bits (checked across processes,
thread counts and a second checkout with its own compiled code). Toleranced only where
an adaptive or iterative solver lies between the code and the number (scipy
``solve_ivp``; python-control's ``find_eqpt``, whose root the linearisation is taken
at): there a last-bit change of the right-hand side (an operation reordered) moves the
solver's steps or iterates: measured at up to 1e-9 of a signal's range (each plant
constant moved by one ulp), so the tolerances (below) are 1e-7 to 1e-6, while a wrong
sign or a dropped term moves the results by O(1).

Checked: with a wrong sign (eq. 8's compression term of the ideal actuator), a dropped
term (the pressure disturbance of the valve's eq. 8) or a plant constant changed by
1e-6 relative (the tire damping) in src/pneumatic_suspension/plant.py, this test fails
(11, 2 and 19 of its tests; the dropped term only in the cases of the valve under the
paper's disturbances, which no example scenario or shipped sweep has).

``GOLDEN_FULL=1`` also runs the slow cases (``@pytest.mark.slow``): the full sweep tables
(660 runs of 10 s), ``pneumatic-suspension reproduce`` and every short tune.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from golden import cases
from golden.compare import SKIP, Tolerance, differences, report, table_differences

# -- tolerances (adaptive and iterative solvers only; see the module docstring) ---------
# Each is >= 100x what a 1-ulp change of a plant constant moves (measured on today's code
# with every plant constant moved one ulp up and down), and tight enough that a 1e-6
# relative change of one (the tire damping) still fails 141 python-control and 22 scipy
# numbers here (and every exact case); a wrong sign or a dropped term moves them by O(1).

#: solve_ivp trajectories (each state's row; u): 1e-7 of the row's largest |value|
#: (1-ulp change: <= 3e-10), 1e-15 absolute (the proposed loop's RBF weights stay ~1e-23).
TRAJECTORY = Tolerance(rtol=1e-7, floor=1e-7, atol=1e-15)
#: find_eqpt's root (mixed units: per entry): 1e-7 relative (1-ulp change: <= 1e-15),
#: 1e-11 absolute for the entries that are round-off around 0 (1-ulp change: <= 7e-15).
EQUILIBRIUM = Tolerance(rtol=1e-7, atol=1e-11)
#: Linearisations at that root (per entry): 1e-7 relative (1-ulp change: <= 1e-12), plus
#: 1e-11 of the row's largest entry for entries that are round-off (1e-24 where exactly 0).
LINEAR = Tolerance(rtol=1e-7, floor=1e-11)
#: Road frequency responses of those (each output's re or im over the frequencies): 1e-6
#: of the list's largest |value| (1-ulp change: <= 1e-9, the valve held open by the
#: disturbance; the high-gain loops make (j w I - A) ill-conditioned).
FREQUENCY = Tolerance(rtol=1e-6, floor=1e-6)


def adapter_rule(path: str) -> Tolerance | str | None:
    """How an adapter result at ``path`` (``"scipy.passive_ideal.y[2][7]"``) is compared:
    ``None`` (exactly), a tolerance or SKIP."""
    parts = re.sub(r"\[\d+\]", "", path).split(".") + ["", "", ""]
    section, case, key, sub = parts[:4]
    if section == "python_control" and case != "points":
        if key.startswith("linear_"):
            return LINEAR if sub in ("A", "B", "C", "D") else None
        if key == "equilibrium":
            return EQUILIBRIUM
        if key.startswith("frequency_response_"):
            return FREQUENCY
    if section == "scipy":
        if key == "nfev":  # the solver's step count: informational
            return SKIP
        if key in ("y", "u"):
            return TRAJECTORY
    return None


@pytest.fixture(scope="module")
def baseline() -> dict[str, Any]:
    doc = json.loads(cases.BASELINE_JSON.read_text(encoding="utf-8"))
    assert doc["commit"] == cases.BASELINE_COMMIT
    return dict(doc)


def check(expected: Any, actual: Any, what: str, rule: Any = None) -> None:
    diffs = differences(expected, actual, rule=rule)
    assert not diffs, report(diffs, what)


# -- the baseline itself ----------------------------------------------------------------


def test_the_cases_exist(baseline: dict[str, Any]) -> None:
    """The example scenarios and controllers the baseline ran are still there."""
    import pneumatic_suspension as ps

    assert baseline["scenarios"] == list(cases.SCENARIOS)
    assert baseline["controllers"] == list(cases.CONTROLLERS)
    for name in cases.SCENARIOS:
        assert (cases.SCENARIO_DIR / f"{name}.toml").is_file(), name
    missing = set(cases.CONTROLLERS) - set(ps.controller_names())
    assert not missing, f"controllers no longer registered: {sorted(missing)}"
    assert sorted(baseline["simulate"]) == sorted(cases.simulate_case_ids())
    for name in cases.SWEEPS:
        assert cases.table_path(name).is_file(), name


# -- (a) simulate ------------------------------------------------------------------------

GROUPS = sorted({i.split("/")[0] for i in cases.simulate_case_ids()})


@pytest.mark.parametrize("group", GROUPS)
def test_simulate(baseline: dict[str, Any], group: str) -> None:
    """Every example scenario with every controller, 1.5 s: exact."""
    ids = [i for i in cases.simulate_case_ids() if i.split("/")[0] == group]
    expected = {i: baseline["simulate"][i] for i in ids}
    check(expected, cases.simulate_cases(ids), f"simulate {group}")


# -- (b) the paper study -------------------------------------------------------------------


def test_paper_metrics() -> None:
    """The four 10 s runs of the paper study give ``metrics.json``'s metrics: exact."""
    saved = json.loads(cases.PAPER_JSON.read_text(encoding="utf-8"))
    check(saved["controllers"], cases.paper_metrics(), "paper metrics")


@pytest.mark.slow
def test_reproduce_writes_the_same_metrics_json(tmp_path: Path) -> None:
    """``pneumatic-suspension reproduce``'s whole ``metrics.json`` (claims included),
    but the run times: exact."""
    saved = json.loads(cases.PAPER_JSON.read_text(encoding="utf-8"))
    got = cases.reproduce_metrics(tmp_path)
    rule = lambda path: SKIP if path.split(".")[0] == "runtime_s" else None  # noqa: E731
    check(saved, got, "reproduce metrics.json", rule)


# -- (c) sweeps ----------------------------------------------------------------------------


def saved_table(name: str) -> pd.DataFrame:
    return pd.read_parquet(cases.table_path(name))


@pytest.mark.parametrize("name", cases.SWEEPS)
def test_sweep_subset(baseline: dict[str, Any], name: str) -> None:
    """Sub-grids of the shipped sweep (every controller, class and speed; 48 and 56 runs of
    10 s) by ``run_sweep``: the rows of the saved full table, exact."""
    got = cases.subset_sweep_table(name)
    ids = baseline["sweeps"][name]["subset_scenario_ids"]
    assert got["scenario_id"].tolist() == ids
    full = saved_table(name).set_index("scenario_id", drop=False)
    expected = full.loc[ids].reset_index(drop=True)
    diffs = table_differences(expected, got, ignore=cases.POSITION_COLUMNS)
    assert not diffs, report(diffs, f"sweep {name} (subset)")
    for column in ("controller.name", "road.road_class", "road.speed"):  # it spans them
        assert set(got[column]) == set(full[column]), column


def baseline_columns(expected: dict[str, Any], actual: dict[str, Any]) -> dict[str, Any]:
    """``actual``'s analysis frames cut to the columns the baseline's had, in its order
    (the summary gained columns since: the flagged runs' counts, tested in
    tests/test_sweep_report.py); a baseline column that is missing stays missing."""
    out: dict[str, Any] = {}
    for key, frame in actual.items():
        want = expected.get(key, {}).get("columns")
        if not want:
            out[key] = frame
            continue
        have = frame["columns"]
        keep = [have.index(c) for c in want if c in have]
        out[key] = {
            **frame,
            "columns": [have[i] for i in keep],
            "data": [[row[i] for i in keep] for row in frame["data"]],
            "dtypes": [frame["dtypes"][i] for i in keep],
        }
    return out


@pytest.mark.parametrize("name", cases.SWEEPS)
def test_sweep_analysis(baseline: dict[str, Any], name: str) -> None:
    """``summarize_sweep`` and ``relative_to_reference`` of the saved full table (what
    ``plot-sweep`` and ``robustness`` write): exact on the baseline's columns."""
    expected = baseline["sweeps"][name]["analysis"]
    got = cases.analysis_tables(saved_table(name))
    check(expected, baseline_columns(expected, got), f"sweep {name} analysis")


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("name", cases.SWEEPS)
def test_sweep_full(baseline: dict[str, Any], name: str) -> None:
    """The whole shipped sweep (240 and 420 runs of 10 s): the saved table, exact; and
    its analysis."""
    got = cases.full_sweep_table(name)
    diffs = table_differences(saved_table(name), got)
    assert not diffs, report(diffs, f"sweep {name}")
    expected = baseline["sweeps"][name]["analysis"]
    check(
        expected,
        baseline_columns(expected, cases.analysis_tables(got)),
        f"sweep {name} analysis of the recomputed table",
    )


# -- tuning --------------------------------------------------------------------------------


#: The valve's fields, which the ideal actuator's table carried before (unused) and has
#: no longer (each actuator model has its own table).
_VALVE_FIELDS = (
    "static_pressure", "supply_pressure", "atmospheric_pressure", "sonic_conductance",
    "exhaust_conductance", "critical_pressure_ratio", "laminar_pressure_ratio",
    "full_scale_voltage", "spool_time_constant", "spool_slew_rate", "dead_band",
)  # fmt: skip


def in_todays_schema(scenario: dict[str, Any]) -> dict[str, Any]:
    """A scenario file written by the baseline's code, as today's code writes the same
    scenario: the fields added since at their defaults (``vehicle``,
    ``simulation.command_delay``, ``sensors.preview_noise``, the sensor settings of the
    body's channels, ``manoeuvres``), the ideal actuator without the valve's fields, a
    controller's ``nominal_sprung_mass`` of 550 kg (Table 1's, the quarter car's nominal)
    written as unset, the controller's fields added since (its ablation switches, its
    settings for a car with several corners) at their defaults. No number of the
    baseline changes: only the file's shape."""
    from pneumatic_suspension.controllers.interface import ControllerConfig
    from pneumatic_suspension.vehicles import BODY_CHANNELS

    out = json.loads(json.dumps(scenario))
    out = {"vehicle": {"model": "quarter_car"}, **out}
    out["simulation"] = {**out["simulation"], "command_delay": 0}
    sensors = dict(out["sensors"])
    for kind in BODY_CHANNELS:
        sensors[kind] = 0.0
        sensors["bias"] = {**sensors["bias"], kind: 0.0}
        sensors["resolution"] = {**sensors["resolution"], kind: 0.0}
    sensors["preview_noise"] = 0.0
    out["sensors"] = sensors
    if out["actuator"].get("model") == "ideal":
        out["actuator"] = {k: v for k, v in out["actuator"].items() if k not in _VALVE_FIELDS}
    if out["controller"].get("nominal_sprung_mass") == 550.0:
        del out["controller"]["nominal_sprung_mass"]
    config = ControllerConfig.registry[out["controller"]["name"]]
    for key, value in config().model_dump(mode="json").items():
        if value is not None:  # (an unset field is not written)
            out["controller"].setdefault(key, value)
    out["manoeuvres"] = []
    return out


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=() if n in cases.QUICK_TUNES else pytest.mark.slow)
        for n in cases.TUNES
    ],
)
def test_short_tune(baseline: dict[str, Any], name: str) -> None:
    """One generation of every tuning file's search: ``tuning.json`` (every evaluation)
    and ``best_scenario.toml``, exact (the scenario file in today's schema:
    :func:`in_todays_schema`)."""
    assert baseline["tune"]["optimizer"] == cases.SHORT_OPTIMIZER
    expected = dict(baseline["tune"]["cases"][name])
    expected["best_scenario"] = in_todays_schema(expected["best_scenario"])
    got = cases.short_tune(name)
    check(expected, got, f"tune {name}")


# -- (d) adapters ----------------------------------------------------------------------------


def test_python_control(baseline: dict[str, Any]) -> None:
    """Equilibria, linearisations and road frequency responses (toleranced: at the root
    of find_eqpt); the systems at fixed points and the initial states (exact)."""
    got = {"python_control": cases.python_control_cases()}
    check(
        {"python_control": baseline["adapters"]["python_control"]},
        got,
        "python-control",
        adapter_rule,
    )


def _as_float32(value: Any) -> Any:
    """``value`` (nested lists of numbers) with each number rounded to float32."""
    if isinstance(value, list):
        return [_as_float32(v) for v in value]
    return float(np.float32(value))


def test_gym_env(baseline: dict[str, Any]) -> None:
    """200 steps of a fixed action sequence (observations, rewards, flags, states):
    exact (the env steps the plant with the simulator's fixed-step RK4). The observations
    are float32 now (stable-baselines3's spaces): each is the baseline's float64 value
    rounded to float32, exactly."""
    expected = {
        case: {k: _as_float32(v) if k == "obs" else v for k, v in run.items()}
        for case, run in baseline["adapters"]["gym"].items()
    }
    check(expected, cases.gym_cases(), "gym")


def test_scipy_ivp(baseline: dict[str, Any]) -> None:
    """solve_ivp on passive_rhs and proposed_closed_loop (toleranced: adaptive steps);
    the right-hand sides at fixed points (exact)."""
    got = {"scipy": cases.scipy_cases()}
    check({"scipy": baseline["adapters"]["scipy"]}, got, "scipy", adapter_rule)


# -- the comparison itself ---------------------------------------------------------------------


def test_the_comparison_sees_a_last_bit() -> None:
    """Exact means exact: one ulp anywhere is a difference; a tolerance lets only what
    it says through."""
    x = 0.1 + 0.2
    assert differences({"a": [1.0, x]}, {"a": [1.0, x]}) == []
    assert differences({"a": [1.0, x]}, {"a": [1.0, math.nextafter(x, 1.0)]})
    assert differences({"a": math.nan}, {"a": math.nan}) == []
    assert differences({"a": 0.0}, {"a": -0.0}) == []
    assert differences({"a": 1}, {"a": 1.0})  # int vs float
    assert differences({"a": 1.0}, {"a": 1.0, "b": 2.0})  # an added key
    assert adapter_rule("python_control.paper_proposed.linear_local.A[3]") is LINEAR
    assert adapter_rule("python_control.paper_proposed.linear_open.D[0][1]") is LINEAR
    assert adapter_rule("python_control.paper_proposed.linear_local.states[0]") is None
    assert adapter_rule("python_control.paper_proposed.equilibrium.states[2]") is EQUILIBRIUM
    assert adapter_rule("python_control.paper_proposed.frequency_response_open.F_t.re") is FREQUENCY
    assert adapter_rule("python_control.paper_proposed.x0[1]") is None
    assert adapter_rule("python_control.points.valve[0].plant_dynamics") is None
    assert adapter_rule("scipy.proposed_closed_loop.y[4]") is TRAJECTORY
    assert adapter_rule("scipy.proposed_closed_loop.rhs_at_points[0]") is None
    assert adapter_rule("scipy.passive_valve.nfev") == SKIP
    assert adapter_rule("gym.default.obs[3]") is None
    tol = Tolerance(rtol=1e-7)
    assert differences([1.0, 2.0], [1.0, 2.0 + 1e-8], rule=lambda p: tol) == []
    assert differences([1.0, 2.0], [1.0, 2.0 + 1e-6], rule=lambda p: tol)
    table = saved_table("robustness").head(3)
    assert table_differences(table, table.copy()) == []
    nudged = table.copy()
    column = nudged["steady.rms_acc"].to_numpy(copy=True)
    column[1] = math.nextafter(float(column[1]), 0.0)
    nudged["steady.rms_acc"] = column
    assert len(table_differences(table, nudged)) == 1
    renamed = table.copy()
    renamed.loc[2, "status"] = "ppf"
    assert len(table_differences(table, renamed)) == 1
    assert table_differences(table, table.drop(columns=["road_seed"]))
