"""Diffuse-re-emission (Schaaf-Chambre/Sentman) panel aerodynamics and the weathervane stiffness (Sec 4.4).

The exact Jacobian of :func:`aero_stiffness` is checked against the hand flat-plate/box estimate
``q [A_plate l C_N_alpha + A_edge l C_t0]`` of the GOCE-like panels, against finite differences, and the
panel model against its hyperthermal limit (``C_D = 2``).
"""

import math

import numpy as np
import pytest

from emcraft.symbolic.aero import (
    DiffuseGas,
    aero_force_torque,
    aero_force_torque_diffuse,
    aero_stiffness,
)
from emcraft.symbolic.errors import InputError
from emcraft.symbolic.panels import PanelModel, goce_like_panels

RHO, V = 6.494e-11, 7751.9  # 255 km exponential atmosphere, circular speed
Q = 0.5 * RHO * V**2


def _hand_estimate(gas: DiffuseGas):
    """Pitch and yaw stiffness [N m/rad] of goce_like_panels() from the flat-plate derivatives at 0 incidence."""
    S = V / gas.thermal_speed()
    t_re = (1 - gas.accommodation) * gas.molar_mass * V**2 / (3 * 8.314462618) + gas.accommodation * gas.t_wall
    r = math.sqrt(t_re / gas.t_inf)
    sp = math.sqrt(math.pi)
    cn_alpha = 2 / S * ((2 - gas.sigma_n) * 2 / sp + gas.sigma_n * sp * r / 2)  # both faces, per rad
    ct0 = 2 * gas.sigma_t / (S * sp)  # grazing skin friction, both faces
    a_wings, l_wings = 2 * 1.0 * 1.5, 5.3 / 2 - 1.5 / 2
    a_fins, l_fins = 2 * 0.5 * 1.0, 5.3 / 2 - 1.0 / 2
    pitch = Q * (a_wings * l_wings * cn_alpha + a_fins * l_fins * ct0)
    yaw = Q * (a_fins * l_fins * cn_alpha + a_wings * l_wings * ct0)
    return pitch, yaw


@pytest.mark.parametrize("gas", [DiffuseGas(), DiffuseGas(accommodation=1.0), DiffuseGas(t_inf=1100.0, sigma_n=0.8)])
def test_goce_stiffness_matches_flat_plate_estimate(gas):
    """Within 1e-8 N m/rad (the prism cancels exactly; the plates are flat): ~4e-3..8e-3 N m/rad."""
    K = aero_stiffness(goce_like_panels(), RHO, V, gas)
    pitch, yaw = _hand_estimate(gas)
    assert K[1, 1] == pytest.approx(pitch, abs=1e-8)
    assert K[2, 2] == pytest.approx(yaw, abs=1e-8)
    assert abs(K[0, 0]) < 1e-10  # roll: symmetric about x
    assert 2e-3 < K[2, 2] < K[1, 1] < 1e-2  # restoring, far below the 0.02 N m/rad proposal


def test_default_goce_values():
    """The values quoted in goce.json's source: pitch 7.86e-3, yaw 4.20e-3 N m/rad (within 5e-6)."""
    K = aero_stiffness(goce_like_panels(), RHO, V)
    assert K[1, 1] == pytest.approx(7.86e-3, abs=5e-6)
    assert K[2, 2] == pytest.approx(4.20e-3, abs=5e-6)


def test_closed_prism_has_no_stiffness():
    """Octagonal prism about its centre (no wings, no fins): |K| < 1e-12 N m/rad."""
    p = goce_like_panels()
    keep = [k for k, nm in enumerate(p.names) if nm.startswith(("side", "front", "rear"))]
    a = p.arrays()
    prism = PanelModel.build(a["normals"][keep], a["areas"][keep], a["centres"][keep])
    assert np.max(np.abs(aero_stiffness(prism, RHO, V))) < 1e-12


def test_jacobian_matches_finite_differences():
    """Central differences (1e-5 rad) of the torque agree with the CasADi Jacobian within 1e-9 N m/rad."""
    p = goce_like_panels(com_B=(0.05, 0.01, -0.02))
    K = aero_stiffness(p, RHO, V)
    v0 = np.array([V, 0.0, 0.0])
    h = 1e-5
    for j in range(3):
        e = np.eye(3)[j] * h
        tp = np.asarray(aero_force_torque_diffuse(v0 - np.cross(e, v0), RHO, p)[1]).ravel()
        tm = np.asarray(aero_force_torque_diffuse(v0 + np.cross(e, v0), RHO, p)[1]).ravel()
        np.testing.assert_allclose(-(tp - tm) / (2 * h), K[:, j], atol=1e-9)


def test_hyperthermal_limit_is_the_cd2_model():
    """Cold gas, cold wall, full accommodation: the diffuse model tends to the C_D = 2 absorbing model."""
    cold = DiffuseGas(t_inf=1e-4, t_wall=1e-6, accommodation=1.0)
    plate = PanelModel.build([[1.0, 0.0, 0.0]], [1.0], [[0.0, 0.0, 0.0]])
    for deg in (0.0, 30.0, 60.0):
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        v = np.array([V * c, V * s, 0.0])
        f_d = np.asarray(aero_force_torque_diffuse(v, RHO, plate, cold)[0]).ravel()
        f_h = np.asarray(aero_force_torque(v, RHO, plate, 2.0)[0]).ravel()
        np.testing.assert_allclose(f_d, f_h, atol=1e-5 * RHO * V**2)  # N (re-emission sqrt(pi) r / S ~ 1e-6 left)


def test_hyperthermal_fin_torque_is_quadratic():
    """aero_force_torque (hyperthermal C_D) has no linear yaw stiffness: the secant doubles with the angle."""
    p = goce_like_panels()

    def secant(h):
        rz = np.array([[math.cos(h), math.sin(h), 0], [-math.sin(h), math.cos(h), 0], [0, 0, 1]])
        return -np.asarray(aero_force_torque(rz @ np.array([V, 0, 0]), RHO, p)[1]).ravel()[2] / h

    assert secant(2e-3) / secant(1e-3) == pytest.approx(2.0, rel=1e-3)
    assert secant(math.radians(1.0)) == pytest.approx(1.6e-4, rel=0.05)  # ch04's ~2.8 uN m at 1 deg


def test_bad_input():
    p = goce_like_panels()
    with pytest.raises(InputError, match="rho: expected a finite positive"):
        aero_stiffness(p, -1.0, V)
    with pytest.raises(InputError, match="speed: expected a finite positive"):
        aero_stiffness(p, RHO, float("nan"))
    with pytest.raises(InputError, match="gas: expected a DiffuseGas"):
        aero_force_torque_diffuse(np.array([V, 0, 0]), RHO, p, gas=0.93)
    with pytest.raises(InputError, match="accommodation: expected an accommodation coefficient in"):
        DiffuseGas(accommodation=1.5)
    with pytest.raises(InputError, match="t_inf: expected a finite positive"):
        DiffuseGas(t_inf=0.0)
    with pytest.raises(InputError, match="panels: expected a PanelModel"):
        aero_stiffness("goce", RHO, V)
