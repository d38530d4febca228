"""The files of a frequency-response study (:func:`write_study`): the linearised curves
(``frequency_response.csv``), the stepped-sine runs with the linearised values beside
them (``simulated_response.csv``), the figure (``frequency_response.png``) and
``summary.json``; written together or not at all (a staging folder)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._io import staged_folder, write_json, write_text
from .stepped_sines import SETTLED_TOLERANCE

if TYPE_CHECKING:
    from .study import FrequencyResponseStudy

__all__ = ["FILES", "curves_csv", "simulated_csv", "summary", "write_study"]

#: The files :func:`write_study` writes.
FILES = (
    "frequency_response.csv", "simulated_response.csv", "frequency_response.png", "summary.json",
)  # fmt: skip

SIMULATED_COLUMNS = (
    "system", "f_Hz", "output", "simulated_mag", "simulated_phase_deg", "linear_mag",
    "linear_phase_deg", "discrepancy", "settled", "distortion", "max_abs_u_V", "saturated",
    "max_abs_rtf", "lifts_off", "status",
)  # fmt: skip


def _deg(h: complex) -> float:
    return math.degrees(np.angle(h)) if np.isfinite(h) else math.nan


def _num(value: float, spec: str = ".10g") -> str:
    return format(value, spec) if math.isfinite(value) else ""


def curves_csv(study: FrequencyResponseStudy) -> str:
    """``f_Hz``, then ``<system>_<output>_mag`` and ``_phase_deg`` of each linearised loop."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    header = ["f_Hz"]
    for label, per_output in study.curves.items():
        for o in per_output:
            header += [f"{label}_{o}_mag", f"{label}_{o}_phase_deg"]
    writer.writerow(header)
    for k, f in enumerate(study.curve_frequencies):
        row = [f"{f:.10g}"]
        for per_output in study.curves.values():
            for h in per_output.values():
                row += [f"{abs(h[k]):.10g}", f"{math.degrees(np.angle(h[k])):.6f}"]
        writer.writerow(row)
    return buf.getvalue()


def simulated_csv(study: FrequencyResponseStudy) -> str:
    """One row per system, frequency and output (:data:`SIMULATED_COLUMNS`; the linear
    columns empty where the loop has no linearised response)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(SIMULATED_COLUMNS)
    for s in study.systems:
        by_key = {(d.frequency, d.output): d for d in s.discrepancies}
        for p in s.measured.points:
            for o in s.measured.outputs:
                h = p.response[o]
                d = by_key.get((p.frequency, o))
                lin = d.linear if d is not None else complex(math.nan, math.nan)
                writer.writerow(
                    [s.name, f"{p.frequency:.6g}", o, _num(abs(h)), _num(_deg(h), ".6f"),
                     _num(abs(lin)), _num(_deg(lin), ".6f"),
                     "" if d is None else _num(d.relative, ".6e"), _num(p.settled, ".3e"),
                     _num(p.distortion[o], ".3e"), _num(p.max_abs_u, ".6g"),
                     str(p.saturated).lower(), _num(p.max_abs_rtf, ".6g"),
                     str(p.lifts_off).lower(), p.status]
                )  # fmt: skip
    return buf.getvalue()


def summary(study: FrequencyResponseStudy) -> dict[str, Any]:
    """The content of ``summary.json``."""
    systems: dict[str, Any] = {}
    for s in study.systems:
        m = s.measured
        entry: dict[str, Any] = {
            "settle_time_s": m.points[0].settle if m.points else None,
            "saturated_at_Hz": [p.frequency for p in m.points if p.saturated],
            "lifts_off_at_Hz": [p.frequency for p in m.points if p.lifts_off],
            "not_periodic_at_Hz": [p.frequency for p in m.unsettled],
            "failed": {f"{p.frequency:g}": p.status for p in m.failed},
            "linearised": s.linear is not None,
        }
        if s.linear is None:
            entry["no_linearised_response"] = s.no_linear
        else:
            lin = s.linear
            entry |= {
                "stable": lin.stable,
                "slowest_decay_rate": lin.decay_rate,
                "equilibrium": {"t": lin.equilibrium_time, "plant_state": lin.plant_state,
                                "valve_voltage": lin.valve_voltage},
                "max_discrepancy": s.max_discrepancy,
                "max_discrepancy_by_output": {
                    o: max((d.relative for d in s.discrepancies if d.output == o
                            and math.isfinite(d.relative)), default=math.nan)
                    for o in m.outputs
                },
            }  # fmt: skip
        systems[s.name] = entry
    problems = study.problems()
    return {
        "scenario": study.scenario,
        "controller": study.controller,
        "amplitude_m": study.amplitude,
        "input": study.input,
        "outputs": [o for o, _, _ in study.transmissibilities],
        "frequencies_Hz": [float(f) for f in study.systems[-1].measured.frequencies],
        "tolerance": study.tolerance,
        "settled_tolerance": SETTLED_TOLERANCE,
        "agree": not problems,
        "problems": problems,
        "notes": list(study.notes),
        "systems": systems,
    }


def write_study(study: FrequencyResponseStudy, out: Path) -> list[Path]:
    """Write :data:`FILES` into ``out`` (created), all of them or none; returns them."""
    from ..plotting import save_figure
    from .figure import response_figure

    curves, simulated, doc = curves_csv(study), simulated_csv(study), summary(study)
    figure = response_figure(study)
    with staged_folder(out) as stage:
        write_text(stage / FILES[0], curves)
        write_text(stage / FILES[1], simulated)
        save_figure(figure, stage / FILES[2], dpi=110)
        write_json(stage / FILES[3], doc)
    return [out / name for name in FILES]
