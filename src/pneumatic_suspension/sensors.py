"""The sensors between the plant and the controller: the scenario's ``[sensors]``.

Each controller sample, every channel of the vehicle's noise-free measurement (its
channel table, ``VehicleModel.channels``; the settings below are per channel *kind*,
:data:`~.vehicles.CORNER_CHANNELS`, so on a car with several corners each applies to
that kind at every corner) passes, in this order, through

1. its **bias** (added, SI units of the channel),
2. its Gaussian **noise** (standard deviation per channel, drawn from one seeded stream
   in channel order, only for the channels with noise: so adding a bias or a resolution
   does not change any draw),
3. its **quantisation** (``resolution`` q > 0: the reading ``q floor(y/q + 1/2)``, a
   mid-tread converter),
4. the **sensor faults** active at that time (``[[faults]]`` of type ``sensor_frozen``:
   the channel repeats its last reading; ``sensor_dropout``: it reads 0),
5. the **delay**: the controller gets the reading of ``delay`` samples earlier (the
   first reading until then),

and then the channels the controller does not declare are set to NaN. A real car's
sensors: the body accelerometer (``z_s_ddot``), the suspension deflection sensor
(``deflection``) and the chamber pressure sensor (``p_as``); ``channels`` lists the ones
the car has, and a controller that measures another one is refused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, create_model, field_validator

from ._compiling import inlined
from .vehicles.interface import BODY_CHANNELS, CORNER_CHANNELS, CORNER_KINDS, ChannelSpec

SENSOR_FROZEN, SENSOR_DROPOUT = 0.0, 1.0  # kinds in the compiled fault table
# rows of the compiled sensor table (3, number of channels)
ROW_NOISE, ROW_BIAS, ROW_RESOLUTION = range(3)


class Sensing(NamedTuple):
    """The sensor models as the closed loop applies them: ``table`` (3, n_channels)
    noise std, bias, resolution; ``delay`` in samples; the sensor-fault rows
    ``(channel, kind, t_start, t_end)``; the noise seed."""

    table: npt.NDArray[np.float64]
    delay: int
    faults: npt.NDArray[np.float64]
    seed: int


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


#: Each channel kind: its unit and the largest magnitude a noise std, bias or resolution
#: of it may have (the three per-kind tables below).
CHANNEL_UNITS: dict[str, tuple[str, float]] = {
    kind: (spec.unit, spec.bound) for kind, spec in {**CORNER_CHANNELS, **BODY_CHANNELS}.items()
}


def _channel_model(name: str, doc: str, what: str, signed: bool) -> Any:
    """A frozen model with one float field per channel kind, in :data:`CHANNEL_UNITS` order:
    ``what`` of the channel, 0 by default, within ``[-bound, bound]`` (``signed``) or
    ``[0, bound]``."""
    fields: dict[str, Any] = {
        n: (float, Field(0.0, ge=-b if signed else 0.0, le=b, description=f"{what} of {n} ({u})"))
        for n, (u, b) in CHANNEL_UNITS.items()
    }
    model = create_model(name, __base__=_Frozen, __module__=__name__, **fields)
    model.__doc__ = doc
    return model


SensorBias = _channel_model(
    "SensorBias", "A constant offset added to each channel (SI units of the channel).",
    "bias", signed=True,
)  # fmt: skip
SensorResolution = _channel_model(
    "SensorResolution", "Quantisation step of each channel (SI units; 0: not quantised).",
    "resolution", signed=False,
)  # fmt: skip
_SensorNoise = _channel_model(
    "_SensorNoise", "Gaussian noise standard deviation of each channel (SI).",
    "noise std", signed=False,
)  # fmt: skip


class Sensors(_SensorNoise):  # type: ignore[misc,valid-type]
    """The sensor models: Gaussian noise (std per channel, SI, the fields named as the
    channels) and its seed, bias, resolution, a delay in whole controller samples, and
    the channels the car has."""

    seed: int = Field(0, ge=0, le=2**63 - 1, description="seed of the sensor noise")
    delay: int = Field(
        0, ge=0, le=10000, description="measurement delay (whole controller samples)"
    )
    # generated models (_channel_model): mypy cannot see a class in the variable
    bias: SensorBias = Field(default_factory=SensorBias)  # type: ignore[valid-type]
    resolution: SensorResolution = Field(  # type: ignore[valid-type]
        default_factory=SensorResolution
    )
    preview_noise: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="noise std of the look-ahead (preview) sensor's road heights (m), for "
        "a controller that reads the road ahead",
    )
    channels: tuple[str, ...] | None = Field(
        None,
        description="the channels the car has sensors for (none: every channel); a "
        "controller that measures another one is refused",
    )

    @field_validator("channels")
    @classmethod
    def _known(cls, value: tuple[str, ...] | None) -> tuple[str, ...] | None:
        if value is not None:
            unknown = [c for c in value if c not in CORNER_KINDS]
            if unknown:
                raise ValueError(
                    f"unknown sensor channel {', '.join(map(repr, unknown))}; valid: "
                    f"{', '.join(CORNER_KINDS)}"
                )
        return value

    def _per_kind(self, model: Any, kinds: Sequence[str]) -> list[float]:
        return [float(getattr(model, k)) if k in CHANNEL_UNITS else 0.0 for k in kinds]

    def noise_std(self, kinds: Sequence[str] = CORNER_KINDS) -> npt.NDArray[np.float64]:
        """Noise standard deviation per channel of the given kinds (default: one
        corner's, :data:`~.vehicles.CORNER_KINDS`)."""
        return np.array(self._per_kind(self, kinds))

    def table(self, channels: Sequence[ChannelSpec] | None = None) -> npt.NDArray[np.float64]:
        """The compiled sensor table (3, n): noise std, bias, resolution of each of the
        vehicle's ``channels`` (by its kind; default: one corner's kinds)."""
        kinds = CORNER_KINDS if channels is None else tuple(c.kind for c in channels)
        return np.ascontiguousarray(
            [
                self._per_kind(self, kinds),
                self._per_kind(self.bias, kinds),
                self._per_kind(self.resolution, kinds),
            ],
            dtype=np.float64,
        )

    @property
    def ideal(self) -> bool:
        """No noise, bias, quantisation or delay: the controller sees the plant."""
        return not np.any(self.table() != 0.0) and self.delay == 0

    def build(self, channels: Sequence[ChannelSpec], faults: npt.NDArray[np.float64]) -> Any:
        """The loop's sensor models for the vehicle's ``channels`` with the sensor-fault
        rows ``faults`` (:func:`..faults.sensor_fault_table`): a :class:`Sensing`, or
        None when the controller sees the plant (ideal sensors, no sensor fault)."""
        if self.ideal and faults.shape[0] == 0:
            return None
        return Sensing(self.table(channels), int(self.delay), faults, int(self.seed))


@inlined
def sense(
    y: npt.NDArray[np.float64],
    t: float,
    table: npt.NDArray[np.float64],
    noisy: bool,
    faults: npt.NDArray[np.float64],
    held: npt.NDArray[np.float64],
) -> None:
    """Steps 1-4 of the module docstring in place on ``y`` (the noise-free measurement
    at time t, s): bias, noise (``noisy``: any std > 0; numba's seeded legacy stream),
    quantisation, then the sensor faults, rows ``(channel, kind, t_start, t_end)`` of
    ``faults`` active for ``t_start <= t < t_end``. ``held`` (n,) is each channel's
    last reading (NaN before the first), updated."""
    n = y.shape[0]
    for i in range(n):
        y[i] += table[ROW_BIAS, i]
    if noisy:
        for i in range(n):
            if table[ROW_NOISE, i] > 0.0:
                y[i] += table[ROW_NOISE, i] * np.random.standard_normal()  # noqa: NPY002
    for i in range(n):
        q = table[ROW_RESOLUTION, i]
        if q > 0.0:
            y[i] = q * math.floor(y[i] / q + 0.5)
    for f in range(faults.shape[0]):
        if faults[f, 2] <= t < faults[f, 3]:
            c = int(faults[f, 0])
            if faults[f, 1] == SENSOR_DROPOUT:
                y[c] = 0.0
            elif not math.isnan(held[c]):  # frozen: the last reading (the first one at t=0)
                y[c] = held[c]
    for i in range(n):
        held[i] = y[i]


@inlined
def delayed(y: npt.NDArray[np.float64], buffer: npt.NDArray[np.float64], j: int) -> None:
    """Step 5: store reading number ``j`` (0, 1, ...) in the ring ``buffer`` (d+1, n) and
    put into ``y`` the reading ``d`` samples older (reading 0 while ``j < d``)."""
    d1 = buffer.shape[0]
    if d1 == 1:
        return
    n = y.shape[0]
    for i in range(n):
        buffer[j % d1, i] = y[i]
    src = (j - d1 + 1) % d1 if j >= d1 - 1 else 0
    for i in range(n):
        y[i] = buffer[src, i]
