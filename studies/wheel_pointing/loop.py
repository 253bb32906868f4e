"""A wheel-pointing closed attitude loop: the scenario of ``bench-closed-loop`` and ``ch07-montecarlo``.

Truth: rigid body with 4 reaction wheels on a pyramid (:func:`emcraft.symbolic.rigid_body.rigid_body_model`),
a disturbance torque ``tau_d_B = c_B + a_B sin(omega_o t) + white`` embedded with
:func:`emcraft.symbolic.model.augment`, wheel motors with saturation, quantisation and a first-order lag
(:func:`emcraft.sim.closed_loop.actuator_model`). Sensor: a star tracker reading ``q_BN`` with white noise
(per quaternion component). Controller (Canuto et al. 2018, Sec 7.6, star-tracker-only predictor; Ch 14):
per body axis an embedded model ``theta, omega, d`` (double integrator driven by the commanded
acceleration plus a random-walk disturbance ``d``), a static noise estimator ``w_bar = L e_m`` with
``e_m = theta_meas - theta_hat``, and the PD law with disturbance rejection
``u = -k_p theta_hat - k_d omega_hat - d_hat``; predictor and law gains by pole placement of the
complementary eigenvalues ``gamma_k = 2 pi f_k T``; the torque ``J_nom u`` is distributed to the wheels
by the pseudo-inverse, clipped to the motor limit, and the clipped command is what the embedded model
receives (the same digital command goes to plant and model). Small-angle attitude error
``theta = 2 sign(q0) q_vec`` relative to the inertial reference ``q_BN = (1, 0, 0, 0)``.

The predictor and law are written directly in CasADi here (a benchmark-sized star-tracker-only design);
the general EMC toolkit is :mod:`emcraft.design.emc`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.signal import place_poles

from ...sim.closed_loop import ClosedLoop, actuator_model, white_noise_sensor
from ...symbolic.controller import Controller
from ...symbolic.model import Model, augment, symbols
from ...symbolic.rigid_body import INERTIA_PARAMS, QUAT_STATES, inertia_params, rigid_body_model
from ...symbolic.wheels import pyramid_axes

ORBIT_RATE = 2 * np.pi / 5400.0
"""Orbital angular rate of the disturbance harmonic [rad/s] (90 min orbit)."""


@dataclass(frozen=True)
class LoopDesign:
    """Numbers of the attitude loop (SI units; Canuto et al. 2018, Sec 7.6)."""

    J_B: tuple = (150.0, 200.0, 250.0)
    T: float = 0.1
    st_sigma: float = 5e-6
    f_pred: tuple = (0.02, 0.03, 0.045)
    f_ctrl: tuple = (0.05, 0.07)
    tau_w_max: float = 0.2
    tau_w_quantum: float = 1e-5
    tau_w_lag: float = 0.1
    dist_const: tuple = (2e-5, -1e-5, 1.5e-5)
    dist_harm: tuple = (1e-5, 2e-5, -1e-5)
    dist_noise: float = 1e-6


def _gains(d: LoopDesign):
    T = d.T
    A = np.array([[1.0, T, 0.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    lam_p = 1.0 - 2 * np.pi * np.asarray(d.f_pred) * T
    L = place_poles(A.T, C.T, lam_p).gain_matrix.T.reshape(3)
    Ac = np.array([[1.0, T], [0.0, 1.0]])
    Bc = np.array([[0.0], [T]])
    lam_c = 1.0 - 2 * np.pi * np.asarray(d.f_ctrl) * T
    K = place_poles(Ac, Bc, lam_c).gain_matrix.reshape(2)
    return A, L, K


def attitude_controller(d: LoopDesign) -> Controller:
    """Star-tracker-only predictor + PD with disturbance rejection + wheel distribution (see module doc).

    Canuto et al. (2018), Sec 7.6 and Ch 14.
    """
    A, L, K = _gains(d)
    T = d.T
    Aw = pyramid_axes(4)
    Apinv = np.linalg.pinv(Aw)
    J = np.diag(d.J_B)
    t = ca.SX.sym("t")
    names = [f"{s}_{a}" for a in "xyz" for s in ("theta_hat", "omega_hat", "d_hat")]
    z = symbols(names + ["u_prev_x", "u_prev_y", "u_prev_z"])
    q = symbols([f"q_meas_{k}" for k in range(4)])
    theta_m = 2 * ca.sign(q[0]) * q[1:4]
    xh = ca.reshape(z[:9], 3, 3)  # column a = (theta, omega, d) of axis a
    u_prev = z[9:12]
    e_m = theta_m - xh[0, :].T
    xn = ca.mtimes(ca.DM(A), xh) + ca.mtimes(ca.DM([[0.0], [T], [0.0]]), u_prev.T) + ca.mtimes(ca.DM(L), e_m.T)
    u = -(K[0] * xn[0, :] + K[1] * xn[1, :] + xn[2, :]).T  # angular acceleration command [rad/s^2]
    tau_B = ca.mtimes(ca.DM(J), u)
    tau_w = ca.fmin(ca.fmax(-ca.mtimes(ca.DM(Apinv), tau_B), -d.tau_w_max), d.tau_w_max)
    u_eff = ca.mtimes(ca.DM(np.linalg.inv(J)), -ca.mtimes(ca.DM(Aw), tau_w))
    return Controller.build(
        "st_pd",
        t=t,
        z=z,
        y_meas=q,
        ref=None,
        z_next=ca.vertcat(ca.vec(xn), u_eff),
        u=tau_w,
        out=ca.vertcat(e_m, xn[0, :].T, xn[2, :].T),
        T=T,
        z0=np.zeros(12),
        commands=[f"tau_w_cmd_{k + 1}" for k in range(4)],
        diagnostics=[f"e_m_{a}" for a in "xyz"] + [f"theta_hat_{a}" for a in "xyz"] + [f"d_hat_{a}" for a in "xyz"],
        delay_steps=1,
    )


def disturbance_model(d: LoopDesign) -> Model:
    """Stateless source ``tau_d_B = c_B + a_B sin(omega_o t) + w_B`` [N m] (parameters c, a; Canuto et al. 2018, Ch 4)."""
    t = ca.SX.sym("t")
    w = symbols("w_d_x w_d_y w_d_z")
    p = symbols("c_d_x c_d_y c_d_z a_d_x a_d_y a_d_z")
    y = p[0:3] + p[3:6] * ca.sin(ORBIT_RATE * t) + w
    defaults = dict(zip(names_of_p(), (*d.dist_const, *d.dist_harm)))
    return Model.build(
        "torque_dist",
        t=t,
        x=ca.SX(0, 1),
        w=w,
        p=p,
        rhs=ca.SX(0, 1),
        y=y,
        outputs=["tau_d_src_x", "tau_d_src_y", "tau_d_src_z"],
        defaults=defaults,
        units={"tau_d_src_x": "N m", "tau_d_src_y": "N m", "tau_d_src_z": "N m"},
    )


def names_of_p():
    """Parameter names of :func:`disturbance_model`."""
    return ("c_d_x", "c_d_y", "c_d_z", "a_d_x", "a_d_y", "a_d_z")


def attitude_loop(d: LoopDesign = LoopDesign(), *, name: str = "attitude_loop") -> ClosedLoop:
    """The closed loop of the module docstring; truth inertia parameters ``J_B_*`` can be varied per run.

    Parameters
    ----------
    d : LoopDesign
    name : str

    Returns
    -------
    ClosedLoop
    """
    body = rigid_body_model(np.diag(d.J_B), n_wheels=4)
    dist = disturbance_model(d)
    plant = augment(body, dist, {f"tau_d_B_{a}": f"tau_d_src_{a}" for a in "xyz"}, name="body_dist")
    act = actuator_model(
        "wheel_motors",
        [f"tau_w_cmd_{k + 1}" for k in range(4)],
        [f"tau_w_{k + 1}" for k in range(4)],
        tau=d.tau_w_lag,
        lower=-d.tau_w_max,
        upper=d.tau_w_max,
        quantum=d.tau_w_quantum,
        units={f"tau_w_{k + 1}": "N m" for k in range(4)},
    )
    st = white_noise_sensor(
        "star_tracker", list(QUAT_STATES), d.st_sigma, d.T, outputs=[f"q_meas_{k}" for k in range(4)]
    )
    return ClosedLoop(
        plant,
        attitude_controller(d),
        [st],
        act,
        substeps=1,
        process_noise={f"w_d_{a}": d.dist_noise for a in "xyz"},
        exogenous={f"tau_B_{a}": 0.0 for a in "xyz"},
        name=name,
    )


def initial_state(theta0, omega0) -> dict:
    """Truth initial state from a small rotation vector ``theta0`` [rad] and a body rate [rad/s].

    Parameters
    ----------
    theta0, omega0 : array_like
        Shape ``(3,)``.

    Returns
    -------
    dict
        Initial values by truth state name.
    """
    th = np.asarray(theta0, dtype=float)
    a = float(np.linalg.norm(th))
    e = th / a if a > 0 else np.zeros(3)
    q = np.r_[np.cos(a / 2), np.sin(a / 2) * e]
    x0 = {n: v for n, v in zip(QUAT_STATES, q)}
    x0.update({f"omega_BN_B_{ax}": float(w) for ax, w in zip("xyz", omega0)})
    return x0


def pointing_error(ds) -> np.ndarray:
    """Attitude error angle ``2 asin(|q_vec|)`` [rad] of the truth over time, shape ``(n,)``.

    Parameters
    ----------
    ds : xarray.Dataset
        A run of :func:`attitude_loop`.
    """
    qv = ds["x"].sel(x_channel=list(QUAT_STATES[1:])).values
    return 2 * np.arcsin(np.clip(np.linalg.norm(qv, axis=1), 0.0, 1.0))


__all__ = [
    "LoopDesign",
    "attitude_controller",
    "attitude_loop",
    "disturbance_model",
    "initial_state",
    "pointing_error",
    "INERTIA_PARAMS",
    "inertia_params",
]
