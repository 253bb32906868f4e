"""Sensitivity ``S`` and complementary sensitivity ``V = I - S`` of the state predictor and of the whole
loop, on a frequency grid, with their low- and high-frequency asymptotes.

- **Predictor** (:func:`predictor_sensitivity`): the noise estimator closes a loop around the embedded
  model; ``e_m = S y_meas`` and ``y_hat = V y_meas`` (the command cancels out: separation). ``S`` is the
  state-space ``Predictor.error_matrices()``.
- **Whole loop** (:func:`closed_loop`, :func:`loop_sensitivity`): the assembled
  :class:`~emcraft.symbolic.controller.Controller` (linearised exactly by CasADi) in feedback with a
  discrete plant and the controller's ``delay_steps`` of computational delay. ``S`` is the transfer from
  an additive disturbance on the measured output to the measured output, ``(I + L)^-1``; ``V = I - S`` is
  the complementary sensitivity that multiplies a multiplicative output uncertainty ``dP`` in the
  stability inequality.

Asymptotes (:func:`low_frequency_asymptote`, :func:`high_frequency_asymptote`) come from the state space
of the design itself: the Taylor series of ``H(z)`` about ``z = 1`` (first non-zero term ``M_k (z-1)^k``)
and the first non-zero Markov parameter ``h_r = C A^(r-1) B`` (``H ~ h_r (z-1)^-r`` above the loop
bandwidth). With ``|z - 1| = 2 sin(pi f T) ~ 2 pi f T`` these are the book's
``|S| ~ c0 (2 pi f T)^nI / prod(gamma_k)`` and ``|V| ~ b_lead / (2 pi f T)^r``.

MIMO magnitudes are maximum singular values. Reference: Canuto et al. (2018), Sec 14.4 (sensitivity and
complementary sensitivity of the prediction error), Sec 14.3.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.controller import Controller
from ..symbolic.errors import DesignError, ShapeError
from ..symbolic.model import Model, linear_matrices
from .systems import freqresp


def magnitude(H) -> np.ndarray:
    """``|H(f)|``: absolute value (SISO) or maximum singular value (MIMO) per frequency.

    Parameters
    ----------
    H : array_like
        Complex, shape ``(k,)`` or ``(k, p, m)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(k,)``.
    """
    H = np.asarray(H)
    if H.ndim == 1:
        return np.abs(H)
    if H.ndim != 3:
        raise ShapeError(f"H: expected shape (k,) or (k, p, m), got {H.shape}")
    if H.shape[1] == 1 and H.shape[2] == 1:
        return np.abs(H[:, 0, 0])
    return np.linalg.svd(H, compute_uv=False)[:, 0]


@dataclass(frozen=True)
class Asymptote:
    """``|H(f)| ~ coeff * |z - 1|**order`` with ``|z - 1| = 2 sin(pi f T)``.

    Attributes
    ----------
    order : int
        Slope in decades per decade (positive at low frequency for S, negative at high frequency for V).
    coeff : float
        Leading coefficient (maximum singular value of the matrix coefficient).
    T : float
        Period [s].
    """

    order: int
    coeff: float
    T: float

    def __call__(self, f) -> np.ndarray:
        """Asymptote magnitude on a grid ``f`` [Hz], shape ``(k,)``."""
        w = 2 * np.abs(np.sin(np.pi * np.asarray(f, float) * self.T))
        with np.errstate(divide="ignore"):
            return self.coeff * w**self.order


def _smax(M: np.ndarray) -> float:
    return float(np.linalg.svd(np.atleast_2d(M), compute_uv=False)[0]) if M.size else 0.0


def low_frequency_asymptote(A, B, C, D, T: float, rtol: float = 1e-7) -> Asymptote:
    """First non-zero term of the Taylor series of ``H(z) = D + C (zI - A)^-1 B`` about ``z = 1``.

    ``H(z) = sum_k M_k (z - 1)^k`` with ``M_0 = D + C (I - A)^-1 B``, ``M_k = (-1)^k C (I - A)^-(k+1) B``.

    Parameters
    ----------
    A, B, C, D : array_like
        A discrete state space without eigenvalues at ``z = 1`` (a closed loop).
    T : float
        Period [s].
    rtol : float
        A term is zero when, at ``|z - 1| = w0`` (a tenth of the smallest ``|1 - lambda|``), it is below
        ``rtol`` times the largest of the first ``n + 1`` terms.

    Returns
    -------
    Asymptote
    """
    A = check_finite("A", A)
    n = A.shape[0]
    B, C, D = check_finite("B", B).reshape(n, -1), check_finite("C", C).reshape(-1, n), check_finite("D", D)
    ImA = np.eye(n) - A
    ev = np.linalg.eigvals(A)
    if np.min(np.abs(1 - ev)) < 1e-12:
        raise DesignError("A: an eigenvalue at z = 1; the low-frequency expansion needs a closed (stable) loop")
    w0 = 0.1 * float(np.min(np.abs(1 - ev)))
    X = np.linalg.solve(ImA, B)
    terms = [D.reshape(C.shape[0], B.shape[1]) + C @ X]
    for k in range(1, n + 1):
        X = np.linalg.solve(ImA, X)
        terms.append((-1) ** k * (C @ X))
    mags = np.array([_smax(M) * w0**k for k, M in enumerate(terms)])
    big = mags.max()
    for k, mag in enumerate(mags):
        if mag > rtol * big:
            return Asymptote(k, _smax(terms[k]), float(T))
    return Asymptote(0, 0.0, float(T))


def high_frequency_asymptote(A, B, C, D, T: float, rtol: float = 1e-7) -> Asymptote:
    """First non-zero Markov parameter ``h_r`` (``h_0 = D``, ``h_k = C A^(k-1) B``): ``|H| ~ |h_r| |z-1|^-r``.

    Valid above the loop bandwidth (``|z - 1|`` much larger than the complementary eigenvalues).

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete state space.
    T : float
        Period [s].
    rtol : float
        Relative threshold on ``||h_k|| w1^-k`` (``w1`` = 1) to call a Markov parameter zero.

    Returns
    -------
    Asymptote
        With a negative ``order`` (``-r``).
    """
    A = check_finite("A", A)
    n = A.shape[0]
    B, C, D = check_finite("B", B).reshape(n, -1), check_finite("C", C).reshape(-1, n), check_finite("D", D)
    h = [D.reshape(C.shape[0], B.shape[1])]
    X = B
    for _ in range(n + 1):
        h.append(C @ X)
        X = A @ X
    mags = np.array([_smax(M) for M in h])
    big = mags.max()
    for k, mag in enumerate(mags):
        if mag > rtol * big:
            return Asymptote(-k, float(mag), float(T))
    return Asymptote(0, 0.0, float(T))


@dataclass(frozen=True)
class Sensitivity:
    """``S`` and ``V = I - S`` on a frequency grid, with asymptotes.

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies [Hz], shape ``(k,)``.
    S, V : numpy.ndarray
        Complex responses, shape ``(k, p, p)``.
    S_low : Asymptote
        Low-frequency asymptote of ``S`` (order ``nI``: integrators in the loop).
    V_high : Asymptote
        High-frequency asymptote of ``V`` (order ``-r``: relative degree).
    T : float
    what : str
        ``"predictor"`` or ``"loop"``.
    """

    f: np.ndarray
    S: np.ndarray
    V: np.ndarray
    S_low: Asymptote
    V_high: Asymptote
    T: float
    what: str
    matrices: tuple = field(default=(), repr=False)

    @property
    def S_mag(self) -> np.ndarray:
        """``|S(f)|`` (max singular value), shape ``(k,)``."""
        return magnitude(self.S)

    @property
    def V_mag(self) -> np.ndarray:
        """``|V(f)|`` (max singular value), shape ``(k,)``."""
        return magnitude(self.V)


def frequency_grid(T: float, f_min: float | None = None, n: int = 400) -> np.ndarray:
    """Log grid from ``f_min`` (default ``1e-4 / T``) to just below Nyquist ``1/(2T)`` [Hz], shape ``(n,)``."""
    fN = 0.5 / T
    f_min = 1e-4 / T if f_min is None else float(f_min)
    if not 0 < f_min < fN:
        raise DesignError(f"f_min: expected 0 < f_min < Nyquist {fN:g} Hz, got {f_min}")
    return np.geomspace(f_min, fN * 0.999, int(n))


def _sens(As, Bs, Cs, Ds, T, f, what) -> Sensitivity:
    f = check_finite("f", f).reshape(-1)
    S = freqresp(As, Bs, Cs, Ds, f, T)
    p = Ds.shape[0]
    V = np.eye(p)[None] - S
    S_low = low_frequency_asymptote(As, Bs, Cs, Ds, T)
    V_high = high_frequency_asymptote(As, Bs, -Cs, np.eye(p) - Ds, T)
    return Sensitivity(f, S, V, S_low, V_high, float(T), what, (As, Bs, Cs, Ds))


def predictor_sensitivity(predictor, f) -> Sensitivity:
    """``S`` and ``V`` of the prediction-error loop (Sec 14.4).

    Parameters
    ----------
    predictor : Predictor
        From :func:`~emcraft.design.emc.design_predictor`.
    f : array_like
        Frequencies [Hz] (> 0 and below Nyquist), shape ``(k,)``.

    Returns
    -------
    Sensitivity
        ``S`` is the transfer ``y_meas -> e_m``, ``V`` the transfer ``y_meas -> y_hat``.
    """
    As, Bs, Cs, Ds = predictor.error_matrices()
    return _sens(As, Bs, Cs, Ds, predictor.em.T, f, "predictor")


@dataclass(frozen=True)
class ClosedLoop:
    """Linear closed loop of a controller, a discrete plant and the computational delay.

    State ``X = [xp, q, z]`` (plant, delayed commands, controller). Inputs ``[n, w, r]``: additive
    measurement disturbance (``ny``), plant disturbances (``nw``), controller references (``nr``).
    Outputs ``[y, y_meas, u_applied, out, xp]``.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        The closed loop.
    inputs, outputs : tuple of str
        Names of the columns of ``B`` and rows of ``C`` (``n_{y}``, plant disturbance names, reference
        names; ``{y}``, ``{y}_meas``, ``{u}_applied``, controller diagnostics, plant states).
    T : float
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    T: float

    def select(self, inputs: Sequence[str], outputs: Sequence[str], output_weights=None):
        """Sub-system ``(A, B_sel, C_sel, D_sel)``; ``output_weights`` (shape ``(k, len(outputs))``) combines rows."""
        for nm in inputs:
            if nm not in self.inputs:
                raise DesignError(f"inputs: {nm!r} is not a closed-loop input; inputs are {list(self.inputs)}")
        for nm in outputs:
            if nm not in self.outputs:
                raise DesignError(f"outputs: {nm!r} is not a closed-loop output; outputs are {list(self.outputs)}")
        ii = [self.inputs.index(n) for n in inputs]
        oo = [self.outputs.index(n) for n in outputs]
        C, D = self.C[oo], self.D[oo][:, ii]
        if output_weights is not None:
            W = np.atleast_2d(np.asarray(output_weights, float))
            C, D = W @ C, W @ D
        return self.A, self.B[:, ii], C, D

    def eigenvalues(self) -> np.ndarray:
        """Closed-loop eigenvalues, complex, shape ``(n,)``."""
        return np.linalg.eigvals(self.A)

    def freqresp(self, inputs, outputs, f, output_weights=None) -> np.ndarray:
        """Frequency response of a sub-system, shape ``(k, p, m)``."""
        return freqresp(*self.select(inputs, outputs, output_weights), f, self.T)


def plant_matrices(plant: Model, controller: Controller | None = None, p=None):
    """``(A, B, G, C, D, Dw)`` of a discrete LTI plant, inputs/outputs ordered like the controller's.

    Parameters
    ----------
    plant : Model
        Discrete (e.g. ``discretize(true_plant, T, "zoh")``), linear; inputs named like the controller's
        commands, outputs (at least) like its measurements.
    controller : Controller, optional
        For ordering and checks.
    p : optional
        Parameters.
    """
    if plant.kind != "discrete":
        raise DesignError(f"plant: {plant.name} is continuous; discretize it at the controller period first")
    m = linear_matrices(plant, 0.0, p=p)
    A, B, G, C, D, Dw = m["A"], m["B"], m["G"], m["C"], m["D"], m["Dw"]
    if controller is not None:
        if abs(plant.T - controller.T) > 1e-12 * controller.T:
            raise DesignError(f"plant: period {plant.T} s differs from the controller's {controller.T} s")
        miss_u = [c for c in controller.commands if c not in plant.inputs]
        miss_y = [c for c in controller.measurements if c not in plant.outputs]
        if miss_u or miss_y:
            raise DesignError(
                f"plant: {plant.name} lacks inputs {miss_u} / outputs {miss_y} of controller {controller.name}; "
                "name the plant signals like the controller's commands and measurements"
            )
        iu = [plant.inputs.index(c) for c in controller.commands]
        iy = [plant.outputs.index(c) for c in controller.measurements]
        B, C, D, Dw = B[:, iu], C[iy], D[iy][:, iu], Dw[iy]
    return A, B, G, C, D, Dw


def closed_loop(controller: Controller, plant: Model, *, delay_steps: int | None = None, p=None) -> ClosedLoop:
    """The linear closed loop of an assembled controller with a discrete plant.

    Parameters
    ----------
    controller : Controller
        Linearised exactly (CasADi Jacobians of ``step`` at ``z0``, zero measurement and reference).
    plant : Model
        Discrete LTI plant at the controller's period (the embedded model or a truth model).
    delay_steps : int, optional
        Command delay in samples (default ``controller.delay_steps``).
    p : optional
        Plant parameters.

    Returns
    -------
    ClosedLoop

    Notes
    -----
    The plant's direct feedthrough of the command must vanish when ``delay_steps = 0``.
    """
    d = controller.delay_steps if delay_steps is None else int(delay_steps)
    Ap, Bp, Gp, Cp, Dp, Dwp = plant_matrices(plant, controller, p)
    if d == 0 and np.abs(Dp).max(initial=0) > 0:
        raise DesignError("plant: direct feedthrough of the command with delay_steps = 0 is an algebraic loop")
    st = controller.step
    nz, ny, nr = st.numel_in(1), st.numel_in(2), st.numel_in(3)
    nu, no = st.numel_out(1), st.numel_out(2)
    zs, ys, rs = ca.SX.sym("z", nz), ca.SX.sym("y", ny), ca.SX.sym("r", nr)
    zn, u, out = st(0.0, zs, ys, rs)
    jac = ca.Function("ctrl_jacobians", [zs, ys, rs], [ca.jacobian(e, v) for e in (zn, u, out) for v in (zs, ys, rs)])
    vals = [np.asarray(ca.DM(v).full()) for v in jac(controller.z0, np.zeros(ny), np.zeros(nr))]
    Ak, Bk, Ek, Ck, Dk, Fk, Co, Do, Fo = vals
    npx, nw = Ap.shape[0], Gp.shape[1]
    nq = d * nu
    n = npx + nq + nz
    A = np.zeros((n, n))
    B = np.zeros((n, ny + nw + nr))
    ix, iz = slice(0, npx), slice(npx + nq, n)
    # applied command: last delay state (d >= 1) or the current command (d = 0)
    # y_meas = Cp xp + Dp ua + Dwp w + n
    if d >= 1:
        Sa = np.zeros((nu, n))
        Sa[:, npx + (d - 1) * nu : npx + d * nu] = np.eye(nu)
        Ya = np.zeros((ny, n))
        Ya[:, ix] = Cp
        Ya += Dp @ Sa
        Yb = np.hstack([np.eye(ny), Dwp, np.zeros((ny, nr))])
        Ua = Ck @ np.eye(nz, n, npx + nq) + Dk @ Ya  # controller command as function of X
        Ub = Dk @ Yb + np.hstack([np.zeros((nu, ny + nw)), Fk])
        A[ix, ix] = Ap
        A[ix] += Bp @ Sa
        B[ix, ny : ny + nw] = Gp
        A[npx : npx + nu] = Ua
        B[npx : npx + nu] = Ub
        for k in range(1, d):
            A[npx + k * nu : npx + (k + 1) * nu, npx + (k - 1) * nu : npx + k * nu] = np.eye(nu)
    else:
        # u = Ck z + Dk (Cp xp + Dwp w + n) + Fk r applied at once
        Ya = np.zeros((ny, n))
        Ya[:, ix] = Cp
        Yb = np.hstack([np.eye(ny), Dwp, np.zeros((ny, nr))])
        Sa = Ck @ np.eye(nz, n, npx + nq) + Dk @ Ya
        Sb = Dk @ Yb + np.hstack([np.zeros((nu, ny + nw)), Fk])
        A[ix, ix] = Ap
        A[ix] += Bp @ Sa
        B[ix] = Bp @ Sb
        B[ix, ny : ny + nw] += Gp
    A[iz] = Ak @ np.eye(nz, n, npx + nq) + Bk @ Ya
    B[iz] = Bk @ Yb + np.hstack([np.zeros((nz, ny + nw)), Ek])
    ytrue_C = Ya.copy()
    ytrue_D = np.hstack([np.zeros((ny, ny)), Dwp, np.zeros((ny, nr))])
    ymeas_C, ymeas_D = Ya, Yb
    if d >= 1:
        ua_C, ua_D = Sa, np.zeros((nu, ny + nw + nr))
    else:
        ua_C, ua_D = Sa, Sb
    out_C = Co @ np.eye(nz, n, npx + nq) + Do @ Ya
    out_D = Do @ Yb + np.hstack([np.zeros((no, ny + nw)), Fo])
    xp_C = np.eye(npx, n)
    C = np.vstack([ytrue_C, ymeas_C, ua_C, out_C, xp_C])
    D = np.vstack([ytrue_D, ymeas_D, ua_D, out_D, np.zeros((npx, ny + nw + nr))])
    ins = tuple(f"n_{m}" for m in controller.measurements) + tuple(plant.disturbances) + tuple(controller.references)
    outs = (
        tuple(controller.measurements)
        + tuple(f"{m}_meas" for m in controller.measurements)
        + tuple(f"{c}_applied" for c in controller.commands)
        + tuple(controller.diagnostics)
        + tuple(f"{s}_plant" for s in plant.states)
    )
    return ClosedLoop(A, B, C, D, ins, outs, float(controller.T))


def loop_sensitivity(controller: Controller, plant: Model, f, *, delay_steps: int | None = None) -> Sensitivity:
    """Output sensitivity ``S = (I + L)^-1`` and ``V = I - S`` of the whole loop (Sec 14.3).

    Parameters
    ----------
    controller : Controller
    plant : Model
        Discrete LTI plant (usually the embedded model's controllable part or a truth model).
    f : array_like
        Frequencies [Hz], shape ``(k,)``.
    delay_steps : int, optional

    Returns
    -------
    Sensitivity
        ``S``: additive measured-output disturbance -> measured output. ``V`` multiplies a multiplicative
        output uncertainty in the stability inequality.
    """
    cl = closed_loop(controller, plant, delay_steps=delay_steps)
    ins = [f"n_{m}" for m in controller.measurements]
    outs = [f"{m}_meas" for m in controller.measurements]
    As, Bs, Cs, Ds = cl.select(ins, outs)
    return _sens(As, Bs, Cs, Ds, controller.T, f, "loop")


__all__ = [
    "magnitude",
    "Asymptote",
    "low_frequency_asymptote",
    "high_frequency_asymptote",
    "Sensitivity",
    "frequency_grid",
    "predictor_sensitivity",
    "ClosedLoop",
    "plant_matrices",
    "closed_loop",
    "loop_sensitivity",
]
