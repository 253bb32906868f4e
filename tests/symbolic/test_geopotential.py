"""EGM2008 geopotential to degree/order 20 (Sec 4.2) against a direct Legendre sum and the zonal model."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy import special

from emcraft.symbolic import InputError
from emcraft.symbolic.frames import dcm_EN_iau2006
from emcraft.symbolic.geopotential import (
    EGM2008_GM,
    EGM2008_RADIUS,
    egm2008_coefficients,
    geopotential_acceleration,
    geopotential_acceleration_inertial,
)
from emcraft.symbolic.gravity import zonal_acceleration
from emcraft.symbolic.timescales import julian_date


def _potential(r, degree, order):
    """Perturbing potential (n >= 2) by a straightforward sum with scipy's associated Legendre functions."""
    Cb, Sb = egm2008_coefficients()
    x, y, z = r
    rn = math.sqrt(x * x + y * y + z * z)
    lam = math.atan2(y, x)
    P = special.assoc_legendre_p_all(degree, degree, z / rn, norm=False)[0]  # with Condon-Shortley phase
    U = 0.0
    for n in range(2, degree + 1):
        for m in range(min(n, order) + 1):
            N = math.sqrt((1 if m == 0 else 2) * (2 * n + 1) * math.factorial(n - m) / math.factorial(n + m))
            Pnm = (-1) ** m * P[n, m] * N
            U += (EGM2008_RADIUS / rn) ** n * Pnm * (Cb[n, m] * math.cos(m * lam) + Sb[n, m] * math.sin(m * lam))
    return EGM2008_GM / rn * U


def _gradient(r, degree, order, h=10.0):
    g = np.zeros(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        g[k] = (_potential(r + e, degree, order) - _potential(r - e, degree, order)) / (2 * h)
    return g


POINTS = [
    np.array([4.1e6, -3.3e6, 4.2e6]),
    np.array([6.6e6, 1.0e5, -1.9e6]),
    np.array([-2.0e5, 3.0e5, 6.7e6]),  # near the pole
    np.array([2.6e7, 3.1e7, 1.0e6]),
]


@pytest.mark.parametrize("r", POINTS)
@pytest.mark.parametrize("degree, order", [(20, 20), (8, 3)])
def test_against_direct_legendre_sum(r, degree, order):
    a = geopotential_acceleration(r, degree, order)
    ref = _gradient(r, degree, order)
    assert np.linalg.norm(a - ref) < 1e-8 * np.linalg.norm(ref)


def test_zonal_case_is_the_j2_j6_model():
    r = np.array(POINTS)
    np.testing.assert_allclose(
        geopotential_acceleration(r, 6, 0), zonal_acceleration(r, mu=EGM2008_GM, R=EGM2008_RADIUS), rtol=1e-13, atol=1e-18
    )


def test_central_term_and_tesseral_size():
    r = POINTS[1]
    full = geopotential_acceleration(r, 20, central=True)
    np.testing.assert_allclose(full - geopotential_acceleration(r, 20), -EGM2008_GM * r / np.linalg.norm(r) ** 3, rtol=1e-14)
    # tesseral/sectoral part of the field in LEO: ~1e-5..1e-4 m/s^2 (C22, S22, C31 ...)
    tess = np.linalg.norm(geopotential_acceleration(r, 20) - geopotential_acceleration(r, 20, 0))
    assert 1e-6 < tess < 3e-4


def test_inertial_and_casadi_paths():
    jd = julian_date(2026, 12, 20)
    D = dcm_EN_iau2006(jd)
    r_N = POINTS[0]
    a_N = geopotential_acceleration_inertial(r_N, D, 12)
    np.testing.assert_allclose(a_N, D.T @ geopotential_acceleration(D @ r_N, 12), rtol=1e-13)
    x = ca.SX.sym("r", 3)
    F = ca.Function("g", [x], [geopotential_acceleration(x, 12)])
    np.testing.assert_allclose(np.asarray(F(POINTS[0])).ravel(), geopotential_acceleration(POINTS[0], 12), rtol=1e-14)
    assert geopotential_acceleration(np.array(POINTS), 12).shape == (4, 3)


def test_bad_arguments():
    with pytest.raises(InputError, match="degree: expected an integer 2..20"):
        geopotential_acceleration(POINTS[0], 21)
    with pytest.raises(InputError, match="order: expected an integer 0..degree"):
        geopotential_acceleration(POINTS[0], 10, 11)
    with pytest.raises(InputError, match="r_BE_E"):
        geopotential_acceleration([np.nan, 0, 0])
