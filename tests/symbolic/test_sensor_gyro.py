"""Spinning-mass gyro Model, RIG embedded model and EMC step (Sec 8.5)."""

import casadi as ca
import numpy as np
import pytest

from emcraft.sim import integrate
from emcraft.symbolic import InputError, ShapeError, round_trip
from emcraft.symbolic.gyro import (
    RIG_DEFAULTS,
    RigEmbeddedModel,
    closed_loop_matrices,
    rig_controller,
    rig_gimbal_model,
    spinning_mass_gyro,
)

H, J, C = RIG_DEFAULTS["H_rotor"], RIG_DEFAULTS["J_gimbal"], RIG_DEFAULTS["c_gimbal"]


def _gains(em):
    from scipy.signal import place_poles

    L = place_poles(em.A.T, em.C[:, None], 1 - 2 * np.pi * np.array([12.0, 20.0, 35.0, 60.0]) * em.T).gain_matrix
    K = place_poles(em.Ac, em.Bc[:, None], 1 - 2 * np.pi * np.array([100.0, 150.0]) * em.T).gain_matrix
    return L.ravel(), K.ravel()


def test_rate_gyro_and_rate_integrating_gyro_open_loop():
    omega = 0.02  # rad/s about the input axis
    k = 0.5  # N m/rad spring: rate gyro, steady theta = H omega / k
    rate = spinning_mass_gyro(defaults={"k_gimbal": k})
    tr = integrate(rate, np.linspace(0, 0.5, 51), [0.0, 0.0], w=[omega, 0.0, 0.0, 0.0])
    # steady state of k theta = H omega cos(theta) (the input axis tilts with the gimbal)
    th = H * omega / k
    for _ in range(50):
        th = H * omega * np.cos(th) / k
    assert tr.x[-1, 0] == pytest.approx(th, rel=1e-6)
    rig = spinning_mass_gyro()
    omega = 1e-3  # small gimbal angle: cos(theta) = 1 to 1e-7
    tr = integrate(rig, np.linspace(0, 0.2, 21), [0.0, 0.0], w=[omega, 0.0, 0.0, 0.0])
    # c theta' -> H omega after the float time constant J/c = 5 ms: theta = (H/c) omega (t - J/c (1 - e^{-ct/J}))
    t = 0.2
    expect = H / C * omega * (t - J / C * (1 - np.exp(-C * t / J)))
    assert tr.x[-1, 0] == pytest.approx(expect, rel=1e-5)
    # pickoff noise enters the output only
    y = float(rig.h(0, [1e-3, 0.0], 0, [0, 0, 0, 2e-6], rig.p()))
    assert y == pytest.approx(1e-3 + 2e-6)


def test_gyro_jacobian_vs_finite_differences():
    m = spinning_mass_gyro(defaults={"k_gimbal": 0.1})
    x, u, w = np.array([0.3, -0.2]), np.array([1e-4]), np.array([0.05, -0.03, 0.2, 0.0])
    xs = ca.SX.sym("x", 2)
    Jf = ca.Function("J", [xs], [ca.jacobian(m.f(0, xs, u, w, m.p()), xs)])
    Ja = np.asarray(Jf(x))
    h = 1e-6
    Jn = np.column_stack(
        [
            (np.asarray(m.f(0, x + h * e, u, w, m.p())) - np.asarray(m.f(0, x - h * e, u, w, m.p()))).ravel() / (2 * h)
            for e in np.eye(2)
        ]
    )
    assert np.allclose(Ja, Jn, rtol=1e-7, atol=1e-6)


def test_embedded_model_exact_zoh_hand_values():
    T = 1e-3
    em = RigEmbeddedModel.build(T)
    a = C / J
    e = np.exp(-a * T)
    assert np.allclose(em.Ac, [[1.0, (1 - e) / a], [0.0, e]], rtol=1e-12)
    assert np.allclose(em.Bc, [(T - (1 - e) / a) / a, (1 - e) / a], rtol=1e-9)
    assert np.allclose(em.A[2:, 2:], [[1.0, 1.0], [0.0, 1.0]])


def test_controller_step_equals_closed_loop_matrices_and_compiles():
    em = RigEmbeddedModel.build(1e-3)
    L, K = _gains(em)
    ctl = rig_controller(em, L, K)
    A, B, Cm, _ = closed_loop_matrices(em, L, K)
    rng = np.random.default_rng(0)
    x = rng.standard_normal(6) * np.array([1e-4, 1e-2, 1e-4, 1e-2, 1.0, 1.0])
    om, v = 0.01, 1e-7
    z = x[2:]
    z_next, u, out = ctl.step(0.0, z, x[0] + v, [])
    # plant ZOH with u + d
    d = H * om / J
    xp_next = em.Ac @ x[:2] + em.Bc * (float(u) / J + d)
    assert np.allclose(
        np.concatenate([xp_next, np.asarray(z_next).ravel()]), A @ x + B @ [om, v], rtol=1e-10, atol=1e-14
    )
    assert float(out[0]) == pytest.approx(float((Cm @ x)[0]), rel=1e-12)
    assert round_trip(ctl.step, n_samples=5) <= 1e-12


def test_closed_loop_dc_gain_is_one_and_noise_is_high_pass():
    em = RigEmbeddedModel.build(1e-3)
    L, K = _gains(em)
    A, B, Cm, D = closed_loop_matrices(em, L, K, c_true=1.3 * C)
    dc = Cm @ np.linalg.solve(np.eye(6) - A, B)
    assert dc[0, 0] == pytest.approx(1.0, abs=1e-9)  # unit scale factor despite 30 % damping error
    assert abs(dc[0, 1]) < 1e-6  # a constant pickoff offset does not bias the rate


@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (lambda: spinning_mass_gyro(defaults={"H_rotor": -1.0}), InputError, "H_rotor"),
        (lambda: spinning_mass_gyro(defaults={"mass": 1.0}), InputError, "unknown gyro parameters"),
        (lambda: RigEmbeddedModel.build(-1e-3), InputError, "T"),
        (
            lambda: rig_controller(RigEmbeddedModel.build(1e-3), np.zeros(4), [1.0, 1.0]),
            InputError,
            "prediction loop is unstable",
        ),
        (lambda: rig_controller(RigEmbeddedModel.build(1e-3), np.zeros(3), [1.0, 1.0]), ShapeError, "4 gains"),
    ],
)
def test_bad_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_gimbal_model_through_the_emc_toolkit_equals_the_rig_embedded_model():
    from emcraft.design.emc import embedded_model, integrator_chain

    T = 1e-3
    em = RigEmbeddedModel.build(T)
    emb = embedded_model(
        rig_gimbal_model(em.a1),
        T,
        disturbances=[integrator_chain("d", 1, T)],
        into={"d_in": "d"},
        noise=["theta_g", "dtheta_g", "d_0"],
    )
    assert np.allclose(emb.A, em.A[:3, :3], rtol=1e-12, atol=1e-15)
    assert np.allclose(emb.Bc.ravel(), em.Bc, rtol=1e-10)
    assert np.allclose(emb.C.ravel(), em.C[:3])
