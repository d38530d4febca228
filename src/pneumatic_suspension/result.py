"""The result of a run: named signals, the scenario that made them, metrics, export."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import metrics as _metrics

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from .scenario import Scenario

SIGNAL_UNITS = {
    "t": "s",
    "z_s": "m",
    "z_s_dot": "m/s",
    "z_u": "m",
    "z_u_dot": "m/s",
    "p_as": "Pa",
    "z_r": "m",
    "z_r_dot": "m/s",
    "z_s_ddot": "m/s^2",
    "z_u_ddot": "m/s^2",
    "u": "V",
    "u_cmd": "V",
    "F_t": "N",
    "RSD": "-",
    "RTF": "-",
    "m_s": "kg",
    "x5": "m/s^2",
}

# Windows the compiled loop accumulates metrics over.
WINDOW_NAMES = ("full", "steady")


#: The signals :meth:`SimulationResult.plot` shows by default.
PLOT_SIGNALS = ("z_s", "z_s_ddot", "RSD", "RTF", "u", "z_r")


@dataclasses.dataclass
class SimulationResult:
    """Named signals of one run (each a 1-D array over ``t``) and how it ended.

    ``status`` is ``"ok"`` or names why the run stopped early (``message`` says when and
    in which state); the signals then hold everything computed up to that point.
    ``online_metrics`` are the metrics the compiled loop accumulated at every RK4 step,
    per window (``"full"``, ``"steady"``), whether or not signals were recorded.
    """

    scenario: Scenario
    signals: dict[str, npt.NDArray[np.float64]]
    status: str = "ok"
    message: str = ""
    stop_time: float = math.nan
    online_metrics: dict[str, dict[str, float]] = dataclasses.field(default_factory=dict)

    @property
    def completed(self) -> bool:
        return self.status == "ok"

    @property
    def t(self) -> npt.NDArray[np.float64]:
        return self.signals["t"]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.signals)

    def __getitem__(self, name: str) -> npt.NDArray[np.float64]:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.signals)}") from None

    def metrics(self, window: tuple[float, float] | None = None) -> dict[str, Any]:
        """Comfort and safety metrics of the recorded signals over ``window`` (s)."""
        if self.t.size < 2:
            raise ValueError("metrics need at least 2 recorded samples (record_every > 0)")
        missing = [n for n in ("z_s_ddot", "RSD", "RTF", "u", "z_s") if n not in self.signals]
        if missing:
            raise ValueError(
                f"metrics need the recorded signals {', '.join(missing)}, which this run did "
                "not record (simulation.record_signals); its online_metrics have them"
            )
        win = (0.0, math.inf) if window is None else window
        out: dict[str, Any] = _metrics.compute_metrics(
            self.t,
            body_acceleration=self["z_s_ddot"],
            rsd=self["RSD"],
            rtf=self["RTF"],
            valve_voltage=self["u"],
            sprung_displacement=self["z_s"],
            window=win,
            settling_band=self.scenario.metrics.settling_band,
        )
        if "ppf_margin" in self.signals:
            mask = (self.t >= win[0]) & (self.t <= win[1])
            margin = self["ppf_margin"][mask]
            out["ppf_min_margin"] = float(np.min(margin))
            out["ppf_violated"] = bool(np.min(margin) <= 0.0 or self.status == "ppf")
        return out

    def to_dataframe(self) -> pd.DataFrame:
        """The signals as a pandas DataFrame indexed by nothing (``t`` is a column)."""
        import pandas as pd

        return pd.DataFrame(self.signals)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write every signal as one CSV column (written atomically)."""
        path = Path(path)
        cols = list(self.signals)
        data = np.column_stack([self.signals[c] for c in cols]) if cols else np.empty((0, 0))
        atomic_write(
            path,
            lambda f: np.savetxt(
                f, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g"
            ),
        )
        return path

    def plot(
        self,
        signals: Sequence[str] = PLOT_SIGNALS,
        *,
        fig: Figure | None = None,
    ) -> Figure:
        """One panel per signal over time; returns the matplotlib Figure.

        Without ``fig`` a pyplot figure is made (``plt.show()`` shows it; the backend is
        matplotlib's choice, left alone); pass a ``matplotlib.figure.Figure`` to draw into
        it instead.
        """
        if fig is None:
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=(8, 1.9 * len(signals)), constrained_layout=True)
        axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
        for ax, name in zip(axes, signals, strict=True):
            ax.plot(self.t, self[name], lw=0.9)
            unit = SIGNAL_UNITS.get(name, "")
            ax.set_ylabel(f"{name} [{unit}]" if unit else name)
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel("t [s]")
        ctrl = self.scenario.controller.name
        axes[0].set_title(
            f"{self.scenario.name} - {ctrl}"
            + ("" if self.completed else f" (stopped: {self.status})")
        )
        return fig


def atomic_write(path: Path, write: Any, mode: str = "w") -> None:
    """Write through a temporary file in the same folder, then rename over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; honour the umask
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy values as Python ones and non-finite floats as ``None``."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as indented, strictly valid JSON (atomically); returns ``path``."""
    text = json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text))
    return path
