"""Flexible appendage and sloshing modes coupled with the rigid body (Sec 4.7)."""

import numpy as np
import pytest

from emcraft.design.linearize import linearize
from emcraft.sim.integrate import integrate
from emcraft.symbolic import InertiaError, InputError, ShapeError
from emcraft.symbolic.flexible import (
    FlexMode,
    appendage_model,
    hub_inertia,
    hybrid_energy_momentum,
    pendulum_slosh_frequency,
    rigid_flexible_model,
    slosh_mode,
)

J = np.diag([100.0, 200.0, 300.0])
MODES = [
    FlexMode.from_frequency("panel1", 0.5, 0.0, [0.0, 3.0, 1.0]),
    slosh_mode("slosh1", 20.0, [0.5, 0.0, 0.0], [0.0, 0.0, 1.0], 1.2, 0.0),
]


def test_energy_and_inertial_momentum_are_conserved():
    m = rigid_flexible_model(J, MODES)
    assert m.states[:7] == ("q_BN_0", "q_BN_1", "q_BN_2", "q_BN_3", "omega_BN_B_x", "omega_BN_B_y", "omega_BN_B_z")
    assert m.inputs == ("tau_B_x", "tau_B_y", "tau_B_z", "a_B_x", "a_B_y", "a_B_z")
    x0 = np.zeros(m.nx)
    x0[0] = 1.0
    x0[4:7] = [0.01, -0.02, 0.03]
    x0[7], x0[10] = 0.1, 0.05
    tr = integrate(m, np.linspace(0.0, 200.0, 401), x0, u=np.zeros(m.nu), rtol=1e-11, atol=1e-13)
    E, H = hybrid_energy_momentum(tr.x, J, MODES)
    assert np.ptp(E) / E[0] < 1e-7
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-8
    # energy really flows between hub and modes (the test is not vacuous)
    assert np.ptp(tr.x[:, 7]) > 0.05


def test_free_free_frequency_through_linearize():
    # one axis: J wdd + l etadd = 0, etadd + om^2 eta + l wdd = 0  ->  om_ff = om sqrt(J / (J - l^2))
    Jz, l, om = 100.0, 4.0, 2.0
    m = rigid_flexible_model(np.diag([Jz, Jz, Jz]), [FlexMode("p", om, 0.0, [0.0, 0.0, l])])
    x0 = np.zeros(m.nx)
    x0[0] = 1.0
    lin = linearize(m, x0, np.zeros(m.nu))
    freq = np.max(np.abs(np.linalg.eigvals(lin.A).imag))
    assert abs(freq - om * np.sqrt(Jz / (Jz - l**2))) < 1e-9  # rad/s
    # the damped mode decays: eigenvalue real part -zeta om_ff-ish < 0
    md = rigid_flexible_model(np.diag([Jz, Jz, Jz]), [FlexMode("p", om, 0.05, [0.0, 0.0, l])])
    assert np.max(linearize(md, x0, np.zeros(md.nu)).A.shape) == md.nx
    ev = np.linalg.eigvals(linearize(md, x0, np.zeros(md.nu)).A)
    assert np.min(ev.real) < -0.05 * om * 0.9


def test_appendage_model_static_deflection_and_slosh_lag():
    mode = FlexMode("p", 2.0, 0.7, [0.0, 0.0, 4.0])
    app = appendage_model([mode])
    assert app.outputs[:3] == ("tau_flex_B_x", "tau_flex_B_y", "tau_flex_B_z")
    wd = np.array([0.0, 0.0, 1e-3])  # rad/s^2, constant hub angular acceleration
    tr = integrate(app, np.linspace(0, 40.0, 201), np.zeros(app.nx), u=np.concatenate([wd, np.zeros(3)]))
    assert abs(tr.x[-1, 0] - (-4.0 * 1e-3 / 4.0)) < 1e-8  # eta_ss = -l wdot / om^2
    # steady state: no modal acceleration, no reaction torque
    assert np.max(np.abs(tr.y[-1, :3])) < 1e-9
    # sloshing mass lags a constant acceleration: s = eta / sqrt(m) -> -a / om^2
    sm = slosh_mode("s", 16.0, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.8, 0.7)
    np.testing.assert_allclose(sm.P_B, [4.0, 0.0, 0.0])
    tr = integrate(appendage_model([sm]), np.linspace(0, 60.0, 301), np.zeros(2), u=[0, 0, 0, 0.02, 0, 0])
    assert abs(tr.x[-1, 0] / 4.0 - (-0.02 / 0.8**2)) < 1e-7  # m
    assert abs(pendulum_slosh_frequency(0.1, 0.4) - 0.5) < 1e-15


def test_bad_input_is_typed():
    with pytest.raises(InertiaError, match="J - L\\^T L has eigenvalues"):
        hub_inertia(J, [FlexMode("p", 1.0, 0.0, [11.0, 0.0, 0.0])])
    with pytest.raises(InertiaError, match="triangle inequality"):
        rigid_flexible_model(np.diag([1.0, 1.0, 3.0]), MODES)
    with pytest.raises(InputError, match="omega_n: mode 'p' needs a natural frequency > 0"):
        FlexMode("p", 0.0, 0.0, [0, 0, 1.0])
    with pytest.raises(InputError, match="zeta: mode 'p' needs a damping ratio >= 0"):
        FlexMode("p", 1.0, -0.1, [0, 0, 1.0])
    with pytest.raises(ShapeError, match="L_B: expected shape \\(3,\\)"):
        FlexMode("p", 1.0, 0.0, [0, 1.0])
    with pytest.raises(InputError, match="modes: repeated mode names"):
        appendage_model([FlexMode("p", 1.0, 0.0), FlexMode("p", 2.0, 0.0)])
    with pytest.raises(InputError, match="mass: expected a sloshing mass > 0"):
        slosh_mode("s", 0.0, [0, 0, 0], [1, 0, 0], 1.0)
    with pytest.raises(InputError, match="no acceleration, no pendulum"):
        pendulum_slosh_frequency(0.0, 1.0)


def test_appendage_composes_with_connect():
    # a prescribed single-axis hub (angle, rate; commanded angular acceleration with feedthrough output)
    import casadi as ca

    from emcraft.symbolic import Model, connect, symbols

    x = symbols("hub_theta hub_rate")
    u = symbols("alpha_cmd")
    hub = Model.build(
        "hub",
        x=x,
        u=u,
        rhs=ca.vertcat(x[1], u[0]),
        y=ca.vertcat(0 * u[0], 0 * u[0], u[0]),
        outputs=["hub_wdot_x", "hub_wdot_y", "hub_wdot_z"],
    )
    app = appendage_model([FlexMode("p", 2.0, 0.0, [0.0, 0.0, 4.0])])
    wiring = {"omegadot_BN_B_x": "hub_wdot_x", "omegadot_BN_B_y": "hub_wdot_y", "omegadot_BN_B_z": "hub_wdot_z"}
    sys = connect([hub, app], wiring, name="hub_app")
    assert sys.inputs == ("alpha_cmd", "a_B_x", "a_B_y", "a_B_z")
    # impulse-like start: a constant angular acceleration excites the undamped mode around -l a / om^2
    tr = integrate(sys, np.linspace(0.0, 10.0, 1001), np.zeros(sys.nx), u=[1e-3, 0.0, 0.0, 0.0])
    eta = tr.state("p_eta")
    assert abs(eta.min() - 2 * (-4.0 * 1e-3 / 4.0)) < 1e-6 and abs(eta.max()) < 1e-9


def test_rigid_flexible_dynamics_generated_c_round_trip():
    from emcraft.symbolic.codegen import round_trip

    m = rigid_flexible_model(J, MODES)
    assert round_trip(m.f) < 1e-12
