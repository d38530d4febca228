"""The public controller interface: the documented PD example (verbatim in
docs/controllers.md) through simulate, a scenario file, a sweep and the command line;
plugins from files, modules and entry points; check_controller's refusals."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pytest
import tomli_w
from numba import njit

import pneumatic_suspension as ps
from pneumatic_suspension import (
    STEP_SIGNATURE,
    ControllerConfig,
    ControllerContractError,
    Y,
    check_controller,
    register_controller,
)

ROOT = Path(__file__).resolve().parents[1]
PD_FILE = ROOT / "examples" / "controllers" / "pd.py"
DOC = ROOT / "docs" / "controllers.md"
SCRIPT = Path(sys.executable).parent / "pneumatic-suspension"
SHORT = {"duration": 0.3, "dt": 1.0e-3}


@pytest.fixture(scope="module")
def pd() -> type[ControllerConfig]:
    module = ps.load_plugin(str(PD_FILE))
    return module.PDConfig  # type: ignore[no-any-return]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), *sys.path])}


def _cli(*argv: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SCRIPT), *map(str, argv)], capture_output=True, text=True, timeout=300, cwd=cwd
    )


# -- the documented example ---------------------------------------------------------------


def test_the_doc_shows_the_example_file_verbatim() -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert blocks and blocks[0] == PD_FILE.read_text(encoding="utf-8")
    # public imports only
    imports = re.findall(r"^(?:from|import) (\S+)", blocks[0], re.M)
    assert imports and all(
        m == "pneumatic_suspension" or not m.startswith("pneumatic_suspension") for m in imports
    ), imports


def test_pd_layout_is_generated_from_its_fields(pd: type[ControllerConfig]) -> None:
    assert pd.parameter_names == ("nominal_sprung_mass", "kp", "kd", "u_max")
    assert (pd.P.kp, pd.P.kd, pd.P.u_max) == (1, 2, 3)
    assert (pd.D.u_p, pd.D.u_d) == (0, 1)
    ctrl = check_controller({"name": "pd", "kp": 123.0, "u_max": 7.0})
    np.testing.assert_array_equal(ctrl.params, [550.0, 123.0, 30.0, 7.0])
    assert ctrl.measures == ("z_s", "z_s_dot") and ctrl.initial_state.shape == (0,)


def test_packing_takes_any_scalar_and_an_array_only_last(pd: type[ControllerConfig]) -> None:
    """``pack_parameters``: Python and numpy scalars, flags and 1-element arrays become one
    entry each, in ``parameter_names`` order, the last parameter may be a block; an array
    before it, or names out of order, are refused."""
    cfg = pd(kp=1.0)
    names = ("nominal_sprung_mass", "kp", "kd", "u_max")
    values = dict(zip(names, (550, np.float64(2.5), True, np.array([3.0, 4.0])), strict=True))
    packed = cfg.pack_parameters(values)
    np.testing.assert_array_equal(packed, [550.0, 2.5, 1.0, 3.0, 4.0])
    assert packed.dtype == np.float64 and packed.flags.c_contiguous
    one = cfg.pack_parameters({**values, "nominal_sprung_mass": np.array([5.0]), "u_max": 7})
    np.testing.assert_array_equal(one, [5.0, 2.5, 1.0, 7.0])
    with pytest.raises(ControllerContractError, match=r"'kd' has shape \(2,\)"):
        cfg.pack_parameters({**values, "kd": np.array([1.0, 2.0])})
    with pytest.raises(ControllerContractError, match="same names, same order"):
        cfg.pack_parameters(dict(reversed(values.items())))


def test_pd_through_simulate_is_the_pd_law(pd: type[ControllerConfig]) -> None:
    sc = ps.paper_scenario("passive")
    r = ps.simulate(sc, controller={"name": "pd", "kp": 300.0, "kd": 30.0, "u_max": 4.0}, **SHORT)
    assert r.completed, r.message
    np.testing.assert_array_equal(r["u_p"], -300.0 * r["z_s"])
    np.testing.assert_array_equal(r["u_d"], -30.0 * r["z_s_dot"])
    np.testing.assert_array_equal(r["u"], np.clip(r["u_p"] + r["u_d"], -4.0, 4.0))
    assert np.max(np.abs(r["u"])) == 4.0  # the clip is active at the start (z_s(0) = 0.05 m)
    passive = ps.simulate(sc, **SHORT)
    assert abs(r["z_s"][-1]) < abs(passive["z_s"][-1])  # the PD pulls the body back


def test_a_scenario_file_names_the_plugin_relative_to_itself(tmp_path: Path) -> None:
    folder = tmp_path / "scenarios"
    folder.mkdir()
    rel = os.path.relpath(PD_FILE, folder)
    data = {
        "plugins": [rel],
        "controller": {"name": "pd", "kp": 250.0},
        "simulation": SHORT,
    }
    path = folder / "pd.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    sc = ps.load_scenario(path)
    assert sc.plugins == (str(PD_FILE.resolve()),)  # absolute: the dump re-runs anywhere
    assert ps.load_scenario(ps.Scenario.model_validate(sc.to_dict()).to_dict()) == sc
    r = ps.simulate(sc)
    assert r.completed and sc.controller.kp == 250.0  # type: ignore[attr-defined]


def test_a_sweep_over_the_pd_gain(pd: type[ControllerConfig], tmp_path: Path) -> None:
    from pneumatic_suspension.sweeps import load_sweep, run_sweep

    spec = {
        "name": "pd",
        "base_scenario": {"plugins": [str(PD_FILE)], "controller": {"name": "pd"}},
        "grid": {"controller.kp": [100.0, 400.0]},
        "fixed": {"simulation.duration": 0.3, "simulation.dt": 1.0e-3},
    }
    df = run_sweep(load_sweep(spec), tmp_path / "out", workers=1, progress=False)
    assert len(df) == 2 and not df["failed"].any()
    for kp, rms in zip(df["controller.kp"], df["full.rms_acc"], strict=True):
        direct = ps.simulate(
            {"controller": {"name": "pd", "kp": kp}, "simulation": SHORT}, record_every=0
        )
        assert rms == direct.online_metrics["full"]["rms_acc"]
    assert df["full.rms_acc"].iloc[0] != df["full.rms_acc"].iloc[1]


# -- the command line ---------------------------------------------------------------------


def test_cli_plugin_option_and_the_written_scenario_reruns(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ("--duration", "0.2", "--dt", "1e-3", "--no-plots")
    proc = _cli(
        "simulate", ROOT / "examples" / "scenarios" / "bump.toml", "--plugin",
        os.path.relpath(PD_FILE, tmp_path), "--controller", "pd", "--out", out, *args,
        cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    written = (out / "scenario.toml").read_text(encoding="utf-8")
    assert str(PD_FILE.resolve()) in written and 'name = "pd"' in written
    again = _cli("simulate", out / "scenario.toml", "--out", tmp_path / "again", "--no-plots")
    assert again.returncode == 0, again.stderr
    first = json.loads((out / "metrics.json").read_text())["metrics"]
    second = json.loads((tmp_path / "again" / "metrics.json").read_text())["metrics"]
    assert first == second
    proc = _cli("validate", out / "scenario.toml")
    assert proc.returncode == 0 and "controller pd" in proc.stdout, proc.stderr
    listed = _cli("controllers", "--plugin", PD_FILE)
    assert re.search(r"^pd\s+PD on the body displacement", listed.stdout, re.M), listed.stdout
    # without the plugin the name is refused with a hint, no traceback
    bare = tmp_path / "bare.toml"
    bare.write_text('[controller]\nname = "pd"\n', encoding="utf-8")
    proc = _cli("validate", bare)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "controller.name = 'pd' is not a known controller" in proc.stderr
    assert "--plugin" in proc.stderr
    proc = _cli("validate", bare, "--plugin", tmp_path / "missing.py")
    assert proc.returncode == 2 and "no such file" in proc.stderr, proc.stderr


def test_controllers_from_an_installed_entry_point(tmp_path: Path) -> None:
    """A package on sys.path with a dist-info declaring the entry point: a scenario names
    its controller with no plugins."""
    src = PD_FILE.read_text(encoding="utf-8").replace('"pd"', '"pd_installed"')
    (tmp_path / "pd_installed_pkg.py").write_text(src, encoding="utf-8")
    info = tmp_path / "pd_installed_pkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: pd-installed-pkg\nVersion: 1.0\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text(
        "[pneumatic_suspension.controllers]\npd_installed = pd_installed_pkg\n",
        encoding="utf-8",
    )
    code = textwrap.dedent(
        """
        import pneumatic_suspension as ps
        assert "pd_installed" in ps.controller_names()
        r = ps.simulate({"controller": {"name": "pd_installed", "kp": 200.0},
                         "simulation": {"duration": 0.1, "dt": 1e-3}})
        assert r.completed and r["u_p"][0] == -200.0 * r["z_s"][0]
        ps.check_controller("pd_installed")
        print("ok")
        """
    )
    env = _env()
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), env["PYTHONPATH"]])
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_a_plugin_given_as_a_module_name(tmp_path: Path) -> None:
    src = PD_FILE.read_text(encoding="utf-8").replace('"pd"', '"pd_module"')
    (tmp_path / "pd_module_plugin.py").write_text(src, encoding="utf-8")
    sys.path.insert(0, str(tmp_path))
    try:
        sc = ps.load_scenario({"plugins": ["pd_module_plugin"], "controller": "pd_module"})
        assert sc.plugins == ("pd_module_plugin",) and sc.controller.name == "pd_module"
    finally:
        sys.path.remove(str(tmp_path))
        ControllerConfig.registry.pop("pd_module", None)


# -- check_controller refuses what breaks the contract ---------------------------------------


@pytest.fixture
def registered() -> Iterator[list[str]]:
    names: list[str] = []
    yield names
    for n in names:
        ControllerConfig.registry.pop(n, None)


def _register(names: list[str], label: str, step: Any, **decl: Any) -> type[ControllerConfig]:
    name = f"test_{label}"
    namespace: dict[str, Any] = {
        "__annotations__": {"name": Literal[name]},  # type: ignore[valid-type]
        "name": name,
        "measures": decl.pop("measures", ("z_s",)),
        **decl,
    }
    namespace["__annotations__"].update({k: ClassVar for k in decl})
    namespace["__annotations__"]["measures"] = ClassVar
    cls = type(f"Test{label.title()}", (ControllerConfig,), namespace)
    register_controller(cls, step=step)
    names.append(name)
    return cls


@njit(STEP_SIGNATURE, cache=True)
def _writes_past_diagnostics(t, y, state, p, ts, diag):
    diag[0] = y[Y.z_s]
    diag[1] = 1.0  # only one is declared
    return 0.0, 0


@njit(STEP_SIGNATURE, cache=True)
def _undeclared_status(t, y, state, p, ts, diag):
    return 0.0, 3


@njit(STEP_SIGNATURE, cache=True)
def _reads_the_wheel(t, y, state, p, ts, diag):
    return -100.0 * (y[Y.z_s] - y[Y.z_u]), 0


def test_check_controller_names_what_is_wrong(registered: list[str]) -> None:
    _register(registered, "diag", _writes_past_diagnostics, diagnostics=("e",))
    with pytest.raises(ControllerContractError, match="wrote diagnostics past its 1 declared"):
        check_controller("test_diag")
    # and a run refuses it too, instead of recording garbage
    with pytest.raises(ControllerContractError, match="past its 1 declared"):
        ps.simulate({"controller": "test_diag", "simulation": {"duration": 0.01}})

    _register(registered, "status", _undeclared_status, status_messages={1: "a: b"})
    with pytest.raises(ControllerContractError, match=r"returned status 3 .*declared: \[0, 1\]"):
        check_controller("test_status")

    _register(registered, "wheel", _reads_the_wheel)
    with pytest.raises(ControllerContractError, match="reads a channel it does not declare"):
        check_controller("test_wheel")
    r = ps.simulate({"controller": "test_wheel", "simulation": {"duration": 0.01}},
                    on_error="return")  # fmt: skip
    assert r.status == "non_finite"  # the undeclared channel is NaN in a run as well

    calls = [0.0]

    def drifting(t, y, state, p, ts, diag):  # memory outside `state`: not deterministic
        calls[0] += 1.0
        return calls[0] * 1e-3, 0

    _register(registered, "drift", drifting)
    # numba cannot compile it: it runs as plain Python at each sample, and says so
    with (
        pytest.warns(RuntimeWarning, match="runs as plain Python"),
        pytest.raises(ControllerContractError, match="not deterministic"),
    ):
        check_controller("test_drift")


def test_declarations_are_checked_at_registration(registered: list[str]) -> None:
    with pytest.raises(ControllerContractError, match="'z_x'.*valid: z_s, z_s_dot"):
        _register(registered, "badm", _reads_the_wheel, measures=("z_s", "z_x"))
    with pytest.raises(ControllerContractError, match=r"measures: declare the channels"):
        _register(registered, "nom", _reads_the_wheel, measures=None)
    with pytest.raises(ControllerContractError, match="codes are integers > 0"):
        _register(registered, "zero", _undeclared_status, status_messages={0: "fine"})
    with pytest.raises(ControllerContractError, match="margin_diagnostic = 'm'"):
        _register(registered, "marg", _reads_the_wheel, margin_diagnostic="m")
    assert not set(registered) & set(ControllerConfig.registry)


def test_undeclared_measurements_are_nan_in_the_loop(pd: type[ControllerConfig]) -> None:
    """Every channel but the declared ones reaches the step as NaN (the first sample)."""
    from pneumatic_suspension.controllers.runtime import compile_controller
    from pneumatic_suspension.simulator import build_model, initial_measurement

    sc = ps.load_scenario({"controller": "pd"})
    ctrl = compile_controller(sc, initial_measurement(sc, build_model(sc))).compiled[0]
    mask = ctrl.measured_mask()
    assert mask.tolist() == [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    y = ctrl.mask(np.arange(8.0))
    assert y[:2].tolist() == [0.0, 1.0] and np.all(np.isnan(y[2:]))
    assert math.isnan(ctrl.mask(np.ones(8))[Y.p_as])


def test_pd_example_defaults_stay_in_the_valid_region() -> None:
    """The documented example with its default gains runs the paper's set-up and the bump
    to the end (kp = 400 V/m, the old default, left the valid region within 1.3 s)."""
    ps.load_plugin(str(PD_FILE))
    for path, duration in (("paper.toml", 10.0), ("bump.toml", 3.0)):
        sc = ps.load_scenario(ROOT / "examples" / "scenarios" / path)
        r = ps.simulate(sc, controller={"name": "pd"}, duration=duration, record_every=0)
        assert r.completed, (path, r.status)
