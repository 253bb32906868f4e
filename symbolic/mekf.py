"""Multiplicative extended Kalman filter (MEKF) of attitude and gyro bias, and Farrenkopf's steady state.

The onboard filter of Lefferts, Markley & Shuster (JGCD 5(5) 1982), as in Markley & Crassidis,
*Fundamentals of Spacecraft Attitude Determination and Control* (2014), Sec. 6.2, with the conventions
of :mod:`emcraft.symbolic.attitude`:

- state: the attitude ``q_BN`` (scalar first) and the gyro bias ``beta_B`` [rad/s]; gyro model
  ``omega_meas = omega_BN_B + beta + eta_v``, ``d beta / dt = eta_u`` (angle random walk intensity
  ``sigma_v^2`` [rad^2/s], rate random walk intensity ``sigma_u^2`` [rad^2/s^3]);
- error state ``(dtheta, dbeta)``: ``q_BN = quat_compose(quat_from_small_angle(dtheta), q_BN_hat)``
  (error rotation in the estimated body axes, the convention of
  :func:`~emcraft.symbolic.attitude.small_angle_error` and of the star-tracker error model),
  ``dbeta = beta - beta_hat``; error dynamics ``dtheta' = -omega_hat x dtheta - dbeta - eta_v``;
- propagation over one period ``T`` with the mean measured rate ``omega_meas`` of the (integrating) gyro:
  ``q(k+1) = quat_compose(quat_from_rotvec(T (omega_meas - beta_hat)), q(k))``,
  ``Phi = [[R(-T omega_hat), -T I], [0, I]]`` (first order in ``T`` for the coupling),
  ``Qd`` = Farrenkopf's exact covariance per axis (:func:`farrenkopf_process_noise`);
- update with a star-tracker attitude ``q_BN_meas`` of error covariance ``R_B`` (body axes):
  residual ``z = small_angle_error(q_BN_meas, q_BN_hat)``, ``H = [I, 0]``, Joseph-form covariance,
  multiplicative reset ``q = quat_compose(quat_from_small_angle(dtheta), q_hat)``, ``beta += dbeta``.

:class:`Mekf` builds the step as one CasADi ``Function`` (usable in generated C or inside a closed loop)
and rolls it over a data set with ``mapaccum`` (:meth:`Mekf.run`, numpy in and out).

Farrenkopf (J. Guidance and Control 1(4) 1978) gave the steady-state accuracy of this filter on one
axis at small rates: the 2-state ``(angle error, bias error)`` Kalman filter of the discrete model
``theta(k+1) = theta - T dbeta + w_theta``, ``dbeta(k+1) = dbeta + w_beta``, ``y = theta + v`` with
``var(v) = sigma_n^2``. :func:`farrenkopf_steady_state` solves that Riccati equation exactly (pre- and
post-update variances); :func:`farrenkopf_continuous` is its closed form for ``T -> 0`` (continuous
measurement of intensity ``sigma_n^2 T``):

    sigma_theta^2 = sigma_n sqrt(T) sqrt(sigma_v^2 + 2 sigma_u sigma_n sqrt(T)),
    sigma_beta^2  = sigma_u sqrt(sigma_v^2 + 2 sigma_u sigma_n sqrt(T))

(Markley & Crassidis 2014, Sec. 6.2.4; Canuto et al. 2018, Sec 6.5 compare the EMC state predictor with
this filter).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.linalg import solve_discrete_are

from .arrays import check_finite
from .attitude import (
    check_unit_quaternion,
    dcm_from_quat,
    quat_compose,
    quat_from_rotvec,
    quat_from_small_angle,
    small_angle_error,
)
from .errors import InputError, ShapeError, SolverError
from .sensor_errors import random_walk_increment_cov


def _pos(name: str, v, allow_zero: bool = True) -> float:
    a = check_finite(name, v)
    if a.ndim != 0:
        raise ShapeError(f"{name}: expected a scalar, got shape {a.shape}")
    if a < 0 or (a == 0 and not allow_zero):
        raise InputError(f"{name}: expected a value {'>=' if allow_zero else '>'} 0, got {float(a)}")
    return float(a)


def farrenkopf_process_noise(sigma_v: float, sigma_u: float, T: float) -> np.ndarray:
    """Per-axis discrete process-noise covariance of the error state ``(dtheta, dbeta)`` over ``T``.

    Parameters
    ----------
    sigma_v : float
        Angle random walk, ``sqrt`` of the rate-noise intensity [rad/s^(1/2)].
    sigma_u : float
        Rate random walk, ``sqrt`` of the bias-drift intensity [rad/s^(3/2)].
    T : float
        Period [s].

    Returns
    -------
    numpy.ndarray, shape (2, 2)
        ``[[sigma_v^2 T + sigma_u^2 T^3/3, -sigma_u^2 T^2/2], [-sigma_u^2 T^2/2, sigma_u^2 T]]``: the
        increment covariance of :func:`emcraft.symbolic.sensor_errors.random_walk_increment_cov` with the
        sign of the angle error (``dtheta' = -dbeta - eta_v``). Farrenkopf (1978).
    """
    sv, su, T = _pos("sigma_v", sigma_v), _pos("sigma_u", sigma_u), _pos("T", T, False)
    Q = random_walk_increment_cov(sv**2, su**2, T)
    Q[0, 1] = Q[1, 0] = -Q[0, 1]
    return Q


@dataclass(frozen=True)
class FarrenkopfSteadyState:
    """Steady-state accuracy of the one-axis gyro + attitude-sensor Kalman filter.

    Attributes
    ----------
    attitude_pre, attitude_post : float
        Standard deviation of the angle error before / after a measurement update [rad].
    bias_pre, bias_post : float
        Standard deviation of the bias error [rad/s].
    P_pre, P_post : numpy.ndarray
        The ``(2, 2)`` covariances of ``(dtheta, dbeta)``.
    gain : numpy.ndarray
        Filter gain ``P_pre H^T (H P_pre H^T + sigma_n^2)^-1``, shape ``(2,)``.
    """

    attitude_pre: float
    attitude_post: float
    bias_pre: float
    bias_post: float
    P_pre: np.ndarray
    P_post: np.ndarray
    gain: np.ndarray


def farrenkopf_steady_state(sigma_v: float, sigma_u: float, sigma_n: float, T: float) -> FarrenkopfSteadyState:
    """Farrenkopf's steady-state filter accuracy: exact solution of the one-axis discrete Riccati equation.

    Parameters
    ----------
    sigma_v : float
        Gyro angle random walk [rad/s^(1/2)] (ARW in deg/sqrt(h) times ``pi/180/60``).
    sigma_u : float
        Gyro rate random walk [rad/s^(3/2)].
    sigma_n : float
        Attitude-sensor noise per axis, 1 sigma [rad].
    T : float
        Measurement (and propagation) period [s].

    Returns
    -------
    FarrenkopfSteadyState

    Raises
    ------
    InputError
        ``sigma_n <= 0`` (no measurement noise: the filter is not defined) or negative sigmas.
    SolverError
        The Riccati solver failed (e.g. ``sigma_v = sigma_u = 0``: nothing to estimate).

    Notes
    -----
    Farrenkopf, J. Guidance and Control 1(4) 1978; Markley & Crassidis (2014), Sec. 6.2.4.
    """
    sn = _pos("sigma_n", sigma_n, False)
    Q = farrenkopf_process_noise(sigma_v, sigma_u, T)
    F = np.array([[1.0, -T], [0.0, 1.0]])
    H = np.array([[1.0, 0.0]])
    try:
        P = solve_discrete_are(F.T, H.T, Q, np.array([[sn**2]]))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"farrenkopf_steady_state: Riccati solver failed ({exc})", status=str(exc)) from None
    P = 0.5 * (P + P.T)
    K = (P @ H.T / (P[0, 0] + sn**2)).ravel()
    Pp = (np.eye(2) - np.outer(K, H)) @ P
    Pp = 0.5 * (Pp + Pp.T)
    return FarrenkopfSteadyState(
        float(np.sqrt(P[0, 0])), float(np.sqrt(Pp[0, 0])), float(np.sqrt(P[1, 1])), float(np.sqrt(Pp[1, 1])), P, Pp, K
    )


def farrenkopf_continuous(sigma_v: float, sigma_u: float, sigma_n: float, T: float) -> tuple[float, float]:
    """Closed-form steady state of the continuous-measurement limit (``T -> 0``).

    With the measurement intensity ``r = sigma_n^2 T``, the continuous Riccati equation of
    ``dtheta' = -dbeta - eta_v``, ``dbeta' = eta_u``, ``y = dtheta + n`` gives

        p_thth = sqrt(r) sqrt(sigma_v^2 + 2 sigma_u sqrt(r)),   p_thb = -sigma_u sqrt(r),
        p_bb = sigma_u sqrt(sigma_v^2 + 2 sigma_u sqrt(r)).

    Parameters
    ----------
    sigma_v, sigma_u, sigma_n, T : float
        As :func:`farrenkopf_steady_state`.

    Returns
    -------
    sigma_theta, sigma_beta : float
        Standard deviations [rad], [rad/s]. Both discrete values (pre and post update) tend to these as
        ``T -> 0`` at fixed ``r``. Farrenkopf (1978); Markley & Crassidis (2014), Sec. 6.2.4.
    """
    sv, su = _pos("sigma_v", sigma_v), _pos("sigma_u", sigma_u)
    sn, T = _pos("sigma_n", sigma_n, False), _pos("T", T, False)
    sr = sn * np.sqrt(T)
    s = np.sqrt(sv**2 + 2 * su * sr)
    return float(np.sqrt(sr * s)), float(np.sqrt(su * s))


# --------------------------------------------------------------------------- the filter
@dataclass(frozen=True)
class MekfResult:
    """Output of :meth:`Mekf.run` over ``n`` samples ``t_k = k T``.

    Attributes
    ----------
    q_pred : numpy.ndarray, (n, 4)
        One-step prediction ``q_BN_hat(k | k-1)`` (before the update with the sample ``k``).
    q_post : numpy.ndarray, (n, 4)
        Updated attitude ``q_BN_hat(k | k)``.
    beta_post : numpy.ndarray, (n, 3)
        Updated bias estimate [rad/s].
    sigma_pred, sigma_post : numpy.ndarray, (n, 6)
        Square roots of the covariance diagonals of ``(dtheta, dbeta)`` before / after each update.
    """

    q_pred: np.ndarray
    q_post: np.ndarray
    beta_post: np.ndarray
    sigma_pred: np.ndarray
    sigma_post: np.ndarray


@dataclass(frozen=True)
class Mekf:
    """Multiplicative extended Kalman filter with gyro-bias estimation (see the module docstring).

    Attributes
    ----------
    sigma_v : float
        Gyro angle random walk [rad/s^(1/2)].
    sigma_u : float
        Gyro rate random walk [rad/s^(3/2)] (> 0 for a bias that can be tracked).
    R_B : numpy.ndarray, (3, 3)
        Star-tracker error covariance in body axes [rad^2] (e.g. :attr:`StarTracker.cov_B`).
    T : float
        Period of the gyro samples and of the star-tracker updates [s].
    """

    sigma_v: float
    sigma_u: float
    R_B: np.ndarray
    T: float
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "sigma_v", _pos("sigma_v", self.sigma_v))
        object.__setattr__(self, "sigma_u", _pos("sigma_u", self.sigma_u))
        object.__setattr__(self, "T", _pos("T", self.T, False))
        R = check_finite("R_B", self.R_B)
        if R.shape != (3, 3):
            raise ShapeError(f"R_B: expected a (3, 3) covariance [rad^2], got shape {R.shape}")
        if np.abs(R - R.T).max() > 1e-12 * np.abs(R).max() or np.linalg.eigvalsh(0.5 * (R + R.T)).min() <= 0:
            raise InputError("R_B: the star-tracker covariance must be symmetric positive definite [rad^2]")
        object.__setattr__(self, "R_B", 0.5 * (R + R.T))

    @property
    def Qd(self) -> np.ndarray:
        """Discrete process noise ``(6, 6)`` of ``(dtheta, dbeta)`` (Farrenkopf per axis)."""
        q = farrenkopf_process_noise(self.sigma_v, self.sigma_u, self.T)
        return np.kron(q, np.eye(3))

    def step_function(self) -> ca.Function:
        """One filter cycle as a CasADi Function (cached).

        Returns
        -------
        casadi.Function
            ``mekf_step(q_pred[4], beta[3], P_pred[36], omega_meas[3], q_meas[4]) -> (q_pred_next[4],
            beta_next[3], P_pred_next[36], q_post[4], P_post[36])``: update with the star-tracker sample
            ``q_meas`` at ``t_k`` (``P`` column-major ``6 x 6``), then propagation to ``t_{k+1}`` with the
            mean measured rate over ``[t_k, t_{k+1})``.
        """
        if "step" in self._cache:
            return self._cache["step"]
        T = self.T
        q = ca.SX.sym("q_pred", 4)
        b = ca.SX.sym("beta", 3)
        Pv = ca.SX.sym("P_pred", 36)
        w = ca.SX.sym("omega_meas", 3)
        qm = ca.SX.sym("q_meas", 4)
        P = ca.reshape(Pv, 6, 6)
        H = ca.horzcat(ca.SX.eye(3), ca.SX.zeros(3, 3))
        R = ca.DM(self.R_B)
        z = small_angle_error(qm, q)
        S = ca.mtimes([H, P, H.T]) + R
        K = ca.mtimes(ca.mtimes(P, H.T), ca.inv(S))
        dx = ca.mtimes(K, z)
        IKH = ca.SX.eye(6) - ca.mtimes(K, H)
        Pp = ca.mtimes([IKH, P, IKH.T]) + ca.mtimes([K, R, K.T])
        q_post = quat_compose(quat_from_small_angle(dx[0:3]), q)
        q_post = q_post / ca.norm_2(q_post)
        b_post = b + dx[3:6]
        w_hat = w - b_post
        dq = quat_from_rotvec(T * w_hat)
        q_next = quat_compose(dq, q_post)
        Phi = ca.blockcat([[dcm_from_quat(dq), -T * ca.SX.eye(3)], [ca.SX.zeros(3, 3), ca.SX.eye(3)]])
        P_next = ca.mtimes([Phi, Pp, Phi.T]) + ca.DM(self.Qd)
        P_next = 0.5 * (P_next + P_next.T)
        f = ca.Function(
            "mekf_step",
            [q, b, Pv, w, qm],
            [q_next, b_post, ca.vec(P_next), q_post, ca.vec(Pp)],
            ["q_pred", "beta", "P_pred", "omega_meas", "q_meas"],
            ["q_pred_next", "beta_next", "P_pred_next", "q_post", "P_post"],
        )
        self._cache["step"] = f
        return f

    def run(self, q0, beta0, P0, omega_meas, q_meas) -> MekfResult:
        """Filter a data set: gyro mean rates and star-tracker attitudes at ``t_k = k T``.

        Parameters
        ----------
        q0 : array_like, (4,)
            Initial prediction ``q_BN_hat(0 | -1)``, unit.
        beta0 : array_like, (3,)
            Initial bias estimate [rad/s].
        P0 : array_like, (6, 6) or (6,)
            Initial covariance of ``(dtheta, dbeta)`` (a diagonal if ``(6,)``) [rad^2, rad^2/s^2].
        omega_meas : array_like, (n, 3)
            Mean measured rate over ``[t_k, t_{k+1})`` [rad/s], body axes.
        q_meas : array_like, (n, 4)
            Star-tracker ``q_BN_meas`` at ``t_k``, unit.

        Returns
        -------
        MekfResult

        Raises
        ------
        ShapeError, NonFiniteError, QuaternionError
            Wrong shapes, NaN, non-unit quaternions.
        """
        q0 = check_unit_quaternion("q0", q0).reshape(-1)
        b0 = check_finite("beta0", beta0).reshape(-1)
        P0 = check_finite("P0", P0)
        if P0.shape == (6,):
            P0 = np.diag(P0)
        if q0.shape != (4,) or b0.shape != (3,) or P0.shape != (6, 6):
            raise ShapeError(f"q0 (4,), beta0 (3,), P0 (6, 6) expected, got {q0.shape}, {b0.shape}, {P0.shape}")
        W = check_finite("omega_meas", omega_meas)
        Qm = check_unit_quaternion("q_meas", q_meas)
        if W.ndim != 2 or W.shape[1] != 3 or Qm.ndim != 2 or Qm.shape != (W.shape[0], 4):
            raise ShapeError(
                f"omega_meas (n, 3) and q_meas (n, 4) with the same n expected, got {W.shape} and {np.shape(q_meas)}"
            )
        n = W.shape[0]
        f = self.step_function()
        # carry (q, beta, P) through mapaccum; log the carried prediction and the updated values
        c = ca.SX.sym("c", 43)
        wk, qk = ca.SX.sym("w", 3), ca.SX.sym("qm", 4)
        qn, bn, Pn, qp, Ppost = f(c[0:4], c[4:7], c[7:43], wk, qk)
        cyc = ca.Function("mekf_cycle", [c, wk, qk], [ca.vertcat(qn, bn, Pn), ca.vertcat(qp, bn, Ppost)])
        roll = cyc.mapaccum("mekf_roll", n)
        c0 = np.concatenate([q0, b0, P0.reshape(-1, order="F")])
        C, L = roll(c0, W.T, Qm.T)
        C, L = np.asarray(C).T, np.asarray(L).T
        carried = np.vstack([c0, C[:-1]])
        diag = [k * 7 for k in range(6)]  # column-major diagonal of a 6 x 6
        return MekfResult(
            q_pred=carried[:, 0:4],
            q_post=L[:, 0:4],
            beta_post=L[:, 4:7],
            sigma_pred=np.sqrt(np.clip(carried[:, 7:43][:, diag], 0, None)),
            sigma_post=np.sqrt(np.clip(L[:, 7:43][:, diag], 0, None)),
        )


__all__ = [
    "farrenkopf_process_noise",
    "FarrenkopfSteadyState",
    "farrenkopf_steady_state",
    "farrenkopf_continuous",
    "MekfResult",
    "Mekf",
]
