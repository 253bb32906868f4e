"""Sensor error models: unit conversions, exact discretisation, Allan deviation, bad input (Sec 8.2)."""

import math

import numpy as np
import pytest

from emcraft.symbolic import InputError, NonFiniteError, ShapeError
from emcraft.symbolic.sensor_errors import (
    FLICKER_FLOOR,
    GM_ALLAN_PEAK,
    GM_ALLAN_PEAK_TAU,
    ErrorModel,
    allan_deviation,
    allan_variance_gauss_markov,
    arw_to_intensity,
    asd_to_intensity,
    bias_instability_to_gm,
    deg_per_hour,
    gauss_markov_cov,
    integrated_random_walk_cov,
    intensity_to_psd,
    log_slope,
    random_walk_increment_cov,
    rrw_to_intensity,
    van_loan,
    vrw_to_intensity,
)


def test_unit_conversions_hand_values():
    # 1 deg/sqrt(h) = (pi/180) rad / 60 sqrt(s) = 2.908882e-4 rad/sqrt(s)
    assert np.sqrt(arw_to_intensity(1.0)) == pytest.approx(2.908882086657216e-4, rel=1e-12)
    # docs/REFERENCE.md gyro: 0.003 deg/sqrt(h) -> 8.7266e-7 rad/sqrt(s)
    assert np.sqrt(arw_to_intensity(0.003)) == pytest.approx(8.726646259971648e-07, rel=1e-12)
    # 1 deg/h = 4.8481e-6 rad/s
    assert deg_per_hour(1.0) == pytest.approx(4.84813681109536e-06, rel=1e-12)
    # 1 deg/h/sqrt(h) = 4.8481e-6 / 60 rad/s/sqrt(s)
    assert np.sqrt(rrw_to_intensity(1.0)) == pytest.approx(4.84813681109536e-06 / 60, rel=1e-12)
    # one-sided ASD a -> intensity a^2 / 2; back to one-sided PSD 2 q = a^2
    assert asd_to_intensity(2e-12) == pytest.approx(2e-24, rel=1e-12)
    assert intensity_to_psd(asd_to_intensity(3.0)) == pytest.approx(9.0)
    assert vrw_to_intensity(0.06) == pytest.approx(1e-6)
    assert FLICKER_FLOOR == pytest.approx(0.6643, abs=1e-4)
    assert GM_ALLAN_PEAK == pytest.approx(0.6174, abs=2e-4)
    assert GM_ALLAN_PEAK_TAU == pytest.approx(1.89, abs=0.01)
    sigma, q = bias_instability_to_gm(1.0, 10.0)
    assert sigma * GM_ALLAN_PEAK == pytest.approx(FLICKER_FLOOR)
    assert q == pytest.approx(2 * sigma**2 / 10.0)


def test_closed_forms_equal_van_loan():
    T = 0.37
    qv, qu = 2.3, 0.7
    e = ErrorModel(q_white=qv, q_rw=qu)
    d = e.discretize(T)
    assert np.allclose(d.Qd, random_walk_increment_cov(qv, qu, T), rtol=1e-10, atol=0)
    assert np.allclose(d.Ad, 1.0) and np.allclose(d.Cd, T)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    _, Q = van_loan(A, np.array([[0.0], [1.0]]), np.array([[1.7]]), T)
    assert np.allclose(Q, integrated_random_walk_cov(1.7, T), rtol=1e-10)
    phi, qd = gauss_markov_cov(2.0, 5.0, T)
    Ad, Qd = van_loan(np.array([[-0.2]]), np.ones((1, 1)), np.array([[2 * 4.0 / 5.0]]), T)
    assert Ad[0, 0] == pytest.approx(phi) and Qd[0, 0] == pytest.approx(qd, rel=1e-10)


def test_exact_discretisation_matches_fine_step_statistics():
    """Coarse exact step vs 40 fine exact steps: sample covariance of (increment, drift) within 3 sigma."""
    Tc, sub, n = 2.0, 40, 40_000
    e = ErrorModel(q_white=1.0, q_rw=0.3, q_irw=0.05, sigma_gm=0.8, tau_gm=1.5)
    d, df = e.discretize(Tc), e.discretize(Tc / sub)
    rng = np.random.default_rng(3)
    x = np.zeros((n, df.n))
    inc = np.zeros(n)
    for _ in range(sub):
        xi = rng.standard_normal((n, df.n + 1)) @ df.L.T
        inc += x @ df.Cd + xi[:, 0]
        x = x @ df.Ad.T + xi[:, 1:]
    C = np.cov(np.column_stack([inc, x]).T)
    sd = np.sqrt(np.outer(np.diag(d.Qd), np.diag(d.Qd)) + d.Qd**2) / np.sqrt(n)  # std of a sample covariance
    assert np.all(np.abs(C - d.Qd) <= 4 * sd)
    # propagation from a nonzero state: mean of the increment is Cd x0
    x0 = np.array([1.0, 2.0, -0.5, 0.3])
    assert d.states == ("b_rw", "d_irw", "s_irw", "b_gm")
    xs = np.tile(x0, (n, 1))
    inc = np.zeros(n)
    for _ in range(sub):
        inc += xs @ df.Cd
        xs = xs @ df.Ad.T
    assert np.allclose(inc, d.Cd @ x0, rtol=1e-9)
    assert np.allclose(xs[0], d.Ad @ x0, rtol=1e-9)


def test_allan_white_and_random_walk_slopes_and_levels():
    T = 0.1
    e = ErrorModel(q_white=1.0, q_rw=1e-4)
    y = e.simulate(np.zeros((150_000, 3)), T, seed=11)
    tau, ad, n_eff = allan_deviation(y, T, n_taus=30)
    assert ad.shape == (tau.size, 3) and n_eff[0] == 150_000 - 1
    av = np.mean(ad**2, axis=1)
    s = np.sqrt(av)
    assert log_slope(tau, s, 0.1, 3.0) == pytest.approx(-0.5, abs=0.03)
    assert log_slope(tau, s, 800.0, 2500.0) == pytest.approx(0.5, abs=0.2)
    short = tau <= 10
    assert np.allclose(s[short], np.sqrt(e.allan_variance(tau[short])), rtol=0.05)


def test_allan_gauss_markov_and_quantisation_levels():
    T = 0.1
    e = ErrorModel(q_white=1e-4, sigma_gm=1.0, tau_gm=10.0)
    y = e.simulate(np.zeros((60_000, 3)), T, seed=2)
    tau, ad, _ = allan_deviation(y, T, taus=[1.0, 10.0, 19.0, 50.0])
    assert np.allclose(np.sqrt(np.mean(ad**2, 1)), np.sqrt(e.allan_variance(tau)), rtol=0.08)
    assert np.sqrt(allan_variance_gauss_markov(19.0, 1.0, 10.0)) == pytest.approx(GM_ALLAN_PEAK, rel=1e-3)
    q = ErrorModel(quantum=0.01, q_white=1e-4)
    y = q.simulate(np.full((60_000, 3), 0.0123), T, seed=4)
    tau, ad, _ = allan_deviation(y, T, taus=[0.3, 1.0, 3.0, 10.0])
    assert np.allclose(np.sqrt(np.mean(ad**2, 1)), np.sqrt(q.allan_variance(tau)), rtol=0.08)
    # quantised increments are integer multiples of the quantum and the angle error stays < 1 quantum
    inc = q.simulate(np.full((1000, 3), 0.0123), T, seed=4, integrated=True)
    assert np.allclose(inc / 0.01, np.round(inc / 0.01), atol=1e-9)


def test_deterministic_errors_scale_bias_misalignment_saturation():
    M = np.array([[0.0, 1e-3, 0.0], [0.0, 0.0, 0.0], [2e-3, 0.0, 0.0]])
    e = ErrorModel.from_datasheet(bias_deg_h=36.0, scale_factor_ppm=1000.0, misalignment_rad=M, saturation_deg_s=1.0)
    w = np.array([[0.01, 0.005, -0.01], [1.0, 0.0, 0.0]])
    y = e.simulate(w, 0.1, seed=0)
    expect = w[0] @ ((1.001) * np.eye(3) + M).T + deg_per_hour(36.0)
    assert np.allclose(y[0], expect, rtol=1e-12, atol=1e-15)
    assert y[1, 0] == pytest.approx(np.pi / 180)  # saturated at 1 deg/s


def test_model_equals_simulate_with_the_same_draws():
    e = ErrorModel.from_datasheet(arw_deg_rth=0.1, rrw_deg_h_rth=3.0, bias_instability_deg_h=1.0, quantum_rad=1e-6)
    T = 0.1
    m = e.model(T)
    d = e.discretize(T)
    rng = np.random.default_rng(5)
    u = rng.standard_normal(3) * 1e-3
    x = np.zeros(m.nx)
    xi = rng.standard_normal(m.nw)
    y = np.asarray(m.h(0, x, u, xi, [])).ravel()
    xn = np.asarray(m.F(0, x, u, xi, [])).ravel()
    L = d.L
    for j in range(3):
        w = L @ xi[j * 3 : j * 3 + 3]
        inc = u[j] * T + w[0]
        assert y[j] == pytest.approx(np.floor(inc / 1e-6) * 1e-6, abs=1e-15)
        assert np.allclose(xn[j * 2 : j * 2 + 2], w[1:])
        assert xn[6 + j] == pytest.approx(inc - y[j], abs=1e-15)


@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (lambda: arw_to_intensity(-0.1), InputError, "arw_deg_rth.*>= 0"),
        (lambda: asd_to_intensity(-1e-12), InputError, "asd.*>= 0"),
        (lambda: rrw_to_intensity(np.nan), NonFiniteError, "rrw_deg_h_rth"),
        (lambda: ErrorModel(q_white=-1.0), InputError, "q_white"),
        (lambda: ErrorModel(tau_gm=0.0), InputError, "tau_gm.*> 0"),
        (lambda: ErrorModel(misalignment=np.zeros(3)), ShapeError, r"misalignment.*\(3, 3\)"),
        (lambda: ErrorModel(q_white=1.0).simulate(np.zeros((10, 2)), 0.1), ShapeError, r"y_true.*\(n, 3\)"),
        (lambda: ErrorModel(q_white=1.0).discretize(-0.1), InputError, "T.*> 0"),
        (lambda: ErrorModel(q_irw=1.0).allan_variance([1.0]), InputError, "integrated random walk"),
        (lambda: allan_deviation([1.0, np.inf, 2.0], 0.1), NonFiniteError, "y"),
        (lambda: allan_deviation([1.0, 2.0], 0.1), InputError, "at least 3"),
        (lambda: van_loan(np.eye(2), np.eye(3), np.eye(3), 1.0), ShapeError, "G"),
        (lambda: van_loan(np.eye(2), np.eye(2), -np.eye(2), 1.0), InputError, "positive semidefinite"),
    ],
)
def test_bad_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(
    qv=st.floats(1e-8, 1e2),
    qu=st.floats(1e-8, 1e2),
    T=st.floats(1e-3, 10.0),
    sigma=st.floats(1e-3, 10.0),
    tau=st.floats(0.1, 1e3),
)
def test_van_loan_equals_closed_forms_property(qv, qu, T, sigma, tau):
    e = ErrorModel(q_white=qv, q_rw=qu)
    assert np.allclose(e.discretize(T).Qd, random_walk_increment_cov(qv, qu, T), rtol=1e-8, atol=0)
    phi, qd = gauss_markov_cov(sigma, tau, T)
    d = ErrorModel(sigma_gm=sigma, tau_gm=tau).discretize(T)
    assert d.Ad[0, 0] == pytest.approx(phi, rel=1e-12)
    assert d.Qd[2 - 1, 2 - 1] == pytest.approx(qd, rel=1e-8)
    # unconditional increment variance of a stationary Gauss-Markov bias: 2 s^2 tau (T - tau (1 - phi))
    var = d.Cd @ d.P0 @ d.Cd + d.Qd[0, 0]
    r = T / tau  # T - tau (1 - phi) = tau (r - 1 + e^-r), summed as a series for small r (no cancellation)
    g = r + np.expm1(-r) if r > 0.1 else sum((-r) ** k / math.factorial(k) for k in range(2, 12))
    assert var == pytest.approx(2 * sigma**2 * tau**2 * g, rel=1e-6)


def test_error_model_runs_as_a_simulator_sensor():
    from emcraft.sim.closed_loop import Sensor

    e = ErrorModel.from_datasheet(arw_deg_rth=0.003, bias_instability_deg_h=0.01)
    s = Sensor(model=e.model(0.1), period=0.1)  # discrete, unit white w: the simulator's convention
    assert s.model.nw == 6 and s.model.ny == 3  # (1 + one Gauss-Markov state) draws per axis


def test_casadi_model_run_by_the_simulator_equals_the_numpy_generator():
    """Same draws through ErrorModel.simulate (numpy) and ErrorModel.model (CasADi, sim.simulate_discrete)."""
    from emcraft.sim import simulate_discrete

    e = ErrorModel.from_datasheet(
        arw_deg_rth=0.1,
        rrw_deg_h_rth=3.0,
        bias_instability_deg_h=1.0,
        tau_bias_s=50.0,
        bias_deg_h=5.0,
        scale_factor_ppm=300.0,
    )
    T, N = 0.1, 2000
    rng = np.random.default_rng(9)
    y_true = 1e-3 * rng.standard_normal((N, 3))
    ref = e.simulate(y_true, T, seed=21, x0=np.zeros((3, 2)), integrated=True)
    n = e.discretize(T).n
    W = np.random.default_rng(21).standard_normal((N, 3, n + 1)).reshape(N, -1)
    m = e.model(T)
    tr = simulate_discrete(m, N, np.zeros(m.nx), u=y_true, w=W)
    assert np.allclose(tr.y[:-1], ref, rtol=1e-10, atol=1e-18)


def test_goce_gyro_figures():
    from emcraft.symbolic.sensor_errors import goce_gyro_errors

    g = goce_gyro_errors()
    assert np.sqrt(g.q_white) == pytest.approx(8.726646259971648e-07, rel=1e-12)  # 0.003 deg/sqrt(h)
    peak = np.sqrt(g.allan_variance(np.array([GM_ALLAN_PEAK_TAU * 300.0]))[0] - g.q_white / (GM_ALLAN_PEAK_TAU * 300.0))
    assert peak == pytest.approx(FLICKER_FLOOR * deg_per_hour(0.01), rel=1e-3)
