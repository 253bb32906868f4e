"""Atmospheric density and cannonball drag (Canuto et al. 2018, Ch 4; Vallado 2013, Ch 8).

Two density models behind one interface, :func:`density`:

- ``"exponential"``: the full exponential model of Vallado (2013), Table 8-4 (CIRA-72 based), shipped as
  ``symbolic/data/vallado_exponential_atmosphere.csv`` with its source. ``rho(h) = rho0 exp(-(h - h0)/H)``
  with the row of the largest base altitude ``h0 <= h``; rows from 0 km to 1000 km, the last row applies
  above 1000 km. It is written in CasADi (a chain of ``if_else``), so it enters symbolic models,
  Jacobians, integrators and generated C. Altitudes below 0 km are below the table: the numeric path
  raises :class:`~emcraft.symbolic.errors.InputError`; the CasADi path cannot raise and clamps to the
  sea-level row (state it in your model if you can reach it).
- ``"msis"``: NRLMSISE-00 / MSIS 2.x through the PyPI package ``pymsis`` (numeric only, needs geodetic
  latitude/longitude, a UTC epoch and solar/geomagnetic indices; no download: the indices are given).
  :func:`msis_available` says whether it is installed.

Altitude: the table is indexed by the height above the ellipsoid. :func:`altitude` returns the
spherical height ``|r| - R`` or (default) a first-order ellipsoidal height ``|r| - R (1 - f sin^2 phi)``
with ``phi`` the geocentric latitude (error below ~50 m for LEO against the exact geodetic height).
"""

from __future__ import annotations

import csv
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from .arrays import check_finite, dual, is_casadi, numeric_guard
from .constants import F_EARTH, OMEGA_EARTH, R_EARTH
from .errors import InputError

DATA_FILE = Path(__file__).with_name("data") / "vallado_exponential_atmosphere.csv"
"""Path of the exponential-atmosphere table (Vallado 2013, Table 8-4)."""


@lru_cache(maxsize=1)
def exponential_table() -> np.ndarray:
    """The exponential-atmosphere table in SI units.

    Returns
    -------
    numpy.ndarray
        Shape ``(28, 3)``: base altitude ``h0`` [m], nominal density ``rho0`` [kg/m^3], scale height ``H`` [m].
        Source: Vallado (2013), Table 8-4 (see the data file header).
    """
    rows = []
    with open(DATA_FILE) as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    for rec in csv.DictReader(lines):
        rows.append((float(rec["h0_km"]) * 1e3, float(rec["rho0_kg_m3"]), float(rec["H_km"]) * 1e3))
    tab = np.array(rows)
    tab.setflags(write=False)
    return tab


@dual((), out=())
def density_table_expr(h):
    """Exponential-table density without the altitude check (CasADi expression or numeric batch).

    ``h`` height above the ellipsoid [m], scalar or ``(n,)``; returns [kg/m^3]. Below 0 m it extrapolates the
    sea-level row. Prefer :func:`density_exponential`, which checks numeric input.
    """
    tab = exponential_table()
    rho = tab[0, 1] * ca.exp(-(h - tab[0, 0]) / tab[0, 2])
    for h0, rho0, H in tab[1:]:
        rho = ca.if_else(h >= h0, rho0 * ca.exp(-(h - h0) / H), rho)
    return rho


def density_exponential(h):
    """Density of the exponential atmosphere (Vallado 2013, Table 8-4).

    Parameters
    ----------
    h : float, array_like or casadi
        Height above the ellipsoid [m]; scalar or ``(n,)``.

    Returns
    -------
    rho : same shape as ``h`` [kg/m^3].

    Raises
    ------
    InputError
        (numeric path) ``h < 0``: below the table.
    NonFiniteError
        NaN/Inf altitude.

    Notes
    -----
    Piecewise exponential, continuous to the table's 3-4 digits at the row boundaries. Canuto et al.
    (2018) Ch 4; Vallado (2013), Table 8-4.
    """
    if is_casadi(h):
        return density_table_expr(h)
    a = check_finite("h", h)
    if np.any(a < 0.0):
        raise InputError(
            f"h: altitude {float(np.min(a)):.6g} m is below the exponential-atmosphere table (0 m to 1000 km and "
            "above); pass a height above the ellipsoid >= 0 m (a position inside the Earth?)"
        )
    return density_table_expr(a)


def msis_available() -> bool:
    """True if the optional MSIS model (PyPI package ``pymsis``) can be imported."""
    try:
        import pymsis  # noqa: F401
    except ImportError:
        return False
    return True


def density_msis(h, lat_rad, lon_rad, epoch, f107: float = 150.0, f107a: float = 150.0, ap: float = 4.0, version=0):
    """Total mass density of NRLMSISE-00 (``version=0``) or MSIS 2.x (``version=2``) through ``pymsis``.

    Parameters
    ----------
    h : float or array_like
        Geodetic height [m], ``(n,)`` or scalar.
    lat_rad, lon_rad : float or array_like
        Geodetic latitude and longitude [rad], same shape as ``h`` or scalars.
    epoch : numpy.datetime64 or str
        UTC epoch (one for all points, or an array of the same shape as ``h``).
    f107, f107a : float
        Daily and 81-day mean F10.7 solar flux [sfu]; default 150 (moderate activity).
    ap : float
        Daily geomagnetic Ap index; default 4 (quiet).
    version : {0, 2}
        0 = NRLMSISE-00 (Picone et al. 2002), 2 = MSIS 2.0 (Emmert et al. 2021).

    Returns
    -------
    rho : numpy.ndarray or float [kg/m^3]

    Raises
    ------
    InputError
        ``pymsis`` is not installed (install it with ``pip install pymsis``), or ``h < 0``.
    """
    try:
        import pymsis
    except ImportError:
        raise InputError(
            "model='msis': the optional package pymsis is not installed; `pip install pymsis` or use "
            "model='exponential'"
        ) from None
    hh = check_finite("h", h)
    if np.any(hh < 0.0):
        raise InputError(f"h: altitude {float(np.min(hh)):.6g} m is below the ground; pass h >= 0 m")
    lat = np.broadcast_to(np.degrees(check_finite("lat_rad", lat_rad)), hh.shape).reshape(-1)
    lon = np.broadcast_to(np.degrees(check_finite("lon_rad", lon_rad)), hh.shape).reshape(-1)
    ep = np.broadcast_to(np.asarray(epoch, dtype="datetime64[ns]"), hh.shape).reshape(-1)
    n = hh.size
    aps = np.full((n, 7), float(ap))
    out = pymsis.calculate(
        ep,
        lon,
        lat,
        hh.reshape(-1) / 1e3,
        f107s=np.full(n, float(f107)),
        f107as=np.full(n, float(f107a)),
        aps=aps,
        version=version,
    )
    rho = np.asarray(out).reshape(n, -1)[:, 0]
    return float(rho[0]) if hh.ndim == 0 else rho.reshape(hh.shape)


def density(h, model: str = "exponential", **kwargs):
    """Atmospheric density by the chosen model (one interface for the table and MSIS).

    Parameters
    ----------
    h : float, array_like or casadi
        Height above the ellipsoid [m].
    model : {"exponential", "msis", "auto"}
        ``"auto"`` uses MSIS when ``pymsis`` is installed and the MSIS keywords are given, else the table.
    **kwargs
        For MSIS: ``lat_rad``, ``lon_rad``, ``epoch`` (required), ``f107``, ``f107a``, ``ap``, ``version``.

    Returns
    -------
    rho [kg/m^3], shape of ``h``.

    Raises
    ------
    InputError
        Unknown model, altitude below the table, MSIS without its arguments or not installed.
    """
    if model == "auto":
        model = "msis" if (msis_available() and "epoch" in kwargs and not is_casadi(h)) else "exponential"
    if model == "exponential":
        return density_exponential(h)
    if model == "msis":
        missing = [k for k in ("lat_rad", "lon_rad", "epoch") if k not in kwargs]
        if missing:
            raise InputError(
                f"model='msis': missing arguments {missing} (geodetic latitude/longitude [rad], UTC epoch)"
            )
        if is_casadi(h):
            raise InputError("model='msis' is numeric only; use model='exponential' in symbolic models")
        return density_msis(h, **kwargs)
    raise InputError(f"model: expected 'exponential', 'msis' or 'auto', got {model!r}")


@dual((3,), out=())
def altitude(r_BN_N, ellipsoid: bool = True, R: float = R_EARTH, f: float = F_EARTH):
    """Height above the Earth [m] from an Earth-centred position.

    Parameters
    ----------
    r_BN_N : array_like or casadi
        Position relative to the Earth's centre, inertial or Earth-fixed components [m]; ``(3,)`` or ``(n, 3)``.
    ellipsoid : bool
        True: first-order ellipsoidal height ``|r| - R (1 - f sin^2 phi)`` (``phi`` geocentric latitude);
        False: spherical height ``|r| - R``. Static.
    R, f : float
        Equatorial radius [m] and flattening [-] (WGS-84 by default).

    Returns
    -------
    h : shape ``()`` or ``(n,)`` [m].
    """
    r = ca.sqrt(ca.dot(r_BN_N, r_BN_N))
    if not ellipsoid:
        return r - R
    s = r_BN_N[2] / r
    return r - R * (1.0 - f * s * s)


def _check_drag(r_BN_N, v_BN_N, Cd=2.2, A=1.1, m=1050.0, *args, **kwargs) -> None:
    """Numeric guard of :func:`drag_acceleration`: ``m > 0``, ``A >= 0``, ``Cd >= 0``."""
    for name, v, strict in (("m", m, True), ("A", A, False), ("Cd", Cd, False)):
        f = float(check_finite(name, v))
        if f < 0 or (strict and f == 0):
            raise InputError(
                f"{name}: expected {'> 0' if strict else '>= 0'} ({name} is the {dict(m='mass [kg]', A='reference area [m^2]', Cd='drag coefficient')[name]}), got {f:g}"
            )


@numeric_guard(_check_drag)
@dual((3,), (3,), out=(3,))
def drag_acceleration(
    r_BN_N, v_BN_N, Cd: float = 2.2, A: float = 1.1, m: float = 1050.0, omega_E: float = OMEGA_EARTH, ellipsoid=True
):
    """Cannonball drag acceleration in the co-rotating atmosphere, exponential density.

    Parameters
    ----------
    r_BN_N, v_BN_N : array_like or casadi
        Inertial position [m] and velocity [m/s] relative to the Earth's centre; ``(3,)`` or ``(n, 3)``.
    Cd : float
        Drag coefficient [-] (default 2.2, a free-molecular flat-plate value; GOCE-like).
    A : float
        Reference area [m^2] (default 1.1 m^2, the GOCE cross-section, docs/REFERENCE.md).
    m : float
        Mass [kg] (default 1050 kg, GOCE at launch). Numeric ``m <= 0``, ``A < 0`` or ``Cd < 0`` raise
        :class:`InputError`.
    omega_E : float
        Earth rotation rate [rad/s]; the atmosphere co-rotates with the Earth about the N z axis.
    ellipsoid : bool
        Altitude as in :func:`altitude`. Static.

    Returns
    -------
    a_N : shape ``(3,)`` or ``(n, 3)`` [m/s^2]: ``-1/2 rho |v_r| v_r Cd A / m`` with
    ``v_r = v - omega_E z x r``.

    Notes
    -----
    Canuto et al. (2018) Ch 4; Vallado (2013). ``Cd``, ``A``, ``m`` may be CasADi symbols (model
    parameters) on the CasADi path. The numeric path does not check the altitude: call
    :func:`density_exponential` on your altitudes first if they can be negative.
    """
    v_rel = ca.vertcat(v_BN_N[0] + omega_E * r_BN_N[1], v_BN_N[1] - omega_E * r_BN_N[0], v_BN_N[2])
    rho = density_table_expr(altitude(r_BN_N, ellipsoid))
    return -0.5 * rho * Cd * A / m * ca.norm_2(v_rel) * v_rel


__all__ = [
    "DATA_FILE",
    "exponential_table",
    "density_exponential",
    "density_table_expr",
    "density_msis",
    "density",
    "msis_available",
    "altitude",
    "drag_acceleration",
]
