"""Walsh-vector thruster layout synthesis by convex programming (Canuto et al. 2018, Sec 9.3).

Problem
-------
Given requirement sets for the force ``F_B`` [N] and the torque ``tau_B`` [N m] (boxes or ellipsoids in body
axes, demanded simultaneously: ``v = [F; tau]`` in ``F_set x tau_set``), a thrust range ``[u_min, u_max]`` and
a geometric envelope for the thruster positions, find the smallest Walsh layout (``N = 2^3 = 8``, the smallest
power of two with ``N >= 6 + 1``; docs/REFERENCE.md) and its scalings that **minimise the largest thrust needed
over the requirement set**.

Why it is convex
----------------
For the Walsh layout ``B = diag(g) H_S`` (six Hadamard rows, gains ``g = (d, r x d)``) the propellant-optimal
law puts the smallest thrust of each null-space group at ``u_min`` (see :mod:`emcraft.symbolic.allocation`),
so the largest thrust needed by demand ``v`` is ``u_min + max_{i,j same group} (m_i - m_j)`` with
``m = B^+ v = H_S^T diag(1/g) v / 8`` — no allocation can do better. Write ``k = 1/|g|`` (demand units per
unit thrust). For a pair ``(i, j)`` the worst case over a box ``|v_l| <= V_l`` is
``sum_l V_l k_l |h_li - h_lj| / 8`` (linear in ``k``) and over an ellipsoid ``{v: v^T Q^-1 v <= 1}`` it is
``|Q^(1/2) diag(sign g) (k o (h_i - h_j))| / 8`` (second-order cone in ``k``). The geometry enters through
``|g_l| >= 1/k_l``: for a fixed direction ``d`` the torque gains ``r x d`` are linear in the arm ``r``, so
``sigma_l (r x d)_l >= inv_pos(k_l)`` is convex (``sigma`` the sign pattern of the torque gains); for a fixed
arm the gains are linear in ``d`` with ``|d| <= 1`` convex. The synthesis solves the fixed-direction program
(DPP, one cvxpy problem with ``Parameter`` s for ``d`` and the sign pattern) over a grid of directions and
the six feasible sign patterns, then alternates the two convex programs (each a descent step) from the best
few grid points. The joint problem is biconvex, so the result is the best stationary point found, not a
certified global optimum (a test checks it against random perturbations). Every program is DCP/DPP-checked and solved by Clarabel with its status checked.

Thrusters push **inward** (the force on the spacecraft ``d_j = -(alpha w1_j, beta w2_j, gamma w3_j)``, the
exhaust leaving the box outward).

Verification: :func:`verify_layout` samples demands in the requirement set (interior, faces, vertices)
and allocates them with the exact runtime law, reporting the largest thrust, the bounds and the margin.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from ..symbolic.allocation import Allocator
from ..symbolic.arrays import check_finite
from ..symbolic.errors import DesignError, InputError, ShapeError, SolverError
from ..symbolic.thrusters import WALSH_ROWS, ThrusterLayout, check_thrust_range, hadamard, walsh_layout

_SIGNS = [s for s in itertools.product((1.0, -1.0), repeat=3) if len(set(s)) > 1]


@dataclass(frozen=True)
class BoxSet:
    """Box requirement set ``|v_l| <= half_widths_l`` in body axes.

    Attributes
    ----------
    half_widths : numpy.ndarray
        ``(3,)``, ``>= 0`` [N for forces, N m for torques].
    """

    half_widths: np.ndarray

    def __post_init__(self):
        h = check_finite("half_widths", self.half_widths).reshape(-1)
        if h.shape != (3,) or np.any(h < 0):
            raise InputError(f"half_widths: expected three values >= 0, got {h}")
        object.__setattr__(self, "half_widths", h)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples ``(n, 3)``: the 8 vertices, then uniform in the box."""
        V = np.array(list(itertools.product((-1.0, 1.0), repeat=3))) * self.half_widths
        U = rng.uniform(-1, 1, (max(n - 8, 0), 3)) * self.half_widths
        return np.vstack([V, U])[:n]


@dataclass(frozen=True)
class EllipsoidSet:
    """Ellipsoid requirement set ``{v: v^T Q^-1 v <= 1}`` in body axes.

    Attributes
    ----------
    Q : numpy.ndarray
        ``(3, 3)`` symmetric positive semidefinite shape matrix [N^2 or (N m)^2]; ``diag(r^2)`` for semi-axes
        ``r`` along the body axes.
    """

    Q: np.ndarray

    def __post_init__(self):
        Q = check_finite("Q", self.Q)
        if Q.shape != (3, 3) or np.abs(Q - Q.T).max() > 1e-12 * max(1.0, np.abs(Q).max()):
            raise InputError(f"Q: expected a symmetric (3, 3) shape matrix, got shape {Q.shape}")
        if np.linalg.eigvalsh(Q).min() < -1e-14 * max(1e-300, np.abs(Q).max()):
            raise InputError("Q: the ellipsoid shape matrix must be positive semidefinite")
        object.__setattr__(self, "Q", Q)

    @property
    def root(self) -> np.ndarray:
        """Symmetric square root ``Q^(1/2)``."""
        w, U = np.linalg.eigh(self.Q)
        return U @ np.diag(np.sqrt(np.clip(w, 0, None))) @ U.T

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples ``(n, 3)``: half on the surface, half uniform inside."""
        e = rng.standard_normal((n, 3))
        e /= np.linalg.norm(e, axis=1, keepdims=True)
        radius = np.where(np.arange(n) % 2 == 0, 1.0, rng.uniform(0, 1, n) ** (1 / 3))
        return (e * radius[:, None]) @ self.root.T


def _check_set(name: str, s) -> None:
    if not isinstance(s, BoxSet | EllipsoidSet):
        raise InputError(f"{name}: expected a BoxSet or an EllipsoidSet, got {type(s).__name__}")


@dataclass(frozen=True, eq=False)
class LayoutDesign:
    """Result of :func:`synthesize_walsh_layout`.

    Attributes
    ----------
    layout : ThrusterLayout
        The synthesised 8-thruster Walsh layout.
    arm_B, dir_B : numpy.ndarray
        ``(a, b, c)`` [m] and ``(alpha, beta, gamma)`` (force ``d_j = -(alpha w1_j, ...)``).
    u_peak : float
        Largest thrust needed over the requirement set by the propellant-optimal law [N] (convex-program
        optimum, recomputed from ``B``).
    margin : float
        ``u_max - u_peak`` [N] (``< 0``: the range is insufficient).
    n_solves : int
        Convex programs solved.
    """

    layout: ThrusterLayout
    arm_B: np.ndarray
    dir_B: np.ndarray
    u_peak: float
    margin: float
    n_solves: int


def _pairs() -> tuple[np.ndarray, np.ndarray]:
    """Hadamard-row differences (6, 12) over the same-group thruster pairs, and their absolute values."""
    H = hadamard(8)
    HS = H[list(WALSH_ROWS)]
    w = H[7]
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if w[i] == w[j]]
    D = np.stack([HS[:, i] - HS[:, j] for i, j in pairs], axis=1)
    return D, np.abs(D)


def worst_case_peak(gains, force_set, torque_set, u_min: float) -> float:
    """Largest thrust needed over ``force_set x torque_set`` by the propellant-optimal law [N].

    Parameters
    ----------
    gains : array_like, shape ``(6,)``
        Walsh gains ``(d, r x d)`` of ``B = diag(gains) H[WALSH_ROWS]``.
    force_set, torque_set : BoxSet or EllipsoidSet
    u_min : float
        Minimum thrust [N].
    """
    g = check_finite("gains", gains).reshape(-1)
    if g.shape != (6,) or np.any(g == 0):
        raise InputError(f"gains: expected six non-zero Walsh gains, got {g}")
    D, Dabs = _pairs()
    k = 1.0 / np.abs(g)
    sg = np.sign(g)
    total = np.zeros(D.shape[1])
    for sl, st in ((slice(0, 3), force_set), (slice(3, 6), torque_set)):
        if isinstance(st, BoxSet):
            total += (st.half_widths * k[sl]) @ Dabs[sl] / 8
        else:
            total += np.linalg.norm(st.root @ ((sg[sl] * k[sl])[:, None] * D[sl]), axis=0) / 8
    return float(u_min + total.max())


class _Programs:
    """The two convex programs (fixed direction / fixed arm), built once with Parameters (DPP)."""

    def __init__(self, force_set, torque_set, r_max: np.ndarray, r_min: np.ndarray):
        D, Dabs = _pairs()
        self.kF = cp.Variable(3, pos=True, name="k_F")
        self.kT = cp.Variable(3, pos=True, name="k_T")
        self.t = cp.Variable(name="peak")

        def peak_terms(kF, kT, sT):
            terms = []
            for sl, st, kk, sgn in ((slice(0, 3), force_set, kF, None), (slice(3, 6), torque_set, kT, sT)):
                if isinstance(st, BoxSet):
                    terms.append((st.half_widths[:, None] * Dabs[sl]).T @ kk / 8)
                else:
                    cols = []
                    for p in range(D.shape[1]):
                        coef = -D[sl, p] if sgn is None else cp.multiply(sgn, D[sl, p])
                        cols.append(cp.norm(st.root @ cp.multiply(coef, kk), 2) / 8)
                    terms.append(cp.hstack(cols))
            return terms[0] + terms[1]

        # fixed direction d: variables arm r, kT; parameters kF = 1/d, M = diag(sigma) (-skew(d)), sigma
        self.kF_par = cp.Parameter(3, pos=True, name="k_F_fixed")
        self.M = cp.Parameter((3, 3), name="sigma_cross_d")
        self.sT = cp.Parameter(3, name="sigma_T")
        self.r = cp.Variable(3, name="arm")
        cons = [self.r >= r_min, self.r <= r_max, self.M @ self.r >= cp.inv_pos(self.kT)]
        cons += [peak_terms(self.kF_par, self.kT, self.sT) <= self.t]
        self.p_dir = cp.Problem(cp.Minimize(self.t), cons)
        # fixed arm r: variables direction d, kF, kT; parameters R = diag(sigma) skew(r), sigma
        self.R = cp.Parameter((3, 3), name="sigma_cross_r")
        self.sT2 = cp.Parameter(3, name="sigma_T2")
        self.d = cp.Variable(3, nonneg=True, name="dir")
        cons2 = [cp.norm(self.d, 2) <= 1, self.d >= cp.inv_pos(self.kF), self.R @ self.d >= cp.inv_pos(self.kT)]
        cons2 += [peak_terms(self.kF, self.kT, self.sT2) <= self.t]
        self.p_arm = cp.Problem(cp.Minimize(self.t), cons2)
        for nm, pr in (("fixed-direction", self.p_dir), ("fixed-arm", self.p_arm)):
            if not pr.is_dcp(dpp=True):
                raise DesignError(f"layout synthesis: the {nm} program is not DCP/DPP")

    @staticmethod
    def _solve(pr: cp.Problem) -> float | None:
        try:
            with warnings.catch_warnings():  # the status is checked below
                warnings.simplefilter("ignore", UserWarning)
                pr.solve(solver=cp.CLARABEL)
        except cp.error.SolverError as exc:
            raise SolverError(f"layout synthesis: Clarabel failed ({exc})", status="solver_error") from None
        if pr.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return None
        if pr.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise SolverError(f"layout synthesis: Clarabel status {pr.status!r}", status=pr.status)
        return float(pr.value)

    def fixed_direction(self, d: np.ndarray, sigma) -> tuple[float, np.ndarray] | None:
        # force on the spacecraft is -d (inward); torque gains r x (-d) = -(r x d) = skew(d) r
        skd = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        self.kF_par.value = 1.0 / d
        self.M.value = np.diag(sigma) @ skd
        self.sT.value = np.asarray(sigma, float)
        val = self._solve(self.p_dir)
        return None if val is None else (val, self.r.value.copy())

    def fixed_arm(self, r: np.ndarray, sigma) -> tuple[float, np.ndarray] | None:
        skr = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        # torque gains -(r x d) = -skew(r) d
        self.R.value = -np.diag(sigma) @ skr
        self.sT2.value = np.asarray(sigma, float)
        val = self._solve(self.p_arm)
        return None if val is None else (val, self.d.value.copy())


def synthesize_walsh_layout(
    force_set,
    torque_set,
    u_min: float,
    u_max: float,
    r_max,
    r_min=(0.0, 0.0, 0.0),
    n_grid: int = 6,
    refine_iters: int = 6,
    n_starts: int = 6,
) -> LayoutDesign:
    """Synthesise the 8-thruster Walsh layout minimising the largest thrust over the requirement set.

    Parameters
    ----------
    force_set, torque_set : BoxSet or EllipsoidSet
        Force [N] and torque [N m] requirement sets, body axes, demanded simultaneously.
    u_min, u_max : float
        Thrust range [N] (``u_min`` the bias thrust of proportional thrusters).
    r_max, r_min : array_like, shape ``(3,)``
        Bounds of the box half-sizes ``(a, b, c)`` [m] (the spacecraft envelope for the corners).
    n_grid : int
        Grid points per spherical angle over the positive octant of directions.
    refine_iters : int
        Alternating fixed-arm / fixed-direction convex refinements per start.
    n_starts : int
        Best grid points refined (block-coordinate descent on a biconvex problem stops at a stationary
        point; several starts guard against a poor one).

    Returns
    -------
    LayoutDesign

    Raises
    ------
    DesignError
        No layout in the envelope meets the requirement set within ``u_max`` (the best peak is reported),
        or no convex program was feasible.
    InputError
        Bad sets, bounds or ``u_min >= u_max``.
    SolverError
        A Clarabel status other than optimal/infeasible. Canuto et al. (2018), Sec 9.3.
    """
    _check_set("force_set", force_set)
    _check_set("torque_set", torque_set)
    check_thrust_range(u_min, u_max)
    rmax = check_finite("r_max", r_max).reshape(-1)
    rmin = check_finite("r_min", r_min).reshape(-1)
    if rmax.shape != (3,) or rmin.shape != (3,) or np.any(rmin < 0) or np.any(rmax <= rmin):
        raise ShapeError(f"r_min, r_max: expected 0 <= r_min < r_max, shape (3,) [m], got {rmin} and {rmax}")
    if n_grid < 2:
        raise InputError(f"n_grid: expected >= 2, got {n_grid}")
    progs = _Programs(force_set, torque_set, rmax, rmin)
    found = []
    n_solves = 0
    ang = (np.arange(n_grid) + 0.5) / n_grid * (np.pi / 2)
    for th, ph in itertools.product(ang, ang):
        d = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        for sigma in _SIGNS:
            out = progs.fixed_direction(d, sigma)
            n_solves += 1
            if out is not None:
                found.append((out[0], d, out[1], sigma))
    if not found:
        raise DesignError("synthesize_walsh_layout: no direction of the grid admits a layout; widen r_max")
    found.sort(key=lambda f: f[0])
    best = None
    for val, d, r, sigma in found[:n_starts]:
        # block-coordinate descent: each convex step can only lower the peak
        for _ in range(refine_iters):
            o = progs.fixed_arm(r, sigma)
            n_solves += 1
            if o is None or o[0] > val * (1 - 1e-9):
                break
            dn = o[1] / np.linalg.norm(o[1])
            o2 = progs.fixed_direction(dn, sigma)
            n_solves += 1
            if o2 is None or o2[0] > val * (1 - 1e-9):
                break
            val, d, r = o2[0], dn, o2[1]
        if best is None or val < best[0]:
            best = (val, d, r, sigma)
    val, d, r, sigma = best
    layout = walsh_layout(r, -d, u_min, u_max)
    peak = worst_case_peak(layout.walsh["gains"], force_set, torque_set, u_min)
    if peak > u_max:
        raise DesignError(
            f"synthesize_walsh_layout: the best layout needs {peak:.6g} N > u_max = {u_max:g} N over the requirement "
            "set; reduce the requirements, enlarge r_max or use stronger thrusters"
        )
    return LayoutDesign(layout, r, d, peak, u_max - peak, n_solves)


@dataclass(frozen=True)
class Verification:
    """Sampling verification of a layout.

    Attributes
    ----------
    n_samples : int
    max_thrust, min_thrust : float
        Extremes over all samples and thrusters [N].
    margin : float
        ``u_max - max_thrust`` [N].
    max_residual : float
        ``max |B u - v|`` relative to ``max |v|`` (unitless).
    all_met : bool
        Every sample met exactly (scale 1) within the bounds.
    """

    n_samples: int
    max_thrust: float
    min_thrust: float
    margin: float
    max_residual: float
    all_met: bool


def sample_requirements(force_set, torque_set, n: int, seed: int = 0) -> np.ndarray:
    """``(n, 6)`` demands ``[F; tau]`` sampled from the requirement sets (vertices/surface included).

    When both sets are boxes the first 64 samples are the vertices of the 6-D box, where the largest thrust
    of the propellant-optimal law is attained (it is convex in the demand)."""
    rng = np.random.default_rng(seed)
    F = force_set.sample(n, rng)
    T = torque_set.sample(n, rng)
    V = np.hstack([F, T[rng.permutation(n)]])
    if isinstance(force_set, BoxSet) and isinstance(torque_set, BoxSet) and n >= 64:
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=6)))
        V[:64] = signs * np.r_[force_set.half_widths, torque_set.half_widths]
    return V


def verify_layout(layout: ThrusterLayout, force_set, torque_set, n_samples: int = 2000, seed: int = 0) -> Verification:
    """Sample demands in the requirement set and allocate them with the exact propellant-optimal law.

    Returns
    -------
    Verification
    """
    alloc = Allocator.from_layout(layout)
    V = sample_requirements(force_set, torque_set, n_samples, seed)
    u, s, _ = alloc(V, "propellant")
    res = np.abs(V - u @ layout.B.T).max() / max(np.abs(V).max(), 1e-300)
    met = bool(np.all(s >= 1.0) and u.max() <= layout.u_max * (1 + 1e-12) and u.min() >= layout.u_min * (1 - 1e-12))
    return Verification(n_samples, float(u.max()), float(u.min()), float(layout.u_max - u.max()), float(res), met)


__all__ = [
    "BoxSet",
    "EllipsoidSet",
    "LayoutDesign",
    "Verification",
    "worst_case_peak",
    "synthesize_walsh_layout",
    "sample_requirements",
    "verify_layout",
]
