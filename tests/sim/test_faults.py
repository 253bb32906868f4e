"""Sensor bursts of NaN/Inf in the closed loop: a validating controller coasts and recovers, a naive one
makes the engine stop with a typed error; the engine itself accepts non-finite measurements."""

import casadi as ca
import numpy as np
import pytest

from emcraft.sim import ClosedLoop, white_noise_sensor
from emcraft.sim.faults import with_bursts
from emcraft.symbolic import Controller, InputError, NonFiniteError, symbols
from emcraft.symbolic.validation import Check, MeasurementValidator

from .loops import double_integrator

BURSTS = [(2.0, 2.1, np.nan), (5.0, 10.0, np.inf), (12.0, 12.1, -np.inf)]


def _pd(validated: bool):
    """PD on a position measurement with a predictor (x_hat, v_hat); the validator gates the correction."""
    T = 0.1
    t, ym, ref = ca.SX.sym("t"), symbols("pos_meas"), symbols("pos_ref")
    val = MeasurementValidator([Check("pos", ("pos_meas",), -10.0, 10.0, unit="m")], ("pos_meas",))
    xh = symbols("x_hat v_hat u_prev")
    zv = symbols(val.states) if validated else ca.SX(0, 1)
    if validated:
        r = val.step(ym, zv, fallback={"pos": xh[0:1]})
        y, gate, zv_next, cnt = r.y[0], r.valid["pos"], r.z_next, r.counters
    else:
        y, gate, zv_next, cnt = ym[0], 1.0, ca.SX(0, 1), ca.SX(0, 1)
    e = gate * (y - xh[0])
    x_n = xh[0] + T * xh[1] + 0.5 * e
    v_n = xh[1] + T * xh[2] / 2.0 + 1.0 * e
    u = -2.0 * (x_n - ref[0]) - 3.0 * v_n
    return Controller.build(
        "pd_val" if validated else "pd_raw", t=t, z=ca.vertcat(xh, zv), y_meas=ym, ref=ref,
        z_next=ca.vertcat(x_n, v_n, u, zv_next), u=u, out=ca.vertcat(gate, cnt), T=T,
        z0=np.r_[0.0, 0.0, 0.0, np.zeros(len(val.states) if validated else 0)], commands=["force"],
        diagnostics=["pos_valid"] + (list(val.counter_names) if validated else []),
    )  # fmt: skip


def _loop(ctrl):
    sens = with_bursts(
        white_noise_sensor("possens", ["pos_out"], 1e-3, 0.1, outputs=["pos_meas"]), {"pos_meas": BURSTS}
    )
    return ClosedLoop(double_integrator(), ctrl, [sens], None, substeps=1)


@pytest.mark.parametrize("mode", ["fused", "split"])
def test_validated_controller_coasts_through_bursts_and_recovers(mode):
    kw = dict(x0={"pos": 0.5}, ref=[0.0], seed=3)
    ds = _loop(_pd(True)).simulate(40.0, mode=mode, **kw)
    t = ds["time"].values
    ym = ds["y_meas"].sel(y_meas_channel="pos_meas").values
    assert np.sum(~np.isfinite(ym)) == 1 + 50 + 1  # the bursts reached the controller
    assert np.all(np.isfinite(ds["u"].values)) and np.all(np.isfinite(ds["z"].values))
    valid = ds["out"].sel(out_channel="pos_valid").values
    np.testing.assert_array_equal(valid == 0, ~np.isfinite(ym))
    assert ds["out"].sel(out_channel="n_rejected_pos").values[-1] == 52
    # recovery: the same loop without bursts is within 1 mm after 20 s
    clean = ClosedLoop(double_integrator(), _pd(True), [white_noise_sensor("possens", ["pos_out"], 1e-3, 0.1,
                       outputs=["pos_meas"])], None, substeps=1).simulate(40.0, mode=mode, **kw)  # fmt: skip
    pos, pos_c = ds["x"].sel(x_channel="pos").values, clean["x"].sel(x_channel="pos").values
    assert np.max(np.abs(pos - pos_c)[t >= 30.0]) < 1e-3
    assert np.max(np.abs(pos)[t >= 30.0]) < 0.01  # and the regulation requirement (1 cm) holds again


def test_naive_controller_is_stopped_with_a_typed_error():
    with pytest.raises(NonFiniteError, match="went non-finite"):
        _loop(_pd(False)).simulate(10.0, mode="fused", x0={"pos": 0.5}, ref=[0.0])


def test_bad_bursts_are_refused():
    s = white_noise_sensor("possens", ["pos_out"], 1e-3, 0.1, outputs=["pos_meas"])
    with pytest.raises(InputError, match="not outputs of sensor"):
        with_bursts(s, {"vel": [(0.0, 1.0, np.nan)]})
    with pytest.raises(InputError, match="t0 < t1"):
        with_bursts(s, {"pos_meas": [(1.0, 0.0, np.nan)]})
