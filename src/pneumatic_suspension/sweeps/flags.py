"""What a sweep's run did that its metrics alone do not say at a glance, per row of the
results table: the tyre lifted off (``max |RTF| >= 1``), the valve sat at its voltage
limit (``max |u| >= actuator.voltage_limit``), the controller left its funnel
(``ppf_min_margin <= 0`` over the whole run, or the run stopped for it). The analysis
counts them per controller (the summary table) and marks them in the figures."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

__all__ = ["FLAGS", "Flag", "base_scenario_of", "cell_letters", "run_flags", "voltage_limits"]


class Flag(NamedTuple):
    """``key`` (the column of :func:`run_flags`), its ``label`` in tables, its
    ``letter`` in heat-map cells, its ``marker`` in line plots and its ``rule``."""

    key: str
    label: str
    letter: str
    marker: str
    rule: str

    @property
    def meaning(self) -> str:
        """``"label (rule)"``."""
        return f"{self.label} ({self.rule})"


FLAGS: tuple[Flag, ...] = (
    Flag("lift_off", "tyre lift-off", "L", "v", "max|RTF| >= 1"),
    Flag("saturated", "valve at its limit", "S", "s", "max|u| at actuator.voltage_limit"),
    Flag("funnel_left", "funnel left", "F", "D",
         "PPF margin <= 0, or the run stopped for it"),
)  # fmt: skip
_AT_LIMIT = 1.0e-9  # max |u| >= (1 - this) * limit


def voltage_limits(df: pd.DataFrame, base_scenario: Mapping[str, Any] | None) -> pd.Series:
    """Per row, the actuator's voltage limit (V; NaN: none): the table's
    ``actuator.voltage_limit`` column if the sweep set it, else the base scenario's."""
    if "actuator.voltage_limit" in df:
        return pd.to_numeric(df["actuator.voltage_limit"], errors="coerce").astype(float)
    limit = (base_scenario or {}).get("actuator", {}).get("voltage_limit")
    value = float(limit) if isinstance(limit, int | float) else math.nan
    return pd.Series(value, index=df.index, dtype=float)


def base_scenario_of(metadata: Mapping[str, str]) -> dict[str, Any] | None:
    """The base scenario of ``results_metadata(DIR)`` as a dict (``None`` if absent)."""
    text = metadata.get("base_scenario")
    if not text:
        return None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return None


def run_flags(
    df: pd.DataFrame, window: str, base_scenario: Mapping[str, Any] | None = None
) -> pd.DataFrame:
    """Per row of a results table, a bool column per :data:`FLAGS` (``window``: the
    metrics' window for the tyre and the valve; the funnel over the whole run)."""

    def column(name: str) -> np.ndarray:  # a table without it (a hand-made one): NaN
        if name not in df:
            return np.full(len(df), np.nan)
        return pd.to_numeric(df[name], errors="coerce").to_numpy(float)

    rtf = column(f"{window}.max_abs_rtf")
    u = column(f"{window}.max_abs_u")
    limit = voltage_limits(df, base_scenario).to_numpy(float)
    margin = column("full.ppf_min_margin")
    with np.errstate(invalid="ignore"):
        flags = {
            "lift_off": np.nan_to_num(rtf, nan=0.0) >= 1.0,
            "saturated": np.isfinite(limit) & (np.nan_to_num(u, nan=0.0) >= (1.0 - _AT_LIMIT)
                                               * np.nan_to_num(limit, nan=np.inf)),
            "funnel_left": (np.isfinite(margin) & (margin <= 0.0))
            | (df["status"].astype(str) == "ppf").to_numpy(),
        }  # fmt: skip
    return pd.DataFrame(flags, index=df.index)


def cell_letters(flags: pd.DataFrame) -> str:
    """The letters of the :data:`FLAGS` any of ``flags``' rows has (e.g. ``"L S"``)."""
    return " ".join(f.letter for f in FLAGS if bool(flags[f.key].any()))
