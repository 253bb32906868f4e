"""EGM2008 geopotential to degree and order 20: tesseral and sectoral harmonics (Canuto et al. 2018, Sec 4.2).

``U(r) = GM / r sum_{n=0}^{N} (a/r)^n sum_{m=0}^{min(n, M)} Pbar_nm(sin phi) (Cbar_nm cos m lambda + Sbar_nm
sin m lambda)`` in the Earth-fixed frame E (ITRF), with the fully normalised EGM2008 tide-free coefficients
shipped in ``symbolic/data/egm2008_deg20.gfc`` (Pavlis et al. 2012, released by NGA for public use; the
truncation, its source package and licence are in the file header), ``GM = 3.986004415e14 m^3/s^2``,
``a = 6378136.3 m``.

The acceleration is the gradient computed by the singularity-free recursion of Montenbruck & Gill (2000),
Sec. 3.2.5 (:mod:`~emcraft.symbolic.harmonics`, shared with the IGRF field) on unnormalised coefficients
``C_nm = N_nm Cbar_nm``, ``N_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!)``: to degree 20 the
unnormalised solid harmonics stay within double range (``(n + m)! < 1e49``) and the sum is accurate to a
few 1e-15 relative (tested against a direct Legendre sum). One CasADi expression, numpy batches through
``dual``. In the GCRF: ``a_N = dcm_EN^T a_E(dcm_EN r_N)`` (:func:`geopotential_acceleration_inertial`, with
``dcm_EN`` from :func:`~emcraft.symbolic.frames.dcm_EN_iau2006` or, in dynamics,
:func:`~emcraft.symbolic.frames.dcm_EN_model`).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from .arrays import dual
from .errors import InputError
from .harmonics import solid_harmonic_gradient

_GFC = Path(__file__).with_name("data") / "egm2008_deg20.gfc"

EGM2008_GM = 3.986004415e14
"""GM of the EGM2008 coefficients [m^3/s^2]."""

EGM2008_RADIUS = 6378136.3
"""Reference radius of the EGM2008 coefficients [m]."""

EGM2008_NMAX = 20
"""Highest degree (and order) shipped."""


@cache
def egm2008_coefficients() -> tuple[np.ndarray, np.ndarray]:
    """Fully normalised EGM2008 tide-free ``Cbar[n, m], Sbar[n, m]``, shape ``(21, 21)`` (n, m <= 20).

    Pavlis et al. (2012), J. Geophys. Res. 117, B04406; NGA public release (file header).
    """
    C = np.zeros((EGM2008_NMAX + 1, EGM2008_NMAX + 1))
    S = np.zeros_like(C)
    for line in _GFC.read_text().splitlines():
        p = line.split()
        if p and p[0] == "gfc":
            n, m = int(p[1]), int(p[2])
            C[n, m], S[n, m] = (float(v.replace("d", "e").replace("D", "e")) for v in p[3:5])
    return C, S


@cache
def _unnormalised(degree: int, order: int, central: bool) -> tuple[np.ndarray, np.ndarray]:
    Cb, Sb = egm2008_coefficients()
    C = np.zeros_like(Cb)
    S = np.zeros_like(Sb)
    for n in range(degree + 1):
        for m in range(min(n, order) + 1):
            f = math.sqrt((1 if m == 0 else 2) * (2 * n + 1) * math.factorial(n - m) / math.factorial(n + m))
            C[n, m], S[n, m] = Cb[n, m] * f, Sb[n, m] * f
    if not central:
        C[0, 0] = 0.0
    return C, S


def _check(degree, order):
    if not isinstance(degree, int) or not 2 <= degree <= EGM2008_NMAX:
        raise InputError(f"degree: expected an integer 2..{EGM2008_NMAX} (EGM2008 shipped to degree 20), got {degree!r}")
    if order is None:
        return degree
    if not isinstance(order, int) or not 0 <= order <= degree:
        raise InputError(f"order: expected an integer 0..degree ({degree}), got {order!r}")
    return order


@dual((3,), out=(3,))
def geopotential_accel_e(r_BE_E, degree, order, central):
    """Traced body of :func:`geopotential_acceleration` (arguments unchecked); ``(3,)`` [m] -> ``(3,)`` [m/s^2]."""
    C, S = _unnormalised(degree, order, central)
    return EGM2008_GM / EGM2008_RADIUS**2 * solid_harmonic_gradient(r_BE_E, EGM2008_RADIUS, C, S, degree, order)


def geopotential_acceleration(r_BE_E, degree: int = EGM2008_NMAX, order: int | None = None, central: bool = False):
    """EGM2008 gravitational acceleration in Earth-fixed components.

    Parameters
    ----------
    r_BE_E : array_like or casadi, shape ``(3,)`` or ``(n, 3)``
        Position from the Earth's centre, ITRF [m]; outside the Brillouin sphere (``|r| > a``) for the
        series to converge.
    degree : int
        Highest degree 2..20 (static).
    order : int, optional
        Highest order 0..degree (default ``degree``; 0 keeps the zonal terms only).
    central : bool
        Include the central ``-GM r / |r|^3`` term (default: perturbation only).

    Returns
    -------
    a_E : shape ``(3,)`` or ``(n, 3)`` [m/s^2], ITRF components.

    Raises
    ------
    InputError
        ``degree`` or ``order`` out of range, non-finite position.

    Notes
    -----
    Montenbruck & Gill (2000), eqs. 3.29-3.33; Pavlis et al. (2012) coefficients; Canuto et al. (2018),
    Sec 4.2. The zonal part equals :func:`~emcraft.symbolic.gravity.zonal_acceleration` with
    :data:`~emcraft.symbolic.gravity.J_EARTH` (tested).
    """
    order = _check(degree, order)
    return geopotential_accel_e(r_BE_E, int(degree), int(order), bool(central))


@dual((3,), (3, 3), out=(3,))
def geopotential_accel_n(r_BN_N, dcm_EN, degree, order, central):
    """Traced body of :func:`geopotential_acceleration_inertial` (arguments unchecked), GCRF [m] -> [m/s^2]."""
    C, S = _unnormalised(degree, order, central)
    r_E = ca.mtimes(dcm_EN, r_BN_N)
    a_E = EGM2008_GM / EGM2008_RADIUS**2 * solid_harmonic_gradient(r_E, EGM2008_RADIUS, C, S, degree, order)
    return ca.mtimes(dcm_EN.T, a_E)


def geopotential_acceleration_inertial(
    r_BN_N, dcm_EN, degree: int = EGM2008_NMAX, order: int | None = None, central: bool = False
):
    """EGM2008 acceleration in GCRF components: ``dcm_EN^T a_E(dcm_EN r_N)``.

    Parameters
    ----------
    r_BN_N : array_like or casadi, shape ``(3,)`` or ``(n, 3)``
        Position from the Earth's centre, GCRF [m].
    dcm_EN : array_like or casadi, shape ``(3, 3)`` or ``(n, 3, 3)``
        GCRF -> ITRF rotation (:func:`~emcraft.symbolic.frames.dcm_EN_iau2006`,
        :func:`~emcraft.symbolic.frames.dcm_EN_model`); orthogonality is the caller's.
    degree, order, central
        As :func:`geopotential_acceleration`.

    Returns
    -------
    a_N : shape ``(3,)`` or ``(n, 3)`` [m/s^2]. Canuto et al. (2018), Sec 4.2.
    """
    order = _check(degree, order)
    return geopotential_accel_n(r_BN_N, dcm_EN, int(degree), int(order), bool(central))


__all__ = [
    "EGM2008_GM",
    "EGM2008_RADIUS",
    "EGM2008_NMAX",
    "egm2008_coefficients",
    "geopotential_acceleration",
    "geopotential_acceleration_inertial",
]
