"""The exact runtime LP for any thruster layout against cvxpy + Clarabel (the reference optimum).

Layouts: the 8-thruster Walsh set (closed form), a tilted Walsh set (thrust-vector errors of 3 deg), 12
thrusters on a box (axis-aligned: degenerate, several optima per demand) and tilted, the Walsh set with each
thruster removed (7 thrusters, not positively spanning: ``partial``, on-off range from 0), random layouts of
7 to 12 thrusters. Demands are random directions at random fractions (0.05-1.6) of their largest feasible
scale, plus pairs at 0.999 / 1.001 of it.
"""

import casadi as ca
import numpy as np
import pytest

from emcraft.design.allocation import AllocationProblem
from emcraft.symbolic import DesignError, InfeasibleAllocation, ShapeError, round_trip
from emcraft.symbolic.allocation import FLAG_MET, FLAG_NONFINITE, FLAG_SCALED, Allocator
from emcraft.symbolic.thrusters import box12_layout, check_six_dof, walsh_layout, wrench_matrix

U_MIN, U_MAX = 10e-6, 1000e-6
DIR = np.array([0.41, 0.57, 0.71]) / np.linalg.norm([0.41, 0.57, 0.71])
WALSH = walsh_layout([2.5, 0.45, 0.2], -DIR, U_MIN, U_MAX)
SCALE = np.r_[1e-3, 1e-3, 1e-3, 5e-4, 5e-4, 5e-4]


def _tilt(d, deg, rng):
    dd = d + np.deg2rad(deg) * rng.standard_normal(d.shape)
    return dd / np.linalg.norm(dd, axis=1, keepdims=True)


def _random_layout(n, rng):
    """Random positions in a 2 m cube and random directions, kept when positively spanning with margin (a
    positive null vector within a factor 10: the zero wrench well inside the 10-1000 uN envelope)."""
    while True:
        r, d = rng.uniform(-1, 1, (n, 3)), rng.standard_normal((n, 3))
        B = wrench_matrix(r, d / np.linalg.norm(d, axis=1, keepdims=True))
        try:
            if check_six_dof(B).max() <= 10.0:
                return B
        except DesignError:
            continue


def _layouts():
    rng = np.random.default_rng(2026)
    box = box12_layout([1.0, 0.6, 0.4], U_MIN, U_MAX)
    r, d = box.r_B, box.d_B
    out = {
        "walsh": (WALSH.B, U_MIN, False),
        "walsh_tilted": (wrench_matrix(WALSH.r_B, _tilt(WALSH.d_B, 3.0, rng)), U_MIN, False),
        "box12": (wrench_matrix(r, d), U_MIN, False),
        "box12_tilted": (wrench_matrix(r, _tilt(d, 2.0, rng)), U_MIN, False),
    }
    for j in range(8):
        out[f"walsh_minus_{j}"] = (np.delete(WALSH.B, j, axis=1), 0.0, True)
    for n in (7, 9, 10, 12):
        out[f"random_{n}"] = (_random_layout(n, rng), U_MIN, False)
    return out


LAYOUTS = _layouts()


def _demands(A, n, seed):
    rng = np.random.default_rng(seed)
    Dd = rng.standard_normal((n, 6)) * SCALE
    sm = A.max_scale(Dd)
    keep = (sm > 0) & np.isfinite(sm)
    Dd, sm = Dd[keep], sm[keep]
    frac = rng.uniform(0.05, 1.6, Dd.shape[0])
    frac[: min(6, frac.size)] = [0.999, 1.001, 0.999, 1.001, 0.999, 1.001][: min(6, frac.size)]
    return Dd * (sm * frac)[:, None], frac


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_runtime_lp_equals_clarabel_and_flags_every_infeasible_demand(name):
    B, lo, partial = LAYOUTS[name]
    n_dem = 200 if name.startswith("walsh_minus") else 90  # minus: ~1/5 of directions feasible at all
    A = Allocator.from_matrix(B, lo, U_MAX, partial=partial)
    assert (A.w is not None) == (name == "walsh")
    lp = AllocationProblem(B, lo, U_MAX, "propellant", partial=partial)
    V, frac = _demands(A, n_dem, seed=len(name))
    F = A.function("propellant").map(V.shape[0])
    u, s, res, flag = (np.asarray(x) for x in F(V.T))
    u, s, res, flag = u.T, s.ravel(), res.T, flag.ravel()
    unique = A.w is not None or A.exact_lp_size()["degenerate_vertices"] == 0
    n_feas = n_inf = 0
    for v, uu, ff, fr in zip(V, u, flag, frac):
        try:
            uc = lp.solve(v)
        except InfeasibleAllocation:
            assert ff == FLAG_SCALED, f"{name}: Clarabel infeasible, runtime flag {ff} (fraction {fr:.4f})"
            n_inf += 1
            continue
        assert ff == FLAG_MET, f"{name}: Clarabel feasible, runtime flag {ff} (fraction {fr:.4f})"
        n_feas += 1
        # same optimal cost; same thrusts where the optimum is unique; always feasible and exact
        assert abs(uu.sum() - uc.sum()) <= 1e-9 * uc.sum()
        if unique:
            assert np.abs(uu - uc).max() <= 1e-9 * np.abs(uc).max()
        np.testing.assert_allclose(B @ uu, v, rtol=0, atol=1e-12 * np.abs(B).max() * U_MAX)
    assert n_feas >= 5 and n_inf >= 5
    assert np.all(frac[flag == FLAG_MET] <= 1.0) and np.all(frac[flag == FLAG_SCALED] >= 1.0)
    # saturation: scale = Clarabel's LP max s, the scaled demand is met inside the range, residual (1 - s) v
    assert u.min() >= lo and u.max() <= U_MAX
    np.testing.assert_allclose(res, V * (1 - s)[:, None], rtol=0, atol=1e-15 * np.abs(V).max())
    np.testing.assert_allclose(u @ B.T, V * s[:, None], rtol=0, atol=1e-12 * np.abs(B).max() * U_MAX)
    out = np.flatnonzero(flag == FLAG_SCALED)[:12]
    s_ref = np.array([lp.max_scale(V[i]) for i in out])
    np.testing.assert_allclose(s[out], s_ref, rtol=1e-9)
    np.testing.assert_allclose(A.max_scale(V[out]) * frac[out], 1.0, rtol=1e-12)


def test_degenerate_box_layout_returns_an_optimal_vertex_and_is_deterministic():
    B, lo, _ = LAYOUTS["box12"]
    A = Allocator.from_matrix(B, lo, U_MAX)
    size = A.exact_lp_size()
    assert size["degenerate_vertices"] > 0 and size["bases"] < 924  # parallel thrusters: singular subsets
    V, frac = _demands(A, 40, seed=9)
    u1 = A(V)[0]
    u2 = np.asarray(A.function().map(V.shape[0])(V.T)[0]).T
    np.testing.assert_array_equal(u1, u2)
    # a vertex: at least N - 6 thrusters at a bound
    at_bound = ((u1 <= lo + 1e-12 * U_MAX) | (u1 >= U_MAX * (1 - 1e-12))).sum(axis=1)
    assert np.all(at_bound[frac <= 1] >= 6)


@pytest.mark.parametrize("name", ["box12_tilted", "walsh_minus_3", "random_9"])
def test_generated_c_equals_the_casadi_vm(name):
    B, lo, partial = LAYOUTS[name]
    A = Allocator.from_matrix(B, lo, U_MAX, partial=partial)
    assert round_trip(A.function("propellant"), n_samples=20, scale=1e-3) <= 1e-12


def test_non_finite_demand_is_flagged_and_never_reaches_the_thrusters():
    B, lo, _ = LAYOUTS["box12_tilted"]
    A = Allocator.from_matrix(B, lo, U_MAX)
    F = A.function("propellant")
    u0 = np.asarray(F(np.zeros(6))[0]).ravel()
    for bad in (np.nan, np.inf, -np.inf):
        u, s, res, flag = F(np.r_[1e-4, bad, 0, 0, 0, 0])
        assert float(flag) == FLAG_NONFINITE and float(s) == 0.0
        np.testing.assert_array_equal(np.asarray(u).ravel(), u0)
        assert np.all(np.asarray(res) == 0)
    # Walsh closed form too
    u, s, res, flag = Allocator.from_layout(WALSH).function("propellant")(np.full(6, np.nan))
    assert float(flag) == FLAG_NONFINITE and np.all(np.isfinite(np.asarray(u)))


def test_law_fuses_into_sx_expressions():
    B, lo, _ = LAYOUTS["random_9"]
    A = Allocator.from_matrix(B, lo, U_MAX)
    v = ca.SX.sym("v", 6)
    u, s = A.expression(v)
    g = ca.Function("g", [v], [ca.sum1(u), s])
    V, _ = _demands(A, 5, seed=3)
    for vv in V:
        uu, ss, _ = A(vv)
        tot, sg = g(vv)
        assert float(tot) == pytest.approx(uu.sum(), rel=1e-14) and float(sg) == pytest.approx(ss, rel=1e-15)


def test_bad_layouts_raise_typed_errors_naming_the_fix():
    rng = np.random.default_rng(4)
    with pytest.raises(DesignError, match="B: 6 thrusters; unilateral thrusters need at least 7"):
        Allocator.from_matrix(WALSH.B[:, :6], U_MIN, U_MAX)
    with pytest.raises(ShapeError, match=r"B: expected a \(6, N\)"):
        Allocator.from_matrix(WALSH.B[:5], U_MIN, U_MAX)
    r = np.c_[np.linspace(-1, 1, 9), np.zeros(9), np.zeros(9)]
    with pytest.raises(DesignError, match="rank 2 < 6"):
        Allocator.from_matrix(wrench_matrix(r, np.tile([0.0, 1.0, 0.0], (9, 1))), U_MIN, U_MAX)
    with pytest.raises(DesignError, match="do not positively span R\\^6.*partial=True"):
        Allocator.from_matrix(np.delete(WALSH.B, 2, axis=1), U_MIN, U_MAX)
    with pytest.raises(DesignError, match="do not positively span"):
        AllocationProblem(np.delete(WALSH.B, 2, axis=1), U_MIN, U_MAX)
    with pytest.raises(DesignError, match="even the zero wrench is infeasible"):
        Allocator.from_matrix(np.delete(WALSH.B, 2, axis=1), U_MIN, U_MAX, partial=True)
    part = Allocator.from_matrix(np.delete(WALSH.B, 2, axis=1), 0.0, U_MAX, partial=True)
    for law in ("bias", "euclidean"):
        with pytest.raises(DesignError, match="law 'propellant'"):
            part.function(law)
    gen = Allocator.from_matrix(_random_layout(8, rng), U_MIN, U_MAX)
    with pytest.raises(DesignError, match="Walsh layout.*AllocationProblem"):
        gen.function("euclidean")
    with pytest.raises(DesignError, match="narrow"):
        Allocator.from_matrix(LAYOUTS["box12_tilted"][0], 0.9e-3, 1e-3)
