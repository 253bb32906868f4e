"""The Model value: construction checks and transformations (docs/DESIGN.md, "The Model value")."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import (
    Model,
    ModelError,
    NonFiniteError,
    connect,
    discretize,
    fix_parameters,
    rename,
    symbols,
    with_defaults,
)


def msd():
    """Mass-spring-damper, unit spring: m xdd + c xd + x = F."""
    x = symbols("pos vel")
    u = symbols("force")
    w = symbols("force_dist")
    p = symbols("mass damping")
    rhs = ca.vertcat(x[1], (u[0] + w[0] - p[1] * x[1] - x[0]) / p[0])
    return Model.build("msd", x=x, u=u, w=w, p=p, rhs=rhs, defaults={"mass": 2.0, "damping": 0.1})


def test_build_names_and_sizes():
    m = msd()
    assert m.states == ("pos", "vel") and m.inputs == ("force",) and m.disturbances == ("force_dist",)
    assert m.outputs == m.states and m.params == ("mass", "damping")
    assert (m.nx, m.nu, m.nw, m.ny, m.n_p) == (2, 1, 1, 2, 2)
    xdot = np.asarray(m.f(0, [1.0, 0.0], [0.5], [0.0], m.p())).ravel()
    np.testing.assert_allclose(xdot, [0.0, (0.5 - 1.0) / 2.0], rtol=0, atol=1e-15)


def test_bad_construction_is_typed():
    x = symbols("a b")
    with pytest.raises(ModelError, match="rhs: 1 expressions for 2 states"):
        Model.build("bad", x=x, rhs=x[0])
    p = symbols("k")
    with pytest.raises(ModelError, match="no default for parameters"):
        Model.build("bad", x=x, p=p, rhs=p[0] * x)
    with pytest.raises(ModelError, match="unknown parameters"):
        Model.build("bad", x=x, p=p, rhs=p[0] * x, defaults={"k": 1.0, "zz": 2.0})
    z = ca.SX.sym("z")
    with pytest.raises(ModelError, match="not among t, x, u, w, p"):
        Model.build("bad", x=x, rhs=z * x)
    with pytest.raises(ModelError, match="repeated names"):
        Model.build("bad", x=ca.vertcat(ca.SX.sym("a"), ca.SX.sym("a")), rhs=ca.SX.zeros(2))
    with pytest.raises(NonFiniteError, match="defaults: contains non-finite"):
        Model.build("bad", x=x, p=p, rhs=p[0] * x, defaults={"k": float("nan")})
    with pytest.raises(ModelError, match="not a valid signal name"):
        symbols(["ok", "not ok"])
    with pytest.raises(ModelError, match="sampling period"):
        Model.build("bad", x=x, rhs=x, kind="discrete")


def test_parameters_by_name():
    m = msd()
    np.testing.assert_array_equal(m.p(mass=3.0), [3.0, 0.1])
    with pytest.raises(ModelError, match="unknown parameter 'mas'"):
        m.p(mas=3.0)
    m2 = with_defaults(m, damping=0.5)
    assert m2.defaults == (2.0, 0.5) and m.defaults == (2.0, 0.1)
    m3 = fix_parameters(m, mass=4.0)
    assert m3.params == ("damping",)
    xdot = np.asarray(m3.f(0, [1.0, 0.0], [0.0], [0.0], m3.p())).ravel()
    assert xdot[1] == pytest.approx(-0.25, abs=1e-15)


def test_discretize_zoh_matches_expm_and_rk4():
    m = msd()
    T = 0.1
    dz = discretize(m, T, "zoh")
    dr = discretize(m, T, "rk4", substeps=50)
    assert dz.kind == "discrete" and dz.T == T and dz.params == ()
    x0, u0 = [1.0, -0.3], [0.7]
    xz = np.asarray(dz.F(0, x0, u0, [0.0], [])).ravel()
    xr = np.asarray(dr.F(0, x0, u0, [0.0], dr.p())).ravel()
    np.testing.assert_allclose(xz, xr, atol=1e-12)
    with pytest.raises(ModelError, match="not linear time-invariant"):
        x = symbols("th om")
        discretize(Model.build("pend", x=x, rhs=ca.vertcat(x[1], -ca.sin(x[0]))), T, "zoh")


def test_connect_and_rename():
    m = msd()
    uc = symbols("force_cmd")
    xa = symbols("force_act")
    act = Model.build("act", x=xa, u=uc, rhs=(uc - xa) / 0.05, y=xa, outputs=["force_applied"])
    c = connect([act, m], {"force": "force_applied"}, name="act_msd")
    assert c.states == ("force_act", "pos", "vel") and c.inputs == ("force_cmd",)
    assert c.disturbances == ("force_dist",)
    xdot = np.asarray(c.f(0, [0.4, 1.0, 0.0], [1.0], [0.0], c.p())).ravel()
    np.testing.assert_allclose(xdot, [(1.0 - 0.4) / 0.05, 0.0, (0.4 - 1.0) / 2.0], atol=1e-14)
    with pytest.raises(ModelError, match="is in both"):
        connect([m, m], {})
    m2 = rename(m, prefix="b_")
    assert m2.states == ("b_pos", "b_vel") and m2.params == ("b_mass", "b_damping")
    with pytest.raises(ModelError, match="not an output"):
        connect([act, m], {"force": "nope"})


def test_algebraic_loop_detected():
    a_in, b_in = symbols("a_in"), symbols("b_in")
    xa, xb = symbols("xa"), symbols("xb")
    A = Model.build("A", x=xa, u=a_in, rhs=-xa, y=a_in, outputs=["a_out"])
    B = Model.build("B", x=xb, u=b_in, rhs=-xb, y=b_in, outputs=["b_out"])
    with pytest.raises(ModelError, match="algebraic loop"):
        connect([A, B], {"a_in": "b_out", "b_in": "a_out"})


def test_model_pickles():
    import pickle

    m = msd()
    m2 = pickle.loads(pickle.dumps(m))
    assert m2.states == m.states and m2.defaults == m.defaults and dict(m2.units) == dict(m.units)
    np.testing.assert_array_equal(
        np.asarray(m2.f(0, [1.0, 0.2], [0.1], [0.0], m2.p())), np.asarray(m.f(0, [1.0, 0.2], [0.1], [0.0], m.p()))
    )
