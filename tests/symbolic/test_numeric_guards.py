"""Numerical robustness: attitude determination on ill-conditioned but well-posed problems (single call
vs batch vs a numpy SVD of B computed here), the CasADi Kepler solver up to e -> 1, parameter overrides
checked as the builders check them."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from emcraft.sim import integrate
from emcraft.symbolic import InertiaError, InputError
from emcraft.symbolic import determination as D
from emcraft.symbolic.attitude import dcm_from_quat, quat_from_dcm
from emcraft.symbolic.orbits import kepler_elliptic
from emcraft.symbolic.rigid_body import rigid_body_model

METHODS = ("wahba_svd", "quest", "esoq2", "davenport_q")


def _angle(q1, q2):
    R = dcm_from_quat(q1) @ dcm_from_quat(q2).T
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(np.arctan2(np.linalg.norm(v), 0.5 * (np.trace(R) - 1)))


def _svd_reference(b, r, w):
    """Optimal rotation from numpy's SVD of B = sum w b r^T, and the conditioning (s2 + d s3) / s1 of the
    problem (the smallest eigenvalue of the Fisher matrix over the largest singular value)."""
    B = np.einsum("k,ki,kj->ij", w, b, r)
    U, s, Vt = np.linalg.svd(B)
    d = np.linalg.det(U) * np.linalg.det(Vt)
    return quat_from_dcm(U @ np.diag([1.0, 1.0, d]) @ Vt), (s[1] + d * s[2]) / s[0]


def _problem(seed, m, kind):
    rng = np.random.default_rng(seed)
    r = rng.standard_normal((m, 3))
    r /= np.linalg.norm(r, axis=1)[:, None]
    if kind == 1:  # directions clustered in a narrow cone
        r[1:] = r[0] + 10 ** rng.uniform(-3.5, -2) * rng.standard_normal((m - 1, 3))
        r /= np.linalg.norm(r, axis=1)[:, None]
    w = 10 ** rng.uniform(-8 if kind == 2 else 0, 0, m)  # kind 2: weights over eight decades
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    b = r @ dcm_from_quat(q).T + 1e-6 * rng.standard_normal((m, 3))
    b /= np.linalg.norm(b, axis=1)[:, None]
    return b, r, w


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 6), st.integers(0, 2))
def test_single_batch_and_svd_reference_agree_on_well_posed_problems(seed, m, kind):
    b, r, w = _problem(seed, m, kind)
    q_ref, cond = _svd_reference(b, r, w)
    assume(cond >= 1e-4)  # well posed: round-off in B moves the solution by < ~1e-12 rad
    for name in METHODS:
        f = getattr(D, name)
        q_single = f(b, r, w)
        q_batch = f(b[None], r[None], w[None])[0]
        assert _angle(q_single, q_batch) <= 1e-10, name
        assert _angle(q_single, q_ref) <= 1e-10, name


def test_ill_conditioned_weights_single_svd_matches_batch():
    """Weights over ten decades (the single call used to square the conditioning through B^T B)."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(40):
        b, r, _ = _problem(int(rng.integers(1 << 30)), 4, 0)
        w = np.array([1.0, 1e-3, 1e-6, 1e-10])
        q_ref, cond = _svd_reference(b, r, w)
        if cond < 1e-5:
            continue
        worst = max(
            worst, _angle(D.wahba_svd(b, r, w), q_ref), _angle(D.wahba_svd(b[None], r[None], w[None])[0], q_ref)
        )
    assert worst <= 1e-10


def test_unobservable_problems_are_the_only_refusals():
    r = np.array([[1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    for name in METHODS:
        with pytest.raises(D.ObservabilityError, match="v_"):
            getattr(D, name)(r, r, [1.0, 1.0, 1.0])
        with pytest.raises(D.ObservabilityError, match="v_"):
            getattr(D, name)(r[None], r[None], np.ones((1, 3)))


def test_quest_newton_stops_at_its_round_off_floor():
    """Near-degenerate top eigenvalues (directions clustered in a narrow cone): the batch Newton used to
    raise ConvergenceError on steps of 1e-11 (round-off); it must return what the SVD returns."""
    rng = np.random.default_rng(11)
    done = 0
    for _ in range(200):
        b, r, w = _problem(int(rng.integers(1 << 30)), 5, 1)
        q_ref, cond = _svd_reference(b, r, w)
        if cond < 1e-7:
            continue
        q = D.quest(b[None], r[None], w[None])[0]  # must not raise
        assert _angle(q, q_ref) <= 1e-12 / cond
        done += 1
    assert done > 50


def test_casadi_kepler_converges_up_to_e_near_one():
    M, e = ca.SX.sym("M"), ca.SX.sym("e")
    f = ca.Function("kep", [M, e], [kepler_elliptic(M, e)])
    Ms = np.r_[0.0, 1e-12, 1e-9, 1e-6, 1e-3, np.linspace(0.01, np.pi, 60), -0.5, 7.0]
    for ev in (0.0, 0.3, 0.7, 0.9, 0.99, 0.999, 0.9999, 0.99999, 1 - 1e-7, 1 - 1e-10):
        E_ca = np.asarray(f(Ms[None, :], ev)).ravel()
        E_np = kepler_elliptic(Ms, np.full_like(Ms, ev))
        np.testing.assert_allclose(E_ca, E_np, atol=1e-12)  # rad
        np.testing.assert_allclose(E_ca - ev * np.sin(E_ca), Ms, atol=1e-12)  # Kepler's equation itself
    with pytest.raises(InputError, match="e: kepler_elliptic needs an ellipse"):
        kepler_elliptic(M, 1.2)


@pytest.mark.parametrize(
    "p, match",
    [
        ({"J_B_yy": -200.0}, "not positive definite"),
        ({"J_B_zz": 400.0}, "triangle inequality"),
        ({"J_B_xy": 150.0}, "p: J_B of rigid_body"),
    ],
)
def test_parameter_overrides_checked_like_the_builder(p, match):
    m = rigid_body_model()
    with pytest.raises(InertiaError, match=match):
        integrate(m, [0.0, 1.0], [1.0, 0, 0, 0, 0, 0, 0], p=p)
    with pytest.raises(InertiaError, match=match):
        m.p(p)
