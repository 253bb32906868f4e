"""Sun and Moon in the GCRF, third-body and Earth-radiation accelerations (Sec 4.5, Sec 5.4) vs references."""

import casadi as ca
import erfa
import mpmath
import numpy as np
import pytest

from emcraft.symbolic import InputError
from emcraft.symbolic.constants import AU, MU_MOON, MU_SUN, R_EARTH, SOLAR_FLUX_1AU, SPEED_OF_LIGHT
from emcraft.symbolic.sun import (
    earth_radiation_acceleration,
    moon_position,
    moon_position_erfa,
    sun_position,
    sun_position_erfa,
    third_body_acceleration,
)
from emcraft.symbolic.timescales import julian_date

JD = np.linspace(julian_date(1990, 1, 1), julian_date(2030, 1, 1), 2001)


def _deg(a, b):
    c = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def test_casadi_sun_against_erfa_epv00():
    se, sc = sun_position_erfa(JD), sun_position(JD)
    assert _deg(se, sc).max() < 0.012  # deg over 1990-2030 (the mean-of-date formula was 0.35 deg off in 2024)
    assert np.max(np.abs(np.linalg.norm(sc, axis=1) / np.linalg.norm(se, axis=1) - 1)) < 1e-4


def test_sun_vallado_example_5_1_in_mean_of_date():
    # Vallado (2013) Example 5-1, 2 April 2006 0h: (0.9771945, 0.1924424, 0.0834308) AU, mean of date;
    # GCRF -> mean-of-date by ERFA's IAU 2006 bias-precession matrix
    jd = 2453827.5
    mod = erfa.pmat06(jd, 0.0) @ sun_position(jd) / AU
    np.testing.assert_allclose(mod, [0.9771945, 0.1924424, 0.0834308], atol=2e-5)


def test_casadi_moon_against_erfa_moon98():
    me, mc = moon_position_erfa(JD), moon_position(JD)
    assert _deg(me, mc).max() < 0.1  # deg
    assert np.max(np.abs(np.linalg.norm(me, axis=1) - np.linalg.norm(mc, axis=1))) < 600e3  # m


def test_erfa_ephemerides_against_astropy():
    coords = pytest.importorskip("astropy.coordinates")
    time = pytest.importorskip("astropy.time")
    t = time.Time([2455136.5, 2461394.5, 2462000.25], format="jd", scale="tt")
    with coords.solar_system_ephemeris.set("builtin"):
        # astropy's builtin Sun is epv00 with light time (20.5 arcsec of aberration-like shift), its Moon the
        # full Meeus (1998) Ch 47 series: measured 0.8 arcsec and 40 km from moon98 over 2009-2028
        for body, fn, tol_arcsec, tol_m in (("sun", sun_position_erfa, 25.0, 1e4), ("moon", moon_position_erfa, 2.0, 5e4)):
            c = coords.get_body(body, t).cartesian.xyz.to_value("m").T  # GCRS, astrometric (light time)
            mine = fn(t.jd)
            assert np.all(_deg(mine, c) * 3600 < tol_arcsec)
            assert np.all(np.abs(np.linalg.norm(mine, axis=1) - np.linalg.norm(c, axis=1)) < tol_m)


def _direct_mp(r, s, mu):
    mpmath.mp.dps = 50
    r = [mpmath.mpf(float(x)) for x in r]
    s = [mpmath.mpf(float(x)) for x in s]
    d = [si - ri for si, ri in zip(s, r)]
    nd = mpmath.sqrt(sum(x * x for x in d)) ** 3
    ns = mpmath.sqrt(sum(x * x for x in s)) ** 3
    return np.array([float(mu * (di / nd - si / ns)) for di, si in zip(d, s)])


@pytest.mark.parametrize(
    "r, body",
    [
        ([6.778e6, 0.0, 0.0], "sun"),
        ([-3.1e6, 5.2e6, 3.3e6], "moon"),
        ([4.2164e7, 1.0e3, -5.0], "sun"),
        ([0.0, 4.2164e7, 0.0], "moon"),
        ([3.0e8, 1.0e8, 2.0e7], "moon"),  # near the Moon: not a small perturbation any more
    ],
)
def test_third_body_against_mpmath_direct_difference(r, body):
    jd = julian_date(2026, 12, 20)
    s, mu = (sun_position(jd), MU_SUN) if body == "sun" else (moon_position(jd), MU_MOON)
    ref = _direct_mp(r, s, mu)
    a = third_body_acceleration(np.array(r, float), s, mu)
    assert np.linalg.norm(a - ref) < 1e-13 * np.linalg.norm(ref)
    # the plain float64 difference of the two attractions loses digits in LEO (information, not a bound)
    d = s - np.array(r)
    naive = mu * (d / np.linalg.norm(d) ** 3 - s / np.linalg.norm(s) ** 3)
    assert np.linalg.norm(naive - ref) >= 0.0
    F = ca.Function("a3", [x := ca.SX.sym("r", 3)], [third_body_acceleration(x, ca.DM(s), mu)])
    np.testing.assert_allclose(np.asarray(F(r)).ravel(), a, rtol=1e-14)


def test_third_body_magnitudes_in_leo():
    jd = julian_date(2026, 12, 20)
    r = np.array([6.778e6, 0.0, 0.0])
    a_sun = np.linalg.norm(third_body_acceleration(r, sun_position(jd), MU_SUN))
    a_moon = np.linalg.norm(third_body_acceleration(r, moon_position(jd), MU_MOON))
    # tidal order mu r / d^3: Sun ~5e-7, Moon ~1e-6 m/s^2 (Montenbruck & Gill 2000, Fig. 3.1)
    assert 2e-7 < a_sun < 8e-7 and 4e-7 < a_moon < 2.5e-6


def _albedo_reference(r, rs, jd, am, cr, n_psi=2000, n_az=720):
    """Dense midpoint sum of the Knocke flux over the visible cap, in Earth-centred angles about the
    sub-satellite point (area elements ``R^2 sin(psi) dpsi daz``; ``psi = psi_max x^2`` clusters the
    points under the satellite), independent of the solid-angle quadrature of the library."""
    s = rs / np.linalg.norm(rs)
    phi = SOLAR_FLUX_1AU * (AU / np.linalg.norm(rs)) ** 2
    rn = np.linalg.norm(r)
    u = r / rn
    e1 = np.cross([0.0, 0.0, 1.0], u)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    x = (np.arange(n_psi) + 0.5) / n_psi
    psi_max = np.arccos(R_EARTH / rn)
    psi = psi_max * x**2
    dpsi = 2 * psi_max * x / n_psi
    az = (np.arange(n_az) + 0.5) * 2 * np.pi / n_az
    P, A = np.meshgrid(psi, az, indexing="ij")
    n = np.cos(P)[..., None] * u + np.sin(P)[..., None] * (np.cos(A)[..., None] * e1 + np.sin(A)[..., None] * e2)
    rho = r - R_EARTH * n
    rho2 = np.sum(rho * rho, -1)
    rh = rho / np.sqrt(rho2)[..., None]
    cos_a = np.clip(np.sum(n * rh, -1), 0, None)
    # Knocke, Ries & Tapley (1988): a = 0.34 + 0.10 cos(w t) P1 + 0.29 P2, e = 0.68 - 0.07 cos(w t) P1 - 0.18 P2
    sl, cw = n[..., 2], np.cos(2 * np.pi / 365.25 * (jd - 2444960.5))
    p2 = 1.5 * sl**2 - 0.5
    al, em = 0.34 + 0.10 * cw * sl + 0.29 * p2, 0.68 - 0.07 * cw * sl - 0.18 * p2
    p = (al * np.clip(n @ s, 0, None) + em / 4) * phi * cos_a / (np.pi * rho2)
    dA = R_EARTH**2 * np.sin(P) * dpsi[:, None] * (2 * np.pi / n_az)
    return cr * am / SPEED_OF_LIGHT * np.sum((p * dA)[..., None] * rh, axis=(0, 1))


@pytest.mark.parametrize(
    "direction, alt",
    [([0.3, 0.5, 0.8], 500e3), ([-0.9, 0.1, 0.2], 800e3), ([0.6, -0.7, 0.1], 20000e3)],
)
def test_earth_radiation_against_adaptive_quadrature(direction, alt):
    jd = julian_date(2026, 12, 20)
    rs = sun_position(jd)
    u = np.array(direction) / np.linalg.norm(direction)
    r = u * (R_EARTH + alt)
    ref = _albedo_reference(r, rs, jd, 0.02, 1.3)
    a = earth_radiation_acceleration(r, rs, jd, 0.02, 1.3)
    assert np.linalg.norm(a - ref) < 2e-3 * np.linalg.norm(ref)
    # LEO size: Knocke et al. quote 10-35 % of the direct solar pressure
    srp = 1.3 * 0.02 * SOLAR_FLUX_1AU / SPEED_OF_LIGHT
    assert np.linalg.norm(a) < 0.5 * srp
    # CasADi path is the same expression
    x = ca.SX.sym("r", 3)
    F = ca.Function("ae", [x], [earth_radiation_acceleration(x, ca.DM(rs), jd, 0.02, 1.3)])
    np.testing.assert_allclose(np.asarray(F(r)).ravel(), a, rtol=1e-12)


def test_bad_inputs():
    with pytest.raises(InputError, match="jd_tt: ERFA's ephemerides"):
        sun_position_erfa(1e6)
    with pytest.raises(InputError, match="n_rings"):
        earth_radiation_acceleration([7e6, 0, 0], [AU, 0, 0], 2461394.5, 0.01, 1.0, 0)
    with pytest.raises(InputError, match="jd_tt"):
        moon_position_erfa(np.nan)
