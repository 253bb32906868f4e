"""Time scales (Sec 2.5): published reference values (Meeus, Vallado, SOFA test suite, IERS Bulletin C),
round trips, CasADi == numpy, bad input."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emcraft.symbolic import (
    InputError,
    NonFiniteError,
    calendar_from_jd,
    earth_rotation_angle,
    gmst_iau1982,
    gmst_iau2006,
    jd_from_mjd,
    julian_date,
    mjd_from_jd,
    tai_minus_utc,
    tai_to_tt,
    tai_to_utc,
    tt_to_tai,
    tt_to_utc,
    ut1_from_utc,
    utc_to_tai,
    utc_to_tt,
)
from emcraft.symbolic.timescales import LEAP_SECONDS_JD_UTC, LEAP_SECONDS_TAI_MINUS_UTC

from ._rot import casadi_eval

US = 1e-6 / 86400  # one microsecond in days
JD_RES = 1e-9  # float64 Julian date resolution near 2.45e6 is 4.7e-10 day (40 us)
ERA_TOL = 1e-10  # rad; the float64 JD resolution alone gives 3e-9 rad, but these epochs are exact binaries


# ------------------------------------------------------------ published reference values
def test_julian_date_references():
    # J2000.0
    assert julian_date(2000, 1, 1, 12) == 2451545.0
    assert mjd_from_jd(2451545.0) == 51544.5
    # Meeus (1998) Example 7.a: 1957 October 4.81 (Sputnik 1) = JD 2436116.31
    assert julian_date(1957, 10, 4) + 0.81 == pytest.approx(2436116.31, abs=JD_RES)
    assert julian_date(1957, 10, 4, 19, 26, 24) == pytest.approx(2436116.31, abs=JD_RES)
    # Vallado (2013) Example 3-4: 1996 October 26, 14:20:00 UT1 = JD 2450383.09722222
    assert julian_date(1996, 10, 26, 14, 20, 0) == pytest.approx(2450383.09722222, abs=1e-8)
    # Meeus (1998) Example 7.a, second case: 2000 January 1.5 = 2451545.0; and 1987 June 19.5 = 2446966.0
    assert julian_date(1987, 6, 19, 12) == 2446966.0
    assert calendar_from_jd(2436116.31)[:5] == (1957, 10, 4, 19, 26)
    assert calendar_from_jd(2436116.31)[5] == pytest.approx(24.0, abs=1e-4)


def test_gmst_vallado_example_3_5():
    """Vallado (2013) Example 3-5: 1992 August 20, 12:14 UT1 -> GMST = 152.578787810 deg."""
    jd = julian_date(1992, 8, 20, 12, 14, 0)
    assert np.rad2deg(gmst_iau1982(jd)) == pytest.approx(152.578787810, abs=1e-8)


def test_sofa_reference_values():
    """SOFA test suite (t_sofa.c): iauEra00(2400000.5, 54388) = 0.4022837240028158102 rad;
    iauGmst82(2400000.5, 53736) = 1.754174981860675096 rad; iauGmst06(.., 53736, .., 53736) =
    1.754174971870091203 rad."""
    assert earth_rotation_angle(2400000.5 + 54388.0) == pytest.approx(0.4022837240028158102, abs=ERA_TOL)
    assert gmst_iau1982(2400000.5 + 53736.0) == pytest.approx(1.754174981860675096, abs=ERA_TOL)
    jd = 2400000.5 + 53736.0
    assert gmst_iau2006(jd, jd) == pytest.approx(1.754174971870091203, abs=ERA_TOL)


def test_leap_seconds_bulletin_c():
    """IERS Bulletin C: TAI - UTC = 37 s since 2017-01-01, 36 s before; 10 s on 1972-01-01; 28 entries."""
    assert len(LEAP_SECONDS_JD_UTC) == 28
    assert np.all(np.diff(LEAP_SECONDS_TAI_MINUS_UTC) == 1.0)
    assert tai_minus_utc(julian_date(2017, 1, 1)) == 37.0
    assert tai_minus_utc(julian_date(2016, 12, 31, 23, 59, 59)) == 36.0
    assert tai_minus_utc(julian_date(2026, 12, 14)) == 37.0
    assert tai_minus_utc(julian_date(1972, 1, 1)) == 10.0
    assert tai_minus_utc(julian_date(1999, 1, 1)) == 32.0
    assert tai_minus_utc(julian_date(1998, 12, 31, 23, 59, 59)) == 31.0
    assert LEAP_SECONDS_JD_UTC[-1] == julian_date(2017, 1, 1)


def test_tt_minus_utc_is_69_184_s_since_2017():
    jd = julian_date(2024, 3, 1, 12)
    assert (utc_to_tt(jd) - jd) * 86400 == pytest.approx(69.184, abs=1e-4)
    assert (utc_to_tai(jd) - jd) * 86400 == pytest.approx(37.0, abs=1e-4)
    assert (tai_to_tt(jd) - jd) * 86400 == pytest.approx(32.184, abs=1e-4)


def test_era_rate_is_sidereal():
    """ERA advances 2 pi * 1.00273781191135448 per UT1 day (IERS 2010 eq. 5.15)."""
    jd = julian_date(2026, 1, 1)
    d = (earth_rotation_angle(jd + 0.25) - earth_rotation_angle(jd)) % (2 * np.pi)
    assert d == pytest.approx((2 * np.pi * 0.25 * 1.00273781191135448) % (2 * np.pi), abs=1e-8)


def test_gmst_models_agree_to_their_published_difference():
    """IAU 1982 and IAU 2006 GMST differ by milliarcseconds around 2000-2030 (< 1e-7 rad)."""
    jd = julian_date(2026, 6, 1) + np.linspace(0, 1, 7)
    d = np.angle(np.exp(1j * (gmst_iau1982(jd) - gmst_iau2006(jd, utc_to_tt(jd)))))
    assert np.abs(d).max() <= 5e-7


# ------------------------------------------------------------ round trips and properties
@settings(max_examples=60, deadline=None)
@given(
    st.integers(1600, 2199),
    st.integers(1, 12),
    st.integers(1, 28),
    st.integers(0, 23),
    st.integers(0, 59),
    st.floats(0, 59.999),
)
def test_calendar_round_trip(y, m, d, hh, mm, ss):
    jd = julian_date(y, m, d, hh, mm, ss)
    back = calendar_from_jd(jd)
    assert back[:3] == (y, m, d)
    assert abs((back[3] * 3600 + back[4] * 60 + back[5]) - (hh * 3600 + mm * 60 + ss)) <= 1e-4


@settings(max_examples=60, deadline=None)
@given(st.floats(julian_date(1972, 1, 2), julian_date(2030, 1, 1)))
def test_utc_tai_tt_round_trips(jd):
    assert abs(tai_to_utc(utc_to_tai(jd)) - jd) <= JD_RES
    assert abs(tt_to_utc(utc_to_tt(jd)) - jd) <= JD_RES
    assert abs(tt_to_tai(tai_to_tt(jd)) - jd) <= JD_RES
    assert jd_from_mjd(mjd_from_jd(jd)) == pytest.approx(jd, abs=JD_RES)


def test_leap_second_boundaries_both_ways():
    for k, jd0 in enumerate(LEAP_SECONDS_JD_UTC[1:], start=1):
        before, after = jd0 - 0.5 / 86400, jd0 + 0.5 / 86400
        assert tai_minus_utc(before) == LEAP_SECONDS_TAI_MINUS_UTC[k - 1]
        assert tai_minus_utc(after) == LEAP_SECONDS_TAI_MINUS_UTC[k]
        for j in (before, after):
            assert abs(tai_to_utc(utc_to_tai(j)) - j) <= JD_RES
        # the two UTC seconds around the step are three TAI seconds apart (23:59:60 in between)
        assert (utc_to_tai(after) - utc_to_tai(before)) * 86400 == pytest.approx(2.0, abs=1e-4)


def test_ut1_offset():
    jd = julian_date(2026, 1, 1)
    assert (ut1_from_utc(jd, 0.3) - jd) * 86400 == pytest.approx(0.3, abs=1e-4)
    assert ut1_from_utc(jd) == jd


def test_casadi_equals_numpy_and_batch_shapes():
    jd = julian_date(2026, 1, 1) + np.array([0.0, 0.3, 100.7])
    for fn in (earth_rotation_angle, gmst_iau1982, tai_minus_utc, utc_to_tt, tai_to_utc):
        batch = fn(jd)
        assert batch.shape == (3,)
        assert np.shape(fn(jd[:1])) == (1,)
        for kind in ("SX", "MX"):
            got = casadi_eval(fn, [jd[1:2]], kind)[0].ravel()[0]
            assert got == pytest.approx(batch[1], abs=1e-12 * max(1.0, abs(batch[1])))
    x = ca.SX.sym("jd")
    dera = ca.Function("d", [x], [ca.jacobian(earth_rotation_angle(x), x)])(jd[0])
    assert float(dera) == pytest.approx(2 * np.pi * 1.00273781191135448, rel=1e-12)


# ------------------------------------------------------------ bad input
def test_bad_input_rejected():
    with pytest.raises(InputError, match=r"month: expected an integer in 1..12, got 13"):
        julian_date(2020, 13, 1)
    with pytest.raises(InputError, match=r"year: expected an integer year >= 1583"):
        julian_date(1200, 1, 1)
    with pytest.raises(NonFiniteError, match=r"second: contains non-finite"):
        julian_date(2020, 1, 1, 0, 0, np.nan)
    with pytest.raises(InputError, match=r"jd_utc: UTC before 1972-01-01"):
        tai_minus_utc(julian_date(1971, 12, 31))
    with pytest.raises(InputError, match=r"jd_tai: expected an epoch on or after 1972-01-01"):
        tai_to_utc(julian_date(1960, 1, 1))
    with pytest.raises(NonFiniteError, match=r"jd_ut1: contains non-finite"):
        earth_rotation_angle(np.inf)
    with pytest.raises(InputError, match=r"jd: expected a Julian date after 1582-10-15"):
        calendar_from_jd(0.0)
