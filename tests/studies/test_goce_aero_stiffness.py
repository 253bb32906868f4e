"""goce.data.goce_aero_stiffness: the derived GOCE-like weathervane stiffness and its gravity-gradient context."""

import numpy as np
import pytest

from emcraft.studies.goce.data import goce, goce_aero_stiffness, goce_entry, goce_inertia


def test_derived_stiffness_values():
    """Pitch 7.86e-3, yaw 4.20e-3 N m/rad (within 2e-5): the numbers goce.json's source quotes."""
    k_pitch, k_yaw = goce_aero_stiffness()
    assert k_pitch == pytest.approx(7.86e-3, abs=2e-5)
    assert k_yaw == pytest.approx(4.20e-3, abs=2e-5)
    src = goce_entry("aero_stiffness_pitch_yaw")["source"]
    assert "7.86e-3" in src and "4.20e-3" in src


def test_aero_does_not_cancel_the_gravity_gradient_pitch_instability():
    """3 n^2 (I_x - I_z) = -1.08e-2 N m/rad: the derived pitch stiffness leaves the pitch unstable."""
    n = 2 * np.pi / (goce("orbital_period_min") * 60.0)
    J = np.diag(goce_inertia())
    k_gg_pitch = 3 * n**2 * (J[0] - J[2])
    assert k_gg_pitch == pytest.approx(-1.075e-2, abs=1e-4)
    assert k_gg_pitch + goce_aero_stiffness()[0] == pytest.approx(-2.9e-3, abs=1e-4)
    assert n**2 * (J[1] - J[0]) == pytest.approx(3.62e-3, abs=2e-5)  # yaw, restoring
