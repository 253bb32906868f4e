"""Automatic noise-estimator structure (static / integral chain / free-pole dynamic feedback), Sec 14.3."""

import casadi as ca
import numpy as np
import pytest

from emcraft.design.emc import (
    assemble_controller,
    design_control_law,
    design_dynamic_predictor,
    design_reference_generator,
    embedded_model,
    integrator_chain,
    noise_estimator_structure,
    nominal_plant,
)
from emcraft.design.poles import target_coefficients
from emcraft.symbolic import DesignError, Model, ShapeError, symbols

from ._emc_cases import rigid_axis


def _dint(noise, disturbance=True):
    """theta+ = theta + omega (+ w_theta), omega+ = omega + u + d (+ w_omega), d+ = d (+ w_d_0); y = theta; T = 1."""
    x, u, w = symbols("theta omega"), symbols("u"), symbols("dist")
    m = Model.build(
        "dint",
        x=x,
        u=u,
        w=w,
        rhs=ca.vertcat(x[0] + x[1], x[1] + u[0] + w[0]),
        y=x[0],
        outputs=["y"],
        kind="discrete",
        T=1.0,
    )
    if disturbance:
        return embedded_model(m, disturbances=[integrator_chain("d", 1, 1.0)], into={"dist": "d"}, noise=list(noise))
    return embedded_model(m, noise=list(noise))


def _loop_eigs(pr):
    return np.sort(np.linalg.eigvals(pr.error_matrices()[0]).real)


def test_one_noise_channel_order_three_designed_automatically():
    """nx = 3 (theta, omega, d), noise only on d (nw = ny = 1): one static gain for order 3. Integrators
    cannot help (each adds one gain and one pole), so the rule adds nn = nx - s = 2 free-pole states:
    order 5, 1 + 2 + 2 = 5 free gains; the achieved eigenvalues equal the requested ones."""
    em = _dint(["d_0"])
    st = noise_estimator_structure(em)
    assert (st.kind, st.nn, st.order, st.n_free) == ("free-pole", 2, 5, 5)
    assert st.channel == ("w_d_0",) and st.output == "y"
    gam = np.array([0.02, 0.04, 0.07, 0.12, 0.2])
    pr = design_dynamic_predictor(em, gam)
    assert pr.nn == 2 and pr.order == 5 and pr.An.shape == (2, 2)
    assert pr.placement.eig_error < 1e-9
    assert np.max(np.abs(_loop_eigs(pr) - np.sort(1 - gam))) < 1e-9
    # An - I is a companion matrix: the first row is the fixed integrator + shift
    assert np.array_equal(pr.An[0], [1.0, 1.0]) and np.array_equal(pr.Ln.ravel(), [0.0, 1.0])
    # the placed N-gains are the numerator coefficients r_q: N = r + L (An - I)[-1]
    r = np.array([pr.placement.gain(f"Nr_0_{q}") for q in range(2)])
    assert np.max(np.abs(pr.N[0] - (r + pr.L[0, 0] * (pr.An - np.eye(2))[-1]))) < 1e-15


def test_free_pole_closed_form_double_integrator():
    """Double integrator theta+ = theta + omega, omega+ = omega + u + w (T = 1), y = theta, noise only on
    omega: nx = 2, one static gain. One estimator state xn+ = a xn + e_m (Ln = 1), w_bar = n xn + l e_m.

    With g = z - 1 the noise-to-output transfer is 1/g^2 and the estimator transfer is
    W = l + n / (g + alpha), alpha = 1 - a. The characteristic polynomial of the error loop is
    det(zI - A + G W C) (g + alpha) = g^2 (g + alpha) + l (g + alpha) + n
    = g^3 + alpha g^2 + l g + (l alpha + n). Matching (g + gamma_1)(g + gamma_2)(g + gamma_3)
    = g^3 + e1 g^2 + e2 g + e3 gives alpha = e1, l = e2, n = e3 - e1 e2, i.e.
    a = 1 - e1, L = e2, N = e3 - e1 e2."""
    em = _dint(["omega"], disturbance=False)
    gam = np.array([0.02, 0.05, 0.11])
    e1, e2, e3 = target_coefficients(gam)
    pr = design_dynamic_predictor(em, gam)
    assert pr.nn == 1
    assert abs(pr.An[0, 0] - (1 - e1)) < 1e-10
    assert abs(pr.L[0, 0] - e2) < 1e-10
    assert abs(pr.N[0, 0] - (e3 - e1 * e2)) < 1e-10
    assert pr.Ln[0, 0] == 1.0
    assert np.max(np.abs(_loop_eigs(pr) - np.sort(1 - gam))) < 1e-9


def test_integral_chain_closed_form():
    """theta, omega, d with noise on theta and d (nw = 2, C G = [1, 0]): s = 2 static gains for order 3,
    nn = ceil((3 - 2)/(2 - 1)) = 1 integrator xn+ = xn + e_m with both entries of N free: 4 gains, order 4.
    With g = z - 1: y = w_theta / g + w_d / g^3, so with W_j = l_j + n_j / g the polynomial is
    g^3 g + g^2 (l_1 g + n_1) + (l_2 g + n_2) = g^4 + l_1 g^3 + n_1 g^2 + l_2 g + n_2: the gains are the
    coefficients of prod(g + gamma_k) in order, l_1 = e1, n_1 = e2, l_2 = e3, n_2 = e4 (linear solve)."""
    em = _dint(["theta", "d_0"])
    st = noise_estimator_structure(em)
    assert (st.kind, st.nn, st.order) == ("integral", 1, 4)
    gam = np.array([0.01, 0.03, 0.06, 0.12])
    e = target_coefficients(gam)
    pr = design_dynamic_predictor(em, gam)
    assert pr.placement.method == "linear"
    assert pr.An[0, 0] == 1.0 and pr.Ln[0, 0] == 1.0
    assert np.allclose(pr.L.ravel(), [e[0], e[2]], rtol=0, atol=1e-10)
    assert np.allclose(pr.N.ravel(), [e[1], e[3]], rtol=0, atol=1e-10)
    # noise on all states: the rule keeps the static estimator
    assert noise_estimator_structure(_dint(["theta", "omega", "d_0"])).kind == "static"


def test_two_outputs_surplus_masked_and_free_pole():
    """Measuring theta and omega (ny = 2): noise on theta and d gives 4 static entries for order 3, one is
    fixed to zero (rank kept; the placement is bilinear, Newton); noise on d only gives 2 static gains,
    so one free-pole state (order 4)."""
    x, u, w = symbols("theta omega"), symbols("u"), symbols("dist")
    m = Model.build(
        "dint2",
        x=x,
        u=u,
        w=w,
        rhs=ca.vertcat(x[0] + x[1], x[1] + u[0] + w[0]),
        y=ca.vertcat(x[0], x[1]),
        outputs=["y", "v"],
        kind="discrete",
        T=1.0,
    )
    for noise, kind, order in ((["theta", "d_0"], "static", 3), (["d_0"], "free-pole", 4)):
        em = embedded_model(m, disturbances=[integrator_chain("d", 1, 1.0)], into={"dist": "d"}, noise=noise)
        st = noise_estimator_structure(em)
        assert (st.kind, st.order, st.n_free) == (kind, order, order)
        gam = np.geomspace(0.02, 0.15, order)
        pr = design_dynamic_predictor(em, gam)
        assert np.max(np.abs(_loop_eigs(pr) - np.sort(1 - gam))) < 1e-9


def test_dynamic_predictor_runs_in_controller_and_converges():
    """Rigid attitude axis (J = 100 kg m^2, T = 0.1 s) with a constant torque disturbance, noise only on the
    disturbance state: free-pole estimator (order 5). The assembled Controller closes the loop on the
    nominal plant with noise-free measurements; the attitude reaches the target, the disturbance estimate
    the true torque and the model error vanishes."""
    T = 0.1
    em = embedded_model(rigid_axis(), T, disturbances=[integrator_chain("d", 1, T)], into={"tau_d": "d"}, noise=["d_0"])
    pr = design_dynamic_predictor(em, f=[0.02, 0.03, 0.045, 0.06, 0.08])
    # physical units (gains spanning many decades): still the exact linear solve, verified on the true loop
    assert pr.nn == 2 and pr.placement.eig_error < 1e-9 and pr.placement.method == "linear"
    law = design_control_law(em, f=[0.15, 0.25])
    rg = design_reference_generator(em, f=[0.03, 0.05])
    c = assemble_controller(pr, law, rg, name="dyn_emc")
    assert "xn_0" in c.states and "xn_1" in c.states
    plant = nominal_plant(em)
    z, xp, ua = c.z0.copy(), np.zeros(2), 0.0
    d, target = 0.02, 0.01  # N m, rad
    i_d = em.states.index("d_0")
    log = []
    for i in range(2000):
        y = float(plant.output(0, xp, ua, d, []))
        zn, u, out = c.step(i * T, z, y, target)
        xp = np.asarray(plant.dynamics(0, xp, ua, d, [])).ravel()
        z, ua = np.asarray(zn).ravel(), float(u)
        log.append((y, float(out[1]), float(z[i_d])))
    y, e_m, dhat = np.array(log).T
    assert abs(y[-1] - target) < 1e-7  # rad
    assert abs(dhat[-1] - d) < 1e-7  # N m
    assert np.max(np.abs(e_m[-100:])) < 1e-9  # rad
    assert np.max(np.abs(y)) < 0.1  # no blow-up on the way


def test_typed_errors():
    em = _dint(["d_0"])
    with pytest.raises(DesignError, match=r"order 5 .*give 5"):
        design_dynamic_predictor(em, [0.01, 0.02, 0.03])
    with pytest.raises(DesignError, match="structure: expected one of"):
        noise_estimator_structure(em, structure="kalman")
    with pytest.raises(DesignError, match="integral chain: one noise channel"):
        noise_estimator_structure(em, structure="integral")
    with pytest.raises(DesignError, match="'static' needs 3 free entries"):
        noise_estimator_structure(em, structure="static")
    with pytest.raises(ShapeError, match=r"L_mask: expected shape \(1, 1\)"):
        noise_estimator_structure(em, L_mask=[[1, 1]])
    # three noise channels (w_theta, w_omega and the input disturbance) for nx = 2: too many static gains
    em3 = embedded_model(rigid_axis(), 0.1, noise=["theta", "omega"], noise_inputs=["tau_d"])
    with pytest.raises(DesignError, match="L_mask: the static estimator has 3 free gains for a loop of order 2"):
        noise_estimator_structure(em3, L_mask=np.ones((3, 1)))
    st3 = noise_estimator_structure(em3)  # no mask given: the surplus entry is fixed to zero
    assert st3.kind == "static" and int(st3.L_mask.sum()) == 2
    # C G = 0 with estimator poles at 1: the trace of the loop is fixed, no integral chain reaches it
    with pytest.raises(DesignError, match=r"C G = 0"):
        noise_estimator_structure(_dint(["omega", "d_0"]), structure="integral")
    # noise on theta only: the noise does not excite omega and d (common factor g^2): unreachable
    with pytest.raises(DesignError, match="cannot reach arbitrary poles.*free-pole on 'w_theta'"):
        noise_estimator_structure(_dint(["theta"]))
    with pytest.raises(DesignError, match=r"\(0, 1\)"):
        design_dynamic_predictor(em, [0.01, 0.02, 0.03, 0.04, 1.2])
