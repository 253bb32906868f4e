"""Frames (Sec 2.5): orbital (LVLH) frame and its angular velocity, spherical coordinates, ECI <-> ECEF."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from emcraft.symbolic import (
    FRAMES,
    InputError,
    NonFiniteError,
    cartesian_from_spherical,
    dcm_EN,
    dcm_from_quat,
    dcm_ON_from_rv,
    earth_angle,
    earth_rotation_angle,
    ecef_to_eci,
    ecef_to_eci_state,
    eci_to_ecef,
    eci_to_ecef_state,
    gmst_iau1982,
    julian_date,
    omega_ON_O,
    quat_ON_from_rv,
    skew,
    spherical_from_cartesian,
)
from emcraft.symbolic.constants import MU_EARTH, OMEGA_EARTH, R_EARTH
from emcraft.symbolic.perturbed import rsw_dcm

from ._rot import casadi_eval, jacobian_fd_check, vectors

SET = settings(max_examples=50, deadline=None)


def test_frame_letters_defined_once():
    assert set(FRAMES) == {"N", "E", "O", "H", "B", "R", "Tn"}
    assert "GCRF" in FRAMES["N"] and "nadir" in FRAMES["O"]


def test_orbital_frame_axes_on_a_circular_orbit():
    r = np.array([7.0e6, 0.0, 0.0])
    v = np.array([0.0, 7.5e3, 0.0])
    D = dcm_ON_from_rv(r, v)
    assert np.allclose(D[0], [0, 1, 0])  # o1 along the velocity
    assert np.allclose(D[1], [0, 0, -1])  # o2 = -h/|h|
    assert np.allclose(D[2], [-1, 0, 0])  # o3 nadir
    assert np.allclose(dcm_from_quat(quat_ON_from_rv(r, v)), D, atol=1e-15)
    n = np.sqrt(MU_EARTH / 7.0e6**3)
    w = omega_ON_O(r, np.array([0, n * 7.0e6, 0]), np.zeros(3))
    assert np.allclose(w, [0, -n, 0], atol=1e-18)


def test_orbital_and_hill_frames_are_related_as_documented():
    rng = np.random.default_rng(2)
    r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7e3
    O, H = dcm_ON_from_rv(r, v), rsw_dcm(r, v)
    assert np.allclose(H[0], -O[2]) and np.allclose(H[1], O[0]) and np.allclose(H[2], -O[1])


@SET
@given(vectors(scale=7e6, min_norm=1e6), vectors(scale=8e3, min_norm=1e3))
def test_orbital_frame_is_a_rotation(r, v):
    if np.linalg.norm(np.cross(r, v)) < 1e-3 * np.linalg.norm(r) * np.linalg.norm(v):
        return
    D = dcm_ON_from_rv(r, v)
    assert np.allclose(D @ D.T, np.eye(3), atol=1e-14) and np.linalg.det(D) == pytest.approx(1.0, abs=1e-14)
    assert np.allclose(D @ r, [0, 0, -np.linalg.norm(r)], atol=1e-14 * np.linalg.norm(r))
    assert (D @ v)[0] > 0  # the velocity has a positive along-track component


def test_omega_ON_matches_the_rate_of_the_frame():
    """d dcm_ON/dt = -skew(omega_ON_O) dcm_ON along an arbitrary smooth path r(t), with v = r', a = r''."""

    def r_of(t):
        return np.array([7e6 * np.cos(1e-3 * t), 6.9e6 * np.sin(1e-3 * t), 3e5 * np.sin(2.1e-3 * t + 0.3)])

    def v_of(t):
        return np.array([-7e3 * np.sin(1e-3 * t), 6.9e3 * np.cos(1e-3 * t), 630.0 * np.cos(2.1e-3 * t + 0.3)])

    def a_of(t):
        return np.array([-7.0 * np.cos(1e-3 * t), -6.9 * np.sin(1e-3 * t), -1.323 * np.sin(2.1e-3 * t + 0.3)])

    for t in (0.0, 500.0, 2000.0):
        h = 1e-2
        Ddot = (dcm_ON_from_rv(r_of(t + h), v_of(t + h)) - dcm_ON_from_rv(r_of(t - h), v_of(t - h))) / (2 * h)
        D = dcm_ON_from_rv(r_of(t), v_of(t))
        w = omega_ON_O(r_of(t), v_of(t), a_of(t))
        assert np.abs(Ddot + skew(w) @ D).max() <= 1e-9 * np.abs(w).max() + 1e-13
        assert abs(w[2]) > 1e-6  # the out-of-plane acceleration does turn the frame about nadir


@SET
@given(vectors(scale=1e7, min_norm=1.0))
def test_spherical_round_trip(r):
    s = spherical_from_cartesian(r)
    assert -np.pi <= s[1] <= np.pi and -np.pi / 2 <= s[2] <= np.pi / 2
    assert np.allclose(cartesian_from_spherical(s), r, atol=1e-8, rtol=1e-14)


def test_spherical_reference_points_and_poles():
    assert np.allclose(spherical_from_cartesian([0.0, 2.0, 0.0]), [2.0, np.pi / 2, 0.0])
    assert np.allclose(spherical_from_cartesian([0.0, 0.0, -3.0]), [3.0, 0.0, -np.pi / 2])
    assert np.allclose(spherical_from_cartesian([1.0, 1.0, np.sqrt(2.0)]), [2.0, np.pi / 4, np.pi / 4])
    assert jacobian_fd_check(spherical_from_cartesian, np.array([1.0, -2.0, 0.5]), h=1e-6) <= 1e-8


def test_ecef_rotation_and_velocity():
    theta = 1.234
    rng = np.random.default_rng(4)
    r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7e3
    assert np.allclose(dcm_EN(theta)[2], [0, 0, 1])
    # a point fixed on the equator at longitude 0 sits at inertial angle theta
    assert np.allclose(ecef_to_eci([R_EARTH, 0, 0], theta), R_EARTH * np.array([np.cos(theta), np.sin(theta), 0]))
    assert np.allclose(ecef_to_eci(eci_to_ecef(r, theta), theta), r, rtol=1e-15, atol=1e-8)
    rE, vE = eci_to_ecef_state(r, v, theta)
    rN, vN = ecef_to_eci_state(rE, vE, theta)
    assert np.allclose(rN, r, atol=1e-8) and np.allclose(vN, v, atol=1e-11)
    # a ground point at rest in E moves at omega x r in N
    rN, vN = ecef_to_eci_state(np.array([R_EARTH, 0, 0]), np.zeros(3), 0.0)
    assert np.allclose(vN, [0, OMEGA_EARTH * R_EARTH, 0])
    # the velocity transformation is the time derivative of the position transformation
    h = 1.0
    dr = (eci_to_ecef(r, theta + OMEGA_EARTH * h) - eci_to_ecef(r, theta - OMEGA_EARTH * h)) / (2 * h)
    assert np.allclose(eci_to_ecef_state(r, np.zeros(3), theta)[1], dr, rtol=1e-8)


def test_earth_angle_models():
    jd = julian_date(2026, 12, 14, 3, 0, 0)
    assert earth_angle(jd) == earth_rotation_angle(jd)
    assert earth_angle(jd, "gmst82") == gmst_iau1982(jd)
    # GMST - ERA is the accumulated precession in right ascension, ~ 4612 arcsec/century * 0.27 century
    d = np.angle(np.exp(1j * (gmst_iau1982(jd) - earth_rotation_angle(jd))))
    assert np.rad2deg(d) == pytest.approx(4612.16 / 3600 * (jd - 2451545.0) / 36525, abs=2e-3)
    with pytest.raises(InputError, match=r"model: expected 'era' or 'gmst82'"):
        earth_angle(jd, "iau2099")


def test_casadi_equals_numpy():
    rng = np.random.default_rng(5)
    r, v, a = rng.normal(size=(3, 3)) * [[7e6], [7e3], [1.0]]
    for fn, args in (
        (dcm_ON_from_rv, [r, v]),
        (quat_ON_from_rv, [r, v]),
        (omega_ON_O, [r, v, a]),
        (spherical_from_cartesian, [r]),
        (eci_to_ecef, [r, np.array(0.7)]),
        (eci_to_ecef_state, [r, v, np.array(0.7)]),
    ):
        ref = fn(*args)
        ref = list(ref) if isinstance(ref, tuple) else [ref]
        for kind in ("SX", "MX"):
            got = casadi_eval(fn, args, kind)
            for g, e in zip(got, ref):
                assert np.allclose(g.reshape(e.shape), e, rtol=1e-14, atol=1e-20)
        batch = fn(*[np.stack([x, x]) for x in args])
        batch = list(batch) if isinstance(batch, tuple) else [batch]
        assert all(b.shape == (2, *e.shape) for b, e in zip(batch, ref))


def test_bad_input_rejected():
    with pytest.raises(InputError, match=r"position and velocity are parallel"):
        dcm_ON_from_rv([7e6, 0, 0], [1e3, 0, 0])
    with pytest.raises(InputError, match=r"r_BN_N: expected a non-zero position"):
        quat_ON_from_rv([0, 0, 0], [1e3, 0, 0])
    with pytest.raises(NonFiniteError, match=r"v_BN_N: contains non-finite"):
        dcm_ON_from_rv([7e6, 0, 0], [0, np.nan, 0])
    with pytest.raises(NonFiniteError, match=r"theta: contains non-finite"):
        eci_to_ecef([1.0, 0, 0], np.inf)


def test_codegen_round_trip_of_the_orbital_quaternion_and_earth_angle():
    import casadi as ca

    from emcraft.symbolic import round_trip

    r, v, jd = ca.SX.sym("r_BN_N", 3), ca.SX.sym("v_BN_N", 3), ca.SX.sym("jd_ut1")
    f = ca.Function("q_ON", [r, v, jd], [quat_ON_from_rv(r, v), eci_to_ecef(r, earth_rotation_angle(jd))])
    assert round_trip(f, n_samples=20) <= 1e-14
