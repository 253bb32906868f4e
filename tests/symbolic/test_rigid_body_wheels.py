"""Rigid body with reaction wheels against an independent multibody propagation.

The reference is written here from first principles, in other variables than the library's: hub
attitude ``q``, hub rate ``w`` and wheel speeds relative to the hub ``Omega``; the total angular momentum
about the centre of mass is ``H = J_total w + sum J_s Omega_k a_k`` (``J_total`` the whole spacecraft's
inertia, rotors included), ``dH/dt + w x H = tau`` in body axes, and each symmetric rotor obeys
``J_s (dOmega_k/dt + a_k . dw/dt) = tau_m,k``. The two equations form one mass-matrix system solved for
``(dw/dt, dOmega/dt)`` and integrated with scipy DOP853 at rtol 1e-13.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from emcraft.sim import integrate
from emcraft.symbolic import InertiaError, ModelError
from emcraft.symbolic.attitude import dcm_from_quat
from emcraft.symbolic.rigid_body import rigid_body_model, rigid_body_with_wheels, wheel_momentum
from emcraft.symbolic.wheels import pyramid_axes

J_TOTAL = np.array([[120.0, 3.0, -2.0], [3.0, 180.0, 1.5], [-2.0, 1.5, 210.0]])
JS = np.array([0.05, 0.06, 0.05, 0.07])
A = pyramid_axes(4)


def _multibody(t, x0_q, w0, Om0, tau_m):
    M = np.block([[J_TOTAL, A * JS], [(A * JS).T, np.diag(JS)]])

    def rhs(_t, s):
        q, w, Om = s[:4], s[4:7], s[7:]
        H = J_TOTAL @ w + A @ (JS * Om)
        acc = np.linalg.solve(M, np.r_[-np.cross(w, H), tau_m])
        q0, q1, q2, q3 = q
        Xi = np.array([[-q1, -q2, -q3], [q0, -q3, q2], [q3, q0, -q1], [-q2, q1, q0]])
        return np.r_[0.5 * Xi @ w, acc]

    sol = solve_ivp(rhs, (t[0], t[-1]), np.r_[x0_q, w0, Om0], "DOP853", t, rtol=1e-13, atol=1e-15)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("tau_m", [np.zeros(4), np.array([2e-3, -1e-3, 5e-4, -1.5e-3])])
def test_wheels_match_multibody_reference(tau_m):
    m = rigid_body_with_wheels(J_TOTAL, JS, A)
    q0 = np.array([0.9, 0.1, -0.3, 0.2])
    q0 /= np.linalg.norm(q0)
    w0 = np.array([0.01, -0.02, 0.015])
    Om0 = np.array([100.0, -150.0, 80.0, 200.0])  # rad/s relative to the body
    t = np.linspace(0.0, 600.0, 121)
    ref = _multibody(t, q0, w0, Om0, tau_m)
    x0 = np.r_[q0, w0, wheel_momentum(Om0, w0, JS, A)]
    tr = integrate(m, t, x0, u=np.r_[np.zeros(3), tau_m])
    ang = 2 * np.max(np.linalg.norm(tr.x[:, :4] - ref[:, :4], axis=1))
    assert ang <= 1e-9  # rad after 600 s
    np.testing.assert_allclose(tr.x[:, 4:7], ref[:, 4:7], atol=1e-12)  # rad/s
    speeds = np.column_stack([tr.output(f"Omega_w_{k + 1}") for k in range(4)])
    np.testing.assert_allclose(speeds, ref[:, 7:], atol=1e-9)  # rad/s


def test_whole_inertia_and_relative_momentum_is_the_documented_mistake():
    """Reading J_B as the whole inertia and h_w as the relative momentum (the former docstring) is off by
    more than the solver error: the reduced inertia and absolute momenta are what the equations need."""
    q0, w0, Om0 = np.array([1.0, 0, 0, 0]), np.array([0.01, -0.02, 0.015]), np.array([100.0, -150.0, 80.0, 200.0])
    t = np.linspace(0.0, 600.0, 61)
    ref = _multibody(t, q0, w0, Om0, np.zeros(4))
    wrong = rigid_body_model(J_TOTAL, n_wheels=4, wheel_axes=A)
    tr = integrate(wrong, t, np.r_[q0, w0, JS * Om0])
    assert 2 * np.max(np.linalg.norm(tr.x[:, :4] - ref[:, :4], axis=1)) > 1e-5


def test_conservation_without_motor_torque():
    m = rigid_body_with_wheels(J_TOTAL, JS, A)
    J_B = J_TOTAL - (A * JS) @ A.T
    q0, w0 = np.array([1.0, 0, 0, 0]), np.array([0.03, -0.01, 0.02])
    x0 = np.r_[q0, w0, wheel_momentum(np.array([50.0, 0.0, -70.0, 20.0]), w0, JS, A)]
    tr = integrate(m, np.linspace(0, 3000.0, 301), x0)
    q, w, h = tr.x[:, :4], tr.x[:, 4:7], tr.x[:, 7:]
    H_B = w @ J_B.T + h @ A.T
    H_N = np.einsum("nji,nj->ni", dcm_from_quat(q), H_B)
    np.testing.assert_allclose(H_N, H_N[0] + 0 * H_N, atol=1e-11 * np.linalg.norm(H_N[0]) + 1e-13)
    # kinetic energy of hub + rotors: 1/2 w^T J_B w + sum h^2 / (2 J_s)
    E = 0.5 * np.einsum("ni,ij,nj->n", w, J_B, w) + 0.5 * np.sum(h**2 / JS, axis=1)
    assert np.max(np.abs(E - E[0])) <= 1e-11 * E[0]
    np.testing.assert_allclose(h, h[0] + 0 * h, atol=1e-15)  # no motor torque: constant absolute momenta


def test_constructor_checks():
    with pytest.raises(InertiaError, match="J_total"):
        rigid_body_with_wheels(np.diag([1.0, 1.0, 3.0]), 0.01, n_wheels=3)
    with pytest.raises(ModelError, match="wheel_inertia"):
        rigid_body_with_wheels(J_TOTAL, [-0.01, 0.01, 0.01], n_wheels=3)
    with pytest.raises(InertiaError, match="J_total - sum J_s a a"):
        rigid_body_with_wheels(np.diag([1.0, 1.0, 1.0]), 1.5, n_wheels=3)
    m = rigid_body_with_wheels(J_TOTAL, 0.05, n_wheels=3)
    assert m.params[-3:] == ("J_s_1", "J_s_2", "J_s_3")
    assert m.outputs[-3:] == ("Omega_w_1", "Omega_w_2", "Omega_w_3")
