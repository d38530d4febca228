"""``check_design``: what the paper's proof asks of a funnel controller's design, and what
its start-up asks of the valve, for one scenario, before it is run.

* **Stability condition** (section 3.3, eqs. 26, 51-58): the matrix Gamma of eq. 56 from
  the gains k1, k2, k3, the observer bandwidth w0, the nominal model and the bounds the
  proof needs (stated: the Lipschitz constants of eq. 27 hold on a region of the state,
  and eq. 51 needs ``|u|_max``); Gamma > 0 is the theorem's hypothesis.
* **Start-up demand**: the voltage the law asks at t = 0 (its compiled step called once on
  the initial measurement, built without a voltage limit), against the valve's limit.
* **Funnel feasibility**: the initial error inside the funnel (Remark 3) and the start-up
  demand within the limit.

On a car with several corners (the half and the full car) the per-corner controller runs
at each corner on that corner's nominal quarter car (its share of the nominal mass, its
springs, air spring and valve): every check is made per corner, on that quarter car,
its first measurement and its rattle space, and the design holds if it holds at every
corner (``corners``: a report per corner, :func:`format_check` a table per corner).

The Lipschitz constants of eq. 27 in the scaled errors ``eps1 = x1~``, ``eps2 = x2~/w0``,
``eps5 = x5~/w0^2`` (``x~ = x - xhat``), on the region ``|z_s - z_u| <= deflection_bound``
(the bellow height ``h >= h_min = z_as0 - deflection_bound``), ``|z_s_dot - z_u_dot| <=
velocity_bound``, ``|x5| <= x5_bound``::

    c1 = k_s/m,  c2 = c_a w0/m                       (f1 = -(k_s (x1-x3) + c_a (x2-x4))/m)
    c3 = kappa x5_b v_b/h_min^2,  c4 = kappa x5_b w0/h_min,  c5 = kappa v_b w0^2/h_min
    c6 = kappa R T k_v/(m h_min^2)                   (|dg/dx1| on the region)

``phi_i = ||P M||, ||P N||, ||P K||`` with ``A' P + P A = -I`` (eq. 26's A).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from .controllers.eso_backstepping import FunnelConfig
from .controllers.interface import Y
from .controllers.runtime import compile_controller
from .controllers.saturation_aware import (
    SaturationAwareConfig,
    phi_limit,
    valve_jerk_authority,
)
from .scenario import Scenario
from .simulator import build_model, initial_measurement, nominal_corner

# eq. (26)
ESO_A = np.array([[-4.0, 1, 0, 0], [-6.0, 0, 1, 0], [-4.0, 0, 0, 1], [-1.0, 0, 0, 0]])
ESO_M, ESO_N, ESO_K = np.eye(4)[:, 1], np.eye(4)[:, 2], np.eye(4)[:, 3]


@dataclasses.dataclass(frozen=True)
class DesignBounds:
    """The region the Lipschitz constants of eq. 27 hold on, and ``|u|_max`` of eq. 51."""

    deflection: float  # m
    relative_velocity: float  # m/s
    x5: float  # m/s^2
    u_max: float  # V


def gamma_matrix(
    k1: float, k2: float, k3: float, w0: float, xi: float, c: tuple[float, ...]
) -> npt.NDArray[np.float64]:
    """Gamma of eq. (56) from the gains, the bandwidth, Xi and ``c = (c1, ..., c5)``."""
    c1, c2, c3, c4, c5 = c[:5]
    w1 = c1 + k2 * w0
    w2 = c2
    w3 = c3
    w4 = (k1 * k2 + c4 + 1.0) * w0
    w5 = c5 + k3 * w0**2
    w6 = w0**3
    g = np.zeros((7, 7))
    np.fill_diagonal(g, [k1, k2 - 0.5, k3, xi, xi, xi, xi])
    for i, j, w in ((1, 3, w1), (1, 4, w2), (2, 3, w3), (2, 4, w4), (2, 5, w5), (2, 6, w6)):
        g[i, j] = g[j, i] = -w / 2.0
    return g


def stability_condition(
    cfg: FunnelConfig, scenario: Scenario, bounds: DesignBounds, corner: int = 0
) -> dict[str, Any]:
    """Gamma of eq. (56) for the scenario's gains, bandwidth and nominal plant (of
    ``corner``)."""
    plant = nominal_corner(scenario, corner)
    k1, k2, k3 = cfg.k1, cfg.k2, cfg.k3
    w0 = cfg.observer.observer_bandwidth
    m = plant.sprung_mass
    kappa = plant.polytropic_index
    h_min = plant.air_spring_height - bounds.deflection
    if h_min <= 0.0:
        raise ValueError(
            f"--deflection-bound {bounds.deflection:g} m: must be below the bellow height "
            f"z_as0 = {plant.air_spring_height:g} m (eq. 6)"
        )
    v_b, x5_b = bounds.relative_velocity, bounds.x5
    c = (
        plant.spring_stiffness / m,
        plant.damper_coefficient * w0 / m,
        kappa * x5_b * v_b / h_min**2,
        kappa * x5_b * w0 / h_min,
        kappa * v_b * w0**2 / h_min,
        kappa * plant.gas_constant * plant.gas_temperature * plant.valve_gain / (m * h_min**2),
    )
    from scipy.linalg import solve_continuous_lyapunov  # here: not with the command line

    p = solve_continuous_lyapunov(ESO_A.T, -np.eye(4))  # A' P + P A = -I
    phi = tuple(float(np.linalg.norm(p @ v)) for v in (ESO_M, ESO_N, ESO_K))
    xi = (
        w0
        - phi[0] * (c[0] + c[1]) / w0
        - phi[1] * (c[2] + c[3] + c[4]) / w0**2
        - phi[1] * c[5] * bounds.u_max / w0**2
        - 1.0
    )
    gamma = gamma_matrix(k1, k2, k3, w0, xi, c)
    eig = np.linalg.eigvalsh(gamma)
    # a necessary condition (the 2x2 minor of z3 and eps6): k3 Xi > w0^6 / 4
    return {
        "gains": {"k1": k1, "k2": k2, "k3": k3, "observer_bandwidth": w0},
        "bounds": dataclasses.asdict(bounds) | {"h_min": h_min},
        "lipschitz": {f"c{i + 1}": v for i, v in enumerate(c)},
        "phi": {f"phi{i + 1}": v for i, v in enumerate(phi)},
        "Xi": xi,
        "gamma": gamma.tolist(),
        "lambda_min": float(eig[0]),
        "minor_z3_eps6": k3 * xi - w0**6 / 4.0,
        "holds": bool(eig[0] > 0.0),
    }


def startup_demands(scenario: Scenario) -> tuple[list[float], list[float]]:
    """``(u0, z_s0)``: at each corner the voltage (V) the controller asks at t = 0 (its
    step called once on that corner's initial measurement, the controller built without
    a voltage limit) and the body's initial displacement there (m: the funnel's e1(0))."""
    free = scenario.with_updates({"actuator.voltage_limit": None})
    model = build_model(free)
    y_all = initial_measurement(free, model)
    run = compile_controller(free, y_all)
    dt = free.simulation.dt * free.simulation.steps_per_sample
    demands, heights = [], []
    for c, ctrl in enumerate(run.compiled):
        y_c = y_all[run.control.channel_index[c]]
        y0 = ctrl.mask(y_c)
        state = ctrl.initial_state.copy()
        diag = np.zeros(len(ctrl.diagnostic_names))
        assert ctrl.step is not None  # a funnel controller: a compiled step
        u, _ = ctrl.step(0.0, np.ascontiguousarray(y0), state, ctrl.params, dt, diag)
        demands.append(float(u))
        heights.append(float(y_c[Y.z_s]))
    return demands, heights


def startup_demand(scenario: Scenario, corner: int = 0) -> float:
    """The voltage (V) the controller asks at t = 0 at ``corner`` (the quarter car's
    one): its step called once on the initial measurement, the controller built without
    a voltage limit."""
    return startup_demands(scenario)[0][corner]


def check_design(
    scenario: Scenario,
    *,
    deflection_bound: float | None = None,
    velocity_bound: float = 1.0,
    x5_bound: float = 10.0,
) -> dict[str, Any]:
    """The stability condition, the start-up demand and the funnel's feasibility for the
    scenario's funnel controller (module docstring). ``deflection_bound`` defaults to the
    rattle space z_R; ``|u|_max`` is the valve limit, or without one the start-up demand
    (the least the law asks). ``ok`` is false if any condition fails."""
    cfg = scenario.controller
    if not isinstance(cfg, FunnelConfig):
        raise ValueError(
            f"controller.name = {cfg.name!r}: check-design applies to the funnel controllers "
            "(eso_backstepping, proposed, saturation_aware)"
        )
    for label, v in (("--velocity-bound", velocity_bound), ("--x5-bound", x5_bound)):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{label} {v:g}: must be a positive number")
    if deflection_bound is not None and not (
        math.isfinite(deflection_bound) and deflection_bound > 0.0
    ):
        raise ValueError(f"--deflection-bound {deflection_bound:g}: must be a positive number (m)")
    vehicle = scenario.vehicle
    if len(vehicle.corners) == 1:  # the quarter car: its [plant], one report
        bound = scenario.plant.rattle_space if deflection_bound is None else deflection_bound
        u0, e1 = startup_demand(scenario), float(scenario.initial_state.z_s)
        return _check_corner(scenario, cfg, 0, bound, velocity_bound, x5_bound, u0, e1)
    demands, heights = startup_demands(scenario)
    reports = []
    for c, name in enumerate(vehicle.corners):
        rattle = nominal_corner(scenario, c).rattle_space
        bound = rattle if deflection_bound is None else deflection_bound
        try:
            one = _check_corner(scenario, cfg, c, bound, velocity_bound, x5_bound,
                                demands[c], heights[c])  # fmt: skip
        except ValueError as exc:
            raise ValueError(f"corner {name}: {exc}") from None
        reports.append({"corner": name, **one})
    return {
        "scenario": scenario.name,
        "controller": cfg.name,
        "vehicle": vehicle.model,
        "corners": reports,
        "ok": all(r["ok"] for r in reports),
    }


def _check_corner(
    scenario: Scenario,
    cfg: FunnelConfig,
    corner: int,
    bound: float,
    velocity_bound: float,
    x5_bound: float,
    u0: float,
    e1: float,
) -> dict[str, Any]:
    """The checks at one corner (its nominal quarter car; ``u0`` its start-up demand,
    ``e1`` its initial body displacement, ``bound`` its deflection bound)."""
    if isinstance(cfg, SaturationAwareConfig):  # the bounds serve eq. 56 only
        return _check_saturation_aware(scenario, cfg, corner, u0)
    limit = scenario.actuator.voltage_limit
    u_max = float(limit) if limit is not None else abs(u0)
    stability = stability_condition(
        cfg, scenario, DesignBounds(bound, velocity_bound, x5_bound, u_max), corner
    )
    ppf = cfg.ppf
    lower, upper = -ppf.kappa_lower * ppf.rho_0, ppf.kappa_upper * ppf.rho_0
    inside = bool(lower < e1 < upper)
    within = bool(limit is None or abs(u0) <= float(limit))
    return {
        "scenario": scenario.name,
        "controller": cfg.name,
        "stability": stability,
        "startup": {
            "u0": u0,
            "voltage_limit": limit,
            "within_limit": within,
        },
        "funnel": {
            "on": True,  # eso_backstepping's and proposed's funnel always runs
            "e1_0": e1,
            "lower": lower,
            "upper": upper,
            "inside": inside,
            "feasible": inside and within,
        },
        "ok": bool(stability["holds"] and inside and within),
    }


def _check_saturation_aware(
    scenario: Scenario, cfg: SaturationAwareConfig, corner: int, u0: float
) -> dict[str, Any]:
    """saturation_aware measures x2 and x5, so eq. 56's observer condition does not
    apply: its compensated errors (z1, z2 - xi2, z3 - xi3) obey the unsaturated closed
    loop, ``V' = -l1 k1 z1^2 - k2 zbar2^2 - k3 zbar3^2 + l1 z1 zeta xi2`` on the nominal
    model, whatever the valve does (docs/controllers.md); what remains to check is the
    start-up and the funnel's rate against the valve's jerk authority."""
    limit = scenario.actuator.voltage_limit
    lim = math.inf if limit is None else float(limit)
    plant = nominal_corner(scenario, corner)
    k2, k3 = cfg.gains_for(plant)  # the corner's (a vehicle of several corners has its own)
    jerk = valve_jerk_authority(plant, lim)
    cap = phi_limit(cfg.ppf, jerk, cfg.jerk_share)
    within = bool(limit is None or abs(u0) <= lim)
    funnel_on = cfg.funnel_for(plant)  # off at a corner of a body, unless asked
    return {
        "scenario": scenario.name,
        "controller": cfg.name,
        "stability": {
            "kind": "compensated errors",
            "gains": {"k1": cfg.k1, "k2": k2, "k3": k3},
            "holds": bool(min(cfg.k1, k2, k3) > 0.0),
        },
        "startup": {"u0": u0, "voltage_limit": limit, "within_limit": within},
        "funnel": {
            "on": funnel_on,
            "e1_0": 0.0,
            "lower": -cfg.ppf.kappa_lower * cfg.ppf.rho_0,
            "upper": cfg.ppf.kappa_upper * cfg.ppf.rho_0,
            "inside": True,
            "rho_0": cfg.ppf.rho_0,
            "rho_inf": cfg.ppf.rho_inf,
            "phi": cfg.ppf.phi,
            "phi_limit": cap,
            "phi_used": min(cfg.ppf.phi, cap),
            "jerk_authority": jerk,
            "feasible": within,
        },
        "ok": within,
    }


def _format_saturation_aware(report: dict[str, Any]) -> str:
    s, st, f = report["stability"], report["startup"], report["funnel"]
    g = s["gains"]
    lim = st["voltage_limit"]
    ok = {True: "ok", False: "FAILS"}
    return "\n".join([
        f"check-design {report['scenario']} (controller {report['controller']})",
        "stability: compensated errors (z1, z2 - xi2, z3 - xi3), measured x2 and x5:",
        "  V = l1 z1^2/2 + zbar2^2/2 + zbar3^2/2: V' = -l1 k1 z1^2 - k2 zbar2^2 - k3 zbar3^2"
        " + l1 z1 zeta xi2 (xi2 = 0 unless the valve saturates)",
        f"  k1 = {g['k1']:g}, k2 = {g['k2']:g}, k3 = {g['k3']:g} 1/s > 0: {ok[s['holds']]} "
        "(eq. 56's observer condition does not apply)",
        "start-up demand (the law at t = 0, no limit)",
        f"  u(0) = {st['u0']:.6g} V; limit " + ("none" if lim is None else f"{lim:g} V")
        + f": {ok[st['within_limit']]}",
        *(_funnel_lines(f) if f["on"] else [
            "funnel: off (use_funnel = false, or a corner of a car with several and "
            "funnel_on_several_corners = false): e1 is not held in a bound",
        ]),
        f"design: {'ok' if report['ok'] else 'FAILS'}",
    ])  # fmt: skip


def _funnel_lines(f: dict[str, Any]) -> list[str]:
    """saturation_aware's funnel: where it starts and the rate the valve allows."""
    return [
        "funnel",
        f"  e1(0) = 0 (the reference car starts at the body) in ({f['lower']:.6g}, "
        f"{f['upper']:.6g}) m: ok",
        f"  phi = {f['phi']:g} 1/s; the valve's jerk authority {f['jerk_authority']:.4g} m/s^3 "
        f"allows phi <= {f['phi_limit']:.4g} 1/s: the run uses {f['phi_used']:.4g} 1/s",
    ]


def format_check(report: dict[str, Any]) -> str:
    """The report of :func:`check_design` as text (a car with several corners: a table
    per corner and a summary)."""
    if "corners" in report:
        return _format_corners(report)
    return _format_one(report)


def _format_corners(report: dict[str, Any]) -> str:
    ok = {True: "ok", False: "FAILS"}
    lines = [
        f"check-design {report['scenario']} (controller {report['controller']} at each corner "
        f"of the {report['vehicle']}, on the corner's nominal quarter car)"
    ]
    for r in report["corners"]:
        lines.append(f"corner {r['corner']}")
        lines += [f"  {line}" for line in _format_one(r).splitlines()[1:-1]]
        lines.append(f"  corner {r['corner']}: {ok[r['ok']]}")
    width = max(6, *(len(r["corner"]) for r in report["corners"]))
    lines.append("summary")
    lines.append(f"  {'corner':<{width}}  stability  u(0) V      within limit  funnel  design")
    for r in report["corners"]:
        st, f = r["startup"], r["funnel"]
        lines.append(
            f"  {r['corner']:<{width}}  {ok[r['stability']['holds']]:<9}  {st['u0']:<10.4g}  "
            f"{ok[st['within_limit']]:<12}  {ok[f['feasible']] if f['on'] else 'off':<6}"
            f"  {ok[r['ok']]}"
        )
    failing = [r["corner"] for r in report["corners"] if not r["ok"]]
    lines.append("design: ok" if report["ok"] else f"design: FAILS (corner {', '.join(failing)})")
    return "\n".join(lines)


def _format_one(report: dict[str, Any]) -> str:
    if report["stability"].get("kind") == "compensated errors":
        return _format_saturation_aware(report)
    s, st, f = report["stability"], report["startup"], report["funnel"]
    b, g = s["bounds"], s["gains"]

    def verdict(ok: bool) -> str:
        return "ok" if ok else "FAILS"

    lim = st["voltage_limit"]
    lines = [
        f"check-design {report['scenario']} (controller {report['controller']})",
        "stability condition (eqs. 56-58: Gamma > 0)",
        f"  gains k1 = {g['k1']:g}, k2 = {g['k2']:g}, k3 = {g['k3']:g} 1/s; "
        f"observer bandwidth w0 = {g['observer_bandwidth']:g} rad/s",
        f"  bounds: |z_s - z_u| <= {b['deflection']:g} m (h >= {b['h_min']:g} m), "
        f"|z_s_dot - z_u_dot| <= {b['relative_velocity']:g} m/s, |x5| <= {b['x5']:g} m/s^2, "
        f"|u|_max = {b['u_max']:.4g} V"
        + ("" if lim is not None else " (no limit: the start-up demand)"),
        "  Lipschitz (eq. 27): " + ", ".join(f"{k} = {v:.4g}" for k, v in s["lipschitz"].items()),
        "  " + ", ".join(f"{k} = {v:.4g}" for k, v in s["phi"].items()) + f"; Xi = {s['Xi']:.6g}",
        f"  lambda_min(Gamma) = {s['lambda_min']:.6g}; k3 Xi - w0^6/4 = "
        f"{s['minor_z3_eps6']:.4g} (must be > 0)",
        f"  Gamma > 0: {verdict(s['holds'])}",
        "start-up demand (the law at t = 0, no limit)",
        f"  u(0) = {st['u0']:.6g} V; limit "
        + ("none" if lim is None else f"{lim:g} V")
        + f": {verdict(st['within_limit'])}",
        "funnel",
        f"  e1(0) = {f['e1_0']:.6g} m in ({f['lower']:.6g}, {f['upper']:.6g}) m: "
        f"{verdict(f['inside'])}",
        f"  feasible for the actuator (inside and within the limit): {verdict(f['feasible'])}",
        f"design: {'ok' if report['ok'] else 'FAILS'}",
    ]
    return "\n".join(lines)
