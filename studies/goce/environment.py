"""Truth of the GOCE-like mission: orbit, Sun, magnetic environment and torques, attitude + drag-free plant,
and the small-angle attitude dynamics about the orbital frame (Canuto et al. 2018, Sec 4.6 and 7.5, Ch 12)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...symbolic.attitude import dcm_from_quat
from ...symbolic.constants import DEG, OMEGA_EARTH, R_EARTH
from ...symbolic.dragfree import drag_free_truth
from ...symbolic.frames import dcm_EN, dcm_ON_from_rv
from ...symbolic.magnetic import dipole_field, igrf_dipole
from ...symbolic.model import Model, connect, symbols
from ...symbolic.rigid_body import orbital_attitude_model
from ...symbolic.wheels import magnetic_torque
from .config import Mission
from .data import goce, goce_inertia
from .dragfree import DragFreeConfig
from .dragfree import orbit as drag_free_orbit


# ---------------------------------------------------------------------- truth
def orbit(cfg: Mission) -> dict:
    """Circular-orbit figures (shared with ``ch11-drag-free``).

    Canuto et al. (2018), Ch 12.
    """
    return drag_free_orbit(DragFreeConfig(T=cfg.T))


def sun_direction(epoch_jd: float) -> np.ndarray:
    """Unit Sun direction in N for the dawn-dusk orbit of this study (ascending node at 18 h local time).

    The truth orbit has its node at right ascension 0, so the Sun is placed at right ascension -90 deg
    with the declination of :func:`emcraft.symbolic.sun.sun_position` at ``epoch_jd`` (constant over the
    run: the Sun moves ~1 deg/day). Returns shape ``(3,)``. Canuto et al. (2018), Sec 5.3 and Ch 12.
    """
    from ...symbolic.sun import sun_position

    r = np.asarray(sun_position(float(epoch_jd)), dtype=float).reshape(3)
    dec = np.arcsin(r[2] / np.linalg.norm(r))
    return np.array([0.0, -np.cos(dec), np.sin(dec)])


def magnetic_environment(
    n: float, a: float, inc: float, tau_env, tau_env_orb, k_aero: float = 0.0, name: str = "mag_env", sun_N=None
) -> Model:
    """Magnetic torquer torque ``m x b_B`` in the rotating tilted dipole, plus the environment torque.

    The environment torque is a constant plus an orbital harmonic (``tau_env``, ``tau_env_orb`` [N m]) and
    the weathervane stiffness of the tail fins ``-k_aero (0, theta_y, theta_z)`` [N m/rad] on the small
    pitch and yaw angles of B relative to O (``theta = 2 sign(q0) q_1..3``).

    Inputs ``m_B_x..z`` [A m^2], the cold-gas thruster torque ``tau_thr_B_x..z`` [N m] and the attitude
    ``q_in_0..3`` (of B relative to O); outputs ``tau_mag_B_x..z`` (actuator torque ``m x b + tau_thr``)
    [N m], ``tau_env_B_x..z`` [N m], the field ``B_B_x..z`` [T], and the unit directions of the Sun
    ``s_B_x..z`` (``sun_N``, shape ``(3,)``, default that of :func:`sun_direction` at the default epoch)
    and of the nadir ``nadir_B_x..z`` (seen by the coarse Earth/Sun sensor) [-], and ``sun_visible``
    (0 in the Earth's cylindrical shadow, else 1). The orbit is
    circular (radius ``a``, inclination ``inc``, node at 0, argument of latitude ``n t``); the Earth
    turns at ``OMEGA_EARTH`` from ``theta = 0`` at ``t = 0``. Canuto et al. (2018), Sec 4.6 and 9.7.
    """
    t = ca.SX.sym("t")
    m = symbols("m_B_x m_B_y m_B_z")
    tau_thr = symbols("tau_thr_B_x tau_thr_B_y tau_thr_B_z")
    q = symbols("q_in_0 q_in_1 q_in_2 q_in_3")
    u_arg = n * t
    r_N = a * ca.vertcat(ca.cos(u_arg), ca.sin(u_arg) * np.cos(inc), ca.sin(u_arg) * np.sin(inc))
    v_N = a * n * ca.vertcat(-ca.sin(u_arg), ca.cos(u_arg) * np.cos(inc), ca.cos(u_arg) * np.sin(inc))
    D_EN = dcm_EN(OMEGA_EARTH * t)
    B_N = ca.mtimes(D_EN.T, dipole_field(ca.mtimes(D_EN, r_N), ca.DM(igrf_dipole(2020.0))))

    D_BN = ca.mtimes(dcm_from_quat(q), dcm_ON_from_rv(r_N, v_N))
    B_B = ca.mtimes(D_BN, B_N)
    s_N = sun_direction(Mission.epoch_jd) if sun_N is None else np.asarray(sun_N, dtype=float).reshape(3)
    s_B = ca.mtimes(D_BN, ca.DM(s_N / np.linalg.norm(s_N)))
    nadir_B = ca.mtimes(D_BN, -r_N / a)
    # cylindrical shadow of the Earth (Sun at infinity): no Sun for the coarse sensor in eclipse
    s_dir = ca.DM(s_N / np.linalg.norm(s_N))
    along = ca.dot(r_N, s_dir)
    sun_visible = ca.if_else(ca.logic_and(along < 0, ca.norm_2(r_N - along * s_dir) < R_EARTH), 0, 1)
    tau_mag = magnetic_torque(m, B_B) + tau_thr
    theta = 2 * ca.sign(q[0]) * q[1:4]
    tau_env = ca.DM(tau_env) + ca.DM(tau_env_orb) * ca.sin(n * t + 0.4) - k_aero * ca.vertcat(0, theta[1], theta[2])
    y = ca.vertcat(tau_mag, tau_env, B_B, s_B, nadir_B, sun_visible)
    outs = [f"tau_mag_B_{c}" for c in "xyz"] + [f"tau_env_B_{c}" for c in "xyz"] + [f"B_B_{c}" for c in "xyz"]
    outs += [f"s_B_{c}" for c in "xyz"] + [f"nadir_B_{c}" for c in "xyz"] + ["sun_visible"]
    return Model.build(name, t=t, x=ca.SX(0, 1), u=ca.vertcat(m, tau_thr, q), rhs=ca.SX(0, 1), y=y, outputs=outs)


def truth(cfg: Mission, orb: dict) -> Model:
    """Attitude (orbital frame, gravity gradient) + magnetic environment + drag-free truth, connected.

    Canuto et al. (2018), Ch 12.
    """
    a = R_EARTH + goce("mean_altitude_km") * 1e3
    body = orbital_attitude_model(goce_inertia("launch"), orbit_rate=orb["n"], name="goce_attitude")
    env = magnetic_environment(
        orb["n"], a, goce("inclination_deg") * DEG, cfg.tau_env, cfg.tau_env_orb, goce("aero_stiffness_pitch_yaw"),
        sun_N=sun_direction(cfg.epoch_jd),
    )  # fmt: skip
    dft = drag_free_truth(mass=goce("mass_launch"), drag_mean=orb["drag_mean"], n_orb=orb["n"])
    wiring = {f"tau_B_{c}": f"tau_mag_B_{c}" for c in "xyz"}
    wiring.update({f"tau_d_B_{c}": f"tau_env_B_{c}" for c in "xyz"})
    wiring.update({f"q_in_{k}": f"q_BO_{k}" for k in range(4)})
    return connect([body, env, dft], wiring, name="goce_truth")


# ---------------------------------------------------------------------- magnetic-only pointing (as flown)
def linear_attitude(orb: dict, k_aero: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Small-angle attitude dynamics about the orbital frame: ``d/dt (theta, omega) = A x + B_tau tau``.

    Linearised from :func:`emcraft.symbolic.rigid_body.orbital_attitude_model` (GOCE inertia, gravity
    gradient, orbital-rate coupling) at ``q_BO = 1``, plus the fins' weathervane stiffness ``k_aero`` on
    pitch and yaw [N m/rad] (default ``aero_stiffness_pitch_yaw`` of ``goce.json``, as :func:`truth`).
    Returns ``A`` (6, 6) [1/s, 1/s^2] and ``B_tau`` (6, 3) [1/(kg m^2)]. Canuto et al. (2018), Sec 7.5.
    """
    body = orbital_attitude_model(goce_inertia("launch"), orbit_rate=orb["n"])
    th, w, tau = ca.SX.sym("th", 3), ca.SX.sym("w", 3), ca.SX.sym("tau", 3)
    q = ca.vertcat(ca.sqrt(1 - ca.sumsqr(th) / 4), th / 2)
    xd = body.f(0.0, ca.vertcat(q, w), tau, ca.DM.zeros(3), body.p())
    rhs = ca.vertcat(2 * xd[1:4], xd[4:7])
    x = ca.vertcat(th, w)
    f = ca.Function("lin", [x, tau], [ca.jacobian(rhs, x), ca.jacobian(rhs, tau)])
    A, Bt = (np.asarray(v) for v in f(np.zeros(6), np.zeros(3)))
    k = goce("aero_stiffness_pitch_yaw") if k_aero is None else float(k_aero)
    A = A + Bt @ np.hstack([np.diag([0.0, -k, -k]), np.zeros((3, 3))])
    return A, Bt


def field_orbital(orb: dict, t: np.ndarray) -> np.ndarray:
    """Predicted field in the orbital frame [T], shape ``(n, 3)``, at times ``t`` [s], shape ``(n,)``: the
    :func:`magnetic_environment` model (IGRF-2020 tilted dipole rotating with the Earth, this study's
    circular orbit) at the nominal attitude. Canuto et al. (2018), Sec 4.6."""
    t = np.asarray(t, dtype=float).reshape(-1)
    a = R_EARTH + goce("mean_altitude_km") * 1e3
    env = magnetic_environment(orb["n"], a, goce("inclination_deg") * DEG, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    u = np.r_[np.zeros(6), 1.0, 0.0, 0.0, 0.0]
    y = np.asarray(env.h.map(t.size)(t.reshape(1, -1), ca.DM(0, 1), u, ca.DM(0, 1), ca.DM(0, 1)))
    return y[6:9].T
