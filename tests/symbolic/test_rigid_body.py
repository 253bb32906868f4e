"""Rigid-body models: inertia checks, Jacobians vs finite differences, invariants, gravity gradient."""

import casadi as ca
import numpy as np
import pytest

from emcraft.sim import integrate
from emcraft.symbolic import InertiaError, ModelError, gravity_gradient_torque
from emcraft.symbolic.rigid_body import (
    angular_momentum_N,
    gravity_gradient_coefficients,
    gravity_gradient_stability,
    inertia_params,
    orbital_attitude_model,
    rigid_body_model,
    validate_inertia,
)


def test_inertia_validation():
    with pytest.raises(InertiaError, match="triangle inequality"):
        validate_inertia(np.diag([1.0, 1.0, 3.0]))
    with pytest.raises(InertiaError, match="not symmetric"):
        validate_inertia([[1.0, 0.1, 0], [0, 1.0, 0], [0, 0, 1.0]])
    with pytest.raises(InertiaError, match="not positive definite"):
        validate_inertia(np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(InertiaError, match=r"expected a \(3, 3\)"):
        validate_inertia(np.ones(4))
    with pytest.raises(ValueError, match="non-finite"):
        validate_inertia(np.diag([1.0, np.nan, 1.0]))
    with pytest.raises(InertiaError):
        rigid_body_model(np.diag([1.0, 1.0, 3.0]))
    J = validate_inertia([10.0, 12.0, 15.0])
    np.testing.assert_array_equal(J, np.diag([10.0, 12.0, 15.0]))


def test_wheel_axes_checked():
    with pytest.raises(ModelError, match="unit vectors"):
        rigid_body_model(n_wheels=3, wheel_axes=2 * np.eye(3))
    with pytest.raises(ModelError, match=r"shape \(3, 4\)"):
        rigid_body_model(n_wheels=4, wheel_axes=np.eye(3))


def test_jacobian_vs_central_differences():
    """docs/DESIGN.md test kind 3: CasADi's exact Jacobian against central finite differences."""
    J = np.array([[120.0, 3.0, -2.0], [3.0, 180.0, 1.0], [-2.0, 1.0, 250.0]])
    m = rigid_body_model(J, n_wheels=4)
    rng = np.random.default_rng(3)
    q = rng.standard_normal(4)
    x = np.r_[q / np.linalg.norm(q), rng.standard_normal(3) * 0.1, rng.standard_normal(4)]
    u = rng.standard_normal(7) * 0.01
    s = m.symbolic()
    jac = ca.Function("jx", [s["x"], s["u"], s["p"]], [ca.jacobian(s["rhs"], s["x"]), ca.jacobian(s["rhs"], s["u"])])
    A, B = (np.asarray(v) for v in jac(x, u, m.p()))
    f = lambda xx, uu: np.asarray(m.f(0.0, xx, uu, np.zeros(3), m.p())).ravel()  # noqa: E731
    h = 1e-6
    A_fd = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(m.nx)])
    B_fd = np.column_stack([(f(x, u + h * e) - f(x, u - h * e)) / (2 * h) for e in np.eye(m.nu)])
    np.testing.assert_allclose(A, A_fd, atol=1e-8)  # 1/s
    np.testing.assert_allclose(B, B_fd, atol=1e-8)


def test_wheels_conserve_total_momentum():
    """Wheel motor torques are internal: the inertial total angular momentum stays constant."""
    J = np.diag([100.0, 200.0, 300.0])
    m = rigid_body_model(J, n_wheels=4)
    t = np.linspace(0.0, 200.0, 2001)
    x0 = np.r_[1.0, 0, 0, 0, 0.01, -0.02, 0.03, 0.5, -0.2, 0.1, 0.0]
    u = np.zeros((t.size - 1, 7))
    u[:, 3:] = 0.01 * np.sin(0.05 * t[:-1])[:, None] * np.array([1.0, -1.0, 0.5, 0.2])
    tr = integrate(m, t, x0, u=u, method="rk4", substeps=2)
    from emcraft.symbolic.rigid_body import _wheel_axes

    A = _wheel_axes(4, None)
    H = angular_momentum_N(tr.x[:, :4], tr.x[:, 4:7], J, tr.x[:, 7:] @ A.T)
    assert np.max(np.linalg.norm(H - H[0], axis=1)) < 1e-9 * np.linalg.norm(H[0])  # N m s


def test_gravity_gradient_torque_values():
    J = np.diag([100.0, 200.0, 300.0])
    r = 7.0e6
    mu = 3.986004418e14
    # principal axis along the radius: no torque
    np.testing.assert_allclose(gravity_gradient_torque(np.array([r, 0, 0]), J), 0.0, atol=1e-18)
    # small tilt th about z of the radius in body axes: tau_z = 3 mu / r^3 (J_yy - J_xx) sin th cos th
    th = 0.01
    tau = gravity_gradient_torque(r * np.array([np.cos(th), np.sin(th), 0.0]), J)
    expect = 3 * mu / r**3 * (200.0 - 100.0) * np.sin(th) * np.cos(th)
    np.testing.assert_allclose(tau, [0.0, 0.0, expect], rtol=1e-12, atol=1e-20)
    # batch form equals single form
    rs = np.stack([r * np.array([1.0, 0.1, 0.2]), r * np.array([0.3, 1.0, -0.2])])
    batch = gravity_gradient_torque(rs, J)
    np.testing.assert_allclose(batch[1], gravity_gradient_torque(rs[1], J), rtol=1e-15)


def test_orbital_equilibrium_and_stability_conditions():
    n = 1.1e-3
    J = np.diag([200.0, 300.0, 100.0])  # Lagrange region: J_pitch > J_roll > J_yaw
    m = orbital_attitude_model(J, orbit_rate=n)
    f0 = np.asarray(m.f(0.0, [1, 0, 0, 0, 0, 0, 0], np.zeros(3), np.zeros(3), m.p())).ravel()
    np.testing.assert_allclose(f0, 0.0, atol=1e-18)
    st = gravity_gradient_stability(*gravity_gradient_coefficients(J))
    assert st["pitch"] and st["roll_yaw"] and st["lagrange"] and not st["debra_delp"]
    assert inertia_params(J)["J_B_yy"] == 300.0
    with pytest.raises(ModelError, match="orbit_rate"):
        orbital_attitude_model(J, orbit_rate=-1.0)
