"""Gyro quaternion predictor: small-error dynamics = A - L C of the embedded model, codegen, bad input."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic.attitude import quat_from_rotvec, rotvec_from_quat
from emcraft.symbolic.codegen import compile_function
from emcraft.symbolic.errors import InputError, QuaternionError, ShapeError
from emcraft.symbolic.quaternion_predictor import GyroQuaternionPredictor

T = 0.5
LT, LD = np.array([0.06, 0.07, 0.01]), np.array([1.7e-4, 2e-4, 2.2e-5])


def test_small_error_jacobian_is_the_linear_predictor():
    """Prediction error (phi, d) -> next, at rest with a perfect measurement: per axis [[1 - l0, T], [-l1, 1]]."""
    f = GyroQuaternionPredictor(LT, LD, T).step_function()
    x = ca.SX.sym("x", 6)
    qn, dn, _ = f(quat_from_rotvec(x[:3]), x[3:], ca.DM.zeros(3), ca.DM([1.0, 0, 0, 0]))
    J = np.asarray(ca.Function("j", [x], [ca.jacobian(ca.vertcat(rotvec_from_quat(qn), dn), x)])(np.zeros(6)))
    for k in range(3):
        blk = J[np.ix_([k, 3 + k], [k, 3 + k])]
        np.testing.assert_allclose(blk, [[1 - LT[k], T], [-LD[k], 1.0]], atol=1e-12)
        A_LC = np.array([[1.0, T], [0.0, 1.0]]) - np.outer([LT[k], LD[k]], [1.0, 0.0])
        np.testing.assert_allclose(np.sort(np.linalg.eigvals(blk)), np.sort(np.linalg.eigvals(A_LC)), atol=1e-12)
    assert np.abs(J[np.ix_([0, 3], [1, 2, 4, 5])]).max() < 1e-12  # axes decoupled at rest


def test_run_rejects_a_constant_bias():
    """Noise-free data with a gyro bias: the prediction converges to the truth and d_hat to -bias."""
    n = 20000
    bias = np.array([1e-5, -2e-5, 5e-6])
    q = np.tile([1.0, 0, 0, 0], (n, 1))
    q_hat, d_hat = GyroQuaternionPredictor(LT, LD, T).run(q[0], np.zeros(3), np.tile(bias, (n, 1)), q)
    np.testing.assert_allclose(d_hat[-1], -bias, atol=1e-10)
    assert np.abs(rotvec_from_quat(q_hat[-1])).max() < 1e-9


def test_codegen_round_trip():
    f = GyroQuaternionPredictor(LT, LD, T).step_function()
    c = compile_function(f)
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    args = [q, np.array([1e-6, 0, -2e-6]), np.array([1e-3, -1e-3, 2e-4]), q[[0, 2, 1, 3]] * [1, 1, -1, 1]]
    for a, b in zip(f(*args), c.function(*args)):
        np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-12, atol=1e-18)


def test_bad_input():
    with pytest.raises(ShapeError, match="L_theta"):
        GyroQuaternionPredictor(np.ones(2) * 0.1, LD, T)
    with pytest.raises(InputError, match="L_theta"):
        GyroQuaternionPredictor(np.full(3, 2.5), LD, T)
    p = GyroQuaternionPredictor(LT, LD, T)
    with pytest.raises(QuaternionError):
        p.run([1.0, 0.2, 0, 0], np.zeros(3), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(ShapeError, match="omega_meas"):
        p.run([1.0, 0, 0, 0], np.zeros(3), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (3, 1)))


# ---------------------------------------------------------------------- gyroless (torque-driven) predictor
def _tumble(J, w0, q0, tau, T, n):
    """Reference rigid-body attitude under a constant body torque (RK4 at T/20)."""
    from emcraft.symbolic.attitude import quat_kinematics_matrix

    Jinv = np.linalg.inv(J)

    def f(x):
        q, w = x[:4], x[4:]
        qd = 0.5 * np.asarray(quat_kinematics_matrix(q), dtype=float) @ w
        wd = Jinv @ (tau - np.cross(w, J @ w))
        return np.r_[qd, wd]

    x = np.r_[q0, w0]
    out = [x.copy()]
    h = T / 20
    for _ in range(n - 1):
        for _ in range(20):
            k1 = f(x)
            k2 = f(x + h / 2 * k1)
            k3 = f(x + h / 2 * k2)
            k4 = f(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            x[:4] /= np.linalg.norm(x[:4])
        out.append(x.copy())
    return np.array(out)


def test_torque_predictor_tracks_a_tumbling_body_from_a_large_error():
    import casadi as ca

    from emcraft.symbolic.attitude import quat_from_rotvec, small_angle_error
    from emcraft.symbolic.quaternion_predictor import TorqueQuaternionPredictor

    J = np.diag([174.0, 2713.0, 2797.0])
    T = 0.1
    # per-axis gains of a 3-pole double integrator + disturbance predictor at ~0.03 Hz (poles 0.98)
    p = 0.98
    K_theta, K_omega, K_d = 3 * (1 - p), 3 * (1 - p) ** 2 / T, (1 - p) ** 3 / T**2 * np.diag(J)
    pr = TorqueQuaternionPredictor(np.full(3, K_theta), np.full(3, K_omega), K_d, J, T)
    tau = np.array([1e-3, -2e-3, 1e-3])
    truth = _tumble(J, np.deg2rad([1.0, -2.0, 1.5]), np.array([0.5, 0.5, 0.5, 0.5]), tau, T, 3000)
    q, w, d = ca.SX.sym("q", 4), ca.SX.sym("w", 3), ca.SX.sym("d", 3)
    tq, qm = ca.SX.sym("tau", 3), ca.SX.sym("qm", 4)
    qn, wn, dn, em = pr.step(q, w, d, tq, qm)
    f = ca.Function("f", [q, w, d, tq, qm], [qn, wn, dn, em])
    qh = np.asarray(quat_from_rotvec(np.deg2rad([20.0, -10.0, 15.0])), dtype=float).reshape(4)
    qh = np.asarray(ca.DM(qh), dtype=float).reshape(4)
    from emcraft.symbolic.attitude import quat_compose

    qh = np.asarray(quat_compose(qh, truth[0, :4]), dtype=float).reshape(4)
    wh, dh = np.zeros(3), np.zeros(3)
    err = []
    for k in range(truth.shape[0]):
        # measurement of either sign: the predictor must not care
        qmk = truth[k, :4] * (-1 if k % 2 else 1)
        err.append(np.linalg.norm(np.asarray(small_angle_error(truth[k, :4], qh), dtype=float)))
        qh, wh, dh, _ = (np.asarray(v, dtype=float).reshape(-1) for v in f(qh, wh, dh, tau, qmk))
    err = np.array(err)
    assert err[0] > 0.4  # ~27 deg initial error
    # converged on a body tumbling at 2.7 deg/s (gyroscopic term in the model); the residual is the
    # one-step (Euler) discretisation of the embedded model against the continuous truth
    assert np.max(err[-500:]) < 3e-5  # rad
    # after the loop omega_hat is the prediction for t_n (one step past the data): the one-step model's
    # rate is the mean over [t_n, t_n+1)
    nxt = _tumble(J, truth[-1, 4:], truth[-1, :4], tau, T, 3)
    w_mean = 0.5 * (nxt[1, 4:] + nxt[2, 4:])
    assert np.linalg.norm(wh - w_mean) < 1e-5  # rad/s, at 2.7 deg/s (measured 3.5e-6)


def test_torque_predictor_small_error_dynamics_is_the_per_axis_model():
    """Linearised at the origin with zero rate, the step is A - G L C of each per-axis model."""
    import casadi as ca

    from emcraft.symbolic.quaternion_predictor import TorqueQuaternionPredictor

    J = np.diag([100.0, 200.0, 300.0])
    T = 0.5
    Kt, Kw, Kd = np.array([0.1, 0.2, 0.3]), np.array([0.01, 0.02, 0.03]), np.array([0.5, 0.6, 0.7])
    pr = TorqueQuaternionPredictor(Kt, Kw, Kd, J, T)
    th, w, d = ca.SX.sym("th", 3), ca.SX.sym("w", 3), ca.SX.sym("d", 3)
    q = ca.vertcat(ca.sqrt(1 - ca.sumsqr(th) / 4), th / 2)
    qn, wn, dn, _ = pr.step(q, w, d, ca.DM.zeros(3), ca.DM([1.0, 0, 0, 0]))
    x = ca.vertcat(th, w, d)
    xn = ca.vertcat(2 * qn[1:4], wn, dn)
    A = np.asarray(ca.Function("j", [x], [ca.jacobian(xn, x)])(np.zeros(9)))
    for i in range(3):
        idx = [i, 3 + i, 6 + i]
        Ai = A[np.ix_(idx, idx)]
        # e_m = -theta (measurement at the origin): rows theta, omega, d
        expect = np.array([[1 - Kt[i], T, 0.0], [-Kw[i], 1, T / J[i, i]], [-Kd[i], 0, 1]])
        np.testing.assert_allclose(Ai, expect, atol=1e-12)


def test_torque_predictor_rejects_bad_gains_and_inertia():
    from emcraft.symbolic.errors import InertiaError, InputError, ShapeError
    from emcraft.symbolic.quaternion_predictor import TorqueQuaternionPredictor

    J = np.diag([1.0, 2.0, 2.5])
    with pytest.raises(InputError, match="K_theta"):
        TorqueQuaternionPredictor(np.full(3, 2.5), np.ones(3), np.ones(3), J, 0.1)
    with pytest.raises(ShapeError, match="K_omega"):
        TorqueQuaternionPredictor(np.full(3, 0.1), np.ones(2), np.ones(3), J, 0.1)
    with pytest.raises(InertiaError):
        TorqueQuaternionPredictor(np.full(3, 0.1), np.ones(3), np.ones(3), np.diag([1.0, 1.0, 3.0]), 0.1)
    with pytest.raises(InputError, match="T"):
        TorqueQuaternionPredictor(np.full(3, 0.1), np.ones(3), np.ones(3), J, 0.0)
