"""Roads under every wheel: where each wheel runs, the left/right coherence of a random
road, and the base class of the road specifications.

**Where a wheel runs** (:func:`wheel_layout`). A wheel (``vehicles.Wheel``) meets the
road at ``x`` m ahead of the centre of gravity and ``y`` m to its left. The wheels
nearest the front (the largest ``x``) meet the road's start at ``t = 0``; a wheel ``d``
m behind them (:attr:`WheelTrack.behind`) meets every point of the road ``d / speed`` s
later, and before that its road is flat (a random road's fade-in start). A wheel with
``y > 0`` runs on the road's left track, ``y < 0`` on its right track, ``y = 0`` on its
centre track: a vehicle whose wheels are all at ``y = 0`` (the quarter car, the half
car) has one track, which every kind of road gives it as the one-track road it always
was. The two tracks of a vehicle with left and right wheels are :attr:`WheelLayout.
track_width` apart: the mean ``y`` of its left wheels less the mean ``y`` of its right
ones (front and rear tracks of unequal width share the two tracks at their mean width,
so a rear wheel runs exactly in the front wheel's track).

**Coherence of two tracks** (:func:`coherence`). Two parallel tracks ``B`` m apart of a
random road with the displacement PSD ``G(n)`` each have the cross-spectrum
``gamma(n) G(n)`` (real), ``gamma`` the coherence (scipy's ``coherence`` estimates
``gamma^2``, the magnitude-squared coherence):

* ``"isotropic"``: the road surface is a homogeneous isotropic random field
  (Dodds & Robson, J. Sound Vib. 31(2), 1973; Kamash & Robson, J. Sound Vib. 57(1),
  1978), so the one-track PSD fixes the coherence. For ``G(n) ~ n^-w`` the 2-D spectrum
  is ``~ |k|^-(w+1)`` and ``gamma(n) = 2^(1-v)/Gamma(v) * x^v K_v(x)``, ``x = 2 pi n B``,
  ``v = w/2`` (``K_v`` the modified Bessel function of the second kind; ``x K_1(x)`` for
  the ISO waviness ``w = 2``). No parameter.
* ``"bogsjo"``: ``gamma(n) = exp(-rho B n)``, ``n`` in cycles/m (Bogsjö, "Coherence of
  road roughness in left and right wheel-path", Vehicle System Dynamics 46 (Suppl.),
  2008), fitted to measured Swedish roads; ``rho = 3.6`` the median of those fits.

**Two tracks from one** (:func:`coherent_track`). Per spectral line, the right track is
``R = gamma L + sqrt(1 - gamma^2) N``, ``L`` the left track's line and ``N`` an
independent line of the same PSD: the two-variable case of the spectral representation
of Shinozuka & Deodatis (Appl. Mech. Rev. 44(4), 1991; the Cholesky factor of the
2x2 spectral matrix). ``E|R|^2 = E|L|^2`` and ``E[L R*] = gamma E|L|^2``: both tracks
have the PSD, and the pair the coherence ``gamma``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from pydantic import SerializerFunctionWrapHandler, model_serializer

from .._signals import Signal
from ..series import SignalSpec

FloatArray = npt.NDArray[np.float64]
Track = Literal["centre", "left", "right"]
Coherence = Literal["isotropic", "bogsjo"]

#: Bogsjö's decay rate of ``exp(-rho B n)``: the median of his fits (1, n in cycles/m).
BOGSJO_RHO = 3.6

__all__ = [
    "BOGSJO_RHO",
    "RoadSpec",
    "WheelLayout",
    "WheelTrack",
    "coherence",
    "coherent_track",
    "wheel_layout",
]


@dataclasses.dataclass(frozen=True)
class WheelTrack:
    """Where one wheel runs: its ``name``, its ``track`` and how far it is ``behind``
    the front wheels (m, >= 0)."""

    name: str
    track: Track
    behind: float


@dataclasses.dataclass(frozen=True)
class WheelLayout:
    """The wheels of a vehicle on the road (:func:`wheel_layout`), in the vehicle's
    order, and the width between its two tracks (m; None without wheels on both sides)."""

    wheels: tuple[WheelTrack, ...]
    track_width: float | None

    @property
    def one_place_on_centre(self) -> bool:
        """Every wheel at one place on the centre line (the quarter car)."""
        return all(w.track == "centre" and w.behind == 0.0 for w in self.wheels)

    @property
    def sided(self) -> bool:
        """Some wheel is off the centre line."""
        return any(w.track != "centre" for w in self.wheels)

    @property
    def deepest(self) -> WheelTrack:
        """The wheel furthest behind the front ones."""
        return max(self.wheels, key=lambda w: w.behind)

    def delays(self, speed: float | None, field: str, road_type: str) -> tuple[float, ...]:
        """Each wheel's delay behind the front wheels, ``behind / speed`` (s).

        ``speed`` (m/s) is the road's field ``field``; a vehicle with wheels behind others
        needs it (:class:`ValueError` naming the field otherwise)."""
        last = self.deepest
        if last.behind == 0.0:
            return tuple(0.0 for _ in self.wheels)
        if speed is None:
            raise ValueError(
                f"road.{field} (m/s, > 0) is required for road.type = {road_type!r} under "
                f"this vehicle: wheel {last.name!r} is {last.behind:.6g} m behind the front "
                f"wheels and meets the road {last.behind:.6g} m / {field} later"
            )
        return tuple(w.behind / speed for w in self.wheels)

    def side_tracks(self, what: str) -> None:
        """Refuse a wheel on the centre line of a vehicle with wheels left or right: a
        road with a left and a right track (``what`` names it) has no track for it."""
        if not self.sided:
            return
        for w in self.wheels:
            if w.track == "centre":
                raise ValueError(
                    f"{what} has a left and a right track: wheel {w.name!r} is at y = 0 m, "
                    "on neither (y > 0 runs on the left track, y < 0 on the right)"
                )


def wheel_layout(wheels: Sequence[Any]) -> WheelLayout:
    """Where each of ``wheels`` (``vehicles.Wheel``: ``name``, ``x``, ``y`` in m) runs on
    the road (module docstring)."""
    if len(wheels) == 0:
        raise ValueError("a vehicle needs at least one wheel on the road")
    for w in wheels:
        if not (math.isfinite(float(w.x)) and math.isfinite(float(w.y))):
            raise ValueError(f"wheel {w.name!r}: x = {w.x} m and y = {w.y} m must be finite")
    front = max(float(w.x) for w in wheels)
    tracks: list[WheelTrack] = []
    for w in wheels:
        y = float(w.y)
        track: Track = "left" if y > 0.0 else "right" if y < 0.0 else "centre"
        tracks.append(WheelTrack(str(w.name), track, front - float(w.x)))
    left = [float(w.y) for w in wheels if float(w.y) > 0.0]
    right = [float(w.y) for w in wheels if float(w.y) < 0.0]
    width = float(np.mean(left) - np.mean(right)) if left and right else None
    return WheelLayout(tuple(tracks), width)


def coherence(
    model: Coherence, n: npt.ArrayLike, track_width: float, waviness: float, rho: float
) -> FloatArray:
    """The coherence ``gamma`` (1, in [0, 1]) of two tracks ``track_width`` m apart at the
    spatial frequencies ``n`` (cycles/m, >= 0) by ``model`` (module docstring):
    ``"isotropic"`` for the PSD exponent ``waviness``, ``"bogsjo"`` with ``rho``."""
    n_arr = np.asarray(n, dtype=np.float64)
    if not (track_width > 0.0 and math.isfinite(track_width)):
        raise ValueError(f"track width must be a finite number > 0 m, got {track_width!r}")
    if model == "bogsjo":
        return np.asarray(np.exp(-rho * track_width * n_arr), dtype=np.float64)
    if model != "isotropic":
        raise ValueError(f"coherence model must be 'isotropic' or 'bogsjo', got {model!r}")
    nu = 0.5 * waviness
    x = 2.0 * math.pi * track_width * n_arr
    from scipy.special import gamma as gamma_function  # here: importing it takes 0.3 s
    from scipy.special import kve

    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # x^v K_v(x) with the scaled Bessel function kve = K_v e^x (no underflow)
        g = 2.0 ** (1.0 - nu) / gamma_function(nu) * x**nu * kve(nu, x) * np.exp(-x)
    return np.asarray(np.where(x > 0.0, g, 1.0), dtype=np.float64)


def coherent_track(
    first: npt.NDArray[np.complex128],
    independent: npt.NDArray[np.complex128],
    gamma: FloatArray,
) -> npt.NDArray[np.complex128]:
    """The spectral lines of a track of coherence ``gamma`` with the track of lines
    ``first``: ``gamma*first + sqrt(1 - gamma^2)*independent`` (module docstring)."""
    g = np.clip(gamma, 0.0, 1.0)
    return np.asarray(g * first + np.sqrt(1.0 - g * g) * independent, dtype=np.complex128)


class RoadSpec(SignalSpec):
    """The base of the road specifications: a signal under every wheel.

    ``wheel_signals(layout, duration, dt)`` is the road's signal under each wheel of a
    :class:`WheelLayout` (what :func:`pneumatic_suspension.roads.wheel_signals` calls);
    ``check_layout(layout)`` refuses a vehicle the road cannot carry, without building.
    The fields named in ``omitted_at_default`` (added for roads under several wheels)
    are left out of a dump while at their default: a scenario that does not use them
    writes (and hashes, as a sweep's derived road seed does) as it did before them.
    """

    omitted_at_default: ClassVar[tuple[str, ...]] = ()

    @model_serializer(mode="wrap")
    def _omit_defaults(self, handler: SerializerFunctionWrapHandler) -> Any:
        data = handler(self)
        if isinstance(data, dict):
            fields = type(self).model_fields
            for name in self.omitted_at_default:
                if name in data and getattr(self, name) == fields[name].default:
                    del data[name]
        return data

    def check_layout(self, layout: WheelLayout) -> None:  # pragma: no cover - abstract
        """Raise :class:`ValueError` if this road cannot run under ``layout``."""
        raise NotImplementedError

    def wheel_signals(
        self, layout: WheelLayout, duration: float, dt: float
    ) -> tuple[Signal, ...]:  # pragma: no cover - abstract
        """The road signal under each wheel of ``layout`` for a run of ``duration`` s at
        the step ``dt`` s."""
        raise NotImplementedError
