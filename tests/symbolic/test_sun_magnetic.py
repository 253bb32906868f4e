"""Sun position, Earth shadow, IGRF-14 and the tilted dipole (Sec 4.3 and 4.6) against published values."""

import datetime

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import InputError
from emcraft.symbolic.codegen import round_trip
from emcraft.symbolic.constants import AU, R_EARTH
from emcraft.symbolic.magnetic import (
    NT,
    decimal_year,
    dipole_field,
    igrf_coefficients,
    igrf_dipole,
    igrf_field,
    igrf_ned,
    igrf_validity,
    magnetic_torque,
)
from emcraft.symbolic.sun import R_SUN, shadow_conical, shadow_cylindrical, sun_position
from emcraft.symbolic.timescales import julian_date

# NOAA NCEI Geomagnetic Calculator, model IGRF2020 (calculator version 0.5.1.11), 2020.0, 5 km above the
# WGS-84 ellipsoid, geodetic latitude/longitude [deg] -> north X, east Y, down Z [nT] (0.1 nT printed);
# the grid published with the ppigrf test suite (klaundal/ppigrf, test/data/2020-01-01/b_{n,e,z}.csv).
# That calculator used IGRF-13 (IGRF 2020.0, a provisional model); IGRF-14 replaced it by the definitive
# DGRF 2020.0 (g10 -29404.8 -> -29403.41 nT, ...), which moves these values by up to 6.3 nT.
NCEI_2020_REVISION_NT = 7.0
NCEI_2020 = [
    (80.0, 0.0, 6560.4, -151.6, 54497.7),
    (80.0, 100.0, 1707.5, 1167.5, 58517.5),
    (2.0, 0.0, 28863.4, None, -13687.8),
    (2.0, 100.0, 41050.8, None, -9126.3),
]


def test_sun_position_batch():
    # Vallado (2013) Example 5-1 (mean of date) is checked in test_ephemerides.py, through the GCRF
    batch = sun_position(np.array([2453827.5, 2453827.5 + 182.6]))
    assert batch.shape == (2, 3)
    # half a year later the Sun is on the other side, ~0.98-1.02 AU away
    assert np.dot(batch[0], batch[1]) < 0 and 0.98 < np.linalg.norm(batch[1]) / AU < 1.02


def test_shadow_cases():
    rs = np.array([AU, 0.0, 0.0])
    r_sunlit = np.array([7e6, 0.0, 0.0])
    r_umbra = np.array([-7e6, 0.0, 0.0])
    r_side = np.array([0.0, 7e6, 0.0])
    for fn in (shadow_cylindrical, shadow_conical):
        assert fn(r_sunlit, rs) == 1.0 and fn(r_umbra, rs) == 0.0 and fn(r_side, rs) == 1.0
    # behind the Earth but outside the cylinder: lit (cylindrical)
    assert shadow_cylindrical(np.array([-7e6, R_EARTH + 1e3, 0.0]), rs) == 1.0
    # a sweep across the shadow edge at 7000 km: the conical model has a penumbra 0 < nu < 1, monotonic
    y = np.linspace(R_EARTH - 60e3, R_EARTH + 60e3, 241)
    r = np.column_stack([-np.sqrt(7e6**2 - y**2), y, 0 * y])
    nu = shadow_conical(r, rs)
    pen = (nu > 0) & (nu < 1)
    assert pen.sum() > 3 and np.all(np.diff(nu) >= -1e-12)
    # penumbra width ~ |r| * apparent solar diameter (0.53 deg) ~ 65 km at the edge, check order
    width = y[pen].max() - y[pen].min()
    assert 20e3 < width < 120e3
    # annular: an occulter much smaller than the Sun's apparent disc (a 10 km body at 7000 km)
    nu_ann = shadow_conical(np.array([-7e6, 0, 0]), rs, radius=1e4)
    a, b = np.arcsin(R_SUN / (AU + 7e6)), np.arcsin(1e4 / 7e6)
    assert abs(nu_ann - (1 - b**2 / a**2)) < 1e-9


def test_igrf14_coefficients_reference():
    # IGRF-14 table (IAGA V-MOD 2024): IGRF 2025.0 and DGRF 2020.0 dipole terms [nT]
    g, h = igrf_coefficients(2025.0)
    assert (g[1, 0], g[1, 1], h[1, 1]) == (-29350.0, -1410.3, 4545.5)
    g, h = igrf_coefficients(2020.0)
    assert (g[1, 0], g[1, 1], h[1, 1]) == (-29403.41, -1451.37, 4653.35)
    g15, _ = igrf_coefficients(2017.5)  # halfway between DGRF 2015 (-29441.46) and DGRF 2020
    assert abs(g15[1, 0] - 0.5 * (-29441.46 - 29403.41)) < 1e-9
    g28, _ = igrf_coefficients(2027.5)  # halfway along the predicted secular variation to 2030.0 (-29287.0)
    assert abs(g28[1, 0] - 0.5 * (-29350.0 - 29287.0)) < 1e-9
    assert igrf_validity() == (1900.0, 2030.0)
    m = igrf_dipole(2020.0)
    tilt = np.degrees(np.arccos(-m[2] / np.linalg.norm(m)))
    lon = np.degrees(np.arctan2(-m[1], -m[0]))
    assert abs(tilt - 9.41) < 0.01 and abs(lon + 72.68) < 0.01  # geomagnetic pole 80.59 N, 72.68 W


@pytest.mark.parametrize("lat, lon, X, Y, Z", NCEI_2020)
def test_igrf_against_ncei_calculator(lat, lon, X, Y, Z):
    b = igrf_ned(lat, lon, 5000.0, 2020.0) / NT
    assert abs(b[0] - X) < NCEI_2020_REVISION_NT and abs(b[2] - Z) < NCEI_2020_REVISION_NT  # nT
    if Y is not None:
        assert abs(b[1] - Y) < NCEI_2020_REVISION_NT


def test_decimal_year():
    assert decimal_year(julian_date(2026, 12, 20)) == pytest.approx(2026 + 353 / 365, abs=1e-12)
    assert decimal_year(julian_date(2024, 7, 2)) == pytest.approx(2024 + 183 / 366, abs=1e-12)  # leap year
    np.testing.assert_allclose(decimal_year(np.array([julian_date(2000, 1, 1), julian_date(2030, 1, 1)])), [2000, 2030])


@pytest.mark.parametrize(
    "when",
    [
        datetime.datetime(1965, 3, 1),
        datetime.datetime(2003, 6, 15, 12),
        datetime.datetime(2024, 12, 31, 18),
        datetime.datetime(2026, 12, 20),  # "today" for this suite: past the IGRF-13 validity
        datetime.datetime(2029, 12, 31),
    ],
)
def test_igrf_against_ppigrf(when):
    """IGRF-14 field against the independent ppigrf implementation (IAGA-VMOD), < 1 nT per component."""
    ppigrf = pytest.importorskip("ppigrf")
    lat = np.array([45.0, -60.0, 0.5, 89.9, -33.0])
    lon = np.array([10.0, -75.0, 150.0, 20.0, 200.0])
    alt_km = np.array([400.0, 0.0, 1000.0, 255.0, 36000.0])
    Be, Bn, Bu = (np.ravel(v) for v in ppigrf.igrf(lon, lat, alt_km, when))
    jd = julian_date(when.year, when.month, when.day, when.hour)
    mine = igrf_ned(lat, lon, alt_km * 1e3, decimal_year(jd)) / NT
    np.testing.assert_allclose(mine, np.column_stack([Bn, Be, -Bu]), rtol=0, atol=1.0)


def test_igrf_is_a_potential_field_and_dipole_limit():
    rs = ca.SX.sym("r", 3)
    B = igrf_field(rs, 2020.0)
    G = ca.Function("gradB", [rs], [ca.jacobian(B, rs), B])
    for r in ([7e6, 1e6, -2e6], [0.0, 0.0, 6.9e6], [-3e6, 5e6, 3e6]):  # incl. over the pole
        J, Bv = (np.asarray(v) for v in G(r))
        scale = np.max(np.abs(J))
        assert np.max(np.abs(J - J.T)) < 1e-9 * scale  # curl B = 0
        assert abs(np.trace(J)) < 1e-9 * scale  # div B = 0
        assert 1.5e-5 < np.linalg.norm(Bv) < 6e-5  # T at LEO
    r = np.array([[7e6, 1e6, 2e6], [0.0, 0.0, 7e6], [-5e6, -4e6, 1e6]])
    np.testing.assert_allclose(igrf_field(r, 2020.0, 1), dipole_field(r, igrf_dipole(2020.0)), rtol=1e-12)
    F = ca.Function("igrf", [rs], [B])
    assert round_trip(F) < 1e-12


def test_magnetic_torque_and_errors():
    tau = magnetic_torque([400.0, 0, 0], [0, 3e-5, 0])
    np.testing.assert_allclose(tau, [0, 0, 400 * 3e-5], rtol=1e-15)
    igrf_coefficients(2030.0)  # the last epoch of IGRF-14 is valid
    for year in (2030.01, 1899.9):
        with pytest.raises(InputError, match="year: IGRF-14 is defined for 1900.0-2030.0"):
            igrf_coefficients(year)
    with pytest.raises(InputError, match="year: IGRF-14"):
        igrf_ned(0.0, 0.0, 0.0, decimal_year(julian_date(2030, 6, 1)))
    with pytest.raises(InputError, match="nmax: expected an integer degree 1..13"):
        igrf_field([7e6, 0, 0], 2020.0, 14)
    with pytest.raises(InputError, match="lat_deg: geodetic latitude"):
        igrf_ned(95.0, 0.0, 0.0)


def test_igrf_inertial_is_the_rotated_earth_fixed_field():
    from emcraft.symbolic.frames import dcm_EN
    from emcraft.symbolic.magnetic import igrf_field_inertial

    r_N = np.array([[6.7e6, 1.2e6, -0.8e6], [-2e6, 3e6, 5.5e6]])
    theta = np.array([0.3, 2.9])
    B_N = igrf_field_inertial(r_N, theta, 2015.0)
    for k in range(2):
        D = dcm_EN(theta[k])
        np.testing.assert_allclose(B_N[k], D.T @ igrf_field(D @ r_N[k], 2015.0), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(igrf_field_inertial(r_N[0], 0.0), igrf_field(r_N[0]), rtol=1e-12)
