"""Attitude representation (Ch 2): 3D algebra, quaternions, axis-angle, SLERP, error rotations.

Kinds of docs/DESIGN.md: 2 (hypothesis round trips and invariants), 3 (Jacobians vs central differences),
4 (codegen of the branch-free Shepperd), 5 (SciPy Rotation as an independent implementation), bad input.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emcraft.symbolic import (
    InputError,
    NonFiniteError,
    OrthogonalityError,
    QuaternionError,
    ShapeError,
    adjugate,
    axis_angle_from_quat,
    check_orthogonal,
    dcm_from_axis_angle,
    dcm_from_quat,
    dcm_from_small_angle,
    det3,
    great_circle_angle,
    great_circle_arc,
    orthogonality_error,
    proj_normal,
    proj_parallel,
    quat_compose,
    quat_conj,
    quat_error,
    quat_from_axis_angle,
    quat_from_dcm,
    quat_from_rotvec,
    quat_from_small_angle,
    quat_inv,
    quat_mul,
    quat_positive,
    quat_rotate,
    quat_slerp,
    rotvec_from_quat,
    round_trip,
    skew,
    small_angle_error,
    small_angle_error_dcm,
    triple_product,
    vector_triple_product,
    vee,
)
from emcraft.symbolic.rotation_interop import from_scipy, to_scipy

from ._rot import casadi_eval, jacobian_fd_check, quaternions, random_quats, vectors

SET = settings(max_examples=60, deadline=None)
EPS = 1e-12  # round-trip tolerance on unitless quaternion/DCM entries (machine precision x ~50)


def same_attitude(p, q, tol=EPS):
    return min(np.abs(p - q).max(), np.abs(p + q).max()) <= tol


# ---------------------------------------------------------------- 3D algebra


@SET
@given(vectors(), vectors())
def test_skew_vee_cross(a, b):
    assert np.allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)
    assert np.allclose(vee(skew(a)), a, atol=0)
    assert np.allclose(skew(a).T, -skew(a))


@SET
@given(vectors(), vectors(), vectors())
def test_triple_products(a, b, c):
    M = np.column_stack([a, b, c])
    assert triple_product(a, b, c) == pytest.approx(np.linalg.det(M), abs=1e-14)
    assert det3(M) == pytest.approx(np.linalg.det(M), abs=1e-14)
    assert np.allclose(vector_triple_product(a, b, c), np.cross(a, np.cross(b, c)), atol=1e-15)


@SET
@given(st.lists(st.floats(-2, 2), min_size=9, max_size=9))
def test_adjugate(m):
    M = np.reshape(m, (3, 3))
    A = adjugate(M)
    assert np.allclose(A @ M, np.linalg.det(M) * np.eye(3), atol=1e-12)
    assert np.allclose(M @ A, np.linalg.det(M) * np.eye(3), atol=1e-12)


@SET
@given(quaternions())
def test_adjugate_of_rotation_is_transpose(q):
    R = dcm_from_quat(q)
    assert np.allclose(adjugate(R), R.T, atol=1e-14)
    assert det3(R) == pytest.approx(1.0, abs=1e-14)
    assert orthogonality_error(R) <= 1e-15


@SET
@given(vectors(min_norm=0.1), vectors())
def test_projections(u, v):
    P, Q = proj_parallel(u), proj_normal(u)
    assert np.allclose(P @ P, P, atol=1e-14) and np.allclose(Q @ Q, Q, atol=1e-14)
    assert np.allclose(P + Q, np.eye(3), atol=1e-15)
    assert abs(np.dot(Q @ v, u)) <= 1e-14
    assert np.allclose(np.cross(P @ v, u), 0, atol=1e-14)
    e = u / np.linalg.norm(u)
    assert np.allclose(Q, -skew(e) @ skew(e), atol=1e-14)


def test_check_orthogonal_rejects():
    R = dcm_from_quat(random_quats(3, seed=4))
    assert check_orthogonal("R", R).shape == (3, 3, 3)
    bad = R.copy()
    bad[1] *= 1.01
    with pytest.raises(OrthogonalityError, match=r"R: not an orthogonal matrix .* batch index 1"):
        check_orthogonal("R", bad)
    with pytest.raises(OrthogonalityError, match=r"reflection"):
        check_orthogonal("R", -R[0])
    assert check_orthogonal("R", -R[0], proper=False).shape == (3, 3)
    with pytest.raises(ShapeError, match=r"R: expected shape \(3, 3\)"):
        check_orthogonal("R", np.eye(4))
    with pytest.raises(NonFiniteError, match=r"R: contains non-finite"):
        check_orthogonal("R", np.full((3, 3), np.nan))


def test_projection_of_zero_vector_rejected():
    with pytest.raises(InputError, match=r"u: expected a non-zero direction"):
        proj_parallel(np.zeros(3))


# ---------------------------------------------------------------- quaternions


@SET
@given(quaternions())
def test_q_and_minus_q_give_one_dcm(q):
    assert np.allclose(dcm_from_quat(q), dcm_from_quat(-q), atol=0)
    R = dcm_from_quat(q)
    assert np.abs(R.T @ R - np.eye(3)).max() <= 1e-15 * 10


@SET
@given(quaternions(), quaternions())
def test_compose_matches_dcm_product(q_CB, q_BN):
    q_CN = quat_compose(q_CB, q_BN)
    assert np.allclose(dcm_from_quat(q_CN), dcm_from_quat(q_CB) @ dcm_from_quat(q_BN), atol=1e-14)
    assert np.allclose(q_CN, quat_mul(q_BN, q_CB), atol=0)


@SET
@given(quaternions(), vectors())
def test_rotate_inverse_and_conj(q, v):
    assert np.allclose(quat_rotate(q, v), dcm_from_quat(q) @ v, atol=1e-15)
    assert np.allclose(quat_rotate(quat_conj(q), quat_rotate(q, v)), v, atol=1e-14)
    assert np.allclose(quat_mul(q * 2.0, quat_inv(q * 2.0)), [1, 0, 0, 0], atol=1e-15)


@SET
@given(quaternions())
def test_quat_from_dcm_round_trip(q):
    p = quat_from_dcm(dcm_from_quat(q))
    assert p[0] >= 0
    assert same_attitude(p, q, EPS)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [1, -2, 0.5], [1e-9, 0, 1]])
@pytest.mark.parametrize("offset", [0.0, 1e-9, 1e-5])
def test_quat_from_dcm_robust_at_180_deg(axis, offset):
    e = np.asarray(axis, float) / np.linalg.norm(axis)
    q = np.concatenate([[offset], e * np.sqrt(1 - offset**2)])
    p = quat_from_dcm(dcm_from_quat(q))
    assert same_attitude(p, q, 1e-14), (p, q)
    assert abs(np.linalg.norm(p) - 1) <= 1e-15 * 4


def test_quat_from_dcm_normalises_nearly_orthogonal_input():
    R = dcm_from_quat(random_quats(1, 2)[0]) * (1 + 1e-8)
    p = quat_from_dcm(R)
    assert abs(np.linalg.norm(p) - 1) <= 1e-15 * 4


@SET
@given(vectors(min_norm=0.05), st.floats(-10.0, 10.0))
def test_axis_angle_round_trip_and_rodrigues(axis, angle):
    q = quat_from_axis_angle(axis, angle)
    assert abs(np.linalg.norm(q) - 1) <= 1e-15 * 4
    assert np.allclose(dcm_from_axis_angle(axis, angle), dcm_from_quat(q), atol=1e-14)
    e, a = axis_angle_from_quat(q)
    assert 0 <= a <= np.pi
    assert same_attitude(quat_from_axis_angle(e, a), q, 1e-13)


@SET
@given(vectors(scale=np.pi))
def test_rotvec_round_trip(phi):
    n = np.linalg.norm(phi)
    if n > np.pi * 0.999:
        phi = phi * (np.pi * 0.999 / n)
    assert np.allclose(rotvec_from_quat(quat_from_rotvec(phi)), phi, atol=1e-13)


@pytest.mark.parametrize("scale", [0.0, 1e-14, 1e-9, 1e-6, 9.99e-5, 1.0001e-4, 1e-3, 3.14159])
def test_rotvec_small_and_large_angles(scale):
    e = np.array([0.3, -0.4, 0.866])
    e /= np.linalg.norm(e)
    phi = scale * e
    q = quat_from_rotvec(phi)
    exact = np.concatenate([[np.cos(scale / 2)], np.sin(scale / 2) * e])
    assert np.allclose(q, exact, atol=1e-16 * 4, rtol=0)
    back = rotvec_from_quat(exact)
    assert np.allclose(back, phi, atol=1e-15 + 1e-14 * scale)


def test_rotvec_picks_the_short_way():
    q = quat_from_axis_angle([0, 0, 1], np.deg2rad(300.0))
    assert np.allclose(rotvec_from_quat(q), [0, 0, np.deg2rad(-60.0)], atol=1e-14)
    assert np.allclose(rotvec_from_quat(-q), [0, 0, np.deg2rad(-60.0)], atol=1e-14)


def _slerp_sin_formula(p, q, s):
    if np.dot(p, q) < 0:
        q = -q
    th = np.arccos(np.clip(np.dot(p, q), -1, 1))
    return (np.sin((1 - s) * th) * p + np.sin(s * th) * q) / np.sin(th)


@SET
@given(quaternions(), quaternions(), st.floats(0.0, 1.0))
def test_slerp_properties(qa, qb, s):
    assert same_attitude(quat_slerp(qa, qb, 0.0), qa, 1e-14)
    assert same_attitude(quat_slerp(qa, qb, 1.0), qb, 1e-12)
    q = quat_slerp(qa, qb, s)
    assert abs(np.linalg.norm(q) - 1) <= 1e-14
    total = np.linalg.norm(rotvec_from_quat(quat_error(qb, qa)))
    part = np.linalg.norm(rotvec_from_quat(quat_error(q, qa)))
    assert part == pytest.approx(s * total, abs=1e-12)
    if 1e-3 < total < np.pi - 1e-3:
        assert same_attitude(q, _slerp_sin_formula(qa, qb, s), 1e-11)


def test_slerp_batch_over_s_and_tiny_arc():
    qa = random_quats(1, 7)[0]
    qb = quat_compose(quat_from_rotvec([1e-12, 0, 0]), qa)
    s = np.linspace(0, 1, 11)
    out = quat_slerp(qa, qb, s)
    assert out.shape == (11, 4)
    assert np.all(np.isfinite(out))
    assert np.allclose(out, qa, atol=1e-12)


@SET
@given(vectors(min_norm=0.1), vectors(min_norm=0.1), st.floats(0.0, 1.0))
def test_great_circle_arc(u, v, s):
    cos = np.dot(u, v) / np.linalg.norm(u) / np.linalg.norm(v)
    if cos < -1 + 1e-6:
        return
    th = great_circle_angle(u, v)
    assert th == pytest.approx(np.arccos(np.clip(cos, -1, 1)), abs=1e-7)
    w = great_circle_arc(u, v, s)
    assert np.linalg.norm(w) == pytest.approx(1.0, abs=1e-14)
    assert great_circle_angle(u, w) == pytest.approx(s * th, abs=1e-9)
    assert great_circle_angle(w, v) == pytest.approx((1 - s) * th, abs=1e-9)
    assert abs(triple_product(u, v, w)) <= 1e-12 * np.linalg.norm(u) * np.linalg.norm(v)


def test_great_circle_small_angle_and_antipodes():
    u = np.array([1.0, 0, 0])
    v = np.array([1.0, 1e-13, 0])
    w = great_circle_arc(u, v, 0.5)
    assert np.allclose(w, [1, 0.5e-13, 0], atol=1e-20, rtol=0)
    assert great_circle_angle(u, -u) == pytest.approx(np.pi, abs=0)
    with pytest.raises(InputError, match=r"antipodal"):
        great_circle_arc(u, -u, 0.5)


# ---------------------------------------------------------------- error rotations


@SET
@given(quaternions(), quaternions())
def test_error_quaternion(q_BN, q_RN):
    q_BR = quat_error(q_BN, q_RN)
    assert np.allclose(dcm_from_quat(q_BR), dcm_from_quat(q_BN) @ dcm_from_quat(q_RN).T, atol=1e-14)
    assert same_attitude(quat_compose(q_BR, q_RN), q_BN, 1e-14)
    if abs(q_BR[0]) > 1e-9:  # at exactly 180 deg the shortest error has no sign
        assert np.allclose(small_angle_error(q_BN, q_RN), small_angle_error(-q_BN, q_RN), atol=0)


@pytest.mark.parametrize("eps", [1e-2, 1e-3, 1e-4])
def test_first_order_relations(eps):
    """theta = 2 e(q_BR): q_BR = (1, theta/2) + O(theta^2), dcm_BR = I - skew(theta) + O(theta^2), and
    theta agrees with the exact rotation vector and with the DCM form up to O(theta^3)."""
    rng = np.random.default_rng(3)
    q_RN = random_quats(20, 5)
    phi = rng.normal(size=(20, 3))
    phi *= eps / np.linalg.norm(phi, axis=1, keepdims=True)
    q_BN = quat_compose(quat_from_rotvec(phi), q_RN)
    th = small_angle_error(q_BN, q_RN)
    assert np.abs(th - phi).max() <= eps**3 / 24 * 1.01 + 1e-15
    assert np.abs(small_angle_error_dcm(dcm_from_quat(q_BN), dcm_from_quat(q_RN)) - phi).max() <= eps**3 / 6 + 1e-15
    D_BR = dcm_from_quat(q_BN) @ np.transpose(dcm_from_quat(q_RN), (0, 2, 1))
    assert np.abs(D_BR - dcm_from_small_angle(th)).max() <= eps**2 * 0.51
    q_BR = quat_positive(quat_error(q_BN, q_RN))
    assert np.abs(q_BR - np.column_stack([np.ones(20), th / 2])).max() <= eps**2 / 8 * 1.01
    assert np.abs(quat_from_small_angle(th) - q_BR).max() <= eps**3 / 16 * 1.01 + 1e-16
    assert np.abs(quat_from_small_angle(th) - quat_from_rotvec(th)).max() <= eps**3 / 16 * 1.01 + 1e-16


# ---------------------------------------------------------------- SciPy as a second implementation


@SET
@given(quaternions(), vectors())
def test_scipy_rotation_agreement(q, v):
    """SciPy is active: to_scipy(q_BN).as_matrix() = dcm_BN^T and .apply(v_B) = dcm_BN^T v_B = v_N."""
    r = to_scipy(q)
    assert np.allclose(r.as_matrix(), dcm_from_quat(q).T, atol=1e-15 * 8)
    assert np.allclose(r.inv().apply(v), quat_rotate(q, v), atol=1e-14)
    assert same_attitude(from_scipy(r), q, 1e-15 * 4) and from_scipy(r)[0] >= 0
    assert same_attitude(quat_from_dcm(r.as_matrix().T), from_scipy(r), EPS)
    if abs(q[0]) > 1e-6:  # the active rotation vector of dcm_BN^T is the rotation vector of q_BN
        assert np.allclose(r.as_rotvec(), rotvec_from_quat(q), atol=1e-12)


# ---------------------------------------------------------------- CasADi == numpy, shapes, Jacobians

Q = random_quats(5, 11)
V = np.random.default_rng(12).normal(size=(5, 3))
M = dcm_from_quat(random_quats(5, 13))
S = np.linspace(0.1, 0.9, 5)

CASES = [
    (vee, [M]),
    (triple_product, [V, V[::-1], V[[1, 2, 3, 4, 0]]]),
    (adjugate, [M]),
    (proj_normal, [V]),
    (quat_inv, [Q]),
    (quat_positive, [-Q]),
    (quat_from_dcm, [M]),
    (quat_from_axis_angle, [V, S]),
    (axis_angle_from_quat, [Q]),
    (dcm_from_axis_angle, [V, S]),
    (quat_from_rotvec, [V * 0.1]),
    (rotvec_from_quat, [Q]),
    (quat_slerp, [Q, Q[::-1], S]),
    (great_circle_arc, [V, V[::-1], S]),
    (quat_error, [Q, Q[::-1]]),
    (small_angle_error, [Q, Q[::-1]]),
    (small_angle_error_dcm, [M, M[::-1]]),
    (quat_from_small_angle, [V * 0.01]),
]


@pytest.mark.parametrize("fn,args", CASES, ids=[c[0].__name__ for c in CASES])
def test_casadi_forms_equal_numpy_and_shapes(fn, args):
    batch = fn(*args)
    batch = list(batch) if isinstance(batch, tuple) else [batch]
    one = fn(*[a[:1] for a in args])
    one = list(one) if isinstance(one, tuple) else [one]
    single = fn(*[a[0] for a in args])
    single = list(single) if isinstance(single, tuple) else [single]
    for b, o, s in zip(batch, one, single):
        assert b.shape[0] == 5 and o.shape == (1, *b.shape[1:]) and s.shape == b.shape[1:]
    for kind in ("SX", "MX", "DM"):
        got = casadi_eval(fn, [a[2] for a in args], kind)
        for g, b in zip(got, batch):
            assert np.allclose(g.reshape(b[2].shape), b[2], atol=1e-15 * 8), kind


@pytest.mark.parametrize(
    "fn,x0",
    [
        (quat_from_dcm, M[1]),
        (quat_from_dcm, dcm_from_quat(np.array([0.01, 0.6, 0.0, 0.8]) / np.sqrt(1.0001))),
        (rotvec_from_quat, Q[0]),
        (rotvec_from_quat, np.array([1.0, 0, 0, 0])),
        (quat_from_rotvec, np.zeros(3)),
        (quat_from_rotvec, np.array([0.4, -1.0, 2.0])),
        (lambda q: small_angle_error(q, ca.DM(Q[1])), Q[2]),
        (lambda s: quat_slerp(ca.DM(Q[0]), ca.DM(Q[1]), s), np.array([0.3])),
        (lambda v: great_circle_arc(v, ca.DM([0.0, 1.0, 0.2]), 0.4), np.array([1.0, 0.2, 0.1])),
    ],
)
def test_jacobians_match_central_differences(fn, x0):
    assert jacobian_fd_check(fn, x0) <= 1e-8


def test_shepperd_codegen_round_trip():
    m = ca.SX.sym("dcm_BN", 3, 3)
    f = ca.Function("quat_from_dcm", [m], [quat_from_dcm(m)])
    assert round_trip(f, n_samples=20) <= 1e-14


# ---------------------------------------------------------------- bad input


def test_bad_quaternions_rejected():
    with pytest.raises(QuaternionError, match=r"q_BN: not a unit quaternion \(\|q\| = 2 at batch index 0"):
        rotvec_from_quat(np.array([2.0, 0, 0, 0]))
    with pytest.raises(QuaternionError, match=r"q_RN: not a unit quaternion"):
        quat_error(Q[0], Q[1] * 1.001)
    with pytest.raises(NonFiniteError, match=r"q_BN: contains non-finite values"):
        axis_angle_from_quat(np.array([np.nan, 0, 0, 1.0]))
    with pytest.raises(NonFiniteError, match=r"q_a: contains non-finite values"):
        quat_slerp(np.array([np.inf, 0, 0, 1.0]), Q[0], 0.5)
    with pytest.raises(QuaternionError, match=r"expected shape \(4,\)"):
        small_angle_error(np.ones(3), Q[0])
    with pytest.raises(ShapeError, match=r"q_BN: expected shape \(4,\)"):
        dcm_from_quat(np.ones((2, 3)))
    with pytest.raises(ShapeError, match=r"batch of 3 does not match the batch of 5"):
        quat_compose(Q[:3], Q)
    with pytest.raises(QuaternionError, match=r"zero quaternion"):
        from emcraft.symbolic import quat_normalize

        quat_normalize(np.zeros(4))


def test_bad_dcm_and_axes_rejected():
    with pytest.raises(OrthogonalityError, match=r"dcm_BN: not an orthogonal matrix"):
        quat_from_dcm(np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(OrthogonalityError, match=r"dcm_BN: a reflection"):
        quat_from_dcm(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(NonFiniteError, match=r"dcm_BN: contains non-finite"):
        quat_from_dcm(np.full((3, 3), np.inf))
    with pytest.raises(InputError, match=r"axis: expected a non-zero rotation axis"):
        quat_from_axis_angle(np.zeros(3), 1.0)
    with pytest.raises(NonFiniteError, match=r"angle: contains non-finite"):
        quat_from_axis_angle(np.ones(3), np.nan)
