"""Time scales and Earth rotation angles (Canuto et al. 2018, Sec 2.5; Vallado 2013, Ch 3).

Epochs are **Julian dates** (days) in a named scale: ``jd_utc``, ``jd_tai``, ``jd_tt``, ``jd_ut1``
(docs/DESIGN.md: "epochs as TT/UTC Julian dates"). A single ``float64`` Julian date resolves about 40 us
(4.7e-10 day); that is 3e-9 rad of Earth rotation, far below what the rotation model neglects.

Scales:

- TAI (International Atomic Time); UTC = TAI - (TAI - UTC), the integer leap-second offset tabulated in
  ``symbolic/data/leap_seconds.txt`` (IERS Bulletin C; 37 s since 2017-01-01). A UTC Julian date cannot
  represent the leap second 23:59:60 itself: it maps to the next 00:00:00.
- TT (Terrestrial Time) = TAI + 32.184 s exactly (IAU 1991).
- UT1 (the Earth rotation angle clock) = UTC + DUT1, ``|DUT1| < 0.9 s`` (IERS Bulletin A). Without
  Bulletin A data :func:`ut1_from_utc` takes ``dut1 = 0``: at most 0.9 s, i.e. 13.5 arcsec of Earth
  rotation.

Earth rotation: :func:`earth_rotation_angle` (IAU 2000, the angle of the CIO-based GCRF -> ITRF rotation
of :mod:`emcraft.symbolic.frames`), :func:`gmst_iau1982` (Vallado eq. 3-47), :func:`gmst_iau2006` (IERS
Conventions 2010 eq. 5.32) and the apparent sidereal time: :func:`gast_iau2006a` (numeric, ERFA
``gst06a``: IAU 2006 precession, IAU 2000A nutation) and :func:`gast` (CasADi and numpy: GMST 2006 plus
an equation of the equinoxes from the ten largest nutation terms; error measured in the tests). All work on CasADi and numpy (batch on the first axis), except the calendar conversions
and the ERFA-backed functions, which are numeric.

Earth orientation parameters (polar motion ``xp, yp`` and ``UT1 - UTC``): :class:`EarthOrientation`
holds a table (IERS ``finals2000A`` format, :meth:`EarthOrientation.from_finals2000a`) and interpolates
it linearly; it is refused outside its span.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import erfa
import numpy as np

from .arrays import as_batch, check_finite, dual, is_casadi
from .errors import InputError

JD_J2000 = 2451545.0
"""Julian date of the J2000.0 epoch, 2000-01-01 12:00:00 TT [day]."""

MJD_OFFSET = 2400000.5
"""``MJD = JD - MJD_OFFSET`` [day]."""

TT_MINUS_TAI = 32.184
"""TT - TAI [s], exact by definition (IAU 1991 Resolution A4)."""

DAYS_PER_CENTURY = 36525.0
"""Julian century [day]."""

SECONDS_PER_DAY = 86400.0
"""Seconds per day [s]."""

LEAP_SECONDS_CHECKED = "2025-07"
"""Issue month of the last IERS Bulletin C checked against ``data/leap_seconds.txt``."""


def _load_leap_seconds() -> tuple[np.ndarray, np.ndarray]:
    text = resources.files(__package__).joinpath("data/leap_seconds.txt").read_text()
    ntp, dat = [], []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            a, b = line.split()[:2]
            ntp.append(int(a))
            dat.append(float(b))
    mjd = np.asarray(ntp, float) / SECONDS_PER_DAY + 15020.0
    return mjd + MJD_OFFSET, np.asarray(dat)


LEAP_SECONDS_JD_UTC, LEAP_SECONDS_TAI_MINUS_UTC = _load_leap_seconds()
"""Leap-second table: UTC Julian dates from which ``TAI - UTC`` [s] holds (IERS Bulletin C)."""


# ----------------------------------------------------------------------------------------------------
# calendar <-> Julian date (numeric)
# ----------------------------------------------------------------------------------------------------


def julian_date(year, month, day, hour=0, minute=0, second=0.0):
    """Julian date of a Gregorian calendar date and time of day (in whatever scale the time is given).

    Parameters
    ----------
    year, month, day : int or array_like of int
        Gregorian calendar date, year >= 1583, month 1..12, day 1..(days of that month) (broadcast
        together); ``julian_date(2023, 2, 31)`` raises :class:`InputError`.
    hour, minute : int or array_like
        Time of day.
    second : float or array_like
        Seconds (may be fractional; 60 for a leap second is accepted but maps to the next day).

    Returns
    -------
    jd : float or numpy.ndarray [day]

    Notes
    -----
    Meeus, *Astronomical Algorithms* (2nd ed., 1998), Ch 7; Vallado (2013), Algorithm 14;
    Canuto et al. (2018), Sec 2.5.
    """
    y, m, d = (np.asarray(check_finite(n, v)) for n, v in (("year", year), ("month", month), ("day", day)))
    h, mi, s = (np.asarray(check_finite(n, v)) for n, v in (("hour", hour), ("minute", minute), ("second", second)))
    for name, v, lo, hi in (("month", m, 1, 12), ("day", d, 1, 31), ("hour", h, 0, 24), ("minute", mi, 0, 60)):
        if np.any((v < lo) | (v > hi)) or np.any(v != np.floor(v)):
            raise InputError(f"{name}: expected an integer in {lo}..{hi}, got {v}")
    if np.any(y < 1583) or np.any(y != np.floor(y)):
        raise InputError(f"year: expected an integer year >= 1583 (Gregorian calendar), got {y}")
    if np.any((s < 0) | (s > 61)):
        raise InputError(f"second: expected 0 <= second <= 61, got {s}")
    leap = ((y % 4 == 0) & (y % 100 != 0)) | (y % 400 == 0)
    n_days = np.where(m == 2, np.where(leap, 29, 28), np.where(np.isin(m, (4, 6, 9, 11)), 30, 31))
    if np.any(d > n_days):
        k = np.argmax(np.broadcast_to(d > n_days, np.broadcast(y, m, d).shape))
        yk, mk, dk = (np.broadcast_to(v, np.broadcast(y, m, d).shape).flat[k] for v in (y, m, d))
        nk = np.broadcast_to(n_days, np.broadcast(y, m, d).shape).flat[k]
        raise InputError(f"day: {int(yk)}-{int(mk):02d} has {int(nk)} days, got day {int(dk)}")
    yy = np.where(m <= 2, y - 1, y)
    mm = np.where(m <= 2, m + 12, m)
    a = np.floor(yy / 100)
    b = 2 - a + np.floor(a / 4)
    jd0 = np.floor(365.25 * (yy + 4716)) + np.floor(30.6001 * (mm + 1)) + d + b - 1524.5
    jd = jd0 + (h + mi / 60.0 + s / 3600.0) / 24.0
    return float(jd) if np.ndim(jd) == 0 else jd


def calendar_from_jd(jd):
    """Gregorian calendar date and time of a Julian date (inverse of :func:`julian_date`).

    Parameters
    ----------
    jd : float or array_like [day]
        Julian date(s) after 1583.

    Returns
    -------
    year, month, day, hour, minute : int or numpy.ndarray of int
    second : float or numpy.ndarray (resolution about 40 us, the float64 Julian date resolution)

    Notes
    -----
    Meeus (1998), Ch 7, "Calculation of the calendar date from the JD"; Canuto et al. (2018), Sec 2.5.
    """
    j = np.asarray(check_finite("jd", jd), float)
    if np.any(j < 2299160.5):
        raise InputError(f"jd: expected a Julian date after 1582-10-15 (Gregorian calendar), got {j.min()}")
    z = np.floor(j + 0.5)
    f = j + 0.5 - z
    alpha = np.floor((z - 1867216.25) / 36524.25)
    a = z + 1 + alpha - np.floor(alpha / 4)
    b = a + 1524
    c = np.floor((b - 122.1) / 365.25)
    d = np.floor(365.25 * c)
    e = np.floor((b - d) / 30.6001)
    day = (b - d - np.floor(30.6001 * e)).astype(int)
    month = np.where(e < 14, e - 1, e - 13).astype(int)
    year = np.where(month > 2, c - 4716, c - 4715).astype(int)
    secs = f * SECONDS_PER_DAY
    hour = np.floor(secs / 3600).astype(int)
    minute = np.floor((secs - 3600 * hour) / 60).astype(int)
    second = secs - 3600 * hour - 60 * minute
    out = (year, month, day, hour, minute, second)
    if np.ndim(j) == 0:
        return tuple(int(v) for v in out[:5]) + (float(second),)
    return out


@dual((), out=())
def mjd_from_jd(jd):
    """Modified Julian date ``MJD = JD - 2400000.5`` [day]; shape ``()`` or ``(n,)``. Canuto et al. (2018), Sec 2.5."""
    return jd - MJD_OFFSET


@dual((), out=())
def jd_from_mjd(mjd):
    """Julian date ``JD = MJD + 2400000.5`` [day]; shape ``()`` or ``(n,)``. Canuto et al. (2018), Sec 2.5."""
    return mjd + MJD_OFFSET


# ----------------------------------------------------------------------------------------------------
# UTC <-> TAI <-> TT
# ----------------------------------------------------------------------------------------------------


def _check_utc_range(name, jd):
    if is_casadi(jd):
        return
    b, _ = as_batch(name, jd, ())
    if np.any(b < LEAP_SECONDS_JD_UTC[0]):
        raise InputError(
            f"{name}: UTC before 1972-01-01 (JD {LEAP_SECONDS_JD_UTC[0]}) had non-integer offsets from TAI and "
            f"is not supported, got JD {b.min()}"
        )


def _steps(jd, thresholds):
    """``TAI - UTC`` as 10 s plus one second per threshold passed (branch-free for CasADi)."""
    out = LEAP_SECONDS_TAI_MINUS_UTC[0]
    for t, prev, new in zip(thresholds[1:], LEAP_SECONDS_TAI_MINUS_UTC[:-1], LEAP_SECONDS_TAI_MINUS_UTC[1:]):
        out = out + (new - prev) * ca.if_else(jd >= t, 1, 0)
    return out


def _private_dual(name, fn):
    """``dual((), out=())`` for a private helper (CasADi Function names may not start with ``_``)."""
    fn.__name__ = name
    return dual((), out=())(fn)


_tai_minus_utc = _private_dual("tai_minus_utc_steps", lambda jd_utc: _steps(jd_utc, LEAP_SECONDS_JD_UTC))


def tai_minus_utc(jd_utc):
    """``TAI - UTC`` [s] at a UTC epoch, from the leap-second table (IERS Bulletin C).

    Parameters
    ----------
    jd_utc : float, array_like or casadi
        UTC Julian date(s) [day], on or after 1972-01-01; shape ``()`` or ``(n,)``.

    Returns
    -------
    Shape ``()`` or ``(n,)`` [s]: 10 s on 1972-01-01 ... 37 s since 2017-01-01.

    Notes
    -----
    Branch-free in CasADi (a sum of steps), so it can sit inside a model. Epochs after
    :data:`LEAP_SECONDS_CHECKED` use the last tabulated offset (a future leap second is unknown).
    Canuto et al. (2018), Sec 2.5; IERS Bulletin C.
    """
    _check_utc_range("jd_utc", jd_utc)
    return _tai_minus_utc(jd_utc)


def utc_to_tai(jd_utc):
    """TAI Julian date of a UTC Julian date: ``jd_utc + (TAI - UTC) / 86400``.

    Parameters
    ----------
    jd_utc : float, array_like or casadi
        Shape ``()`` or ``(n,)`` [day], on or after 1972-01-01.

    Returns
    -------
    jd_tai : shape ``()`` or ``(n,)`` [day]. Canuto et al. (2018), Sec 2.5; IERS Bulletin C.
    """
    return jd_utc + tai_minus_utc(jd_utc) / SECONDS_PER_DAY


_TAI_THRESHOLDS = LEAP_SECONDS_JD_UTC + LEAP_SECONDS_TAI_MINUS_UTC / SECONDS_PER_DAY
_tai_to_utc = _private_dual(
    "tai_to_utc_steps", lambda jd_tai: jd_tai - _steps(jd_tai, _TAI_THRESHOLDS) / SECONDS_PER_DAY
)


def tai_to_utc(jd_tai):
    """UTC Julian date of a TAI Julian date (inverse of :func:`utc_to_tai`).

    Parameters
    ----------
    jd_tai : float, array_like or casadi
        Shape ``()`` or ``(n,)`` [day], on or after 1972-01-01 00:00:10 TAI.

    Returns
    -------
    jd_utc : shape ``()`` or ``(n,)`` [day]. TAI instants inside a leap second map to the following
        00:00:00 UTC. Canuto et al. (2018), Sec 2.5; IERS Bulletin C.
    """
    if not is_casadi(jd_tai):
        b, _ = as_batch("jd_tai", jd_tai, ())
        first = LEAP_SECONDS_JD_UTC[0] + LEAP_SECONDS_TAI_MINUS_UTC[0] / SECONDS_PER_DAY
        if np.any(b < first):
            raise InputError(
                f"jd_tai: expected an epoch on or after 1972-01-01 00:00:10 TAI (JD {first}), got {b.min()}"
            )
    return _tai_to_utc(jd_tai)


@dual((), out=())
def tai_to_tt(jd_tai):
    """TT Julian date ``jd_tai + 32.184 s``; shape ``()`` or ``(n,)`` [day]. IAU 1991 Resolution A4; Sec 2.5."""
    return jd_tai + TT_MINUS_TAI / SECONDS_PER_DAY


@dual((), out=())
def tt_to_tai(jd_tt):
    """TAI Julian date ``jd_tt - 32.184 s``; shape ``()`` or ``(n,)`` [day]. IAU 1991 Resolution A4; Sec 2.5."""
    return jd_tt - TT_MINUS_TAI / SECONDS_PER_DAY


def utc_to_tt(jd_utc):
    """TT Julian date of a UTC Julian date (``TT - UTC = 69.184 s`` since 2017).

    Parameters
    ----------
    jd_utc : float, array_like or casadi
        Shape ``()`` or ``(n,)`` [day], on or after 1972-01-01.

    Returns
    -------
    jd_tt : shape ``()`` or ``(n,)`` [day]. Canuto et al. (2018), Sec 2.5.
    """
    return tai_to_tt(utc_to_tai(jd_utc))


def tt_to_utc(jd_tt):
    """UTC Julian date of a TT Julian date (inverse of :func:`utc_to_tt`).

    Parameters
    ----------
    jd_tt : float, array_like or casadi
        Shape ``()`` or ``(n,)`` [day].

    Returns
    -------
    jd_utc : shape ``()`` or ``(n,)`` [day]. Canuto et al. (2018), Sec 2.5.
    """
    return tai_to_utc(tt_to_tai(jd_tt))


@dual((), out=())
def ut1_from_utc(jd_utc, dut1: float = 0.0):
    """UT1 Julian date ``jd_utc + DUT1 / 86400``.

    Parameters
    ----------
    jd_utc : float, array_like or casadi
        Shape ``()`` or ``(n,)`` [day].
    dut1 : float
        ``UT1 - UTC`` [s] from IERS Bulletin A (static; ``|DUT1| < 0.9 s``; default 0, an error of up to
        13.5 arcsec in the Earth rotation angle).

    Returns
    -------
    jd_ut1 : shape ``()`` or ``(n,)`` [day]. Vallado (2013), Sec. 3.5; Canuto et al. (2018), Sec 2.5.
    """
    return jd_utc + dut1 / SECONDS_PER_DAY


# ----------------------------------------------------------------------------------------------------
# Earth rotation
# ----------------------------------------------------------------------------------------------------


def _mod2pi(x):
    return x - 2 * math.pi * ca.floor(x / (2 * math.pi))


@dual((), out=())
def earth_rotation_angle(jd_ut1):
    """Earth rotation angle ``ERA = 2 pi (0.7790572732640 + 1.00273781191135448 Du)``, ``Du = JD_UT1 - 2451545``.

    Parameters
    ----------
    jd_ut1 : float, array_like or casadi
        UT1 Julian date(s) [day]; shape ``()`` or ``(n,)``.

    Returns
    -------
    Shape ``()`` or ``(n,)`` [rad], in ``[0, 2 pi)``: the angle between the Celestial and the Terrestrial
    Intermediate Origins.

    Notes
    -----
    IERS Conventions (2010), eq. 5.15 (Capitaine et al. 2000), evaluated as SOFA ``iauEra00`` does
    (fraction of the day first, for precision). Canuto et al. (2018), Sec 2.5.
    """
    du = jd_ut1 - JD_J2000
    frac = jd_ut1 - ca.floor(jd_ut1)
    return _mod2pi(2 * math.pi * (frac + 0.7790572732640 + 0.00273781191135448 * du))


@dual((), out=())
def gmst_iau1982(jd_ut1):
    """Greenwich mean sidereal time, IAU 1982 model (Vallado eq. 3-47).

    ``GMST = 67310.54841 s + (876600 h + 8640184.812866 s) T + 0.093104 s T^2 - 6.2e-6 s T^3``, with
    ``T`` the UT1 Julian centuries from J2000.

    Parameters
    ----------
    jd_ut1 : float, array_like or casadi
        UT1 Julian date(s) [day]; shape ``()`` or ``(n,)``.

    Returns
    -------
    Shape ``()`` or ``(n,)`` [rad], in ``[0, 2 pi)``.

    Notes
    -----
    Aoki et al. (1982), A&A 105; Vallado (2013), eq. 3-47 and Example 3-5; Canuto et al. (2018), Sec 2.5.
    """
    t = (jd_ut1 - JD_J2000) / DAYS_PER_CENTURY
    # the 876600 h T term is the whole-day rotation: use the fraction of the UT1 day instead (SOFA gmst82)
    frac = jd_ut1 - ca.floor(jd_ut1) - 0.5
    secs = 24110.54841 + (8640184.812866 + (0.093104 - 6.2e-6 * t) * t) * t
    return _mod2pi(2 * math.pi * (frac + secs / SECONDS_PER_DAY))


@dual((), (), out=())
def gmst_iau2006(jd_ut1, jd_tt):
    """Greenwich mean sidereal time consistent with IAU 2006 precession: ERA plus a polynomial in TT.

    ``GMST = ERA(UT1) + (0.014506 + 4612.156534 t + 1.3915817 t^2 - 4.4e-7 t^3 - 2.9956e-5 t^4 -
    3.68e-8 t^5) arcsec``, ``t`` the TT Julian centuries from J2000.

    Parameters
    ----------
    jd_ut1, jd_tt : float, array_like or casadi
        The same epoch in UT1 and in TT [day]; shape ``()`` or ``(n,)``.

    Returns
    -------
    Shape ``()`` or ``(n,)`` [rad], in ``[0, 2 pi)``.

    Notes
    -----
    IERS Conventions (2010), eq. 5.32 (Capitaine, Wallace & Chapront 2003); SOFA ``iauGmst06``.
    Canuto et al. (2018), Sec 2.5.
    """
    t = (jd_tt - JD_J2000) / DAYS_PER_CENTURY
    poly = 0.014506 + (4612.156534 + (1.3915817 + (-0.00000044 + (-0.000029956 - 0.0000000368 * t) * t) * t) * t) * t
    return _mod2pi(earth_rotation_angle(jd_ut1) + poly * math.pi / (180.0 * 3600.0))


def gast_iau2006a(jd_ut1, jd_tt):
    """Greenwich apparent sidereal time, IAU 2006 precession and IAU 2000A nutation (ERFA ``gst06a``).

    Parameters
    ----------
    jd_ut1, jd_tt : float or array_like
        The same epoch in UT1 and in TT [day]; shape ``()`` or ``(n,)`` (numeric only).

    Returns
    -------
    Shape ``()`` or ``(n,)`` [rad], in ``[0, 2 pi)``.

    Notes
    -----
    IERS Conventions (2010), Sec. 5.5.7 (GAST = ERA - equation of the origins); SOFA ``iauGst06a``.
    Canuto et al. (2018), Sec 2.5.
    """
    u = check_finite("jd_ut1", jd_ut1)
    t = check_finite("jd_tt", jd_tt)
    out = erfa.gst06a(u, 0.0, t, 0.0)
    return float(out) if np.ndim(out) == 0 else np.asarray(out)


# The ten largest IAU 2000A luni-solar nutation terms in longitude [arcsec] (IERS Conventions 2010,
# Table 5.3a; Mathews, Herring & Buffett 2002) and the Delaunay arguments they need (Simon et al. 1994,
# IERS 2010 eq. 5.43, linear terms).
_NUT_TERMS = (  # (l, l', F, D, Omega multipliers, sin coefficient in longitude [arcsec])
    (0, 0, 0, 0, 1, -17.2064161),
    (0, 0, 2, -2, 2, -1.3170906),
    (0, 0, 2, 0, 2, -0.2276413),
    (0, 0, 0, 0, 2, 0.2074554),
    (0, 1, 0, 0, 0, 0.1475877),
    (0, 1, 2, -2, 2, -0.0516821),
    (1, 0, 0, 0, 0, 0.0711159),
    (0, 0, 2, 0, 1, -0.0387298),
    (1, 0, 2, 0, 2, -0.0301461),
    (0, -1, 2, -2, 2, 0.0215829),
)


@dual((), (), out=())
def gast(jd_ut1, jd_tt):
    """Greenwich apparent sidereal time, truncated: GMST 2006 + ``dpsi cos(eps_A)`` from ten nutation terms.

    Parameters
    ----------
    jd_ut1, jd_tt : float, array_like or casadi
        The same epoch in UT1 and in TT [day]; shape ``()`` or ``(n,)``.

    Returns
    -------
    Shape ``()`` or ``(n,)`` [rad], in ``[0, 2 pi)``.

    Notes
    -----
    Keeps the IAU 2006 GMST (:func:`gmst_iau2006`), the ten largest terms of the IAU 2000A nutation in
    longitude (-17.2064 ... 0.0216 arcsec; IERS Conventions 2010 Table 5.3a) and the mean obliquity
    ``eps_A = 84381.406 - 46.836769 t`` arcsec; neglects the other 1348 luni-solar and planetary terms
    and the complementary terms of the equation of the equinoxes. The tests measure it
    against :func:`gast_iau2006a` (ERFA) over 1990-2030. Canuto et al. (2018), Sec 2.5.
    """
    t = (jd_tt - JD_J2000) / DAYS_PER_CENTURY
    arc = math.pi / (180.0 * 3600.0)
    l = (485868.249036 + 1717915923.2178 * t) * arc
    lp = (1287104.79305 + 129596581.0481 * t) * arc
    F = (335779.526232 + 1739527262.8478 * t) * arc
    D = (1072260.70369 + 1602961601.2090 * t) * arc
    Om = (450160.398036 - 6962890.5431 * t) * arc
    dpsi = -0.0174666 * t * ca.sin(Om)  # the secular part of the 18.6-year term
    for kl, klp, kF, kD, kO, c in _NUT_TERMS:
        dpsi = dpsi + c * ca.sin(kl * l + klp * lp + kF * F + kD * D + kO * Om)
    eps = (84381.406 - 46.836769 * t) * arc
    return _mod2pi(gmst_iau2006(jd_ut1, jd_tt) + dpsi * arc * ca.cos(eps))


ARCSEC_RAD = math.pi / (180.0 * 3600.0)
"""One arcsecond [rad]."""


@dataclass(frozen=True)
class EarthOrientation:
    """A table of Earth orientation parameters, linearly interpolated in UTC.

    Parameters
    ----------
    mjd_utc : numpy.ndarray, shape ``(n,)``
        Strictly increasing UTC modified Julian dates of the rows [day].
    xp, yp : numpy.ndarray, shape ``(n,)``
        Polar motion: the CIP in the ITRF [arcsec] (IERS sign convention).
    dut1 : numpy.ndarray, shape ``(n,)``
        ``UT1 - UTC`` [s].

    Notes
    -----
    Interpolation across a leap second is done on ``UT1 - TAI`` (continuous), as the IERS recommends.
    IERS Conventions (2010), Ch 5 and Sec. 8; IERS Bulletin A. Canuto et al. (2018), Sec 2.5.
    """

    mjd_utc: np.ndarray
    xp: np.ndarray
    yp: np.ndarray
    dut1: np.ndarray

    def __post_init__(self):
        arrs = [check_finite(n, getattr(self, n)) for n in ("mjd_utc", "xp", "yp", "dut1")]
        if any(a.ndim != 1 or a.size != arrs[0].size for a in arrs) or arrs[0].size < 2:
            raise InputError("mjd_utc, xp, yp, dut1: expected 1-D arrays of one common length >= 2")
        if np.any(np.diff(arrs[0]) <= 0):
            raise InputError("mjd_utc: expected strictly increasing dates")
        if np.any(np.abs(arrs[3]) > 1.0) or np.any(np.abs(arrs[1]) > 2.0) or np.any(np.abs(arrs[2]) > 2.0):
            raise InputError("dut1, xp, yp: expected |UT1-UTC| < 1 s and |xp|, |yp| < 2 arcsec (units s, arcsec)")
        for n, a in zip(("mjd_utc", "xp", "yp", "dut1"), arrs):
            object.__setattr__(self, n, a)

    @classmethod
    def from_finals2000a(cls, path) -> EarthOrientation:
        """Read an IERS ``finals2000A`` file (``.all``, ``.data`` or ``.daily``): the Bulletin A columns.

        Parameters
        ----------
        path : str or pathlib.Path
            The file (fixed columns: MJD 8-15, PM-x 19-27, PM-y 38-46, UT1-UTC 59-68, 1-based).

        Returns
        -------
        EarthOrientation
            Rows with all three values present (measured and predicted).
        """
        mjd, xp, yp, du = [], [], [], []
        for line in Path(path).read_text().splitlines():
            try:
                row = float(line[7:15]), float(line[18:27]), float(line[37:46]), float(line[58:68])
            except ValueError:
                continue
            for lst, v in zip((mjd, xp, yp, du), row):
                lst.append(v)
        if len(mjd) < 2:
            raise InputError(f"path: {path} has no finals2000A rows with polar motion and UT1-UTC")
        return cls(np.asarray(mjd), np.asarray(xp), np.asarray(yp), np.asarray(du))

    def at(self, jd_utc):
        """``(xp [rad], yp [rad], dut1 [s])`` at UTC Julian date(s) ``jd_utc`` (shape ``()`` or ``(n,)``)."""
        jd = check_finite("jd_utc", jd_utc)
        m = jd - MJD_OFFSET
        lo, hi = self.mjd_utc[0], self.mjd_utc[-1]
        if np.any(m < lo) or np.any(m > hi):
            raise InputError(
                f"jd_utc: the Earth orientation table spans MJD {lo:.1f}-{hi:.1f}, got MJD "
                f"{float(np.min(m)):.2f}-{float(np.max(m)):.2f}; load a table that covers the epoch"
            )
        ut1_tai = self.dut1 - tai_minus_utc(self.mjd_utc + MJD_OFFSET)
        du = np.interp(m, self.mjd_utc, ut1_tai) + tai_minus_utc(jd)
        x = np.interp(m, self.mjd_utc, self.xp) * ARCSEC_RAD
        y = np.interp(m, self.mjd_utc, self.yp) * ARCSEC_RAD
        if np.ndim(jd) == 0:
            return float(x), float(y), float(du)
        return x, y, du


__all__ = [
    "ARCSEC_RAD",
    "EarthOrientation",
    "gast",
    "gast_iau2006a",
    "JD_J2000",
    "MJD_OFFSET",
    "TT_MINUS_TAI",
    "DAYS_PER_CENTURY",
    "SECONDS_PER_DAY",
    "LEAP_SECONDS_CHECKED",
    "LEAP_SECONDS_JD_UTC",
    "LEAP_SECONDS_TAI_MINUS_UTC",
    "julian_date",
    "calendar_from_jd",
    "mjd_from_jd",
    "jd_from_mjd",
    "tai_minus_utc",
    "utc_to_tai",
    "tai_to_utc",
    "tai_to_tt",
    "tt_to_tai",
    "utc_to_tt",
    "tt_to_utc",
    "ut1_from_utc",
    "earth_rotation_angle",
    "gmst_iau1982",
    "gmst_iau2006",
]
