"""Attitude representation (Canuto et al. 2018, Ch 2): 3D algebra and unit quaternions.

Conventions (docs/DESIGN.md):

- Quaternions are **scalar first**: ``q = (q0, q1, q2, q3) = (cos(a/2), e sin(a/2))``, Hamilton product.
- ``q_BN`` is the attitude of frame B relative to frame N; ``dcm_from_quat(q_BN) = dcm_BN`` is the
  **passive** matrix that maps N components to B components: ``v_B = dcm_BN @ v_N``.
- ``quat_compose(q_CB, q_BN) = q_CN`` is defined by ``dcm_CN = dcm_CB @ dcm_BN``; with the Hamilton
  product and this passive DCM it equals ``quat_mul(q_BN, q_CB)`` (Shuster's "natural" order reversed).
- ``q`` and ``-q`` are the same attitude. Functions never flip signs; reporting helpers pick ``q0 >= 0``.

Contents: 3D algebra (``skew``/``vee``, triple products, ``adjugate``, ``det3``, projectors,
orthogonality checks), quaternion algebra (``quat_mul``, ``quat_conj``, ``quat_inv``, ``quat_compose``,
``quat_positive``), conversions (``dcm_from_quat``, ``quat_from_dcm`` by Shepperd's method, axis-angle,
rotation vector, Rodrigues' formula), interpolation (``quat_slerp``, great-circle arcs) and infinitesimal
/ error rotations (``quat_error`` = ``q_BR``, ``small_angle_error`` = ``theta_BR`` and their first-order
relations). Euler angles are in :mod:`emcraft.symbolic.euler`, frames in :mod:`emcraft.symbolic.frames`.

Every function takes CasADi ``SX``/``MX``/``DM`` columns or numpy arrays (batch on the first axis)
through :func:`emcraft.symbolic.arrays.dual`. Numeric (numpy) calls check their input: non-finite values
(:class:`NonFiniteError`), shapes (:class:`ShapeError`), unit quaternions to :data:`QUAT_UNIT_TOL`
(:class:`QuaternionError`) where a conversion needs one, rotation matrices to :data:`ORTHO_TOL`
(:class:`OrthogonalityError`), zero axes and degenerate direction pairs (:class:`InputError`). CasADi
calls are not checked (symbols have no value); their branches are ``casadi.if_else``, so the same
expression exports to generated C.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .arrays import as_batch, check_finite, dual, is_casadi
from .arrays import numeric_guard as _guard
from .errors import InputError, OrthogonalityError, QuaternionError

QUAT_UNIT_TOL = 1e-6
"""Tolerance on ``| |q| - 1 |`` accepted by the numeric entry points (unitless)."""


def _unit_quat(name: str, q) -> None:
    check_finite(name, q)
    check_unit_quaternion(name, q)


def _unit_quat_shaped(name: str, q) -> None:
    """As :func:`_unit_quat`, but a wrong shape raises :class:`ShapeError` (before the norm check)."""
    as_batch(name, check_finite(name, q), (4,))
    check_unit_quaternion(name, q)


def _nonzero(name: str, v, what: str = "vector") -> None:
    b, _ = as_batch(name, v, (3,))
    n = np.linalg.norm(b, axis=1)
    if np.any(n < 1e-12):
        k = int(np.argmin(n))
        raise InputError(
            f"{name}: expected a non-zero {what}, got |{name}| = {n[k]:.3g} at batch index {k}; a zero "
            f"{what} defines no direction"
        )


@dual((3,), out=(3, 3))
def skew(v):
    """Cross-product matrix: ``skew(a) @ b = a x b``.

    Parameters
    ----------
    v : array_like or casadi
        Shape ``(3,)`` or batch ``(n, 3)``; any frame (the result is in the same frame).

    Returns
    -------
    Shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.2.
    """
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


@dual((4,), (4,), out=(4,))
def quat_mul(p, q):
    """Hamilton product ``p * q`` of scalar-first quaternions.

    Parameters
    ----------
    p, q : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``.

    Returns
    -------
    Shape ``(4,)`` or ``(n, 4)``: ``(p0 q0 - p.q, p0 q + q0 p + p x q)``. Canuto et al. (2018), Sec 2.4.
    """
    p0, p1, p2, p3 = p[0], p[1], p[2], p[3]
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    )


@dual((4,), out=(4,))
def quat_conj(q):
    """Conjugate ``(q0, -q1, -q2, -q3)``; the inverse of a unit quaternion (``q_NB`` from ``q_BN``).

    Parameters
    ----------
    q : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first.

    Returns
    -------
    Shape ``(4,)`` or ``(n, 4)``. Canuto et al. (2018), Sec 2.4.
    """
    return ca.vertcat(q[0], -q[1], -q[2], -q[3])


@dual((4,), (4,), out=(4,))
def quat_compose(q_CB, q_BN):
    """Attitude of C relative to N from C relative to B and B relative to N.

    Defined by ``dcm_CN = dcm_CB @ dcm_BN`` (passive DCMs); equals ``quat_mul(q_BN, q_CB)``.

    Parameters
    ----------
    q_CB, q_BN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first.

    Returns
    -------
    q_CN : shape ``(4,)`` or ``(n, 4)``. Canuto et al. (2018), Sec 2.4.
    """
    return quat_mul(q_BN, q_CB)


@_guard(lambda q_BN: _unit_quat_shaped("q_BN", q_BN))
@dual((4,), out=(3, 3))
def dcm_from_quat(q_BN):
    """Passive direction cosine matrix ``dcm_BN`` (``v_B = dcm_BN @ v_N``) of a unit quaternion.

    ``dcm = (q0^2 - e.e) I + 2 e e^T - 2 q0 skew(e)`` with ``e = (q1, q2, q3)``.

    Parameters
    ----------
    q_BN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first, unit norm: numeric input is checked to
        :data:`QUAT_UNIT_TOL` (:class:`QuaternionError`), never renormalised; CasADi input is not checked.

    Returns
    -------
    dcm_BN : shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.6, eq. of the rotation matrix.
    """
    q0, q1, q2, q3 = q_BN[0], q_BN[1], q_BN[2], q_BN[3]
    return ca.vertcat(
        ca.horzcat(q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 + q0 * q3), 2 * (q1 * q3 - q0 * q2)),
        ca.horzcat(2 * (q1 * q2 - q0 * q3), q0**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 + q0 * q1)),
        ca.horzcat(2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), q0**2 - q1**2 - q2**2 + q3**2),
    )


@_guard(lambda q_BN, v_N: _unit_quat_shaped("q_BN", q_BN))
@dual((4,), (3,), out=(3,))
def quat_rotate(q_BN, v_N):
    """Components in B of a vector given in N: ``v_B = dcm_from_quat(q_BN) @ v_N``.

    Parameters
    ----------
    q_BN : shape ``(4,)`` or ``(n, 4)``, unit (numeric input checked to :data:`QUAT_UNIT_TOL`)
    v_N : shape ``(3,)`` or ``(n, 3)``

    Returns
    -------
    v_B : shape ``(3,)`` or ``(n, 3)``. Canuto et al. (2018), Sec 2.6.
    """
    return ca.mtimes(dcm_from_quat(q_BN), v_N)


@dual((4,), out=(4, 3))
def quat_kinematics_matrix(q_BN):
    """Matrix ``Xi(q)`` of the kinematics ``dq_BN/dt = 1/2 Xi(q_BN) omega_BN_B``.

    Consistent with ``quat_compose``: ``q_BN(t + dt) = quat_compose(dq, q_BN)`` with the body-frame
    increment ``dq = (1, omega_BN_B dt / 2)``, i.e. ``dq_BN/dt = 1/2 q_BN * (0, omega_BN_B)``.

    Parameters
    ----------
    q_BN : shape ``(4,)`` or ``(n, 4)``

    Returns
    -------
    Xi : shape ``(4, 3)`` or ``(n, 4, 3)``. Canuto et al. (2018), Sec 6.4.
    """
    q0, q1, q2, q3 = q_BN[0], q_BN[1], q_BN[2], q_BN[3]
    return ca.vertcat(
        ca.horzcat(-q1, -q2, -q3),
        ca.horzcat(q0, -q3, q2),
        ca.horzcat(q3, q0, -q1),
        ca.horzcat(-q2, q1, q0),
    )


def check_unit_quaternion(name: str, q, tol: float = QUAT_UNIT_TOL) -> np.ndarray:
    """Check a numeric quaternion (or batch) is finite, of shape ``(4,)``/``(n, 4)`` and unit norm.

    Parameters
    ----------
    name : str
        Argument name for the message.
    q : array_like
    tol : float
        Accepted ``| |q| - 1 |``.

    Returns
    -------
    numpy.ndarray
        The quaternion(s) as given (not renormalised).

    Raises
    ------
    QuaternionError
        Wrong shape or norm beyond ``tol``; the message says how to fix it (``quat_normalize``).
    """
    if is_casadi(q):
        return q
    try:
        b, batched = as_batch(name, q, (4,))
    except ValueError as exc:
        raise QuaternionError(str(exc)) from None
    err = np.abs(np.linalg.norm(b, axis=1) - 1.0)
    if np.any(err > tol):
        k = int(np.argmax(err))
        raise QuaternionError(
            f"{name}: not a unit quaternion (|q| = {np.linalg.norm(b[k]):.9g} at batch index {k}, tolerance "
            f"{tol:g}); normalise it with quat_normalize"
        )
    return b if batched else b[0]


def quat_normalize(q):
    """Unit quaternion ``q / |q|``; a zero or non-finite quaternion raises :class:`QuaternionError`.

    Parameters
    ----------
    q : shape ``(4,)`` or ``(n, 4)``, or a CasADi column (normalised symbolically, no check).

    Returns
    -------
    Shape ``(4,)`` or ``(n, 4)``, unit norm, same sign as ``q``. Canuto et al. (2018), Sec 2.4.
    """
    if is_casadi(q):
        return q / ca.norm_2(q)
    try:
        b, batched = as_batch("q", q, (4,))
    except ValueError as exc:
        raise QuaternionError(str(exc)) from None
    n = np.linalg.norm(b, axis=1, keepdims=True)
    if np.any(n < 1e-12):
        raise QuaternionError("q: zero quaternion cannot be normalised; it represents no attitude")
    out = b / n
    return out if batched else out[0]


ORTHO_TOL = 1e-6
"""Tolerance on ``max |M^T M - I|`` accepted by :func:`check_orthogonal` and the numeric DCM entry points."""

_TINY = 1e-200  # squared norms below this are treated as zero (safe square roots and divisions)
_SERIES = 1e-8  # squared angles below this use the Taylor series (error below 1e-24, relative)


# ----------------------------------------------------------------------------------------------------
# numeric guards: the CasADi path is never checked (symbols have no value); numpy inputs are
# ----------------------------------------------------------------------------------------------------


def _safe_norm(v):
    """``(|v|, |v|^2)`` with ``|v|`` clamped away from zero so that its derivative stays finite."""
    n2 = ca.dot(v, v)
    return ca.sqrt(ca.fmax(n2, _TINY)), n2


# ----------------------------------------------------------------------------------------------------
# 3D vector and matrix algebra (Sec 2.2-2.3)
# ----------------------------------------------------------------------------------------------------


@dual((3, 3), out=(3,))
def vee(M):
    """Inverse of :func:`skew`: the vector of the antisymmetric part of ``M``.

    ``vee(skew(v)) = v``; for any ``M`` it returns ``v`` with ``skew(v) = (M - M^T) / 2``.

    Parameters
    ----------
    M : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``.

    Returns
    -------
    v : shape ``(3,)`` or ``(n, 3)``, in the frame of ``M``. Canuto et al. (2018), Sec 2.2.
    """
    return 0.5 * ca.vertcat(M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1])


@dual((3,), (3,), (3,), out=())
def triple_product(a, b, c):
    """Scalar triple product ``a . (b x c)`` (the signed volume; ``det([a b c])``).

    Parameters
    ----------
    a, b, c : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, components in one frame.

    Returns
    -------
    Shape ``()`` or ``(n,)``, in the product of the input units. Canuto et al. (2018), Sec 2.2.
    """
    return ca.dot(a, ca.cross(b, c))


@dual((3,), (3,), (3,), out=(3,))
def vector_triple_product(a, b, c):
    """Vector triple product ``a x (b x c) = b (a . c) - c (a . b)``.

    Parameters
    ----------
    a, b, c : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, components in one frame.

    Returns
    -------
    Shape ``(3,)`` or ``(n, 3)``, same frame. Canuto et al. (2018), Sec 2.2.
    """
    return b * ca.dot(a, c) - c * ca.dot(a, b)


@dual((3, 3), out=(3, 3))
def adjugate(M):
    """Adjugate (transposed cofactor matrix) of a 3x3 matrix: ``adjugate(M) @ M = det(M) I``.

    Its rows are the cross products of the columns ``(c2 x c3, c3 x c1, c1 x c2)``; for a rotation
    matrix ``adjugate(M) = M^T``; for an invertible ``M``, ``inv(M) = adjugate(M) / det(M)``.

    Parameters
    ----------
    M : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``.

    Returns
    -------
    Shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.3.
    """
    c1, c2, c3 = M[:, 0], M[:, 1], M[:, 2]
    return ca.horzcat(ca.cross(c2, c3), ca.cross(c3, c1), ca.cross(c1, c2)).T


@dual((3, 3), out=())
def det3(M):
    """Determinant of a 3x3 matrix as the triple product of its columns.

    Parameters
    ----------
    M : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``.

    Returns
    -------
    Shape ``()`` or ``(n,)``; ``+1`` for a proper rotation. Canuto et al. (2018), Sec 2.3.
    """
    return ca.dot(M[:, 0], ca.cross(M[:, 1], M[:, 2]))


@_guard(lambda u: _nonzero("u", u, "direction"))
@dual((3,), out=(3, 3))
def proj_parallel(u):
    """Orthogonal projector onto the direction of ``u``: ``P = u u^T / (u . u)``.

    ``P @ v`` is the component of ``v`` along ``u``; ``P @ P = P``. For a unit ``u``,
    ``P = I + skew(u) @ skew(u)``.

    Parameters
    ----------
    u : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, non-zero (any length; a zero vector raises :class:`InputError`).

    Returns
    -------
    P : shape ``(3, 3)`` or ``(n, 3, 3)``, unitless. Canuto et al. (2018), Sec 2.2 (projections).
    """
    return ca.mtimes(u, u.T) / ca.dot(u, u)


@_guard(lambda u: _nonzero("u", u, "direction"))
@dual((3,), out=(3, 3))
def proj_normal(u):
    """Orthogonal projector onto the plane normal to ``u``: ``I - u u^T / (u . u)``.

    For a unit ``u`` it equals ``-skew(u) @ skew(u)``.

    Parameters
    ----------
    u : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, non-zero.

    Returns
    -------
    shape ``(3, 3)`` or ``(n, 3, 3)``, unitless. Canuto et al. (2018), Sec 2.2 (projections).
    """
    return ca.DM.eye(3) - ca.mtimes(u, u.T) / ca.dot(u, u)


@dual((3, 3), out=())
def orthogonality_error(M):
    """Distance of ``M`` from the orthogonal group: ``max |M^T M - I|`` (elementwise).

    Parameters
    ----------
    M : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``.

    Returns
    -------
    Shape ``()`` or ``(n,)``, unitless; 0 for an exact rotation or reflection. Canuto et al. (2018), Sec 2.3.
    """
    return ca.mmax(ca.fabs(ca.mtimes(M.T, M) - ca.DM.eye(3)))


def check_orthogonal(name: str, M, tol: float = ORTHO_TOL, proper: bool = True) -> np.ndarray:
    """Check a numeric matrix (or batch) is a rotation matrix: orthogonal and, if ``proper``, ``det = +1``.

    Parameters
    ----------
    name : str
        Argument name for the message.
    M : array_like
        Shape ``(3, 3)`` or ``(n, 3, 3)``. CasADi values are returned unchecked.
    tol : float
        Accepted ``max |M^T M - I|``.
    proper : bool
        Also require ``det(M) > 0`` (reject reflections).

    Returns
    -------
    numpy.ndarray
        ``M`` as given (not re-orthogonalised).

    Raises
    ------
    OrthogonalityError
        Not orthogonal within ``tol`` or a reflection; the message names the batch index and the fix.
    NonFiniteError, ShapeError
        Non-finite values or a wrong shape.

    Notes
    -----
    Canuto et al. (2018), Sec 2.3 (orthogonal matrices). ``dcm_from_quat(quat_from_dcm(M))`` is a cheap
    projection of a nearly orthogonal ``M`` onto the rotations.
    """
    if is_casadi(M):
        return M
    b, batched = as_batch(name, M, (3, 3))
    err = np.max(np.abs(np.einsum("nji,njk->nik", b, b) - np.eye(3)), axis=(1, 2))
    if np.any(err > tol):
        k = int(np.argmax(err))
        raise OrthogonalityError(
            f"{name}: not an orthogonal matrix (max |M^T M - I| = {err[k]:.3g} at batch index {k}, tolerance "
            f"{tol:g}); re-orthogonalise it, e.g. dcm_from_quat(quat_from_dcm(M))"
        )
    if proper:
        d = np.linalg.det(b)
        if np.any(d < 0):
            k = int(np.argmin(d))
            raise OrthogonalityError(
                f"{name}: a reflection (det = {d[k]:.6g} at batch index {k}), expected a proper rotation with "
                "det = +1; check the handedness of the frame axes"
            )
    return b if batched else b[0]


# ----------------------------------------------------------------------------------------------------
# quaternions (Sec 2.4)
# ----------------------------------------------------------------------------------------------------


def _nonzero_quat(q) -> None:
    b, _ = as_batch("q", check_finite("q", q), (4,))
    n = np.linalg.norm(b, axis=1)
    if np.any(n < 1e-12):
        raise QuaternionError(f"q: zero quaternion (|q| = {n.min():.3g}) has no inverse; it represents no attitude")


@_guard(_nonzero_quat)
@dual((4,), out=(4,))
def quat_inv(q):
    """Inverse ``conj(q) / |q|^2`` of a (not necessarily unit) quaternion.

    Parameters
    ----------
    q : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first, non-zero.

    Returns
    -------
    Shape ``(4,)`` or ``(n, 4)``; ``quat_mul(q, quat_inv(q)) = (1, 0, 0, 0)``. Canuto et al. (2018), Sec 2.4.
    """
    return ca.vertcat(q[0], -q[1], -q[2], -q[3]) / ca.dot(q, q)


@dual((4,), out=(4,))
def quat_positive(q):
    """The representative of ``{q, -q}`` with ``q0 >= 0``, for reporting (never inside dynamics).

    Parameters
    ----------
    q : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first.

    Returns
    -------
    Shape ``(4,)`` or ``(n, 4)``: ``-q`` if ``q0 < 0`` else ``q``. Canuto et al. (2018), Sec 2.4.
    """
    return ca.if_else(q[0] < 0, -q, q)


def _shepperd(M):
    tr = M[0, 0] + M[1, 1] + M[2, 2]
    d0 = M[1, 2] - M[2, 1]  # 4 q0 q1
    d1 = M[2, 0] - M[0, 2]  # 4 q0 q2
    d2 = M[0, 1] - M[1, 0]  # 4 q0 q3
    s01 = M[0, 1] + M[1, 0]  # 4 q1 q2
    s02 = M[0, 2] + M[2, 0]  # 4 q1 q3
    s12 = M[1, 2] + M[2, 1]  # 4 q2 q3
    p0 = ca.vertcat(1 + tr, d0, d1, d2)  # = 4 q0 q
    p1 = ca.vertcat(d0, 1 + 2 * M[0, 0] - tr, s01, s02)  # = 4 q1 q
    p2 = ca.vertcat(d1, s01, 1 + 2 * M[1, 1] - tr, s12)  # = 4 q2 q
    p3 = ca.vertcat(d2, s02, s12, 1 + 2 * M[2, 2] - tr)  # = 4 q3 q
    m01 = ca.fmax(tr, M[0, 0])
    m23 = ca.fmax(M[1, 1], M[2, 2])
    a = ca.if_else(tr >= M[0, 0], p0, p1)
    b = ca.if_else(M[1, 1] >= M[2, 2], p2, p3)
    p = ca.if_else(m01 >= m23, a, b)
    return p / ca.sqrt(ca.fmax(ca.dot(p, p), _TINY))


@_guard(lambda dcm_BN, *a, **k: check_orthogonal("dcm_BN", dcm_BN))
@dual((3, 3), out=(4,))
def quat_from_dcm(dcm_BN):
    """Unit quaternion ``q_BN`` (``q0 >= 0``) of a passive DCM, by Shepperd's method.

    Of the four candidates ``4 q_k q`` built from the trace and the (anti)symmetric parts of ``dcm_BN``, the
    one with the largest ``|q_k|`` is used (selected with ``casadi.if_else``, no Python branch), so the
    result is accurate to machine precision for every rotation, including 180 deg (``q0 = 0``). The result
    is normalised, hence a nearly orthogonal input gives a unit quaternion.

    Parameters
    ----------
    dcm_BN : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``, maps N components to B components. Numeric input is checked
        orthogonal with ``det = +1`` within :data:`ORTHO_TOL` (:class:`OrthogonalityError`).

    Returns
    -------
    q_BN : shape ``(4,)`` or ``(n, 4)``, scalar first, ``q0 >= 0``.

    Notes
    -----
    Shepperd, "Quaternion from rotation matrix", J. Guidance and Control 1(3), 1978; Markley & Crassidis
    (2014), Sec. 2.9.3; Canuto et al. (2018), Sec 2.6. Inverse of :func:`dcm_from_quat` up to the sign.
    """
    return quat_positive(_shepperd(dcm_BN))


@_guard(lambda axis, angle: _nonzero("axis", axis, "rotation axis"))
@dual((3,), (), out=(4,))
def quat_from_axis_angle(axis, angle):
    """Quaternion ``(cos(a/2), e sin(a/2))`` of a rotation by ``angle`` about ``axis``.

    Parameters
    ----------
    axis : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``: the Euler axis ``e`` (normalised here; must be non-zero), components
        in either frame (they are equal in B and N).
    angle : array_like or casadi
        Shape ``()`` or ``(n,)`` [rad], the frame rotation of B relative to N about ``e``.

    Returns
    -------
    q_BN : shape ``(4,)`` or ``(n, 4)``, scalar first. Canuto et al. (2018), Sec 2.6.
    """
    n, _ = _safe_norm(axis)
    return ca.vertcat(ca.cos(angle / 2), ca.sin(angle / 2) * axis / n)


@_guard(lambda q_BN: _unit_quat_shaped("q_BN", q_BN))
@dual((4,), out=[(3,), ()])
def axis_angle_from_quat(q_BN):
    """Euler axis and angle ``(e, a)`` with ``a`` in ``[0, pi]`` (the shortest of ``q`` and ``-q``).

    Parameters
    ----------
    q_BN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first, unit (numeric input checked to :data:`QUAT_UNIT_TOL`).

    Returns
    -------
    axis : shape ``(3,)`` or ``(n, 3)``, unit. For a null rotation (``a = 0``) the axis is undefined and
        ``(1, 0, 0)`` is returned.
    angle : shape ``()`` or ``(n,)`` [rad], in ``[0, pi]``.

    Notes
    -----
    ``a = 2 atan2(|e|, |q0|)`` is accurate at small and large angles alike. Canuto et al. (2018), Sec 2.6.
    """
    q = quat_positive(q_BN)
    e = q[1:4]
    s, s2 = _safe_norm(e)
    angle = 2 * ca.atan2(s, q[0])
    axis = ca.if_else(s2 > _TINY, e / s, ca.DM([1.0, 0.0, 0.0]))
    return axis, angle


@_guard(lambda axis, angle: _nonzero("axis", axis, "rotation axis"))
@dual((3,), (), out=(3, 3))
def dcm_from_axis_angle(axis, angle):
    """Rodrigues' formula for the passive DCM of a rotation by ``angle`` about ``axis``.

    ``dcm_BN = cos(a) I + (1 - cos(a)) e e^T - sin(a) skew(e)``; equals
    ``dcm_from_quat(quat_from_axis_angle(axis, angle))``.

    Parameters
    ----------
    axis : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, non-zero (normalised here).
    angle : array_like or casadi
        Shape ``()`` or ``(n,)`` [rad].

    Returns
    -------
    dcm_BN : shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.6 (Rodrigues formula).
    """
    n, _ = _safe_norm(axis)
    e = axis / n
    c, s = ca.cos(angle), ca.sin(angle)
    return c * ca.DM.eye(3) + (1 - c) * ca.mtimes(e, e.T) - s * skew(e)


@dual((3,), out=(4,))
def quat_from_rotvec(phi):
    """Quaternion of the rotation vector ``phi = a e`` (angle times unit axis), small-angle safe.

    ``q = (cos(|phi|/2), sin(|phi|/2) / |phi| * phi)``, with Taylor series below ``|phi| = 1e-4`` rad
    so that values and Jacobians are exact down to (and at) ``phi = 0``.

    Parameters
    ----------
    phi : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad].

    Returns
    -------
    q_BN : shape ``(4,)`` or ``(n, 4)``, unit, scalar first. Canuto et al. (2018), Sec 2.6.
    """
    a, a2 = _safe_norm(phi)
    small = a2 < _SERIES
    c = ca.if_else(small, 1 - a2 / 8 + a2**2 / 384, ca.cos(a / 2))
    f = ca.if_else(small, 0.5 - a2 / 48 + a2**2 / 3840, ca.sin(a / 2) / a)
    return ca.vertcat(c, f * phi)


def _rotvec(q):
    q = quat_positive(q)
    e = q[1:4]
    s, s2 = _safe_norm(e)
    c = q[0]
    cs = ca.fmax(c, 0.5)
    x2 = s2 / cs**2
    f = ca.if_else(s2 < _SERIES, 2 / cs * (1 - x2 / 3 + x2**2 / 5), 2 * ca.atan2(s, c) / s)
    return f * e


@_guard(lambda q_BN: _unit_quat_shaped("q_BN", q_BN))
@dual((4,), out=(3,))
def rotvec_from_quat(q_BN):
    """Rotation vector ``phi = a e`` with ``|phi| <= pi`` (shortest of ``q`` and ``-q``), small-angle safe.

    Parameters
    ----------
    q_BN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, scalar first, unit (numeric input checked).

    Returns
    -------
    phi : shape ``(3,)`` or ``(n, 3)`` [rad].

    Notes
    -----
    ``phi = 2 atan2(|e|, |q0|) e / |e|``; below ``|e| = 1e-4`` the series ``2/q0 (1 - x^2/3 + x^4/5)``,
    ``x = |e| / q0``, is used, so the value and the Jacobian are exact at ``q = (1, 0, 0, 0)``.
    Canuto et al. (2018), Sec 2.6.
    """
    return _rotvec(q_BN)


@_guard(lambda q_a, q_b, s: (_unit_quat("q_a", q_a), _unit_quat("q_b", q_b)))
@dual((4,), (4,), (), out=(4,))
def quat_slerp(q_a, q_b, s):
    """Spherical linear interpolation between two attitudes along the shortest path.

    ``q(s) = quat_compose(quat_from_rotvec(s phi), q_a)`` with ``phi`` the rotation vector of the error
    ``quat_error(q_b, q_a)`` (``|phi| <= pi``): constant angular rate about a fixed body axis, ``q(0) =
    q_a``, ``q(1) = +-q_b``. Small-angle safe (no division by ``sin`` of the arc).

    Parameters
    ----------
    q_a, q_b : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``: ``q_XN`` of the two attitudes, unit, scalar first.
    s : array_like or casadi
        Shape ``()`` or ``(n,)``, the fraction of the path (0..1; extrapolates outside).

    Returns
    -------
    q : shape ``(4,)`` or ``(n, 4)``, unit. Shoemake (1985), SIGGRAPH; Canuto et al. (2018), Sec 2.6 (SLERP).
    """
    phi = _rotvec(quat_compose(q_b, quat_conj(q_a)))
    return quat_compose(quat_from_rotvec(s * phi), q_a)


@dual((3,), (3,), out=())
def great_circle_angle(u, v):
    """Angle between two directions (the great-circle arc length on the unit sphere).

    ``atan2(|u x v|, u . v)``: accurate at 0 and at 180 deg, unlike ``acos``.

    Parameters
    ----------
    u, v : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, any non-zero length, components in one frame.

    Returns
    -------
    Shape ``()`` or ``(n,)`` [rad], in ``[0, pi]``. Canuto et al. (2018), Sec 2.6 (great-circle arcs).
    """
    w = ca.cross(u, v)
    return ca.atan2(ca.sqrt(ca.dot(w, w)), ca.dot(u, v))


def _check_arc(u, v, s):
    _nonzero("u", u, "direction")
    _nonzero("v", v, "direction")
    bu, _ = as_batch("u", u, (3,))
    bv, _ = as_batch("v", v, (3,))
    cos = np.sum(bu * bv, axis=1) / (np.linalg.norm(bu, axis=1) * np.linalg.norm(bv, axis=1))
    if np.any(cos < -1 + 1e-12):
        raise InputError(
            "u, v: antipodal directions (angle 180 deg) define no unique great circle; give an intermediate "
            "direction and interpolate in two arcs"
        )


@_guard(_check_arc)
@dual((3,), (3,), (), out=(3,))
def great_circle_arc(u, v, s):
    """Point at fraction ``s`` of the great-circle arc from direction ``u`` to direction ``v``.

    ``w(s) = cos(s th) u + sin(s th) / sin(th) (v - cos(th) u)`` for unit ``u``, ``v`` at angle ``th``
    (the vector SLERP), with a series for ``th -> 0``. Inputs are normalised; the output is unit.

    Parameters
    ----------
    u, v : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)``, non-zero, not antipodal (numeric input checked: :class:`InputError`).
    s : array_like or casadi
        Shape ``()`` or ``(n,)``, the fraction of the arc (0 gives ``u``, 1 gives ``v``).

    Returns
    -------
    w : shape ``(3,)`` or ``(n, 3)``, unit, in the frame of ``u`` and ``v``.
        Canuto et al. (2018), Sec 2.6 (great-circle arcs).
    """
    nu, _ = _safe_norm(u)
    nv, _ = _safe_norm(v)
    u, v = u / nu, v / nv
    c = ca.dot(u, v)
    w = ca.cross(u, v)
    sn, sn2 = _safe_norm(w)
    th = ca.atan2(sn, c)
    ratio = ca.if_else(sn2 < _SERIES, s * (1 + (1 - s**2) * th**2 / 6), ca.sin(s * th) / sn)
    return ca.cos(s * th) * u + ratio * (v - c * u)


# ----------------------------------------------------------------------------------------------------
# infinitesimal and error rotations (Sec 2.7, used by Ch 6)
# ----------------------------------------------------------------------------------------------------


@_guard(lambda q_BN, q_RN: (_unit_quat("q_BN", q_BN), _unit_quat("q_RN", q_RN)))
@dual((4,), (4,), out=(4,))
def quat_error(q_BN, q_RN):
    """Error quaternion ``q_BR``: the attitude of the body B relative to the reference R.

    ``q_BR = quat_compose(q_BN, quat_conj(q_RN))``, i.e. ``dcm_BR = dcm_BN @ dcm_RN^T``; its vector part
    is in body (and reference) components. No sign is chosen (use :func:`quat_positive` to report).

    Parameters
    ----------
    q_BN, q_RN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, unit, scalar first.

    Returns
    -------
    q_BR : shape ``(4,)`` or ``(n, 4)``. Canuto et al. (2018), Sec 2.7 and Sec 6.5 (error quaternion).
    """
    return quat_compose(q_BN, quat_conj(q_RN))


@_guard(lambda q_BN, q_RN: (_unit_quat("q_BN", q_BN), _unit_quat("q_RN", q_RN)))
@dual((4,), (4,), out=(3,))
def small_angle_error(q_BN, q_RN):
    """Small-angle attitude error vector ``theta_BR = 2 sign(q0) e`` of the error quaternion ``q_BR``.

    First-order relations (Sec 2.7): ``q_BR = (1, theta/2) + O(|theta|^2)``, ``dcm_BR = I - skew(theta) +
    O(|theta|^2)``, and ``theta = rotvec_from_quat(q_BR) + O(|theta|^3)`` (the exact rotation vector).
    The sign makes it the shortest error (q and -q give the same ``theta``).

    Parameters
    ----------
    q_BN, q_RN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, unit, scalar first.

    Returns
    -------
    theta_BR : shape ``(3,)`` or ``(n, 3)`` [rad], body components. Canuto et al. (2018), Sec 2.7 and 6.5.
    """
    q = quat_positive(quat_compose(q_BN, quat_conj(q_RN)))
    return 2 * q[1:4]


@_guard(lambda dcm_BN, dcm_RN: (check_orthogonal("dcm_BN", dcm_BN), check_orthogonal("dcm_RN", dcm_RN)))
@dual((3, 3), (3, 3), out=(3,))
def small_angle_error_dcm(dcm_BN, dcm_RN):
    """Small-angle attitude error vector from two DCMs: ``theta = vee(dcm_BR^T - dcm_BR) / 2``.

    With ``dcm_BR = dcm_BN @ dcm_RN^T`` this is exactly ``sin(a) e`` (``a``, ``e`` the error angle and
    axis), so it agrees with :func:`small_angle_error` and with the rotation vector to first order.

    Parameters
    ----------
    dcm_BN, dcm_RN : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``, rotations (numeric input checked).

    Returns
    -------
    theta_BR : shape ``(3,)`` or ``(n, 3)`` [rad], body components. Canuto et al. (2018), Sec 2.7.
    """
    D = ca.mtimes(dcm_BN, dcm_RN.T)
    return 0.5 * ca.vertcat(D[1, 2] - D[2, 1], D[2, 0] - D[0, 2], D[0, 1] - D[1, 0])


@dual((3,), out=(4,))
def quat_from_small_angle(theta):
    """Unit quaternion of an infinitesimal rotation: ``normalise((1, theta / 2))``.

    Inverse of :func:`small_angle_error` and equal to the exact ``quat_from_rotvec(theta)`` up to
    ``O(|theta|^3)`` (the vector part is ``theta/2 (1 - |theta|^2/8 + ...)``); defined for every
    ``theta``. This is the multiplicative update of MEKF-type filters and of the Ch 6 state predictor.

    Parameters
    ----------
    theta : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad].

    Returns
    -------
    dq : shape ``(4,)`` or ``(n, 4)``, unit, scalar first. Canuto et al. (2018), Sec 2.7.
    """
    p = ca.vertcat(1, theta / 2)
    return p / ca.sqrt(ca.dot(p, p))


@dual((3,), out=(3, 3))
def dcm_from_small_angle(theta):
    """First-order DCM of an infinitesimal rotation: ``I - skew(theta)`` (not orthogonal; error ``O(|theta|^2)``).

    Parameters
    ----------
    theta : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad].

    Returns
    -------
    shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.7 (infinitesimal rotations).
    """
    return ca.DM.eye(3) - skew(theta)


__all__ = [
    "QUAT_UNIT_TOL",
    "ORTHO_TOL",
    "skew",
    "vee",
    "triple_product",
    "vector_triple_product",
    "adjugate",
    "det3",
    "proj_parallel",
    "proj_normal",
    "orthogonality_error",
    "check_orthogonal",
    "quat_mul",
    "quat_conj",
    "quat_inv",
    "quat_compose",
    "quat_positive",
    "dcm_from_quat",
    "quat_from_dcm",
    "quat_rotate",
    "quat_kinematics_matrix",
    "check_unit_quaternion",
    "quat_normalize",
    "quat_from_axis_angle",
    "axis_angle_from_quat",
    "dcm_from_axis_angle",
    "quat_from_rotvec",
    "rotvec_from_quat",
    "quat_slerp",
    "great_circle_angle",
    "great_circle_arc",
    "quat_error",
    "small_angle_error",
    "small_angle_error_dcm",
    "quat_from_small_angle",
    "dcm_from_small_angle",
]
