"""The result of a run: named signals, the scenario that made them, metrics, saving."""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from . import metrics as _metrics
from ._io import atomic_write, staged_folder, write_json, write_text
from .metric_registry import (
    MIN_WINDOW_DURATION,
    MIN_WINDOW_SAMPLES,
    MetricWindowWarning,
    Window,
    resolve_window,
    window_label,
)
from .plotting import plot_signals, write_plots

#: How :meth:`SimulationResult.save` writes the time series, and the file it writes.
TimeSeriesFormat = Literal["parquet", "csv"]
TIMESERIES_FILES: dict[str, str] = {"parquet": "timeseries.parquet", "csv": "timeseries.csv"}

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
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

    #: The metrics :meth:`__repr__` shows (of the online ``full`` window).
    SUMMARY_METRICS = ("rms_acc", "rms_acc_weighted", "max_abs_rsd", "max_abs_rtf")

    def __repr__(self) -> str:
        """One line: scenario, controller, status, duration, samples and headline
        metrics (not the arrays: ``result.signals`` has those)."""
        t = self.signals.get("t", np.empty(0))
        recorded = f"{t.size} samples of {len(self.signals)} signals" if t.size else "no signals"
        head = (
            f"SimulationResult(scenario={self.scenario.name!r}, "
            f"controller={self.scenario.controller.name!r}, status={self.status!r}, "
            f"t = 0 .. {self.stop_time:g} s, {recorded}"
        )
        full = self.online_metrics.get("full", {})
        shown = [f"{k}={full[k]:.4g}" for k in self.SUMMARY_METRICS if k in full]
        return head + (f"; full: {', '.join(shown)})" if shown else ")")

    __str__ = __repr__

    @property
    def completed(self) -> bool:
        return self.status == "ok"

    @property
    def t(self) -> npt.NDArray[np.float64]:
        return self.signals["t"]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.signals)

    @property
    def columns(self) -> tuple[Any, ...]:
        """The vehicle's recorded columns (name, unit, meaning; ``t`` first): what the
        signals other than the controller's diagnostics are."""
        from .actuators.interface import Column

        sc = self.scenario
        return (Column("t", "s", "time"), *sc.vehicle.record_columns(sc.actuator))

    @property
    def units(self) -> dict[str, str]:
        """The unit of each recorded column (the diagnostics have none here)."""
        return {c.name: c.unit for c in self.columns}

    @property
    def diagnostic_names(self) -> tuple[str, ...]:
        """The recorded signals that are the controller's diagnostics."""
        units = self.units
        return tuple(n for n in self.signals if n not in units)

    def __getitem__(self, name: str) -> npt.NDArray[np.float64]:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.signals)}") from None

    def metrics(self, window: Window | None = "full") -> dict[str, Any]:
        """Comfort and safety metrics of the recorded signals over ``window``.

        ``window``: ``"full"`` (the whole run; also ``None``), ``"steady"`` (from
        ``scenario.metrics.steady_start``) or ``(start, end)`` in s (``end`` may be
        ``inf``). A window with fewer than
        :data:`~pneumatic_suspension.metric_registry.MIN_WINDOW_SAMPLES` recorded samples
        is a ``ValueError``; one cut short by the run's end, or shorter than
        :data:`~pneumatic_suspension.metric_registry.MIN_WINDOW_DURATION`, is computed
        with a :class:`~pneumatic_suspension.metric_registry.MetricWindowWarning`.
        """
        out, notes = self._window_metrics("full" if window is None else window)
        for note in notes:
            warnings.warn(note, MetricWindowWarning, stacklevel=2)
        return out

    def check_window(self, window: Window) -> tuple[str, tuple[float, float], list[str]]:
        """``(label, (start, end), warnings)`` of ``window`` on this run's recording.

        Raises ``ValueError`` for a malformed window or one with fewer than
        ``MIN_WINDOW_SAMPLES`` recorded samples; the warnings say when it is cut short
        (its end is after the last recorded sample, or the run stopped early) or
        shorter than ``MIN_WINDOW_DURATION``.
        """
        label, (t0, t1) = resolve_window(window, self.scenario.metrics.steady_start)
        t = self.signals.get("t", np.empty(0))
        inside = t[(t >= t0) & (t <= t1)]
        if inside.size < MIN_WINDOW_SAMPLES:
            recording = (
                f"the recording spans t = {t[0]:g} .. {t[-1]:g} s"
                if t.size
                else "nothing was recorded (record_every = 0)"
            )
            raise ValueError(
                f"window {label} ([{t0:g}, {t1:g}] s) holds {inside.size} recorded "
                f"sample(s), fewer than the {MIN_WINDOW_SAMPLES} metrics need; {recording}"
            )
        notes: list[str] = []
        step = float(t[1] - t[0])
        if not self.completed and t1 > inside[-1] + 0.5 * step:
            notes.append(
                f"window {label} is cut short: the run stopped at t = {inside[-1]:g} s "
                f"({self.status})"
            )
        elif math.isfinite(t1) and t1 > inside[-1] + 0.5 * step:
            notes.append(
                f"window {label} is cut short: it ends at {t1:g} s, the recording at "
                f"{inside[-1]:g} s"
            )
        length = float(inside[-1] - inside[0])
        if length < MIN_WINDOW_DURATION:
            notes.append(
                f"window {label} spans {length:g} s, less than one period "
                f"({MIN_WINDOW_DURATION:g} s) of the weightings' lowest band limit (0.4 Hz): "
                "its rms_acc_weighted, rms_acc_wk and vdv do not represent that band"
            )
        return label, (t0, t1), notes

    def _window_metrics(self, window: Window) -> tuple[dict[str, Any], list[str]]:
        layout = self.scenario.vehicle.metric_layout()
        needed = [
            *(c for c, _ in layout.accelerations),
            *layout.ratios,
            *layout.commands,
            *layout.settle,
        ]
        missing = [n for n in needed if n not in self.signals]
        if missing:
            raise ValueError(
                f"metrics need the recorded signals {', '.join(missing)}, which this run did "
                "not record (simulation.record_signals); its online_metrics have them"
            )
        _, win, notes = self.check_window(window)
        out: dict[str, Any] = _metrics.layout_metrics(
            self.t,
            self.signals,
            layout,
            window=win,
            settling_band=self.scenario.metrics.settling_band,
        )
        if "ppf_margin" in self.signals:
            mask = (self.t >= win[0]) & (self.t <= win[1])
            margin = self["ppf_margin"][mask]
            out["ppf_min_margin"] = float(np.min(margin))
            out["ppf_violated"] = bool(np.min(margin) <= 0.0 or self.status == "ppf")
        return out, notes

    def to_dataframe(self) -> pd.DataFrame:
        """The signals as a pandas DataFrame indexed by nothing (``t`` is a column)."""
        import pandas as pd

        return pd.DataFrame(self.signals)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write every signal as one CSV column (written atomically; ``to_parquet`` and
        ``to_mat`` write the same signals with the run's metadata)."""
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
        signals: Sequence[str] | None = None,
        *,
        fig: Figure | None = None,
        ax: Axes | Sequence[Axes] | None = None,
        label: str | None = None,
    ) -> Figure:
        """One panel per signal over time; returns the matplotlib Figure.

        Without ``fig`` or ``ax`` a pyplot figure is made (``plt.show()`` shows it; the
        backend is matplotlib's choice, left alone). ``fig``: draw into that Figure (into
        its axes if it has one per signal, so a second ``plot(fig=fig)`` overlays);
        ``ax``: the Axes (one per signal) to draw into. ``label`` names the lines
        (legend). Several runs on one figure: :func:`pneumatic_suspension.plot_comparison`.
        """
        return plot_signals(self, signals, fig=fig, axes=ax, label=label)

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write every signal as one float64 Parquet column (written atomically).

        The file's schema metadata holds ``pneumatic_suspension.scenario`` (the full
        scenario as TOML), ``.status``, ``.message``, ``.stop_time`` and ``.version``
        (the package's); ``pandas.read_parquet`` / ``polars.read_parquet`` read it.
        Plain encoding, snappy-compressed: no dictionary pages (they rarely pay off on
        float signals and made writing a 10 s run at dt = 1e-4 s four times slower).
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        # each column from the array's own buffer (pa.array and pa.table would import
        # pandas, a second, to check whether they were given a pandas object)
        columns = [np.ascontiguousarray(v, dtype=np.float64) for v in self.signals.values()]
        arrays = [
            pa.Array.from_buffers(pa.float64(), c.size, [None, pa.py_buffer(c)]) for c in columns
        ]
        table = pa.Table.from_arrays(
            arrays,
            names=list(self.signals),
            metadata={f"pneumatic_suspension.{k}": str(v) for k, v in self._metadata().items()},
        )
        path = Path(path)
        atomic_write(
            path,
            lambda f: pq.write_table(table, f, compression="snappy", use_dictionary=False),
            mode="wb",
        )
        return path

    def to_mat(self, path: str | os.PathLike[str]) -> Path:
        """Write a MATLAB ``.mat`` file (``scipy.io.savemat``, format 5; atomically).

        Each signal is a variable of its own name (a column vector, SI units as in
        ``docs/architecture.md``); ``metadata`` is a struct with ``scenario``
        (the name), ``controller``, ``status``, ``message``, ``stop_time`` (s),
        ``version`` and ``scenario_toml`` (the full scenario); ``online_metrics`` a
        struct of one struct per window. In MATLAB: ``r = load("run.mat"); plot(r.t,
        r.z_s)``.
        """
        from scipy.io import savemat

        clash = sorted(set(self.signals) & {"metadata", "online_metrics"})
        if clash:
            raise ValueError(f"to_mat: signals named {clash} clash with the metadata variables")
        variables: dict[str, Any] = {
            k: np.asarray(v, dtype=np.float64).reshape(-1, 1) for k, v in self.signals.items()
        }
        variables["metadata"] = self._metadata()
        variables["online_metrics"] = {
            w: {k: float(v) for k, v in m.items()} for w, m in self.online_metrics.items()
        }
        path = Path(path)
        atomic_write(path, lambda f: savemat(f, variables, oned_as="column"), mode="wb")
        return path

    def _metadata(self) -> dict[str, Any]:
        from ._version import __version__

        return {
            "scenario": self.scenario.name,
            "controller": self.scenario.controller.name,
            "status": self.status,
            "message": self.message,
            "stop_time": float(self.stop_time),
            "version": __version__,
            "scenario_toml": self.scenario.to_toml(),
        }

    def metrics_by_window(
        self, windows: Sequence[Window] = ()
    ) -> tuple[dict[str, dict[str, Any] | None], list[str]]:
        """Offline metrics of the recorded signals per window, and notes.

        Windows ``"full"``, ``"steady"`` and each of ``windows`` (``"full"``,
        ``"steady"`` or ``(start, end)`` in s, keyed ``"T0-T1"``). A window whose
        metrics cannot be computed (fewer than 2 recorded samples, a recording rate
        below 400 Hz) is ``None`` with a note; one cut short or shorter than
        ``MIN_WINDOW_DURATION`` has its metrics and a note (see :meth:`check_window`).
        """
        out: dict[str, dict[str, Any] | None] = {}
        notes: list[str] = []
        for window in ("full", "steady", *windows):
            name = window_label(window)
            if name in out:
                continue
            try:
                out[name], window_notes = self._window_metrics(window)
            except ValueError as exc:
                out[name] = None
                notes.append(f"metrics[{name}] not computed from the recorded signals: {exc}")
            else:
                notes.extend(window_notes)
        return out, notes

    def metrics_document(self, windows: Sequence[Window] = ()) -> tuple[dict[str, Any], list[str]]:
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
        plots: bool = False,
        windows: Sequence[Window] = (),
        timeseries: TimeSeriesFormat = "parquet",
    ) -> SavedRun:
        """Write the run into ``folder`` (created): ``scenario.toml`` (the full
        scenario: running it repeats the run), the recorded signals as
        ``timeseries.parquet`` (:meth:`to_parquet`; ``timeseries="csv"``:
        ``timeseries.csv``, :meth:`to_csv`, several times slower to write and read),
        ``metrics.json`` (:meth:`metrics_document`) and, with ``plots``,
        ``response.png`` and (if the controller recorded internals) ``controller.png``.

        The files are written into a staging folder and moved into ``folder`` only when
        all of them are complete: a failure leaves ``folder`` as it was.
        """
        if timeseries not in TIMESERIES_FILES:
            raise ValueError(
                f"timeseries = {timeseries!r}: valid: {', '.join(map(repr, TIMESERIES_FILES))}"
            )
        target = Path(folder)
        doc, notes = self.metrics_document(windows)
        with staged_folder(target) as stage:
            series = stage / TIMESERIES_FILES[timeseries]
            staged = [
                write_text(stage / "scenario.toml", self.scenario.to_toml()),
                self.to_csv(series) if timeseries == "csv" else self.to_parquet(series),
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
