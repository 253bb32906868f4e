"""The Controller algebra: rename, stack, series, switch (symbolic.controller), against hand computations,
and an assembled controller's generated C (gcc) against its CasADi step."""

import shutil

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic.controller import Controller, choose, rename, series, stack, switch
from emcraft.symbolic.errors import ModelError
from emcraft.symbolic.model import symbols


def _pd_axis(name: str, kp: float, kd: float, T: float = 0.1, meas: str = "theta", cmd: str = "alpha") -> Controller:
    """A two-state estimator (theta_hat, omega_hat) corrected on one angle, PD command (hand-checkable)."""
    t = ca.SX.sym("t")
    z = symbols("th_hat om_hat")
    y = symbols([meas])
    e = y[0] - z[0]
    th_n = z[0] + T * z[1] + 0.5 * e
    om_n = z[1] + 0.2 * e / T
    u = -kp * th_n - kd * om_n
    return Controller.build(name, t=t, z=z, y_meas=y, ref=None, z_next=ca.vertcat(th_n, om_n), u=u, out=e, T=T,
                            z0=[0.1, 0.0], commands=[cmd], diagnostics=["e_m"])  # fmt: skip


def _np_pd(z, y, kp, kd, T=0.1):
    e = y - z[0]
    th_n, om_n = z[0] + T * z[1] + 0.5 * e, z[1] + 0.2 * e / T
    return np.array([th_n, om_n]), -kp * th_n - kd * om_n, e


def _call(c: Controller, t, z, y, r=()):
    zn, u, o = c.step(t, np.asarray(z, float), np.asarray(y, float), np.asarray(r, float))
    return np.asarray(zn).ravel(), np.asarray(u).ravel(), np.asarray(o).ravel()


def test_rename_round_trip_and_refusals():
    c = _pd_axis("ax", 2.0, 3.0)
    r = rename(c, {"theta": "theta_x"}, suffix="_x", name="ax_x")
    assert r.measurements == ("theta_x",) and r.states == ("th_hat_x", "om_hat_x") and r.commands == ("alpha_x",)
    back = rename(r, {"theta_x": "theta", "th_hat_x": "th_hat", "om_hat_x": "om_hat", "alpha_x": "alpha",
                      "e_m_x": "e_m"}, name="ax")  # fmt: skip
    for g in ("states", "measurements", "references", "commands", "diagnostics"):
        assert getattr(back, g) == getattr(c, g)
    assert back.step is c.step
    with pytest.raises(ModelError, match="not signals"):
        rename(c, {"nope": "x"})
    with pytest.raises(ModelError, match="twice"):
        rename(c, {"th_hat": "om_hat"})


def test_stack_of_two_is_block_diagonal_and_equals_the_parts():
    a, b = _pd_axis("a", 2.0, 3.0), _pd_axis("b", 5.0, 7.0)
    s = stack([a, b], name="ab", suffixes=("_x", "_y"))
    assert s.states == ("th_hat_x", "om_hat_x", "th_hat_y", "om_hat_y")
    assert s.measurements == ("theta_x", "theta_y") and s.commands == ("alpha_x", "alpha_y")
    t, z, y = ca.SX.sym("t"), ca.SX.sym("z", 4), ca.SX.sym("y", 2)
    zn, u, _ = s.step(t, z, y, ca.SX(0, 1))
    J = np.asarray(ca.evalf(ca.jacobian(zn, z)))
    assert np.all(J[:2, 2:] == 0) and np.all(J[2:, :2] == 0)  # block diagonal
    Ju = np.asarray(ca.evalf(ca.jacobian(u, y)))
    assert Ju[0, 1] == 0 and Ju[1, 0] == 0 and Ju[0, 0] != 0
    rng = np.random.default_rng(0)
    zv, yv = rng.normal(size=4), rng.normal(size=2)
    zn_s, u_s, o_s = _call(s, 0.0, zv, yv)
    for k, (kp, kd) in enumerate(((2.0, 3.0), (5.0, 7.0))):
        zn_h, u_h, e_h = _np_pd(zv[2 * k : 2 * k + 2], yv[k], kp, kd)
        np.testing.assert_allclose(zn_s[2 * k : 2 * k + 2], zn_h, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(u_s[k], u_h, rtol=1e-15)
        np.testing.assert_allclose(o_s[k], e_h, rtol=1e-15)
    np.testing.assert_array_equal(s.z0, np.r_[a.z0, b.z0])
    with pytest.raises(ModelError, match="twice"):
        stack([a, b], name="clash")  # same state names without suffixes
    with pytest.raises(ModelError, match="resample"):
        stack([a, _pd_axis("c", 1.0, 1.0, T=0.2)], name="x", suffixes=("_1", "_2"))


def _guidance(T=0.1):
    """A reference generator: ramps its state towards the reference ``target``, outputs ``theta``."""
    t = ca.SX.sym("t")
    z = symbols("g")
    r = symbols("target")
    g_n = z[0] + 0.1 * (r[0] - z[0])
    return Controller.build("guide", t=t, z=z, y_meas=ca.SX(0, 1), ref=r, z_next=g_n, u=g_n, out=r[0] - z[0], T=T,
                            z0=[0.0], commands=["theta_ref"], diagnostics=["g_err"])  # fmt: skip


def test_series_equals_hand_composition():
    # the law measures the tracking error theta - theta_ref: guidance output feeds the law's reference input
    t = ca.SX.sym("t")
    z = symbols("i_err")
    y, r = symbols("theta"), symbols("theta_ref")
    e = y[0] - r[0]
    law = Controller.build("law", t=t, z=z, y_meas=y, ref=r, z_next=z[0] + 0.1 * e, u=-3.0 * e - 0.5 * z[0], out=e,
                           T=0.1, z0=[0.0], commands=["alpha"], diagnostics=["e_track"])  # fmt: skip
    s = series(_guidance(), law, name="guided")
    assert s.measurements == ("theta",) and s.references == ("target",)
    assert s.states == ("g", "i_err") and s.commands == ("alpha",)
    assert s.diagnostics == ("theta_ref", "g_err", "e_track")
    rng = np.random.default_rng(1)
    for _ in range(5):
        g, i, th, tg = rng.normal(size=4)
        zn, u, o = _call(s, 0.0, [g, i], [th], [tg])
        g_n = g + 0.1 * (tg - g)  # by hand
        e = th - g_n
        np.testing.assert_allclose(zn, [g_n, i + 0.1 * e], rtol=1e-15)
        np.testing.assert_allclose(u, [-3.0 * e - 0.5 * i], rtol=1e-14)
        np.testing.assert_allclose(o, [g_n, tg - g, e], rtol=1e-15)
    # explicit wiring by name, and a refusal when nothing matches
    law2 = rename(law, {"theta_ref": "r_in"})
    s2 = series(_guidance(), law2, name="guided2", wiring={"r_in": "theta_ref"})
    np.testing.assert_allclose(_call(s2, 0.0, [0.3, 0.1], [0.2], [1.0])[1], _call(s, 0.0, [0.3, 0.1], [0.2], [1.0])[1])
    with pytest.raises(ModelError, match="no input"):
        series(_guidance(), law2, name="bad")


def _branches():
    a = _pd_axis("coarse", 1.0, 2.0, meas="theta_a")
    b = _pd_axis("fine", 4.0, 6.0, meas="theta_b")
    return a, b


def test_switch_selects_exactly_the_active_branch_and_isolates_nan():
    a, b = _branches()
    sw = switch(["coarse", "fine"], {"coarse": a, "fine": b}, name="sw")
    assert sw.references == ("mode",) and sw.measurements == ("theta_a", "theta_b")
    assert sw.states == ("sw_mode", "coarse_th_hat", "coarse_om_hat", "fine_th_hat", "fine_om_hat")
    z = np.r_[0.0, 0.1, 0.02, -0.3, 0.01]
    for mode, (kp, kd, zi, yi) in ((0, (1.0, 2.0, slice(1, 3), 0)), (1, (4.0, 6.0, slice(3, 5), 1))):
        y = np.array([0.05, -0.2])
        zn, u, o = _call(sw, 0.0, z, y, [mode])
        zn_h, u_h, e_h = _np_pd(z[zi], y[yi], kp, kd)
        np.testing.assert_allclose(u, [u_h], rtol=1e-15)
        np.testing.assert_allclose(zn[zi], zn_h, rtol=1e-15)
        other = slice(3, 5) if mode == 0 else slice(1, 3)
        np.testing.assert_array_equal(zn[other], z[other])  # inactive branch holds
        assert zn[0] == mode and o[0] == mode
    # a NaN (or Inf) on the inactive branch's input never reaches the command, the diagnostics or a state
    for bad in (np.nan, np.inf, -np.inf):
        zn, u, o = _call(sw, 0.0, z, [0.05, bad], [0])
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(o)) and np.all(np.isfinite(zn))
        np.testing.assert_allclose(u, [_np_pd(z[1:3], 0.05, 1.0, 2.0)[1]], rtol=1e-15)
    # a bad selector keeps the previous mode
    for bad in (np.nan, 7.0, -3.0):
        zn, u, _ = _call(sw, 0.0, np.r_[1.0, z[1:]], [0.05, -0.2], [bad])
        assert zn[0] == 1.0
        np.testing.assert_allclose(u, [_np_pd(z[3:5], -0.2, 4.0, 6.0)[1]], rtol=1e-15)
    with pytest.raises(ModelError, match="missing"):
        switch(["coarse", "fine", "safe"], {"coarse": a, "fine": b}, name="x")


def test_sum_of_flags_would_leak_nan_choose_does_not():
    """Why switch uses if_else: 0 * NaN = NaN, so a flag-weighted sum leaks an inactive NaN."""
    k, x, y, f0, f1 = (ca.SX.sym(n) for n in ("k", "x", "y", "f0", "f1"))
    f_sum = ca.Function("s", [f0, f1, x, y], [f0 * x + f1 * y])  # flags as logic variables
    f_choose = ca.Function("c", [k, x, y], [choose(k, [x, y])])
    assert np.isnan(float(f_sum(1.0, 0.0, 1.5, np.nan)))
    assert float(f_choose(0, 1.5, np.nan)) == 1.5 and float(f_choose(1, np.nan, -2.0)) == -2.0
    assert choose(1, ["a", "b", "c"]) == "b" and choose(9, ["a", "b"]) == "b"


def test_switch_handover_and_ramp_are_bumpless():
    a, b = _branches()
    sw = switch(["coarse", "fine"], {"coarse": a, "fine": b}, name="sw",
                handover={"fine": {"fine_th_hat": "coarse_th_hat", "fine_om_hat": "coarse_om_hat"}},
                ramp=2.0)  # fmt: skip
    assert sw.states[-3:] == ("alpha_ramp", "alpha_last", "sw_t_switch")
    z = np.array(sw.z0, dtype=float)
    z[1:3] = [0.2, 0.01]  # coarse estimate
    z[3:5] = [-5.0, 3.0]  # stale fine state
    y = np.array([0.21, 0.19])
    zn, u0, _ = _call(sw, 0.0, z, y, [0])
    zn1, u1, _ = _call(sw, 0.1, zn, y, [1])  # switch: the fine branch starts from the coarse estimate
    zh, uh, _ = _np_pd(zn[1:3], y[1], 4.0, 6.0)
    np.testing.assert_allclose(zn1[3:5], zh, rtol=1e-15)
    np.testing.assert_allclose(u1, u0, rtol=1e-15)  # the ramp starts from the last command: no jump
    zk, us = zn1, []
    for i in range(40):
        zk, uk, _ = _call(sw, 0.2 + 0.1 * i, zk, y, [1])
        us.append(uk[0])
    # after the 2 s ramp the command is the fine branch's own (offset gone)
    zf, uf, _ = _np_pd(zk[3:5], y[1], 4.0, 6.0)
    _, u_end, _ = _call(sw, 5.0, zk, y, [1])
    np.testing.assert_allclose(u_end, [uf], rtol=1e-13)
    assert np.all(np.isfinite(us))


def test_switch_of_stacks_exports_to_c_equal_to_casadi(tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc not on PATH")
    from emcraft.symbolic.codegen import export_controller, run_harness

    a = stack([_pd_axis("a", 1.0, 2.0), _pd_axis("b", 1.5, 2.5)], name="coarse", suffixes=("_x", "_y"))
    f = stack([_pd_axis("c", 4.0, 6.0), _pd_axis("d", 5.0, 7.0)], name="fine", suffixes=("_x", "_y"))
    guided = series(_guidance(), rename(_pd_axis("g", 2.0, 1.0), {"theta": "theta_ref", "alpha": "beta"}),
                    name="gd")  # fmt: skip
    assert guided.commands == ("beta",)
    sw = switch(["coarse", "fine"], {"coarse": a, "fine": f}, name="obc", ramp=1.0)
    ex = export_controller(sw, tmp_path, units={"*": "-"}, notes={"*": "test signal"})
    n = 300
    rng = np.random.default_rng(3)
    t = np.arange(n) * sw.T
    y = rng.normal(scale=0.1, size=(n, 2))
    mode = (t > 10).astype(float)
    rows = np.column_stack([t, y, mode])
    got = run_harness(ex, rows)
    # the CasADi step over the same rows
    z = sw.z0.copy()
    ref = []
    for k in range(n):
        zn, u, o = _call(sw, t[k], z, y[k], [mode[k]])
        ref.append(np.r_[t[k], u, o, zn])
        z = zn
    ref = np.array(ref)
    assert got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15)
