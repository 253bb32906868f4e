"""GCRF <-> ITRF (IAU 2006/2000A), the frozen CasADi model, GAST and Earth orientation tables vs ERFA."""

from pathlib import Path

import casadi as ca
import erfa
import numpy as np
import pytest

from emcraft.symbolic import InputError
from emcraft.symbolic.frames import (
    dcm_EN,
    dcm_EN_iau2006,
    dcm_EN_model,
    earth_angle,
    gcrf_to_itrf,
    gcrf_to_itrf_state,
    itrf_to_gcrf,
    itrf_to_gcrf_state,
)
from emcraft.symbolic.timescales import (
    EarthOrientation,
    gast,
    gast_iau2006a,
    julian_date,
    tai_minus_utc,
    utc_to_tt,
)

ARCSEC = np.pi / 180 / 3600
TODAY = julian_date(2026, 12, 20)


def _angle(A, B):
    """Rotation angle between DCMs [arcsec]: ``|A - B|_F = 2 sqrt(2) sin(angle / 2)`` (no arccos round-off)."""
    f = np.linalg.norm(np.asarray(A) - np.asarray(B), axis=(-2, -1))
    return np.degrees(2 * np.arcsin(np.clip(f / (2 * np.sqrt(2)), 0, 1))) * 3600


def _erfa_c2t(jd_utc, dut1=0.0, xp=0.0, yp=0.0, dt=0.0):
    """ERFA's celestial-to-terrestrial matrix at ``jd_utc + dt`` seconds, with two-part dates."""
    tt = tai_minus_utc(jd_utc) + 32.184
    d = jd_utc - 2451545.0 + dt / 86400
    return erfa.c2t06a(2451545.0, d + tt / 86400, 2451545.0, d + dut1 / 86400, xp, yp)


@pytest.mark.parametrize("jd", [julian_date(1995, 3, 1, 6), julian_date(2009, 11, 1), TODAY, julian_date(2029, 8, 9, 17)])
def test_dcm_EN_iau2006_is_erfa_c2t06a(jd):
    D = dcm_EN_iau2006(jd, dut1=-0.11, xp=0.09 * ARCSEC, yp=0.35 * ARCSEC)
    assert _angle(D, _erfa_c2t(jd, -0.11, 0.09 * ARCSEC, 0.35 * ARCSEC)) < 1e-3  # arcsec (one-part JD round-off)
    np.testing.assert_allclose(D @ D.T, np.eye(3), atol=1e-15)


def test_earth_rotation_only_is_what_the_issue_measured():
    # "before": R3(ERA) neglects precession-nutation: 0.135 deg in 2024, 0.148 deg today
    for jd, lo, hi in ((julian_date(2024, 6, 1), 0.12, 0.15), (TODAY, 0.14, 0.16)):
        err = _angle(dcm_EN(earth_angle(jd)), dcm_EN_iau2006(jd)) / 3600
        assert lo < err < hi


def test_batch_and_round_trip():
    jd = TODAY + np.array([0.0, 0.3, 7.1])
    D = dcm_EN_iau2006(jd)
    assert D.shape == (3, 3, 3)
    for k in range(3):
        np.testing.assert_allclose(D[k], dcm_EN_iau2006(jd[k]), atol=1e-15)
    r = np.array([[7e6, 1e5, 2e5], [-3e6, 5e6, 1e6], [1.0, 2.0, 3.0]])
    np.testing.assert_allclose(itrf_to_gcrf(gcrf_to_itrf(r, jd), jd), r, rtol=1e-14, atol=1e-8)
    np.testing.assert_allclose(gcrf_to_itrf(r[0], TODAY), dcm_EN_iau2006(TODAY) @ r[0], rtol=1e-15)


def test_state_velocity_against_differentiated_erfa_matrix():
    r = np.array([6.9e6, 1.2e6, -0.4e6])
    v = np.array([-1.0e3, 6.2e3, 4.1e3])
    rE, vE = gcrf_to_itrf_state(r, v, TODAY, dut1=0.05)
    h = 5.0  # s, central difference of ERFA's matrix with two-part dates
    Dp = _erfa_c2t(TODAY, 0.05, dt=h)
    Dm = _erfa_c2t(TODAY, 0.05, dt=-h)
    dD = (Dp - Dm) / (2 * h)
    np.testing.assert_allclose(rE, _erfa_c2t(TODAY, 0.05) @ r, atol=1e-6)
    # 1e-4 m/s: the neglected rate of precession-nutation (2e-5 m/s here) and the difference round-off
    np.testing.assert_allclose(vE, _erfa_c2t(TODAY, 0.05) @ v + dD @ r, rtol=0, atol=1e-4)  # m/s
    rN, vN = itrf_to_gcrf_state(rE, vE, TODAY, dut1=0.05)
    np.testing.assert_allclose(rN, r, atol=1e-7)
    np.testing.assert_allclose(vN, v, atol=1e-10)


def test_frozen_casadi_model_error_over_a_day_and_a_year():
    for jd0 in (julian_date(2009, 11, 1), TODAY):
        assert _angle(dcm_EN_model(0.0, jd0), dcm_EN_iau2006(jd0)) < 1e-5
        for span, bound in ((86400.0, 0.6), (365.25 * 86400, 40.0)):
            t = np.linspace(0, span, 1001)
            err = _angle(dcm_EN_model(t, jd0), dcm_EN_iau2006(jd0 + t / 86400))
            assert err.max() < bound  # arcsec
    # far better than the Earth-rotation-only path over the same year (~530 arcsec in 2026)
    t = np.linspace(0, 365.25 * 86400, 101)
    old = _angle(dcm_EN(earth_angle(TODAY + t / 86400)), dcm_EN_iau2006(TODAY + t / 86400))
    assert old.min() > 400
    ts = ca.SX.sym("t")
    F = ca.Function("D", [ts], [dcm_EN_model(ts, TODAY, dut1=0.1)])
    np.testing.assert_allclose(np.asarray(F(4321.0)), dcm_EN_model(4321.0, TODAY, dut1=0.1), atol=1e-15)


def test_gast_truncated_against_erfa():
    jd = np.linspace(julian_date(1990, 1, 1), julian_date(2030, 1, 1), 5001)
    tt = utc_to_tt(jd)
    exact = gast_iau2006a(jd, tt)
    np.testing.assert_allclose(exact, erfa.gst06a(jd, 0.0, tt, 0.0), rtol=0, atol=1e-15)
    err = np.abs(np.angle(np.exp(1j * (gast(jd, tt) - exact)))) / ARCSEC
    assert err.max() < 0.1  # arcsec: ten nutation terms


def _finals():
    iers = pytest.importorskip("astropy_iers_data")
    return Path(iers.__file__).with_name("data") / "finals2000A.all"


def test_earth_orientation_table_from_finals2000a():
    eop = EarthOrientation.from_finals2000a(_finals())
    rows = {}
    for line in _finals().read_text().splitlines():
        if line[7:15].strip() in ("57753.00", "57754.00", "61394.00"):
            rows[float(line[7:15])] = float(line[18:27]), float(line[37:46]), float(line[58:68])
    for mjd, (x, y, du) in rows.items():
        xp, yp, dut1 = eop.at(mjd + 2400000.5)
        assert (xp / ARCSEC, yp / ARCSEC, dut1) == pytest.approx((x, y, du), abs=1e-12)
    # across the leap second of 2016-12-31 UT1-UTC jumps by +1 s; UT1 itself is interpolated smoothly
    mid = eop.at(57753.5 + 2400000.5)[2]
    assert rows[57754.0][2] - rows[57753.0][2] == pytest.approx(1.0, abs=2e-3)
    assert mid == pytest.approx(0.5 * (rows[57753.0][2] + rows[57754.0][2] - 1.0), abs=1e-12)
    D = dcm_EN_iau2006(TODAY, eop=eop)
    x, y, du = eop.at(TODAY)
    assert _angle(D, _erfa_c2t(TODAY, du, x, y)) < 1e-3
    with pytest.raises(InputError, match="jd_utc: the Earth orientation table spans"):
        eop.at(julian_date(2035, 1, 1))
    with pytest.raises(InputError, match="eop, dut1/xp/yp: give either"):
        dcm_EN_iau2006(TODAY, eop=eop, dut1=0.1)


def test_bad_inputs():
    with pytest.raises(InputError, match="jd_utc"):
        dcm_EN_iau2006(np.nan)
    with pytest.raises(InputError, match="mjd_utc: expected strictly increasing"):
        EarthOrientation(np.array([2.0, 1.0]), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(InputError, match="dut1, xp, yp"):
        EarthOrientation(np.array([1.0, 2.0]), np.zeros(2), np.zeros(2), np.array([0.0, 37.0]))
    with pytest.raises(InputError, match="eop: expected"):
        dcm_EN_iau2006(TODAY, eop="finals.all")
