"""Quaternion state predictor driven by a gyro and a star tracker (Canuto et al. 2018, Sec 6.5).

The EMC embedded model of one body axis is the gyro-driven kinematics with a disturbance ``d`` (the
negated gyro bias and drift), noise on both states:

    theta(i+1) = theta + T (omega_meas + d) + w_theta,      d(i+1) = d + w_d,      y = theta,

and the static noise estimator ``w_bar = (L_theta, L_d) e_m`` is driven by the model error
``e_m = small_angle_error(q_meas, q_hat)`` (the error rotation of the measurement from the prediction,
in predicted body axes). The angle is kept multiplicatively in the predicted quaternion:

    q_hat(i+1) = quat_compose(quat_from_rotvec(T (omega_meas + d_hat)), quat_compose(quat_from_small_angle(L_theta e_m), q_hat)),
    d_hat(i+1) = d_hat + L_d e_m.

The gains come from asymptotic pole placement of the per-axis linear model (``emcraft.design.emc``; see
the study ``ch06-quaternion-predictor``); this module only builds and runs the onboard step. At small
errors the per-axis error dynamics is ``A - G L C`` with ``A = [[1, T], [0, 1]]``, ``G = I``,
``C = [1, 0]`` (tested on the Jacobian of the step). The Kalman alternative is
:class:`emcraft.symbolic.mekf.Mekf`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .arrays import check_finite
from .attitude import check_unit_quaternion, quat_compose, quat_from_rotvec, quat_from_small_angle, small_angle_error
from .errors import InputError, ShapeError


def _check_axis_gains(obj, names) -> None:
    """Validate and store per-axis gains of a frozen predictor dataclass: each of ``names`` becomes a
    finite ``(3,)`` array, the first one (the attitude gain) must lie in (0, 2), and ``obj.T > 0``."""
    for nm in names:
        v = check_finite(nm, getattr(obj, nm)).reshape(-1)
        if v.shape != (3,):
            raise ShapeError(f"{nm}: expected one gain per body axis, shape (3,), got {v.shape}")
        object.__setattr__(obj, nm, v)
    k = getattr(obj, names[0])
    if np.any(k <= 0) or np.any(k >= 2):
        raise InputError(f"{names[0]}: expected gains in (0, 2) for a stable attitude loop, got {k}")
    if not np.isfinite(obj.T) or obj.T <= 0:
        raise InputError(f"T: expected a period > 0 [s], got {obj.T}")


@dataclass(frozen=True)
class GyroQuaternionPredictor:
    """Gyro + star-tracker quaternion predictor with per-axis static gains (module docstring).

    Attributes
    ----------
    L_theta : numpy.ndarray, (3,)
        Attitude gains per body axis [-], in (0, 2).
    L_d : numpy.ndarray, (3,)
        Disturbance (bias) gains per body axis [1/s].
    T : float
        Period of the gyro samples and star-tracker fixes [s].
    """

    L_theta: np.ndarray
    L_d: np.ndarray
    T: float
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        _check_axis_gains(self, ("L_theta", "L_d"))

    def step_function(self) -> ca.Function:
        """``(q_hat[4], d_hat[3], omega_meas[3], q_meas[4]) -> (q_hat_next[4], d_hat_next[3], e_m[3])`` (cached).

        ``omega_meas`` is the mean measured rate over ``[t_i, t_{i+1})`` [rad/s], ``q_meas`` the
        star-tracker ``q_BN`` at ``t_i``; ``q_hat`` the prediction for ``t_i`` made at ``t_{i-1}``.
        """
        if "step" in self._cache:
            return self._cache["step"]
        q, d = ca.SX.sym("q_hat", 4), ca.SX.sym("d_hat", 3)
        w, qm = ca.SX.sym("omega_meas", 3), ca.SX.sym("q_meas", 4)
        e_m = small_angle_error(qm, q)
        corr = quat_compose(quat_from_small_angle(ca.DM(self.L_theta) * e_m), q)
        qn = quat_compose(quat_from_rotvec(self.T * (w + d)), corr)
        qn = qn / ca.norm_2(qn)
        f = ca.Function(
            "gyro_quaternion_predictor", [q, d, w, qm], [qn, d + ca.DM(self.L_d) * e_m, e_m],
            ["q_hat", "d_hat", "omega_meas", "q_meas"], ["q_hat_next", "d_hat_next", "e_m"],
        )  # fmt: skip
        self._cache["step"] = f
        return f

    def run(self, q0, d0, omega_meas, q_meas) -> tuple[np.ndarray, np.ndarray]:
        """Predict over a data set (rolled with ``mapaccum``).

        Parameters
        ----------
        q0 : array_like, (4,)
            Initial prediction ``q_BN_hat(0 | -1)``, unit.
        d0 : array_like, (3,)
            Initial disturbance estimate [rad/s] (the negated gyro bias).
        omega_meas : array_like, (n, 3)
            Mean measured rates [rad/s], body axes.
        q_meas : array_like, (n, 4)
            Star-tracker attitudes, unit.

        Returns
        -------
        q_hat : numpy.ndarray, (n, 4)
            Predictions ``q_BN_hat(i | i-1)``.
        d_hat : numpy.ndarray, (n, 3)
            Disturbance estimates carried with them [rad/s].
        """
        q0 = check_unit_quaternion("q0", q0).reshape(-1)
        d0 = check_finite("d0", d0).reshape(-1)
        if q0.shape != (4,) or d0.shape != (3,):
            raise ShapeError(f"q0 (4,) and d0 (3,) expected, got {q0.shape} and {d0.shape}")
        W = check_finite("omega_meas", omega_meas)
        Qm = check_unit_quaternion("q_meas", q_meas)
        if W.ndim != 2 or W.shape[1] != 3 or Qm.ndim != 2 or Qm.shape != (W.shape[0], 4):
            raise ShapeError(
                f"omega_meas (n, 3) and q_meas (n, 4) with the same n expected, got {W.shape} and {np.shape(q_meas)}"
            )
        f = self.step_function()
        c = ca.SX.sym("c", 7)
        w, qm = ca.SX.sym("w", 3), ca.SX.sym("qm", 4)
        qn, dn, _ = f(c[0:4], c[4:7], w, qm)
        roll = ca.Function("cycle", [c, w, qm], [ca.vertcat(qn, dn)]).mapaccum("predictor_roll", W.shape[0])
        c0 = np.r_[q0, d0]
        C = np.vstack([c0, np.asarray(roll(c0, W.T, Qm.T)).T[:-1]])
        return C[:, 0:4], C[:, 4:7]


@dataclass(frozen=True)
class TorqueQuaternionPredictor:
    """Gyroless quaternion predictor: rigid-body embedded model driven by the commanded torque.

    For spacecraft without gyros (GOCE-like coarse pointing): the embedded model of the attitude ``q``
    (of B relative to a reference frame R), its rate ``omega`` (B relative to R, body axes) and a torque
    disturbance ``d`` [N m] (gyroscopic and environment torques not modelled, the rotation of R),
    in predictor form with the model error ``e_m = small_angle_error(q_meas, q_hat)`` (in predicted body
    axes, always small once the predictor has converged, at any attitude):

        q_hat(i+1) = quat_from_small_angle(K_theta e_m) (x) quat_from_rotvec(T omega_hat) (x) q_hat,
        omega_hat(i+1) = omega_hat + T J^-1 (tau + d_hat - omega_hat x J omega_hat) + K_omega e_m,
        d_hat(i+1) = d_hat + K_d e_m.

    At small errors each axis is the double integrator + constant-disturbance embedded model of
    :func:`emcraft.studies.goce.axis_designs` (``theta, omega, d``), so the gains are the per-axis
    static noise-estimator gains of its asymptotic pole placement (``G L`` of each axis).

    Attributes
    ----------
    K_theta : numpy.ndarray, (3,)
        Attitude correction gains per body axis [-].
    K_omega : numpy.ndarray, (3,)
        Rate correction gains [1/s].
    K_d : numpy.ndarray, (3,)
        Disturbance correction gains [N m/rad].
    J_B : numpy.ndarray, (3, 3)
        Inertia [kg m^2], body axes.
    T : float
        Period [s].

    Notes
    -----
    Canuto et al. (2018), Sec 6.5 (quaternion predictor, multiplicative correction) and Ch 12 (GOCE
    coarse pointing without gyros); the gyroscopic term keeps the prediction right at separation rates.
    """

    K_theta: np.ndarray
    K_omega: np.ndarray
    K_d: np.ndarray
    J_B: np.ndarray
    T: float

    def __post_init__(self):
        from .rigid_body import validate_inertia

        _check_axis_gains(self, ("K_theta", "K_omega", "K_d"))
        object.__setattr__(self, "J_B", validate_inertia(self.J_B))

    def step(self, q_hat, omega_hat, d_hat, tau_B, q_meas):
        """One predictor step on CasADi expressions.

        Parameters
        ----------
        q_hat : casadi.SX, (4,)
            Prediction of ``q_BR`` for ``t_i`` (unit).
        omega_hat : casadi.SX, (3,)
            Predicted rate of B relative to R [rad/s], body axes.
        d_hat : casadi.SX, (3,)
            Torque disturbance [N m], body axes.
        tau_B : casadi.SX, (3,)
            Torque applied over ``[t_i, t_{i+1})`` [N m], body axes.
        q_meas : casadi.SX, (4,)
            Measured ``q_BR`` at ``t_i`` (either sign).

        Returns
        -------
        (q_hat_next (4,), omega_hat_next (3,), d_hat_next (3,), e_m (3,) [rad])
        """
        J = ca.DM(self.J_B)
        e_m = small_angle_error(q_meas, q_hat)
        qp = quat_compose(quat_from_rotvec(self.T * omega_hat), q_hat)
        qn = quat_compose(quat_from_small_angle(ca.DM(self.K_theta) * e_m), qp)
        qn = qn / ca.norm_2(qn)
        acc = ca.solve(J, tau_B + d_hat - ca.cross(omega_hat, ca.mtimes(J, omega_hat)))
        wn = omega_hat + self.T * acc + ca.DM(self.K_omega) * e_m
        dn = d_hat + ca.DM(self.K_d) * e_m
        return qn, wn, dn, e_m


__all__ = ["GyroQuaternionPredictor", "TorqueQuaternionPredictor"]
