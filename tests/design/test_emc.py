"""Embedded model builder, (Q, P) rejection, predictor/law/reference steps and the assembled Controller."""

import casadi as ca
import numpy as np
import pytest

from emcraft.design.emc import (
    assemble_controller,
    design_control_law,
    design_predictor,
    design_reference_generator,
    embedded_model,
    integrator_chain,
    nominal_plant,
    oscillator,
    solve_disturbance_rejection,
)
from emcraft.design.sensitivity import closed_loop
from emcraft.symbolic import Controller, DesignError, Model, round_trip, symbols

from ._emc_cases import normalized_chain_em, rigid_axis

T = 0.1


def _design(J=100.0):
    em = embedded_model(
        rigid_axis(J),
        T,
        disturbances=[integrator_chain("d", 1, T)],
        into={"tau_d": "d"},
        noise=["theta", "omega", "d_0"],
    )
    pr = design_predictor(em, f=[0.02, 0.04, 0.08])
    law = design_control_law(em, f=[0.1, 0.2])
    rg = design_reference_generator(em, f=[0.03, 0.05])
    return em, pr, law, rg


def test_embedded_model_matrices():
    J = 100.0
    em, *_ = _design(J)
    assert em.controllable_states == ("theta", "omega") and em.disturbance_states == ("d_0",)
    # ZOH of the double integrator; the torque disturbance enters like the command: Hc = Bc
    assert np.allclose(em.Ac, [[1, T], [0, 1]])
    assert np.allclose(em.Bc, [[T**2 / (2 * J)], [T / J]])
    assert np.allclose(em.Hc, em.Bc) and np.allclose(em.Ad, [[1.0]])
    assert np.allclose(em.G, np.eye(3)) and np.allclose(em.C, [[1, 0, 0]])
    assert em.model.kind == "discrete" and em.model.disturbances == ("w_theta", "w_omega", "w_d_0")
    assert set(em.matrices()) >= {"Ac", "Bc", "Hc", "Ad", "Gc", "Gd", "Cc", "Cd"}


def test_oscillator_and_output_disturbance():
    em = embedded_model(
        rigid_axis(),
        T,
        disturbances=[integrator_chain("d", 1, T), oscillator("h", 0.01, T)],
        into={"tau_d": "d", "theta_meas": "h"},
        noise=["omega", "d_0", "h_c", "h_s"],
    )
    ev = np.linalg.eigvals(em.Ad)
    assert np.allclose(np.abs(ev), 1.0, atol=1e-12)
    assert np.allclose(em.Cd, [[0, 1, 0]])
    with pytest.raises(DesignError, match="is not an input, disturbance or output"):
        embedded_model(rigid_axis(), T, disturbances=[integrator_chain("d", 1, T)], into={"nope": "d"})


def test_unobservable_embedded_model_rejected():
    """A constant sensor bias cannot be told apart from a constant attitude offset; two constant
    disturbances entering the same channel cannot be told apart either."""
    with pytest.raises(DesignError, match=r"not observable.*weakest direction \[b_0: .*theta"):
        embedded_model(
            rigid_axis(),
            T,
            disturbances=[integrator_chain("b", 1, T)],
            into={"theta_meas": "b"},
            noise=["omega", "b_0"],
        )
    with pytest.raises(DesignError, match=r"not observable.*weakest direction"):
        embedded_model(
            rigid_axis(),
            T,
            disturbances=[integrator_chain("d", 1, T), integrator_chain("e", 1, T)],
            into={"tau_d": "d", "tau": "e"},
            noise=["omega", "d_0", "e_0"],
        )


def test_disturbance_rejection_with_and_without_solution():
    Ac = np.array([[1.0, 1.0], [0.0, 1.0]])
    Bc = np.array([[0.0], [1.0]])
    Ad = np.array([[1.0, 1.0], [0.0, 1.0]])
    # disturbance enters like the command: Q = 0, P = [1, 0]
    sol = solve_disturbance_rejection(Ac, Bc, np.array([[0.0, 0.0], [1.0, 0.0]]), Ad, [[1.0, 0.0]], [[0.0, 0.0]])
    assert np.allclose(sol.Q, 0) and np.allclose(sol.P, [[1.0, 0.0]]) and sol.unique
    # disturbance on the kinematic row: solvable by a state shift, Q = [[0, 0], [1, 0]], P = [[0, 1]]
    sol = solve_disturbance_rejection(Ac, Bc, np.array([[1.0, 0.0], [0.0, 0.0]]), Ad, [[1.0, 0.0]], [[0.0, 0.0]])
    assert np.allclose(sol.Q, [[0, 0], [1, 0]]) and np.allclose(sol.P, [[0, 1]])
    Hc, Cd = np.array([[1.0, 0.0], [0.0, 0.0]]), np.zeros((1, 2))
    assert np.abs(Hc + sol.Q @ Ad - Ac @ sol.Q - Bc @ sol.P).max() < 1e-12
    assert np.abs(Cd - np.array([[1.0, 0.0]]) @ sol.Q).max() < 1e-12
    # two controlled outputs (theta and omega), one command: no solution
    with pytest.raises(DesignError, match="no solution"):
        solve_disturbance_rejection(Ac, Bc, np.array([[1.0, 0.0], [0.0, 0.0]]), Ad, np.eye(2), np.zeros((2, 2)))


def test_control_law_and_oscillating_disturbance_rejection():
    em = embedded_model(
        rigid_axis(),
        T,
        disturbances=[oscillator("h", 0.01, T)],
        into={"tau_d": "h"},
        noise=["theta", "omega", "h_c", "h_s"],
    )
    law = design_control_law(em, f=[0.1, 0.2])
    assert np.allclose(law.Q, 0, atol=1e-12) and np.allclose(law.P, [[1.0, 0.0]])
    ev = np.linalg.eigvals(em.Ac - em.Bc @ law.K)
    assert np.allclose(np.sort(ev.real), np.sort(1 - 2 * np.pi * np.array([0.1, 0.2]) * T), atol=1e-9)


def test_assembled_controller_regulates_true_plant_and_rejects_step_disturbance():
    """Closed loop of the Controller with the exact ZOH plant: a constant torque disturbance is rejected
    (zero steady-state attitude error) and the reference step is tracked."""
    em, pr, law, rg = _design()
    c = assemble_controller(pr, law, rg)
    assert isinstance(c, Controller) and c.delay_steps == 1
    assert c.measurements == ("theta_meas",) and c.references == ("theta_meas_target",) and c.commands == ("tau",)
    cl = closed_loop(c, nominal_plant(em))
    assert np.max(np.abs(cl.eigenvalues())) < 1
    # time simulation by hand: plant xp, command applied with one-step delay
    plant = nominal_plant(em)
    z, xp, ua = c.z0.copy(), np.zeros(2), 0.0
    d, target = 0.05, 0.01  # N m, rad
    log = []
    for i in range(1500):
        y = float(plant.output(0, xp, ua, d, []))
        zn, u, out = c.step(i * T, z, y, target)
        xp = np.asarray(plant.dynamics(0, xp, ua, d, [])).ravel()
        z, ua = np.asarray(zn).ravel(), float(u)
        log.append((y, float(out[0]), float(z[2])))
    y, yhat, dhat = np.array(log).T
    assert abs(y[-1] - target) < 1e-6
    assert abs(dhat[-1] - d) < 1e-6  # the disturbance estimate converges to the true torque
    assert abs(y[-1] - yhat[-1]) < 1e-9


def test_step_functions_named_and_codegen():
    em, pr, law, rg = _design()
    assert pr.step.name_in() == ["t", "x_hat", "xn", "u", "y_meas"]
    assert pr.step.name_out() == ["x_hat_next", "xn_next", "y_hat", "e_m", "w_bar"]
    assert law.step.name_in() == ["x_hat", "x_ref", "u_ref"] and rg.step.name_out()[:2] == ["x_ref_next", "u_ref"]
    c = assemble_controller(pr, law, rg)
    assert round_trip(c.step) < 1e-12


def test_external_reference_and_regulator_forms():
    em, pr, law, _ = _design()
    ce = assemble_controller(pr, law, "external")
    assert ce.references == ("theta_ref", "omega_ref", "tau_ref")
    cr = assemble_controller(pr, law, None)
    assert cr.references == ()
    with pytest.raises(DesignError, match="reference"):
        assemble_controller(pr, law, "nonsense")


def test_dynamic_estimator_controller_runs():
    em = normalized_chain_em()
    pr = design_predictor(em, [0.01, 0.02, 0.03, 0.05, 0.08], An=[[1.0]], N=[[0.0], [0.0], [0.0], [1.0]])
    law = design_control_law(em, [0.1, 0.2])
    c = assemble_controller(pr, law)
    assert "xn_0" in c.states
    cl = closed_loop(c, nominal_plant(em))
    ev = np.abs(cl.eigenvalues())
    assert ev.max() < 1


def test_nonlinear_embedded_model_rk4():
    """A nonlinear controllable model (quadratic drag) is discretised with RK4 and linearised at zero."""
    x, u = symbols("theta omega"), symbols("tau")
    m = Model.build(
        "nl", x=x, u=u, rhs=ca.vertcat(x[1], u[0] / 10 - 0.1 * x[1] * ca.fabs(x[1])), y=x[0], outputs=["th"]
    )
    with pytest.raises(DesignError, match="zoh"):
        embedded_model(m, T, noise=["theta", "omega"])
    em = embedded_model(m, T, noise=["theta", "omega"], method="rk4")
    assert np.allclose(em.Ac, [[1, T], [0, 1]], atol=1e-12)


def test_kalman_gains_as_emc_noise_estimator():
    """With noise on every state (G = I) the steady-state Kalman predictor gain is a static noise estimator
    L = Kp: the predictor built from it has the Kalman prediction-error eigenvalues."""
    import control

    from emcraft.design.emc import predictor_from_gains
    from emcraft.design.kalman import kalman_predictor

    em, *_ = _design()
    Qw = np.diag([1e-12, 1e-10, 1e-8])
    Rv = np.array([[1e-10]])
    kp = kalman_predictor(em.A, em.G, em.C, Qw, Rv)
    pr = predictor_from_gains(em, kp.Kp)
    L, _, E = control.dlqe(em.A, em.G, em.C, Qw, Rv)
    ev = np.linalg.eigvals(pr.error_matrices()[0])
    assert np.allclose(np.sort_complex(ev), np.sort_complex(E), atol=1e-10)
    assert np.allclose(pr.L, L, rtol=1e-9)


def test_summed_disturbance_random_walk_plus_orbital_harmonic():
    """Block-diagonal transition, summed output; the drag-free embedded model built on it is observable
    and its predictor places the requested eigenvalues (random walk + 1x orbital harmonic at T = 0.1 s)."""
    from emcraft.design.emc import design_predictor, embedded_model, integrator_chain, oscillator, summed_disturbance
    from emcraft.symbolic.dragfree import drag_free_controllable

    T, f_orb = 0.1, 1.86e-4
    d = summed_disturbance("dch", [integrator_chain("dch", 1, T), oscillator("h1", f_orb, T)])
    assert d.states == ("dch_0", "h1_c", "h1_s") and d.outputs == ("dch",)
    x = np.array([1e-6, 2e-7, -3e-7])
    xn = np.asarray(d.F(0.0, x, ca.DM(0, 1), ca.DM(0, 1), ca.DM(0, 1))).ravel()
    th = 2 * np.pi * f_orb * T
    np.testing.assert_allclose(xn, [1e-6, 2e-7 * np.cos(th) - 3e-7 * np.sin(th), -2e-7 * np.sin(th) - 3e-7 * np.cos(th)],
                               rtol=0, atol=1e-21)  # fmt: skip
    assert float(d.h(0.0, x, ca.DM(0, 1), ca.DM(0, 1), ca.DM(0, 1))) == pytest.approx(1.2e-6, abs=1e-20)
    em = embedded_model(drag_free_controllable(1000.0), T, disturbances=[d], into={"d_chain": "dch"},
                        noise=["v_ng", "dch_0", "h1_c", "h1_s"])  # fmt: skip
    f = [0.06, 0.1, 5 * f_orb, 6.5 * f_orb]
    pr = design_predictor(em, f=f)
    assert pr.placement.eig_error < 1e-9
    with pytest.raises(DesignError, match="parts"):
        summed_disturbance("d", [integrator_chain("a", 1, T), integrator_chain("b", 1, 2 * T)])
    with pytest.raises(DesignError, match="at least one"):
        summed_disturbance("d", [])
