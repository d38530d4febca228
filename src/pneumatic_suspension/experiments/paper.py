"""The paper's simulation study (section 4): the reproduction (the preset itself is
:mod:`pneumatic_suspension.paper_preset`).

:func:`reproduce` runs passive, traditional backstepping, ESO backstepping and the
proposed controller on the paper scenario, and writes Figures 3-13, ``metrics.json``,
``metrics.md`` and the paper's claims against what the run gives, and ``report.html``
(all of it on one page: :mod:`pneumatic_suspension.report`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._io import jsonable, write_json, write_text
from ..controllers.ppf import PrescribedPerformance
from ..metric_registry import METRICS, RATIO_METRIC_KEYS, TABLE_METRIC_KEYS
from ..paper_preset import PAPER_CONTROLLERS, PAPER_RHO_INF, PAPER_STEADY_START
from ..report import PaperStudy, write_paper_report
from .paper_figures import FIGURES, LABELS, write_figures

__all__ = ["PAPER_CONTROLLERS", "paper_claims", "reproduce", "run_metrics"]

# -- reproduction ---------------------------------------------------------------------
STEADY_START = PAPER_STEADY_START  # s: the "steady" window is t >= 2 s
PAPER_RMS_REDUCTION = 69.43  # %, section 4.2
PAPER_CONVERGENCE_TIME = 1.2  # s, section 4.2 (Figure 4)
CONVERGENCE_TOLERANCE = 0.4  # s: "about 1.2 s" read as 0.8-1.6 s
REDUCTION_TOLERANCE = 10.0  # percentage points
_SETTLING_BAND = PAPER_RHO_INF  # m: rho_inf, the settling band of e1
PAPER_PPF = PrescribedPerformance()  # the defaults are section 4.1's funnel


#: Names the paper's report gives registry metrics (the settling of the tracking error e1).
PAPER_METRIC_NAMES = {"settling_time": "e1_settling_time"}


def run_metrics(result: Any, window: tuple[float, float]) -> dict[str, Any]:
    """The metrics ``metrics.json`` reports for one run and window.

    ``ppf_min_margin`` / ``ppf_violated`` are measured against the paper's funnel for
    every controller (those without a funnel too), from the recorded ``z_s``.
    """
    m = result.metrics(window)
    t = result.t
    mask = (t >= window[0]) & (t <= window[1])
    lower, upper = PAPER_PPF.bounds(t[mask])
    e1 = result["z_s"][mask]
    margin = float(np.min(np.minimum(upper - e1, e1 - lower)))
    funnel = {"ppf_violated": bool(margin <= 0.0), "ppf_min_margin": margin}
    # every registered metric but the sample count, in the registry's order
    return {
        PAPER_METRIC_NAMES.get(k.name, k.name): funnel[k.name]
        if k.source == "funnel"
        else m[k.name]
        for k in METRICS
        if k.kind != "count"
    }


def _pct(new: float, base: float) -> float:
    return 100.0 * (base - new) / base


def paper_claims(metrics: dict[str, dict[str, dict[str, Any]]]) -> list[dict[str, Any]]:
    """The paper's claims against this run; each judged as stated, never re-defined."""
    full = {c: metrics[c]["full"] for c in metrics}
    steady = {c: metrics[c]["steady"] for c in metrics}
    claims: list[dict[str, Any]] = []

    red_full = _pct(full["proposed"]["rms_acc"], full["passive"]["rms_acc"])
    red_steady = _pct(steady["proposed"]["rms_acc"], steady["passive"]["rms_acc"])
    ok = abs(red_full - PAPER_RMS_REDUCTION) <= REDUCTION_TOLERANCE
    why = (
        f"Whole run: {red_full:.1f}% (judged; tolerance +-{REDUCTION_TOLERANCE:.0f} points). "
        f"From t = {STEADY_START:g} s: {red_steady:.1f}%. "
    )
    if not ok:
        why += (
            "Over the whole run the first 0.1 s dominate: with x1(0) = 0.05 m at 86% of the "
            "funnel and k1 = 100, the virtual controls demand over 100 m/s^2 at t = 0 "
            f"(peak |acc| {full['proposed']['peak_acc']:.1f} m/s^2, peak |u| "
            f"{full['proposed']['max_abs_u']:.0f} V with no valve limit in the paper). "
            "Once converged, the observer cancels the known-structure road and disturbances "
            "almost completely, so the steady reduction is far larger than 69%. The paper "
            "does not say over which interval its RMS was taken."
        )
    claims.append(
        {
            "claim": "RMS body acceleration of the proposed controller vs passive",
            "paper": f"{PAPER_RMS_REDUCTION}% lower",
            "this_run": {"full_percent_lower": red_full, "steady_percent_lower": red_steady},
            "reproduced": bool(ok),
            "why": why,
        }
    )

    ts = full["proposed"]["e1_settling_time"]
    ok = bool(np.isfinite(ts) and abs(ts - PAPER_CONVERGENCE_TIME) <= CONVERGENCE_TOLERANCE)
    band = 1000 * _SETTLING_BAND
    claims.append(
        {
            "claim": "tracking error e1 of the proposed controller converges by about 1.2 s",
            "paper": "about 1.2 s (Figure 4)",
            "this_run": {"e1_settling_time_s": ts, "band_m": _SETTLING_BAND},
            "reproduced": ok,
            "why": (
                f"e1 stays within +-{band:.1f} mm (rho_inf, the steady bound the paper "
                f"prescribes) from t = {ts:.3f} s on; 'about 1.2 s' read as 0.8-1.6 s. "
            )
            + (
                ""
                if ok
                else "It converges faster here: k1 = 100 acts on the transformed error z1, "
                "which is large near the funnel's edge, so e1 enters the band in well under "
                "a second; the paper does not say which band its 1.2 s refers to."
            ),
        }
    )

    for key, name in (("max_abs_rsd", "RSD"), ("max_abs_rtf", "RTF")):
        vf = full["proposed"][key]
        vs = steady["proposed"][key]
        ok = bool(vf < 1.0)
        why = f"max |{name}| = {vf:.3f} over the whole run, {vs:.3f} from t = 2 s. "
        if not ok and name == "RSD":
            why += (
                "The paper's own initial state x1(0) = 0.05 m exceeds the rattle space "
                "z_R = 0.04 m, so RSD(0) = 1.25 for every controller; the transient then "
                "drives the wheel hard. In steady state it is within limits."
            )
        elif not ok:
            why += (
                "The first 0.1 s push the wheel into the road (dynamic tire force above "
                "the static load); in steady state it is far within limits."
            )
        claims.append(
            {
                "claim": f"{name} of the proposed controller stays within its limit (< 1)",
                "paper": "within limits (Figures 6-7)",
                "this_run": {"full": vf, "steady": vs},
                "reproduced": ok,
                "why": why,
            }
        )

    inside = {c: not full[c]["ppf_violated"] for c in ("eso_backstepping", "proposed")}
    claims.append(
        {
            "claim": "e1 stays inside the prescribed performance funnel (ESO backstepping and "
            "proposed)",
            "paper": "both inside (Figure 4)",
            "this_run": {
                c: {"inside": inside[c], "min_margin_m": full[c]["ppf_min_margin"]} for c in inside
            },
            "reproduced": bool(all(inside.values())),
            "why": "minimum distance of e1 to the nearer bound over the whole run",
        }
    )

    order = ["proposed", "eso_backstepping", "backstepping", "passive"]
    by_full = sorted(order, key=lambda c: full[c]["rms_acc"])
    by_steady = sorted(order, key=lambda c: steady[c]["rms_acc"])
    ok = by_full == order
    claims.append(
        {
            "claim": "ordering of RMS body acceleration: proposed < ESO backstepping < "
            "backstepping < passive",
            "paper": " < ".join(order),
            "this_run": {"full": " < ".join(by_full), "steady": " < ".join(by_steady)},
            "reproduced": bool(ok),
            "why": "judged on the whole run"
            + (
                ""
                if ok
                else "; the transient of the first 0.1 s decides the whole-run ranking, see the "
                "first claim"
            ),
        }
    )
    return claims


def reproduce(
    out_dir: str | Path = "results/paper",
    *,
    duration: float = 10.0,
    dt: float = 1.0e-4,
    log: Callable[[str], None] | None = print,
) -> dict[str, Any]:
    """Run the paper study and write figures, ``metrics.json``, ``metrics.md`` and
    ``report.html``.

    Returns the ``metrics.json`` content. ``duration`` (s) may be shortened (CI); the
    steady window is ``t >= 2 s`` (empty, then reported as null, if duration < 2 s).
    ``log`` is called with a line before and after each controller's run (progress;
    ``None``: silent).
    """

    from ..scenario import paper_scenario
    from ..simulator import run_scenario

    out = Path(out_dir)
    scenarios = {  # validated before anything is written
        name: paper_scenario(name, simulation__duration=float(duration), simulation__dt=float(dt))
        for name in PAPER_CONTROLLERS
    }
    results = {}
    timings = {}
    for i, (name, sc) in enumerate(scenarios.items(), start=1):
        if log is not None:
            log(f"running {name} ({i}/{len(scenarios)}, {duration:g} s simulated) ...")
        t0 = time.perf_counter()
        results[name] = run_scenario(sc, on_error="return")
        timings[name] = time.perf_counter() - t0
        if log is not None:
            r = results[name]
            log(
                f"{name:>17}: {r.status} ({timings[name]:.2f} s)"
                + ("" if r.completed else f" - {r.message}")
            )
    metrics: dict[str, dict[str, Any]] = {}
    for name, r in results.items():
        entry: dict[str, Any] = {"full": run_metrics(r, (0.0, np.inf)), "status": r.status}
        has_steady = r.t.size and r.t[-1] >= STEADY_START
        entry["steady"] = run_metrics(r, (STEADY_START, np.inf)) if has_steady else None
        if not r.completed:
            entry["message"] = r.message
        metrics[name] = entry
    have_steady = all(metrics[c]["steady"] is not None for c in metrics)
    claims = paper_claims(metrics) if have_steady else []
    report = {
        "scenario": "paper (section 4.1)",
        "duration_s": duration,
        "dt_s": dt,
        "controllers": metrics,
        "claims": claims,
        "runtime_s": timings,
    }
    out.mkdir(parents=True, exist_ok=True)
    figures = write_figures(results, out)
    report["figures"] = [p.name for p in figures]
    write_json(out / "metrics.json", report)
    write_text(out / "metrics.md", metrics_markdown(report))
    study = PaperStudy(LABELS, MD_KEYS, STEADY_START, dict(FIGURES))
    scenario_toml = {n: sc.to_toml() for n, sc in scenarios.items()}
    write_paper_report(out, jsonable(report), scenario_toml, study)
    return jsonable(report)


#: Rows of the tables of ``metrics.md``: the registry's comparable metrics.
MD_KEYS = tuple(PAPER_METRIC_NAMES.get(k, k) for k in TABLE_METRIC_KEYS)
#: The rows of :data:`MD_KEYS` that get a % change against passive (not the margin).
RATIO_KEYS = tuple(PAPER_METRIC_NAMES.get(k, k) for k in RATIO_METRIC_KEYS)


def metrics_markdown(report: dict[str, Any]) -> str:
    """``metrics.md``: the comparison tables (vs passive) and the claims."""
    from ..metrics import comparison_markdown, comparison_table

    lines = [
        "# Paper reproduction: metrics",
        "",
        f"Scenario: {report['scenario']}, {report['duration_s']:g} s at dt = "
        f"{report['dt_s']:g} s. `full` = the whole run, `steady` = t >= {STEADY_START:g} s. "
        "Units: m/s^2 (acceleration), m/s^1.75 (VDV), V (u), m (margin), s (settling).",
        "",
        f"`e1_settling_time`: the time from which |e1| stays within {_SETTLING_BAND:g} m "
        "(rho_inf) up to the end of the window; a value equal to the window's start means "
        "e1 is inside the band throughout the window (in `steady`: "
        f"{STEADY_START:g} = settled before the window began). `ppf_min_margin`: the "
        "smallest distance of e1 to the paper's funnel (negative: outside; for passive "
        "and backstepping, which have no funnel, measured against the paper's).",
        "",
    ]
    ctrl = report["controllers"]
    for window in ("full", "steady"):
        runs = {LABELS[c]: ctrl[c][window] for c in ctrl if ctrl[c][window] is not None}
        if len(runs) < 2:
            continue
        table = comparison_table(runs, baseline="Passive", keys=list(MD_KEYS),
                                 ratio_keys=RATIO_KEYS)  # fmt: skip
        lines += [f"## Window `{window}`", "", comparison_markdown(table), ""]
    if report["claims"]:
        lines += [
            "## The paper's claims",
            "",
            "| claim | paper | this run | reproduced | why |",
            "|---|---|---|---|---|",
        ]
        for c in report["claims"]:
            this = json.dumps(jsonable(c["this_run"]))
            yes = "yes" if c["reproduced"] else "**no**"
            lines.append(f"| {c['claim']} | {c['paper']} | `{this}` | {yes} | {c['why']} |")
        lines.append("")
    return "\n".join(lines)
