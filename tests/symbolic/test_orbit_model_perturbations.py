"""orbit_model with Sun/Moon third bodies and Earth radiation (Sec 5.4, Sec 4.3): the rhs is the sum of terms."""

import numpy as np
import pytest

from emcraft.symbolic import InputError
from emcraft.symbolic.constants import MU_EARTH, MU_MOON, MU_SUN
from emcraft.symbolic.orbits import orbit_model
from emcraft.symbolic.sun import earth_radiation_acceleration, moon_position, sun_position, third_body_acceleration
from emcraft.symbolic.timescales import julian_date

JD0 = julian_date(2026, 12, 20)


def test_rhs_adds_third_bodies_and_earth_radiation():
    m = orbit_model(1, third_bodies=("sun", "moon"), earth_radiation=True, epoch_jd=JD0, A=2.0, m=500.0)
    assert m.name == "two_body_3rd_erp" and m.params == ("mu", "A", "m")
    x = np.array([6.9e6, 1.0e5, -2.0e5, 0.0, 7.6e3, 1.0e2])
    t = 3600.0
    xdot = np.asarray(m.dynamics(t, x, np.zeros(3), np.zeros(3), np.array(m.defaults))).ravel()
    r = x[:3]
    jd = JD0 + t / 86400
    ref = -MU_EARTH * r / np.linalg.norm(r) ** 3
    ref = ref + third_body_acceleration(r, sun_position(jd), MU_SUN) + third_body_acceleration(r, moon_position(jd), MU_MOON)
    ref = ref + earth_radiation_acceleration(r, sun_position(jd), jd, 2.0 / 500.0, 1.3)
    np.testing.assert_allclose(xdot[3:], ref, rtol=1e-13)
    np.testing.assert_allclose(xdot[:3], x[3:])


def test_bad_options():
    with pytest.raises(InputError, match="epoch_jd"):
        orbit_model(2, third_bodies=("sun",))
    with pytest.raises(InputError, match="third_bodies"):
        orbit_model(2, third_bodies=("jupiter",), epoch_jd=JD0)
