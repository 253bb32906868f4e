"""ch12-all-propulsion: quick mode passes; the truth, the fused controller and the multi-rate logic behave as stated."""

import numpy as np
import pytest

from emcraft.studies.ch12_all_propulsion import Config, all_propulsion_truth, attitude_errors, design
from emcraft.studies.framework import run_study
from emcraft.studies.goce.data import goce_inertia
from emcraft.symbolic.rigid_body import gravity_gradient_coefficients


@pytest.fixture(scope="module")
def designed():
    return design(Config.quick())


def test_stiffness_is_gravity_gradient_plus_weathercock(designed):
    """Pitch is unstable (GOCE, kP < 0): k_pitch = 3 n^2 (J3 - J1) - D0 x_cp (aero restoring), in N m/rad."""
    cfg = Config.quick()
    n, D0 = designed["orbit"]["n"], designed["orbit"]["drag_mean"]
    J = np.diag(goce_inertia())
    assert gravity_gradient_coefficients(goce_inertia())[1] < 0
    k = designed["stiffness"]
    x_cp = -cfg.r_cp_B[0]
    assert k[1] == pytest.approx(3 * n**2 * (J[2] - J[0]) - D0 * x_cp, rel=2e-2)
    assert k[2] == pytest.approx(-(n**2) * (J[1] - J[0]) - D0 * x_cp, rel=2e-2)
    assert k[0] == pytest.approx(-4 * n**2 * (J[1] - J[2]), rel=5e-2)


def test_controller_releases_torque_on_the_attitude_grid(designed):
    """The attitude torque changes only on ticks 5k + 4 (applied from 5k + 5 with the one-tick delay)."""
    ctrl = designed["controller"]
    z = ctrl.z0.copy()
    y = np.r_[0.0, 0.0, 0.0, np.cos(5e-5), np.sin(5e-5), 0.0, 0.0]  # 100 urad roll error measured
    changes = []
    tau_prev = None
    for i in range(12):
        z, u, out = (np.asarray(v).ravel() for v in ctrl.step(i * ctrl.T, z, y, []))
        tau = out[4:7]
        if tau_prev is not None and np.any(tau != tau_prev):
            changes.append(i)
        tau_prev = tau
    assert changes == [4, 9]


def test_truth_wrench_enters_the_attitude(designed):
    """A micro-thrust pattern whose wrench is a pure roll torque accelerates roll only (frames and B)."""
    cfg = Config.quick()
    alloc = designed["alloc"]
    tr = all_propulsion_truth(cfg, designed["orbit"], alloc.B)
    u_mt, s, _ = alloc(np.r_[0, 0, 0, 1e-4, 0, 0], "propellant")
    x = np.zeros(tr.nx)
    x[0] = 1.0
    x[tr.states.index("F_thr")] = designed["orbit"]["drag_mean"]
    u0 = np.r_[0.0, 0.0, alloc(np.zeros(6), "propellant")[0]]
    u1 = np.r_[0.0, 0.0, u_mt]
    d = np.asarray(tr.dynamics(0.0, x, u1, np.zeros(tr.nw), tr.p()) - tr.dynamics(0.0, x, u0, np.zeros(tr.nw), tr.p()))
    d = d.ravel()
    J = goce_inertia()
    np.testing.assert_allclose(d[4:7], np.linalg.solve(J, [1e-4, 0, 0]), rtol=1e-9, atol=1e-15)


def test_attitude_errors_small_angle():
    th = np.array([[1e-5, -2e-5, 3e-5]])
    q = np.c_[np.cos(np.linalg.norm(th) / 2), th / np.linalg.norm(th) * np.sin(np.linalg.norm(th) / 2)]
    np.testing.assert_allclose(attitude_errors(-q), th, rtol=1e-9)


def test_quick_study(tmp_path):
    s = run_study("ch12-all-propulsion", quick=True, out_dir=tmp_path)
    assert s["passed"], [c for c in s["claims"] if not c["passed"]]
    m = s["metrics"]
    assert m["asd_ratio_worst"]["value"] < 1.0
    assert 10.0 * (1 - 1e-9) <= m["micro_min_uN"]["value"] and m["micro_max_uN"]["value"] <= 1000.0
    assert m["lp_over_bias_total"]["value"] < 1.0
    assert m["stepped_vs_fused_rel"]["value"] <= 1e-9
    assert len(list(tmp_path.glob("*.png"))) >= 2


def test_out_of_envelope_demand_is_scaled_and_reported(designed):
    """A 0.2 rad yaw error asks for more torque than the assembly has: the runtime law scales the demand
    (s < 1, reported in the diagnostics), keeps its direction and every command stays in [u_min, u_max]."""
    cfg = Config.quick()
    ctrl, alloc = designed["controller"], designed["alloc"]
    z = ctrl.z0.copy()
    y = np.r_[0.0, 0.0, 0.0, np.cos(0.1), 0.0, 0.0, np.sin(0.1)]
    for i in range(5):
        z, u, out = (np.asarray(v).ravel() for v in ctrl.step(i * ctrl.T, z, y, []))
    s, v_B, u_mt = out[0], out[1:7], u[2:]
    assert s < 0.5
    assert np.all(u_mt >= cfg.u_min * (1 - 1e-9)) and np.all(u_mt <= cfg.u_max * (1 + 1e-9))
    np.testing.assert_allclose(alloc.B @ u_mt, s * v_B, atol=1e-12 * np.abs(v_B).max())
    assert s == pytest.approx(float(alloc.max_scale(v_B)[0]), rel=1e-9)
