"""One problem through three integrators (docs/DESIGN.md test kind 5)."""

import numpy as np
import pytest
from scipy.linalg import expm

from emcraft.sim import integrate
from emcraft.symbolic import InputError, ModelError, NonFiniteError, discretize

from ..symbolic.test_model import msd


@pytest.mark.parametrize("method", ["cvodes", "rk4", "scipy"])
def test_three_integrators_match_exact_solution(method):
    m = msd()
    t = np.linspace(0.0, 20.0, 201)
    x0 = np.array([1.0, 0.0])
    traj = integrate(m, t, x0, u=[0.5], method=method, substeps=4)
    # exact: affine LTI system, constant input
    A = np.array([[0.0, 1.0], [-0.5, -0.05]])
    b = np.array([0.0, 0.25])
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2] = A, b
    exact = np.array([(expm(M * tk) @ np.r_[x0, 1.0])[:2] for tk in t])
    tol = {"cvodes": 1e-8, "rk4": 1e-7, "scipy": 1e-8}[method]
    np.testing.assert_allclose(traj.x, exact, atol=tol)  # metres and m/s
    np.testing.assert_allclose(traj.output("pos"), traj.state("pos"))


def test_piecewise_inputs_and_compiled_rk4():
    m = msd()
    t = np.linspace(0.0, 5.0, 51)
    u = np.sin(t[:-1])[:, None]
    ref = integrate(m, t, [0.0, 0.0], u=u, method="cvodes", rtol=1e-12, atol=1e-14)
    vm = integrate(m, t, [0.0, 0.0], u=u, method="rk4", substeps=8)
    cc = integrate(m, t, [0.0, 0.0], u=u, method="rk4", substeps=8, compiled=True)
    sp = integrate(m, t, [0.0, 0.0], u=u, method="scipy", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(vm.x, ref.x, atol=1e-9)
    np.testing.assert_allclose(sp.x, ref.x, atol=1e-9)
    np.testing.assert_allclose(cc.x, vm.x, rtol=1e-13, atol=1e-15)


def test_bad_input():
    m = msd()
    with pytest.raises(InputError, match="strictly increasing"):
        integrate(m, [0.0, 0.0], [0, 0])
    with pytest.raises(InputError, match="x0: msd has 2 states"):
        integrate(m, [0.0, 1.0], [0, 0, 0])
    with pytest.raises(NonFiniteError, match="x0"):
        integrate(m, [0.0, 1.0], [np.nan, 0])
    with pytest.raises(InputError, match="uniform grid"):
        integrate(m, [0.0, 1.0, 3.0], [0, 0], method="rk4")
    with pytest.raises(ModelError, match="discrete"):
        integrate(discretize(m, 0.1), [0.0, 1.0], [0, 0])
    with pytest.raises(InputError, match="u: expected shape"):
        integrate(m, [0.0, 1.0, 2.0], [0, 0], u=np.zeros((5, 1)))
