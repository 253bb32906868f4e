"""Panel model, free-molecular aerodynamics and solar radiation pressure (Sec 4.3-4.4): hand checks."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emcraft.symbolic import InputError, NonFiniteError, ShapeError
from emcraft.symbolic.aero import aero_force_torque, atmosphere_relative_velocity
from emcraft.symbolic.codegen import round_trip
from emcraft.symbolic.constants import OMEGA_EARTH
from emcraft.symbolic.panels import PanelModel, goce_like_panels
from emcraft.symbolic.srp import SOLAR_PRESSURE_1AU, solar_pressure, srp_force_torque
from emcraft.symbolic.sun import sun_position


def plate(normal=(1.0, 0.0, 0.0), area=2.0, centre=(0.0, 0.0, 0.0), spec=0.0, diff=0.0):
    return PanelModel.build([normal], [area], [centre], specular=spec, diffuse=diff)


def test_flat_plate_drag_at_known_incidence_by_hand():
    # plate normal +x, flow at 30 deg incidence in the x-y plane: f = -1/2 rho Cd A cos30 |v| v
    rho, cd, A, V = 3e-11, 2.2, 2.0, 7700.0
    th = np.radians(30.0)
    v = V * np.array([np.cos(th), np.sin(th), 0.0])
    f, tau = aero_force_torque(v, rho, plate(area=A, centre=(0.0, 0.0, 0.5)), cd)
    expect = -0.5 * rho * cd * A * np.cos(th) * V * v
    np.testing.assert_allclose(f, expect, rtol=1e-12, atol=0)
    # torque of the force at c = (0, 0, 0.5) m: c x f = (-0.5 f_y, 0.5 f_x, 0)
    np.testing.assert_allclose(tau, [-0.5 * expect[1], 0.5 * expect[0], 0.0], rtol=1e-12, atol=1e-22)
    assert abs(np.linalg.norm(f) - 0.5 * rho * cd * A * np.cos(th) * V**2) < 1e-15  # 1e-15 N


def test_plate_facing_away_feels_nothing_and_batch_matches_casadi():
    f, tau = aero_force_torque([-7700.0, 10.0, 0.0], 1e-10, plate())
    assert np.all(f == 0) and np.all(tau == 0)
    P = goce_like_panels()
    rng = np.random.default_rng(0)
    v = 7700 * np.array([1, 0, 0]) + 300 * rng.standard_normal((5, 3))
    rho = 1e-10 * (1 + 0.1 * rng.random(5))
    fb, tb = aero_force_torque(v, rho, P)
    assert fb.shape == (5, 3) and tb.shape == (5, 3)
    vs, rs = ca.SX.sym("v", 3), ca.SX.sym("rho")
    fs, ts = aero_force_torque(vs, rs, P)
    F = ca.Function("aero", [vs, rs], [fs, ts])
    for k in range(5):
        fk, tk = F(v[k], rho[k])
        np.testing.assert_allclose(np.asarray(fk).ravel(), fb[k], rtol=1e-12)
        np.testing.assert_allclose(np.asarray(tk).ravel(), tb[k], rtol=1e-12, atol=1e-20)
    # Jacobian against central differences (N per m/s)
    J = ca.Function("J", [vs, rs], [ca.jacobian(fs, vs)])(v[0], rho[0]).full()
    h = 1e-3
    Jfd = np.column_stack(
        [
            (aero_force_torque(v[0] + h * e, rho[0], P)[0] - aero_force_torque(v[0] - h * e, rho[0], P)[0]) / (2 * h)
            for e in np.eye(3)
        ]
    )
    np.testing.assert_allclose(J, Jfd, rtol=1e-6, atol=1e-14)
    assert round_trip(F) < 1e-12


def test_goce_panels_front_area_and_symmetric_body_has_no_torque():
    P = goce_like_panels()
    assert P.n == 18
    s = np.tan(np.pi / 8)
    assert abs(P.projected_area([1, 0, 0]) - 2 * (1 + np.sqrt(2)) * s * s) < 1e-12  # 0.828 m^2
    body = goce_like_panels(wing_span=1e-9, fin_span=1e-9)
    _, tau = aero_force_torque([7700.0, 250.0, -120.0], 1e-10, body)
    assert np.max(np.abs(tau)) < 1e-12  # N m: a centrally symmetric body has no drag torque


def test_corotating_atmosphere():
    r = np.array([7e6, 0.0, 0.0])
    v = np.array([0.0, 7.5e3, 0.0])
    np.testing.assert_allclose(atmosphere_relative_velocity(r, v), [0.0, 7.5e3 - OMEGA_EARTH * 7e6, 0.0], atol=1e-9)


def test_srp_flat_plate_by_hand():
    p = SOLAR_PRESSURE_1AU
    A = 3.0
    # absorbing plate at normal incidence: f = -P A s
    f, _ = srp_force_torque([1.0, 0.0, 0.0], p, plate(area=A))
    np.testing.assert_allclose(f, [-p * A, 0, 0], rtol=1e-12)
    # perfect mirror at normal incidence: f = -2 P A n
    f, _ = srp_force_torque([1.0, 0.0, 0.0], p, plate(area=A, spec=1.0))
    np.testing.assert_allclose(f, [-2 * p * A, 0, 0], rtol=1e-12, atol=1e-20)
    # 60 deg, mixed optics: f = -P A c [(1 - rs) s + 2 (rs c + rd / 3) n]
    th, rs, rd = np.radians(60.0), 0.3, 0.4
    s = np.array([np.cos(th), np.sin(th), 0.0])
    f, tau = srp_force_torque(s, p, plate(area=A, spec=rs, diff=rd, centre=(0, 0, 1.0)))
    c = np.cos(th)
    expect = -p * A * c * ((1 - rs) * s + 2 * (rs * c + rd / 3) * np.array([1.0, 0, 0]))
    np.testing.assert_allclose(f, expect, rtol=1e-12)
    np.testing.assert_allclose(tau, np.cross([0, 0, 1.0], expect), rtol=1e-12, atol=1e-20)
    # the back of the plate is dark
    f, _ = srp_force_torque(-s, p, plate(area=A))
    assert np.all(f == 0)
    assert abs(SOLAR_PRESSURE_1AU - 4.54e-6) < 0.01e-6  # N/m^2


def test_solar_pressure_in_shadow_and_sunlight():
    rs = sun_position(2460000.5)
    u = rs / np.linalg.norm(rs)
    r = 6.9e6 * np.array([-u, u])
    p = solar_pressure(r, rs)
    assert p[0] == 0.0
    assert abs(p[1] / SOLAR_PRESSURE_1AU - (1.495978707e11 / np.linalg.norm(rs - r[1])) ** 2) < 1e-12


def test_bad_input_is_typed():
    with pytest.raises(InputError, match="normals: panel 0 has"):
        PanelModel.build([[1.0, 1.0, 0.0]], [1.0], [[0, 0, 0]])
    with pytest.raises(InputError, match="areas: every panel area must be > 0"):
        PanelModel.build([[1.0, 0, 0]], [0.0], [[0, 0, 0]])
    with pytest.raises(ShapeError, match=r"centres: expected shape \(1, 3\)"):
        PanelModel.build([[1.0, 0, 0]], [1.0], [[0, 0]])
    with pytest.raises(InputError, match="absorptivity"):
        PanelModel.build([[1.0, 0, 0]], [1.0], [[0, 0, 0]], specular=0.7, diffuse=0.5)
    with pytest.raises(NonFiniteError, match="normals"):
        PanelModel.build([[np.nan, 0, 0]], [1.0], [[0, 0, 0]])
    with pytest.raises(InputError, match="panels: expected a PanelModel"):
        aero_force_torque([7700.0, 0, 0], 1e-10, "goce")
    with pytest.raises(InputError, match="cd: expected a finite drag coefficient"):
        aero_force_torque([7700.0, 0, 0], 1e-10, plate(), cd=-1.0)
    with pytest.raises(NonFiniteError, match="v_rel_B"):
        aero_force_torque([np.nan, 0, 0], 1e-10, plate())
    with pytest.raises(ShapeError, match="v_rel_B"):
        aero_force_torque([1.0, 0], 1e-10, plate())
    with pytest.raises(InputError, match="shadow: expected"):
        solar_pressure([7e6, 0, 0], [1.5e11, 0, 0], shadow="umbra")


unit3 = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: 0.1 < np.linalg.norm(v))


@settings(max_examples=40, deadline=None)
@given(d=unit3, rho=st.floats(1e-13, 1e-9))
def test_property_drag_opposes_the_flow_and_srp_pushes_away_from_the_sun(d, rho):
    P = goce_like_panels()
    v = 7700.0 * np.array(d) / np.linalg.norm(d)
    f, _ = aero_force_torque(v, rho, P)
    # every panel force is along -v: the total is anti-parallel to v, magnitude <= 1/2 rho Cd A_max v^2
    assert np.linalg.norm(np.cross(f, v)) <= 1e-9 * np.linalg.norm(f) * 7700.0 + 1e-30
    assert np.dot(f, v) <= 0
    a_max = sum(P.areas) / 2
    assert np.linalg.norm(f) <= 0.5 * rho * 2.2 * a_max * 7700.0**2 * (1 + 1e-12)
    s = np.array(d) / np.linalg.norm(d)
    fs, _ = srp_force_torque(s, SOLAR_PRESSURE_1AU, P)
    assert np.dot(fs, s) <= 1e-18  # N: radiation never pulls towards the Sun
