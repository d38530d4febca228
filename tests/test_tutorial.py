"""The tutorial notebook (examples/tutorial.ipynb) runs top to bottom, as a user runs it.

Executed with nbclient in a fresh kernel, in a temporary folder (what it writes goes
there), with the Agg matplotlib backend; any cell error fails the test. A few outputs
are checked: the scenario file is the paper preset, the comparison table has the four
controllers, ESO backstepping's SimulationError at 650 kg is caught and explained, the
sweep ran its six scenarios and the controller written in the notebook passed the
contract check and ran.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "tutorial.ipynb"


def _text(cell: dict) -> str:
    parts = []
    for out in cell.get("outputs", []):
        if out["output_type"] == "stream":
            parts.append(out["text"])
        elif out["output_type"] in ("execute_result", "display_data"):
            parts.append(out["data"].get("text/plain", ""))
    return "".join(parts)


def test_committed_notebook_has_no_outputs() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


@pytest.mark.timeout(600)
def test_tutorial_notebook_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    src = str(Path(__file__).resolve().parents[1] / "src")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError naming the cell on any error

    out = "\n".join(_text(c) for c in nb.cells if c.cell_type == "code")
    assert "paper.toml is the paper preset: True" in out
    assert "ScenarioError: scenario: plant.sprung_mass = -5.0" in out
    for name in ("passive", "backstepping", "eso_backstepping", "proposed"):
        assert f"controller='{name}', status='ok'" in out
    assert "eso_backstepping: SimulationError" in out and "ppf" in out
    assert "6 scenarios" in out
    assert "contract: ok" in out and "ControllerContractError" in out
    assert "controller='pid_body', status='ok'" in out
    assert (tmp_path / "tutorial-output" / "sweep" / "results.parquet").is_file()
