"""Finite-horizon, time-varying linear-quadratic regulation (Canuto et al. 2018, Ch 13).

For a discrete time-varying system ``x(k+1) = A x(k) + B(k) u(k)`` with the cost
``sum_k x' Q x + u' R u`` (terminal weight ``Q``), the Riccati difference equation run backwards,

    K(k) = (R + B(k)' P B(k))^-1 B(k)' P A,      P <- Q + A' P (A - B(k) K(k)),

gives the optimal gains ``u(k) = -K(k) x(k)``. Run over a horizon longer than the time of interest
(plus one period of a periodic ``B(k)``), the gains at the start no longer depend on the terminal weight:
the periodic-like schedule used for magnetic attitude control with a field that turns along the orbit.
"""

from __future__ import annotations

import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.errors import DesignError, ShapeError


def time_varying_lqr(A, B_seq, Q, R) -> np.ndarray:
    """Gains of the finite-horizon LQR by the backward Riccati difference equation.

    Parameters
    ----------
    A : array_like, (n, n)
        State matrix (time invariant).
    B_seq : array_like, (N, n, m)
        Input matrix at each of the ``N`` steps.
    Q : array_like, (n, n)
        State weight (symmetric, positive semidefinite), also the terminal weight.
    R : array_like, (m, m)
        Input weight (symmetric, positive definite).

    Returns
    -------
    numpy.ndarray, (N, m, n)
        ``K(k)`` with ``u(k) = -K(k) x(k)``.

    Raises
    ------
    ShapeError
        Inconsistent shapes.
    DesignError
        ``R`` not positive definite, or the recursion went non-finite (raise ``R``).

    Notes
    -----
    Canuto et al. (2018), Ch 13 (LQ control); Anderson & Moore, *Optimal Control* (1990), Ch 2.
    """
    A = check_finite("A", A)
    Bs = check_finite("B_seq", B_seq)
    Q = check_finite("Q", Q)
    R = check_finite("R", R)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ShapeError(f"A: expected a square (n, n) matrix, got {A.shape}")
    n = A.shape[0]
    if Bs.ndim != 3 or Bs.shape[1] != n:
        raise ShapeError(f"B_seq: expected (N, {n}, m), got {Bs.shape}")
    m = Bs.shape[2]
    if Q.shape != (n, n) or R.shape != (m, m):
        raise ShapeError(f"Q: expected ({n}, {n}) and R ({m}, {m}), got {Q.shape} and {R.shape}")
    if np.min(np.linalg.eigvalsh((R + R.T) / 2)) <= 0:
        raise DesignError("R: the input weight must be positive definite (every input costs something)")
    P = (Q + Q.T) / 2
    K = np.zeros((Bs.shape[0], m, n))
    for k in range(Bs.shape[0] - 1, -1, -1):
        B = Bs[k]
        BP = B.T @ P
        Kk = np.linalg.solve(R + BP @ B, BP @ A)
        P = Q + A.T @ P @ (A - B @ Kk)
        P = (P + P.T) / 2
        K[k] = Kk
    if not np.all(np.isfinite(K)):
        raise DesignError("time_varying_lqr: the Riccati recursion went non-finite; raise R or lower Q")
    return K


__all__ = ["time_varying_lqr"]
