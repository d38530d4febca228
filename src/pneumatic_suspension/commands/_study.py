"""What ``robustness`` adds for a study on a whole car and for a reduced run of any study:
the table of every controller against passive on the body's figures (the vibration total
value, roll and pitch per g, the worst corner's travel and tyre load), ``--subset``, and the
words ``robustness --help`` says a varied table (the loads, the manoeuvres) in."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..sweeps import SweepSpec

__all__ = ["BODY_RELATIVE_COLUMNS", "body_relative", "print_body_relative", "subset_sweep",
           "table_values", "value_range"]  # fmt: skip


def value_range(values: list[Any], unit: str = "") -> str:
    """``450-650 kg`` (a range of numbers), ``A-C`` (of letters) or the one value."""
    tail = f" {unit}" if unit else ""
    if len(values) == 1:
        return f"{values[0]:g}{tail}" if isinstance(values[0], float) else f"{values[0]}{tail}"
    low, high = values[0], values[-1]
    if all(isinstance(v, int | float) for v in values):
        return f"{min(values):g}-{max(values):g}{tail}"
    return f"{low}-{high}{tail}"


def table_values(field: str, values: list[Any]) -> str | None:
    """A whole table varied by the grid, in words: ``vehicle`` tables by their model and
    the range of their sprung masses, ``manoeuvres`` lists by their types (``none`` for
    an empty one); None for another field."""
    if field == "vehicle" and all(isinstance(v, dict) for v in values):
        models = sorted({str(v.get("model", "quarter_car")) for v in values})
        masses = [float(v["sprung_mass"]) for v in values if "sprung_mass" in v]
        mass = f" {value_range(masses, 'kg')}" if masses else ""
        return f"{'/'.join(models)}{mass}"
    if field == "manoeuvres" and all(isinstance(v, list) for v in values):
        return ", ".join(
            "+".join(str(m.get("type", "?")) for m in v) if v else "none" for v in values
        )
    return None


def _matches(value: Any, text: str) -> bool:
    """Whether the grid value ``value`` is the one ``text`` names (numbers by value)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value) == text
    try:
        return float(text) == float(value)
    except ValueError:
        return False


def subset_sweep(spec: SweepSpec, items: list[str]) -> SweepSpec:
    """``spec`` with its grid restricted by ``--subset FIELD=VALUES`` items (the option's
    help); a ValueError names the option, the field or value and the valid ones."""
    from ..sweeps.spec import sweep_from_dict

    if not items:
        return spec
    data = spec.model_dump(exclude_none=True)
    grid = data.get("grid", {})
    for item in items:
        field, sep, values = item.partition("=")
        field = field.strip()
        if not sep or not values.strip():
            raise ValueError(f"--subset {item!r}: expected FIELD=VALUE[,VALUE...]")
        if field not in grid:
            raise ValueError(
                f"--subset {item!r}: {field!r} is not a grid field of {spec.name} (valid: "
                f"{', '.join(grid)})"
            )
        full = list(grid[field])
        kept: list[Any] = []
        for text in (v.strip() for v in values.split(",")):
            if text.startswith("#"):
                n = int(text[1:]) if text[1:].isdigit() else 0
                if not 1 <= n <= len(full):
                    raise ValueError(
                        f"--subset {item!r}: {text} is not one of #1-#{len(full)} "
                        f"(the {len(full)} values of {field})"
                    )
                picked = [full[n - 1]]
            else:
                picked = [v for v in full if _matches(v, text)]
                if not picked:
                    valid = ", ".join(
                        str(v) if isinstance(v, str | int | float) else f"#{i + 1}"
                        for i, v in enumerate(full)
                    )
                    raise ValueError(
                        f"--subset {item!r}: {text!r} is not a value of {field} (valid: {valid})"
                    )
            kept += [v for v in picked if v not in kept]
        grid[field] = [v for v in full if v in kept]  # the file's order
    return sweep_from_dict(data, root=spec.root)


#: The whole-vehicle table's columns: (key, heading, unit).
BODY_RELATIVE_COLUMNS = (
    ("controller", "controller", ""), ("runs", "runs", ""), ("failed", "failed", ""),
    ("failures", "failures", ""), ("pairs", "pairs", ""),
    ("vtv_ratio_mean", "VTV ratio mean", "-"), ("vtv_ratio_max", "worst", "-"),
    ("vtv_ratio_below_1", "better", "-"), ("roll_per_g_max", "max roll/g", "deg/g"),
    ("pitch_per_g_max", "max pitch/g", "deg/g"), ("max_abs_rsd", "max travel |RSD|", "-"),
    ("max_abs_rtf", "worst tyre |RTF|", "-"), ("rms_u", "RMS u", "V"),
)  # fmt: skip


def body_relative(df: Any, window: str, reference: str = "passive") -> Any:
    """Per controller of a sweep on a car with a body (its table has ``WINDOW.vtv``):
    runs, failed runs (status != ok) and their statuses, the pairs with the
    ``reference`` run on the same load, road, speed and manoeuvre (both finished), the
    mean and worst ratio of the vibration total value (ISO 2631-1, heave, pitch and
    roll) to the reference's and the share below 1, and over the finished runs the
    largest roll and pitch per g (deg/g; NaN without a manoeuvre), max|RSD| (the worst
    corner's travel over its rattle space), max|RTF| (the worst corner's dynamic tyre load
    over its static load) and the pooled RMS valve voltage (V)."""
    import pandas as pd

    from ..sweeps.relative import per_controller, ratios

    largest = ("roll_per_g", "pitch_per_g", "max_abs_rsd", "max_abs_rtf")
    rows = per_controller(df, ratios(df, reference, window, metric="vtv"), window, largest)
    names = {
        "ratio_mean": "vtv_ratio_mean", "ratio_max": "vtv_ratio_max",
        "ratio_below_1": "vtv_ratio_below_1", "roll_per_g": "roll_per_g_max",
        "pitch_per_g": "pitch_per_g_max",
    }  # fmt: skip
    rows = [{names.get(k, k): v for k, v in row.items()} for row in rows]
    return pd.DataFrame(rows, columns=[c for c, _, _ in BODY_RELATIVE_COLUMNS])


def _num(v: Any, spec: str) -> str:
    return (
        "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)
    )


def print_body_relative(out: Path, window: str) -> list[Path]:
    """On a car with a body: :func:`body_relative` printed and written as
    ``DIR/relative_to_passive_body.{json,md}``; nothing (``[]``) otherwise."""
    import json

    import pandas as pd

    from ..sweeps.analysis import DEFAULT_REFERENCE

    df = pd.read_parquet(out / "results.parquet")
    if f"{window}.vtv" not in df.columns or not (controllers_of(df) == DEFAULT_REFERENCE).any():
        return []
    table = body_relative(df, window, DEFAULT_REFERENCE)
    head = (f"{'controller':<18}{'runs':>5}{'failed':>7}{'VTV mean':>9}{'worst':>7}"
            f"{'roll/g':>8}{'pitch/g':>8}{'max|RSD|':>9}{'max|RTF|':>9}{'RMS u V':>8}"
            "  failures")  # fmt: skip
    lines = [head]
    for r in table.to_dict("records"):
        lines.append(
            f"{r['controller']:<18}{r['runs']:>5}{r['failed']:>7}"
            f"{_num(r['vtv_ratio_mean'], '.3f'):>9}{_num(r['vtv_ratio_max'], '.3f'):>7}"
            f"{_num(r['roll_per_g_max'], '.2f'):>8}{_num(r['pitch_per_g_max'], '.2f'):>8}"
            f"{_num(r['max_abs_rsd'], '.3f'):>9}{_num(r['max_abs_rtf'], '.3f'):>9}"
            f"{_num(r['rms_u'], '.2f'):>8}  {r['failures'] or '-'}"
        )
    title = (f"whole car relative to {DEFAULT_REFERENCE} on the same load, road, speed and "
             f"manoeuvre ({window}; VTV: ISO 2631-1 vibration total value; roll/g, pitch/g "
             "deg/g, the largest over the runs with a manoeuvre):")  # fmt: skip
    print(f"\n{title}")
    print("\n".join(lines))
    json_path = out / f"relative_to_{DEFAULT_REFERENCE}_body.json"
    records = json.loads(table.to_json(orient="records"))  # NaN -> null
    units = {c: u for c, _, u in BODY_RELATIVE_COLUMNS if u}
    doc = {"reference": DEFAULT_REFERENCE, "window": window, "units": units,
           "controllers": records}  # fmt: skip
    json_path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    md_path = out / f"relative_to_{DEFAULT_REFERENCE}_body.md"
    md_path.write_text(f"{title}\n\n```\n" + "\n".join(lines) + "\n```\n", encoding="utf-8")
    return [json_path, md_path]


def controllers_of(df: Any) -> Any:
    """The controller name of every row of a sweep's table."""
    from ..sweeps.relative import controllers

    return controllers(df)
