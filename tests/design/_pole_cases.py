"""Seeded random pole-placement problems and the references that solve them (python-control, scipy).

Every case is solvable by construction: ``A = A_cl0 + B K0`` with ``K0`` respecting the mask and ``A_cl0``
having exactly the requested spectrum (a random similarity of a diagonal, real 2x2 rotation-scaling or
Jordan block), so ``K0`` itself reaches the poles; the references only tell how well-conditioned the
problem is.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment
from scipy.signal import place_poles

KINDS = ("dense", "chain", "repeated", "complex", "mimo-mask", "mimo-exact", "mimo-full")


@dataclass(frozen=True)
class Case:
    kind: str
    n: int
    A: np.ndarray
    B: np.ndarray
    gamma: np.ndarray
    mask: np.ndarray | None
    K0: np.ndarray | None = None


def rel_error(A_cl, gamma) -> float:
    """Relative eigenvalue error ``max |achieved - requested| / |gamma|``, achieved paired to requested by an
    optimal assignment; a cluster of repeated requested poles is compared through the mean of its achieved
    eigenvalues (the mean of a perturbed Jordan block is accurate to round-off, its members are not)."""
    gamma = np.asarray(gamma)
    req = (1 - gamma).astype(complex)
    ach = np.linalg.eigvals(A_cl)
    r, c = linear_sum_assignment(np.abs(req[:, None] - ach[None, :]))
    paired = ach[c[np.argsort(r)]]
    err = 0.0
    for i in range(req.size):
        grp = np.abs(req - req[i]) <= 1e-12
        err = max(err, abs(paired[grp].mean() - req[i]) / abs(gamma[i]))
    return float(err)


def complementary_pair(f, zeta, T):
    """Independent of emcraft: ``1 - exp(s T)`` for ``s = 2 pi f (-zeta +- j sqrt(1 - zeta^2))``."""
    s = 2 * np.pi * f * (-zeta + 1j * np.sqrt(1 - zeta**2))
    g = 1 - np.exp(s * T)
    return [g, np.conj(g)]


def _spectrum_matrix(rng, gam, jordan: bool) -> np.ndarray:
    """A real matrix with eigenvalues ``1 - gam`` (conjugate pairs as rotation-scaling blocks; repeated
    values as one Jordan block when ``jordan``), under a random well-conditioned similarity."""
    n = gam.size
    D = np.zeros((n, n))
    i = 0
    while i < n:
        lam = 1 - gam[i]
        if np.iscomplexobj(gam) and gam[i].imag != 0:
            D[i : i + 2, i : i + 2] = [[lam.real, lam.imag], [-lam.imag, lam.real]]
            i += 2
            continue
        D[i, i] = lam.real
        if jordan and i > 0 and gam[i] == gam[i - 1] and D[i - 1, i - 1] == lam.real:
            D[i - 1, i] = abs(gam[i].real)
        i += 1
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    S = np.diag(np.exp(rng.uniform(-0.5, 0.5, n)))
    V = Q @ S
    return V @ D @ np.linalg.inv(V)


def _gammas(rng, kind, n):
    if kind == "repeated":
        base = np.exp(rng.uniform(np.log(0.02), np.log(0.4), max(1, n // 2)))
        g = np.sort(np.resize(np.repeat(base, 2), n))
        return g
    if kind == "complex":
        out = []
        while len(out) < n - 1:
            out.extend(complementary_pair(rng.uniform(0.2, 2.0), rng.uniform(0.3, 0.9), 0.05))
        if len(out) < n:
            out.append(complex(np.exp(rng.uniform(np.log(0.02), np.log(0.4)))))
        return np.asarray(out[:n], complex)
    return np.sort(np.exp(rng.uniform(np.log(0.01), np.log(0.5), n)))


def make_case(rng, kind: str, n: int) -> Case:
    """One solvable case of ``kind`` (see :data:`KINDS`) and order ``n``."""
    m = 1
    mask = None
    if kind.startswith("mimo"):
        m = int(rng.integers(2, 4))
        if kind == "mimo-exact":
            m = min(m, n)  # n free entries must cover every command
        if kind in ("mimo-mask", "mimo-exact"):
            while True:
                if kind == "mimo-mask":
                    mask = rng.random((m, n)) < 0.6
                else:  # exactly n free entries: a polynomial system with finitely many solutions
                    mask = np.zeros(m * n, bool)
                    mask[rng.choice(m * n, n, replace=False)] = True
                    mask = mask.reshape(m, n)
                if mask.sum() >= n and mask.any(axis=0).all() and mask.any(axis=1).all():
                    break
    gam = _gammas(rng, kind, n)
    if kind == "chain":
        T = rng.uniform(0.05, 1.0)
        J = np.eye(n, k=1)
        Ad = sla.expm(J * T)
        Bd = (sla.expm(np.block([[J, np.eye(n)[:, -1:]], [np.zeros((1, n + 1))]]) * T))[:n, n:]
        return Case(kind, n, Ad, Bd, gam, None)
    B = rng.normal(size=(n, m))
    K0 = rng.normal(size=(m, n)) * 0.3
    if mask is not None:
        K0 = K0 * mask
    A_cl0 = _spectrum_matrix(rng, gam, jordan=(m == 1))
    return Case(kind, n, A_cl0 + B @ K0, B, gam, mask, K0)


def cases(seed: int, orders, per: int, kinds=KINDS) -> list[Case]:
    rng = np.random.default_rng(seed)
    return [make_case(rng, k, n) for n in orders for k in kinds for _ in range(per)]


def references(case: Case) -> dict[str, float]:
    """Relative eigenvalue error of each reference on the full-K problem (inf when it refuses)."""
    out = {}
    lam = 1 - case.gamma
    if case.B.shape[1] == 1:
        try:
            K = np.atleast_2d(control.acker(case.A, case.B, lam))
            out["control.acker"] = rel_error(case.A - case.B @ K, case.gamma)
        except Exception:  # noqa: BLE001 - a reference that refuses
            out["control.acker"] = np.inf
    for meth, name in (("YT", "control.place / scipy YT"), ("KNV0", "scipy KNV0")):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                K = place_poles(case.A, case.B, lam, method=meth).gain_matrix
            out[name] = rel_error(case.A - case.B @ K, case.gamma)
        except Exception:  # noqa: BLE001
            out[name] = np.inf
    return out
