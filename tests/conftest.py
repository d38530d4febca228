"""Shared helpers of the numerical tests (plant, simulator, controllers)."""

from __future__ import annotations

import os
import re
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from pneumatic_suspension.result import SimulationResult
from pneumatic_suspension.scenario import Scenario, load_scenario

STATE = ("z_s", "z_s_dot", "z_u", "z_u_dot", "p_as")

# -- slow tests ----------------------------------------------------------------------

#: Set to 1 to run the tests marked ``@pytest.mark.slow`` (minutes: the golden test's
#: full sweeps, ``reproduce`` and tunes, tests/test_golden.py); skipped otherwise.
SLOW_ENV = "GOLDEN_FULL"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", f"slow: takes minutes; runs only with {SLOW_ENV}=1")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if os.environ.get(SLOW_ENV) == "1":
        return
    skip = pytest.mark.skip(reason=f"slow: set {SLOW_ENV}=1 to run it")
    for item in items:
        if item.get_closest_marker("slow") is not None:
            item.add_marker(skip)


def scenario(**fields: Any) -> Scenario:
    """A passive scenario from top-level fields (dicts), every other field at its default."""
    return load_scenario({"controller": "passive", **fields})


def end_state(result: SimulationResult) -> npt.NDArray[np.float64]:
    """The recorded state at the last recorded time."""
    return np.array([result[name][-1] for name in STATE])


def rel_rms(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """RMS of ``a - b`` relative to the RMS of ``b``."""
    a_, b_ = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.sqrt(np.mean((a_ - b_) ** 2)) / np.sqrt(np.mean(b_**2)))


# -- the linear quarter car --------------------------------------------------------


def quarter_car_transmissibility(
    sc_plant: Any, k_air: float, freqs: npt.ArrayLike
) -> dict[str, npt.NDArray[np.complex128]]:
    """The linear two-mass quarter car, written out from the parameters, at ``freqs`` (Hz):
    the road-height transmissibilities of body acceleration, deflection and tire force.

    Linearising plant.py (eqs. 1-11) with the valve shut (u = 0), the road (z_r, z_r_dot),
    no disturbance and the tire in contact, at a rest state (z_s*, 0, 0, 0, P*):

    * eq. (1), (4), (10): m_s z_s'' = A_as P - (k_s + k_ap) d - c_a d',  d = z_s - z_u;
      m_u z_u'' = (k_s + k_ap) d + c_a d' - A_as P - F_t,
      F_t = k_t (z_u - z_r) + c_t (z_u' - z_r')  (eq. 2);
    * eq. (8), u = 0: P' = -kappa P d' / (z_as0 + d). Linearised at (d*, P*) with d*' = 0:
      dP' = -kappa P* / (z_as0 + d*) dd', so (zero initial conditions)
      dP = -kappa P* / (z_as0 + d*) dd: the closed chamber is a spring
      k_air = kappa A_as P* / (z_as0 + d*). At the static equilibrium P* = 0 (the
      working pressure of the model is measured from it) and k_air = 0: the linearised
      passive plant is then the mechanical quarter car with k = k_s + k_ap, and the
      pressure mode (a pole at s = 0) is not reached by the road. For the valve
      actuator eq. (8) acts on the absolute pressure, so P* there is the absolute
      pressure at rest (actuator.static_pressure + p_as*), never 0.

    With K = k + c_a s (k = k_s + k_ap + k_air), T = k_t + c_t s and
    D = (m_u s^2 + T)(m_s s^2 + K) + m_s s^2 K:
    Z_s/Z_r = T K / D, Z_u/Z_r = T (m_s s^2 + K) / D, so
    body acceleration s^2 T K / D, deflection -m_s s^2 T / D and tire force
    F_t/Z_r = T (Z_u/Z_r - 1) = -s^2 T (m_u (m_s s^2 + K) + m_s K) / D.
    """
    s = 2j * np.pi * np.asarray(freqs, dtype=np.float64)
    m_s, m_u = sc_plant.sprung_mass, sc_plant.unsprung_mass
    big_k = sc_plant.spring_stiffness + sc_plant.bellow_stiffness + k_air
    big_k = big_k + sc_plant.damper_coefficient * s
    tire = sc_plant.tire_stiffness + sc_plant.tire_damping * s
    den = (m_u * s**2 + tire) * (m_s * s**2 + big_k) + m_s * s**2 * big_k
    return {
        "z_s_ddot": s**2 * tire * big_k / den,
        "deflection": -m_s * s**2 * tire / den,
        "F_t": -(s**2) * tire * (m_u * (m_s * s**2 + big_k) + m_s * big_k) / den,
    }


# -- out-of-bounds guard for the simulator's 2-D buffers -------------------------------

GUARD_ELEMENTS = 64
GUARD_VALUE = -1.234567e300


class GuardedNumpy:
    """Stands in for ``numpy`` inside :mod:`pneumatic_suspension.simulator`: every 2-D
    ``zeros`` (the record buffer and the metric accumulators) is a C-contiguous view on
    a larger buffer whose tail is a sentinel, so a compiled write past the end lands in
    memory the test owns and is detected by :meth:`overwritten` instead of corrupting
    the heap. Everything else is ``numpy`` itself."""

    def __init__(self) -> None:
        self.buffers: list[npt.NDArray[np.float64]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)

    def zeros(self, shape: Any, *args: Any, **kwargs: Any) -> Any:
        if isinstance(shape, tuple) and len(shape) == 2 and not args and not kwargs:
            n = int(shape[0]) * int(shape[1])
            big = np.full(n + GUARD_ELEMENTS, GUARD_VALUE)
            big[:n] = 0.0
            self.buffers.append(big)
            return big[:n].reshape(shape)
        return np.zeros(shape, *args, **kwargs)

    def overwritten(self) -> list[int]:
        """Number of guard elements overwritten, per guarded buffer."""
        return [int(np.sum(b[-GUARD_ELEMENTS:] != GUARD_VALUE)) for b in self.buffers]


@pytest.fixture
def guarded_buffers(monkeypatch: pytest.MonkeyPatch) -> GuardedNumpy:
    """Run simulations with out-of-bounds-guarded record buffers (see GuardedNumpy)."""
    import pneumatic_suspension.simulator as simulator_module

    guard = GuardedNumpy()
    monkeypatch.setattr(simulator_module, "np", guard)
    return guard


def number_after(label: str, text: str) -> float:
    """The number printed right after ``label`` in ``text`` (e.g. ``"t = "``)."""
    match = re.search(re.escape(label) + r"([-+0-9.eE]+)", text)
    assert match is not None, f"{label!r} not in {text!r}"
    return float(match.group(1))
