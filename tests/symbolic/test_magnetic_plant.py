"""symbolic.magnetic_plant: the LEO field environment against IGRF-14 and the closed-form tilted dipole."""

import numpy as np


def test_leo_field_environment():
    """The LEO plant's field: the dipole equals IGRF-14 to degree 1; magnitudes of a 255 km orbit."""
    from emcraft.symbolic.magnetic_plant import field_along_orbit, field_environment

    t = np.linspace(0.0, 5400.0, 50)
    dip = field_along_orbit(field_environment(255e3, np.deg2rad(96.7)), t)
    deg1 = field_along_orbit(field_environment(255e3, np.deg2rad(96.7), field="igrf", nmax=1), t)
    full = field_along_orbit(field_environment(255e3, np.deg2rad(96.7), field="igrf", nmax=13), t)
    np.testing.assert_allclose(deg1, dip, rtol=0, atol=1e-15)
    b = np.linalg.norm(full, axis=1)
    assert 18e-6 < b.min() and b.max() < 62e-6  # LEO field: ~20 uT (equator, SAA) to ~55 uT (poles)


def test_leo_dipole_equals_dipole_field():
    """The degree-1 truncation used as 'dipole' equals the closed-form tilted dipole of symbolic.magnetic."""
    from emcraft.symbolic.frames import dcm_EN
    from emcraft.symbolic.magnetic import dipole_field, igrf_dipole
    from emcraft.symbolic.magnetic_plant import field_along_orbit, field_environment
    from emcraft.symbolic.orbits import rv_from_elements

    a, inc, n = 6378137.0 + 255e3, np.deg2rad(96.7), np.sqrt(3.986004418e14 / (6378137.0 + 255e3) ** 3)
    t = np.linspace(0.0, 5400.0, 20)
    r0, v0 = rv_from_elements(a, 0.0, inc, 0.0, 0.0, 0.0)
    r_N = a * (np.cos(n * t)[:, None] * r0 / a + np.sin(n * t)[:, None] * v0 / np.linalg.norm(v0))
    D = dcm_EN(7.292115e-5 * t)
    b_E = dipole_field(np.einsum("nij,nj->ni", D, r_N), np.tile(igrf_dipole(2020.0), (t.size, 1)))
    b_N = np.einsum("nji,nj->ni", D, b_E)
    np.testing.assert_allclose(field_along_orbit(field_environment(255e3, inc), t), b_N, rtol=0, atol=1e-13)


def test_field_environment_refuses_unknown_field():
    import pytest

    from emcraft.symbolic.errors import InputError
    from emcraft.symbolic.magnetic_plant import field_environment

    with pytest.raises(InputError, match="field"):
        field_environment(255e3, 1.0, field="quadrupole")
