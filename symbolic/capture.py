"""The EMC capture loop of a suspended (or floated) test body: shared by the RIG and the accelerometer.

A body held by a feedback loop at the null of a position pickoff obeys, per degree of freedom,

    theta'' = -a1 theta' - a0 theta + u + d

(``a1`` viscous damping rate [1/s], ``a0`` stiffness rate [1/s^2], negative for the destabilising
electrostatic stiffness of an accelerometer; ``u`` the commanded acceleration, ``d`` the acceleration to be
measured: the gyroscopic torque of a RIG over its gimbal inertia, minus the cage's non-gravitational
acceleration for an accelerometer). Embedded model at period ``T`` (exact ZOH of the ``u + d`` held
over the period), with a dynamic-feedback noise-estimator state ``xn`` that makes ``d`` a double
integrator (Canuto et al. 2018, Sec 8.3 and Ch 14):

    xc(i+1) = Ac xc + Bc (u + d) + (l_theta, l_omega) e_m,   d(i+1) = d + xn + l_d e_m,   xn(i+1) = xn + l_n e_m

``e_m = theta_meas - theta_hat``; control law with disturbance rejection ``u = -K xc_hat - d_hat``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import expm

from .arrays import check_finite
from .errors import InputError, ShapeError


def _vec(name: str, v, n: int) -> np.ndarray:
    a = check_finite(name, v).reshape(-1)
    if a.size != n:
        raise ShapeError(f"{name}: expected {n} gains, got {a.size}")
    return a


@dataclass(frozen=True)
class CaptureEmbeddedModel:
    """Discrete embedded model of one capture-loop axis, see the module docstring.

    Attributes
    ----------
    T : float
        Period [s].
    a1, a0 : float
        Damping rate [1/s] and stiffness rate [1/s^2] of the embedded model.
    Ac : numpy.ndarray, (2, 2)
    Bc : numpy.ndarray, (2,)
        Response of ``(theta, theta')`` to a unit acceleration held over ``T``.
    A : numpy.ndarray, (4, 4)
        Full embedded model ``(theta, theta', d, xn)``.
    C : numpy.ndarray, (4,)
        Output row (``theta``).
    """

    T: float
    a1: float
    a0: float
    Ac: np.ndarray
    Bc: np.ndarray
    A: np.ndarray
    C: np.ndarray

    @staticmethod
    def matrices(T: float, a1: float, a0: float):
        """``(Ac, Bc, A, C)`` by exact ZOH (one matrix exponential); checks ``T > 0``, finite rates."""
        if not np.isfinite(T) or T <= 0:
            raise InputError(f"T: expected a period > 0 [s], got {T}")
        if not (np.isfinite(a1) and np.isfinite(a0)) or a1 < 0:
            raise InputError(f"a1, a0: expected finite rates with damping a1 >= 0, got {a1}, {a0}")
        Acont = np.array([[0.0, 1.0, 0.0], [-a0, -a1, 1.0], [0.0, 0.0, 0.0]])
        E = expm(Acont * T)
        Ac, Bc = E[:2, :2], E[:2, 2]
        A = np.zeros((4, 4))
        A[:2, :2] = Ac
        A[:2, 2] = Bc
        A[2, 2] = A[2, 3] = A[3, 3] = 1.0
        return Ac, Bc, A, np.array([1.0, 0.0, 0.0, 0.0])

    @classmethod
    def build(cls, T: float, a1: float = 0.0, a0: float = 0.0) -> CaptureEmbeddedModel:
        """Embedded model of ``theta'' = -a1 theta' - a0 theta + u + d`` at period ``T`` [s]."""
        return cls(float(T), float(a1), float(a0), *cls.matrices(T, a1, a0))

    def predictor_matrix(self, L) -> np.ndarray:
        """State matrix ``A - L C`` of the prediction error for ``L = (l_theta, l_omega, l_d, l_n)``."""
        return self.A - np.outer(_vec("L", L, 4), self.C)

    def control_matrix(self, K) -> np.ndarray:
        """State matrix ``Ac - Bc K`` of the control loop for ``K = (k_theta, k_omega)``."""
        return self.Ac - np.outer(self.Bc, _vec("K", K, 2))

    def check_gains(self, L, K) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(L, K)`` as arrays after checking both loops are stable (typed error otherwise)."""
        L, K = _vec("L", L, 4), _vec("K", K, 2)
        rho = np.max(np.abs(np.linalg.eigvals(self.predictor_matrix(L))))
        if rho >= 1:
            raise InputError(f"L: the prediction loop is unstable (spectral radius {rho:.6g} >= 1); redesign the gains")
        rho = np.max(np.abs(np.linalg.eigvals(self.control_matrix(K))))
        if rho >= 1:
            raise InputError(f"K: the control loop is unstable (spectral radius {rho:.6g} >= 1); redesign the gains")
        return L, K

    def step(self, z, y, L, K):
        """CasADi expressions of one EMC step: ``(z_next, a, e_m)``.

        ``z = (theta_hat, theta_hat', d_hat, xn)`` (4 x 1), ``y`` the measured ``theta``; ``a`` is the
        commanded acceleration ``-K xc_hat - d_hat`` computed from the prediction ``z`` (usable before
        ``y`` arrives), ``z_next`` the one-step prediction.
        """
        a = -ca.dot(ca.DM(K), z[0:2]) - z[2]
        e_m = y - z[0]
        z_next = ca.mtimes(ca.DM(self.A), z) + ca.vertcat(ca.DM(self.Bc) * a, 0, 0) + ca.DM(L) * e_m
        return z_next, a, e_m

    def closed_loop(self, L, K, a1_true: float | None = None, a0_true: float | None = None):
        """Linear closed loop of the ideal plant (exact ZOH, true rates) with this EMC step.

        State ``(theta, theta', z)`` (6); inputs ``(d, v)`` (disturbance acceleration held over the period,
        pickoff noise); outputs ``(d_hat, a)`` (disturbance estimate, commanded acceleration).

        Returns
        -------
        A (6, 6), B (6, 2), C (2, 6), D (2, 2) numpy arrays. Canuto et al. (2018) Ch 14 (error loop).
        """
        L, K = _vec("L", L, 4), _vec("K", K, 2)
        Acp, Bcp, _, _ = self.matrices(
            self.T, self.a1 if a1_true is None else a1_true, self.a0 if a0_true is None else a0_true
        )
        A = np.zeros((6, 6))
        B = np.zeros((6, 2))
        ka = np.concatenate([np.zeros(2), -K, [-1.0, 0.0]])
        A[:2, :2] = Acp
        A[:2] += np.outer(Bcp, ka)
        B[:2, 0] = Bcp
        A[2:, 2:] = self.A
        A[2:4] += np.outer(self.Bc, ka)
        A[2:, 0] += L
        A[2:, 2] -= L
        B[2:, 1] = L
        C = np.zeros((2, 6))
        C[0, 4] = 1.0
        C[1] = ka
        return A, B, C, np.zeros((2, 2))


__all__ = ["CaptureEmbeddedModel"]
