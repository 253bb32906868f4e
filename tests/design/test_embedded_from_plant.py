"""The embedded model built straight from the plant a user wrote (Model or Linearization)."""

import numpy as np
import pytest
import scipy.linalg as sla

from emcraft.design import design_control_law, design_predictor, embedded_model, integrator_chain, linearize
from emcraft.symbolic import DesignError
from emcraft.symbolic.rigid_body import rigid_body_model

J = np.diag([2.1, 1.8, 1.2])  # a 50 kg microsat [kg m^2]
T = 0.25
Q = ["q_BN_1", "q_BN_2", "q_BN_3"]
W = ["omega_BN_B_x", "omega_BN_B_y", "omega_BN_B_z"]
X0 = [1.0] + [0.0] * 9


def _em(src, **kw):
    return embedded_model(
        src, T, states=Q + W, commands=["tau_w_1", "tau_w_2", "tau_w_3"], outputs=Q,
        disturbances=[integrator_chain(f"d_{a}", 1, T) for a in "xyz"],
        into={f"tau_d_B_{a}": f"d_{a}" for a in "xyz"}, noise=Q + W + ["d_x_0", "d_y_0", "d_z_0"], **kw,
    )  # fmt: skip


def test_linearization_feeds_embedded_model():
    """Rigid body + three wheels linearized at identity: q_vec' = omega/2, J omega' = -tau_w + tau_d.
    The ZOH of that double integrator per axis is the embedded model (independent closed form)."""
    sat = rigid_body_model(J, n_wheels=3)
    lin = linearize(sat, x_op=X0)
    em = _em(lin)
    em2 = _em(sat, x_op=X0)  # the Model itself, linearized inside
    assert np.allclose(em.A, em2.A, atol=1e-15) and np.allclose(em.B, em2.B, atol=1e-15)
    Ac = np.block([[np.zeros((3, 3)), 0.5 * np.eye(3)], [np.zeros((3, 6))]])
    Bc = np.vstack([np.zeros((3, 3)), -np.linalg.inv(J)])
    E = sla.expm(np.block([[Ac, Bc], [np.zeros((3, 9))]]) * T)
    assert np.allclose(em.Ac, E[:6, :6], atol=1e-13) and np.allclose(em.Bc, E[:6, 6:], atol=1e-13)
    assert np.allclose(em.Hc, E[:6, 6:] * -1, atol=1e-13)  # the disturbance torque enters like -tau_w
    assert em.controllable_states == tuple(Q + W) and em.model.inputs == ("tau_w_1", "tau_w_2", "tau_w_3")
    pr = design_predictor(em, f=np.tile([0.02, 0.04, 0.06], 3))  # full L: 27 gains for 9 poles
    law = design_control_law(em, f=np.tile([0.1, 0.15], 3))  # full K: Tits-Yang
    assert pr.placement.eig_error_rel < 1e-9 and law.placement.eig_error_rel < 1e-9


def test_linearization_model_refuses_what_it_cannot_represent():
    sat = rigid_body_model(J, n_wheels=3)
    spinning = linearize(sat, x_op=[1.0, 0, 0, 0, 0.01, 0, 0, 0, 0, 0])
    with pytest.raises(DesignError, match=r"dropped state 'h_w_2' drives 'omega_BN_B_z' \(coefficient"):
        spinning.model(states=Q + W)
    with pytest.raises(DesignError, match="'theta' is not one of the linearized states"):
        linearize(sat, x_op=X0).model(states=["theta"])
    with pytest.raises(DesignError, match="dropped state 'd_1' drives 'd_0'"):
        embedded_model(integrator_chain("d", 2, T), states=["d_0"])
    with pytest.raises(DesignError, match="controllable: expected a Model or a Linearization, got ndarray"):
        embedded_model(np.eye(2), T)
