"""Tuner of the pole spread: maximise the stability margin subject to the performance inequality.

The decision variables are the spread parameters of asymptotic pole placement: ``(f0, alpha)`` of a
geometric spread (or the band edges of a log-uniform one, which is the same family). The objective,
the stability margin ``1 - max_f |V(f)||dP(f)|``, is a maximum over frequency: it is continuous but only
piecewise smooth (its gradient jumps when the worst frequency moves from the low-frequency hump to a
resonance), and the feasible set of the performance inequality can be disconnected. With one or two
variables the robust and cheap method is therefore a **bounded search**: an exhaustive logarithmic grid
(global: it cannot be trapped by a kink) followed by a bounded derivative-free Brent refinement of
``log f0`` around the best feasible grid point. A gradient NLP (IPOPT) would need a smooth reformulation
with one constraint per frequency and still be local; it is not worth it for 1-2 variables.

Reference: Canuto et al. (2018), Sec 14.3-14.4 (design by stability and performance inequalities); Brent,
*Algorithms for Minimization without Derivatives* (1973).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..symbolic.errors import DesignError, InputError


@dataclass(frozen=True)
class TuneResult:
    """Best spread found by :func:`tune_spread`.

    Attributes
    ----------
    f0 : float
        Centre frequency [Hz].
    alpha : float
        Spread ratio.
    stability_margin : float
        Objective at the optimum (``1 - eta``).
    performance_margin : float
        Constraint value at the optimum (``>= 0`` feasible; e.g. ``PerformanceCheck.margin_db``).
    evaluations : int
    grid : numpy.ndarray
        Rows ``(f0, alpha, stability_margin, performance_margin)`` of every evaluation.
    method : str
        Description of the search.
    """

    f0: float
    alpha: float
    stability_margin: float
    performance_margin: float
    evaluations: int
    grid: np.ndarray = field(repr=False)
    method: str = "log grid + bounded Brent on log f0"


def tune_spread(
    evaluate: Callable[[float, float], tuple[float, float]],
    f0_bounds: tuple[float, float],
    alpha_values=(1.5, 2.0, 3.0),
    *,
    n_grid: int = 15,
    refine: bool = True,
    xatol: float = 1e-3,
) -> TuneResult:
    """Maximise ``stability_margin(f0, alpha)`` subject to ``performance_margin(f0, alpha) >= 0``.

    Parameters
    ----------
    evaluate : callable
        ``(f0 [Hz], alpha) -> (stability_margin, performance_margin)``; it designs the loop with that
        spread and runs the inequalities (a design that fails, e.g. poles outside (0, 1), should raise
        :class:`~emcraft.symbolic.errors.DesignError`: that point is treated as infeasible).
    f0_bounds : (float, float)
        Search interval of ``f0`` [Hz].
    alpha_values : sequence of float
        Spread ratios to try (a single value makes it a 1-D search).
    n_grid : int
        Log-spaced grid points of ``f0``.
    refine : bool
        Brent refinement of ``log f0`` at the best ``alpha``.
    xatol : float
        Tolerance on ``log10 f0`` of the refinement.

    Returns
    -------
    TuneResult

    Raises
    ------
    DesignError
        No grid point satisfies the performance inequality (the message gives the best performance
        margin found and where).
    """
    lo, hi = (float(v) for v in f0_bounds)
    if not 0 < lo < hi:
        raise InputError(f"f0_bounds: expected 0 < lo < hi [Hz], got {f0_bounds}")
    alphas = [float(a) for a in np.atleast_1d(alpha_values)]
    rows = []

    def ev(f0, a):
        try:
            s, p = evaluate(float(f0), float(a))
        except DesignError:
            s, p = -np.inf, -np.inf
        s = float(s) if np.isfinite(s) else -np.inf
        p = float(p) if np.isfinite(p) or p == np.inf else -np.inf
        rows.append((f0, a, s, p))
        return s, p

    for a in alphas:
        for f0 in np.geomspace(lo, hi, int(n_grid)):
            ev(f0, a)
    g = np.array(rows)
    feas = g[:, 3] >= 0
    if not np.any(feas):
        k = int(np.argmax(g[:, 3]))
        raise DesignError(
            f"tune_spread: no spread in f0 = [{lo:g}, {hi:g}] Hz, alpha = {alphas} satisfies the performance "
            f"inequality (best performance margin {g[k, 3]:.3g} at f0 = {g[k, 0]:.3g} Hz, alpha = {g[k, 1]:g}); "
            "relax the requirement or widen the search"
        )
    k = int(np.argmax(np.where(feas, g[:, 2], -np.inf)))
    best = tuple(g[k])
    if refine:
        from scipy.optimize import minimize_scalar

        a = best[1]
        step = (np.log10(hi) - np.log10(lo)) / max(int(n_grid) - 1, 1)
        bl = max(np.log10(lo), np.log10(best[0]) - step)
        bh = min(np.log10(hi), np.log10(best[0]) + step)

        def obj(lf):
            s, p = ev(10**lf, a)
            return -s if p >= 0 else 1e6 - p

        r = minimize_scalar(obj, bounds=(bl, bh), method="bounded", options={"xatol": xatol})
        s, p = ev(10**r.x, a)
        if p >= 0 and s > best[2]:
            best = (10**r.x, a, s, p)
    g = np.array(rows)
    return TuneResult(float(best[0]), float(best[1]), float(best[2]), float(best[3]), len(rows), g)


__all__ = ["TuneResult", "tune_spread"]
