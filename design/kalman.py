"""Steady-state Kalman **predictor** (Sec 13.7), checked against python-control ``dlqe``.

System ``x(i+1) = A x + B u + G w``, ``y = C x + v``, ``E[w w^T] = Qw``, ``E[v v^T] = Rv``, ``w, v`` white
and uncorrelated. The steady-state **prediction** covariance ``P = E[(x(i) - x_hat(i|i-1)) (...)^T]``
solves the filter DARE

    P = A P A^T + G Qw G^T - A P C^T (C P C^T + Rv)^-1 C P A^T,

and the predictor is ``x_hat(i+1|i) = A x_hat(i|i-1) + B u + Kp (y - C x_hat(i|i-1))`` with the
**predictor-form gain** ``Kp = A P C^T (C P C^T + Rv)^-1``. The filter (current-estimate) gain is
``M = P C^T (C P C^T + Rv)^-1`` and ``Kp = A M``.

``control.dlqe(A, G, C, Qw, Rv)`` returns ``(Kp, P, eig(A - Kp C))``: the **predictor form**, the same as
:func:`kalman_predictor` (checked in the tests to 1e-10).

Reference: Canuto et al. (2018), Sec 13.7 (Kalman filter and predictor); Anderson & Moore, *Optimal
Filtering* (1979), Ch 4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..symbolic.arrays import check_finite
from ..symbolic.errors import DesignError, ShapeError, SolverError
from .systems import controllability, observability


@dataclass(frozen=True)
class KalmanPredictor:
    """Steady-state Kalman predictor.

    Attributes
    ----------
    Kp : numpy.ndarray
        Predictor-form gain, shape ``(n, p)`` (what ``control.dlqe`` returns).
    M : numpy.ndarray
        Filter (measurement-update) gain ``P C^T (C P C^T + Rv)^-1``, shape ``(n, p)``.
    P : numpy.ndarray
        Steady-state one-step prediction error covariance, shape ``(n, n)``.
    P_filtered : numpy.ndarray
        Covariance after the measurement update ``(I - M C) P``.
    eigenvalues : numpy.ndarray
        Of ``A - Kp C`` (the prediction error dynamics), complex, shape ``(n,)``.
    form : str
        ``"predictor"``.
    """

    Kp: np.ndarray
    M: np.ndarray
    P: np.ndarray
    P_filtered: np.ndarray
    eigenvalues: np.ndarray
    form: str = "predictor"


def _check_covariance(name: str, Q, what: str) -> None:
    """A covariance must be symmetric positive semi-definite (to round-off)."""
    scale = max(float(np.max(np.abs(Q))), 1e-300)
    if np.max(np.abs(Q - Q.T)) > 1e-9 * scale:
        raise DesignError(
            f"{name}: the {what} covariance must be symmetric (max |Q - Q^T| = {np.max(np.abs(Q - Q.T)):.3g})"
        )
    ev = np.linalg.eigvalsh(0.5 * (Q + Q.T))
    if ev.min() < -1e-12 * scale:
        raise DesignError(
            f"{name}: the {what} covariance must be positive semi-definite, its smallest eigenvalue is {ev.min():.3g}"
        )


def kalman_predictor(A, G, C, Qw, Rv) -> KalmanPredictor:
    """Steady-state Kalman predictor gain (predictor form) from the filter DARE.

    Parameters
    ----------
    A : array_like
        Shape ``(n, n)``.
    G : array_like
        Process-noise input matrix, shape ``(n, q)``.
    C : array_like
        Shape ``(p, n)``.
    Qw : array_like
        Process-noise covariance per step, shape ``(q, q)``, symmetric ``>= 0``.
    Rv : array_like
        Measurement-noise covariance, shape ``(p, p)``, symmetric ``> 0``.

    Returns
    -------
    KalmanPredictor

    Raises
    ------
    DesignError
        ``(A, C)`` not detectable or ``(A, G Qw^1/2)`` with an unreachable unit-circle mode (no stabilising
        solution), ``Rv`` not positive definite.
    SolverError
        The Riccati solver failed.
    """
    A = check_finite("A", A)
    n = A.shape[0]
    G = check_finite("G", G).reshape(n, -1)
    C = check_finite("C", C).reshape(-1, n)
    Qw = np.atleast_2d(check_finite("Qw", Qw))
    Rv = np.atleast_2d(check_finite("Rv", Rv))
    if Qw.shape != (G.shape[1], G.shape[1]):
        raise ShapeError(f"Qw: expected shape ({G.shape[1]}, {G.shape[1]}) like G's columns, got {Qw.shape}")
    if Rv.shape != (C.shape[0], C.shape[0]):
        raise ShapeError(f"Rv: expected shape ({C.shape[0]}, {C.shape[0]}) like C's rows, got {Rv.shape}")
    if np.linalg.eigvalsh(0.5 * (Rv + Rv.T)).min() <= 0:
        raise DesignError("Rv: the measurement-noise covariance must be positive definite")
    _check_covariance("Qw", Qw, "process-noise")
    ob = observability(A, C)
    if not ob.full:
        ev = ob.weakest_mode
        if abs(ev) >= 1 - 1e-9:
            raise DesignError(f"(A, C) is not detectable: {ob.describe()}")
    Q = G @ Qw @ G.T
    ctr = controllability(A, G @ sla.sqrtm(0.5 * (Qw + Qw.T)).real)
    if not ctr.full and abs(abs(ctr.weakest_mode) - 1) < 1e-9:
        raise DesignError(
            f"(A, G Qw^1/2) has an unreachable mode on the unit circle ({ctr.describe()}); the noise design must "
            "excite every marginal mode (add noise to that state)"
        )
    try:
        P = sla.solve_discrete_are(A.T, C.T, Q, Rv)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"kalman_predictor: discrete Riccati solver failed ({exc})", status=str(exc)) from None
    P = 0.5 * (P + P.T)
    Sinv = np.linalg.inv(C @ P @ C.T + Rv)
    M = P @ C.T @ Sinv
    Kp = A @ M
    ev = np.linalg.eigvals(A - Kp @ C)
    if np.max(np.abs(ev)) >= 1:
        raise SolverError("kalman_predictor: the Riccati solution is not stabilising", status="not stabilising")
    Pf = (np.eye(n) - M @ C) @ P
    return KalmanPredictor(Kp, M, P, 0.5 * (Pf + Pf.T), ev)


__all__ = ["KalmanPredictor", "kalman_predictor"]
