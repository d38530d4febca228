"""Ride-comfort frequency-weighting filters.

Two weightings of the vertical body (sprung-mass) acceleration are provided; both take
acceleration in m/s^2 and return a weighted acceleration in m/s^2:

``"paper"``
    The third-order comfort weighting of the paper, eq. (98)::

        W(s) = (80.03 s^2 + 989 s + 0.02108) / (s^3 + 78.92 s^2 + 2412 s + 5614)

``"wk"``
    The ISO 2631-1:1997 principal weighting ``Wk`` (vertical, z-axis, seated/standing/
    recumbent), Annex A, as the full band-limited cascade
    ``Wk(s) = Hh(s) Hl(s) Ht(s) Hs(s)`` with ``f1 = 0.4 Hz``, ``f2 = 100 Hz``,
    ``f3 = f4 = 12.5 Hz``, ``Q4 = 0.63``, ``f5 = 2.37 Hz``, ``Q5 = 0.91``,
    ``f6 = 3.35 Hz``, ``Q6 = 0.91``. Its magnitude reproduces ISO 2631-1 Table 3 (the
    tabulated factors are this formula at the nominal one-third-octave frequencies,
    rounded to three significant digits).

``"we"``
    The ISO 2631-1:1997 rotational weighting ``We`` (roll and pitch, r_x and r_y, for
    comfort), Annex A: the band limits ``f1 = 0.4 Hz``, ``f2 = 100 Hz`` and the
    acceleration-velocity transition ``f3 = f4 = 1 Hz``, ``Q4 = 0.63``, no upward step;
    it takes an angular acceleration (rad/s^2) and returns it weighted (rad/s^2).

Continuous filters are converted to discrete second-order sections with the bilinear
(Tustin) transform, without pre-warping, section-wise from poles and zeros (the
arithmetic of :func:`scipy.signal.bilinear_zpk` then :func:`scipy.signal.zpk2sos`,
written out here for one section at a time, and filtered by :func:`sosfilt`, the
recursion of :func:`scipy.signal.sosfilt` compiled; ``tests/test_weighting.py`` holds
both equal to scipy's to the bit). Not scipy itself because every run designs these
filters and computes its metrics with them, and importing ``scipy.signal`` (it imports
``scipy.stats``) takes longer than a whole warm run. The discrete gain
therefore matches the analog gain closely only well below the Nyquist frequency ``fs/2``:
the bilinear transform maps the analog frequency ``w_a`` to the digital frequency
``w_d = (2 fs) arctan(w_a / (2 fs))``, so a feature at analog frequency ``f`` appears at a
relative frequency error of about ``(pi f / fs)^2 / 3``.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numba import njit

from . import _compiling  # noqa: F401  (numba's cache keyed on the package's sources)

__all__ = [
    "WeightingName",
    "WK_PARAMETERS",
    "paper_weighting",
    "paper_weighting_zpk",
    "iso2631_wk_sos_analog",
    "iso2631_wk_zpk",
    "WE_PARAMETERS",
    "iso2631_we_sos_analog",
    "we_magnitude",
    "paper_magnitude",
    "wk_magnitude",
    "min_sample_rate",
    "weighting_sos",
    "apply_weighting",
    "sosfilt",
]

WeightingName = Literal["paper", "wk", "we"]

_TWO_PI = 2.0 * math.pi
_SQRT2 = math.sqrt(2.0)

#: ISO 2631-1:1997 Annex A (Table A.2) parameters of the ``Wk`` weighting; frequencies in Hz.
WK_PARAMETERS: dict[str, float] = {
    "f1": 0.4,  # band-limiting high-pass corner
    "f2": 100.0,  # band-limiting low-pass corner
    "f3": 12.5,  # acceleration-velocity transition (zero)
    "f4": 12.5,  # acceleration-velocity transition (pole pair)
    "Q4": 0.63,
    "f5": 2.37,  # upward step (zero pair)
    "Q5": 0.91,
    "f6": 3.35,  # upward step (pole pair)
    "Q6": 0.91,
}

#: ISO 2631-1:1997 Annex A (Table A.2) parameters of the rotational ``We`` weighting (Hz).
WE_PARAMETERS: dict[str, float] = {"f1": 0.4, "f2": 100.0, "f3": 1.0, "f4": 1.0, "Q4": 0.63}

# Highest corner frequency (Hz) relevant to each weighting, and the required margin:
# the sample rate must exceed 4x that corner so that the bilinear warping stays small.
# "wk": f2 = 100 Hz band limit. "paper": eq. (98) has its poles at 0.40 Hz and 7.5 Hz and a
# zero at 1.97 Hz; 25 Hz is taken as the top of its comfort band, giving fs > 100 Hz.
_HIGHEST_CORNER_HZ: dict[str, float] = {"paper": 25.0, "wk": 100.0, "we": 100.0}
_FS_MARGIN = 4.0


def paper_weighting() -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Continuous transfer function of the paper's comfort weighting, eq. (98).

    Returns
    -------
    (num, den)
        Polynomial coefficients in ``s`` (rad/s), highest power first:
        ``num = [80.03, 989, 0.02108]``, ``den = [1, 78.92, 2412, 5614]``. Input is body
        acceleration (m/s^2), output weighted acceleration (m/s^2). DC gain is
        ``0.02108 / 5614``.
    """
    # eq. (98): W(s) = (80.03 s^2 + 989 s + 0.02108) / (s^3 + 78.92 s^2 + 2412 s + 5614)
    num = np.array([80.03, 989.0, 0.02108], dtype=np.float64)
    den = np.array([1.0, 78.92, 2412.0, 5614.0], dtype=np.float64)
    return num, den


def paper_weighting_zpk() -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128], float]:
    """Zeros, poles (rad/s) and gain of the eq. (98) weighting (see :func:`paper_weighting`)."""
    num, den = paper_weighting()
    z, p, k = _tf2zpk(num, den)
    return (
        np.asarray(z, dtype=np.complex128),
        np.asarray(p, dtype=np.complex128),
        float(k),
    )


def iso2631_wk_sos_analog() -> npt.NDArray[np.float64]:
    """Analog second-order sections of the ISO 2631-1 ``Wk`` weighting.

    Returns
    -------
    numpy.ndarray, shape (4, 6)
        Rows ``[b0, b1, b2, a0, a1, a2]`` of ``(b0 s^2 + b1 s + b2) / (a0 s^2 + a1 s + a2)``
        with ``s`` in rad/s; the product of the four rows is ``Wk(s)``. Row order: band
        limiting high-pass ``Hh``, band limiting low-pass ``Hl``, acceleration-velocity
        transition ``Ht``, upward step ``Hs`` (ISO 2631-1:1997, Annex A, A.2).
    """
    p = WK_PARAMETERS
    w1, w2, w3, w4, w5, w6 = (_TWO_PI * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6"))
    q4, q5, q6 = p["Q4"], p["Q5"], p["Q6"]
    rows = [
        # A.2.1 high-pass Hh = 1 / (1 + sqrt2 w1/s + (w1/s)^2) = s^2 / (s^2 + sqrt2 w1 s + w1^2)
        [1.0, 0.0, 0.0, 1.0, _SQRT2 * w1, w1 * w1],
        # A.2.1 low-pass Hl = 1 / (1 + sqrt2 s/w2 + (s/w2)^2) = w2^2 / (s^2 + sqrt2 w2 s + w2^2)
        [0.0, 0.0, w2 * w2, 1.0, _SQRT2 * w2, w2 * w2],
        # A.2.2 Ht = (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)
        #          = (w4^2/w3) (s + w3) / (s^2 + (w4/Q4) s + w4^2)   (gain factor w4^2/w3)
        [0.0, w4 * w4 / w3, w4 * w4, 1.0, w4 / q4, w4 * w4],
        # A.2.3 Hs = (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) * (w5/w6)^2
        #          = (s^2 + (w5/Q5) s + w5^2) / (s^2 + (w6/Q6) s + w6^2)
        # (the (w5/w6)^2 factor cancels the (w6/w5)^2 of the normalised form: unit HF gain)
        [1.0, w5 / q5, w5 * w5, 1.0, w6 / q6, w6 * w6],
    ]
    return np.array(rows, dtype=np.float64)


def iso2631_we_sos_analog() -> npt.NDArray[np.float64]:
    """Analog second-order sections of the ISO 2631-1 rotational ``We`` weighting: the
    band-limiting high-pass and low-pass and the acceleration-velocity transition, as
    :func:`iso2631_wk_sos_analog`'s first three rows with ``WE_PARAMETERS`` (no upward
    step). Shape (3, 6), ``s`` in rad/s."""
    p = WE_PARAMETERS
    w1, w2, w3, w4 = (_TWO_PI * p[k] for k in ("f1", "f2", "f3", "f4"))
    q4 = p["Q4"]
    rows = [
        [1.0, 0.0, 0.0, 1.0, _SQRT2 * w1, w1 * w1],
        [0.0, 0.0, w2 * w2, 1.0, _SQRT2 * w2, w2 * w2],
        [0.0, w4 * w4 / w3, w4 * w4, 1.0, w4 / q4, w4 * w4],
    ]
    return np.array(rows, dtype=np.float64)


def we_magnitude(f_hz: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``|We(j 2 pi f)|`` of the continuous ISO 2631-1 rotational ``We`` cascade."""
    return np.abs(_analog_response(iso2631_we_sos_analog(), f_hz)).astype(np.float64)


def iso2631_wk_zpk() -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128], float]:
    """Zeros, poles (rad/s) and gain of the continuous ISO 2631-1 ``Wk`` cascade.

    Five zeros (``0, 0`` from ``Hh``, ``-w3`` from ``Ht``, the ``Hs`` pair) and eight poles.
    Built from the roots of each analog section (:func:`iso2631_wk_sos_analog`), never from
    the expanded order-8 polynomial.
    """
    sections = _wk_sections_zpk()
    zeros = np.concatenate([z for z, _, _ in sections])
    poles = np.concatenate([p for _, p, _ in sections])
    gain = math.prod(k for _, _, k in sections)
    return zeros, poles, gain


def _analog_response(
    sections: npt.NDArray[np.float64], f_hz: npt.ArrayLike
) -> npt.NDArray[np.complex128]:
    s = 1j * _TWO_PI * np.asarray(f_hz, dtype=np.float64)
    h = np.ones_like(s, dtype=np.complex128)
    for row in sections:
        h *= np.polyval(row[:3], s) / np.polyval(row[3:], s)
    return h


def wk_magnitude(f_hz: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``|Wk(j 2 pi f)|`` of the continuous ISO 2631-1 ``Wk`` cascade (dimensionless).

    Parameters
    ----------
    f_hz
        Frequencies in Hz (any shape).
    """
    return np.abs(_analog_response(iso2631_wk_sos_analog(), f_hz)).astype(np.float64)


def paper_magnitude(f_hz: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``|W(j 2 pi f)|`` of the continuous eq. (98) weighting (dimensionless); ``f_hz`` in Hz."""
    num, den = paper_weighting()
    s = 1j * _TWO_PI * np.asarray(f_hz, dtype=np.float64)
    return np.abs(np.polyval(num, s) / np.polyval(den, s)).astype(np.float64)


def min_sample_rate(name: WeightingName) -> float:
    """Exclusive lower bound (Hz) on the sample rate accepted for weighting ``name``.

    Four times the highest relevant corner: 400 Hz for ``"wk"`` (``f2 = 100 Hz``),
    100 Hz for ``"paper"``.
    """
    _check_name(name)
    return _FS_MARGIN * _HIGHEST_CORNER_HZ[name]


def _check_name(name: str) -> None:
    if name not in _HIGHEST_CORNER_HZ:
        raise ValueError(f"name must be one of {sorted(_HIGHEST_CORNER_HZ)}, got {name!r}")


def _check_fs(name: WeightingName, fs: float) -> float:
    lo = min_sample_rate(name)
    fs_f = float(fs)
    if not (math.isfinite(fs_f) and fs_f > lo):
        raise ValueError(
            f"fs = {fs!r} Hz is out of range for the {name!r} weighting: "
            f"fs must be finite and > {lo:g} Hz (valid range: {lo:g} Hz < fs < inf)"
        )
    return fs_f


_ZPK = tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128], float]


def _roots(coeffs: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    c = np.trim_zeros(np.asarray(coeffs, dtype=np.float64), trim="f")
    return np.asarray(np.roots(c), dtype=np.complex128)


def _paper_sections_zpk() -> list[_ZPK]:
    # eq. (98) factored into a first-order section (near-DC zero with the real pole) and a
    # second-order section (other zero with the complex pole pair), each converted
    # separately; keeps the 0.02108/5614 DC gain accurate at high fs.
    z, p, k = paper_weighting_zpk()
    z = z[np.argsort(np.abs(z))]
    real_p = p[np.abs(p.imag) == 0.0]
    cplx_p = p[np.abs(p.imag) != 0.0]
    if real_p.size != 1 or cplx_p.size != 2:  # pragma: no cover - fixed coefficients
        raise RuntimeError("unexpected pole structure of eq. (98)")
    return [(z[:1], real_p, 1.0), (z[1:], cplx_p, k)]


def _wk_sections_zpk(analog: npt.NDArray[np.float64] | None = None) -> list[_ZPK]:
    # One analog biquad of ISO 2631-1 Annex A per discrete section: Hh, Hl, Ht, Hs (We:
    # the first three with its own parameters).
    out: list[_ZPK] = []
    for row in iso2631_wk_sos_analog() if analog is None else analog:
        b = np.trim_zeros(row[:3], trim="f")
        out.append((_roots(b), _roots(row[3:]), float(b[0] / row[3])))
    return out


@functools.lru_cache(maxsize=64)
def _discrete_sos(name: str, fs: float) -> npt.NDArray[np.float64]:
    if name == "paper":
        sections = _paper_sections_zpk()
    elif name == "we":
        sections = _wk_sections_zpk(iso2631_we_sos_analog())
    else:
        sections = _wk_sections_zpk()
    rows = []
    for z, p, k in sections:
        # Bilinear (Tustin) transform of this section's poles/zeros (no pre-warping); the
        # zeros missing for a proper section (degree difference) are placed at z = -1.
        rows.append(_section_sos(*_bilinear_zpk(z, p, k, fs)))
    out = np.ascontiguousarray(np.vstack(rows), dtype=np.float64)
    out.setflags(write=False)
    return out


def weighting_sos(name: WeightingName, fs: float) -> npt.NDArray[np.float64]:
    """Discrete second-order sections of a comfort weighting at sample rate ``fs``.

    Parameters
    ----------
    name
        ``"paper"`` (eq. 98), ``"wk"`` (ISO 2631-1 ``Wk``) or ``"we"`` (its rotational
        ``We``).
    fs
        Sample rate in Hz. Must exceed 4x the highest corner frequency: ``fs > 400 Hz`` for
        ``"wk"``, ``fs > 100 Hz`` for ``"paper"``.

    Returns
    -------
    numpy.ndarray, shape (n_sections, 6)
        ``scipy.signal`` SOS rows ``[b0, b1, b2, 1, a1, a2]`` (2 sections for ``"paper"``,
        4 for ``"wk"``). Obtained by the bilinear transform of the analog poles/zeros
        (no pre-warping), so the discrete gain matches the analog gain well below ``fs/2``
        and deviates as the frequency approaches Nyquist (frequency warping).

    Raises
    ------
    ValueError
        Unknown ``name``, or ``fs`` outside the valid range.
    """
    _check_name(name)
    fs_f = _check_fs(name, fs)
    return _discrete_sos(name, fs_f).copy()


def apply_weighting(
    signal: npt.ArrayLike, fs: float, name: WeightingName
) -> npt.NDArray[np.float64]:
    """Filter a uniformly sampled acceleration with a comfort weighting.

    Parameters
    ----------
    signal
        Acceleration samples in m/s^2 (filtered along the last axis).
    fs
        Sample rate in Hz (see :func:`weighting_sos` for the valid range).
    name
        ``"paper"`` or ``"wk"``.

    Returns
    -------
    numpy.ndarray
        Weighted acceleration in m/s^2, same shape as ``signal``, computed by
        :func:`sosfilt` from zero initial state.
    """
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim == 0:
        raise ValueError("signal must be at least 1-D")
    return sosfilt(weighting_sos(name, fs), x)


def sosfilt(sos: npt.ArrayLike, signal: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``signal`` filtered along its last axis by the cascade of second-order sections
    ``sos`` (rows ``[b0, b1, b2, 1, a1, a2]``) from zero initial state: the direct form
    II transposed recursion of :func:`scipy.signal.sosfilt`, compiled, with the same
    result to the bit (float64)."""
    sections = np.ascontiguousarray(sos, dtype=np.float64)
    if sections.ndim != 2 or sections.shape[1] != 6 or not np.all(sections[:, 3] == 1.0):
        raise ValueError(f"sos must be an (n, 6) array with a0 = 1, got shape {sections.shape}")
    x = np.ascontiguousarray(signal, dtype=np.float64)
    if x.size == 0:
        return x.copy()
    rows = x.reshape(-1, x.shape[-1]) if x.ndim else x.reshape(1, 1)
    out = np.empty_like(rows)
    for row, y in zip(rows, out, strict=True):
        _sosfilt_row(sections, row, y)
    return out.reshape(x.shape)


@njit(cache=True, nogil=True)
def _sosfilt_row(
    sos: npt.NDArray[np.float64], x: npt.NDArray[np.float64], y: npt.NDArray[np.float64]
) -> None:
    # scipy.signal._sosfilt's loop, operation for operation (no fastmath: no contraction
    # into fused multiply-adds, which would change the last bits)
    n_sections = sos.shape[0]
    state = np.zeros((n_sections, 2))
    for n in range(x.shape[0]):
        x_cur = x[n]
        for s in range(n_sections):
            x_new = sos[s, 0] * x_cur + state[s, 0]
            state[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + state[s, 1]
            state[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        y[n] = x_cur


# -- the design's arithmetic (scipy.signal's, for one section; see the module docstring) --
def _tf2zpk(b: npt.ArrayLike, a: npt.ArrayLike) -> tuple[npt.NDArray[Any], npt.NDArray[Any], float]:
    # scipy.signal.tf2zpk: normalised by a[0], numerator's leading zeros (|c| <= 1e-14)
    # dropped, the gain its first coefficient
    num = np.asarray(b, dtype=np.float64)
    den = np.trim_zeros(np.asarray(a, dtype=np.float64), "f")
    num, den = num / den[0], den / den[0]
    lead = 0
    while lead < num.size - 1 and abs(num[lead]) <= 1e-14:
        lead += 1
    num = num[lead:]
    k = float(num[0])
    num = num / num[0]
    return np.roots(num), np.roots(den), k


def _bilinear_zpk(
    z: npt.NDArray[Any], p: npt.NDArray[Any], k: float, fs: float
) -> tuple[npt.NDArray[Any], npt.NDArray[Any], float]:
    # scipy.signal.bilinear_zpk: the zeros at infinity go to z = -1 (Nyquist)
    fs2 = 2.0 * fs
    z_d = np.concatenate(((fs2 + z) / (fs2 - z), -np.ones(len(p) - len(z))))
    p_d = (fs2 + p) / (fs2 - p)
    return z_d, p_d, float(k * np.real(np.prod(fs2 - z) / np.prod(fs2 - p)))


def _conjugate_and_real(
    r: npt.NDArray[Any],
) -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.float64]]:
    # scipy.signal's _cplxreal for at most one conjugate pair: (the pair's upper member,
    # averaged with its partner's conjugate; the real roots by increasing value)
    r = np.asarray(r)
    r = r[np.lexsort((abs(r.imag), r.real))]
    real = abs(r.imag) <= 100 * np.finfo(np.float64).eps * abs(r)
    upper, lower = r[~real & (r.imag > 0)], r[~real & (r.imag < 0)]
    return (upper + lower.conj()) / 2, r[real].real


def _section_sos(z: npt.NDArray[Any], p: npt.NDArray[Any], k: float) -> npt.NDArray[np.float64]:
    # scipy.signal.zpk2sos (pairing "nearest") for at most two zeros and two poles: one row
    if len(z) > 2 or len(p) > 2:  # pragma: no cover - the sections here are biquads
        raise ValueError("a section has at most two zeros and two poles")
    zeros, poles = np.zeros(2, dtype=np.complex128), np.zeros(2, dtype=np.complex128)
    zeros[: len(z)], poles[: len(p)] = z, p
    z_pair, z_real = _conjugate_and_real(zeros)
    p_pair, p_real = _conjugate_and_real(poles)
    if p_pair.size:
        p1, p2 = p_pair[0], p_pair[0].conj()
    else:  # the pole nearest the unit circle first
        i = int(np.argmin(np.abs(1.0 - np.abs(p_real))))
        p1, p2 = p_real[i], np.delete(p_real, i)[0]
    if z_pair.size:
        pair = [z_pair[0], z_pair[0].conj()]
    else:  # the zero nearest that pole first
        i = int(np.argmin(np.abs(z_real - p1)))
        pair = [z_real[i], np.delete(z_real, i)[0]]
    sos = np.concatenate((np.poly(pair), np.poly([p1, p2]))).astype(np.float64, copy=False)
    sos[:3] *= k
    return sos
