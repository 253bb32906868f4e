"""Orbital quaternion prediction from GNSS fixes (Canuto et al. 2018, Sec 11.3).

The attitude ``q_ON`` of the local orbital frame O (LVLH of :mod:`emcraft.symbolic.frames`) and its rate
``omega_ON_O`` are the attitude reference of an Earth-pointing spacecraft. A GNSS fix ``(r, v)`` gives a
noisy ``q_ON`` (:func:`~emcraft.symbolic.frames.quat_ON_from_rv`); the **orbital quaternion predictor**
filters it with an embedded model, per axis of O: the small angle ``theta`` of O relative to the
prediction, driven by the rate ``omega`` (held over the period) and the rate drift ``omega_dot`` (a double
integrator chain of disturbance states), with noise on all three states:

    theta(i+1) = theta + T omega + l0 e_m,
    omega(i+1) = omega + T omega_dot + l1 e_m,      omega_dot(i+1) = omega_dot + l2 e_m,

``e_m = small_angle_error(q_meas, q_hat)``. The angle is kept multiplicatively in ``q_hat``: each step
``q_hat(i+1) = quat_compose(quat_from_rotvec(T omega + l0 e_m), q_hat)``. The gains
``(l0, l1, l2)`` come from asymptotic pole placement of the per-axis linear embedded model (see the study
``ch11-orbital-quaternion``); this module only builds the onboard step.

**Fixes slower than the predictor** (``fix_period = k T``, e.g. a 1 Hz receiver in a 0.1 s control unit):
the predictor reads the age of the held fix (a time-tag; ``Sensor(age_channel=...)`` of the closed-loop
engine) and corrects only on a new fix (age below one predictor period), forming the model error against
its prediction at the fix time (``q_hat`` rotated back by ``age omega``; at ``age = 0`` the current one);
between fixes it runs open-loop on the embedded model. The gains given are those of the embedded model at
the fix period; :func:`multirate_gains` turns them into the gains applied at the fix tick so that the
prediction error over one fix cycle (``k`` open-loop ticks) has exactly the eigenvalues of that design.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .arrays import check_finite, period_ratio
from .attitude import quat_compose, quat_from_rotvec, small_angle_error
from .controller import Controller
from .errors import ModelError
from .model import names_of, symbols

_REL_TOL = 1e-9


def _axis_transition(T: float) -> np.ndarray:
    """Per-axis embedded model ``(theta, omega, omega_dot)`` over one period ``T`` [s] (module docstring)."""
    return np.array([[1.0, T, 0.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])


def multirate_gains(gains, T: float, fix_period: float) -> np.ndarray:
    """Gains applied at the fix tick of a predictor stepping at ``T`` and corrected every ``fix_period``.

    The single-rate design at the fix period places the eigenvalues of ``A(Tf) - L C`` (``A`` the per-axis
    transition of the module docstring, ``C = (1, 0, 0)``). The multi-rate predictor corrects at the fix
    tick and then runs ``k - 1`` open-loop ticks, so over one fix cycle the prediction error evolves with
    ``A(T)^k - A(T)^(k-1) L' C``. ``L'`` places the same eigenvalues: ``L_eff = p(A^k) O^-1 e_3``
    (Ackermann, single output; ``p`` the characteristic polynomial of the design, ``O`` the observability
    matrix of ``(A^k, C)``) and ``L' = A^-(k-1) L_eff``. With ``k = 1`` it returns ``gains``.

    Parameters
    ----------
    gains : array_like
        ``(l0, l1, l2)`` [-, 1/s, 1/s^2] designed on the embedded model at ``fix_period``.
    T : float
        Predictor (control) period [s].
    fix_period : float
        Fix period [s], an integer multiple ``k T`` of ``T``.

    Returns
    -------
    numpy.ndarray
        ``(l0', l1', l2')`` [-, 1/s, 1/s^2], shape ``(3,)``.

    Raises
    ------
    ModelError
        ``gains`` not three values, periods not > 0, ``fix_period`` not an integer multiple of ``T``.

    Notes
    -----
    Canuto et al. (2018), Sec 11.3 (orbital quaternion prediction) and Sec 14.2 (multi-rate noise estimator).
    """
    g = check_finite("gains", gains).reshape(-1)
    if g.size != 3:
        raise ModelError(f"gains: expected (l0, l1, l2), got {g.size} values")
    k = _fix_ratio(T, fix_period)
    C = np.array([1.0, 0.0, 0.0])
    A_f = _axis_transition(fix_period)
    coeffs = np.real(np.poly(np.linalg.eigvals(A_f - np.outer(g, C))))
    A = _axis_transition(T)
    Ak = np.linalg.matrix_power(A, k)
    O = np.vstack([C, C @ Ak, C @ Ak @ Ak])
    pA = coeffs[0] * Ak @ Ak @ Ak + coeffs[1] * Ak @ Ak + coeffs[2] * Ak + coeffs[3] * np.eye(3)
    L_eff = pA @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))
    return np.linalg.solve(np.linalg.matrix_power(A, k - 1), L_eff)


def _fix_ratio(T: float, fix_period: float) -> int:
    return period_ratio("fix_period", fix_period, T, "the predictor period T", _REL_TOL)


def orbital_quaternion_predictor(
    gains, T: float, q0, omega0, *, name: str = "orbital_quaternion", fix_period: float | None = None
) -> Controller:
    """The onboard step of the orbital quaternion predictor as a :class:`Controller` (no commands).

    Parameters
    ----------
    gains : array_like
        ``(l0, l1, l2)`` [-, 1/s, 1/s^2] of the per-axis noise estimator, same for the three axes.
        With ``fix_period``: the gains designed at the fix period (converted by :func:`multirate_gains`).
    T : float
        Predictor period [s] (the fix period when ``fix_period`` is None).
    q0 : array_like
        Initial prediction ``q_ON`` (scalar first), shape ``(4,)``.
    omega0 : array_like
        Initial rate ``omega_ON_O`` [rad/s], shape ``(3,)`` (nominally ``(0, -n, 0)``).
    name : str
    fix_period : float, optional
        Fixes slower than the predictor (module docstring): period [s] of the fixes, an integer multiple of
        ``T``. The predictor then reads one more measurement, ``q_ON_fix_age`` [s] (time since the held fix
        was taken), corrects only when ``q_ON_fix_age < T`` (a new fix; the error formed against
        ``quat_compose(quat_from_rotvec(-age omega_hat), q_hat)``, the prediction at the fix time) and
        otherwise runs open-loop. ``None`` (default): a fix every step, as before.

    Returns
    -------
    Controller
        ``z = (q_ON_hat_0..3, omega_ON_O_hat_x..z, omega_dot_ON_O_hat_x..z)``; measurements
        ``q_ON_meas_0..3`` (and ``q_ON_fix_age`` with ``fix_period``); no references or commands;
        diagnostics ``q_ON_hat_0..3`` (prediction for ``t_i`` made at ``t_{i-1}``), ``omega_ON_O_hat_x..z``
        and ``e_m_x..z`` [rad] (0 between fixes), and with ``fix_period`` ``fix_new`` (1 on a new fix, else 0).

    Raises
    ------
    ModelError
        ``gains`` not three values; ``fix_period`` not an integer multiple of ``T``.

    Notes
    -----
    Canuto et al. (2018), Sec 11.3 (orbital quaternion prediction) and Sec 6.4 (quaternion predictor).
    """
    g = check_finite("gains", gains).reshape(-1)
    if g.size != 3:
        raise ModelError(f"gains: expected (l0, l1, l2), got {g.size} values")
    t = ca.SX.sym("t")
    q = symbols("q_ON_hat_0 q_ON_hat_1 q_ON_hat_2 q_ON_hat_3")
    w = symbols("omega_ON_O_hat_x omega_ON_O_hat_y omega_ON_O_hat_z")
    wd = symbols("omega_dot_ON_O_hat_x omega_dot_ON_O_hat_y omega_dot_ON_O_hat_z")
    qm = symbols("q_ON_meas_0 q_ON_meas_1 q_ON_meas_2 q_ON_meas_3")
    y_meas, diag_extra, out_extra = qm, [], []
    if fix_period is None:
        e = small_angle_error(qm, q)
    else:
        g = multirate_gains(g, T, fix_period)
        age = symbols("q_ON_fix_age")
        new = age[0] < T * (1 - _REL_TOL)
        q_fix = quat_compose(quat_from_rotvec(-age[0] * w), q)  # the prediction at the fix time
        e = ca.if_else(new, small_angle_error(qm, q_fix), ca.DM.zeros(3))
        y_meas, diag_extra, out_extra = ca.vertcat(qm, age), ["fix_new"], [ca.if_else(new, 1.0, 0.0)]
    phi = T * w + g[0] * e
    qn = quat_compose(quat_from_rotvec(phi), q)
    qn = qn / ca.norm_2(qn)
    z_next = ca.vertcat(qn, w + T * wd + g[1] * e, wd + g[2] * e)
    out = ca.vertcat(q, w, e, *out_extra)
    z0 = np.r_[check_finite("q0", q0).reshape(-1), check_finite("omega0", omega0).reshape(-1), np.zeros(3)]
    return Controller.build(
        name, t=t, z=ca.vertcat(q, w, wd), y_meas=y_meas, ref=None, z_next=z_next, u=ca.SX(0, 1), out=out, T=T,
        z0=z0, commands=(), diagnostics=[*names_of(q), *names_of(w), "e_m_x", "e_m_y", "e_m_z", *diag_extra],
    )  # fmt: skip


__all__ = ["multirate_gains", "orbital_quaternion_predictor"]
