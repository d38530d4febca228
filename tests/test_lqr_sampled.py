"""``lqr``'s sampled design (``sampled_design``, controllers/_lqr_sampled.py): the valve's
spool lag as a state, the zero-order hold at the controller's period, the cost integrated
over the sample, the delay compensated by the filter's prediction. Checked against
independent oracles: the sampled cost against a quadrature of the continuous one, the
gain against python-control's ``dlqr``, the prediction against the LQ law of the model
augmented with the pending commands (scipy's DARE, the cost on the applied command),
the limits h -> 0 (the continuous gain) and spool lag -> 0 (the design without a spool);
the continuous design is kept where the sampled one does not apply; and on the realistic
study's car at 1 kHz with the delay the sampled design rides far better than the
continuous one did, close to the continuous one at 10 kHz."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm, solve_discrete_are

import pneumatic_suspension as ps
from pneumatic_suspension.commands.sweep import robustness_sweep_path
from pneumatic_suspension.controllers import _lqr_sampled, lqr
from pneumatic_suspension.controllers.runtime import compile_controller
from pneumatic_suspension.simulator import build_model, initial_measurement, nominal_corner

control = pytest.importorskip("control")

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / "examples" / "scenarios" / "real_valve.toml"
ISO_C = ROOT / "examples" / "scenarios" / "iso_c_baselines.toml"  # the ideal actuator


def _design(**cfg: Any) -> tuple[lqr.LqrConfig, Any]:
    sc = ps.load_scenario(REAL).with_updates({"controller": {"name": "lqr", **cfg}})
    c = sc.controller.for_actuator(sc.actuator)
    assert isinstance(c, lqr.LqrConfig)
    return c, nominal_corner(sc)


def _model(**cfg: Any) -> tuple[np.ndarray, ...]:
    c, plant = _design(sampled_design=True, **cfg)
    a, b, _ = c.design_model(plant)
    q, r = c.cost(a)
    return a, b, q, r


# -- the model ------------------------------------------------------------------------------


def test_the_spool_is_the_valves_first_order_lag_and_feeds_the_pressure() -> None:
    c, plant = _design(sampled_design=True)
    a, b, e = c.design_model(plant)
    a5, b5, e5 = c.model_copy(update={"sampled_design": False}).design_model(plant)
    tau, u_fs = plant.actuator.spool_time_constant, plant.actuator.full_scale_voltage
    assert a.shape == (6, 6) and (tau, u_fs) == (0.005, 10.0)
    np.testing.assert_array_equal(a[:5, :5], a5)
    np.testing.assert_array_equal(e[:5], e5)
    assert a[5, 5] == -1.0 / tau and b[5, 0] == 1.0 / (tau * u_fs)
    assert not b[:5].any() and not a[5, :5].any() and not e[5].any()
    # a full opening gives the pressure rate of full-scale volts of the spool-free model
    # (the sized conductances: the valve's small-signal gain is valve_gain both ways)
    assert a[4, 5] == pytest.approx(b5[4, 0] * u_fs, rel=1e-12)
    # the DC gain from the command to the pressure rate is the spool-free model's
    assert (a[4, 5] * b[5, 0] * tau) == pytest.approx(b5[4, 0], rel=1e-12)


def test_the_sampled_cost_is_the_integral_of_the_continuous_cost_over_the_sample() -> None:
    a, b, q, r = _model()
    h = 1e-3
    ad, bd, qd, rd, nd = _lqr_sampled.sampled_cost(a, b, q, r, h)

    def phi(t: float) -> np.ndarray:  # x(t) = [e^(At), int_0^t e^(As) ds B] [x0; u]
        block = np.zeros((7, 7))
        block[:6, :6], block[:6, 6:] = a, b
        f = expm(block * t)
        return np.hstack([f[:6, :6], f[:6, 6:]])

    qb = np.zeros((7, 7))
    qb[:6, :6], qb[6, 6] = q, r[0, 0]
    w, _ = quad_vec(lambda t: phi(t).T @ qb[:6, :6] @ phi(t), 0.0, h, epsrel=1e-12)
    w[6, 6] += r[0, 0] * h
    f = phi(h)
    np.testing.assert_allclose(ad, f[:, :6], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bd[:, 0], f[:, 6], rtol=1e-9, atol=1e-15)
    for got, want in ((qd, w[:6, :6]), (nd, w[:6, 6:]), (rd, w[6:, 6:])):
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9 * np.abs(w).max())


# -- the gain -------------------------------------------------------------------------------


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_the_sampled_gain_is_dlqrs_and_stabilises_the_sampled_model(h: float) -> None:
    a, b, q, r = _model()
    k = _lqr_sampled.sampled_gain(a, b, q, r, h)
    ad, bd, qd, rd, nd = _lqr_sampled.sampled_cost(a, b, q, r, h)
    k_ref, _, _ = control.dlqr(ad, bd, qd, rd, nd)
    np.testing.assert_allclose(k, k_ref, rtol=1e-6)
    assert np.abs(np.linalg.eigvals(ad - bd @ k)).max() < 1.0
    # the continuous gain on the sampled model is not the sampled optimum (at 1 kHz)
    k_c, _, _ = control.lqr(a, b, q, r)
    assert (np.abs(k - k_c).max() / np.abs(k_c).max() > 0.05) == (h == 1e-3)


def test_the_sampled_gain_tends_to_the_continuous_one_as_the_sample_shrinks() -> None:
    a, b, q, r = _model()
    k_c = np.asarray(control.lqr(a, b, q, r)[0])
    errors = []
    for h in (1e-3, 1e-4, 1e-5):
        k = _lqr_sampled.sampled_gain(a, b, q, r, h)
        errors.append(np.abs(k - k_c).max() / np.abs(k_c).max())
    assert errors[0] > 0.03 and errors[2] < 1e-3
    assert errors[1] < 0.2 * errors[0] and errors[2] < 0.2 * errors[1]  # O(h)


def test_without_a_spool_lag_the_gain_is_the_spool_free_designs() -> None:
    """tau -> 0: the gain on the opening vanishes and the rest tends to the 5-state
    continuous LQR gain (the design before)."""
    c, plant = _design(sampled_design=True)
    k5 = c.model_copy(update={"sampled_design": False}).gain(plant)
    fast = dataclasses.replace(
        plant, actuator=plant.actuator.model_copy(update={"spool_time_constant": 1e-6})
    )
    a, b, _ = c.design_model(fast)
    q, r = c.cost(a)
    k = np.asarray(control.lqr(a, b, q, r)[0])  # h -> 0: the test above
    scale = np.abs(k5).max()
    assert np.abs(k[0, :5] - k5[0]).max() < 1e-3 * scale
    # the opening's gain (V per full opening) vanishes; at the valve's 5 ms it is ~9 V
    assert abs(k[0, 5]) < 1e-3 * plant.actuator.full_scale_voltage
    # with the spool's 5 ms the gain is another one
    k6 = c.gain(plant, 1e-3)
    assert np.abs(k6[0, :5] - k5[0]).max() > 0.1 * scale and k6[0, 5] > 5.0


# -- where it applies -----------------------------------------------------------------------


def _compiled(updates: dict[str, Any], path: Path = REAL) -> Any:
    sc = ps.load_scenario(path).with_updates({"simulation.duration": 0.3, **updates})
    return compile_controller(sc, initial_measurement(sc, build_model(sc)))


@pytest.mark.parametrize(
    ("delay", "given", "sampled"),
    [(1, None, True), (0, None, False), (1, False, False), (0, True, True), (2, None, True)],
)
def test_the_sampled_design_applies_at_an_ecus_timing_unless_told(
    delay: int, given: bool | None, sampled: bool
) -> None:
    ctrl = {"name": "lqr"} if given is None else {"name": "lqr", "sampled_design": given}
    run = _compiled({
        "controller": ctrl, "simulation.sample_period": 1e-3,
        "simulation.command_delay": delay,
    })  # fmt: skip
    assert run.config.sampled_design is sampled
    built = run.compiled[0]
    n = 6 if sampled else 5
    assert built.params[lqr.LqrConfig.P.n_states] == n
    assert built.initial_state.shape == (n + delay,)
    assert len(built.params) == lqr.LqrConfig.P.design + lqr.layout(n)[-1]


def test_the_continuous_design_is_the_one_before_to_the_bit() -> None:
    """Unset at 1 kHz without a delay (and at 10 kHz): the gain is control.lqr's on the
    5-state model, the parameters those of sampled_design = false."""
    unset = _compiled({"controller": {"name": "lqr"}, "simulation.sample_period": 1e-3})
    off = _compiled({
        "controller": {"name": "lqr", "sampled_design": False},
        "simulation.sample_period": 1e-3,
    })  # fmt: skip
    np.testing.assert_array_equal(unset.compiled[0].params, off.compiled[0].params)
    cfg, plant = _design(sampled_design=False)
    a, b, _ = cfg.design_model(plant)
    q, r = cfg.cost(a)
    k, _, _ = control.lqr(a, b, q, r)
    g = unset.compiled[0].params[lqr.LqrConfig.P.design :]
    np.testing.assert_array_equal(g[: lqr.N_X], (np.asarray(k) @ np.linalg.inv(lqr.RELATIVE))[0])


def test_on_the_ideal_actuator_the_sampled_design_has_no_spool() -> None:
    run = _compiled(
        {"controller": {"name": "lqr"}, "simulation.sample_period": 1e-3,
         "simulation.command_delay": 1},
        ISO_C,
    )  # fmt: skip
    assert run.config.sampled_design is True
    built = run.compiled[0]
    assert built.params[lqr.LqrConfig.P.n_states] == 5
    cfg = run.config
    plant = nominal_corner(ps.load_scenario(ISO_C))
    a, b, _ = cfg.design_model(plant)
    q, r = cfg.cost(a)
    ad, bd, qd, rd, nd = _lqr_sampled.sampled_cost(a, b, q, r, 1e-3)
    k_ref, _, _ = control.dlqr(ad, bd, qd, rd, nd)
    g = built.params[lqr.LqrConfig.P.design :]
    np.testing.assert_allclose(g[:5], (k_ref @ np.linalg.inv(lqr.RELATIVE))[0], rtol=1e-6)


def test_with_spool_refuses_an_actuator_without_one() -> None:
    cfg, plant = _design()
    ideal = nominal_corner(ps.load_scenario(ISO_C))
    a, b, e = lqr.linear_model(ideal)
    with pytest.raises(ValueError, match=r"actuator.model = 'ideal' has no spool.*'valve'"):
        _lqr_sampled.with_spool(a, b, e, ideal)


# -- the law at the step -------------------------------------------------------------------


@pytest.mark.parametrize("delay", [1, 2])
def test_the_step_is_the_lq_law_of_the_model_augmented_with_the_pending_commands(
    delay: int,
) -> None:
    """The step driven with measurements, mirrored in numpy: the filter's correction and
    prediction on the 6-state model, and the command against the LQ law of the sampled
    model augmented with the ``delay`` pending commands, the cost on the applied one
    (scipy's DARE on that model, with a vanishing weight on the decision itself: the
    cost of a command falls only once it acts)."""
    h = 1e-3
    run = _compiled({
        "controller": {"name": "lqr"}, "simulation.sample_period": h,
        "simulation.command_delay": delay,
    })  # fmt: skip
    built = run.compiled[0]
    n = 6
    k_at, ad_at, bd_at, c_at, m_at, size = lqr.layout(n)
    g = built.params[lqr.LqrConfig.P.design :]
    k = g[k_at:ad_at]
    ad = g[ad_at:bd_at].reshape(n, n)
    bd = g[bd_at:c_at]
    c = g[c_at:m_at].reshape(3, n)
    m = g[m_at:size].reshape(n, 3)
    # the augmented model X = [xi, w_1 (applied now), .., w_d], the cost on xi and w_1
    cfg, plant = run.config, nominal_corner(ps.load_scenario(REAL))
    a6, b6, _ = cfg.design_model(plant)
    q, r = cfg.cost(a6)
    t_inv = np.linalg.inv(lqr.relative(n))
    ad_x, bd_x, qd, rd, nd = _lqr_sampled.sampled_cost(a6, b6, q, r, h)
    s = _lqr_sampled._scale(n)  # balanced: the pressure in 1e4 Pa
    na = n + delay
    aa = np.zeros((na, na))
    aa[:n, :n] = ad_x * s[None, :] / s[:, None]
    aa[:n, n] = bd_x[:, 0] / s
    for i in range(delay - 1):
        aa[n + i, n + i + 1] = 1.0
    ba = np.zeros((na, 1))
    ba[-1, 0] = 1.0
    qa = np.zeros((na, na))
    qa[:n, :n] = qd * s[:, None] * s[None, :]
    qa[:n, n] = qa[n, :n] = nd[:, 0] * s
    qa[n, n] = rd[0, 0]
    p = solve_discrete_are(aa, ba, qa, np.array([[1e-9 * rd[0, 0]]]))
    k_scaled = np.linalg.solve(1e-9 * rd + ba.T @ p @ ba, ba.T @ p @ aa)
    assert np.abs(np.linalg.eigvals(aa - ba @ k_scaled)).max() < 1.0
    k_aug_xi = k_scaled[0].copy()
    k_aug_xi[:n] = (k_scaled[0, :n] / s) @ t_inv  # SI, on xi = T x
    # in closed form: K Ad^d on the state, K Ad^(d-i) Bd on the i-th pending command
    closed = [k @ np.linalg.matrix_power(ad, delay)]
    closed += [[k @ np.linalg.matrix_power(ad, delay - i) @ bd] for i in range(1, delay + 1)]
    np.testing.assert_allclose(k_aug_xi, np.concatenate(closed), rtol=1e-5)

    rng = np.random.default_rng(7)
    state = built.initial_state.copy()
    prior, pending = state[:n].copy(), np.zeros(delay)
    diag = np.zeros(len(built.diagnostic_names))
    for i in range(200):
        y = np.full(8, np.nan)
        z = rng.normal(size=4) * [5e-3, 2e-3, 2e3, 0.5]
        y[ps.Y.z_s], y[ps.Y.z_u], y[ps.Y.p_as], y[ps.Y.z_s_ddot] = z[0] + z[1], z[1], z[2], z[3]
        u, _ = built.step(i * h, y, state, built.params, h, diag)
        xi = prior + m @ (np.array([z[3], z[0], z[2]]) - c @ prior)
        demand = -(k_aug_xi[:n] @ xi + k_aug_xi[n:] @ pending)
        assert diag[-1] == pytest.approx(demand, rel=1e-6, abs=1e-6 * (1 + abs(demand)))
        assert u == np.clip(diag[-1], -10.0, 10.0)
        prior = ad @ xi + bd * pending[0]
        pending = np.r_[pending[1:], u]
        np.testing.assert_allclose(state[:n], prior, rtol=1e-12, atol=1e-12 * np.abs(prior).max())
        np.testing.assert_array_equal(state[n:], pending)
    assert np.abs(diag[-1]) > 0.1


# -- the ride -------------------------------------------------------------------------------


def test_at_1_khz_with_the_delay_the_sampled_design_rides_close_to_10_khz() -> None:
    """The realistic study's car (class B, 400 kg, 20 m/s, 5 s, steady 2-5 s): the
    continuous design lost much at 1 kHz with the delay; the sampled one little."""
    study = tomllib.loads(robustness_sweep_path(realistic=True).read_text())
    base = ps.Scenario.model_validate(study["base_scenario"]).with_updates({
        "plant.sprung_mass": 400.0, "road.road_class": "B", "road.speed": 20.0,
        "road.seed": 11, "simulation.duration": 5.0,
    })  # fmt: skip

    def ratio(sampled: bool, ecu: bool) -> float:
        timing = {} if ecu else {"simulation.sample_period": None, "simulation.command_delay": 0}
        out = []
        for ctrl in ({"name": "passive"}, {"name": "lqr", "sampled_design": sampled}):
            r = ps.simulate(base.with_updates({"controller": ctrl, **timing}))
            out.append(r.metrics((2.0, 5.0))["rms_acc_weighted"])
        return out[1] / out[0]

    at_10k = ratio(False, ecu=False)
    continuous, sampled = ratio(False, ecu=True), ratio(True, ecu=True)
    assert continuous - at_10k > 0.08  # the loss before (0.518 -> 0.625)
    assert sampled - at_10k < 0.5 * (continuous - at_10k)  # at least halved (0.557)
    assert sampled < 1.1 * at_10k
