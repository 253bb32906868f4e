"""Onboard measurement validation: finite/range/norm checks, fallbacks, counters, in the VM and in C."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import ModelError, symbols
from emcraft.symbolic.codegen import compile_function
from emcraft.symbolic.modes import mode_flags, select
from emcraft.symbolic.validation import Check, MeasurementValidator

MEAS = ("q_0", "q_1", "q_2", "q_3", "B_x", "B_y", "B_z", "ok", "v")


def _validator():
    return MeasurementValidator(
        [
            Check("st", ("q_0", "q_1", "q_2", "q_3"), -1.0, 1.0, norm_range=(0.9, 1.1), flag="ok"),
            Check("mag", ("B_x", "B_y", "B_z"), -1e-4, 1e-4, unit="T", norm_range=(1e-6, 1e-4), hold=True,
                  initial=(2e-5, 0.0, 0.0)),
            Check("acc", ("v",)),
        ],
        MEAS,
    )  # fmt: skip


def _reference(y, held, fb_st):
    """numpy reference of the same rules (np.isfinite, explicit ranges)."""
    q, b, ok, v = y[:4], y[4:7], y[7], y[8]
    st = bool(np.all(np.isfinite(q)) and np.all(np.abs(q) <= 1) and 0.9 <= np.linalg.norm(q) <= 1.1)
    st = st and bool(np.isfinite(ok) and ok > 0.5)
    mag = bool(np.all(np.isfinite(b)) and np.all(np.abs(b) <= 1e-4) and 1e-6 <= np.linalg.norm(b) <= 1e-4)
    acc = bool(np.isfinite(v))
    yc = y.copy()
    if not st:
        yc[:4] = fb_st
    if not mag:
        yc[4:7] = held
    if not acc:
        yc[8] = 0.0
    yc[7] = float(st)
    return yc, (st, mag, acc), (b if mag else held)


@pytest.mark.parametrize("compiled", [False, True])
def test_validator_matches_numpy_rules_on_bad_samples(compiled, tmp_path):
    v = _validator()
    assert v.states == ("n_rejected_st", "n_rejected_mag", "n_rejected_acc", "B_x_held", "B_y_held", "B_z_held")
    np.testing.assert_array_equal(v.z0, [0, 0, 0, 2e-5, 0, 0])
    y = symbols(MEAS)
    z = symbols(v.states)
    fb = symbols("qp_0 qp_1 qp_2 qp_3")
    r = v.step(y, z, fallback={"st": fb})
    f = ca.Function("val", [y, z, fb], [r.y, ca.vertcat(*r.valid.values()), r.z_next, r.counters])
    if compiled:
        f = compile_function(f, out_dir=tmp_path).function
    rng = np.random.default_rng(3)
    zk = v.z0.copy()
    bad = [np.nan, np.inf, -np.inf, 2.0, 1e-3]
    for k in range(300):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        yk = np.r_[q, rng.uniform(-3e-5, 3e-5, 3), 1.0, rng.standard_normal()]
        if k % 3:  # corrupt one channel (any, including the flag) with a bad value
            yk[rng.integers(len(MEAS))] = bad[rng.integers(len(bad))]
        fbk = np.array([1.0, 0.0, 0.0, 0.0])
        yc, valid, held_next = _reference(yk, zk[3:], fbk)
        got_y, got_v, got_z, got_c = (np.asarray(a).ravel() for a in f(yk, zk, fbk))
        assert np.all(np.isfinite(got_y)) and np.all(np.isfinite(got_z))
        np.testing.assert_array_equal(got_v, np.array(valid, dtype=float))
        np.testing.assert_allclose(got_y, yc, rtol=0, atol=0)
        np.testing.assert_array_equal(got_z[3:], held_next)
        np.testing.assert_array_equal(got_c, zk[:3] + (1 - np.array(valid, dtype=float)))
        zk = got_z
    assert zk[:3].sum() > 50  # many rejections were counted


def test_select_keeps_nan_of_inactive_modes_out_in_c(tmp_path):
    m = ca.SX.sym("m")
    x = ca.SX.sym("x", 2)
    g = ca.Function("g", [m, x], [select(mode_flags(m, 3), [x, 2 * x, ca.DM([1.0, 2.0])])])
    gc = compile_function(g, out_dir=tmp_path).function
    for fn in (g, gc):
        np.testing.assert_array_equal(np.asarray(fn(2, [np.nan, np.inf])).ravel(), [1.0, 2.0])
        np.testing.assert_array_equal(np.asarray(fn(1, [3.0, 4.0])).ravel(), [6.0, 8.0])
        assert np.isnan(np.asarray(fn(0, [np.nan, 1.0])).ravel()[0])  # the active branch is not hidden


def test_bad_checks_are_refused():
    with pytest.raises(ModelError, match="unknown measurement 'w'"):
        MeasurementValidator([Check("a", ("w",))], MEAS)
    with pytest.raises(ModelError, match="already checked by a"):
        MeasurementValidator([Check("a", ("v",)), Check("b", ("v",))], MEAS)
    with pytest.raises(ModelError, match="flag 'v' is a checked channel of a"):
        MeasurementValidator([Check("a", ("v",)), Check("b", ("ok",), flag="v")], MEAS)
    with pytest.raises(ModelError, match="lower < upper"):
        Check("a", ("v",), 1.0, 0.0)
    with pytest.raises(ModelError, match="norm_range"):
        Check("a", ("v",), norm_range=(2.0, 1.0))


def test_validated_controller_coasts_on_its_own_flag_and_equals_the_raw_one_on_clean_samples(tmp_path):
    """A predictor gated by a sensor flag ``ok``: wrapped, a NaN/Inf sample lowers the flag (coasting);
    on clean samples the wrapped step equals the raw one; the generated C agrees."""
    from emcraft.symbolic import Controller
    from emcraft.symbolic.codegen import export_controller, run_harness
    from emcraft.symbolic.validation import validated

    t, ym, ref = ca.SX.sym("t"), symbols("pos_meas ok"), symbols("gain")
    xh = symbols("x_hat v_hat")
    e = ym[1] * (ym[0] - xh[0])
    zn = ca.vertcat(xh[0] + 0.1 * xh[1] + 0.4 * e, xh[1] + 0.5 * e)
    raw = Controller.build("pred", t=t, z=xh, y_meas=ym, ref=ref, z_next=zn, u=-ref[0] * zn[0], out=e, T=0.1,
                           z0=[0.0, 0.0], commands=["u"], diagnostics=["e_m"])  # fmt: skip
    c = validated(raw, [Check("pos", ("pos_meas",), -5.0, 5.0, unit="m", flag="ok"),
                        Check("gain", ("gain",), 0.0, 10.0, hold=True, initial=1.0)])  # fmt: skip
    assert c.states == ("x_hat", "v_hat", "n_rejected_pos", "n_rejected_gain", "gain_held")
    assert c.diagnostics == ("e_m", "pos_valid", "gain_valid", "n_rejected_pos", "n_rejected_gain")
    n = 200
    tt = np.arange(n) * 0.1
    y = np.column_stack([np.sin(0.2 * tt) + 1.0, np.ones(n)])
    g = np.full(n, 2.0)
    y[20, 0], y[50:100, 0], y[120, 1], g[150:160] = np.nan, np.inf, np.nan, np.nan
    z, zr = c.z0.copy(), raw.z0.copy()
    outs = []
    for k in range(n):
        zn_, u_, o_ = (np.asarray(v).ravel() for v in c.step(tt[k], z, y[k], g[k : k + 1]))
        assert np.all(np.isfinite(np.r_[zn_, u_, o_]))
        bad_pos = not np.isfinite(y[k, 0]) or not np.isfinite(y[k, 1])
        ok = 0.0 if bad_pos else 1.0
        gk = g[k] if np.isfinite(g[k]) else 2.0  # held: the last valid gain
        rz, ru, ro = (np.asarray(v).ravel() for v in raw.step(tt[k], zr, [y[k, 0] if ok else 0.0, ok], [gk]))
        np.testing.assert_allclose(np.r_[zn_[:2], u_, o_[:1]], np.r_[rz, ru, ro], rtol=1e-15, atol=1e-15)
        assert o_[1] == ok
        z, zr = zn_, rz
        outs.append(np.r_[u_, o_, zn_])
    assert z[2] == 1 + 50 + 1 and z[3] == 10
    ex = export_controller(c, tmp_path, units={"*": "-"}, notes={"*": "test signal"})
    got = run_harness(ex, np.column_stack([tt, y, g]))
    np.testing.assert_allclose(got[:, 1:], np.array(outs), rtol=1e-14, atol=1e-14)


def test_shared_flag_is_set_when_every_check_passes():
    v = MeasurementValidator(
        [Check("sun", ("B_x",), -1, 1, flag="ok"), Check("earth", ("B_y",), -1, 1, flag="ok")], MEAS
    )
    y, z = symbols(MEAS), symbols(v.states)
    f = ca.Function("f", [y, z], [v.step(y, z).y[MEAS.index("ok")]])
    cases = [(0, 0, 1, 1), (np.nan, 0, 1, 0), (0, np.inf, 1, 0), (0, 0, 0, 0), (0, 0, np.nan, 0), (0, 0, np.inf, 0)]
    for bx, by, ok, want in cases:
        assert float(f([1, 0, 0, 0, bx, by, 0, ok, 0], [0, 0])) == want
