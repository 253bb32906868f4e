"""Linear dynamic systems (Ch 13): stability, controllability/observability with a numerical rank, Lyapunov.

Every rank decision states its tolerance and the weakest direction, because "uncontrollable" is a numerical
statement: a pair is reported rank deficient when a singular value falls below ``tol`` (default
``max(shape) * eps * sigma_max``, the numpy convention), and the report carries the singular values, the
tolerance used and the state direction that is hardest to move (or to see).

Also here: the frequency response of a discrete or continuous state-space model on a grid, shared by the
sensitivity, random-process and inequality modules.

Reference: Canuto et al. (2018), Sec 13.2-13.4 (stability, Lyapunov, controllability, observability);
Hautus (1969) for the PBH eigenvector test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..symbolic.arrays import check_finite
from ..symbolic.errors import DesignError, NonFiniteError, ShapeError


def _square(name: str, A) -> np.ndarray:
    a = check_finite(name, A)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ShapeError(f"{name}: expected a square matrix (n, n), got shape {a.shape}")
    return a


def _rows(name: str, M, n: int, axis: int) -> np.ndarray:
    m = check_finite(name, M)
    if m.ndim == 1:
        m = m.reshape(-1, 1) if axis == 0 else m.reshape(1, -1)
    if m.ndim != 2 or m.shape[axis] != n:
        want = f"({n}, k)" if axis == 0 else f"(k, {n})"
        raise ShapeError(f"{name}: expected shape {want} to match A of size {n}, got {m.shape}")
    return m


@dataclass(frozen=True)
class StabilityReport:
    """Eigenvalue stability of ``x(i+1) = A x`` (discrete) or ``xdot = A x`` (continuous).

    Attributes
    ----------
    stable : bool
        Asymptotically stable: every ``|lambda| < 1 - tol`` (discrete) or ``Re lambda < -tol`` (continuous).
    eigenvalues : numpy.ndarray
        Shape ``(n,)``, complex, sorted by modulus (discrete) or real part (continuous), largest last.
    radius : float
        Spectral radius ``max |lambda|`` (discrete) or spectral abscissa ``max Re lambda`` (continuous).
    margin : float
        ``1 - radius`` (discrete) or ``-abscissa`` (continuous); positive when stable.
    n_unstable : int
        Eigenvalues with ``|lambda| > 1 + tol`` / ``Re lambda > tol``.
    n_marginal : int
        Eigenvalues within ``tol`` of the stability boundary.
    kind : str
    tol : float
    """

    stable: bool
    eigenvalues: np.ndarray
    radius: float
    margin: float
    n_unstable: int
    n_marginal: int
    kind: str
    tol: float


def stability(A, kind: str = "discrete", tol: float = 1e-9) -> StabilityReport:
    """Asymptotic stability from the eigenvalues of ``A``.

    Parameters
    ----------
    A : array_like
        State matrix, shape ``(n, n)``.
    kind : {"discrete", "continuous"}
    tol : float
        Half-width of the band around the boundary counted as marginal (unit circle / imaginary axis).

    Returns
    -------
    StabilityReport

    Notes
    -----
    Canuto et al. (2018), Sec 13.3. Eigenvalues of a Jordan block are perturbed by ``eps**(1/m)``; the
    tolerance must be chosen accordingly for repeated eigenvalues on the boundary.
    """
    a = _square("A", A)
    if kind not in ("discrete", "continuous"):
        raise DesignError(f"kind: expected 'discrete' or 'continuous', got {kind!r}")
    ev = np.linalg.eigvals(a) if a.size else np.zeros(0, complex)
    key = np.abs(ev) if kind == "discrete" else ev.real
    ev = ev[np.argsort(key, kind="stable")]
    key = np.sort(key)
    if kind == "discrete":
        radius = float(key.max()) if key.size else 0.0
        unstable = int(np.sum(key > 1 + tol))
        marginal = int(np.sum(np.abs(key - 1) <= tol))
        margin = 1.0 - radius
    else:
        radius = float(key.max()) if key.size else -np.inf
        unstable = int(np.sum(key > tol))
        marginal = int(np.sum(np.abs(key) <= tol))
        margin = -radius
    return StabilityReport(unstable == 0 and marginal == 0, ev, radius, margin, unstable, marginal, kind, tol)


@dataclass(frozen=True)
class RankReport:
    """Numerical rank of a controllability or observability test.

    Attributes
    ----------
    full : bool
        ``rank == n``.
    rank : int
        Singular values of the (column-scaled) Kalman matrix above ``tol``.
    n : int
        State dimension.
    tol : float
        Threshold used on the singular values (relative to the largest, see ``rtol``).
    rtol : float
        ``tol / sigma_max``.
    singular_values : numpy.ndarray
        Of the Kalman matrix, descending, shape ``(n,)``.
    weakest_direction : numpy.ndarray
        Unit state vector, shape ``(n,)``: the left singular vector of the smallest singular value (the
        direction hardest to reach / to observe).
    weakest_mode : complex
        Eigenvalue of ``A`` with the smallest PBH singular value ``sigma_min([lambda I - A, B])``.
    pbh_margin : float
        That smallest PBH singular value (0 for an exactly uncontrollable/unobservable mode).
    kind : str
        ``"controllability"`` or ``"observability"``.
    scale : float
        ``||[A, B]||_2`` (or ``||[A; C]||_2``), the scale of :attr:`pbh_margin`.
    """

    full: bool
    rank: int
    n: int
    tol: float
    rtol: float
    singular_values: np.ndarray
    weakest_direction: np.ndarray
    weakest_mode: complex
    pbh_margin: float
    kind: str
    scale: float = 1.0

    def deficient(self, rtol: float = 1e-9) -> bool:
        """True when a mode is really uncontrollable (unobservable): the Kalman rank is deficient AND the PBH
        margin is below ``rtol * scale``. The Kalman matrix of a long chain near ``z = 1`` (powers of an
        almost-identity ``A``) is numerically rank deficient although every mode is reachable: the PBH
        test of each eigenvalue decides."""
        return (not self.full) and self.pbh_margin <= rtol * max(self.scale, 1e-300)

    def describe(self, names=None) -> str:
        """One line for error messages: rank, tolerance and the weakest direction by state name."""
        v = self.weakest_direction
        idx = np.argsort(-np.abs(v))[: min(3, v.size)]
        comp = ", ".join(f"{(names[i] if names else f'x{i}')}: {v[i]:+.3g}" for i in idx if abs(v[i]) > 1e-3)
        return (
            f"{self.kind} rank {self.rank}/{self.n} (tol {self.tol:.3g} on singular values "
            f"{np.array2string(self.singular_values, precision=3)}); weakest direction [{comp}], "
            f"weakest mode lambda = {self.weakest_mode:.6g} (PBH sigma_min {self.pbh_margin:.3g})"
        )


def _kalman_rank(A: np.ndarray, B: np.ndarray, rtol: float | None, kind: str) -> RankReport:
    n = A.shape[0]
    blocks, M = [], B.copy()
    for _ in range(n):
        blocks.append(M)
        M = A @ M
    K = np.hstack(blocks) if blocks else np.zeros((n, 0))
    # scale each column to unit norm so that a badly scaled B or A**k does not hide a direction
    norms = np.linalg.norm(K, axis=0)
    K = K[:, norms > 0] / norms[norms > 0] if np.any(norms > 0) else np.zeros((n, 1))
    U, s, _ = np.linalg.svd(K, full_matrices=True)
    s_full = np.zeros(n)
    s_full[: min(n, s.size)] = s[:n]
    smax = s_full.max() if n else 0.0
    rt = max(K.shape) * np.finfo(float).eps if rtol is None else float(rtol)
    tol = rt * smax
    rank = int(np.sum(s_full > tol))
    weakest = U[:, n - 1] if n else np.zeros(0)
    ev = np.linalg.eigvals(A) if n else np.zeros(0)
    pbh = np.inf
    mode = complex(np.nan)
    for lam in ev:
        sm = np.linalg.svd(np.hstack([lam * np.eye(n) - A, B]), compute_uv=False).min()
        if sm < pbh:
            pbh, mode = float(sm), complex(lam)
    scale = float(np.linalg.norm(np.hstack([A, B]), 2)) if n else 1.0
    return RankReport(
        rank == n, rank, n, float(tol), rt, s_full, np.real_if_close(weakest).real, mode, pbh, kind, scale
    )


def controllability(A, B, rtol: float | None = None) -> RankReport:
    """Numerical controllability of ``(A, B)`` (continuous or discrete alike).

    Parameters
    ----------
    A : array_like
        Shape ``(n, n)``.
    B : array_like
        Shape ``(n, m)``.
    rtol : float, optional
        Relative tolerance on the singular values of the column-normalised Kalman matrix
        ``[B, A B, ..., A^(n-1) B]`` (default ``max(shape) * eps``).

    Returns
    -------
    RankReport
        Rank, tolerance, singular values, the weakest state direction (left singular vector of the
        smallest singular value) and the weakest mode (PBH test).

    Notes
    -----
    Canuto et al. (2018), Sec 13.4; Hautus (1969).
    """
    a = _square("A", A)
    b = _rows("B", B, a.shape[0], 0)
    return _kalman_rank(a, b, rtol, "controllability")


def observability(A, C, rtol: float | None = None) -> RankReport:
    """Numerical observability of ``(A, C)``: controllability of ``(A^T, C^T)``.

    Parameters
    ----------
    A : array_like
        Shape ``(n, n)``.
    C : array_like
        Shape ``(p, n)``.
    rtol : float, optional
        As in :func:`controllability`.

    Returns
    -------
    RankReport
        ``weakest_direction`` is the state direction that the outputs see least.
    """
    a = _square("A", A)
    c = _rows("C", C, a.shape[0], 1)
    rep = _kalman_rank(a.T, c.T, rtol, "observability")
    return rep


def lyapunov(A, Q, kind: str = "discrete") -> np.ndarray:
    """Solve the Lyapunov equation ``A X A^T - X + Q = 0`` (discrete) or ``A X + X A^T + Q = 0``.

    Parameters
    ----------
    A : array_like
        Shape ``(n, n)``; must be stable for a unique positive solution.
    Q : array_like
        Symmetric, shape ``(n, n)``.
    kind : {"discrete", "continuous"}

    Returns
    -------
    numpy.ndarray
        ``X``, shape ``(n, n)``, symmetric. For a stable ``A`` and ``Q >= 0`` it is the state covariance
        driven by white noise of covariance ``Q`` (discrete) or intensity ``Q`` (continuous).

    Raises
    ------
    DesignError
        ``A`` is not stable (no unique solution), or the residual is not small.

    Notes
    -----
    Canuto et al. (2018), Sec 13.3 (Lyapunov's method for linear systems); scipy Bartels-Stewart solvers.
    """
    a = _square("A", A)
    q = _square("Q", Q)
    if q.shape != a.shape:
        raise ShapeError(f"Q: expected shape {a.shape} like A, got {q.shape}")
    rep = stability(a, kind)
    if not rep.stable:
        raise DesignError(
            f"A: the Lyapunov equation needs a stable A ({kind}); spectral "
            f"{'radius' if kind == 'discrete' else 'abscissa'} is {rep.radius:.6g}. Stabilise the loop first"
        )
    if kind == "discrete":
        X = sla.solve_discrete_lyapunov(a, q)
        res = a @ X @ a.T - X + q
    else:
        X = sla.solve_continuous_lyapunov(a, -q)
        res = a @ X + X @ a.T + q
    X = 0.5 * (X + X.T)
    scale = max(1.0, np.abs(q).max(), np.abs(X).max())
    if np.abs(res).max() > 1e-8 * scale:
        raise DesignError(f"lyapunov: residual {np.abs(res).max():.3g} too large (ill-conditioned A)")
    return X


def freqresp(A, B, C, D, f, T: float | None) -> np.ndarray:
    """Frequency response ``H(f) = C (s I - A)^-1 B + D`` on a grid.

    Parameters
    ----------
    A, B, C, D : array_like
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``.
    f : array_like
        Frequencies [Hz], shape ``(k,)``.
    T : float or None
        Sampling period [s] (``s -> z = exp(j 2 pi f T)``), or None for continuous (``s = j 2 pi f``).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(k, p, m)``.

    Raises
    ------
    NonFiniteError
        The grid hits a pole (the response is infinite).
    """
    a = _square("A", A)
    n = a.shape[0]
    b = _rows("B", B, n, 0)
    c = _rows("C", C, n, 1)
    d = check_finite("D", D).reshape(c.shape[0], b.shape[1])
    fr = check_finite("f", f).reshape(-1)
    s = np.exp(2j * np.pi * fr * T) if T else 2j * np.pi * fr
    if n == 0:
        return np.broadcast_to(d, (fr.size, *d.shape)).astype(complex)
    M = s[:, None, None] * np.eye(n)[None] - a[None]
    try:
        with np.errstate(all="ignore"):
            X = np.linalg.solve(M, np.broadcast_to(b, (fr.size, *b.shape)).astype(complex))
        H = c[None] @ X + d[None]
    except np.linalg.LinAlgError:
        H = np.full((fr.size, c.shape[0], b.shape[1]), np.nan, complex)
    if not np.all(np.isfinite(H)):
        raise NonFiniteError(
            f"f: the frequency response is infinite on the grid (a pole at one of f = {fr[:3]}... Hz); "
            "move the grid off the poles (e.g. start above 0 Hz for integrators)"
        )
    return H


__all__ = ["StabilityReport", "stability", "RankReport", "controllability", "observability", "lyapunov", "freqresp"]
