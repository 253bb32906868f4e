"""S and V of the predictor and of the loop, asymptotes, and the stability/performance inequalities."""

import control
import numpy as np
import pytest

from emcraft.design.emc import (
    assemble_controller,
    design_control_law,
    design_predictor,
    embedded_model,
    integrator_chain,
    nominal_plant,
)
from emcraft.design.inequalities import (
    Uncertainty,
    delay_uncertainty,
    lag_uncertainty,
    parametric_uncertainty,
    performance_inequality,
    performance_inequality_sv,
    plant_uncertainty,
    resonance_uncertainty,
    stability_inequality,
)
from emcraft.design.sensitivity import (
    closed_loop,
    frequency_grid,
    loop_sensitivity,
    predictor_sensitivity,
)
from emcraft.symbolic import InputError, NonFiniteError

from ._emc_cases import delayed_axis, rigid_axis

T, J = 0.1, 100.0


def _design(fp=(0.02, 0.04, 0.08), fc=(0.1, 0.2)):
    em = embedded_model(
        rigid_axis(J),
        T,
        disturbances=[integrator_chain("d", 1, T)],
        into={"tau_d": "d"},
        noise=["theta", "omega", "d_0"],
    )
    pr = design_predictor(em, f=list(fp))
    law = design_control_law(em, f=list(fc))
    return em, pr, law, assemble_controller(pr, law)


def _linear_predictor_ss(pr):
    """Independent state space of the predictor from CasADi Jacobians of its step Function (u = 0)."""
    import casadi as ca

    em = pr.em
    xh = ca.SX.sym("xh", em.nx)
    xn = ca.SX.sym("xn", pr.nn)
    y = ca.SX.sym("y", em.ny)
    xnext, xnn, yhat, e_m, _ = pr.step(0, xh, xn, ca.DM.zeros(em.nu), y)
    s = ca.vertcat(xh, xn)
    F = ca.Function(
        "lin",
        [s, y],
        [
            ca.jacobian(ca.vertcat(xnext, xnn), s),
            ca.jacobian(ca.vertcat(xnext, xnn), y),
            ca.jacobian(yhat, s),
            ca.jacobian(e_m, s),
            ca.jacobian(e_m, y),
        ],
    )
    A, B, Cy, Ce, De = (np.asarray(v.full()) for v in F(np.zeros(s.numel()), np.zeros(em.ny)))
    return A, B, Cy, Ce, De


def test_S_plus_V_is_identity_predictor():
    em, pr, law, c = _design()
    f = frequency_grid(T, 1e-5, 300)
    sp = predictor_sensitivity(pr, f)
    A, B, Cy, Ce, De = _linear_predictor_ss(pr)
    z = np.exp(2j * np.pi * f * T)
    S_ind = np.array([Ce @ np.linalg.solve(zk * np.eye(A.shape[0]) - A, B) + De for zk in z])
    V_ind = np.array([Cy @ np.linalg.solve(zk * np.eye(A.shape[0]) - A, B) for zk in z])
    assert np.abs(S_ind + V_ind - 1).max() < 1e-9
    assert np.abs(S_ind - sp.S).max() < 1e-9 and np.abs(V_ind - sp.V).max() < 1e-9


def test_loop_sensitivity_matches_python_control():
    em, pr, law, c = _design()
    plant = nominal_plant(em)
    f = frequency_grid(T, 1e-4, 200)
    ls = loop_sensitivity(c, plant, f)
    assert np.abs(ls.S + ls.V - 1).max() < 1e-12
    # independent construction: L = P z^-1 K with K the linearised controller (y_meas -> u)
    cl_ctrl = closed_loop(c, plant)  # only to reuse names; build K by hand below
    import casadi as ca

    zs, ys = ca.SX.sym("z", len(c.states)), ca.SX.sym("y", 1)
    zn, u, _ = c.step(0, zs, ys, ca.DM.zeros(0))
    Fj = ca.Function("k", [zs, ys], [ca.jacobian(zn, zs), ca.jacobian(zn, ys), ca.jacobian(u, zs), ca.jacobian(u, ys)])
    Ak, Bk, Ck, Dk = (np.asarray(v.full()) for v in Fj(c.z0, 0))
    K = control.ss(Ak, Bk, -Ck, -Dk, T)
    P = control.ss(em.Ac, em.Bc, em.Cc, 0, T)
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], T)
    S_pc = control.feedback(control.ss([], [], [], [[1.0]], T), P * delay * K)
    resp = S_pc(np.exp(2j * np.pi * f * T))
    assert np.abs(np.squeeze(resp) - ls.S[:, 0, 0]).max() < 1e-8
    assert np.max(np.abs(cl_ctrl.eigenvalues())) < 1


def test_asymptotes_agree_at_frequency_extremes():
    """|S| ~ |z-1|^3 / prod(gamma) at low frequency (three integrators in the prediction loop) and
    |V| ~ h_1 / |z-1| well above the predictor bandwidth (static L: relative degree 1, h_1 = C G L)."""
    em, pr, law, c = _design(fp=(0.001, 0.002, 0.004))
    f = np.array([1e-6, 1e-5, 0.5, 1.0])
    sp = predictor_sensitivity(pr, f)
    assert sp.S_low.order == 3 and np.isclose(sp.S_low.coeff, 1 / np.prod(pr.placement.gamma), rtol=1e-9)
    assert sp.V_high.order == -1 and np.isclose(sp.V_high.coeff, abs((em.C @ em.G @ pr.L)[0, 0]), rtol=1e-9)
    assert abs(sp.S_mag[0] / sp.S_low(f[:1])[0] - 1) < 1e-3
    assert abs(sp.V_mag[-1] / sp.V_high(f[-1:])[0] - 1) < 0.02
    # loop asymptotes: S of the loop has the integrators of the plant and of the disturbance model
    ls = loop_sensitivity(c, nominal_plant(em), np.array([1e-6, 0.5]))
    assert ls.S_low.order >= 2 and abs(ls.S_mag[0] / ls.S_low(np.array([1e-6]))[0] - 1) < 1e-3


def test_stability_inequality_detects_instability_exactly_delay_sweep():
    """Sweep an extra input delay tau in [0, 8 T]: the exact count of unstable poles from the
    inequality's argument-principle check equals the count of closed-loop eigenvalues outside the unit
    circle (true plant with the fractional delay, exact ZOH), and the magnitude inequality is violated
    whenever the loop is unstable (it is sufficient for stability)."""
    em, pr, law, c = _design(fp=(0.05, 0.1, 0.2), fc=(0.2, 0.4))
    nom = nominal_plant(em)
    ls = loop_sensitivity(c, nom, frequency_grid(T, 1e-4, 2000))
    seen_stable = seen_unstable = False
    for tau in np.linspace(0, 8 * T, 33):
        true = delayed_axis(J, T, tau)
        n_eig = int(np.sum(np.abs(closed_loop(c, true).eigenvalues()) > 1 + 1e-12))
        chk = stability_inequality(ls, [plant_uncertainty(true, nom)], n_grid=8000)
        assert chk.n_unstable == n_eig, (tau, chk.n_unstable, n_eig)
        if n_eig:
            seen_unstable = True
            assert not chk.holds and chk.violated_bands
        else:
            seen_stable = True
        if chk.holds:
            assert n_eig == 0
        # the continuous-delay model agrees with the exact discrete uncertainty at integer delays
        k = tau / T
        if abs(k - round(k)) < 1e-9 and 0 < k:
            chk_d = stability_inequality(ls, [delay_uncertainty(tau)], n_grid=8000)
            assert np.isclose(chk_d.eta, chk.eta, rtol=1e-6) and chk_d.n_unstable == n_eig
    assert seen_stable and seen_unstable


def test_uncertainty_models_and_combination():
    f = np.array([0.01, 0.1, 1.0])
    assert np.allclose(delay_uncertainty(0.2).bound(f), 2 * np.abs(np.sin(np.pi * f * 0.2)))
    w = 2 * np.pi * f * 0.05
    assert np.allclose(lag_uncertainty(0.05).bound(f), w / np.sqrt(1 + w**2))
    r = resonance_uncertainty(1.0, 0.01, 0.2)
    assert np.isclose(r.bound(np.array([1.0]))[0], 0.2 / 0.02, rtol=1e-9)
    em, pr, law, c = _design()
    ls = loop_sensitivity(c, nominal_plant(em), frequency_grid(T, 1e-4, 300))
    a = stability_inequality(ls, [parametric_uncertainty(0.2)])
    b = stability_inequality(ls, [parametric_uncertainty(0.2), delay_uncertainty(0.05)])
    assert b.eta > a.eta and a.n_unstable is None
    assert a.rigorous and "unstable poles not counted" in a.basis
    assert np.isclose(a.eta, 0.2 * ls.V_mag.max())
    # predictor-only: the book's approximation, said so in the result instead of a silent n_unstable=None
    sp = predictor_sensitivity(pr, frequency_grid(T, 1e-4, 300))
    p = stability_inequality(sp, [delay_uncertainty(0.05)])
    assert not p.rigorous and p.n_unstable is None
    assert "book's approximation" in p.basis and "much faster than the predictor" in p.basis
    assert "book's approximation" in repr(p)
    with pytest.raises(NonFiniteError):
        stability_inequality(ls, [Uncertainty("bad", lambda f: f * np.nan)])


def test_performance_inequality_margin_and_bands():
    em, pr, law, c = _design()
    f = frequency_grid(T, 1e-3, 400)
    sp = predictor_sensitivity(pr, f)
    S_d = lambda ff: 1e-10 / (2 * np.pi * ff) ** 4  # noqa: E731  disturbance-driven attitude [rad^2/Hz]
    S_wm = 1e-10  # star tracker noise [rad^2/Hz]
    chk = performance_inequality_sv(sp, S_d, S_wm, 1e-8, band=(1e-3, 1.0))
    pred = sp.S_mag**2 * S_d(f) + sp.V_mag**2 * S_wm
    sel = (f >= 1e-3) & (f <= 1.0)
    assert np.isclose(chk.margin, np.min(1e-8 / pred[sel]))
    assert chk.holds == (chk.margin >= 1)
    tight = performance_inequality_sv(sp, S_d, S_wm, 1e-11, band=(1e-3, 1.0))
    assert not tight.holds and tight.violated_bands and tight.margin_db < 0
    with pytest.raises(NonFiniteError):
        performance_inequality(f, [(sp.S, np.full(f.size, np.inf))], 1.0)
    with pytest.raises(InputError, match=">= 0"):
        performance_inequality(f, [(sp.S, -1.0)], 1.0)
