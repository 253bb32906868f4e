"""Reaction wheels, CMGs and magnetic torquers (Canuto et al. 2018, Sec 9.5-9.7)."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import DesignError, InputError
from emcraft.symbolic.rigid_body import rigid_body_model
from emcraft.symbolic.wheels import (
    WheelArray,
    cmg_functions,
    cmg_pyramid_momentum,
    four_wheel_axes,
    imbalance_disturbance,
    magnetic_torque,
    magnetorquer_command,
    pyramid_axes,
    wheel_friction,
)


def test_pyramid_default_matches_rigid_body_model():
    A = pyramid_axes()
    c = 1 / np.sqrt(3)
    np.testing.assert_allclose(A, [[c, -c, -c, c], [c, c, -c, -c], [c, c, c, c]], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(four_wheel_axes(), axis=0), 1, atol=1e-15)
    # equal authority: A A^T = (4/3) I for the default pyramid
    np.testing.assert_allclose(A @ A.T, 4 / 3 * np.eye(3), atol=1e-14)


@pytest.mark.parametrize("A", [pyramid_axes(), four_wheel_axes(), pyramid_axes(5, 0.5)])
def test_distribution_meets_torque_and_null_space_motion_is_torque_free(A):
    rng = np.random.default_rng(0)
    wa = WheelArray(A, tau_max=0.2, h_max=20.0, k_null=0.5, T=0.1)
    n = A.shape[1]
    for _ in range(50):
        tau = rng.uniform(-0.05, 0.05, 3)
        h = rng.uniform(-10, 10, n)
        h_ref = rng.uniform(-2, 2, n)
        tw, s, res = wa.distribute(tau, h, h_ref)
        assert s == 1.0 and np.abs(res).max() == 0
        np.testing.assert_allclose(wa.body_torque(tw), tau, atol=1e-14)
        # the null-space part alone gives zero body torque
        tw0, _, _ = wa.distribute(np.zeros(3), h, h_ref)
        assert np.abs(wa.body_torque(tw0)).max() < 1e-14
        assert np.abs(tw0).max() > 0
    # null-space management drives the null-space component of h towards h_ref, momentum total unchanged
    h = np.r_[8.0, -3.0, 5.0, 1.0, 0.0][:n]
    h_ref = np.zeros(n)
    N = wa.null
    e0 = np.linalg.norm(N.T @ (h - h_ref))
    hb0 = A @ h
    for _ in range(400):
        tw, _, _ = wa.distribute(np.zeros(3), h, h_ref)
        h = h + wa.T * tw
    assert np.linalg.norm(N.T @ (h - h_ref)) < 1e-3 * e0
    np.testing.assert_allclose(A @ h, hb0, atol=1e-12)


def test_distribution_consistent_with_rigid_body_model():
    wa = WheelArray(pyramid_axes(), tau_max=0.2, h_max=20.0)
    tau = np.array([0.01, -0.02, 0.005])
    tw, _, _ = wa.distribute(tau, np.zeros(4))
    m = rigid_body_model(n_wheels=4)
    x = np.r_[1, 0, 0, 0, 0, 0, 0, np.zeros(4)]
    u = np.r_[np.zeros(3), tw]
    xd = m.f(0, x, u, np.zeros(m.nw), m.p()).full().ravel()
    # same angular acceleration as applying tau_B directly as an external torque
    xd2 = m.f(0, x, np.r_[tau, np.zeros(4)], np.zeros(m.nw), m.p()).full().ravel()
    np.testing.assert_allclose(xd[4:7], xd2[4:7], atol=1e-15)
    np.testing.assert_allclose(xd[7:], tw, atol=1e-15)


def test_torque_and_momentum_saturation():
    wa = WheelArray(pyramid_axes(), tau_max=0.1, h_max=10.0, T=0.1)
    tau = np.array([0.5, 0.0, 0.0])  # needs |tau_w| = 0.5 * 0.433 > 0.1 on every wheel
    tw, s, res = wa.distribute(tau, np.zeros(4))
    assert 0 < s < 1 and np.abs(tw).max() == pytest.approx(0.1, rel=1e-12)
    np.testing.assert_allclose(wa.body_torque(tw), s * tau, atol=1e-15)
    np.testing.assert_allclose(res, (1 - s) * tau, atol=1e-15)
    # wheel 0 at +h_max: no further positive torque on it
    h = np.array([10.0, 0, 0, 0])
    tw0 = wa.distribute(-np.array([0.01, 0.01, 0.01]), np.zeros(4))[0]
    assert tw0[0] > 0
    tw, s, _ = wa.distribute(-np.array([0.01, 0.01, 0.01]), h)
    assert s == 0.0 and tw[0] <= 1e-15
    with pytest.raises(DesignError, match="rank 2"):
        WheelArray(np.array([[1, 0, 1 / np.sqrt(2)], [0, 1, 1 / np.sqrt(2)], [0, 0, 0]]), 0.1, 1.0)
    with pytest.raises(InputError, match="unit columns"):
        WheelArray(2 * np.eye(3), 0.1, 1.0)


def test_distribution_codegen_round_trip():
    from emcraft.symbolic import round_trip

    assert round_trip(WheelArray(pyramid_axes(), 0.1, 10.0, k_null=0.2).function(), n_samples=5, scale=0.05) <= 1e-12


def test_friction_and_imbalance():
    assert wheel_friction(100.0, 1e-3, 1e-5, 0.1) == pytest.approx(-(1e-3 + 1e-3), rel=1e-9)
    assert wheel_friction(-100.0, 1e-3, 1e-5, 0.1) == pytest.approx(2e-3, rel=1e-9)
    assert wheel_friction(0.0, 1e-3, 1e-5) == 0.0
    with pytest.raises(InputError, match=">= 0"):
        wheel_friction(1.0, -1e-3, 0.0)
    axis = np.array([0, 0, 1.0])
    Om = 2 * np.pi * 50
    th = np.linspace(0, 2 * np.pi, 9)
    Fs, taus = [], []
    for t in th:
        F, tau = imbalance_disturbance(axis, Om, t, 1e-6, 1e-7, np.array([0.0, 0.0, 0.5]))
        Fs.append(F)
        taus.append(tau)
    Fs = np.array(Fs)
    np.testing.assert_allclose(np.linalg.norm(Fs, axis=1), 1e-6 * Om**2, rtol=1e-12)
    np.testing.assert_allclose(Fs @ axis, 0, atol=1e-18)
    np.testing.assert_allclose(Fs[0], Fs[-1], atol=1e-15)  # harmonic at the wheel speed
    # dynamic part orthogonal to the axis with magnitude U_d Omega^2 (r_w along the axis adds r x F, also radial)
    taus = np.array(taus)
    np.testing.assert_allclose(taus @ axis, 0, atol=1e-15)


def test_cmg_singularity_and_steering():
    f = cmg_functions()
    d0 = np.zeros(4)
    assert float(f["singularity"](d0)) > 0.1
    # saturation singularity: all momenta pushed along +x (rank-2 Jacobian)
    dsat = np.array([-np.pi / 2, np.pi, np.pi / 2, 0.0])
    h = cmg_pyramid_momentum(dsat)
    beta = np.deg2rad(54.73)
    np.testing.assert_allclose(h, [2 + 2 * np.cos(beta), 0, 0], atol=1e-12)
    assert float(f["singularity"](dsat)) < 1e-7
    # Jacobian vs central differences
    rng = np.random.default_rng(1)
    d = rng.uniform(-1, 1, 4)
    Jn = np.stack(
        [(cmg_pyramid_momentum(d + 1e-6 * e) - cmg_pyramid_momentum(d - 1e-6 * e)) / 2e-6 for e in np.eye(4)], 1
    )
    np.testing.assert_allclose(f["jacobian"](d).full(), Jn, atol=1e-9)
    # steering: away from singularities the body torque -A ddelta approaches tau
    tau = np.array([0.1, -0.2, 0.05])
    dd = f["steering"](d0, tau).full().ravel()
    A = f["jacobian"](d0).full()
    np.testing.assert_allclose(-A @ dd, tau, rtol=1e-2)
    # at the singularity the steering stays finite
    assert np.all(np.isfinite(f["steering"](dsat, tau).full()))
    assert isinstance(cmg_pyramid_momentum(ca.SX.sym("d", 4)), ca.SX)


def test_magnetic_torquer_projection_and_saturation():
    rng = np.random.default_rng(2)
    b = rng.standard_normal((100, 3)) * 3e-5
    tau = rng.standard_normal((100, 3)) * 1e-3
    m, t, s = magnetorquer_command(tau, b, 400.0)
    np.testing.assert_allclose(magnetic_torque(m, b), t, atol=1e-18)
    bh = b / np.linalg.norm(b, axis=1, keepdims=True)
    proj = tau - np.sum(tau * bh, axis=1, keepdims=True) * bh
    np.testing.assert_allclose(t, s[:, None] * proj, atol=1e-15)
    np.testing.assert_allclose(np.sum(t * b, axis=1), 0, atol=1e-20)
    assert np.abs(m).max() <= 400.0 * (1 + 1e-12)
    # a large demand saturates one torquer axis, keeping the dipole direction
    m1, t1, s1 = magnetorquer_command([1.0, 0, 0], [0, 0, 3e-5], 400.0)
    assert s1 < 1 and np.abs(m1).max() == pytest.approx(400.0)
    with pytest.raises(InputError, match="zero magnetic field"):
        magnetorquer_command([1e-3, 0, 0], [0, 0, 0], 400.0)
    with pytest.raises(InputError, match="m_max"):
        magnetorquer_command([1e-3, 0, 0], [0, 0, 1e-5], -1.0)
