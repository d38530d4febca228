"""Figures 3-13 of the paper, from the four runs of the reproduction."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers.ppf import PrescribedPerformance
from ..plotting import save_figure
from ..result import SimulationResult

LABELS = {
    "passive": "Passive",
    "backstepping": "Backstepping",
    "eso_backstepping": "ESO backstepping",
    "proposed": "Proposed",
}
COLOURS = {
    "passive": "0.45",
    "backstepping": "tab:blue",
    "eso_backstepping": "tab:green",
    "proposed": "tab:red",
}

FIGURES: tuple[tuple[str, str], ...] = (
    ("fig03_sprung_mass_displacement", "Figure 3. Sprung mass displacement"),
    ("fig04_tracking_error", "Figure 4. Tracking error of sprung mass displacement"),
    ("fig05_sprung_mass_acceleration", "Figure 5. Sprung mass acceleration"),
    ("fig06_relative_suspension_deflection", "Figure 6. Relative suspension deflection"),
    ("fig07_relative_tire_force", "Figure 7. Relative tire force"),
    ("fig08_control_signal", "Figure 8. Control signal"),
    ("fig09_road_profile", "Figure 9. Road profile"),
    ("fig10_estimation_x1", "Figure 10. Estimation of x1 and estimation error"),
    ("fig11_estimation_x2", "Figure 11. Estimation of x2 and estimation error"),
    ("fig12_estimation_x5", "Figure 12. Estimation of x5 and estimation error"),
    ("fig13_adaptive_law", "Figure 13. Adaptive law"),
)

ZOOM_START = 0.5  # s: lower panels show t >= 0.5 s, past the first transient


def write_figures(results: Mapping[str, SimulationResult], out: Path) -> list[Path]:
    """Write the eleven PNGs into ``out``; returns their paths."""
    # Figure objects, not pyplot: no global state and no backend switch in the caller's
    # session (the PNGs are drawn by the Agg canvas Figure.savefig attaches).
    from matplotlib.figure import Figure

    paths: list[Path] = []

    def save(fig: Any, stem: str) -> None:
        paths.append(save_figure(fig, out / f"{stem}.png"))

    def compare(
        stem: str,
        title: str,
        signal: str,
        ylabel: str,
        names: tuple[str, ...] = tuple(results),
        extra: Callable[[Any, bool], None] | None = None,
    ) -> None:
        fig = Figure(figsize=(8, 6), layout="constrained")
        axes = fig.subplots(2, 1)
        for ax, zoom in zip(axes, (False, True), strict=True):
            for name in names:
                r = results[name]
                t = r.t
                sel = t >= ZOOM_START if zoom else slice(None)
                ax.plot(t[sel], r[signal][sel], lw=1.0, color=COLOURS[name], label=LABELS[name])
            if extra is not None:
                extra(ax, zoom)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
        axes[0].set_title(title)
        axes[1].set_title(f"detail, t >= {ZOOM_START} s", fontsize=9)
        axes[1].set_xlabel("t [s]")
        axes[0].legend(fontsize=8, ncol=2)
        save(fig, stem)

    titles = dict(FIGURES)
    compare(
        "fig03_sprung_mass_displacement", titles["fig03_sprung_mass_displacement"], "z_s", "z_s [m]"
    )

    def funnel(ax: Any, zoom: bool) -> None:
        t = next(iter(results.values())).t
        sel = t >= ZOOM_START if zoom else slice(None)
        lo, hi = PrescribedPerformance().bounds(t[sel])  # the paper's funnel: the defaults
        ax.plot(t[sel], lo, "k--", lw=0.8, label="PPF bounds")
        ax.plot(t[sel], hi, "k--", lw=0.8)

    ppf_names = tuple(n for n in results if n != "passive")
    compare(
        "fig04_tracking_error", titles["fig04_tracking_error"], "z_s", "e1 [m]", ppf_names, funnel
    )
    compare(
        "fig05_sprung_mass_acceleration",
        titles["fig05_sprung_mass_acceleration"],
        "z_s_ddot",
        "z_s'' [m/s^2]",
    )
    compare(
        "fig06_relative_suspension_deflection",
        titles["fig06_relative_suspension_deflection"],
        "RSD",
        "RSD [-]",
    )
    compare("fig07_relative_tire_force", titles["fig07_relative_tire_force"], "RTF", "RTF [-]")
    compare("fig08_control_signal", titles["fig08_control_signal"], "u", "u [V]", ppf_names)

    r0 = next(iter(results.values()))
    fig = Figure(figsize=(8, 3), layout="constrained")
    ax = fig.subplots()
    ax.plot(r0.t, r0["z_r"], color="k", lw=1.0)
    ax.set(title=titles["fig09_road_profile"], xlabel="t [s]", ylabel="z_r [m]")
    ax.grid(True, alpha=0.3)
    save(fig, "fig09_road_profile")

    est = [n for n in ("eso_backstepping", "proposed") if n in results]
    for stem, true_sig, est_sig, label in (
        ("fig10_estimation_x1", "z_s", "xhat1", "x1 [m]"),
        ("fig11_estimation_x2", "z_s_dot", "xhat2", "x2 [m/s]"),
        ("fig12_estimation_x5", "x5", "xhat5", "x5 [m/s^2]"),
    ):
        fig = Figure(figsize=(8, 6), layout="constrained")
        axes = fig.subplots(2, 1, sharex=True)
        for name in est:
            r = results[name]
            axes[0].plot(
                r.t, r[est_sig], lw=1.0, color=COLOURS[name], label=f"{LABELS[name]}: estimate"
            )
            axes[1].plot(
                r.t, r[true_sig] - r[est_sig], lw=1.0, color=COLOURS[name], label=LABELS[name]
            )
        if est:
            r = results[est[-1]]
            axes[0].plot(r.t, r[true_sig], "k--", lw=0.8, label="true (proposed run)")
        axes[0].set(title=titles[stem], ylabel=label)
        axes[1].set(ylabel="estimation error", xlabel="t [s]")
        if est:
            err = np.abs(results[est[-1]][true_sig] - results[est[-1]][est_sig])
            late = results[est[-1]].t >= ZOOM_START
            if late.any():
                lim = 1.5 * float(np.max(err[late])) or 1.0
                axes[1].set_ylim(-lim, lim)
                axes[1].set_title(f"error axis scaled to t >= {ZOOM_START} s", fontsize=9)
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        save(fig, stem)

    fig = Figure(figsize=(8, 3), layout="constrained")
    ax = fig.subplots()
    if "proposed" in results and "W_norm" in results["proposed"].signals:
        r = results["proposed"]
        ax.plot(r.t, r["W_norm"], color=COLOURS["proposed"], lw=1.0)
    ax.set(title=titles["fig13_adaptive_law"] + " (||W_hat||)", xlabel="t [s]", ylabel="||W_hat||")
    ax.grid(True, alpha=0.3)
    save(fig, "fig13_adaptive_law")
    return paths
