"""Orbital quaternion predictor corrected by time-tagged fixes slower than its step: multi-rate gains with the
eigenvalues of the fix-period design, open-loop between fixes, and no lag of the held fix."""

import numpy as np
import pytest

from emcraft.symbolic import ModelError
from emcraft.symbolic.attitude import quat_compose, quat_from_rotvec, small_angle_error
from emcraft.symbolic.frames import quat_ON_from_rv
from emcraft.symbolic.orbital_quaternion import multirate_gains, orbital_quaternion_predictor

L_FIX = np.array([5.96902604e-02, 1.12513490e-03, 6.69735576e-06])  # 3 poles around 3 mHz at 1 s


def _A(T):
    return np.array([[1.0, T, 0.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])


def test_multirate_gains_keep_the_fix_period_eigenvalues():
    C = np.array([1.0, 0.0, 0.0])
    want = np.sort(np.linalg.eigvals(_A(1.0) - np.outer(L_FIX, C)).real)
    for T, k in ((0.1, 10), (0.25, 4), (0.5, 2)):
        Lp = multirate_gains(L_FIX, T, 1.0)
        cycle = np.linalg.matrix_power(_A(T), k) - np.linalg.matrix_power(_A(T), k - 1) @ np.outer(Lp, C)
        got = np.linalg.eigvals(cycle)
        np.testing.assert_allclose(np.sort(got.real), want, rtol=0, atol=1e-10)
        assert np.max(np.abs(got.imag)) < 1e-8
        assert 0.95 < Lp[0] / L_FIX[0] < 1.0  # l0 slightly lowered: the rate gain acts k - 1 ticks longer
    np.testing.assert_allclose(multirate_gains(L_FIX, 1.0, 1.0), L_FIX, rtol=1e-9)
    with pytest.raises(
        ModelError, match=r"fix_period: period 1.05 s is not an integer multiple of the predictor period"
    ):
        multirate_gains(L_FIX, 0.1, 1.05)
    with pytest.raises(ModelError, match="gains"):
        multirate_gains([1.0, 2.0], 0.1, 1.0)
    with pytest.raises(ModelError, match="fix_period: period 1.05 s"):
        orbital_quaternion_predictor(L_FIX, 0.1, [1, 0, 0, 0], [0, 0, 0], fix_period=1.05)


def test_correction_on_new_fixes_only():
    n, T = 1.17e-3, 0.1
    p = orbital_quaternion_predictor(L_FIX, T, [1.0, 0, 0, 0], [0.0, -n, 0.0], fix_period=1.0)
    assert p.measurements[-1] == "q_ON_fix_age" and p.diagnostics[-1] == "fix_new"
    z = p.z0.copy()
    q_m = np.asarray(quat_from_rotvec(np.array([1e-4, -2e-4, 3e-4]))).ravel()
    # held fix (age 0.3 s): open loop, e_m = 0, the prediction rotated by T omega
    zn, _, out = (np.asarray(v).ravel() for v in p.step(0.0, z, np.r_[q_m, 0.3], []))
    assert out[-1] == 0.0 and np.all(out[7:10] == 0.0)
    q_ol = np.asarray(quat_compose(quat_from_rotvec(T * z[4:7]), z[:4])).ravel()
    np.testing.assert_allclose(zn[:4], q_ol, atol=1e-15)
    np.testing.assert_array_equal(zn[4:], z[4:])
    # new fix (age 0): the single-rate step with the multi-rate gains
    ref = orbital_quaternion_predictor(multirate_gains(L_FIX, T, 1.0), T, [1.0, 0, 0, 0], [0.0, -n, 0.0])
    zn, _, out = (np.asarray(v).ravel() for v in p.step(0.0, z, np.r_[q_m, 0.0], []))
    zr, _, outr = (np.asarray(v).ravel() for v in ref.step(0.0, z, q_m, []))
    np.testing.assert_allclose(zn, zr, rtol=0, atol=1e-15)
    assert out[-1] == 1.0 and np.allclose(out[:-1], outr, atol=1e-15)


def _frame_error(use_age, n_s=600.0, T=0.1, k=10):
    """Circular 255 km orbit (analytic), noise-free fixes every k T held; predicted vs true q_ON [rad]."""
    mu, a, inc = 3.986004418e14, 6378137.0 + 255e3, np.radians(96.7)
    n = np.sqrt(mu / a**3)
    t = np.arange(int(round(n_s / T))) * T
    c, s = np.cos(n * t), np.sin(n * t)
    r = a * np.column_stack([c, s * np.cos(inc), s * np.sin(inc)])
    v = a * n * np.column_stack([-s, c * np.cos(inc), c * np.sin(inc)])
    q_true = quat_ON_from_rv(r, v)
    if use_age:
        predictor = orbital_quaternion_predictor(L_FIX, T, q_true[0], [0.0, -n, 0.0], fix_period=k * T)
    else:  # the single-rate design at T reading the held fix as if it were current
        predictor = orbital_quaternion_predictor(L_FIX / k, T, q_true[0], [0.0, -n, 0.0])
    z = predictor.z0.copy()
    err = np.empty((t.size, 3))
    for i in range(t.size):
        j = (i // k) * k  # the held fix was taken at tick j
        y = np.r_[q_true[j], (i - j) * T] if use_age else q_true[j]
        err[i] = small_angle_error(z[:4] / np.linalg.norm(z[:4]), q_true[i])
        z = np.asarray(predictor.step(t[i], z, y, [])[0]).ravel()
    return err, n


def test_time_tagged_fixes_remove_the_hold_lag():
    """Noise-free 1 Hz fixes of a frame at constant rate, read every 0.1 s: with the age the prediction
    tracks the orbital frame exactly; read as current, the held fixes lag it by n * 0.45 s on average."""
    err, n = _frame_error(True)
    assert np.max(np.abs(err)) < 1e-12  # [rad]
    err_h, _ = _frame_error(False)
    pitch = np.mean(err_h[-2000:, 1])  # the last 200 s (poles 2-4.5 mHz: settled)
    assert abs(abs(pitch) - n * 0.45) < 0.01 * n * 0.45  # 0.53 mrad: the mean lag of a held fix
