"""Electric propulsion relations, PWM and PWPF modulation of ON-OFF thrusters, pulse propellant (Sec 9.2)."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from emcraft.symbolic import InputError, round_trip
from emcraft.symbolic.propulsion import (
    electric_efficiency,
    electric_power,
    electric_thrust,
    pulse_propellant,
    pwm_on_time,
    pwpf_model,
    pwpf_static,
    throttle_thrust,
)

G0 = 9.80665


def test_electric_relations_against_published_operating_points():
    # NSTAR (NASA Deep Space 1) full power: 2.3 kW, Isp 3100 s, 92 mN -> total efficiency ~0.61
    assert electric_efficiency(0.092, 3100.0, 2300.0) == pytest.approx(0.092 * 3100 * G0 / 4600, rel=1e-15)
    assert 0.60 < electric_efficiency(0.092, 3100.0, 2300.0) < 0.62
    eta = 0.6
    P = np.array([500.0, 1200.0, 2300.0])
    F = electric_thrust(P, 3100.0, eta)
    np.testing.assert_allclose(F, 2 * eta * P / (3100 * G0), rtol=1e-15)  # jet power F c / 2 = eta P
    np.testing.assert_allclose(electric_power(F, 3100.0, eta), P, rtol=1e-14)
    # at fixed power thrust trades against Isp: F Isp constant
    np.testing.assert_allclose(
        electric_thrust(2300.0, np.array([1000.0, 2000.0, 4000.0]), eta) * [1, 2, 4], 2 * eta * 2300 / (1000 * G0)
    )
    p = ca.SX.sym("P")
    assert float(ca.Function("f", [p], [electric_thrust(p, 3100.0, eta)])(1e3)) == pytest.approx(
        electric_thrust(1e3, 3100.0, eta)
    )
    with pytest.raises(InputError, match="efficiency"):
        electric_thrust(1e3, 3000.0, 1.2)
    with pytest.raises(InputError, match="power"):
        electric_thrust(-1.0, 3000.0, 0.5)


def test_throttle_thrust_off_below_min_and_saturated_above_max():
    F = throttle_thrust(np.array([0.0, 499.9, 500.0, 1150.0, 2300.0, 3000.0]), 3100.0, 0.6, 500.0, 2300.0)
    ref = electric_thrust(np.array([0.0, 0.0, 500.0, 1150.0, 2300.0, 2300.0]), 3100.0, 0.6)
    ref[:2] = 0
    np.testing.assert_allclose(F, ref, rtol=1e-15)
    p = ca.SX.sym("P")
    f = ca.Function("thr", [p], [throttle_thrust(p, 3100.0, 0.6, 500.0, 2300.0)])
    assert round_trip(f, n_samples=10, scale=3000.0) <= 1e-12
    with pytest.raises(InputError, match="p_min"):
        throttle_thrust(1e3, 3100.0, 0.6, 2300.0, 500.0)


def test_pwm_on_time_dead_zone_and_saturation():
    d = np.array([-0.1, 0.0, 0.019, 0.02, 0.5, 1.0, 1.5])
    tau = pwm_on_time(d, 1.0, 1.0, 0.02)
    np.testing.assert_allclose(tau, [0, 0, 0, 0.02, 0.5, 1.0, 1.0], rtol=0, atol=1e-15)
    x = ca.SX.sym("d")
    f = ca.Function("pwm", [x], [pwm_on_time(x, 1.0, 1.0, 0.02)])
    np.testing.assert_allclose([float(f(v)) for v in d], tau, atol=1e-15)
    with pytest.raises(InputError, match="min_on_time"):
        pwm_on_time(0.5, 1.0, 1.0, 2.0)


def _pwpf_reference(r, km, tm, on, off, t_end):
    """Continuous PWPF by event-located integration (scipy solve_ivp): measured steady on/off times."""
    y, x, t, edges = 0, 0.0, 0.0, []
    while t < t_end:
        target = off if y else on

        def ev(_t, s, target=target):
            return s[0] - target

        ev.terminal = True
        sol = solve_ivp(
            lambda _t, s, y=y: [(km * (r - y) - s[0]) / tm], (t, t_end), [x], events=ev, rtol=1e-12, atol=1e-14
        )
        if sol.status != 1:
            break
        t, x = sol.t_events[0][0], target
        y = 1 - y
        edges.append(t)
    e = np.array(edges)
    return e[-2] - e[-3], e[-1] - e[-2]  # the last on, off (edges alternate on, off, ...)


@pytest.mark.parametrize("r", [0.15, 0.3, 0.6, 0.9])
def test_pwpf_static_closed_form_against_event_integration(r):
    km, tm, on, off = 4.0, 0.2, 0.5, 0.1
    st = pwpf_static(r, km, tm, on, off)
    a, b = _pwpf_reference(r, km, tm, on, off, 12 * float(st["t_on"] + st["t_off"]) + 2.0)
    got = sorted([a, b])  # the last two intervals: one on, one off
    np.testing.assert_allclose(got, sorted([float(st["t_on"]), float(st["t_off"])]), rtol=1e-8)
    assert float(st["duty"]) == pytest.approx(float(st["t_on"] / (st["t_on"] + st["t_off"])))


def test_pwpf_dead_zone_saturation_and_discrete_model():
    km, tm, on, off = 4.0, 0.2, 0.5, 0.1
    # dead zone r <= U_on / K_m = 0.125; always on from r >= 1 + U_off / K_m = 1.025 (still pulsing at r = 1)
    st = pwpf_static(np.array([0.1, 0.125, 1.0, 1.03]), km, tm, on, off)
    np.testing.assert_array_equal(st["duty"][[0, 1, 3]], [0.0, 0.0, 1.0])
    assert 0.9 < st["duty"][2] < 1.0
    M = pwpf_model(1e-4, k_m=km, tau_m=tm, u_on=on, u_off=off)
    x, u = ca.SX.sym("x", 2), ca.SX.sym("r")
    step = ca.Function("s", [x, u], [M.F(0, x, u, ca.DM.zeros(0, 1), M.p())])
    X = np.asarray(step.mapaccum(60000)(ca.DM.zeros(2), ca.DM.ones(1, 60000) * 0.4))
    fire = X[1]
    assert set(np.unique(fire)) == {0.0, 1.0}
    ons = np.flatnonzero(np.diff(fire) > 0)
    whole = fire[ons[3] + 1 : ons[-1] + 1]  # whole cycles after the start-up transient
    assert whole.mean() == pytest.approx(float(pwpf_static(0.4, km, tm, on, off)["duty"]), abs=2e-3)
    assert round_trip(M.F, n_samples=10, scale=1.0) <= 1e-12
    with pytest.raises(InputError, match="u_off < u_on"):
        pwpf_model(1e-3, k_m=4.0, tau_m=0.2, u_on=0.1, u_off=0.5)


def test_pulse_propellant():
    m = pulse_propellant(10.0, 100, 1.0, 220.0, 1e-5)
    assert m == pytest.approx(10.0 / (220 * G0) + 1e-3, rel=1e-15)
    with pytest.raises(InputError, match="n_pulses"):
        pulse_propellant(1.0, -1, 1.0, 220.0)
