"""Circular LEO orbit + geomagnetic field + magnetic torquers as one CasADi truth plant.

Used by ``ch07-bdot-detumbling`` and ``ch07-wheels-magnetic``. The orbit is the exact circular Kepler
motion ``r_BN_N(t) = a (cos(n t) P + sin(n t) Q)`` with ``P, Q`` the in-plane unit vectors at the
ascending node (from :func:`emcraft.symbolic.orbits.rv_from_elements`); the Earth-fixed frame is
``dcm_EN(theta0 + omega_E t)``; the field in inertial components is
:func:`emcraft.symbolic.magnetic.igrf_field_inertial`, truncated at degree 1 (the tilted dipole, equal to
:func:`~emcraft.symbolic.magnetic.dipole_field`) or at degree ``nmax`` (the full IGRF-14); the
torque on the body is ``m_B x b_B`` (:func:`emcraft.symbolic.wheels.magnetic_torque`). Canuto et al.
(2018), Sec 4.6 (magnetic field), Sec 9.7 (magnetic torquers).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .attitude import dcm_from_quat
from .constants import MU_EARTH, OMEGA_EARTH, R_EARTH
from .errors import InputError
from .magnetic import igrf_field_inertial
from .model import Model, connect, symbols
from .orbits import rv_from_elements
from .rigid_body import QUAT_STATES
from .wheels import magnetic_torque

B_N_OUTPUTS = ("b_N_x", "b_N_y", "b_N_z")
"""Truth outputs of the inertial field [T] (the inputs of :meth:`emcraft.symbolic.sensors.Magnetometer.model`)."""

DIPOLE_INPUTS = ("m_B_x", "m_B_y", "m_B_z")
"""Truth inputs: torquer dipole [A m^2], body axes."""


def orbit_rate(alt: float) -> float:
    """Mean motion ``n = sqrt(mu / a^3)`` [rad/s] of a circular orbit at altitude ``alt`` [m] (Canuto et al. 2018, Ch 3)."""
    return float(np.sqrt(MU_EARTH / (R_EARTH + alt) ** 3))


def field_environment(
    alt: float, inc: float, raan: float = 0.0, theta0: float = 0.0, *, field: str = "dipole", nmax: int = 13,
    year: float = 2020.0,
) -> Model:  # fmt: skip
    """Stateless environment: ``(t, q_BN, m_B) -> (tau_mag_B, b_N)``.

    Parameters
    ----------
    alt : float
        Circular-orbit altitude [m].
    inc, raan : float
        Inclination and right ascension of the ascending node [rad].
    theta0 : float
        Earth rotation angle at ``t = 0`` [rad].
    field : {"dipole", "igrf"}
    nmax : int
        IGRF truncation degree (``field="igrf"``).
    year : float
        Decimal year of the IGRF-14 coefficients.

    Returns
    -------
    Model
        Continuous, no states; inputs ``q_in_0..3`` (attitude ``q_BN``), ``m_B_x..z`` [A m^2]; outputs
        ``tau_mag_B_x..z`` [N m] and ``b_N_x..z`` [T].
    """
    a = R_EARTH + alt
    r0, v0 = rv_from_elements(a, 0.0, inc, raan, 0.0, 0.0)
    P, Q = np.asarray(r0) / a, np.asarray(v0) / np.linalg.norm(v0)
    n = orbit_rate(alt)
    t = ca.SX.sym("t")
    r_N = a * (ca.cos(n * t) * ca.DM(P) + ca.sin(n * t) * ca.DM(Q))
    if field not in ("dipole", "igrf"):
        raise InputError(f"field: expected 'dipole' (tilted dipole) or 'igrf' (IGRF-14 to degree nmax), got {field!r}")
    # the tilted dipole is the IGRF-14 expansion truncated at degree 1 (equal to dipole_field, tested)
    b_N = igrf_field_inertial(r_N, theta0 + OMEGA_EARTH * t, year, 1 if field == "dipole" else nmax)
    q = symbols([f"q_in_{k}" for k in range(4)])
    m = symbols(DIPOLE_INPUTS)
    b_B = ca.mtimes(dcm_from_quat(q), b_N)
    tau = magnetic_torque(m, b_B)
    return Model.build(
        "leo_field",
        t=t,
        x=ca.SX(0, 1),
        u=ca.vertcat(q, m),
        rhs=ca.SX(0, 1),
        y=ca.vertcat(tau, b_N),
        outputs=["tau_mag_B_x", "tau_mag_B_y", "tau_mag_B_z", *B_N_OUTPUTS],
        units={**{f"tau_mag_B_{c}": "N m" for c in "xyz"}, **{b: "T" for b in B_N_OUTPUTS}},
    )


def magnetic_plant(body: Model, env: Model, *, name: str = "magnetic_plant") -> Model:
    """Rigid body driven by the torquers: ``tau_B = m_B x b_B`` wired in, ``b_N`` added to the outputs.

    Parameters
    ----------
    body : Model
        :func:`emcraft.symbolic.rigid_body.rigid_body_model` (with or without wheels).
    env : Model
        :func:`field_environment`.

    Returns
    -------
    Model
        States and outputs of ``body`` plus ``b_N_x..z``; inputs ``m_B_x..z`` and the wheel torques.
    """
    wiring = {f"q_in_{k}": QUAT_STATES[k] for k in range(4)}
    wiring.update({f"tau_B_{c}": f"tau_mag_B_{c}" for c in "xyz"})
    return connect([body, env], wiring, name=name, outputs=list(body.outputs) + list(B_N_OUTPUTS))


def field_along_orbit(env: Model, t: np.ndarray) -> np.ndarray:
    """Inertial field ``b_N(t)`` [T], shape ``(n, 3)``, evaluated on the environment's output map.

    Parameters
    ----------
    env : Model
        From :func:`field_environment`.
    t : numpy.ndarray
        Times [s], shape ``(n,)``.
    """
    h = env.output.map(t.size)
    U = np.zeros((env.nu, t.size))
    U[0] = 1.0
    return np.asarray(h(t.reshape(1, -1), np.zeros((0, t.size)), U, np.zeros((0, t.size)), np.zeros((0, t.size)))).T[
        :, 3:6
    ]
