"""Offline thrust distribution as convex programs: cvxpy DPP problems solved by Clarabel, and Clarabel direct.

Problems (Canuto et al. 2018, Sec 9.3; Bodson 2002, "Evaluation of optimization methods for control
allocation", JGCD 25(4)):

- propellant optimal (LP): ``min 1^T u`` s.t. ``B u = v``, ``u_min <= u <= u_max``;
- Euclidean norm under bounds (QP): ``min |u|^2`` s.t. the same constraints.

Each is built **once** with a cvxpy ``Parameter`` for the demand (``is_dcp(dpp=True)`` is checked, so a
re-solve skips the canonicalisation) and solved with Clarabel at tight tolerances; the problem is scaled
internally (thrusts by ``u_max``, wrench rows by their norms) so that one tolerance fits micro-newtons and
newtons alike. The solver status is always checked: an infeasible demand raises
:class:`~emcraft.symbolic.errors.InfeasibleAllocation` carrying the residual, the saturated thrusters and
the closest feasible wrench (least squares in the scaled wrench, solved by a second DPP problem); any other
non-optimal status raises :class:`~emcraft.symbolic.errors.SolverError` with the status.

:class:`ClarabelAllocation` calls Clarabel directly on the same LP/QP (standard conic form, data updated
in place) — the baseline of the benchmark ``bench-allocation``.
"""

from __future__ import annotations

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..symbolic.arrays import check_finite
from ..symbolic.errors import DesignError, InfeasibleAllocation, InputError, ShapeError, SolverError
from ..symbolic.thrusters import check_six_dof, check_thrust_range

OBJECTIVES = ("propellant", "euclidean")

CLARABEL_TIGHT = {
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_feas": 1e-12,
    "tol_ktratio": 1e-10,
    "max_iter": 200,
}
"""Clarabel settings used for the reference optimum (the runtime law is compared at 1e-9 relative)."""


def _checked(B, u_min, u_max, objective: str, partial: bool) -> np.ndarray:
    """Validated ``B`` of a distribution problem (objective, range, rank and positive spanning)."""
    if objective not in OBJECTIVES:
        raise InputError(f"objective: expected one of {OBJECTIVES}, got {objective!r}")
    B = check_finite("B", B)
    check_thrust_range(u_min, u_max)
    check_six_dof(B, positive=not partial)
    return B


def _scaling(B: np.ndarray, u_max: float) -> tuple[np.ndarray, float]:
    rn = np.linalg.norm(B, axis=1)
    return np.where(rn > 0, rn, 1.0), float(u_max)


class AllocationProblem:
    """The LP or QP distribution problem for one thruster assembly, built once (DPP), solved by Clarabel.

    Parameters
    ----------
    B : array_like
        ``(6, N)`` thrust-to-wrench matrix ([N; N m] per N).
    u_min, u_max : float
        Thrust range [N].
    objective : {"propellant", "euclidean"}
        ``min 1^T u`` (LP) or ``min |u|^2`` (QP).
    settings : dict, optional
        Clarabel settings (default :data:`CLARABEL_TIGHT`).
    partial : bool
        Accept a rank-6 ``B`` whose columns do not positively span R^6 (some demands infeasible), as
        :meth:`emcraft.symbolic.allocation.Allocator.from_matrix`.

    Raises
    ------
    InputError
        Unknown objective, ``u_min >= u_max``.
    DesignError
        ``B`` cannot span 6 DOF with unilateral thrusters (rank reported), or the problem is not DPP.
    """

    def __init__(self, B, u_min: float, u_max: float, objective="propellant", settings=None, partial=False):
        B = _checked(B, u_min, u_max, objective, partial)
        self.B = B
        self.u_min, self.u_max = float(u_min), float(u_max)
        self.objective = objective
        self.settings = dict(CLARABEL_TIGHT if settings is None else settings)
        self._rn, self._us = _scaling(B, u_max)
        n = B.shape[1]
        Bs = B / self._rn[:, None]
        self._Bs = Bs
        self.v = cp.Parameter(6, name="v_scaled")
        self.x = cp.Variable(n, name="u_scaled")
        lo, hi = self.u_min / self._us, self.u_max / self._us
        bounds = [self.x >= lo, self.x <= hi]
        cost = cp.sum(self.x) if objective == "propellant" else cp.sum_squares(self.x)
        self.problem = cp.Problem(cp.Minimize(cost), [Bs @ self.x == self.v, *bounds])
        self._closest = cp.Problem(cp.Minimize(cp.sum_squares(Bs @ self.x - self.v)), bounds)
        self._s = cp.Variable(name="scale")
        self._scale = cp.Problem(cp.Maximize(self._s), [Bs @ self.x == self._s * self.v, *bounds, self._s >= 0])
        for nm, pr in (("allocation", self.problem), ("closest-wrench", self._closest), ("max-scale", self._scale)):
            if not pr.is_dcp(dpp=True):
                raise DesignError(f"{nm} problem is not DPP; it would be re-canonicalised at every solve")

    def _solve(self, pr: cp.Problem) -> str:
        try:
            pr.solve(solver=cp.CLARABEL, warm_start=False, **self.settings)
        except cp.error.SolverError as exc:
            raise SolverError(f"Clarabel failed on the allocation problem: {exc}", status="solver_error") from None
        return pr.status

    def solve(self, v_B) -> np.ndarray:
        """Optimal thrusts for one demand.

        Parameters
        ----------
        v_B : array_like, shape ``(6,)``
            Demanded wrench ``[F_B; tau_B]`` [N; N m], body axes.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` thrusts [N].

        Raises
        ------
        InfeasibleAllocation
            Status infeasible: residual ``v - B u_c``, saturated thrusters and closest wrench ``B u_c``.
        SolverError
            Any other non-optimal status (the status string is attached).
        """
        v = check_finite("v_B", v_B).reshape(-1)
        if v.shape != (6,):
            raise ShapeError(f"v_B: expected a wrench of shape (6,) [N; N m], got {np.shape(v_B)}")
        self.v.value = v / (self._rn * self._us)
        status = self._solve(self.problem)
        if status == cp.OPTIMAL:
            return np.clip(self.x.value * self._us, self.u_min, self.u_max)
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            raise self._infeasible(v, status)
        raise SolverError(
            f"Clarabel returned status {status!r} on demand {np.array2string(v, precision=4)}; expected 'optimal'",
            status=status,
        )

    def _infeasible(self, v: np.ndarray, status: str) -> InfeasibleAllocation:
        st = self._solve(self._closest)
        if st not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return InfeasibleAllocation(
                f"v_B: demand infeasible (status {status}) and the closest-wrench problem failed ({st})",
                residual=None,
                saturated=(),
                closest=None,
            )
        u = np.clip(self.x.value * self._us, self.u_min, self.u_max)
        closest = self.B @ u
        tol = 1e-6 * (self.u_max - self.u_min)
        sat = np.flatnonzero((u <= self.u_min + tol) | (u >= self.u_max - tol))
        return InfeasibleAllocation(
            f"v_B: demand {np.array2string(v, precision=4)} [N; N m] cannot be met with thrusts in "
            f"[{self.u_min:g}, {self.u_max:g}] N (Clarabel status {status}); closest wrench "
            f"{np.array2string(closest, precision=4)}, thrusters {sat.tolist()} at a bound; reduce the demand",
            residual=v - closest,
            saturated=sat,
            closest=closest,
        )

    def max_scale(self, v_B) -> float:
        """Largest ``s >= 0`` such that ``s v_B`` is feasible (LP ``max s`` s.t. ``B u = s v``, bounds).

        The reference for the runtime saturation strategy (scale the demand keeping its direction):
        :meth:`emcraft.symbolic.allocation.Allocator.max_scale` must return the same number.

        Raises
        ------
        SolverError
            Status other than optimal (an unbounded ``s`` — a zero demand — is reported as ``inf``).
        """
        v = check_finite("v_B", v_B).reshape(-1)
        if v.shape != (6,):
            raise ShapeError(f"v_B: expected a wrench of shape (6,) [N; N m], got {np.shape(v_B)}")
        self.v.value = v / (self._rn * self._us)
        status = self._solve(self._scale)
        if status in (cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE):
            return float("inf")
        if status != cp.OPTIMAL:
            raise SolverError(f"max-scale LP: Clarabel status {status!r}; expected 'optimal'", status=status)
        return float(self._s.value)

    def feasible(self, v_B) -> bool:
        """True if the demand can be met (status optimal), False if infeasible; other statuses raise."""
        try:
            self.solve(v_B)
        except InfeasibleAllocation:
            return False
        return True

    def solve_batch(self, V) -> np.ndarray:
        """Re-solve for each row of ``V`` ``(n, 6)``; returns ``(n, N)``; raises on the first infeasible."""
        V = check_finite("V", V)
        if V.ndim != 2 or V.shape[1] != 6:
            raise ShapeError(f"V: expected demands of shape (n, 6), got {V.shape}")
        return np.stack([self.solve(v) for v in V])


class ClarabelAllocation:
    """The same LP/QP handed to Clarabel directly (standard conic form), demand updated in place.

    ``min q^T x + x^T P x / 2`` s.t. ``[Bs; I; -I] x + s = [v_s; hi; -lo]``, ``s`` in
    ``{0}^6 x R_+^(2N)``, with the scaling of :class:`AllocationProblem`.

    Parameters
    ----------
    B, u_min, u_max, objective, settings, partial
        As :class:`AllocationProblem`.
    """

    def __init__(self, B, u_min: float, u_max: float, objective="propellant", settings=None, partial=False):
        B = _checked(B, u_min, u_max, objective, partial)
        self.B, self.u_min, self.u_max, self.objective = B, float(u_min), float(u_max), objective
        self._rn, self._us = _scaling(B, u_max)
        n = B.shape[1]
        Bs = B / self._rn[:, None]
        self._A = sp.csc_matrix(np.vstack([Bs, np.eye(n), -np.eye(n)]))
        lo, hi = self.u_min / self._us, self.u_max / self._us
        self._b = np.r_[np.zeros(6), np.full(n, hi), np.full(n, -lo)]
        if objective == "propellant":
            self._P, self._q = sp.csc_matrix((n, n)), np.ones(n)
        else:
            self._P, self._q = sp.csc_matrix(2.0 * np.eye(n)), np.zeros(n)
        self._cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(2 * n)]
        st = clarabel.DefaultSettings()
        for k, val in (CLARABEL_TIGHT if settings is None else settings).items():
            setattr(st, k, val)
        st.verbose = False
        st.presolve_enable = False
        st.input_sparse_dropzeros = False
        self._solver = clarabel.DefaultSolver(self._P, self._q, self._A, self._b, self._cones, st)
        self._idx = np.arange(6)

    def solve(self, v_B) -> np.ndarray:
        """Optimal thrusts ``(N,)`` [N] for one demand ``(6,)``; raises like :meth:`AllocationProblem.solve`
        (an infeasible demand raises :class:`InfeasibleAllocation` without the closest wrench)."""
        v = check_finite("v_B", v_B).reshape(-1)
        if v.shape != (6,):
            raise ShapeError(f"v_B: expected a wrench of shape (6,) [N; N m], got {np.shape(v_B)}")
        self._solver.update(b=(self._idx, v / (self._rn * self._us)))
        sol = self._solver.solve()
        status = str(sol.status)
        if status == "Solved":
            return np.clip(np.asarray(sol.x) * self._us, self.u_min, self.u_max)
        if "Infeasible" in status:
            raise InfeasibleAllocation(
                f"v_B: demand {np.array2string(v, precision=4)} infeasible (Clarabel status {status})",
                residual=None,
            )
        raise SolverError(f"Clarabel returned status {status!r}; expected 'Solved'", status=status)


__all__ = ["OBJECTIVES", "CLARABEL_TIGHT", "AllocationProblem", "ClarabelAllocation"]
