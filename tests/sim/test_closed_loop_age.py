"""Sample-age channel of a slow sensor: ramps 0, T, 2T, ... and resets at each sample, equal in the three
modes, read by the controller, backward compatible, pickles; bad names and periods raise typed errors."""

import pickle

import casadi as ca
import numpy as np
import pytest

from emcraft.sim import GROUPS, ClosedLoop, Sensor, actuator_model, signal, white_noise_sensor
from emcraft.symbolic import Controller, InputError, ModelError, symbols

from .loops import biased_sensor, double_integrator, pd_controller

RUN = dict(x0=[1.0, 0.0], ref=[0.0], seed=7)
T_BASE = 0.05  # [s]
T_SENS = 0.2  # [s], 4 base ticks


def age_controller(T=0.1):
    """The pd controller of the other tests, plus the sample age read as a measurement and echoed."""
    t, z, ym, ref = ca.SX.sym("t"), symbols("pos_prev"), symbols("pos_meas pos_age"), symbols("pos_ref")
    vel = (ym[0] - z[0]) / T
    uc = -2.0 * (ym[0] - ref[0]) - 4.0 * vel
    return Controller.build(
        "pd_age", t=t, z=z, y_meas=ym, ref=ref, z_next=ym[0], u=uc, out=ca.vertcat(vel, ym[1]), T=T, z0=[1.0],
        commands=["force_cmd"], diagnostics=["vel_est", "age_seen"], delay_steps=1,
    )  # fmt: skip


def age_loop(controller=None, age_channel="pos_age", sensors=None, T=T_BASE):
    """``multirate_loop`` of the other tests (base 0.05 s, controller 0.1 s, biased sensor 0.2 s) + age."""
    sens = Sensor(biased_sensor(T_SENS), T_SENS, wiring={"pos_in": "pos_out"}, age_channel=age_channel)
    act = actuator_model("act", ["force_cmd"], ["force"], tau=0.05, lower=-1.0, upper=1.0, quantum=1e-3)
    ctrl = controller if controller is not None else age_controller()
    sensors = [sens] if sensors is None else sensors
    return ClosedLoop(double_integrator(), ctrl, sensors, act, T=T, substeps=2, process_noise={"force_dist": 0.01})


@pytest.fixture(scope="module")
def loop():
    return age_loop()


@pytest.fixture(scope="module")
def runs(loop):
    # 20 s with a chunk (37) that does not divide the run and is not a multiple of the sensor ratio (4)
    kw = dict(chunk=37, **RUN)
    return (
        loop.simulate(20.0, mode="stepped", **kw),
        loop.simulate(20.0, mode="fused", **kw),
        loop.simulate(20.0, mode="fused", compiled=True, **kw),
    )


def test_age_ramps_and_resets_at_each_sample(runs):
    ds = runs[0]
    age = signal(ds, "pos_age").values
    i = np.arange(age.size)
    np.testing.assert_array_equal(age, (i % 4) * T_BASE)  # 0, T, 2T, 3T, 0, ... [s] exactly
    assert ds["y_meas"].coords["y_meas_unit"].values.tolist()[list(ds["y_meas_channel"].values).index("pos_age")] == "s"
    # the sample changes exactly when the age is 0 and is held while the age grows
    ym = signal(ds, "pos_meas").values
    new = np.r_[True, ym[1:] != ym[:-1]]
    np.testing.assert_array_equal(new, age == 0.0)
    # the controller (0.1 s) reads the age like any measurement: 0 and 0.1 s at its ticks
    seen = signal(ds, "age_seen").values
    np.testing.assert_array_equal(seen[::2], age[::2])
    np.testing.assert_array_equal(seen[1::2], seen[::2])  # diagnostics held between controller ticks


def test_age_equal_in_stepped_fused_vm_and_compiled(runs):
    a, b, c = runs
    for g in GROUPS:
        assert a[g].shape == b[g].shape == c[g].shape
        np.testing.assert_allclose(b[g].values, a[g].values, rtol=0, atol=1e-12, err_msg=g)
        np.testing.assert_allclose(c[g].values, a[g].values, rtol=0, atol=1e-12, err_msg=g)
    for ds in (b, c):  # the age itself is bit-identical
        np.testing.assert_array_equal(signal(ds, "pos_age").values, signal(a, "pos_age").values)
    # decimated logs: every 3rd tick of the same run
    d = age_loop().simulate(20.4, mode="fused", log_every=3, **RUN)
    np.testing.assert_array_equal(signal(d, "pos_age").values, (np.arange(0, 408, 3) % 4) * T_BASE)


def test_age_channel_changes_nothing_else(runs):
    """The same loop without the channel (the pd controller of the other tests) logs the same numbers."""
    sens = Sensor(biased_sensor(T_SENS), T_SENS, wiring={"pos_in": "pos_out"})
    act = actuator_model("act", ["force_cmd"], ["force"], tau=0.05, lower=-1.0, upper=1.0, quantum=1e-3)
    plain = ClosedLoop(double_integrator(), pd_controller(), [sens], act, T=T_BASE, substeps=2,
                       process_noise={"force_dist": 0.01})  # fmt: skip
    assert plain.measurements == ("pos_meas",)
    p = plain.simulate(20.0, mode="fused", chunk=37, **RUN)
    a = runs[1]
    for g in ("x", "y", "z", "u", "u_applied"):
        np.testing.assert_array_equal(p[g].values, a[g].values, err_msg=g)
    np.testing.assert_array_equal(signal(p, "pos_meas").values, signal(a, "pos_meas").values)
    assert a.attrs["n_steps"] == p.attrs["n_steps"] == 400


def test_single_rate_sensor_age_is_zero_and_loop_pickles():
    sens = Sensor(biased_sensor(T_BASE), T_BASE, wiring={"pos_in": "pos_out"}, age_channel="pos_age")
    loop = age_loop(age_controller(T_BASE), sensors=[sens])
    assert loop.measurements == ("pos_meas", "pos_age")
    a = loop.simulate(2.0, mode="fused", **RUN)
    assert np.all(signal(a, "pos_age").values == 0.0)
    b = pickle.loads(pickle.dumps(loop))
    assert b.sensors[0].age_channel == "pos_age"
    np.testing.assert_array_equal(b.simulate(2.0, mode="fused", **RUN)["y_meas"].values, a["y_meas"].values)


def test_age_channel_bad_input():
    with pytest.raises(ModelError, match=r"age_channel: 'pos_meas' is already an output of the sensor model"):
        Sensor(biased_sensor(T_SENS), T_SENS, wiring={"pos_in": "pos_out"}, age_channel="pos_meas")
    with pytest.raises(InputError, match="age_channel: expected a non-empty channel name"):
        Sensor(biased_sensor(T_SENS), T_SENS, wiring={"pos_in": "pos_out"}, age_channel="")
    with pytest.raises(InputError, match="age_channel: expected a non-empty channel name"):
        Sensor(biased_sensor(T_SENS), T_SENS, wiring={"pos_in": "pos_out"}, age_channel=3)
    # clash with another sensor's measurement, with a truth output
    other = white_noise_sensor("vs", ["vel_out"], 1e-3, T_BASE, outputs=["pos_age"])
    with pytest.raises(ModelError, match=r"age_channel: 'pos_age' clashes with an existing channel"):
        age_loop(sensors=[other, age_loop().sensors[0]])
    with pytest.raises(ModelError, match=r"age_channel: 'pos_age' clashes with an existing channel"):
        age_loop(sensors=[age_loop().sensors[0], other])
    with pytest.raises(ModelError, match=r"age_channel: 'vel_out' clashes with an existing channel"):
        age_loop(age_channel="vel_out")
    # sensor period not an integer multiple of the base period
    slow = Sensor(biased_sensor(0.15), 0.15, wiring={"pos_in": "pos_out"}, age_channel="pos_age")
    with pytest.raises(ModelError, match="period 0.15 s is not an integer multiple of the base period T = 0.1 s"):
        age_loop(sensors=[slow], T=0.1)
