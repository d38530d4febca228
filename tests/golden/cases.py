"""The golden cases: results of the package computed through its stable public API only.

What the refactor of the package's internals must leave unchanged, number for number
(``tests/test_golden.py`` compares them with ``baseline_d78617d.json`` and the tables
saved beside it; ``scripts/make_golden.py`` writes those from the code installed):

* ``simulate`` - every example scenario (``examples/scenarios/*.toml``) with every
  built-in controller, 1.5 s at the scenario's own ``dt``: status, online and offline
  metrics and a fingerprint of every recorded signal (:func:`fingerprint`); with every
  controller too faults.toml with its faults inside the short run and real_valve.toml
  under the paper's disturbances; a few variants (``record_every``, a sample period of
  5 dt, an initial state);
* ``paper`` - the four runs of the paper study (10 s), metrics as ``reproduce`` writes
  them into ``metrics.json`` (:func:`paper_metrics`);
* ``sweeps`` - ``run_sweep`` on the shipped robustness sweeps: the full tables (slow) or
  sub-grids of them (:data:`SWEEP_SUBSETS`), and the analysis tables
  (``summarize_sweep``, ``relative_to_reference``) of the saved full tables;
* ``tune`` - a short ``run_tune`` (one generation) of every ``examples/sweeps/tune*.toml``;
* ``adapters`` - python-control (equilibria, linearisations, road frequency responses,
  the plant system at fixed points), the Gymnasium env (200 steps of a fixed action
  sequence) and scipy ``solve_ivp`` on the scipy right-hand sides.

Only what the refactor keeps is used: ``load_scenario``, ``paper_scenario``,
``simulate``, the result's ``signals``, ``online_metrics``, ``metrics(window)``,
``status``; ``sweeps.load_sweep`` / ``run_sweep`` / ``run_tune`` / ``summarize_sweep`` /
``relative_to_reference``; ``adapters.python_control``, ``adapters.gym_env``,
``adapters.scipy_ivp``. Every value is a plain Python value (floats as floats, so JSON
keeps them repr-exact; NaN as NaN), arrays as lists.
"""

from __future__ import annotations

import math
import tempfile
import tomllib
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

import pneumatic_suspension as ps

FloatArray = npt.NDArray[np.float64]
Case = dict[str, Any]

GOLDEN_DIR = Path(__file__).resolve().parent
REPO = GOLDEN_DIR.parents[1]
SCENARIO_DIR = REPO / "examples" / "scenarios"
SWEEP_DIR = REPO / "examples" / "sweeps"

#: The commit the saved results were computed with.
BASELINE_COMMIT = "d78617d"
BASELINE_JSON = GOLDEN_DIR / f"baseline_{BASELINE_COMMIT}.json"
PAPER_JSON = GOLDEN_DIR / f"paper_metrics_{BASELINE_COMMIT}.json"


def table_path(sweep: str) -> Path:
    """Where the full results table of the shipped sweep ``sweep`` is saved."""
    return GOLDEN_DIR / f"sweep_{sweep}_{BASELINE_COMMIT}.parquet"


# -- (a) simulate ------------------------------------------------------------------------

#: The example scenarios (``examples/scenarios/NAME.toml``) at the baseline commit.
SCENARIOS = (
    "bump",
    "faults",
    "iso_c_baselines",
    "iso_c_highway",
    "paper",
    "real_valve",
    "real_valve_saturation_aware",
)
#: The built-in controllers at the baseline commit (``ps.controller_names()`` then).
CONTROLLERS = (
    "backstepping",
    "eso_backstepping",
    "groundhook",
    "hybrid",
    "lqr",
    "passive",
    "proposed",
    "saturation_aware",
    "skyhook",
)
SHORT_DURATION = 1.5  # s, each run of the simulate cases
#: s: the "steady" window of the short runs (every scenario's own starts at or after
#: 1.5 s, where that window would be empty)
SHORT_STEADY_START = 0.75
N_PICKS = 25  # samples of each signal in its fingerprint

#: faults.toml's three faults moved into the short run (its own start at 3, 5 and 7 s).
EARLY_FAULTS = [
    {"type": "sensor_frozen", "channel": "z_u_ddot", "time": 0.3, "duration": 0.3},
    {"type": "leak", "time": 0.6, "conductance": 5.0e-10},
    {"type": "supply_lost", "time": 0.9, "decay_time": 0.2},
]


def plain(value: Any) -> Any:
    """``value`` as plain Python (dict, list, float, int, bool, str, None)."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if isinstance(value, complex | np.complexfloating):
        return [float(value.real), float(value.imag)]
    if value is None or isinstance(value, str):
        return value
    if value is pd.NA or value is pd.NaT:
        return None
    raise TypeError(f"no plain form for {type(value).__name__}: {value!r}")


def fingerprint(x: npt.ArrayLike) -> dict[str, Any]:
    """A recorded signal in a few numbers: its length, its values at ``N_PICKS`` evenly
    spaced sample indices (first and last included), and the exactly rounded sums
    (``math.fsum``: independent of the summation order) of its finite values and of
    their squares, with the count of the non-finite ones."""
    a = np.asarray(x, dtype=np.float64).ravel()
    n = int(a.size)
    picks = np.unique(np.linspace(0, max(n - 1, 0), N_PICKS).round().astype(np.int64))
    picks = picks[:n]
    finite = a[np.isfinite(a)]
    return {
        "n": n,
        "at": plain(a[picks]),
        "sum": math.fsum(finite.tolist()),
        "sum_sq": math.fsum((finite * finite).tolist()),
        "n_nonfinite": n - int(finite.size),
    }


def run_record(run: Callable[[], Any]) -> Case:
    """What a run gives: status, stop time, message, online metrics (both windows),
    offline metrics (``full``, ``steady``) and a fingerprint of every recorded signal;
    or ``{"refused": message}`` if the scenario or controller refuses to run."""
    try:
        r = run()
    except (ValueError, ps.ScenarioError) as exc:  # validation (ScenarioError is one)
        return {"refused": f"{type(exc).__name__}: {exc}"}
    offline: dict[str, Any] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # short windows warn (MetricWindowWarning)
        for window in ("full", "steady"):
            try:
                offline[window] = plain(r.metrics(window))
            except ValueError as exc:  # fewer than 2 samples in the window
                offline[window] = {"error": str(exc)}
    return {
        "status": r.status,
        "stop_time": float(r.stop_time),
        "message": r.message,
        "online": plain(r.online_metrics),
        "offline": offline,
        "signals": {name: fingerprint(v) for name, v in r.signals.items()},
    }


def short_scenario(name: str) -> ps.Scenario:
    """``examples/scenarios/NAME.toml`` with the short runs' steady window."""
    sc = ps.load_scenario(SCENARIO_DIR / f"{name}.toml")
    return sc.with_updates({"metrics.steady_start": SHORT_STEADY_START})


def simulate_case_ids() -> list[str]:
    """Every simulate case: ``SCENARIO/CONTROLLER`` for each example scenario and
    built-in controller, then the variants (:func:`simulate_case`)."""
    ids = [f"{s}/{c}" for s in SCENARIOS for c in CONTROLLERS]
    ids += [f"faults_early/{c}" for c in CONTROLLERS]
    ids += [f"real_valve_disturbed/{c}" for c in CONTROLLERS]
    ids += [f"variants/{v}" for v in VARIANTS]
    return ids


VARIANTS = (
    "paper_proposed_record_every_7",
    "paper_proposed_sample_5dt",
    "real_valve_lqr_sample_5dt",
    "paper_proposed_initial_state",
)


def simulate_case(case_id: str) -> Case:
    """One simulate case (:func:`simulate_case_ids`). The scenario's own controller runs
    with the scenario's settings of it; any other by name (its defaults)."""
    group, controller = case_id.split("/")
    if group == "variants":
        return _variant(controller)
    if group == "faults_early":
        sc = short_scenario("faults").with_updates({"faults": EARLY_FAULTS})
    elif group == "real_valve_disturbed":  # the valve under the paper's disturbances
        disturbances = ps.paper_scenario("proposed").disturbances.model_dump()
        sc = short_scenario("real_valve").with_updates({"disturbances": disturbances})
    else:
        sc = short_scenario(group)
    own = None if controller == sc.controller.name else controller
    return run_record(
        lambda: ps.simulate(sc, controller=own, duration=SHORT_DURATION, on_error="return")
    )


def _variant(name: str) -> Case:
    paper = short_scenario("paper")
    if name == "paper_proposed_record_every_7":
        return run_record(
            lambda: ps.simulate(paper, duration=SHORT_DURATION, record_every=7, on_error="return")
        )
    if name == "paper_proposed_sample_5dt":
        sc = paper.with_updates({"simulation.sample_period": 5.0e-4})
        return run_record(lambda: ps.simulate(sc, duration=SHORT_DURATION, on_error="return"))
    if name == "real_valve_lqr_sample_5dt":
        sc = short_scenario("real_valve").with_updates({"simulation.sample_period": 5.0e-4})
        return run_record(
            lambda: ps.simulate(sc, controller="lqr", duration=SHORT_DURATION, on_error="return")
        )
    if name == "paper_proposed_initial_state":
        return run_record(
            lambda: ps.simulate(
                paper,
                duration=SHORT_DURATION,
                initial_state=[0.02, -0.1, 0.004, 0.3, 2.0e4],
                on_error="return",
            )
        )
    raise KeyError(name)


def simulate_cases(ids: Iterable[str] | None = None) -> dict[str, Case]:
    return {i: simulate_case(i) for i in (simulate_case_ids() if ids is None else ids)}


# -- (b) the paper study -------------------------------------------------------------------

PAPER_CONTROLLERS = ("passive", "backstepping", "eso_backstepping", "proposed")
PAPER_STEADY_START = 2.0  # s, the study's steady window: t >= 2 s
PAPER_METRIC_NAMES = {"settling_time": "e1_settling_time"}  # metrics.json's name for it


def paper_metrics() -> dict[str, Any]:
    """The ``controllers`` entry of ``reproduce``'s ``metrics.json``, recomputed from
    ``simulate`` (the figures, the claims and the run times are not): per controller
    the metrics of both windows and the status. As ``reproduce`` does it, the funnel
    metrics (``ppf_min_margin``, ``ppf_violated``) are measured against the paper's
    funnel (``ps.PrescribedPerformance()``'s defaults) for every controller, from the
    recorded ``z_s``, and ``settling_time`` is reported as ``e1_settling_time``."""
    funnel = ps.PrescribedPerformance()
    out: dict[str, Any] = {}
    for name in PAPER_CONTROLLERS:
        r = ps.simulate(ps.paper_scenario(name), on_error="return")
        entry: dict[str, Any] = {"status": r.status}
        t_end = float(r.signals["t"][-1]) if r.signals["t"].size else -math.inf
        if t_end < PAPER_STEADY_START:  # stopped before the steady window: null there
            entry["steady"] = None
        for window, start in (("full", 0.0), ("steady", PAPER_STEADY_START)):
            if window in entry:
                continue
            m = r.metrics((start, math.inf))
            t = r.signals["t"]
            mask = (t >= start) & (t <= math.inf)
            lower, upper = funnel.bounds(t[mask])
            e1 = r.signals["z_s"][mask]
            margin = float(np.min(np.minimum(upper - e1, e1 - lower)))
            m["ppf_min_margin"], m["ppf_violated"] = margin, bool(margin <= 0.0)
            del m["n_samples"]
            entry[window] = {
                PAPER_METRIC_NAMES.get(k, k): _json_null(plain(v)) for k, v in m.items()
            }
        if r.status != "ok":
            entry["message"] = r.message
        out[name] = entry
    return out


def _json_null(value: Any) -> Any:
    """NaN as ``None``, as ``metrics.json`` writes it."""
    return None if isinstance(value, float) and math.isnan(value) else value


def reproduce_metrics(out_dir: Path) -> dict[str, Any]:
    """``pneumatic-suspension reproduce --out OUT_DIR``'s ``metrics.json`` (slow: 40 s
    simulated with recording, the figures and the report), as parsed JSON."""
    import json
    import subprocess
    import sys

    code = (
        "import sys; from pneumatic_suspension import cli; "
        "sys.exit(cli.main(['reproduce', '--out', sys.argv[1]]))"
    )
    subprocess.run([sys.executable, "-c", code, str(out_dir)], check=True, capture_output=True)
    return dict(json.loads((out_dir / "metrics.json").read_text(encoding="utf-8")))


# -- (c) sweeps ----------------------------------------------------------------------------

SWEEPS = ("robustness", "robustness_real")
#: Columns of a results table that are not results (wall time) or depend on the
#: scenario's position in the sweep (its index): left out of the saved tables.
UNSAVED_COLUMNS = ("runtime_s",)
POSITION_COLUMNS = ("scenario_index",)

#: Sub-grids of the shipped sweeps that ``tests/test_golden.py`` runs (``run_sweep`` on
#: the sweep file with its ``[grid]`` narrowed; ids, road seeds, sensor noise and
#: random draws are those of the full sweep, so each row is a row of the full table).
#: Together they span every controller, road class and speed of each sweep.
SWEEP_SUBSETS: dict[str, list[dict[str, list[Any]]]] = {
    # 4 controllers x 3 classes x 4 Latin-hypercube speeds (every grid point of the
    # sweep draws the same 4 speeds): 48 runs of 10 s
    "robustness": [
        {"plant.sprung_mass": [450.0], "road.road_class": ["A", "C"]},
        {"plant.sprung_mass": [650.0], "road.road_class": ["B"]},
    ],
    # 7 controllers x 4 classes x 3 speeds, 3 masses: 56 runs of 10 s
    "robustness_real": [
        {"plant.sprung_mass": [400.0], "road.road_class": ["A", "C"], "road.speed": [10.0, 30.0]},
        {"plant.sprung_mass": [550.0, 700.0], "road.road_class": ["B", "D"], "road.speed": [20.0]},
    ],
}
SWEEP_WORKERS = 2


#: The shipped file that runs each baseline sweep today: the realistic study runs at the
#: ECU's 1 kHz with a one-sample delay and has mpc since issue 18 (a new study, not in the
#: baseline); the baseline's 10 kHz study is robustness_real_10khz.toml, the same runs.
SWEEP_FILES = {"robustness": "robustness", "robustness_real": "robustness_real_10khz"}


def sweep_data(sweep: str) -> dict[str, Any]:
    """The shipped sweep file that runs the baseline's sweep ``sweep`` (``SWEEP_FILES``)
    as a dict."""
    path = SWEEP_DIR / f"{SWEEP_FILES[sweep]}.toml"
    return tomllib.loads(path.read_text(encoding="utf-8"))


def run_sweep_table(data: Mapping[str, Any], workers: int = SWEEP_WORKERS) -> pd.DataFrame:
    """``run_sweep`` of the sweep ``data`` (its relative paths against examples/sweeps)
    into a temporary folder: the results table, without :data:`UNSAVED_COLUMNS`."""
    from pneumatic_suspension.sweeps import load_sweep, run_sweep

    spec = load_sweep(dict(data), root=SWEEP_DIR)
    with tempfile.TemporaryDirectory(prefix="golden-sweep-") as tmp:
        df = run_sweep(spec, Path(tmp) / "out", workers=workers, progress=False)
    return df.drop(columns=list(UNSAVED_COLUMNS))


def full_sweep_table(sweep: str) -> pd.DataFrame:
    """The whole shipped sweep (``pneumatic-suspension sweep examples/sweeps/SWEEP.toml``)."""
    return run_sweep_table(sweep_data(sweep))


def subset_sweep_table(sweep: str) -> pd.DataFrame:
    """The rows of :data:`SWEEP_SUBSETS` ``[sweep]``, each sub-grid run by ``run_sweep``,
    in the order of the sub-grids (without :data:`POSITION_COLUMNS`)."""
    frames = []
    for narrowed in SWEEP_SUBSETS[sweep]:
        data = sweep_data(sweep)
        data["grid"] = {**data["grid"], **narrowed}
        frames.append(run_sweep_table(data))
    df = pd.concat(frames, ignore_index=True)
    return df.drop(columns=list(POSITION_COLUMNS))


def analysis_tables(df: pd.DataFrame) -> dict[str, Any]:
    """The analysis of a results table: ``summarize_sweep`` per window and, if it runs
    ``passive``, ``relative_to_reference`` to it per window (what ``plot-sweep`` and
    ``robustness`` write), each as ``DataFrame.to_dict(orient="split")``."""
    from pneumatic_suspension.sweeps import relative_to_reference, summarize_sweep

    out: dict[str, Any] = {}
    for window in ("full", "steady"):
        out[f"summary.{window}"] = frame_dict(summarize_sweep(df, window))
        if "passive" in set(df["controller.name"]):
            out[f"relative.{window}"] = frame_dict(relative_to_reference(df, "passive", window))
    return out


def frame_dict(df: pd.DataFrame) -> dict[str, Any]:
    """A DataFrame as plain values: index, columns, data (rows) and dtypes."""
    split = df.to_dict(orient="split")
    return {
        "index": plain(split["index"]),
        "columns": plain(split["columns"]),
        "data": plain(split["data"]),
        "dtypes": [str(t) for t in df.dtypes],
    }


# -- tuning --------------------------------------------------------------------------------

TUNES = (
    "tune",
    "tune_groundhook_real",
    "tune_hybrid_real",
    "tune_lqr_real",
    "tune_saturation_aware_real",
    "tune_skyhook_real",
)
#: The short tunes the default test runs (about 6 s together, unloaded; all six: about 50 s).
QUICK_TUNES = ("tune", "tune_skyhook_real")
#: One generation of a small population: 2 x max(popsize x parameters, 5) candidates.
SHORT_OPTIMIZER = {"maxiter": 1, "popsize": 2}


def short_tune(name: str) -> dict[str, Any]:
    """``run_tune`` of ``examples/sweeps/NAME.toml`` with :data:`SHORT_OPTIMIZER`:
    ``tuning.json`` without its run time, and ``best_scenario.toml``."""
    from pneumatic_suspension.sweeps import load_tune, run_tune

    data = tomllib.loads((SWEEP_DIR / f"{name}.toml").read_text(encoding="utf-8"))
    data["optimizer"] = {**data.get("optimizer", {}), **SHORT_OPTIMIZER}
    spec = load_tune(data, root=SWEEP_DIR)
    with tempfile.TemporaryDirectory(prefix="golden-tune-") as tmp:
        report = run_tune(spec, tmp, workers=SWEEP_WORKERS, progress=False)
        best = (Path(tmp) / "best_scenario.toml").read_text(encoding="utf-8")
    report = dict(report)
    report.pop("runtime_s")
    return {"tuning": plain(report), "best_scenario": tomllib.loads(best)}


def tune_cases(names: Sequence[str] = TUNES) -> dict[str, Any]:
    return {name: short_tune(name) for name in names}


# -- (d) adapters --------------------------------------------------------------------------

FREQS_HZ = (0.3, 1.0, 1.5, 3.0, 8.0, 12.0, 30.0)
FR_OUTPUTS = ("z_s_ddot", "deflection", "F_t", "u")
NO_DISTURBANCES = {
    "mass_variation": {"type": "zero"},
    "body": {"type": "zero"},
    "pressure": {"type": "zero"},
}


def ideal_valve_scenario(controller: str | None = None) -> ps.Scenario:
    """examples/scenarios/real_valve.toml with ideal sensors (what the continuous-time
    adapters accept), with its own controller or ``controller`` (by name)."""
    sc = ps.load_scenario(SCENARIO_DIR / "real_valve.toml").with_updates({"sensors": {}})
    return sc if controller is None else sc.with_updates({"controller": {"name": controller}})


def _linear(lin: Any) -> dict[str, Any]:
    return {
        "A": plain(np.asarray(lin.A)),
        "B": plain(np.asarray(lin.B)),
        "C": plain(np.asarray(lin.C)),
        "D": plain(np.asarray(lin.D)),
        "states": list(lin.state_labels),
        "inputs": list(lin.input_labels),
        "outputs": list(lin.output_labels),
    }


def _equilibrium(eq: Any) -> dict[str, Any]:
    return {
        "states": plain(eq.states),
        "inputs": plain(eq.inputs),
        "t": float(eq.t),
        "state_names": list(eq.state_names),
        "valve_voltage": float(eq.valve_voltage),
        "dead_band": float(eq.dead_band),
    }


def _frequency_response(pc: Any, lin: Any) -> dict[str, Any]:
    outputs = [o for o in FR_OUTPUTS if o in lin.output_labels]
    fr = pc.road_frequency_response(lin, list(FREQS_HZ), outputs=outputs)
    h = np.asarray(fr.complex).reshape(len(outputs), len(FREQS_HZ))
    return {o: {"re": plain(h[i].real), "im": plain(h[i].imag)} for i, o in enumerate(outputs)}


def linearisation_case(
    sc: ps.Scenario,
    *,
    disturbances: bool = False,
    z_s: float | None = None,
    t: float | None = None,
    valve_open: bool = False,
) -> dict[str, Any]:
    """``closed_loop_system``, ``equilibrium`` and ``linearize`` there (both valve
    linearisations if ``valve_open``), with the road frequency response of each."""
    from pneumatic_suspension.adapters import python_control as pc

    cl, x0 = pc.closed_loop_system(sc, disturbances=disturbances)
    eq = pc.equilibrium(sc, z_s=z_s, t=t, disturbances=disturbances)
    out: dict[str, Any] = {"x0": plain(x0), "equilibrium": _equilibrium(eq)}
    for kind in ("local", "open") if valve_open else ("local",):
        lin = pc.linearize(cl, eq, valve=kind)
        out[f"linear_{kind}"] = _linear(lin)
        out[f"frequency_response_{kind}"] = _frequency_response(pc, lin)
    return out


#: Fixed points (t, plant state) the systems are evaluated at (not equilibria).
POINTS = (
    (0.37, (0.01, -0.2, 0.003, 0.5, 2.0e4)),
    (1.25, (-0.004, 0.15, -0.001, -0.8, -1.5e4)),
)
VALVE_SPOOLS = (0.1, -0.7)


def python_control_points() -> dict[str, Any]:
    """The python-control systems evaluated at :data:`POINTS` (no solver involved):
    ``plant_system`` (road as an input; ideal and valve), ``passive_system`` (road
    inside) and ``closed_loop_system`` of backstepping."""
    from pneumatic_suspension.adapters import python_control as pc

    out: dict[str, Any] = {}
    road_u = (0.004, -0.03, 2.5)  # z_r (m), z_r_dot (m/s), u (V)
    paper = ps.paper_scenario("proposed")
    valve = ideal_valve_scenario()
    for label, sc, spools in (("ideal", paper, None), ("valve", valve, VALVE_SPOOLS)):
        plant = pc.plant_system(sc)
        passive = pc.passive_system(sc)
        closed = pc.closed_loop_system(sc.with_updates({"controller": {"name": "backstepping"}}))[0]
        rows = []
        for k, (t, x) in enumerate(POINTS):
            xs = list(x) + ([spools[k]] if spools is not None else [])
            rows.append(
                {
                    "plant_dynamics": plain(plant.dynamics(t, xs, road_u)),
                    "plant_output": plain(plant.output(t, xs, road_u)),
                    "passive_dynamics": plain(passive.dynamics(t, xs, [road_u[2]])),
                    "passive_output": plain(passive.output(t, xs, [road_u[2]])),
                    "backstepping_dynamics": plain(closed.dynamics(t, xs, road_u[:2])),
                    "backstepping_output": plain(closed.output(t, xs, road_u[:2])),
                }
            )
        out[label] = rows
    return out


def python_control_cases() -> dict[str, Any]:
    """Linearisations at the equilibrium (paper: ideal actuator; real_valve.toml: the
    valve) and the systems at fixed points."""
    paper = ps.paper_scenario("proposed")
    passive = ps.paper_scenario("passive", disturbances=NO_DISTURBANCES)
    return {
        "paper_proposed": linearisation_case(paper),
        "paper_proposed_disturbances_t0": linearisation_case(paper, disturbances=True, t=0.0),
        "paper_passive_z_s_10mm": linearisation_case(passive, z_s=0.01),
        "paper_backstepping": linearisation_case(ps.paper_scenario("backstepping")),
        "real_valve_proposed": linearisation_case(ideal_valve_scenario(), valve_open=True),
        "real_valve_backstepping": linearisation_case(
            ideal_valve_scenario("backstepping"), valve_open=True
        ),
        "real_valve_backstepping_disturbances_t0": linearisation_case(
            ideal_valve_scenario("backstepping").with_updates(
                {"disturbances": paper.disturbances.model_dump()}
            ),
            disturbances=True,
            t=0.0,
            valve_open=True,
        ),
        "real_valve_passive_z_s_10mm": linearisation_case(
            ideal_valve_scenario("passive"), z_s=0.01, valve_open=True
        ),
        "points": python_control_points(),
    }


GYM_STEPS = 200
GYM_SEED = 11


def gym_action(i: int) -> float:
    """The fixed action sequence (normalised voltage; beyond +-1 at times: clipped)."""
    return 1.2 * math.sin(0.37 * i) + 0.25 * math.cos(1.3 * i)


def gym_episode(env: Any) -> dict[str, Any]:
    """``GYM_STEPS`` steps of :func:`gym_action` after ``reset(seed=GYM_SEED)``."""
    obs, info = env.reset(seed=GYM_SEED)
    out: dict[str, list[Any]] = {
        "obs": [plain(obs)],
        "reward": [],
        "terminated": [],
        "truncated": [],
        "u": [],
        "t": [],
        "rsd": [],
        "rtf": [],
        "state": [plain(info["state"])],
        "status": [],
    }
    for i in range(GYM_STEPS):
        obs, reward, terminated, truncated, info = env.step(np.array([gym_action(i)]))
        out["obs"].append(plain(obs))
        out["reward"].append(float(reward))
        out["terminated"].append(bool(terminated))
        out["truncated"].append(bool(truncated))
        for key in ("u", "t", "rsd", "rtf"):
            out[key].append(float(info[key]))
        out["state"].append(plain(info["state"]))
        out["status"].append(str(info["status"]))
        if terminated or truncated:
            break
    return out


def gym_cases() -> dict[str, Any]:
    """The env on its default scenario (the paper's, passive) and on the valve
    (real_valve.toml without its sensors' resolution, which the env refuses; its noise,
    drawn by the env, and its ISO 8608 road kept)."""
    from pneumatic_suspension.adapters.gym_env import PneumaticSuspensionEnv

    valve = ps.load_scenario(SCENARIO_DIR / "real_valve.toml").with_updates(
        {"sensors.resolution": {}}
    )
    max_time = GYM_STEPS * 0.01
    return {
        "default": gym_episode(PneumaticSuspensionEnv(max_time=max_time)),
        "real_valve": gym_episode(PneumaticSuspensionEnv(valve, max_time=max_time)),
        "paper_iso_noise_5ms": gym_episode(
            PneumaticSuspensionEnv(
                ps.paper_scenario(
                    "passive",
                    road={"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 7},
                    sensors__z_s=1e-4,
                    actuator__voltage_limit=5.0,
                ),
                control_period=0.005,
                max_time=GYM_STEPS * 0.005,
            )
        ),
    }


IVP_T_END = 0.5  # s
IVP_TIMES = tuple(np.linspace(0.0, IVP_T_END, 11).tolist())
IVP_TOLERANCES = {"rtol": 1e-10, "atol": 1e-12}
VALVE_SPOOL0 = 0.3  # the spool's initial position in the valve's passive_rhs case


def _proposed_ivp_scenario() -> ps.Scenario:
    # as tests/test_adapters.py: the paper's controller from a smaller initial error
    return ps.paper_scenario(
        "proposed",
        simulation__duration=IVP_T_END,
        initial_state__z_s=0.005,
        initial_state__p_as=0.0,
    )


def scipy_cases() -> dict[str, Any]:
    """``solve_ivp`` (DOP853) on ``passive_rhs`` (ideal and valve) and on
    ``proposed_closed_loop`` over 0.5 s, at :data:`IVP_TIMES`; and the right-hand sides
    themselves at fixed points (no solver involved)."""
    from scipy.integrate import solve_ivp

    from pneumatic_suspension.adapters.scipy_ivp import passive_rhs, proposed_closed_loop

    out: dict[str, Any] = {}
    passive = ps.paper_scenario("passive")
    # the valve on the paper's sine road (its ISO 8608 road, a spline table, costs DOP853
    # at rtol 1e-10 some 160,000 evaluations), the spool starting open (it closes with
    # the spool lag: u = 0): the flows through the valve, then the closed chamber
    valve = ideal_valve_scenario("passive").with_updates({"road": passive.road.model_dump()})
    for label, sc in (("passive_ideal", passive), ("passive_valve", valve)):
        f = passive_rhs(sc)
        z0 = sc.initial_state.as_array().tolist()
        if "valve" in label:
            z0 = [*z0, VALVE_SPOOL0]
        sol = solve_ivp(
            f, (0.0, IVP_T_END), z0, method="DOP853", t_eval=IVP_TIMES, **IVP_TOLERANCES
        )
        points = []
        for k, (t, x) in enumerate(POINTS):
            xs = list(x) + ([VALVE_SPOOLS[k]] if "valve" in label else [])
            points.append(plain(f(t, np.asarray(xs, dtype=np.float64))))
        out[label] = {
            "y": plain(sol.y),
            "nfev": int(sol.nfev),
            "status": int(sol.status),
            "rhs_at_points": points,
        }
    rhs, z0 = proposed_closed_loop(_proposed_ivp_scenario())
    sol = solve_ivp(rhs, (0.0, IVP_T_END), z0, method="DOP853", t_eval=IVP_TIMES, **IVP_TOLERANCES)
    z1 = z0.copy()
    z1[:5] = POINTS[0][1]
    out["proposed_closed_loop"] = {
        "z0": plain(z0),
        "y": plain(sol.y),
        "u": [float(rhs.voltage(t, sol.y[:, k])[0]) for k, t in enumerate(IVP_TIMES)],
        "nfev": int(sol.nfev),
        "status": int(sol.status),
        "rhs_at_points": [plain(rhs(0.0, z0)), plain(rhs(0.1, z1))],
        "voltage_at_points": [float(rhs.voltage(0.0, z0)[0]), float(rhs.voltage(0.1, z1)[0])],
    }
    return out


def adapter_cases() -> dict[str, Any]:
    return {"python_control": python_control_cases(), "gym": gym_cases(), "scipy": scipy_cases()}
