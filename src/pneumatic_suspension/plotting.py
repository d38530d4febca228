"""Figures of a run: the response panels, the controller's internals, PNG writing.

matplotlib is imported only when a figure is drawn. Figures are ``Figure`` objects
(no pyplot state, no backend switch) except :func:`plot_signals` without ``fig``,
which makes a pyplot figure for interactive use. The paper's own figures (3-13) are in
:mod:`pneumatic_suspension.experiments.paper_figures` and use :func:`save_figure`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from ._io import atomic_write

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


class Run(Protocol):
    """What a figure reads of a run (a ``SimulationResult``): its signals, their units,
    its controller's diagnostics, its scenario and how it ended."""

    scenario: Any
    signals: dict[str, npt.NDArray[np.float64]]
    status: str

    @property
    def completed(self) -> bool: ...

    @property
    def t(self) -> npt.NDArray[np.float64]: ...

    @property
    def units(self) -> Mapping[str, str]: ...

    @property
    def diagnostic_names(self) -> tuple[str, ...]: ...

    def __getitem__(self, name: str) -> npt.NDArray[np.float64]: ...


__all__ = [
    "CONTROLLER_PANELS",
    "PLOT_SIGNALS",
    "Run",
    "controller_figure",
    "plot_comparison",
    "plot_signals",
    "save_figure",
    "write_plots",
]

#: The quarter car's ``plot_signals`` (``response.png``); each vehicle declares its own.
PLOT_SIGNALS = ("z_s", "z_s_ddot", "RSD", "RTF", "u", "z_r")

#: Panels of the controller's figure: (title, ((signal, label, style), ...)); a panel
#: is drawn when its first signal was recorded.
CONTROLLER_PANELS: tuple[tuple[str, tuple[tuple[str, str, str], ...]], ...] = (
    ("tracking error [m]", (("e1", "e1", "-"), ("ppf_lower", "ppf lower", "--"),
                            ("ppf_upper", "ppf upper", "--"))),
    ("body velocity [m/s]", (("xhat2", "xhat2 (ESO)", "-"), ("z_s_dot", "z_s_dot", "--"))),
    ("x5 [m/s^2]", (("xhat5", "xhat5 (ESO)", "-"), ("x5", "x5", "--"))),
    ("lumped disturbance [m/s^3]", (("xhat6", "xhat6 (ESO)", "-"),)),
    ("transformed errors [-]", (("z1", "z1", "-"), ("z2", "z2", "-"), ("z3", "z3", "-"))),
    ("compensation [m/s^2]", (("compensation", "f1 compensation", "-"),)),
    ("network [-]", (("W_norm", "|W|", "-"),)),
)  # fmt: skip


def _title(result: Run, what: str = "") -> str:
    status = "" if result.completed else f" (stopped: {result.status})"
    return f"{result.scenario.name} - {result.scenario.controller.name}{what}{status}"


def _panels(
    signals: Sequence[str], fig: Figure | None, axes: Axes | Sequence[Axes] | None
) -> tuple[Figure, list[Axes]]:
    """The figure and one Axes per signal: ``axes`` if given, else the axes ``fig``
    already has (one per signal: drawing again overlays), else new ones."""
    if axes is not None:
        from matplotlib.axes import Axes as _Axes

        panels = [axes] if isinstance(axes, _Axes) else list(axes)
        if len(panels) != len(signals):
            raise ValueError(
                f"ax: {len(panels)} Axes given for {len(signals)} signals ({', '.join(signals)})"
            )
        owner = panels[0].get_figure()
        assert owner is not None
        return owner, panels  # type: ignore[return-value]
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(8, 1.9 * len(signals)), constrained_layout=True)
    if len(fig.axes) == len(signals):
        return fig, list(fig.axes)
    if fig.axes:
        raise ValueError(
            f"fig has {len(fig.axes)} Axes, not one per signal ({len(signals)}): pass a new "
            "figure, or ax= the Axes to draw into"
        )
    return fig, list(fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0])


def plot_signals(
    result: Run,
    signals: Sequence[str] | None = None,
    *,
    fig: Figure | None = None,
    axes: Axes | Sequence[Axes] | None = None,
    label: str | None = None,
) -> Figure:
    """One panel per signal over time (what ``SimulationResult.plot`` draws); into
    ``axes`` or the axes ``fig`` already has, when given (see :func:`plot_comparison`);
    ``signals`` default: the vehicle's ``plot_signals``."""
    if signals is None:
        signals = result.scenario.vehicle.plot_signals()
    missing = [n for n in signals if n not in result.signals]
    if missing:
        raise ValueError(
            f"signals {', '.join(missing)} were not recorded; recorded: {', '.join(result.signals)}"
        )
    fig, panels = _panels(signals, fig, axes)
    for ax, name in zip(panels, signals, strict=True):
        ax.plot(result.t, result[name], lw=0.9, label=label)
        unit = result.units.get(name, "")
        ax.set_ylabel(f"{name} [{unit}]" if unit else name)
        ax.grid(True, alpha=0.3)
        if label is not None:
            ax.legend(loc="upper right", fontsize="small")
    panels[-1].set_xlabel("t [s]")
    if not panels[0].get_title():
        panels[0].set_title(_title(result))
    return fig


def plot_comparison(
    results: Sequence[Run],
    signals: Sequence[str] | None = None,
    *,
    labels: Sequence[str] | None = None,
    fig: Figure | None = None,
    axes: Sequence[Axes] | None = None,
) -> Figure:
    """Several runs overlaid: one panel per signal, one line per run, a legend.

    ``labels`` name the runs (default ``"scenario (controller)"``, with the stop status
    of a run that ended early). Without ``fig`` or ``axes`` a pyplot figure is made.
    """
    if not results:
        raise ValueError("plot_comparison: no results given")
    if labels is None:
        labels = [_title(r).replace(" - ", " (", 1) + ")" for r in results]
    elif len(labels) != len(results):
        raise ValueError(f"labels: {len(labels)} labels for {len(results)} results")
    if signals is None:
        signals = results[0].scenario.vehicle.plot_signals()
    fig, panels = _panels(signals, fig, axes)
    for result, label in zip(results, labels, strict=True):
        plot_signals(result, signals, axes=panels, label=label)
    panels[0].set_title(f"{len(results)} runs")
    return fig


def controller_figure(result: Run) -> Figure | None:
    """The controller's internals over time, or ``None`` if it recorded none.

    The internals are the controller's recorded diagnostics (the signals beyond the
    vehicle's columns); a controller without known panels gets its first six
    diagnostics, one panel each.
    """
    from matplotlib.figure import Figure

    sig = result.signals
    diagnostics = list(result.diagnostic_names)
    if not diagnostics:
        return None
    panels: list[tuple[str, list[tuple[str, str, str]]]] = []
    for title, known in CONTROLLER_PANELS:
        if known[0][0] in diagnostics:
            panels.append((title, [ln for ln in known if ln[0] in sig]))
    if not panels:
        panels = [(n, [(n, n, "-")]) for n in diagnostics[:6]]
    fig = Figure(figsize=(8, 1.9 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (title, lines) in zip(axes, panels, strict=True):
        for name, label, style in lines:
            ax.plot(result.t, sig[name], style, lw=0.9, label=label)
        ax.set_ylabel(title)
        ax.grid(True, alpha=0.3)
        if len(lines) > 1:
            ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(result, " internals"))
    return fig


def save_figure(fig: Any, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG (atomically); returns ``path``."""
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=dpi), mode="wb")
    return path


def corner_figure(result: Run) -> Figure | None:
    """Each corner of a vehicle with several, a column of panels (its
    ``corner_quantities``: RSD, RTF, u), or ``None`` for a one-corner vehicle or a run
    that recorded none of them."""
    from matplotlib.figure import Figure

    vehicle = result.scenario.vehicle
    corners = vehicle.corners
    quantities = [
        q for q in vehicle.corner_quantities() if all(f"{c}.{q}" in result.signals for c in corners)
    ]
    if len(corners) < 2 or not quantities:
        return None
    fig = Figure(figsize=(3.2 * len(corners), 1.9 * len(quantities)), layout="constrained")
    axes = fig.subplots(len(quantities), len(corners), sharex=True, sharey="row", squeeze=False)
    for j, corner in enumerate(corners):
        for i, q in enumerate(quantities):
            ax = axes[i, j]
            ax.plot(result.t, result[f"{corner}.{q}"], lw=0.8)
            unit = result.units.get(f"{corner}.{q}", "")
            if j == 0:
                ax.set_ylabel(f"{q} [{unit}]" if unit else q)
            if i == 0:
                ax.set_title(corner)
            ax.grid(True, alpha=0.3)
        axes[-1, j].set_xlabel("t [s]")
    fig.suptitle(_title(result, " corners"))
    return fig


def write_plots(result: Run, folder: Path) -> list[Path]:
    """``response.png`` (the vehicle's ``plot_signals``), ``corners.png`` (a vehicle with
    several corners: a panel per corner, :func:`corner_figure`), ``spectrum.png`` (the
    PSD of the body acceleration with ISO 2631-1 Wk over it,
    :func:`.spectra.result_spectrum_figure`) and, if the controller recorded internals,
    ``controller.png``."""
    from matplotlib.figure import Figure

    from .spectra import result_spectrum_figure

    signals = [s for s in result.scenario.vehicle.plot_signals() if s in result.signals]
    response = Figure(figsize=(8, 1.9 * len(signals)), layout="constrained")
    written = [save_figure(plot_signals(result, signals, fig=response), folder / "response.png")]
    corners = corner_figure(result)
    if corners is not None:
        written.append(save_figure(corners, folder / "corners.png"))
    spectrum = result_spectrum_figure(result)
    if spectrum is not None:
        written.append(save_figure(spectrum, folder / "spectrum.png"))
    internals = controller_figure(result)
    if internals is not None:
        written.append(save_figure(internals, folder / "controller.png"))
    return written
