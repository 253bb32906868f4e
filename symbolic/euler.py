"""Euler angles, all 12 sequences both ways (Canuto et al. 2018, Sec 2.6).

Convention. A sequence ``seq = "ijk"`` (digits 1..3, consecutive digits different) names the axes of the
three rotations **in the order they are made**; ``angles = (a0, a1, a2)`` come in that order. Each is a
**passive** elementary rotation ``R_n(a)`` (:func:`elementary_dcm`), so

    dcm_BN = R_k(a2) @ R_j(a1) @ R_i(a0)

``seq = "321"`` is the aerospace yaw-pitch-roll: ``dcm_BN = R1(roll) @ R2(pitch) @ R3(yaw)`` with
``angles = (yaw, pitch, roll)``. The six Tait-Bryan sequences have three different axes (``"123"``,
``"132"``, ``"213"``, ``"231"``, ``"312"``, ``"321"``); the six proper Euler sequences repeat the first
axis (``"121"``, ``"131"``, ``"212"``, ``"232"``, ``"313"``, ``"323"``).

In quaternions, ``q_BN = qa_i(a0) * qa_j(a1) * qa_k(a2)`` (Hamilton products of ``qa_n(a) = (cos(a/2),
sin(a/2) e_n)``). With SciPy (through :mod:`emcraft.symbolic.rotation_interop`) the same angles are
the **intrinsic** sequence of upper-case axes: ``Rotation.from_euler("ZYX", angles)`` is
``to_scipy(quat_from_euler(angles, "321"))`` and its matrix is ``dcm_BN.T``.

Ranges returned by :func:`euler_from_dcm` / :func:`euler_from_quat`: ``a0, a2`` in ``(-pi, pi]``;
``a1`` in ``[-pi/2, pi/2]`` (Tait-Bryan) or ``[0, pi]`` (proper Euler).

Gimbal lock. When the middle angle is within :data:`GIMBAL_LOCK_TOL` of a singular value (``+-pi/2``
Tait-Bryan, ``0`` or ``pi`` proper), the first and last axes coincide and only ``a0 + a2`` or ``a0 - a2``
is defined: the functions then return ``a2 = 0`` and put the whole rotation about that axis into
``a0``. Away from it the angles are computed by the half-sum / half-difference method of Bernardes and
Viollet (2022), which is accurate to machine precision arbitrarily close to the singularity, so the
round trip ``dcm_from_euler(euler_from_dcm(M)) = M`` holds everywhere.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .arrays import as_batch, dual
from .attitude import _guard, _unit_quat, adjugate, check_orthogonal, det3, quat_from_dcm, quat_mul
from .errors import InputError

EULER_SEQUENCES = (
    "123",
    "132",
    "213",
    "231",
    "312",
    "321",
    "121",
    "131",
    "212",
    "232",
    "313",
    "323",
)
"""The 12 valid sequences: six Tait-Bryan (three different axes) and six proper Euler (first = last)."""

GIMBAL_LOCK_TOL = 1e-13
"""Distance [rad] of the middle angle from its singular value below which the lock convention applies.

In the lock branch the DCM round-trip error is at most about this distance; outside it the regular
formula is accurate to machine precision (the Euler angles themselves lose ``eps / distance``)."""


def _parse(seq) -> tuple[int, int, int]:
    if not isinstance(seq, str) or seq not in EULER_SEQUENCES:
        raise InputError(
            f"seq: expected one of the 12 Euler sequences {', '.join(EULER_SEQUENCES)} (a string of axis "
            f"digits in the order the rotations are made, e.g. '321' for yaw-pitch-roll), got {seq!r}"
        )
    return int(seq[0]) - 1, int(seq[1]) - 1, int(seq[2]) - 1


def _levi(i: int, j: int, k: int) -> int:
    return (i - j) * (j - k) * (k - i) // 2


def _axis(axis) -> int:
    if axis not in (1, 2, 3):
        raise InputError(f"axis: expected 1, 2 or 3 (the frame axis of the rotation), got {axis!r}")
    return int(axis) - 1


@dual((), out=(3, 3))
def elementary_dcm(angle, axis: int = 3):
    """Passive elementary rotation ``R_axis(angle)``: the DCM of a frame turned by ``angle`` about ``axis``.

    ``R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]`` (and cyclically), i.e.
    ``cos(a) I + (1 - cos(a)) e e^T - sin(a) skew(e)``.

    Parameters
    ----------
    angle : array_like or casadi
        Shape ``()`` or ``(n,)`` [rad].
    axis : {1, 2, 3}
        Static.

    Returns
    -------
    Shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.6.
    """
    n = _axis(axis)
    c, s = ca.cos(angle), ca.sin(angle)
    rows = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    a, b = (n + 1) % 3, (n + 2) % 3
    rows[a][a] = c
    rows[b][b] = c
    rows[a][b] = s
    rows[b][a] = -s
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


def _guard_seq(*args, **kwargs):
    seq = args[1] if len(args) > 1 else kwargs.get("seq", "321")
    _parse(seq)


@_guard(_guard_seq)
@dual((3,), out=(3, 3))
def dcm_from_euler(angles, seq: str = "321"):
    """Passive DCM ``dcm_BN = R_k(a2) @ R_j(a1) @ R_i(a0)`` of Euler angles, ``seq = "ijk"``.

    Parameters
    ----------
    angles : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad], in the order the rotations are made (``"321"``: yaw, pitch,
        roll).
    seq : str
        One of :data:`EULER_SEQUENCES` (static); anything else raises :class:`InputError`.

    Returns
    -------
    dcm_BN : shape ``(3, 3)`` or ``(n, 3, 3)``. Canuto et al. (2018), Sec 2.6.
    """
    i, j, k = _parse(seq)
    return ca.mtimes(
        elementary_dcm(angles[2], k + 1), ca.mtimes(elementary_dcm(angles[1], j + 1), elementary_dcm(angles[0], i + 1))
    )


def _qa(angle, n: int):
    e = [0, 0, 0]
    e[n] = ca.sin(angle / 2)
    return ca.vertcat(ca.cos(angle / 2), e[0], e[1], e[2])


@_guard(_guard_seq)
@dual((3,), out=(4,))
def quat_from_euler(angles, seq: str = "321"):
    """Quaternion ``q_BN = qa_i(a0) * qa_j(a1) * qa_k(a2)`` of Euler angles (``dcm_from_quat`` of it is
    :func:`dcm_from_euler`).

    Parameters
    ----------
    angles : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad], in the order the rotations are made.
    seq : str
        One of :data:`EULER_SEQUENCES` (static).

    Returns
    -------
    q_BN : shape ``(4,)`` or ``(n, 4)``, unit, scalar first (sign not normalised). Canuto et al. (2018),
        Sec 2.6.
    """
    i, j, k = _parse(seq)
    return quat_mul(quat_mul(_qa(angles[0], i), _qa(angles[1], j)), _qa(angles[2], k))


def _wrap(a):
    """Wrap an angle of ``(-2 pi, 2 pi]`` (or ``(-3pi, 3pi]``) into ``(-pi, pi]``."""
    a = ca.if_else(a > math.pi, a - 2 * math.pi, a)
    return ca.if_else(a <= -math.pi, a + 2 * math.pi, a)


def _euler_from_quat(q, seq):
    i, j, k = _parse(seq)
    proper = i == k
    if proper:
        l = 3 - i - j
        sigma = _levi(i, j, l)
        a, b, c, d = q[0], q[i + 1], q[j + 1], sigma * q[l + 1]
    else:
        sigma = _levi(i, j, k)
        a, b = q[0] + q[j + 1], q[i + 1] + sigma * q[k + 1]
        c, d = q[0] - q[j + 1], q[i + 1] - sigma * q[k + 1]
    hab = ca.sqrt(a**2 + b**2)
    hcd = ca.sqrt(c**2 + d**2)
    ssum = ca.atan2(b, a)  # (a0 + a2) / 2
    sdif = ca.atan2(d, c)  # (a0 - a2) / 2
    if proper:  # (a, b) ~ cos(a1/2), (c, d) ~ sin(a1/2)
        x = 2 * ca.atan2(hcd, hab)  # a1 in [0, pi]
        lo, hi = ssum, sdif  # the defined combination at a1 = 0 and at a1 = pi
    else:  # (a, b) ~ sin(a1/2 + pi/4), (c, d) ~ cos(a1/2 + pi/4)
        x = 2 * ca.atan2(hab, hcd)  # a1 + pi/2 in [0, pi]
        lo, hi = sdif, ssum  # at a1 = -pi/2 and at a1 = +pi/2
    lock_lo = x < GIMBAL_LOCK_TOL
    lock_hi = x > math.pi - GIMBAL_LOCK_TOL
    a0 = ca.if_else(lock_lo, 2 * lo, ca.if_else(lock_hi, 2 * hi, ssum + sdif))
    a2 = ca.if_else(lock_lo + lock_hi, 0, ssum - sdif)
    a0 = _wrap(_wrap(a0))
    a2 = _wrap(a2)
    if proper:
        a1 = x
    else:
        a1 = x - math.pi / 2
        a2 = sigma * a2
    return ca.vertcat(a0, a1, a2)


@_guard(lambda q_BN, *a, **k: (_unit_quat("q_BN", q_BN), _guard_seq(q_BN, *a, **k)))
@dual((4,), out=(3,))
def euler_from_quat(q_BN, seq: str = "321"):
    """Euler angles of a quaternion for any of the 12 sequences, with the gimbal lock handled explicitly.

    Parameters
    ----------
    q_BN : array_like or casadi
        Shape ``(4,)`` or ``(n, 4)``, unit, scalar first (``q`` and ``-q`` give the same angles).
    seq : str
        One of :data:`EULER_SEQUENCES` (static).

    Returns
    -------
    angles : shape ``(3,)`` or ``(n, 3)`` [rad]: ``a0, a2`` in ``(-pi, pi]``; ``a1`` in ``[-pi/2, pi/2]``
        (Tait-Bryan) or ``[0, pi]`` (proper). At gimbal lock (see the module notes) ``a2 = 0``.

    Notes
    -----
    Half-sum ``(a0 + a2)/2 = atan2(b, a)`` and half-difference ``(a0 - a2)/2 = atan2(d, c)`` from linear
    combinations ``(a, b, c, d)`` of the quaternion components; the middle angle is
    ``2 atan2(|(c, d)|, |(a, b)|)`` (minus ``pi/2`` for Tait-Bryan). Bernardes & Viollet, "Quaternion to
    Euler angles conversion: a direct, general and computationally efficient method", PLoS ONE 17(11),
    2022, adapted to passive rotations; Canuto et al. (2018), Sec 2.6.
    """
    return _euler_from_quat(q_BN, seq)


@_guard(lambda dcm_BN, *a, **k: (check_orthogonal("dcm_BN", dcm_BN), _guard_seq(dcm_BN, *a, **k)))
@dual((3, 3), out=(3,))
def euler_from_dcm(dcm_BN, seq: str = "321"):
    """Euler angles of a passive DCM for any of the 12 sequences (inverse of :func:`dcm_from_euler`).

    Computed as ``euler_from_quat(quat_from_dcm(dcm_BN), seq)``: Shepperd's method then the half-angle
    method, both accurate to machine precision everywhere; gimbal lock as in the module notes (``a2 = 0``).

    Parameters
    ----------
    dcm_BN : array_like or casadi
        Shape ``(3, 3)`` or ``(n, 3, 3)``, a rotation (numeric input checked: :class:`OrthogonalityError`).
    seq : str
        One of :data:`EULER_SEQUENCES` (static).

    Returns
    -------
    angles : shape ``(3,)`` or ``(n, 3)`` [rad], ranges as :func:`euler_from_quat`. Canuto et al. (2018),
        Sec 2.6.
    """
    _parse(seq)
    return _euler_from_quat(quat_from_dcm(dcm_BN), seq)


@_guard(_guard_seq)
@dual((3,), out=(3, 3))
def euler_rate_matrix(angles, seq: str = "321"):
    """Matrix ``W(angles)`` of the Euler-angle kinematics: ``omega_BN_B = W @ d(angles)/dt``.

    Columns: ``R_k(a2) R_j(a1) e_i``, ``R_k(a2) e_j``, ``e_k`` (each angle rate about its own axis,
    carried into body components by the rotations that follow it). ``det(W) = +-cos(a1)`` (Tait-Bryan)
    or ``+-sin(a1)`` (proper Euler): singular at the gimbal lock.

    Parameters
    ----------
    angles : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad], in the order the rotations are made.
    seq : str
        One of :data:`EULER_SEQUENCES` (static).

    Returns
    -------
    W : shape ``(3, 3)`` or ``(n, 3, 3)`` [-]. Canuto et al. (2018), Sec 2.6 and Sec 6.3 (Euler kinematics).
    """
    i, j, k = _parse(seq)
    e = [ca.DM([1.0 if m == n else 0.0 for m in range(3)]) for n in range(3)]
    Rk = elementary_dcm(angles[2], k + 1)
    Rj = elementary_dcm(angles[1], j + 1)
    return ca.horzcat(ca.mtimes(Rk, ca.mtimes(Rj, e[i])), ca.mtimes(Rk, e[j]), e[k])


def _check_rates(angles, omega_BN_B, seq="321"):
    _parse(seq)
    b, _ = as_batch("angles", angles, (3,))
    as_batch("omega_BN_B", omega_BN_B, (3,))
    i, j, k = _parse(seq)
    d = np.abs(np.cos(b[:, 1])) if i != k else np.abs(np.sin(b[:, 1]))
    if np.any(d < 1e-12):
        n = int(np.argmin(d))
        raise InputError(
            f"angles: at the gimbal lock of sequence {seq} (middle angle {b[n, 1]:.12g} rad at batch index {n}) the "
            "Euler-angle rates are undefined; propagate the attitude as a quaternion instead"
        )


@_guard(_check_rates)
@dual((3,), (3,), out=(3,))
def euler_rates(angles, omega_BN_B, seq: str = "321"):
    """Euler-angle rates from the body angular rate: ``d(angles)/dt = W^-1 omega_BN_B``.

    Computed as ``adjugate(W) @ omega / det(W)`` (closed form, branch-free); numeric input at the gimbal
    lock (``|det W| < 1e-12``) raises :class:`InputError`, CasADi input divides by zero there.

    Parameters
    ----------
    angles : array_like or casadi
        Shape ``(3,)`` or ``(n, 3)`` [rad].
    omega_BN_B : array_like or casadi
        Angular rate of B relative to N in body components [rad/s], ``(3,)`` or ``(n, 3)``.
    seq : str
        One of :data:`EULER_SEQUENCES` (static).

    Returns
    -------
    Shape ``(3,)`` or ``(n, 3)`` [rad/s]. Canuto et al. (2018), Sec 2.6 and Sec 6.3 (Euler kinematics).
    """
    W = euler_rate_matrix(angles, seq)
    return ca.mtimes(adjugate(W), omega_BN_B) / det3(W)


def is_gimbal_lock(angles, seq: str = "321", tol: float = GIMBAL_LOCK_TOL):
    """Whether Euler angles are at the gimbal lock of their sequence (numeric).

    Parameters
    ----------
    angles : array_like
        Shape ``(3,)`` or ``(n, 3)`` [rad].
    seq : str
        One of :data:`EULER_SEQUENCES`.
    tol : float
        Distance [rad] of the middle angle from ``+-pi/2`` (Tait-Bryan) or ``0, pi`` (proper Euler).

    Returns
    -------
    bool or numpy.ndarray of bool, shape ``()`` or ``(n,)``. Canuto et al. (2018), Sec 2.6.
    """
    i, j, k = _parse(seq)
    b, batched = as_batch("angles", angles, (3,))
    a1 = b[:, 1]
    if i == k:
        d = np.minimum(np.abs(np.sin(a1 / 2)), np.abs(np.cos(a1 / 2))) * 2
    else:
        d = np.abs(np.cos(a1))
    out = d < tol
    return out if batched else bool(out[0])


__all__ = [
    "EULER_SEQUENCES",
    "GIMBAL_LOCK_TOL",
    "elementary_dcm",
    "dcm_from_euler",
    "quat_from_euler",
    "euler_from_quat",
    "euler_from_dcm",
    "is_gimbal_lock",
    "euler_rate_matrix",
    "euler_rates",
]
