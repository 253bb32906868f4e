"""Euler angles, all 12 sequences (Sec 2.6): round trips away from and at gimbal lock, SciPy agreement,
the textbook 321 matrix, Jacobians, CasADi == numpy, invalid sequences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emcraft.symbolic import (
    EULER_SEQUENCES,
    GIMBAL_LOCK_TOL,
    InputError,
    NonFiniteError,
    OrthogonalityError,
    QuaternionError,
    dcm_from_euler,
    dcm_from_quat,
    elementary_dcm,
    euler_from_dcm,
    euler_from_quat,
    is_gimbal_lock,
    quat_from_euler,
)
from emcraft.symbolic.rotation_interop import to_scipy

from ._rot import casadi_eval, jacobian_fd_check, quaternions

SET = settings(max_examples=40, deadline=None)
ang = st.floats(-np.pi + 1e-9, np.pi, allow_nan=False)
TAIT_BRYAN = [s for s in EULER_SEQUENCES if s[0] != s[2]]
PROPER = [s for s in EULER_SEQUENCES if s[0] == s[2]]


def wrap(d):
    """Angle differences modulo 2 pi, in (-pi, pi]."""
    return np.angle(np.exp(1j * np.asarray(d)))


def lock_values(seq):
    return (np.pi / 2, -np.pi / 2) if seq in TAIT_BRYAN else (0.0, np.pi)


def middle_range(seq, x):
    """Map a free angle into the open range of the middle angle, away from lock by > 1e-6 rad."""
    if seq in TAIT_BRYAN:
        return np.clip(x / 2, -np.pi / 2 + 1e-6, np.pi / 2 - 1e-6)
    return np.clip(abs(x), 1e-6, np.pi - 1e-6)


def test_there_are_twelve_sequences():
    assert len(set(EULER_SEQUENCES)) == 12
    assert all(s[0] != s[1] and s[1] != s[2] for s in EULER_SEQUENCES)


def test_elementary_rotations_are_passive():
    a = 0.3
    c, s = np.cos(a), np.sin(a)
    assert np.allclose(elementary_dcm(a, 1), [[1, 0, 0], [0, c, s], [0, -s, c]], atol=0)
    assert np.allclose(elementary_dcm(a, 2), [[c, 0, -s], [0, 1, 0], [s, 0, c]], atol=0)
    assert np.allclose(elementary_dcm(a, 3), [[c, s, 0], [-s, c, 0], [0, 0, 1]], atol=0)
    # a frame turned by +90 deg about z sees the old x axis along its -y axis
    assert np.allclose(elementary_dcm(np.pi / 2, 3) @ [1, 0, 0], [0, -1, 0], atol=1e-16)


def test_321_is_yaw_pitch_roll_textbook_matrix():
    """dcm = R1(phi) R2(theta) R3(psi) written out (e.g. Markley & Crassidis 2014, eq. 2.101 form)."""
    psi, th, phi = 0.4, -0.7, 1.9
    cps, sps, cth, sth, cph, sph = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th), np.cos(phi), np.sin(phi)
    ref = np.array(
        [
            [cth * cps, cth * sps, -sth],
            [sph * sth * cps - cph * sps, sph * sth * sps + cph * cps, sph * cth],
            [cph * sth * cps + sph * sps, cph * sth * sps - sph * cps, cph * cth],
        ]
    )
    assert np.allclose(dcm_from_euler([psi, th, phi], "321"), ref, atol=1e-15)
    assert np.allclose(dcm_from_euler([psi, th, phi]), ref, atol=1e-15)  # default seq
    assert np.allclose(euler_from_dcm(ref), [psi, th, phi], atol=1e-14)


@pytest.mark.parametrize("seq", EULER_SEQUENCES)
@SET
@given(a0=ang, x=ang, a2=ang)
def test_round_trip_away_from_lock(seq, a0, x, a2):
    a = np.array([a0, middle_range(seq, x), a2])
    M = dcm_from_euler(a, seq)
    assert np.allclose(dcm_from_quat(quat_from_euler(a, seq)), M, atol=1e-15 * 4)
    b = euler_from_dcm(M, seq)
    assert np.abs(wrap(b - a)).max() <= 1e-9  # 1e-6 rad from lock: the angles themselves are well conditioned
    assert np.allclose(dcm_from_euler(b, seq), M, atol=1e-14)
    assert np.abs(wrap(euler_from_quat(quat_from_euler(a, seq), seq) - b)).max() <= 1e-9


@pytest.mark.parametrize("seq", EULER_SEQUENCES)
@SET
@given(q=quaternions())
def test_round_trip_from_any_attitude_and_ranges(seq, q):
    a = euler_from_quat(q, seq)
    assert np.all(np.abs(a[[0, 2]]) <= np.pi)
    if seq in TAIT_BRYAN:
        assert -np.pi / 2 <= a[1] <= np.pi / 2
    else:
        assert 0 <= a[1] <= np.pi
    # machine precision, except within GIMBAL_LOCK_TOL of the lock where a2 := 0 costs up to that distance
    assert np.abs(dcm_from_euler(a, seq) - dcm_from_quat(q)).max() <= 1e-14 + 2 * GIMBAL_LOCK_TOL
    assert np.abs(wrap(euler_from_quat(-q, seq) - a)).max() <= 1e-12


@pytest.mark.parametrize("seq", EULER_SEQUENCES)
@pytest.mark.parametrize("which", [0, 1])
@pytest.mark.parametrize("offset", [0.0, 1e-14, 1e-11, 1e-8, 1e-4])
def test_round_trip_at_and_near_gimbal_lock(seq, which, offset):
    """At lock (|offset| < GIMBAL_LOCK_TOL) a2 = 0 and a0 carries the whole rotation about the common axis;
    just off lock the regular formula holds. Either way the DCM round trip is at machine precision."""
    rng = np.random.default_rng(hash((seq, which)) % 2**32)
    mid = lock_values(seq)[which]
    inward = -1.0 if mid > 0 else 1.0
    a = np.column_stack([rng.uniform(-3, 3, 50), np.full(50, mid + inward * offset), rng.uniform(-3, 3, 50)])
    M = dcm_from_euler(a, seq)
    b = euler_from_dcm(M, seq)
    locked = offset < GIMBAL_LOCK_TOL
    assert np.abs(dcm_from_euler(b, seq) - M).max() <= (2 * GIMBAL_LOCK_TOL if locked else 1e-14)
    assert np.abs(b[:, 1] - a[:, 1]).max() <= 1e-12
    if locked:
        assert np.all(b[:, 2] == 0.0)
        assert np.all(is_gimbal_lock(b, seq))
    else:
        assert not np.any(is_gimbal_lock(b, seq))


@pytest.mark.parametrize("seq", EULER_SEQUENCES)
def test_scipy_agreement(seq):
    """SciPy's intrinsic upper-case sequence with the same angles is the active image dcm_BN^T."""
    rng = np.random.default_rng(int(seq))
    a = np.column_stack([rng.uniform(-3, 3, 100), rng.uniform(-3, 3, 100), rng.uniform(-3, 3, 100)])
    a[:, 1] = [middle_range(seq, x) for x in a[:, 1]]
    axes = "".join("XYZ"[int(c) - 1] for c in seq)
    q = quat_from_euler(a, seq)
    r = to_scipy(q)
    assert np.allclose(r.as_matrix(), np.transpose(dcm_from_euler(a, seq), (0, 2, 1)), atol=1e-15 * 8)
    assert np.abs(wrap(r.as_euler(axes) - a)).max() <= 1e-9
    assert np.abs(wrap(euler_from_dcm(np.transpose(r.as_matrix(), (0, 2, 1)), seq) - a)).max() <= 1e-9


@pytest.mark.parametrize("seq", ["321", "313", "132"])
def test_casadi_equals_numpy(seq):
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (4, 3))
    M = dcm_from_euler(a, seq)
    for kind in ("SX", "MX", "DM"):
        assert np.allclose(casadi_eval(dcm_from_euler, [a[1]], kind, seq=seq)[0], M[1], atol=1e-15)
        got = casadi_eval(euler_from_dcm, [M[1]], kind, seq=seq)[0].ravel()
        assert np.allclose(got, euler_from_dcm(M, seq)[1], atol=1e-15 * 8)
    assert dcm_from_euler(a[:1], seq).shape == (1, 3, 3)
    assert euler_from_dcm(M[:1], seq).shape == (1, 3)


@pytest.mark.parametrize("seq", ["321", "123", "313"])
def test_jacobians(seq):
    a = np.array([0.3, 0.5, -0.8])
    assert jacobian_fd_check(lambda x: dcm_from_euler(x, seq), a) <= 1e-8
    M = dcm_from_euler(a, seq)
    # the exact inverse Jacobian: d(angles)/d(angles) through the DCM is the identity
    x = ca.SX.sym("a", 3)
    J = ca.Function("J", [x], [ca.jacobian(euler_from_dcm(dcm_from_euler(x, seq), seq), x)])(a)
    assert np.allclose(np.asarray(J), np.eye(3), atol=1e-12)
    assert jacobian_fd_check(lambda m: euler_from_dcm(m, seq), M) <= 1e-7


@pytest.mark.parametrize("bad", ["322", "12", "1234", "xyz", "ZYX", "000", "111", 321, None])
def test_invalid_sequences_rejected(bad):
    with pytest.raises(InputError, match=r"seq: expected one of the 12 Euler sequences .* got"):
        dcm_from_euler([0.1, 0.2, 0.3], bad)
    with pytest.raises(InputError, match=r"seq: expected one of the 12 Euler sequences"):
        euler_from_dcm(np.eye(3), bad)
    with pytest.raises(InputError, match=r"seq: expected one of the 12 Euler sequences"):
        euler_from_quat(ca.SX.sym("q", 4), bad)


def test_bad_numeric_input_rejected():
    with pytest.raises(NonFiniteError, match=r"angles: contains non-finite"):
        dcm_from_euler([0.1, np.nan, 0.3])
    with pytest.raises(OrthogonalityError, match=r"dcm_BN: not an orthogonal matrix"):
        euler_from_dcm(2 * np.eye(3))
    with pytest.raises(QuaternionError, match=r"q_BN: not a unit quaternion"):
        euler_from_quat([1.0, 1.0, 0, 0])
    with pytest.raises(InputError, match=r"axis: expected 1, 2 or 3"):
        elementary_dcm(0.1, 4)


def test_codegen_round_trip_of_the_branch_free_conversions():
    """euler_from_quat (if_else on the lock, atan2, wraps) through gcc -Wall -Werror equals the VM."""
    from emcraft.symbolic import round_trip

    q = ca.SX.sym("q_BN", 4)
    f = ca.Function("euler_of_q", [q], [euler_from_quat(q, "321"), euler_from_quat(q, "313")])
    assert round_trip(f, n_samples=20) <= 1e-14


@pytest.mark.parametrize("seq", EULER_SEQUENCES)
def test_euler_kinematics_match_the_dcm_kinematics(seq):
    """d dcm_BN/dt = -skew(omega_BN_B) dcm_BN with omega = W(angles) angles_dot; euler_rates inverts W."""
    from emcraft.symbolic import euler_rate_matrix, euler_rates, skew

    rng = np.random.default_rng(int(seq))
    a = np.array([0.4, middle_range(seq, 1.1), -2.0])
    ad = rng.normal(size=3)
    h = 1e-6
    Ddot = (dcm_from_euler(a + h * ad, seq) - dcm_from_euler(a - h * ad, seq)) / (2 * h)
    w = euler_rate_matrix(a, seq) @ ad
    assert np.abs(Ddot + skew(w) @ dcm_from_euler(a, seq)).max() <= 1e-9
    assert np.allclose(euler_rates(a, w, seq), ad, atol=1e-12)
    det = np.linalg.det(euler_rate_matrix(a, seq))
    assert abs(det) == pytest.approx(abs(np.cos(a[1])) if seq in TAIT_BRYAN else abs(np.sin(a[1])), abs=1e-14)
    lock = np.array([0.1, lock_values(seq)[0], 0.2])
    with pytest.raises(InputError, match=r"angles: at the gimbal lock of sequence"):
        euler_rates(lock, w, seq)
