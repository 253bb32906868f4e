"""Attitude/orbit sensors: noise statistics per axis, frames, fusion, Model vs numpy, bad input (Sec 8.6-8.10)."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import InputError, NonFiniteError, QuaternionError, ShapeError, round_trip
from emcraft.symbolic.attitude import (
    dcm_from_quat,
    quat_compose,
    quat_conj,
    quat_error,
    quat_normalize,
    rotvec_from_quat,
)
from emcraft.symbolic.sensors import (
    ARCSEC,
    GnssReceiver,
    HorizonSensor,
    Magnetometer,
    StarTracker,
    SunSensor,
    fuse_star_trackers,
)

RNG = np.random.default_rng(42)
Q_TRUE = quat_normalize(RNG.standard_normal((20_000, 4)))


def test_star_tracker_noise_statistics_per_axis():
    st = StarTracker(q_SB=quat_normalize([1.0, 0.3, 0.2, 0.1]))
    qm = st.measure(Q_TRUE, seed=1)
    assert np.allclose(np.linalg.norm(qm, axis=1), 1.0, atol=1e-12)
    e = st.error_S(qm, Q_TRUE) / ARCSEC
    n = e.shape[0]
    # 1 sigma 2 / 2 / 15 arcsec; the sample std of n normals has relative error 1/sqrt(2n) = 0.5 %
    assert np.allclose(e.std(axis=0), [2.0, 2.0, 15.0], rtol=4 / np.sqrt(2 * n))
    assert np.all(np.abs(e.mean(axis=0)) <= 4 * np.array([2.0, 2.0, 15.0]) / np.sqrt(n))
    assert abs(np.corrcoef(e.T)[0, 2]) < 4 / np.sqrt(n)
    # the raw head output is q_SN = q_SB * q_BN plus the same error
    qs = st.measure(Q_TRUE[:10], seed=1, frame="S")
    assert np.allclose(quat_compose(quat_conj(st.q_SB), qs), qm[:10], atol=1e-15)


def test_star_tracker_bias_and_model_codegen_ready():
    st = StarTracker(sigma_cross=0.0, sigma_boresight=0.0, bias_S=np.array([0.0, 0.0, 10 * ARCSEC]))
    qm = st.measure(Q_TRUE[:5], seed=0)
    assert np.allclose(st.error_S(qm, Q_TRUE[:5]), [0, 0, 10 * ARCSEC], atol=1e-15)
    m = st.model()
    assert m.outputs == ("q_BN_meas_0", "q_BN_meas_1", "q_BN_meas_2", "q_BN_meas_3") and m.nw == 3
    # generated C of the output map equals the VM (the onboard simulator may compile it)
    assert round_trip(m.h, n_samples=5) <= 1e-12


def test_two_heads_fused_covariance():
    a = StarTracker()
    b = StarTracker(q_SB=quat_normalize([1.0, 1.0, 0.0, 0.0]))  # boresight rotated 90 deg about x_B
    qa, qb = a.measure(Q_TRUE, seed=2), b.measure(Q_TRUE, seed=3)
    qf, P = fuse_star_trackers(np.stack([qa, qb], axis=1), [a, b])
    d = rotvec_from_quat(quat_error(qf, Q_TRUE))
    # hand value: x_B is cross-boresight for both (2/sqrt(2)); y_B and z_B have one cross and one about
    s_yz = 1 / np.sqrt(1 / 2.0**2 + 1 / 15.0**2)
    assert np.allclose(np.sqrt(np.diag(P)) / ARCSEC, [2 / np.sqrt(2), s_yz, s_yz], rtol=1e-12)
    n = d.shape[0]
    assert np.allclose(d.std(axis=0) / ARCSEC, np.sqrt(np.diag(P)) / ARCSEC, rtol=4 / np.sqrt(2 * n))
    # the fused about-boresight error is far below a single head's 15 arcsec
    assert d[:, 2].std() / ARCSEC < 5.0


def test_magnetometer_statistics_and_frame():
    m = Magnetometer(sigma=50e-9, bias_B=np.array([1e-7, 0.0, -2e-7]))
    b_N = np.tile([2e-5, -1e-5, 3e-5], (Q_TRUE.shape[0], 1))
    y = m.measure(Q_TRUE, b_N, seed=4)
    b_B = np.einsum("nij,nj->ni", dcm_from_quat(Q_TRUE), b_N)
    e = y - b_B
    assert np.allclose(e.mean(axis=0), [1e-7, 0.0, -2e-7], atol=4 * 50e-9 / np.sqrt(e.shape[0]))
    assert np.allclose(e.std(axis=0), 50e-9, rtol=0.03)


def test_sun_sensors():
    s = SunSensor()
    s_B = quat_normalize(RNG.standard_normal((2000, 4)))[:, 1:]
    s_B = s_B / np.linalg.norm(s_B, axis=1, keepdims=True)
    I = s.measure_coarse(s_B, seed=5)
    assert I.shape == (2000, 6)
    s_hat = s.coarse_direction(I)
    err = np.degrees(np.arccos(np.clip(np.sum(s_hat * s_B, axis=1), -1, 1)))
    assert np.median(err) < 1.5  # 1 % detector noise -> ~0.6 deg typical
    # fine sensor: angles of a direction 10 deg off boresight about y
    a = np.radians(10.0)
    y = s.measure_fine(np.tile([np.sin(a), 0.0, np.cos(a)], (5000, 1)), seed=6)
    assert y[:, 0].mean() == pytest.approx(a, abs=4 * s.sigma_fine / np.sqrt(5000))
    assert y[:, 0].std() == pytest.approx(s.sigma_fine, rel=0.05)
    assert np.all(y[:, 2] == 1.0)
    out = s.measure_fine([[1.0, 0.0, 0.0]], seed=0)
    assert out[0, 2] == 0.0  # outside the 60 deg field of view


def test_horizon_sensor_roll_pitch():
    h = HorizonSensor(sigma=0.0)
    r_N = np.array([[0.0, 0.0, 7e6]])  # nadir along -z_N
    # B = N rotated so that z_B points to nadir: 180 deg about x; then a 2 deg roll
    q_base = np.array([0.0, 1.0, 0.0, 0.0])
    roll = np.radians(2.0)
    q_roll = np.array([np.cos(roll / 2), np.sin(roll / 2), 0, 0])
    y = h.measure(quat_compose(q_roll, q_base), r_N)
    assert np.allclose(y[0], [roll, 0.0], atol=1e-12)
    pitch = np.radians(-3.0)
    q_pitch = np.array([np.cos(pitch / 2), 0, np.sin(pitch / 2), 0])
    y = h.measure(quat_compose(q_pitch, q_base), r_N)
    assert np.allclose(y[0], [0.0, pitch], atol=1e-12)


def test_gnss_errors_statistics_and_correlation():
    g = GnssReceiver(sigma_r=2.0, sigma_v=0.05, sigma_gm=3.0, tau_gm=50.0, T=1.0)
    n = 100_000
    y = g.measure(np.zeros((n, 3)), np.zeros((n, 3)), seed=7)
    assert np.allclose(y[:, :3].std(axis=0), np.sqrt(4 + 9), rtol=0.05)
    assert np.allclose(y[:, 3:].std(axis=0), 0.05, rtol=0.02)
    e = y[:, 0]
    lag = 25
    rho = np.corrcoef(e[:-lag], e[lag:])[0, 1]
    assert rho == pytest.approx(9 * np.exp(-lag / 50.0) / 13, abs=0.06)


@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (lambda: StarTracker(sigma_cross=-1.0), InputError, "sigma_cross.*>= 0"),
        (lambda: StarTracker(q_SB=[1.0, 1.0, 0, 0]), QuaternionError, "q_SB.*unit"),
        (lambda: StarTracker().measure([[1.0, 0, 0, np.nan]]), QuaternionError, "q_BN"),
        (lambda: StarTracker().measure(np.ones((3, 3))), QuaternionError, "q_BN"),
        (lambda: StarTracker().model(frame="N"), InputError, "frame"),
        (lambda: fuse_star_trackers(np.ones((2, 4)) / 2, [StarTracker()]), ShapeError, "1 heads"),
        (lambda: Magnetometer(sigma=np.inf), NonFiniteError, "sigma"),
        (lambda: Magnetometer(bias_B=np.zeros(2)), ShapeError, "bias_B"),
        (lambda: SunSensor(normals_B=np.ones((3, 3))), InputError, "unit"),
        (lambda: SunSensor().measure_coarse([[2.0, 0, 0]]), InputError, "unit"),
        (lambda: SunSensor().coarse_direction(np.zeros((1, 6))), InputError, "not observable"),
        (lambda: HorizonSensor(bias=np.zeros(3)), ShapeError, "roll, pitch"),
        (lambda: GnssReceiver(sigma_r=-2.0), InputError, "sigma_r"),
        (lambda: GnssReceiver().measure(np.zeros((3, 3)), np.zeros((2, 3))), ShapeError, "equal shapes"),
    ],
)
def test_bad_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_star_tracker_model_jacobian_and_simulator_sensor():
    from emcraft.sim.closed_loop import Sensor

    m = StarTracker(q_SB=quat_normalize([1.0, 0.2, -0.1, 0.3])).model()
    assert Sensor(model=m, period=m.T).model is m
    q0 = quat_normalize([0.9, 0.1, -0.3, 0.2])
    w0 = np.array([0.3, -1.0, 0.5])
    ws = ca.SX.sym("w", 3)
    J = np.asarray(ca.Function("J", [ws], [ca.jacobian(m.h(0, [], q0, ws, m.p()), ws)])(w0))
    h = 1e-3
    Jn = np.column_stack(
        [
            (np.asarray(m.h(0, [], q0, w0 + h * e, m.p())) - np.asarray(m.h(0, [], q0, w0 - h * e, m.p()))).ravel()
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    assert np.allclose(J, Jn, rtol=1e-6, atol=1e-12)


def test_goce_heads_geometry_and_three_head_fusion():
    from emcraft.symbolic.sensors import goce_star_trackers, mounting_from_boresight

    heads = goce_star_trackers()
    bores = np.array([np.asarray(dcm_from_quat(h.q_SB))[2] for h in heads])  # z_S in B
    assert np.allclose(bores[:, 2], -np.cos(np.radians(40.0)), atol=1e-12)
    assert np.allclose(
        np.degrees(np.arccos(bores[0] @ bores[1])),
        2 * np.degrees(np.arcsin(np.sin(np.radians(40)) * np.sin(np.radians(60)))),
        atol=1e-9,
    )
    q = Q_TRUE[:4000]
    meas = np.stack([h.measure(q, seed=10 + k) for k, h in enumerate(heads)], axis=1)
    qf, P = fuse_star_trackers(meas, heads)
    d = rotvec_from_quat(quat_error(qf, q))
    assert np.allclose(d.std(axis=0), np.sqrt(np.diag(P)), rtol=0.06)
    assert np.all(np.sqrt(np.diag(P)) / ARCSEC < 5.0)  # every body axis well below 15 arcsec
    with pytest.raises(InputError, match="parallel to the boresight"):
        mounting_from_boresight([0, 0, 1.0], [0, 0, 2.0])
