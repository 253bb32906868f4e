"""Spinning-mass gyros and the rate-integrating gyro closed in an EMC loop (Canuto et al. 2018, Sec 8.5).

**Single-degree-of-freedom spinning-mass gyro.** A rotor of angular momentum ``H`` spins about the spin
axis ``S`` of a gimbal (float) free to rotate by ``theta`` about the output axis ``O``; ``I`` is the
input axis (``I = O x S`` at ``theta = 0``). The gimbal equation about ``O`` is

    J_g (theta'' + domega_O/dt) + c theta' + k theta = H (omega_I cos theta - omega_S sin theta) + tau_t + tau_d

with gimbal inertia ``J_g``, viscous (float fluid) damping ``c``, spring ``k`` (``k > 0``: rate gyro,
steady ``theta = H omega_I / k``; ``k = 0``: **rate-integrating gyro** (RIG), ``c theta' ~ H omega_I`` so
``theta ~ (H / c) int omega_I``), torquer torque ``tau_t`` (the command) and drift torque ``tau_d``
(mass unbalance, fluid, flex leads). A pickoff measures ``theta`` with noise.

**RIG in an EMC capture (torque-rebalance) loop.** The loop keeps ``theta`` near zero; the gyroscopic
torque ``H omega_I`` is the disturbance to reject and its estimate is the rate measurement. The discrete
embedded model at period ``T`` (exact ZOH of ``J_g theta'' + c theta' = J_g (u + d)``) is

    xc = (theta, theta'),   xc(i+1) = Ac xc + Bc (u + d),   d(i+1) = d + xn + l_d e_m,   xn(i+1) = xn + l_n e_m

with ``u = tau_t / J_g`` and ``d = (H omega_I + tau_d) / J_g`` [rad/s^2]: the disturbance is a double
integrator driven by the **dynamic feedback** ``xn`` of the noise estimator (free gains ``l_theta,
l_omega, l_d, l_n``, one per predictor state, as the EMC rule asks). Control law with disturbance
rejection (``Hc = Bc``, ``Cd = 0``): ``u = -k_theta (theta_hat - 0) - k_omega theta_hat' - d_hat``.
Rate output ``omega_hat = J_g d_hat / H`` and, per period, the angle increment ``omega_hat T``.
The drift torque is indistinguishable from a rate (it is the gyro's bias, ``tau_d / H``).

The gains are designed in ``design/`` (or in the study); this module holds the models and the onboard
step (:func:`rig_controller`, a :class:`~emcraft.symbolic.controller.Controller`). Default parameters
are engineering proposals for a small floated RIG.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arrays import check_finite
from .capture import CaptureEmbeddedModel
from .controller import Controller
from .errors import InputError
from .model import Model, symbols

RIG_DEFAULTS = {
    "H_rotor": 0.01,  # N m s: rotor momentum (4e-6 kg m^2 at 24000 rpm) (proposal)
    "J_gimbal": 1e-5,  # kg m^2: float inertia about the output axis (proposal)
    "c_gimbal": 2e-3,  # N m s/rad: fluid damping, float time constant J/c = 5 ms (proposal)
    "k_gimbal": 0.0,  # N m/rad: no spring (rate-integrating)
    "tau_drift": 0.0,  # N m: drift torque
}
"""Default parameters of :func:`spinning_mass_gyro` (SI, proposal values)."""


def spinning_mass_gyro(name: str = "rig", defaults: dict | None = None) -> Model:
    """Continuous Model of a single-degree-of-freedom spinning-mass gyro (rate or rate-integrating).

    Parameters
    ----------
    name : str
    defaults : dict, optional
        Overrides of :data:`RIG_DEFAULTS` (``H_rotor`` [N m s], ``J_gimbal`` [kg m^2], ``c_gimbal``
        [N m s/rad], ``k_gimbal`` [N m/rad], ``tau_drift`` [N m]).

    Returns
    -------
    Model
        States ``theta_g`` [rad], ``dtheta_g`` [rad/s]; input ``tau_t`` [N m] (torquer); disturbances
        ``omega_I``, ``omega_S`` [rad/s] (base rates about the input and spin axes), ``domega_O``
        [rad/s^2] (base angular acceleration about the output axis), ``v_pick`` [rad] (pickoff noise);
        output ``theta_meas = theta_g + v_pick`` [rad]. Canuto et al. (2018) Sec 8.5.
    """
    vals = dict(RIG_DEFAULTS)
    if defaults:
        unknown = sorted(set(defaults) - set(vals))
        if unknown:
            raise InputError(f"defaults: unknown gyro parameters {unknown}; known: {sorted(vals)}")
        vals.update(defaults)
    for k, v in vals.items():
        a = check_finite(k, v)
        if k in ("H_rotor", "J_gimbal") and a <= 0:
            raise InputError(f"{k}: expected a value > 0, got {float(a)}")
        if k in ("c_gimbal", "k_gimbal") and a < 0:
            raise InputError(f"{k}: damping and stiffness must be >= 0, got {float(a)}")
    x = symbols("theta_g dtheta_g")
    u = symbols("tau_t")
    w = symbols("omega_I omega_S domega_O v_pick")
    p = symbols(list(RIG_DEFAULTS))
    H, J, c, k, td = p[0], p[1], p[2], p[3], p[4]
    th, dth = x[0], x[1]
    torque = H * (w[0] * ca.cos(th) - w[1] * ca.sin(th)) + u[0] + td - c * dth - k * th
    rhs = ca.vertcat(dth, torque / J - w[2])
    return Model.build(
        name,
        x=x,
        u=u,
        w=w,
        p=p,
        rhs=rhs,
        y=th + w[3],
        outputs=["theta_meas"],
        defaults=vals,
        units={"theta_g": "rad", "dtheta_g": "rad/s", "tau_t": "N m", "omega_I": "rad/s", "theta_meas": "rad"},
    )


def rig_gimbal_model(c_over_J: float | None = None, name: str = "gimbal") -> Model:
    """Controllable dynamics of the RIG capture loop for the EMC design toolkit (continuous, LTI).

    ``theta_g'' = -(c/J) theta_g' + a_cmd + d_in``: states ``theta_g``, ``dtheta_g``; command ``a_cmd``
    [rad/s^2] (torquer torque over ``J_g``); disturbance input ``d_in`` [rad/s^2] (gyroscopic torque over
    ``J_g``, wired to the disturbance chain of the embedded model); output ``theta_meas`` [rad].
    ``emcraft.design.emc.embedded_model(rig_gimbal_model(), T, disturbances=[integrator_chain("d", 1, T)],
    into={"d_in": "d"}, noise=["theta_g", "dtheta_g", "d_0"])`` is :class:`RigEmbeddedModel` with its
    dynamic-feedback state as the estimator's ``An = [[1]]``, ``N = (0, 0, 1)``.
    Canuto et al. (2018) Sec 8.5, 14.2.
    """
    a1 = RIG_DEFAULTS["c_gimbal"] / RIG_DEFAULTS["J_gimbal"] if c_over_J is None else float(c_over_J)
    if not np.isfinite(a1) or a1 < 0:
        raise InputError(f"c_over_J: expected a damping rate >= 0 [1/s], got {c_over_J}")
    x = symbols("theta_g dtheta_g")
    u = symbols("a_cmd")
    w = symbols("d_in")
    return Model.build(
        name, x=x, u=u, w=w, rhs=ca.vertcat(x[1], -a1 * x[1] + u[0] + w[0]), y=x[0], outputs=["theta_meas"]
    )


@dataclass(frozen=True)
class RigEmbeddedModel(CaptureEmbeddedModel):
    """Discrete embedded model of the RIG capture loop: a :class:`CaptureEmbeddedModel` with ``a1 = c/J``,
    ``a0 = 0`` and the gyro constants that scale the rate output.

    Attributes
    ----------
    H, J, c : float
        Rotor momentum [N m s], gimbal inertia [kg m^2], damping [N m s/rad] (embedded-model values).
    """

    H: float = RIG_DEFAULTS["H_rotor"]
    J: float = RIG_DEFAULTS["J_gimbal"]
    c: float = RIG_DEFAULTS["c_gimbal"]

    @classmethod
    def build(
        cls, T: float, H: float | None = None, J: float | None = None, c: float | None = None
    ) -> RigEmbeddedModel:
        """Exact ZOH discretisation of ``theta'' = -(c/J) theta' + u + d`` at period ``T`` [s]."""
        H = RIG_DEFAULTS["H_rotor"] if H is None else H
        J = RIG_DEFAULTS["J_gimbal"] if J is None else J
        c = RIG_DEFAULTS["c_gimbal"] if c is None else c
        for nm, v in (("T", T), ("H", H), ("J", J)):
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"{nm}: expected a value > 0, got {v}")
        if not np.isfinite(c) or c < 0:
            raise InputError(f"c: expected damping >= 0, got {c}")
        return cls(float(T), c / J, 0.0, *cls.matrices(T, c / J, 0.0), H=float(H), J=float(J), c=float(c))


def rig_controller(em: RigEmbeddedModel, L, K, name: str = "rig_emc") -> Controller:
    """The onboard EMC step of the RIG capture loop: state predictor with dynamic feedback + control law.

    Parameters
    ----------
    em : RigEmbeddedModel
    L : array_like, (4,)
        Noise-estimator gains ``(l_theta, l_omega, l_d, l_n)``; ``A - L C`` must be stable.
    K : array_like, (2,)
        Control gains ``(k_theta, k_omega)``.
    name : str

    Returns
    -------
    Controller
        ``z = (theta_hat, dtheta_hat, d_hat, xn)``; ``y_meas = theta_meas`` [rad]; no reference;
        ``u = tau_t = J_g (-K xc_hat - d_hat)`` [N m], applied within the same period
        (``delay_steps = 0``: the command uses the one-step prediction ``z(i)``, computed before
        ``theta_meas(i)`` arrives); diagnostics ``omega_hat`` [rad/s] (``J_g d_hat / H``), ``e_m`` [rad],
        ``dangle_hat`` [rad] (angle increment ``omega_hat T``). Canuto et al. (2018) Sec 8.5, Ch 14.
    """
    L, K = em.check_gains(L, K)
    t = ca.SX.sym("t")
    z = symbols("theta_hat dtheta_hat d_hat xn_hat")
    y = symbols("theta_meas")
    z_next, a, e_m = em.step(z, y[0], L, K)
    omega_hat = em.J * z[2] / em.H
    return Controller.build(
        name,
        t=t,
        z=z,
        y_meas=y,
        ref=None,
        z_next=z_next,
        u=em.J * a,
        out=ca.vertcat(omega_hat, e_m, omega_hat * em.T),
        T=em.T,
        z0=np.zeros(4),
        commands=["tau_t"],
        diagnostics=["omega_hat", "e_m", "dangle_hat"],
        delay_steps=0,
    )


def closed_loop_matrices(em: RigEmbeddedModel, L, K, c_true: float | None = None):
    """Linear discrete closed loop of the ideal RIG (plant exact ZOH) and its EMC step.

    State ``(theta, theta', z)`` (6); inputs ``(omega_I, v_pick)``; output ``omega_hat``. The plant's
    gyroscopic torque ``H omega_I`` is held constant over each period (ZOH), the damping is ``c_true``
    (default: the embedded model's).

    Returns
    -------
    A : (6, 6), B : (6, 2), C : (1, 6), D : (1, 2) numpy arrays. Canuto et al. (2018) Ch 14 (error loop).
    """
    A, B, C, D = em.closed_loop(L, K, a1_true=None if c_true is None else c_true / em.J)
    B = B.copy()
    B[:, 0] *= em.H / em.J
    return A, B, C[:1] * em.J / em.H, D[:1]


__all__ = [
    "RIG_DEFAULTS",
    "spinning_mass_gyro",
    "rig_gimbal_model",
    "RigEmbeddedModel",
    "rig_controller",
    "closed_loop_matrices",
]
