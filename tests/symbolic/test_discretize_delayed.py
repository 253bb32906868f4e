"""Exact ZOH with a fractional command delay against scipy's continuous simulation."""

import casadi as ca
import numpy as np
import pytest
from scipy.signal import lsim

from emcraft.symbolic import Model, ModelError, discretize, discretize_delayed, symbols


def _plant():
    """A damped oscillator driven by two commands plus a disturbance (an independent LTI example)."""
    x, u, w = symbols("p v"), symbols("f1 f2"), symbols("d")
    rhs = ca.vertcat(x[1], -4.0 * x[0] - 0.3 * x[1] + u[0] - 0.5 * u[1] + w[0])
    return Model.build("osc", x=x, u=u, w=w, rhs=rhs, y=x[0] + 0.1 * u[1], outputs=["p_meas"])


@pytest.mark.parametrize("tau", [0.0, 0.03, 0.1, 0.27])
def test_samples_match_continuous_simulation(tau):
    T, n = 0.1, 40
    m = discretize_delayed(_plant(), T, tau)
    rng = np.random.default_rng(3)
    U = rng.normal(size=(n, 2))
    w0 = 0.2
    # discrete run
    z = np.zeros(m.nx)
    xs = [z[:2]]
    for i in range(n):
        z = np.asarray(m.F(0.0, z, U[i], [w0], []).full()).ravel()
        xs.append(z[:2])
    # continuous: held commands shifted by tau, fine grid (a multiple of the sample points and tau)
    h = 1e-3
    t = np.arange(0, n * T + h / 2, h)
    k = np.floor((t - tau) / T + 1e-9).astype(int)
    uc = np.where(k[:, None] >= 0, U[np.clip(k, 0, n - 1)], 0.0)
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    B = np.array([[0.0, 0.0, 0.0], [1.0, -0.5, 1.0]])
    _, _, xc = lsim((A, B, np.eye(2), np.zeros((2, 3))), np.hstack([uc, np.full((t.size, 1), w0)]), t, interp=False)
    idx = np.round(np.arange(n + 1) * T / h).astype(int)
    assert np.abs(np.array(xs) - xc[idx]).max() < 1e-9
    if tau == 0.0:
        z0 = discretize(_plant(), T, "zoh")
        assert np.allclose(
            np.asarray(z0.F(0.0, [0.3, -0.2], [1.0, 2.0], [0.5], []).full()).ravel(),
            m.F(0.0, [0.3, -0.2], [1.0, 2.0], [0.5], []).full().ravel(),
        )
    nb = int(np.floor(tau / T + 1e-12)) + (tau % T > 1e-12)
    assert m.states[2:] == tuple(f"{u}_buf_{k}" for k in range(nb) for u in ("f1", "f2"))


def test_bad_input():
    with pytest.raises(ModelError, match="tau: expected a delay >= 0"):
        discretize_delayed(_plant(), 0.1, -0.01)
    with pytest.raises(ModelError, match="is discrete"):
        discretize_delayed(discretize(_plant(), 0.1, "zoh"), 0.1, 0.05)
    x = symbols("a")
    nl = Model.build("nl", x=x, rhs=ca.sin(x))
    with pytest.raises(ModelError, match="not linear time-invariant"):
        discretize_delayed(nl, 0.1, 0.05)
