"""Gradient of an exterior spherical-harmonic potential in Cartesian components (one algorithm, two users).

For ``U(r) = (K / a) sum_{n,m} (a/r)^{n+1} P_nm(sin phi) (C_nm cos m lambda + S_nm sin m lambda)`` with
unnormalised coefficients ``C_nm, S_nm``, :func:`solid_harmonic_gradient` returns ``(a / K) grad U`` from
the singularity-free recursion of Montenbruck & Gill (*Satellite Orbits*, 2000, Sec. 3.2.4-3.2.5, eqs.
3.29-3.33) for the solid harmonics ``V_nm, W_nm`` (no division by ``cos phi``: valid at the poles). It is
used by the IGRF field (:mod:`~emcraft.symbolic.magnetic`, ``K = a``) and the EGM2008 geopotential
(:mod:`~emcraft.symbolic.geopotential`, ``K = GM``). CasADi expressions; static coefficient arrays.
Canuto et al. (2018), Sec 4.2 (gravity) and Sec 4.6 (magnetic field).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np


def solid_harmonic_gradient(r_E, a: float, C: np.ndarray, S: np.ndarray, nmax: int, mmax: int | None = None):
    """``(a / K) grad U`` of the potential with unnormalised ``C[n, m], S[n, m]`` up to ``nmax``, order ``mmax``.

    Parameters
    ----------
    r_E : casadi
        Position in the body-fixed frame of the coefficients [m], ``(3, 1)``; not the origin.
    a : float
        Reference radius of the coefficients [m].
    C, S : numpy.ndarray, shape ``(>= nmax + 1, >= nmax + 1)``
        Unnormalised coefficients (zero terms are skipped; include ``C[0, 0]`` for the central term).
    nmax : int
        Highest degree.
    mmax : int, optional
        Highest order (default ``nmax``).

    Returns
    -------
    casadi ``(3, 1)``: multiply by ``K / a^2`` for the gradient of ``U``. Montenbruck & Gill (2000),
    eq. 3.33.
    """
    mmax = nmax if mmax is None else min(mmax, nmax)
    x, y, z = r_E[0], r_E[1], r_E[2]
    r2 = x * x + y * y + z * z
    rho = a * a / r2
    x0, y0, z0 = a * x / r2, a * y / r2, a * z / r2
    N = nmax + 1
    V = [[0.0] * (N + 2) for _ in range(N + 2)]
    W = [[0.0] * (N + 2) for _ in range(N + 2)]
    V[0][0] = a / ca.sqrt(r2)
    W[0][0] = 0.0 * x
    for m in range(min(N, mmax + 1) + 1):
        if m > 0:
            V[m][m] = (2 * m - 1) * (x0 * V[m - 1][m - 1] - y0 * W[m - 1][m - 1])
            W[m][m] = (2 * m - 1) * (x0 * W[m - 1][m - 1] + y0 * V[m - 1][m - 1])
        if m + 1 <= N:
            V[m + 1][m] = (2 * m + 1) * z0 * V[m][m]
            W[m + 1][m] = (2 * m + 1) * z0 * W[m][m]
        for n in range(m + 2, N + 1):
            V[n][m] = ((2 * n - 1) * z0 * V[n - 1][m] - (n + m - 1) * rho * V[n - 2][m]) / (n - m)
            W[n][m] = ((2 * n - 1) * z0 * W[n - 1][m] - (n + m - 1) * rho * W[n - 2][m]) / (n - m)
    gx = gy = gz = 0.0
    for n in range(nmax + 1):
        for m in range(min(n, mmax) + 1):
            c, s = float(C[n, m]), float(S[n, m])
            if c == 0.0 and s == 0.0:
                continue
            if m == 0:
                gx = gx - c * V[n + 1][1]
                gy = gy - c * W[n + 1][1]
            else:
                fac = math.factorial(n - m + 2) / math.factorial(n - m)
                gx = gx + 0.5 * (
                    -c * V[n + 1][m + 1] - s * W[n + 1][m + 1] + fac * (c * V[n + 1][m - 1] + s * W[n + 1][m - 1])
                )
                gy = gy + 0.5 * (
                    -c * W[n + 1][m + 1] + s * V[n + 1][m + 1] + fac * (-c * W[n + 1][m - 1] + s * V[n + 1][m - 1])
                )
            gz = gz + (n - m + 1) * (-c * V[n + 1][m] - s * W[n + 1][m])
    return ca.vertcat(gx, gy, gz) + 0.0 * x


__all__ = ["solid_harmonic_gradient"]
