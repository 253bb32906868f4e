"""Thrusters (Canuto et al. 2018, Sec 9.2-9.3): geometry -> thrust-to-wrench matrix, Walsh-vector layouts,
and the thruster assembly model (range, resolution, noise, response rate).

Frames and conventions
----------------------
- Positions ``r_B`` of the thrust application points and unit directions ``d_B`` of the **force exerted on
  the spacecraft** are in body axes B, relative to the centre of mass (or to ``cm_B``). The exhaust leaves
  along ``-d_B``.
- The thrust-to-wrench matrix ``B`` (shape ``(6, N)``) maps the thrust magnitudes ``u`` [N] (``u >= 0``,
  unilateral thrusters) to the wrench ``v_B = [F_B; tau_B] = B u`` [N; N m], column ``j`` being
  ``[d_j; (r_j - cm) x d_j]``.
- A Walsh layout (docs/REFERENCE.md, "Thruster layouts with Walsh vectors"): N = 8 thrusters at the corners of a
  box, ``r_j = (a w1_j, b w2_j, c w3_j)``, ``d_j = (alpha w1_j, beta w2_j, gamma w3_j)`` with
  ``alpha^2 + beta^2 + gamma^2 = 1`` and ``w1, w2, w3`` the Rademacher rows of the order-8
  Sylvester-Hadamard matrix. Then the rows of ``B`` are ``alpha w1, beta w2, gamma w3,
  (b gamma - c beta) w2w3, (c alpha - a gamma) w1w3, (a beta - b alpha) w1w2``: six distinct non-constant
  Walsh functions, so ``B B^T`` is diagonal and the null space is spanned by ``1`` and ``w1 w2 w3``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.optimize

from .arrays import check_finite, is_casadi
from .errors import DesignError, InputError, ShapeError
from .model import Model, symbols

UNIT_DIRECTION_TOL = 1e-9
"""Tolerance on ``| |d_j| - 1 |`` for thrust directions (unitless)."""


def hadamard(order: int) -> np.ndarray:
    """Sylvester-Hadamard matrix of order ``2^k``; row ``k``, column ``j`` is ``(-1)^popcount(k & j)``.

    Parameters
    ----------
    order : int
        A power of two ``>= 1``.

    Returns
    -------
    numpy.ndarray
        Shape ``(order, order)``, entries +-1, ``H H^T = order I``; row 0 is the constant Walsh function.
        Canuto et al. (2018), Sec 9.3 (Walsh vectors).
    """
    if int(order) != order or order < 1 or (int(order) & (int(order) - 1)) != 0:
        raise InputError(f"order: expected a power of two >= 1, got {order}")
    order = int(order)
    k = np.arange(order)[:, None]
    j = np.arange(order)[None, :]
    bits = np.vectorize(lambda n: bin(int(n)).count("1"))(k & j)
    return np.where(bits % 2 == 0, 1.0, -1.0)


def rademacher8() -> np.ndarray:
    """The three Rademacher rows ``w1, w2, w3`` of the order-8 Sylvester-Hadamard matrix.

    Returns
    -------
    numpy.ndarray
        Shape ``(3, 8)``: rows 4, 2, 1 of :func:`hadamard` ``(8)`` (``w1_j = (-1)^bit2(j)``, ``w2_j =
        (-1)^bit1(j)``, ``w3_j = (-1)^bit0(j)``), so thruster ``j`` sits at corner ``(w1_j, w2_j, w3_j)``.
    """
    H = hadamard(8)
    return H[[4, 2, 1]].copy()


def _unit_directions(d_B: np.ndarray) -> None:
    norms = np.linalg.norm(d_B, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > UNIT_DIRECTION_TOL)
    if bad.size:
        raise InputError(
            f"d_B: thrust directions must be unit vectors (tolerance {UNIT_DIRECTION_TOL:g}); thruster "
            f"{int(bad[0])} has norm {norms[bad[0]]:.12g}; normalise the directions (d / |d|)"
        )


def wrench_matrix(r_B, d_B, cm_B=None):
    """Thrust-to-wrench matrix ``B`` from thruster positions and directions.

    Parameters
    ----------
    r_B : array_like or casadi
        Positions of the thrust application points [m], body axes; numpy shape ``(N, 3)`` or CasADi
        ``(N, 3)``.
    d_B : array_like or casadi
        Unit directions of the force on the spacecraft, body axes, shape ``(N, 3)``. Numeric directions are
        checked unit within :data:`UNIT_DIRECTION_TOL`.
    cm_B : array_like or casadi, optional
        Centre of mass [m], body axes, shape ``(3,)``; default the origin.

    Returns
    -------
    numpy.ndarray or casadi
        ``B`` of shape ``(6, N)``: column ``j`` is ``[d_j; (r_j - cm) x d_j]`` so that ``[F_B; tau_B] = B u``
        with ``u`` the thrusts [N]. Canuto et al. (2018), Sec 9.3.

    Raises
    ------
    ShapeError, NonFiniteError, InputError
        Wrong shapes, non-finite values, non-unit directions.
    """
    if any(is_casadi(a) for a in (r_B, d_B, cm_B) if a is not None):
        r = ca.SX(r_B) if not isinstance(r_B, ca.MX) else r_B
        d = ca.SX(d_B) if not isinstance(d_B, ca.MX) else d_B
        if r.shape[1] != 3 or d.shape != r.shape:
            raise ShapeError(f"r_B, d_B: expected two (N, 3) matrices, got {r.shape} and {d.shape}")
        cm = ca.DM.zeros(3, 1) if cm_B is None else cm_B
        cols = []
        for j in range(r.shape[0]):
            rj = r[j, :].T - cm
            dj = d[j, :].T
            cols.append(ca.vertcat(dj, ca.cross(rj, dj)))
        return ca.horzcat(*cols)
    r = check_finite("r_B", r_B)
    d = check_finite("d_B", d_B)
    if r.ndim != 2 or r.shape[1] != 3:
        raise ShapeError(f"r_B: expected thruster positions of shape (N, 3) [m], got {r.shape}")
    if d.shape != r.shape:
        raise ShapeError(f"d_B: expected shape {r.shape} like r_B, got {d.shape}")
    _unit_directions(d)
    cm = np.zeros(3) if cm_B is None else check_finite("cm_B", cm_B).reshape(-1)
    if cm.shape != (3,):
        raise ShapeError(f"cm_B: expected shape (3,) [m], got {cm.shape}")
    return np.vstack([d.T, np.cross(r - cm, d).T])


def check_six_dof(B, name: str = "B", positive: bool = True) -> np.ndarray | None:
    """Check that unilateral thrusters with wrench matrix ``B`` control all 6 degrees of freedom.

    Six-DOF control with thrusts ``u >= 0`` needs ``rank B = 6`` and a strictly positive null vector
    (``B u0 = 0`` with ``u0 > 0``: the columns positively span R^6), hence at least 7 thrusters.

    Parameters
    ----------
    B : array_like
        Shape ``(6, N)``.
    name : str
        Argument name for messages.
    positive : bool
        Require the positive null vector (default). ``False`` checks the rank only and returns the positive
        null vector or None (a layout that meets only some wrench demands, e.g. after a thruster failure).

    Returns
    -------
    numpy.ndarray or None
        A strictly positive null vector ``u0`` of ``B`` (shape ``(N,)``, ``min(u0) = 1``); None when there is
        none and ``positive`` is False.

    Raises
    ------
    DesignError
        Rank below 6 (the rank is reported) or no positive null vector. Canuto et al. (2018), Sec 9.3.
    """
    B = check_finite(name, B)
    if B.ndim != 2 or B.shape[0] != 6:
        raise ShapeError(f"{name}: expected a (6, N) thrust-to-wrench matrix, got {B.shape}")
    n = B.shape[1]
    scale = np.linalg.norm(B, axis=1, keepdims=True)
    Bs = B / np.where(scale > 0, scale, 1.0)
    rank = int(np.linalg.matrix_rank(Bs, tol=1e-9 * max(1.0, np.abs(Bs).max())))
    if rank < 6:
        raise DesignError(
            f"{name}: the layout spans only {rank} of 6 degrees of freedom (rank {rank} < 6): directions or "
            "torque arms are collinear/coplanar; move thrusters off the common line/plane or tilt them"
        )
    # positive spanning: max s such that B u = 0, u >= s, sum(u) = n
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.hstack([Bs, np.zeros((6, 1))])
    A_eq = np.vstack([A_eq, np.r_[np.ones(n), 0.0]])
    b_eq = np.r_[np.zeros(6), float(n)]
    A_ub = np.hstack([-np.eye(n), np.ones((n, 1))])
    res = scipy.optimize.linprog(c, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * (n + 1))
    if res.status != 0 or -res.fun <= 1e-9:
        if not positive:
            return None
        raise DesignError(
            f"{name}: rank 6 but no strictly positive null vector: the columns do not positively span R^6, so "
            f"the {n} unilateral thrusters cannot produce every wrench (some demand directions are infeasible "
            "at any magnitude; at least 7 thrusters are needed); add or re-orient thrusters, or pass "
            "partial=True to allocate the demands that remain feasible (they are flagged)"
        )
    u0 = res.x[:n]
    return u0 / u0.min()


def single_failure_tolerance(B) -> np.ndarray:
    """For each thruster, whether the assembly still controls 6 DOF after that thruster fails (off).

    Parameters
    ----------
    B : array_like, shape ``(6, N)``

    Returns
    -------
    numpy.ndarray of bool, shape ``(N,)``. The 8-thruster Walsh layout is **not** single-failure tolerant:
    without thruster ``j`` the only null vector left, ``1 - w_j w``, vanishes on ``j``'s group, so no
    strictly positive null vector remains (7 = n + 1 thrusters would all be needed). Canuto et al. (2018),
    Sec 9.1 (redundancy), 9.3.
    """
    B = check_finite("B", B)
    check_six_dof(B)
    ok = np.zeros(B.shape[1], dtype=bool)
    for j in range(B.shape[1]):
        try:
            check_six_dof(np.delete(B, j, axis=1), name=f"B without thruster {j}")
            ok[j] = True
        except DesignError:
            ok[j] = False
    return ok


@dataclass(frozen=True, eq=False)
class ThrusterLayout:
    """A thruster assembly: geometry, thrust range and the derived wrench matrix.

    Attributes
    ----------
    r_B : numpy.ndarray
        Positions [m], body axes, shape ``(N, 3)``.
    d_B : numpy.ndarray
        Unit force directions, body axes, shape ``(N, 3)``.
    u_min, u_max : float
        Thrust range [N]; ``u_min`` is the minimum (bias) thrust of proportional thrusters.
    B : numpy.ndarray
        Thrust-to-wrench matrix ``(6, N)`` (computed).
    walsh : dict
        For Walsh layouts: ``rows`` (the six Walsh row indices), ``gains`` (``(6,)`` diagonal of
        ``B = diag(gains) H[rows]``), ``w123`` (the second null vector). Empty otherwise.
    """

    r_B: np.ndarray
    d_B: np.ndarray
    u_min: float
    u_max: float
    B: np.ndarray = field(init=False)
    walsh: dict = field(default_factory=dict)

    def __post_init__(self):
        r = check_finite("r_B", self.r_B)
        d = check_finite("d_B", self.d_B)
        object.__setattr__(self, "r_B", r)
        object.__setattr__(self, "d_B", d)
        check_thrust_range(self.u_min, self.u_max)
        object.__setattr__(self, "B", wrench_matrix(r, d))

    @property
    def n(self) -> int:
        """Number of thrusters."""
        return self.r_B.shape[0]


def check_thrust_range(u_min, u_max) -> None:
    """Reject a thrust range that is not finite or has ``u_min > u_max`` (both in N)."""
    lo, hi = check_finite("u_min", u_min), check_finite("u_max", u_max)
    if lo.shape != () or hi.shape != ():
        raise ShapeError(f"u_min, u_max: expected scalars [N], got shapes {lo.shape} and {hi.shape}")
    if not lo < hi:
        raise InputError(
            f"u_min, u_max: expected u_min < u_max [N], got u_min = {float(lo):g} and u_max = {float(hi):g}; "
            "swap them or fix the data sheet values"
        )


WALSH_ROWS = (4, 2, 1, 3, 5, 6)
"""Hadamard row indices of the Walsh-layout wrench rows ``(Fx, Fy, Fz, tau_x, tau_y, tau_z)``:
``w1, w2, w3, w2w3, w1w3, w1w2`` (row ``k`` of :func:`hadamard` has bits ``k``)."""


def walsh_gains(arm_B, dir_B):
    """Diagonal gains of a Walsh layout: ``B = diag(g) H[WALSH_ROWS]``.

    Parameters
    ----------
    arm_B : array_like or casadi, shape ``(3,)``
        Box half-sizes ``(a, b, c)`` [m] (signed values allowed).
    dir_B : array_like or casadi, shape ``(3,)``
        Direction components ``(alpha, beta, gamma)`` (unit norm).

    Returns
    -------
    ``(6,)`` gains ``(alpha, beta, gamma, b gamma - c beta, c alpha - a gamma, a beta - b alpha)`` [-, -, -, m,
    m, m], i.e. ``(d, r x d)`` of the corner ``(+,+,+)``. Works on CasADi symbols (a symbolic function of the
    layout parameters) and numpy.
    """
    if is_casadi(arm_B) or is_casadi(dir_B):
        return ca.vertcat(dir_B, ca.cross(arm_B, dir_B))
    a = check_finite("arm_B", arm_B).reshape(-1)
    d = check_finite("dir_B", dir_B).reshape(-1)
    return np.r_[d, np.cross(a, d)]


def walsh_wrench_function() -> ca.Function:
    """``B`` of the Walsh layout as a CasADi Function of the layout parameters.

    Returns
    -------
    casadi.Function
        ``walsh_B(arm_B[3], dir_B[3]) -> B[6x8]``, ``B = diag(walsh_gains) H[WALSH_ROWS]``; equal to
        :func:`wrench_matrix` of :func:`walsh_layout` (tested). Differentiable in the parameters.
    """
    arm = ca.SX.sym("arm_B", 3)
    dr = ca.SX.sym("dir_B", 3)
    W = rademacher8()
    r = ca.horzcat(*[arm[i] * ca.DM(W[i]) for i in range(3)])
    d = ca.horzcat(*[dr[i] * ca.DM(W[i]) for i in range(3)])
    B = wrench_matrix(r, d)
    return ca.Function("walsh_B", [arm, dr], [B], ["arm_B", "dir_B"], ["B"])


def walsh_layout(arm_B, dir_B, u_min: float, u_max: float) -> ThrusterLayout:
    """The 8-thruster Walsh layout at the corners of a box.

    Parameters
    ----------
    arm_B : array_like, shape ``(3,)``
        Box half-sizes ``(a, b, c)`` [m]: thruster ``j`` at ``(a w1_j, b w2_j, c w3_j)``.
    dir_B : array_like, shape ``(3,)``
        ``(alpha, beta, gamma)``, unit norm: thruster ``j`` pushes along ``(alpha w1_j, beta w2_j, gamma
        w3_j)``. Negative components turn the force inward (exhaust outward).
    u_min, u_max : float
        Thrust range [N].

    Returns
    -------
    ThrusterLayout
        With ``walsh`` filled in.

    Raises
    ------
    InputError
        Non-unit direction, ``u_min >= u_max``.
    DesignError
        A zero gain (direction parallel to the arm, a zero direction component...): the rank is reported.
        Canuto et al. (2018), Sec 9.3; docs/REFERENCE.md.
    """
    a = check_finite("arm_B", arm_B).reshape(-1)
    d = check_finite("dir_B", dir_B).reshape(-1)
    if a.shape != (3,) or d.shape != (3,):
        raise ShapeError(f"arm_B, dir_B: expected shape (3,), got {a.shape} and {d.shape}")
    W = rademacher8()
    r = (a[:, None] * W).T
    dd = (d[:, None] * W).T
    g = walsh_gains(a, d)
    layout = ThrusterLayout(
        r,
        dd,
        float(u_min),
        float(u_max),
        walsh={"rows": WALSH_ROWS, "gains": g, "w123": hadamard(8)[7].copy()},
    )
    scale = max(1.0, float(np.abs(a).max()))
    if np.any(np.abs(g) <= 1e-12 * scale):
        rank = int(np.sum(np.abs(g) > 1e-12 * scale))
        raise DesignError(
            f"arm_B, dir_B: the Walsh layout spans only {rank} of 6 degrees of freedom (rank {rank}); gains "
            f"(d, r x d) = {np.array2string(g, precision=4)}: make every direction component non-zero and the "
            "direction not parallel to the arm"
        )
    return layout


BOX12_SIGNS = (
    # (force axis, force sign, position axis of the offset, offsets along it) for the 12 thrusters of box12_layout
    (0, +1, 1, (+1, -1)),
    (0, -1, 2, (+1, -1)),
    (1, +1, 2, (+1, -1)),
    (1, -1, 0, (+1, -1)),
    (2, +1, 0, (+1, -1)),
    (2, -1, 1, (+1, -1)),
)
"""Geometry of :func:`box12_layout`: two thrusters per signed axis, offset along a second axis."""


def box12_layout(arm_B, u_min: float, u_max: float) -> ThrusterLayout:
    """12 thrusters on the faces of a box, two per signed body axis: a redundant, single-failure tolerant set.

    Thrusters pushing along ``+-e_i`` sit on the face opposite to the push (``-+ arm_i e_i``, the exhaust points
    outwards), offset by ``+- arm_k e_k`` along a second axis ``k``, so that each pair gives a pure force
    (both firing) or a force plus a torque about the third axis (one firing): ``+x`` pairs offset along y
    (torque about z), ``-x`` along z (about y), ``+y`` along z (about x), ``-y`` along x (about z), ``+z``
    along x (about y), ``-z`` along y (about x). Every torque axis is served by two pairs, so the columns
    positively span R^6 (null vector ``1``) and do so after any single thruster fails
    (:func:`single_failure_tolerance` is all True), unlike the 8-thruster Walsh set. Canuto et al. (2018),
    Sec 9.3.

    Parameters
    ----------
    arm_B : array_like, shape ``(3,)``
        Box half-sizes ``(a, b, c)`` [m], all > 0.
    u_min, u_max : float
        Thrust range [N].

    Returns
    -------
    ThrusterLayout
        Thruster order: the rows of :data:`BOX12_SIGNS`, two thrusters each.
    """
    a = check_finite("arm_B", arm_B).reshape(-1)
    if a.shape != (3,) or np.any(a <= 0):
        raise InputError(f"arm_B: expected three box half-sizes > 0 [m], got {np.array2string(a)}")
    r, d = [], []
    for i, sgn, k, offs in BOX12_SIGNS:
        for o in offs:
            p = np.zeros(3)
            p[i] = -sgn * a[i]
            p[k] = o * a[k]
            e = np.zeros(3)
            e[i] = sgn
            r.append(p)
            d.append(e)
    return ThrusterLayout(np.array(r), np.array(d), float(u_min), float(u_max))


def thruster_model(
    n: int,
    T: float,
    *,
    u_min: float,
    u_max: float,
    resolution: float = 0.0,
    noise_asd: float = 0.0,
    slew_rate: float = np.inf,
    B=None,
    name: str = "thrusters",
) -> Model:
    """Discrete model of ``n`` proportional thrusters: range, resolution, slew rate and thrust noise.

    State ``u_j`` [N] (delivered thrust), input ``u_cmd_j`` [N], noise ``w_j`` (unit white). Step:
    ``u_next = u + clip(q(sat(u_cmd)) - u, -slew T, slew T)`` where ``sat`` clips to ``[u_min, u_max]`` and
    ``q`` rounds to the resolution; output ``u_meas = u + sigma w`` with ``sigma = asd / sqrt(2 T)``
    (one-sided ASD [N/sqrt(Hz)], :func:`emcraft.symbolic.spectral.white_noise_sigma`). The output is the
    thrust applied to the spacecraft during the next period.

    Parameters
    ----------
    n : int
        Number of thrusters.
    T : float
        Period [s].
    u_min, u_max : float
        Thrust range [N].
    resolution : float
        Command quantum [N]; 0 for none.
    noise_asd : float
        One-sided thrust-noise ASD [N/sqrt(Hz)], ``>= 0``.
    slew_rate : float
        Maximum thrust rate [N/s] (response rate); ``inf`` for none.
    B : array_like, optional
        ``(6, n)`` thrust-to-wrench matrix: adds the delivered wrench ``B u_meas`` as outputs
        ``F_B_x, F_B_y, F_B_z, tau_B_x, tau_B_y, tau_B_z`` [N, N m] (what the plant receives).
    name : str

    Returns
    -------
    Model
        Discrete, parameters ``u_min, u_max, resolution, sigma_u, slew`` with these defaults.
        Canuto et al. (2018), Sec 9.2 (proportional thrusters); docs/REFERENCE.md (GOCE micro-thruster figures).
    """
    if int(n) != n or n < 1:
        raise InputError(f"n: expected a number of thrusters >= 1, got {n}")
    if not np.isfinite(T) or T <= 0:
        raise InputError(f"T: expected a period > 0 [s], got {T}")
    check_thrust_range(u_min, u_max)
    for nm, v in (("resolution", resolution), ("noise_asd", noise_asd)):
        if not np.isfinite(v) or v < 0:
            raise InputError(f"{nm}: expected a finite value >= 0, got {v}; a density or quantum cannot be negative")
    if not (slew_rate > 0):
        raise InputError(f"slew_rate: expected a rate > 0 [N/s] (inf for none), got {slew_rate}")
    n = int(n)
    sigma = float(noise_asd) / np.sqrt(2.0 * T)
    x = symbols([f"u_{j}" for j in range(n)])
    u = symbols([f"u_cmd_{j}" for j in range(n)])
    w = symbols([f"w_u_{j}" for j in range(n)])
    p = symbols("u_min u_max resolution sigma_u slew")
    lo, hi, res, sig, slew = ca.vertsplit(p)
    sat = ca.fmin(ca.fmax(u, lo), hi)
    q = ca.if_else(res > 0, res * ca.floor(sat / ca.fmax(res, 1e-300) + 0.5), sat)
    q = ca.fmin(ca.fmax(q, lo), hi)
    step = ca.fmin(ca.fmax(q - x, -slew * T), slew * T)
    slew_default = float(slew_rate) if np.isfinite(slew_rate) else 1e30
    y = x + sig * w
    outputs = [f"u_meas_{j}" for j in range(n)]
    if B is not None:
        Bm = check_finite("B", B)
        if Bm.shape != (6, n):
            raise ShapeError(f"B: expected the (6, {n}) thrust-to-wrench matrix, got {Bm.shape}")
        y = ca.vertcat(y, ca.mtimes(ca.DM(Bm), y))
        outputs += ["F_B_x", "F_B_y", "F_B_z", "tau_B_x", "tau_B_y", "tau_B_z"]
    return Model.build(
        name,
        x=x,
        u=u,
        w=w,
        p=p,
        rhs=x + step,
        y=y,
        outputs=outputs,
        defaults={"u_min": u_min, "u_max": u_max, "resolution": resolution, "sigma_u": sigma, "slew": slew_default},
        kind="discrete",
        T=T,
    )


__all__ = [
    "UNIT_DIRECTION_TOL",
    "WALSH_ROWS",
    "hadamard",
    "rademacher8",
    "wrench_matrix",
    "check_six_dof",
    "single_failure_tolerance",
    "check_thrust_range",
    "ThrusterLayout",
    "walsh_gains",
    "walsh_wrench_function",
    "walsh_layout",
    "BOX12_SIGNS",
    "box12_layout",
    "thruster_model",
]
