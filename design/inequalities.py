"""Stability and performance inequalities of EMC (Sec 14.2-14.4), with uncertainty models.

**Stability inequality** (small gain): with a nominally stable loop of complementary sensitivity ``V`` and
sensitivity ``S``, the loop with the uncertain plant stays stable if::

    eta(f) = |V(f)| |dP(f)| + |S(f)| |dH(f)| <= eta_max < 1   for every f,

``dP`` the multiplicative neglected dynamics (delays, actuator lags, unmodelled resonances, gain sectors)
and ``dH`` the uncertainty weighted by ``S`` (parametric errors the disturbance dynamics absorb).
Several multiplicative ``dP`` terms in cascade combine as ``prod(1 + |dP_k|) - 1`` (an upper bound of
``|prod(1 + dP_k) - 1|``; it is the sum to first order). :func:`stability_inequality` returns the margin
``1 - max eta``, the worst frequency and the violated bands. When every uncertainty also knows its complex
response (a specific true plant), it also counts the unstable closed-loop poles **exactly** by the
argument principle: with a stable nominal loop and a stable ``dP``,
``1 + V dP = (1 + L_true)/(1 + L)`` winds ``-n_unstable`` times around 0 along the unit circle.

**Performance inequality**: ``|S|^2 S_d + |V|^2 S_wm <= S_req`` on a band (one-sided PSDs), or in general
``sum_k |H_k|^2 S_k <= S_req`` (:func:`performance_inequality`).

Reference: Canuto et al. (2018), Sec 14.3-14.4 (stability and performance inequalities); Zhou, Doyle, Glover,
*Robust and Optimal Control* (1996), small-gain theorem.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.errors import DesignError, InputError
from ..symbolic.model import Model
from .sensitivity import Sensitivity, magnitude
from .systems import freqresp


@dataclass(frozen=True)
class Uncertainty:
    """An uncertainty model: magnitude bound and (optionally) complex response on any grid.

    Attributes
    ----------
    name : str
    bound : callable
        ``f [Hz] -> |dP(f)|``, shape ``(k,)``.
    response : callable or None
        ``f -> dP(f)`` complex, shape ``(k,)`` (SISO) or ``(k, p, p)``; needed for the exact pole count.
    acts_on : {"V", "S"}
        Which sensitivity weights it: ``"V"`` for neglected dynamics ``dP``, ``"S"`` for ``dH``.
    """

    name: str
    bound: Callable[[np.ndarray], np.ndarray]
    response: Callable[[np.ndarray], np.ndarray] | None = None
    acts_on: str = "V"


def delay_uncertainty(tau: float) -> Uncertainty:
    """Unmodelled delay ``tau`` [s]: ``dP = exp(-j 2 pi f tau) - 1``, ``|dP| = 2 |sin(pi f tau)|``.

    Notes
    -----
    Canuto et al. (2018), Sec 14.2. The response is that of a continuous delay; for a delay of an integer
    number of periods it is the exact discrete ``z^-k - 1``.
    """
    tau = float(check_finite("tau", tau))
    if tau < 0:
        raise InputError(f"tau: expected a delay >= 0 [s], got {tau}")
    return Uncertainty(
        f"delay {tau:g} s",
        lambda f: 2 * np.abs(np.sin(np.pi * np.asarray(f) * tau)),
        lambda f: np.exp(-2j * np.pi * np.asarray(f) * tau) - 1,
    )


def lag_uncertainty(tau: float) -> Uncertainty:
    """Unmodelled first-order lag (actuator bandwidth ``1/(2 pi tau)``): ``dP = 1/(1 + j 2 pi f tau) - 1``.

    ``|dP| = 2 pi f tau / sqrt(1 + (2 pi f tau)^2)`` (Canuto et al. 2018, Sec 14.2).
    """
    tau = float(check_finite("tau", tau))
    if tau < 0:
        raise InputError(f"tau: expected a time constant >= 0 [s], got {tau}")

    def resp(f):
        s = 2j * np.pi * np.asarray(f) * tau
        return 1 / (1 + s) - 1

    return Uncertainty(f"lag {tau:g} s", lambda f: np.abs(resp(f)), resp)


def resonance_uncertainty(f_r: float, zeta: float, participation: float) -> Uncertainty:
    """Unmodelled lightly damped mode on a rigid-body (double-integrator) plant.

    ``P_true = P (1 + dP)`` with ``dP(s) = mu s^2 / (s^2 + 2 zeta w_r s + w_r^2)``, ``w_r = 2 pi f_r``:
    the mode adds ``mu / (s^2 + ...)`` per unit of the rigid ``1/s^2``. ``|dP|`` peaks at about
    ``mu / (2 zeta)`` at ``f_r`` and tends to ``mu`` above it.

    Parameters
    ----------
    f_r : float
        Modal frequency [Hz].
    zeta : float
        Modal damping ratio, ``> 0``.
    participation : float
        ``mu``: modal participation (ratio of the modal to the rigid high-frequency gain), ``>= 0``.

    Notes
    -----
    Canuto et al. (2018), Sec 4.7 (flexible appendages) and Ch 14 (SISO case study).
    """
    f_r, zeta, mu = (
        float(check_finite(n, v)) for n, v in (("f_r", f_r), ("zeta", zeta), ("participation", participation))
    )
    if f_r <= 0 or zeta <= 0 or mu < 0:
        raise InputError(f"f_r, zeta, participation: expected > 0, > 0, >= 0, got {f_r}, {zeta}, {mu}")
    wr = 2 * np.pi * f_r

    def resp(f):
        s = 2j * np.pi * np.asarray(f)
        return mu * s**2 / (s**2 + 2 * zeta * wr * s + wr**2)

    return Uncertainty(f"mode {f_r:g} Hz zeta {zeta:g}", lambda f: np.abs(resp(f)), resp)


def parametric_uncertainty(delta: float, acts_on: str = "V") -> Uncertainty:
    """Gain sector: the true gain lies in ``[1 - delta, 1 + delta]`` times the nominal, ``|dP| = delta``.

    ``acts_on="S"`` models a parametric error absorbed by the disturbance dynamics (``dH``).
    """
    d = float(check_finite("delta", delta))
    if d < 0:
        raise InputError(f"delta: expected a relative sector half-width >= 0, got {d}")
    if acts_on not in ("V", "S"):
        raise InputError(f"acts_on: expected 'V' or 'S', got {acts_on!r}")
    return Uncertainty(f"gain sector +-{d:g}", lambda f: np.full(np.shape(f), d), None, acts_on)


def plant_uncertainty(
    true_plant: Model, nominal_plant: Model, inputs=None, outputs=None, name: str | None = None
) -> Uncertainty:
    """Multiplicative output uncertainty of a specific true plant: ``dP = (P_true - P) P^-1``.

    Parameters
    ----------
    true_plant, nominal_plant : Model
        Discrete LTI models at the same period, same command inputs and measured outputs (by name).
    inputs, outputs : sequence of str, optional
        Which commands and outputs (default: the nominal plant's).
    name : str, optional

    Returns
    -------
    Uncertainty
        With the exact complex response, so :func:`stability_inequality` can count unstable poles.
    """
    from ..symbolic.model import linear_matrices

    for mdl in (true_plant, nominal_plant):
        if mdl.kind != "discrete":
            raise DesignError(f"plant_uncertainty: {mdl.name} must be discrete (discretize it at the loop period)")
    if abs(true_plant.T - nominal_plant.T) > 1e-12 * nominal_plant.T:
        raise DesignError(f"plant_uncertainty: periods differ ({true_plant.T} vs {nominal_plant.T} s)")
    ins = list(nominal_plant.inputs if inputs is None else inputs)
    outs = list(nominal_plant.outputs if outputs is None else outputs)

    def mats(mdl):
        m = linear_matrices(mdl)
        for n in ins:
            if n not in mdl.inputs:
                raise DesignError(f"plant_uncertainty: {mdl.name} has no input {n!r}")
        for n in outs:
            if n not in mdl.outputs:
                raise DesignError(f"plant_uncertainty: {mdl.name} has no output {n!r}")
        iu = [mdl.inputs.index(n) for n in ins]
        iy = [mdl.outputs.index(n) for n in outs]
        return m["A"], m["B"][:, iu], m["C"][iy], m["D"][iy][:, iu]

    Mt, Mn = mats(true_plant), mats(nominal_plant)
    T = float(nominal_plant.T)

    def resp(f):
        Pt = freqresp(*Mt, f, T)
        Pn = freqresp(*Mn, f, T)
        if Pn.shape[1] == 1 and Pn.shape[2] == 1:
            return Pt[:, 0, 0] / Pn[:, 0, 0] - 1
        return (Pt - Pn) @ np.linalg.pinv(Pn)

    return Uncertainty(name or f"{true_plant.name} vs {nominal_plant.name}", lambda f: magnitude(resp(f)), resp)


def _bands(f: np.ndarray, bad: np.ndarray) -> list[tuple[float, float]]:
    out = []
    i = 0
    while i < bad.size:
        if bad[i]:
            j = i
            while j + 1 < bad.size and bad[j + 1]:
                j += 1
            out.append((float(f[i]), float(f[j])))
            i = j + 1
        else:
            i += 1
    return out


@dataclass(frozen=True)
class StabilityCheck:
    """Result of :func:`stability_inequality`.

    Attributes
    ----------
    holds : bool
        ``max eta < eta_max`` (sufficient for stability of the uncertain loop).
    margin : float
        ``eta_max - max eta`` (positive when the inequality holds).
    eta : float
        ``max_f eta(f)``.
    worst_frequency : float
        Argmax [Hz].
    violated_bands : list of (float, float)
        Frequency intervals [Hz] where ``eta(f) >= eta_max``.
    f : numpy.ndarray
        Grid [Hz].
    eta_f : numpy.ndarray
        ``eta(f)`` on the grid.
    terms : dict of str to numpy.ndarray
        ``|V||dP_k|`` or ``|S||dH_k|`` per uncertainty.
    n_unstable : int or None
        Exact number of unstable closed-loop poles of the uncertain loop (argument principle), when every
        uncertainty has a complex response; None otherwise (``basis`` says why).
    eta_max : float
    rigorous : bool
        True for a whole-loop sensitivity (a sufficient small-gain condition for the uncertain loop);
        False for a predictor-only sensitivity, where the check is the book's approximation.
    basis : str
        What the result stands on, in one sentence (the approximation and its validity, and why
        ``n_unstable`` is or is not counted).
    """

    holds: bool
    margin: float
    eta: float
    worst_frequency: float
    violated_bands: list
    f: np.ndarray = field(repr=False)
    eta_f: np.ndarray = field(repr=False)
    terms: dict = field(repr=False)
    n_unstable: int | None = None
    eta_max: float = 1.0
    rigorous: bool = True
    basis: str = ""


def _winding_unstable(sens: Sensitivity, responses: Sequence[Callable], n_grid: int) -> int:
    """Unstable poles of the loop with ``P_true = prod(I + dP_k) P`` from the winding of det(I + V dP)."""

    As, Bs, Cs, Ds = sens.matrices
    T = sens.T
    fN = 0.5 / T
    # dense grid on (0, fN]: logarithmic near 0 (slow phase changes) + linear (resonances)
    f = np.unique(np.concatenate([np.geomspace(fN * 1e-7, fN, n_grid // 2), np.linspace(fN * 1e-4, fN, n_grid)]))
    S = freqresp(As, Bs, Cs, Ds, f, T)
    p = S.shape[1]
    V = np.eye(p)[None] - S
    D = np.ones(f.size, complex)[:, None, None] * np.eye(p)[None]
    for r in responses:
        d = np.asarray(r(f))
        d = d[:, None, None] if d.ndim == 1 else d
        D = D @ (np.eye(p)[None] + d)
    Delta = D - np.eye(p)[None]
    F = np.linalg.det(np.eye(p)[None] + V @ Delta)
    if np.any(np.abs(F) < 1e-12):
        return -1  # a pole on the unit circle: marginal
    ph = np.unwrap(np.angle(F))
    half = (ph[-1] - ph[0]) / (2 * np.pi)
    wind = 2 * half  # conjugate symmetry of the lower half of the circle
    return int(round(-wind))


def stability_inequality(
    sens: Sensitivity,
    uncertainties: Sequence[Uncertainty],
    *,
    eta_max: float = 1.0,
    f=None,
    exact: bool = True,
    n_grid: int = 20000,
) -> StabilityCheck:
    """Check ``eta(f) = |V| (prod(1 + |dP_k|) - 1) + |S| sum |dH_k| < eta_max`` on a grid.

    Parameters
    ----------
    sens : Sensitivity
        From :func:`~emcraft.design.sensitivity.loop_sensitivity` (whole loop: a rigorous small-gain test)
        or :func:`~emcraft.design.sensitivity.predictor_sensitivity`.
    uncertainties : sequence of Uncertainty
    eta_max : float
        Required bound, ``<= 1`` (``< 1`` leaves a robustness margin).
    f : array_like, optional
        Grid [Hz] (default the grid of ``sens``).
    exact : bool
        Count the unstable poles exactly when every ``dP`` has a complex response (whole loop only).
    n_grid : int
        Points of the dense grid of the exact count.

    Returns
    -------
    StabilityCheck
        ``rigorous`` and ``basis`` say whether the result is the small-gain condition of the whole loop or
        the book's predictor-only approximation (valid when the control law is much faster than the
        predictor), and why ``n_unstable`` is or is not counted.

    Raises
    ------
    NonFiniteError
        Non-finite uncertainty magnitudes.
    """
    if not 0 < eta_max <= 1:
        raise InputError(f"eta_max: expected 0 < eta_max <= 1, got {eta_max}")
    if not uncertainties:
        raise InputError("uncertainties: give at least one uncertainty model")
    if f is None:
        fr = sens.f
        Vm, Sm = sens.V_mag, sens.S_mag
    else:
        fr = check_frequency_grid(f)
        As, Bs, Cs, Ds = sens.matrices
        S = freqresp(As, Bs, Cs, Ds, fr, sens.T)
        Sm = magnitude(S)
        Vm = magnitude(np.eye(S.shape[1])[None] - S)
    terms = {}
    prodV = np.ones_like(fr)
    sumS = np.zeros_like(fr)
    for unc in uncertainties:
        b = check_finite(f"uncertainty {unc.name}", unc.bound(fr)).reshape(-1)
        if np.any(b < 0):
            raise InputError(f"uncertainty {unc.name}: magnitudes must be >= 0")
        if unc.acts_on == "V":
            prodV = prodV * (1 + b)
            terms[unc.name] = Vm * b
        else:
            sumS = sumS + b
            terms[unc.name] = Sm * b
    eta_f = Vm * (prodV - 1) + Sm * sumS
    k = int(np.argmax(eta_f))
    eta = float(eta_f[k])
    bad = eta_f >= eta_max
    n_unst = None
    complex_ok = all(u.response is not None and u.acts_on == "V" for u in uncertainties)
    if sens.what == "loop":
        rigorous = True
        if exact and complex_ok:
            n_unst = _winding_unstable(sens, [u.response for u in uncertainties], n_grid)
            basis = "whole-loop sensitivity: small-gain condition; unstable poles counted exactly (argument principle)"
        else:
            basis = (
                "whole-loop sensitivity: small-gain condition; unstable poles not counted ("
                + ("exact=False" if not exact else "an uncertainty has no complex response or acts on S")
                + ")"
            )
    else:
        rigorous = False
        basis = (
            "predictor-only sensitivity: the book's approximation of the loop (Canuto et al. 2018, Sec 14.4), "
            "valid when the control law is much faster than the predictor; not a proof for the whole loop "
            "(use loop_sensitivity(controller, plant) for that and for the exact count of unstable poles)"
        )
    return StabilityCheck(
        bool(eta < eta_max), float(eta_max - eta), eta, float(fr[k]), _bands(fr, bad), fr, eta_f, terms, n_unst,
        eta_max, rigorous, basis,
    )  # fmt: skip


@dataclass(frozen=True)
class PerformanceCheck:
    """Result of :func:`performance_inequality`.

    Attributes
    ----------
    holds : bool
        ``S_pred <= S_req`` everywhere on the band.
    margin : float
        ``min_band S_req / S_pred`` (>= 1 when it holds).
    margin_db : float
        ``10 log10(margin)`` [dB].
    worst_frequency : float
        Argmin [Hz].
    violated_bands : list of (float, float)
    f : numpy.ndarray
        Grid on the band [Hz].
    S_pred, S_req : numpy.ndarray
        Predicted and required one-sided PSDs on the band [unit^2/Hz].
    """

    holds: bool
    margin: float
    margin_db: float
    worst_frequency: float
    violated_bands: list
    f: np.ndarray = field(repr=False)
    S_pred: np.ndarray = field(repr=False)
    S_req: np.ndarray = field(repr=False)


def _psd(name: str, S, f: np.ndarray) -> np.ndarray:
    v = S(f) if callable(S) else S
    a = check_finite(name, v)
    a = np.broadcast_to(a, f.shape) if a.ndim == 0 or a.size == 1 else a.reshape(-1)
    if a.shape != f.shape:
        raise InputError(f"{name}: expected a scalar, a callable or shape {f.shape}, got {a.shape}")
    if np.any(a < 0):
        raise InputError(f"{name}: a spectral density must be >= 0, got min {a.min():.3g}")
    return a


def check_frequency_grid(f, name: str = "f") -> np.ndarray:
    """A frequency grid [Hz]: finite, non-negative, strictly increasing, shape ``(k,)``; else :class:`InputError`."""
    fr = check_finite(name, f).reshape(-1)
    if fr.size == 0:
        raise InputError(f"{name}: empty frequency grid")
    if np.any(fr < 0):
        raise InputError(f"{name}: frequencies must be >= 0 [Hz] (one-sided spectra), got min {fr.min():.3g} Hz")
    if np.any(np.diff(fr) <= 0):
        k = int(np.argmax(np.diff(fr) <= 0))
        raise InputError(
            f"{name}: the frequency grid must be strictly increasing (f[{k}] = {fr[k]:.6g} Hz, f[{k + 1}] = "
            f"{fr[k + 1]:.6g} Hz); sort it (np.unique)"
        )
    return fr


def performance_inequality(
    f, terms: Sequence[tuple], S_req, band: tuple[float, float] | None = None
) -> PerformanceCheck:
    """Check ``sum_k |H_k(f)|^2 S_k(f) <= S_req(f)`` on a band.

    Parameters
    ----------
    f : array_like
        Grid [Hz], shape ``(k,)``.
    terms : sequence of (H, S_in)
        ``H`` complex or magnitude on the grid (shape ``(k,)`` or ``(k, p, m)`` -> max singular value),
        ``S_in`` one-sided input PSD [unit^2/Hz]: scalar, array ``(k,)`` or callable ``f -> (k,)``.
    S_req : float, array or callable
        Required one-sided PSD bound [unit^2/Hz].
    band : (float, float), optional
        ``[f_lo, f_hi]`` [Hz]; default the whole grid.

    Returns
    -------
    PerformanceCheck

    Raises
    ------
    NonFiniteError
        Non-finite spectra or responses. ``InputError`` for negative densities, an empty band, or a
        negative, unsorted or repeated frequency grid.
    """
    fr = check_frequency_grid(f)
    pred = np.zeros_like(fr)
    for k, (H, S_in) in enumerate(terms):
        Hm = magnitude(check_finite(f"terms[{k}] H", np.abs(H)) if not np.iscomplexobj(H) else np.asarray(H))
        if not np.all(np.isfinite(Hm)):
            check_finite(f"terms[{k}] H", Hm)
        if Hm.shape != fr.shape:
            raise InputError(f"terms[{k}]: H has {Hm.shape[0]} frequencies, the grid {fr.size}")
        pred = pred + Hm**2 * _psd(f"terms[{k}] S_in", S_in, fr)
    req = _psd("S_req", S_req, fr)
    sel = np.ones(fr.size, bool) if band is None else (fr >= band[0]) & (fr <= band[1])
    if not np.any(sel):
        raise InputError(f"band: {band} contains no grid frequency (grid {fr[0]:.3g}..{fr[-1]:.3g} Hz)")
    fb, pb, rb = fr[sel], pred[sel], req[sel]
    with np.errstate(divide="ignore"):
        ratio = np.where(pb > 0, rb / np.where(pb > 0, pb, 1), np.inf)
    k = int(np.argmin(ratio))
    m = float(ratio[k])
    return PerformanceCheck(
        bool(m >= 1),
        m,
        float(10 * np.log10(m)) if np.isfinite(m) and m > 0 else float("inf"),
        float(fb[k]),
        _bands(fb, ratio < 1),
        fb,
        pb,
        rb,
    )


def performance_inequality_sv(sens: Sensitivity, S_d, S_wm, S_req, band=None) -> PerformanceCheck:
    """The book's form ``|S|^2 S_d + |V|^2 S_wm <= S_req`` on the grid of ``sens`` (Sec 14.4).

    Parameters
    ----------
    sens : Sensitivity
    S_d : float, array or callable
        PSD of the disturbance seen by ``S`` (e.g. the disturbance-driven output) [unit^2/Hz].
    S_wm : float, array or callable
        PSD of the measurement noise seen by ``V`` [unit^2/Hz].
    S_req : float, array or callable
        Requirement [unit^2/Hz].
    band : (float, float), optional
    """
    return performance_inequality(sens.f, [(sens.S, S_d), (sens.V, S_wm)], S_req, band)


__all__ = [
    "Uncertainty",
    "check_frequency_grid",
    "delay_uncertainty",
    "lag_uncertainty",
    "resonance_uncertainty",
    "parametric_uncertainty",
    "plant_uncertainty",
    "StabilityCheck",
    "stability_inequality",
    "PerformanceCheck",
    "performance_inequality",
    "performance_inequality_sv",
]
