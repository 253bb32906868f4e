"""Onboard control laws as library functions: B-dot magnetic detumbling and its gain.

- :func:`magnetic_equator_inclination`: the inclination ``xi_m`` of a circular orbit on the geomagnetic
  equator (tilted dipole);
- :func:`bdot_gain`: the Avanzini & Giulietti gain ``k = 2 n (1 + sin xi_m) J_min``;
- :func:`bdot_controller`: the one-step-difference B-dot law as a
  :class:`~emcraft.symbolic.controller.Controller`.

Canuto et al. (2018), Sec 7.6 (simple control laws); Avanzini & Giulietti, JGCD 35(4) 2012,
doi:10.2514/1.53074.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .controller import Controller
from .errors import InputError
from .magnetic import igrf_dipole
from .magnetic_plant import DIPOLE_INPUTS
from .model import symbols
from .orbits import rv_from_elements
from .wheels import magnetorquer_command


def magnetic_equator_inclination(inc: float, raan: float = 0.0, theta0: float = 0.0, year: float = 2020.0) -> float:
    """Inclination of a circular orbit on the geomagnetic equator ``xi_m`` [rad] at ``t = 0``.

    The angle between the orbit normal and the (south-pointing) IGRF dipole axis, Avanzini & Giulietti
    (2012), their ``xi_m``.

    Parameters
    ----------
    inc, raan : float
        Orbit inclination and right ascension of the ascending node [rad].
    theta0 : float
        Earth rotation angle at ``t = 0`` [rad].
    year : float
        Decimal year of the IGRF-14 dipole.
    """
    for k, v in (("inc", inc), ("raan", raan), ("theta0", theta0), ("year", year)):
        if not np.isfinite(v):
            raise InputError(f"{k}: expected a finite number, got {v}")
    r0, v0 = rv_from_elements(7e6, 0.0, inc, raan, 0.0, 0.0)
    h = np.cross(r0, v0)
    h /= np.linalg.norm(h)
    m_E = igrf_dipole(year)
    c, s = np.cos(theta0), np.sin(theta0)
    m_N = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ m_E  # dcm_EN^T m_E
    axis = -m_N / np.linalg.norm(m_N)
    return float(np.arccos(np.clip(h @ axis, -1.0, 1.0)))


def bdot_gain(n: float, xi: float, J_min: float) -> float:
    """Avanzini & Giulietti (2012) B-dot gain ``k = 2 n (1 + sin xi_m) J_min`` [N m s].

    Parameters
    ----------
    n : float
        Orbital rate [rad/s], > 0.
    xi : float
        :func:`magnetic_equator_inclination` [rad].
    J_min : float
        Smallest principal inertia [kg m^2], > 0.
    """
    if not (np.isfinite(n) and n > 0):
        raise InputError(f"n: expected an orbital rate > 0 [rad/s], got {n}")
    if not (np.isfinite(J_min) and J_min > 0):
        raise InputError(f"J_min: expected the smallest principal inertia > 0 [kg m^2], got {J_min}")
    if not np.isfinite(xi):
        raise InputError(f"xi: expected a finite angle [rad], got {xi}")
    return float(2.0 * n * (1.0 + np.sin(xi)) * J_min)


def bdot_controller(k: float, m_max: float, T: float, name: str = "bdot") -> Controller:
    """Onboard B-dot law ``m = -(k / |b|) d(b_hat)/dt`` as a :class:`~emcraft.symbolic.controller.Controller`.

    The field direction ``b_hat = b / |b|`` is differenced over one period; the dipole comes from the
    equivalent torque ``-k d(b_hat)/dt x b_hat`` through
    :func:`emcraft.symbolic.wheels.magnetorquer_command` (scaled as a whole to ``max |m_i| <= m_max``).

    Parameters
    ----------
    k : float
        Gain [N m s] (:func:`bdot_gain`).
    m_max : float
        Dipole limit per axis [A m^2].
    T : float
        Period [s].

    Returns
    -------
    Controller
        State ``b_hat_prev_x..z, primed``; measurement ``b_meas_B_x..z`` [T]; command ``m_B_x..z``
        [A m^2]; diagnostics ``b_hat_dot_x..z`` [1/s]. The first sample only primes the difference.
    """
    for nm, v in (("k", k), ("m_max", m_max), ("T", T)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{nm}: expected a number > 0, got {v}")
    t = ca.SX.sym("t")
    z = symbols("b_hat_prev_x b_hat_prev_y b_hat_prev_z primed")
    b = symbols("b_meas_B_x b_meas_B_y b_meas_B_z")
    bh = b / ca.norm_2(b)
    bdot = (bh - z[0:3]) / T * z[3]
    tau_des = -k * ca.cross(bdot, bh)
    m, _, _ = magnetorquer_command(tau_des, b, m_max)
    return Controller.build(
        name, t=t, z=z, y_meas=b, ref=None, z_next=ca.vertcat(bh, 1.0), u=m, out=bdot, T=T,
        z0=np.zeros(4), commands=list(DIPOLE_INPUTS), diagnostics=["b_hat_dot_x", "b_hat_dot_y", "b_hat_dot_z"],
    )  # fmt: skip


__all__ = ["magnetic_equator_inclination", "bdot_gain", "bdot_controller"]
