"""The result of a run: named signals, the scenario that made them, metrics, saving."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import metrics as _metrics
from ._io import atomic_write, staged_folder, write_json, write_text
from .plotting import PLOT_SIGNALS, plot_signals, write_plots

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from .scenario import Scenario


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
        return plot_signals(self, signals, fig=fig)

    def metrics_by_window(
        self, windows: Sequence[tuple[float, float]] = ()
    ) -> tuple[dict[str, dict[str, Any] | None], list[str]]:
        """Offline metrics of the recorded signals per window, and notes.

        Windows ``"full"`` (the whole run), ``"steady"`` (from
        ``scenario.metrics.steady_start``) and ``"T0-T1"`` for each ``(T0, T1)`` of
        ``windows`` (s). A window with fewer than 2 recorded samples is left out (with a
        note, unless it is ``full`` or ``steady``); one whose metrics cannot be computed
        (e.g. a recording rate below 400 Hz) is ``None`` with a note.
        """
        out: dict[str, dict[str, Any] | None] = {}
        notes: list[str] = []
        t = self.signals.get("t", np.empty(0))
        steady = self.scenario.metrics.steady_start
        named = [("full", (0.0, math.inf)), ("steady", (steady, math.inf))]
        named += [(f"{t0:g}-{t1:g}", (t0, t1)) for t0, t1 in windows]
        for name, window in named:
            if int(np.count_nonzero((t >= window[0]) & (t <= window[1]))) < 2:
                if name not in ("full", "steady"):
                    notes.append(f"window {name} s: fewer than 2 recorded samples, left out")
                continue
            try:
                out[name] = self.metrics(window)
            except ValueError as exc:
                out[name] = None
                notes.append(f"metrics[{name}] not computed from the recorded signals: {exc}")
        return out, notes

    def metrics_document(
        self, windows: Sequence[tuple[float, float]] = ()
    ) -> tuple[dict[str, Any], list[str]]:
        """The content of ``metrics.json`` (how the run ended, the offline metrics of
        :meth:`metrics_by_window` and the online metrics), and notes."""
        offline, notes = self.metrics_by_window(windows)
        doc = {
            "scenario": self.scenario.name,
            "controller": self.scenario.controller.name,
            "status": self.status,
            "message": self.message,
            "stop_time": self.stop_time,
            "metrics": offline,
            "online_metrics": self.online_metrics,
        }
        return doc, notes

    def save(
        self,
        folder: str | os.PathLike[str],
        *,
        plots: bool = True,
        windows: Sequence[tuple[float, float]] = (),
    ) -> SavedRun:
        """Write the run into ``folder`` (created): ``scenario.toml`` (the full
        scenario: running it repeats the run), ``timeseries.csv`` (every recorded
        signal), ``metrics.json`` (:meth:`metrics_document`) and, with ``plots``,
        ``response.png`` and (if the controller recorded internals) ``controller.png``.

        The files are written into a staging folder and moved into ``folder`` only when
        all of them are complete: a failure leaves ``folder`` as it was.
        """
        target = Path(folder)
        doc, notes = self.metrics_document(windows)
        with staged_folder(target) as stage:
            staged = [
                write_text(stage / "scenario.toml", self.scenario.to_toml()),
                self.to_csv(stage / "timeseries.csv"),
                write_json(stage / "metrics.json", doc),
            ]
            if plots:
                if self.t.size >= 2:
                    staged.extend(write_plots(self, stage))
                else:
                    notes.append("no plots: fewer than 2 recorded samples")
        return SavedRun(tuple(target / p.name for p in staged), tuple(notes))


@dataclasses.dataclass(frozen=True)
class SavedRun:
    """What :meth:`SimulationResult.save` wrote (in order) and notes about what it left
    out (windows without samples, metrics not computable, no plots)."""

    files: tuple[Path, ...]
    notes: tuple[str, ...]
