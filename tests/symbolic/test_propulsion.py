"""Tsiolkovsky, delta-V budgets, reliability (Canuto et al. 2018, Sec 9.1-9.2)."""

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import InputError
from emcraft.symbolic.propulsion import (
    FIT,
    burn_time,
    delta_v,
    delta_v_budget,
    exhaust_velocity,
    k_out_of_n,
    mass_flow,
    mttf,
    parallel,
    propellant_mass,
    reliability,
    series,
)
from emcraft.symbolic.thrusters import single_failure_tolerance, walsh_layout


def test_rocket_equation_hand_values():
    # Isp 300 s, 1000 kg -> 800 kg: 300 * 9.80665 * ln(1.25) = 656.4872 m/s (hand computed)
    assert delta_v(300.0, 1000.0, 800.0) == pytest.approx(656.4872, abs=1e-3)
    assert propellant_mass(656.4872, 1000.0, 300.0) == pytest.approx(200.0, abs=1e-3)
    assert exhaust_velocity(300.0) == pytest.approx(2941.995, abs=1e-9)
    # mass flow of a 20 mN ion thruster at Isp 3000 s: 0.02 / 29419.95 = 6.798e-7 kg/s
    assert mass_flow(0.02, 3000.0) == pytest.approx(6.7981e-7, rel=1e-4)
    assert burn_time(10.0, 1000.0, 1.0, 220.0) == pytest.approx(
        propellant_mass(10.0, 1000.0, 220.0) / mass_flow(1.0, 220.0)
    )
    # CasADi path and its derivative d(dv)/d(mf) = -Isp g0 / mf
    mf = ca.SX.sym("mf")
    f = ca.Function("g", [mf], [ca.jacobian(delta_v(300.0, 1000.0, mf), mf)])
    assert float(f(800.0)) == pytest.approx(-300 * 9.80665 / 800, rel=1e-14)


def test_budget_composes_like_the_total():
    b = delta_v_budget({"injection": 50.0, "drag make-up": 120.0, "deorbit": 30.0}, 1050.82, 220.0, margin=0.1)
    assert b.dv_total == pytest.approx(220.0)
    assert b.propellant == pytest.approx(propellant_mass(220.0, 1050.82, 220.0), rel=1e-12)
    assert b.m_final == pytest.approx(1050.82 - b.propellant)
    assert len(b.per_item) == 3 and b.per_item[0] > 0
    with pytest.raises(InputError, match="at least one"):
        delta_v_budget({}, 1000.0, 220.0)
    with pytest.raises(InputError, match="final mass cannot exceed"):
        delta_v(300.0, 800.0, 1000.0)
    with pytest.raises(InputError, match="> 0"):
        delta_v(-1.0, 1000.0, 800.0)


def test_reliability_figures():
    assert series(0.9, 0.9) == pytest.approx(0.81)
    assert parallel(0.9, 0.9) == pytest.approx(0.99)
    assert k_out_of_n(0.9, 2, 3) == pytest.approx(0.972)  # 3 * 0.81 * 0.1 + 0.729
    assert k_out_of_n(0.9, 3, 3) == pytest.approx(series(0.9, 0.9, 0.9))
    assert k_out_of_n(0.9, 1, 3) == pytest.approx(parallel(0.9, 0.9, 0.9))
    lam = 500 * FIT
    year = 365.25 * 86400
    assert reliability(lam, 5 * year) == pytest.approx(np.exp(-500e-9 * 5 * 8766), rel=1e-12)
    assert mttf(lam) == pytest.approx(1 / lam)
    with pytest.raises(InputError, match="probability"):
        series(1.2)
    with pytest.raises(InputError, match="0 <= k <= n"):
        k_out_of_n(0.9, 4, 3)


def test_walsh_layout_is_not_single_failure_tolerant():
    d = np.array([0.41, 0.57, 0.71]) / np.linalg.norm([0.41, 0.57, 0.71])
    L = walsh_layout([2.5, 0.45, 0.2], -d, 10e-6, 1e-3)
    assert not single_failure_tolerant_any(L.B)


def single_failure_tolerant_any(B):
    return bool(np.any(single_failure_tolerance(B)))
