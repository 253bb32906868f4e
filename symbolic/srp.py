"""Solar radiation pressure force and torque on a flat-panel spacecraft (Sec 4.3).

A panel ``k`` lit by the Sun (``cos theta_k = n_k . s > 0``, ``s`` the unit vector from the spacecraft to
the Sun) with specular reflectivity ``rho_s``, diffuse reflectivity ``rho_d`` and absorptivity
``1 - rho_s - rho_d`` receives

``f_k = -P A_k cos theta_k [ (1 - rho_s) s + 2 (rho_s cos theta_k + rho_d / 3) n_k ]``

at its centre of pressure (Montenbruck & Gill 2000, Sec. 3.4.1, eq. 3.73; Wertz 1978, Sec. 17.2), with
``P = nu Phi / c (AU / d)^2`` the radiation pressure at distance ``d`` from the Sun and ``nu`` the shadow
function of :mod:`emcraft.symbolic.sun`. Canuto et al. (2018), Sec 4.3.
"""

from __future__ import annotations

import casadi as ca

from .aero import _check_panels
from .arrays import dual
from .constants import AU, SOLAR_FLUX_1AU, SPEED_OF_LIGHT
from .panels import PanelModel
from .sun import shadow_conical, shadow_cylindrical

SOLAR_PRESSURE_1AU = SOLAR_FLUX_1AU / SPEED_OF_LIGHT
"""Solar radiation pressure on an absorbing surface at 1 AU [N/m^2] (~4.54e-6)."""


@dual((3,), (), out=[(3,), (3,)])
def srp_panels_dual(s_B, pressure, panels):
    s = s_B / ca.norm_2(s_B)
    f = 0 * s_B
    tau = 0 * s_B
    for n_k, a_k, c_k, rs, rd in zip(panels.normals, panels.areas, panels.centres, panels.specular, panels.diffuse):
        n = ca.DM(n_k)
        cos_k = ca.fmax(ca.dot(n, s), 0.0)
        f_k = -pressure * a_k * cos_k * ((1.0 - rs) * s + 2.0 * (rs * cos_k + rd / 3.0) * n)
        f = f + f_k
        tau = tau + ca.cross(ca.DM(c_k), f_k)
    return f, tau


def srp_force_torque(s_B, pressure, panels: PanelModel):
    """Solar radiation pressure force and torque on a panel model.

    Parameters
    ----------
    s_B : array_like or casadi, shape ``(3,)`` or ``(n, 3)``
        Direction from the spacecraft to the Sun, body components (normalised here; must be non-zero).
    pressure : array_like or casadi, scalar or ``(n,)``
        Radiation pressure ``nu Phi / c (AU/d)^2`` [N/m^2], e.g. from :func:`solar_pressure`.
    panels : PanelModel

    Returns
    -------
    f_B : shape ``(3,)`` or ``(n, 3)`` [N]
    tau_B : shape ``(3,)`` or ``(n, 3)`` [N m], about the centre of mass.

    Notes
    -----
    Montenbruck & Gill (2000), eq. 3.73; Canuto et al. (2018), Sec 4.3.
    """
    _check_panels(panels, 1.0)
    return srp_panels_dual(s_B, pressure, panels)


@dual((3,), (3,), out=())
def solar_pressure(r_BN_N, r_sun_N, shadow: str = "conical"):
    """Radiation pressure at the spacecraft: ``nu(r) Phi / c (AU / |r_sun - r|)^2`` [N/m^2].

    Parameters
    ----------
    r_BN_N, r_sun_N : shape ``(3,)`` or ``(n, 3)`` [m]
        Spacecraft and Sun positions from the Earth's centre, one frame.
    shadow : {"conical", "cylindrical", "none"}
        Shadow model (keyword, static).

    Returns
    -------
    pressure : scalar or ``(n,)`` [N/m^2]. Montenbruck & Gill (2000), Sec. 3.4.
    """
    d = r_sun_N - r_BN_N
    p = SOLAR_PRESSURE_1AU * AU**2 / ca.dot(d, d)
    if shadow == "conical":
        return shadow_conical(r_BN_N, r_sun_N) * p
    if shadow == "cylindrical":
        return shadow_cylindrical(r_BN_N, r_sun_N) * p
    if shadow == "none":
        return p
    from .errors import InputError

    raise InputError(f"shadow: expected 'conical', 'cylindrical' or 'none', got {shadow!r}")


__all__ = ["SOLAR_PRESSURE_1AU", "srp_force_torque", "solar_pressure"]
