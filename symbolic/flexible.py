"""Internal dynamics: flexible appendage modes and propellant sloshing coupled with the rigid body (Sec 4.7).

Hybrid-coordinate model (Canuto et al. 2018, Sec 4.7 and Ch 14; Likins 1970; Sidi 1997, Ch 11): the
spacecraft is a rigid hub plus ``n`` modal coordinates ``eta_k`` (mass-normalised, [sqrt(kg) m]), each
with natural frequency ``omega_k`` (constrained, hub held fixed), damping ``zeta_k``, rotational coupling
``L_k`` (body frame, [sqrt(kg) m]) and translational coupling ``P_k`` ([sqrt(kg)]):

``J dw/dt + L^T d2eta/dt2 = tau - w x (J w + L^T deta/dt)``

``d2eta/dt2 + 2 Z Omega deta/dt + Omega^2 eta + L dw/dt + P a = 0``

with ``J`` the inertia of the whole undeformed spacecraft, ``L`` the ``(n, 3)`` matrix of rows ``L_k``,
``P`` the ``(n, 3)`` matrix of rows ``P_k`` and ``a`` the non-gravitational acceleration of the body
(thrust, drag; for sloshing). The appendage acts on the hub with the reaction torque
``tau_flex_B = -L^T d2eta/dt2`` and force ``f_flex_B = -P^T d2eta/dt2``. Eliminating ``d2eta/dt2`` gives
the hub equation with the inertia ``J - L^T L`` (positive definite for a physical appendage) and the
appendage's internal momentum ``L^T (L w + deta/dt)``, solved by ``rigid_body.euler_equations``.

Sloshing (spring-mass equivalent, Abramson 1966; Sidi 1997, Sec. 11.3): a mass ``m`` at ``r_B`` moving
along ``e_B`` on a spring of frequency ``omega`` is the mode ``eta = sqrt(m) s`` with ``L = sqrt(m)
(r x e)``, ``P = sqrt(m) e``. The pendulum analogue of a tank under acceleration ``a`` has
``omega = sqrt(a / l)`` (:func:`pendulum_slosh_frequency`).

:func:`rigid_flexible_model` builds the coupled Model with the rigid-body signal names of
:mod:`emcraft.symbolic.rigid_body`; :func:`appendage_model` is the appendage alone, driven by a prescribed
hub motion (inputs ``omegadot_BN_B``, ``a_B``), for use with ``connect``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arrays import check_finite
from .errors import InertiaError, InputError, ShapeError
from .model import Model, _check_ident, symbols
from .rigid_body import (
    INERTIA_PARAMS,
    QUAT_STATES,
    RATE_STATES,
    euler_equations,
    inertia_matrix,
    inertia_params,
    quaternion_kinematics,
    validate_inertia,
)


def _vec3(name: str, v) -> tuple[float, float, float]:
    a = check_finite(name, v).reshape(-1)
    if a.shape != (3,):
        raise ShapeError(f"{name}: expected shape (3,) in body components, got {a.shape}")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class FlexMode:
    """One flexible or sloshing mode in hybrid coordinates.

    Attributes
    ----------
    name : str
        C identifier prefixing the mode's signals (``panel1`` -> ``panel1_eta``, ``panel1_etadot``).
    omega_n : float
        Constrained natural frequency [rad/s], ``> 0``.
    zeta : float
        Damping ratio [-], ``>= 0``.
    L_B : (float, float, float)
        Rotational coupling [sqrt(kg) m], body frame.
    P_B : (float, float, float)
        Translational coupling [sqrt(kg)], body frame.
    """

    name: str
    omega_n: float
    zeta: float
    L_B: tuple = (0.0, 0.0, 0.0)
    P_B: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        _check_ident("name", self.name)
        w = float(check_finite("omega_n", self.omega_n))
        if w <= 0:
            raise InputError(f"omega_n: mode {self.name!r} needs a natural frequency > 0 [rad/s], got {w}")
        z = float(check_finite("zeta", self.zeta))
        if z < 0:
            raise InputError(f"zeta: mode {self.name!r} needs a damping ratio >= 0, got {z}")
        object.__setattr__(self, "omega_n", w)
        object.__setattr__(self, "zeta", z)
        object.__setattr__(self, "L_B", _vec3("L_B", self.L_B))
        object.__setattr__(self, "P_B", _vec3("P_B", self.P_B))

    @classmethod
    def from_frequency(cls, name: str, f_Hz: float, zeta: float, L_B, P_B=(0.0, 0.0, 0.0)) -> FlexMode:
        """FlexMode from its natural frequency in Hz."""
        return cls(name, 2 * math.pi * float(f_Hz), zeta, L_B, P_B)


def slosh_mode(name: str, mass: float, r_B, direction_B, omega_n: float, zeta: float = 0.0) -> FlexMode:
    """Spring-mass sloshing mode: mass ``m`` at ``r_B`` (from the centre of mass) moving along ``e_B``.

    Parameters
    ----------
    name : str
    mass : float
        Sloshing mass [kg], ``> 0``.
    r_B : array_like, shape ``(3,)``
        Rest position of the mass relative to the spacecraft centre of mass, body frame [m].
    direction_B : array_like, shape ``(3,)``
        Direction of motion (normalised here), body frame.
    omega_n : float
        Spring-mass (or pendulum) frequency [rad/s].
    zeta : float
        Damping ratio (baffles) [-].

    Returns
    -------
    FlexMode
        ``L_B = sqrt(m) r x e``, ``P_B = sqrt(m) e``. Sidi (1997), Sec. 11.3; Canuto et al. (2018), Sec 4.7.
    """
    m = float(check_finite("mass", mass))
    if m <= 0:
        raise InputError(f"mass: expected a sloshing mass > 0 [kg], got {m}")
    r = np.array(_vec3("r_B", r_B))
    e = np.array(_vec3("direction_B", direction_B))
    if np.linalg.norm(e) < 1e-12:
        raise InputError("direction_B: a zero direction has no motion; give the slosh direction")
    e = e / np.linalg.norm(e)
    return FlexMode(name, omega_n, zeta, math.sqrt(m) * np.cross(r, e), math.sqrt(m) * e)


def pendulum_slosh_frequency(accel: float, length: float) -> float:
    """Pendulum sloshing frequency ``sqrt(a / l)`` [rad/s] under acceleration ``a`` [m/s^2], length ``l`` [m]."""
    a = float(check_finite("accel", accel))
    ln = float(check_finite("length", length))
    if a <= 0 or ln <= 0:
        raise InputError(f"accel, length: expected both > 0 (a = {a} m/s^2, l = {ln} m); no acceleration, no pendulum")
    return math.sqrt(a / ln)


def _modes(modes: Sequence[FlexMode]) -> list[FlexMode]:
    ms = list(modes)
    if not ms:
        raise InputError("modes: give at least one FlexMode")
    for m in ms:
        if not isinstance(m, FlexMode):
            raise InputError(
                f"modes: expected FlexMode values (FlexMode, FlexMode.from_frequency, slosh_mode), got {m!r}"
            )
    names = [m.name for m in ms]
    if len(set(names)) != len(names):
        raise InputError(f"modes: repeated mode names {names}; every mode needs its own name")
    return ms


def hub_inertia(J_B, modes: Sequence[FlexMode]) -> np.ndarray:
    """Inertia of the hub with the appendages clamped out: ``J - L^T L`` [kg m^2], checked positive definite.

    Raises
    ------
    InertiaError
        ``J_B`` invalid, or ``J - L^T L`` not positive definite (the couplings exceed the inertia: the
        modal data do not belong to this spacecraft).
    """
    J = validate_inertia(J_B)
    L = np.array([m.L_B for m in _modes(modes)])
    Jh = J - L.T @ L
    ev = np.linalg.eigvalsh(0.5 * (Jh + Jh.T))
    if ev[0] <= 0:
        raise InertiaError(
            f"modes: J - L^T L has eigenvalues {ev} kg m^2, not positive definite; the rotational couplings "
            "L_B are too large for J_B (check the modal participation factors and their units, sqrt(kg) m)"
        )
    return Jh


def _mode_symbols(ms):
    eta = symbols([f"{m.name}_eta" for m in ms])
    etadot = symbols([f"{m.name}_etadot" for m in ms])
    pw = symbols([f"{m.name}_omega_n" for m in ms])
    pz = symbols([f"{m.name}_zeta" for m in ms])
    defaults = {f"{m.name}_omega_n": m.omega_n for m in ms} | {f"{m.name}_zeta": m.zeta for m in ms}
    L = ca.DM(np.array([m.L_B for m in ms]))
    P = ca.DM(np.array([m.P_B for m in ms]))
    return eta, etadot, pw, pz, defaults, L, P


def appendage_model(modes: Sequence[FlexMode], name: str = "appendage") -> Model:
    """Flexible/sloshing modes driven by a prescribed hub motion; outputs the reaction on the hub.

    Parameters
    ----------
    modes : sequence of FlexMode
    name : str

    Returns
    -------
    Model
        States ``<mode>_eta, <mode>_etadot``; inputs ``omegadot_BN_B_x..z`` [rad/s^2] and ``a_B_x..z``
        [m/s^2]; parameters ``<mode>_omega_n``, ``<mode>_zeta``; outputs ``tau_flex_B_x..z`` [N m] and
        ``f_flex_B_x..z`` [N] (``-L^T d2eta/dt2``, ``-P^T d2eta/dt2``: direct feedthrough of the inputs).

    Notes
    -----
    Canuto et al. (2018), Sec 4.7. To close the loop with a rigid body use :func:`rigid_flexible_model`
    (feeding ``tau_flex`` back through ``connect`` would be an algebraic loop).
    """
    ms = _modes(modes)
    eta, etadot, pw, pz, defaults, L, P = _mode_symbols(ms)
    wd = symbols("omegadot_BN_B_x omegadot_BN_B_y omegadot_BN_B_z")
    a = symbols("a_B_x a_B_y a_B_z")
    etadd = -2 * pz * pw * etadot - pw**2 * eta - ca.mtimes(L, wd) - ca.mtimes(P, a)
    y = ca.vertcat(-ca.mtimes(L.T, etadd), -ca.mtimes(P.T, etadd))
    return Model.build(
        name,
        x=ca.vertcat(eta, etadot),
        u=ca.vertcat(wd, a),
        p=ca.vertcat(pw, pz),
        rhs=ca.vertcat(etadot, etadd),
        y=y,
        outputs=["tau_flex_B_x", "tau_flex_B_y", "tau_flex_B_z", "f_flex_B_x", "f_flex_B_y", "f_flex_B_z"],
        defaults=defaults,
    )


def rigid_flexible_model(J_B, modes: Sequence[FlexMode], *, name: str = "rigid_flex") -> Model:
    """Rigid spacecraft with flexible appendages and/or sloshing, coupled (hybrid coordinates).

    Parameters
    ----------
    J_B : array_like, shape ``(3, 3)`` or ``(3,)``
        Inertia of the whole undeformed spacecraft about its centre of mass [kg m^2] (default of the
        ``J_B_*`` parameters; validated, and ``J - L^T L`` must be positive definite).
    modes : sequence of FlexMode
    name : str

    Returns
    -------
    Model
        States ``q_BN_0..3, omega_BN_B_x..z`` (names of :func:`~emcraft.symbolic.rigid_body.rigid_body_model`)
        then ``<mode>_eta`` and ``<mode>_etadot``; inputs ``tau_B_x..z`` [N m] and, when a mode has
        translational coupling, ``a_B_x..z`` [m/s^2]; disturbances ``tau_d_B_x..z`` [N m]; parameters
        the six ``J_B_*`` entries and ``<mode>_omega_n``, ``<mode>_zeta``. Outputs: the states.

    Raises
    ------
    InertiaError
        Invalid inertia or ``J - L^T L`` not positive definite.

    Notes
    -----
    Canuto et al. (2018), Sec 4.7 and Ch 14 (SISO case with a flexible appendage): with one axis of inertia
    ``J`` and one mode of coupling ``l``, the free-free (unconstrained) frequency is
    ``omega sqrt(J / (J - l^2))`` (checked by a test through ``linearize``).
    """
    ms = _modes(modes)
    hub_inertia(J_B, ms)
    J0 = validate_inertia(J_B)
    eta, etadot, pw, pz, mdef, L, P = _mode_symbols(ms)
    translational = any(np.any(np.array(m.P_B) != 0) for m in ms)
    q = symbols(QUAT_STATES)
    w = symbols(RATE_STATES)
    tau = symbols("tau_B_x tau_B_y tau_B_z")
    a = symbols("a_B_x a_B_y a_B_z") if translational else ca.SX.zeros(3, 1)
    td = symbols("tau_d_B_x tau_d_B_y tau_d_B_z")
    pJ = symbols(INERTIA_PARAMS)
    J = inertia_matrix(pJ)
    J_hub = J - ca.mtimes(L.T, L)
    modal = 2 * pz * pw * etadot + pw**2 * eta + ca.mtimes(P, a)
    wdot = euler_equations(w, J_hub, tau + td + ca.mtimes(L.T, modal), ca.mtimes(L.T, ca.mtimes(L, w) + etadot))
    etadd = -modal - ca.mtimes(L, wdot)
    u = ca.vertcat(tau, a) if translational else tau
    defaults = inertia_params(J0) | mdef
    units = {n: "-" for n in QUAT_STATES} | {n: "rad/s" for n in RATE_STATES}
    units |= {f"{m.name}_eta": "sqrt(kg) m" for m in ms} | {f"{m.name}_etadot": "sqrt(kg) m/s" for m in ms}
    return Model.build(
        name,
        x=ca.vertcat(q, w, eta, etadot),
        u=u,
        w=td,
        p=ca.vertcat(pJ, pw, pz),
        rhs=ca.vertcat(quaternion_kinematics(q, w), wdot, etadot, etadd),
        defaults=defaults,
        units=units,
    )


def hybrid_energy_momentum(x, J_B, modes: Sequence[FlexMode]) -> tuple[np.ndarray, np.ndarray]:
    """Mechanical energy [J] and inertial angular momentum ``H_N`` [N m s] of :func:`rigid_flexible_model` states.

    ``E = 1/2 [w; deta]^T [[J, L^T], [L, I]] [w; deta] + 1/2 eta^T Omega^2 eta`` and
    ``H_N = dcm_BN^T (J w + L^T deta)``; both are conserved without torques and damping (a test checks it).

    Parameters
    ----------
    x : array_like, shape ``(nx,)`` or ``(n, nx)``
        States in the order of :func:`rigid_flexible_model`.
    J_B : array_like
        Inertia [kg m^2].
    modes : sequence of FlexMode

    Returns
    -------
    E : shape ``()`` or ``(n,)``; H_N : shape ``(3,)`` or ``(n, 3)``.
    """
    from .attitude import dcm_from_quat

    ms = _modes(modes)
    J = validate_inertia(J_B)
    k = len(ms)
    X = check_finite("x", x)
    single = X.ndim == 1
    X = np.atleast_2d(X)
    if X.shape[1] != 7 + 2 * k:
        raise ShapeError(f"x: expected {7 + 2 * k} states per row, got {X.shape[1]}")
    q, w, eta, etad = X[:, :4], X[:, 4:7], X[:, 7 : 7 + k], X[:, 7 + k :]
    L = np.array([m.L_B for m in ms])
    Om2 = np.array([m.omega_n**2 for m in ms])
    h_B = w @ J.T + etad @ L
    E = 0.5 * np.einsum("ni,ij,nj->n", w, J, w) + np.einsum("ni,ki,nk->n", w, L, etad)
    E = E + 0.5 * np.sum(etad**2, axis=1) + 0.5 * np.sum(Om2 * eta**2, axis=1)
    H = np.einsum("nji,nj->ni", dcm_from_quat(q), h_B)
    return (E[0], H[0]) if single else (E, H)


__all__ = [
    "FlexMode",
    "slosh_mode",
    "pendulum_slosh_frequency",
    "hub_inertia",
    "appendage_model",
    "rigid_flexible_model",
    "hybrid_energy_momentum",
]
