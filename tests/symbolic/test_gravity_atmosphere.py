"""Zonal gravity and the exponential atmosphere (Canuto et al. 2018, Sec 4.2, 4.5; Vallado 2013)."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import InputError, NonFiniteError
from emcraft.symbolic.atmosphere import (
    altitude,
    density,
    density_exponential,
    drag_acceleration,
    exponential_table,
    msis_available,
)
from emcraft.symbolic.constants import J2_EARTH, MU_EARTH, R_EARTH
from emcraft.symbolic.gravity import gravity_acceleration, gravity_potential, zonal_acceleration


def test_j2_closed_form():
    r = np.array([4.1e6, -3.3e6, 4.4e6])
    x, y, z = r
    rn = np.linalg.norm(r)
    k = -1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / rn**5
    s2 = (z / rn) ** 2
    ref = k * np.array([x * (1 - 5 * s2), y * (1 - 5 * s2), z * (3 - 5 * s2)])  # Vallado (2013) eq. 8-30
    assert np.allclose(zonal_acceleration(r, 2), ref, rtol=1e-13, atol=0)


def test_acceleration_is_gradient_of_potential_and_regular_at_pole():
    X = ca.SX.sym("r", 3)
    g = ca.Function("g", [X], [ca.gradient(gravity_potential(X), X)])
    pts = np.array([[7e6, 1e5, -2e6], [0.0, 0.0, 6.9e6], [1e6, -6.5e6, 1.5e6]])
    for p in pts:
        assert np.allclose(np.asarray(g(p)).ravel(), gravity_acceleration(p), rtol=1e-12, atol=1e-15)
    a_pole = zonal_acceleration(np.array([0.0, 0.0, 7e6]))
    assert np.all(np.isfinite(a_pole)) and abs(a_pole[0]) < 1e-20
    # batch == single, degree 1 is the point mass
    assert np.allclose(gravity_acceleration(pts)[1], gravity_acceleration(pts[1]))
    assert np.allclose(gravity_acceleration(pts[0], 1), -MU_EARTH * pts[0] / np.linalg.norm(pts[0]) ** 3)
    with pytest.raises(InputError, match="degree"):
        zonal_acceleration(pts[0], 9)
    with pytest.raises(NonFiniteError):
        gravity_acceleration(np.array([np.nan, 0, 0]))


def test_density_table_values():
    tab = exponential_table()
    assert tab.shape == (28, 3)
    # docs/REFERENCE.md rows (Vallado 2013, Table 8-4): h0 [km], rho0 [kg/m^3], H [km]
    rows = [
        (200, 2.789e-10, 37.105),
        (250, 7.248e-11, 45.546),
        (300, 2.418e-11, 53.628),
        (350, 9.518e-12, 53.298),
        (400, 3.725e-12, 58.515),
        (450, 1.585e-12, 60.828),
        (500, 6.967e-13, 63.822),
    ]
    for h0, rho0, H in rows:
        assert density_exponential(h0 * 1e3) == pytest.approx(rho0, rel=1e-12)
        assert density_exponential(h0 * 1e3 + 10e3) == pytest.approx(rho0 * np.exp(-10 / H), rel=1e-12)
    assert density_exponential(0.0) == pytest.approx(1.225)
    assert density_exponential(1500e3) == pytest.approx(3.019e-15 * np.exp(-500 / 268.0), rel=1e-12)
    # continuity at the boundaries to the table's digits
    for h0 in tab[1:, 0]:
        lo, hi = density_exponential(h0 - 1e-6), density_exponential(h0)
        assert abs(lo / hi - 1) < 0.03
    with pytest.raises(InputError, match="below the exponential-atmosphere table"):
        density_exponential(-100.0)
    with pytest.raises(InputError, match="model"):
        density(300e3, model="jacchia")
    # CasADi path equals the numeric one and differentiates
    h = ca.SX.sym("h")
    f = ca.Function("rho", [h], [density_exponential(h), ca.jacobian(density_exponential(h), h)])
    rho, drho = f(255e3)
    assert float(rho) == pytest.approx(density_exponential(255e3), rel=1e-14)
    assert float(drho) == pytest.approx(-density_exponential(255e3) / 45.546e3, rel=1e-12)


@pytest.mark.skipif(not msis_available(), reason="pymsis not installed")
def test_msis_same_interface_and_order_of_magnitude():
    rho = density(255e3, model="msis", lat_rad=0.3, lon_rad=0.2, epoch="2020-03-01T00:00", f107=150, f107a=150, ap=4)
    ref = density_exponential(255e3)
    assert 0.2 < rho / ref < 5.0  # same order as the CIRA-72 based table at moderate activity
    rho_lo = density(255e3, model="msis", lat_rad=0.3, lon_rad=0.2, epoch="2020-03-01T00:00", f107=70, f107a=70)
    assert rho_lo < rho  # lower solar flux, thinner thermosphere
    with pytest.raises(InputError, match="missing"):
        density(255e3, model="msis")


def test_drag_goce_like():
    r = np.array([R_EARTH + 255e3, 0.0, 0.0])
    vc = np.sqrt(MU_EARTH / r[0])
    v = np.array([0.0, vc, 0.0])
    a = drag_acceleration(r, v)  # Cd 2.2, A 1.1 m^2, m 1050 kg
    v_rel = vc - 7.292115e-5 * r[0]
    ref = 0.5 * density_exponential(255e3) * 2.2 * 1.1 / 1050 * v_rel**2
    assert a[1] == pytest.approx(-ref, rel=1e-12)
    assert 1e-3 < -a[1] * 1050 < 1e-2  # a few mN (docs/REFERENCE.md)
    assert altitude(np.array([0, 0, 6356752.3 + 255e3])) == pytest.approx(255e3, abs=100)


def test_orbit_model_jacobian_and_codegen_round_trip():
    from emcraft.symbolic import compile_function
    from emcraft.symbolic.orbits import orbit_model

    m = orbit_model(6, drag=True)
    s = m.symbolic()
    Jf = ca.Function("Jf", [s["x"], s["t"], s["u"], s["w"], s["p"]], [ca.jacobian(s["rhs"], s["x"])])
    x0 = np.array([R_EARTH + 255e3, 1.2e3, -3e3, 10.0, 900.0, 7700.0])
    pv = m.p()
    A = np.asarray(Jf(x0, 0, np.zeros(3), np.zeros(3), pv))
    h = np.r_[np.full(3, 1.0), np.full(3, 1e-3)]
    fd = np.empty((6, 6))
    for k in range(6):
        dx = np.zeros(6)
        dx[k] = h[k]
        fp = np.asarray(m.f(0, x0 + dx, np.zeros(3), np.zeros(3), pv)).ravel()
        fm = np.asarray(m.f(0, x0 - dx, np.zeros(3), np.zeros(3), pv)).ravel()
        fd[:, k] = (fp - fm) / (2 * h[k])
    assert np.allclose(A, fd, rtol=1e-6, atol=1e-12)
    # generated C (gcc -Wall -Werror) equals the VM at realistic states across the table rows
    fc = compile_function(m.f).function
    for alt in (180e3, 255e3, 420e3, 999e3, 1200e3):
        x = np.r_[R_EARTH + alt, 1e3, 2e3, 0.0, 7.0e3, 2.0e3]
        ref = np.asarray(m.f(0, x, [1e-6, 0, 0], [0, 0, 1e-7], pv)).ravel()
        got = np.asarray(fc(0, x, [1e-6, 0, 0], [0, 0, 1e-7], pv)).ravel()
        assert np.max(np.abs(got - ref) / (np.abs(ref) + 1e-30)) < 1e-13


def test_gravity_gradient_torque_any_attitude():
    from emcraft.symbolic import QuaternionError
    from emcraft.symbolic.attitude import dcm_from_quat
    from emcraft.symbolic.gravity import gravity_gradient_torque, gravity_gradient_torque_attitude

    J = np.array([[173.8, 20.1, -1.8], [20.1, 2823.9, -1.1], [-1.8, -1.1, 2796.6]])  # GOCE-like
    r_N = np.array([1.2e6, -6.4e6, 1.9e6])
    rng = np.random.default_rng(3)
    q = rng.standard_normal((5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    tau = gravity_gradient_torque_attitude(q, r_N, J)
    for k in range(5):
        r_B = dcm_from_quat(q[k]) @ r_N
        ref = 3 * MU_EARTH / np.linalg.norm(r_B) ** 5 * np.cross(r_B, J @ r_B)
        assert np.allclose(tau[k], ref, rtol=1e-12, atol=1e-18)
        assert np.allclose(tau[k], gravity_gradient_torque(r_B, J), rtol=1e-12, atol=1e-18)
    with pytest.raises(QuaternionError):
        gravity_gradient_torque_attitude(np.array([1.0, 0.1, 0, 0]), r_N, J)
