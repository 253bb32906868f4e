"""Pointing and performance requirements stated the ECSS way, verified on simulated signals.

Error indices of ECSS-E-ST-60-10C (*Control performance*, 2008), temporal statistical interpretation:
each index is a signal built from the error time series ``e(t)``, and the requirement ``index <= bound``
must hold for a fraction ``confidence`` of the time (0.997 for the usual "3 sigma"):

- **APE**, absolute performance error: ``e(t)`` itself;
- **MPE**, mean performance error: the mean of ``e`` over windows of length ``window``;
- **RPE**, relative performance error: ``e(t)`` minus the mean of the window that contains ``t``;
- **PDE**, performance drift error: difference of the means of two windows ``delta`` apart;
- **spectral**: the amplitude spectral density of ``e`` on a band, against a mask (GOCE states its
  drag-free and attitude requirements this way, Canuto 2008).

Vector errors (``(n, 3)`` per-axis angles) are judged per axis or by their norm (``axis="norm"``).
Every check returns a :class:`RequirementResult` with its value, bound, margin and pass/fail.
Reference: Canuto et al. (2018), Sec 12.3; ECSS-E-ST-60-10C.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.errors import InputError
from ..symbolic.spectral import welch_psd


@dataclass(frozen=True)
class RequirementResult:
    """Outcome of one requirement.

    Attributes
    ----------
    name : str
    value : float
        The index at the stated confidence (or the worst ASD ratio for spectral checks).
    bound : float
        The requirement.
    unit : str
    passed : bool
    margin : float
        ``1 - value / bound`` (positive when met).
    detail : str
        Axis, confidence, window, worst frequency...
    """

    name: str
    value: float
    bound: float
    unit: str
    passed: bool
    margin: float
    detail: str = ""


def _series(name: str, e, t=None) -> tuple[np.ndarray, np.ndarray | None]:
    a = check_finite(name, e)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] < 2:
        raise InputError(f"{name}: expected shape (n,) or (n, k) with n >= 2 samples, got {np.shape(e)}")
    tt = None
    if t is not None:
        tt = check_finite("t", t).reshape(-1)
        if tt.size != a.shape[0] or np.any(np.diff(tt) <= 0):
            raise InputError(f"t: expected {a.shape[0]} strictly increasing times [s], got {tt.size}")
    return a, tt


def _reduce(a: np.ndarray, axis) -> tuple[np.ndarray, str]:
    if axis == "norm":
        return np.linalg.norm(a, axis=1), "norm"
    if axis is None:
        return np.abs(a), "per axis"
    if not 0 <= int(axis) < a.shape[1]:
        raise InputError(f"axis: expected 'norm', None or 0..{a.shape[1] - 1}, got {axis}")
    return np.abs(a[:, int(axis)]), f"axis {int(axis)}"


def _result(name, samples: np.ndarray, bound: float, unit: str, confidence: float, detail: str) -> RequirementResult:
    if not 0 < confidence <= 1:
        raise InputError(f"confidence: expected a fraction in (0, 1], got {confidence}")
    if not np.isfinite(bound) or bound <= 0:
        raise InputError(f"bound: expected a positive requirement, got {bound}")
    v = float(np.max(np.quantile(samples, confidence, axis=0)))
    return RequirementResult(
        name, v, float(bound), unit, bool(v <= bound), float(1 - v / bound), f"{detail}, confidence {confidence:g}"
    )


def window_means(e, T: float, window: float) -> np.ndarray:
    """Means of ``e`` over consecutive non-overlapping windows of ``window`` seconds.

    Parameters
    ----------
    e : array_like, shape ``(n,)`` or ``(n, k)``
    T : float
        Sampling period [s].
    window : float
        Window length [s], at least one sample and at most the record.

    Returns
    -------
    numpy.ndarray, shape ``(m, k)``
    """
    a, _ = _series("e", e)
    m = int(round(window / T))
    if m < 1 or m > a.shape[0]:
        raise InputError(f"window: expected between T = {T} s and the record length {a.shape[0] * T} s, got {window}")
    n = (a.shape[0] // m) * m
    return a[:n].reshape(-1, m, a.shape[1]).mean(axis=1)


def ape(e, bound: float, *, unit: str = "rad", confidence: float = 0.997, axis="norm") -> RequirementResult:
    """Absolute performance error: ``|e(t)|`` at the confidence level (ECSS-E-ST-60-10C, 5.2).

    Parameters
    ----------
    e : array_like, shape ``(n,)`` or ``(n, k)``
        Error samples (e.g. per-axis attitude errors [rad]).
    bound : float
        Requirement in ``unit``.
    unit : str
    confidence : float
        Fraction of time the bound must hold.
    axis : {"norm", None, int}
        Judge the vector norm, every axis (the worst counts), or one axis.

    Returns
    -------
    RequirementResult
    """
    a, _ = _series("e", e)
    x, detail = _reduce(a, axis)
    return _result("APE", x, bound, unit, confidence, detail)


def mpe(
    e, T: float, window: float, bound: float, *, unit: str = "rad", confidence: float = 0.997, axis="norm"
) -> RequirementResult:
    """Mean performance error: window means of ``e`` (ECSS-E-ST-60-10C, 5.2). See :func:`ape`."""
    x, detail = _reduce(window_means(e, T, window), axis)
    return _result("MPE", x, bound, unit, confidence, f"{detail}, window {window:g} s")


def rpe(
    e, T: float, window: float, bound: float, *, unit: str = "rad", confidence: float = 0.997, axis="norm"
) -> RequirementResult:
    """Relative performance error: ``e(t)`` minus the mean of its window (ECSS-E-ST-60-10C, 5.2).

    Parameters
    ----------
    e : array_like, shape ``(n,)`` or ``(n, k)``
    T : float
        Sampling period [s].
    window : float
        Window length [s].
    bound : float
    unit, confidence, axis
        As in :func:`ape`.
    """
    a, _ = _series("e", e)
    m = int(round(window / T))
    means = window_means(a, T, window)
    n = means.shape[0] * m
    rel = a[:n] - np.repeat(means, m, axis=0)
    x, detail = _reduce(rel, axis)
    return _result("RPE", x, bound, unit, confidence, f"{detail}, window {window:g} s")


def pde(
    e, T: float, window: float, delta: float, bound: float, *, unit: str = "rad", confidence: float = 0.997, axis="norm"
) -> RequirementResult:
    """Performance drift error: difference of window means ``delta`` seconds apart (ECSS 5.2)."""
    means = window_means(e, T, window)
    k = int(round(delta / window))
    if k < 1 or k >= means.shape[0]:
        raise InputError(f"delta: expected a multiple of the window between {window} s and the record, got {delta}")
    x, detail = _reduce(means[k:] - means[:-k], axis)
    return _result("PDE", x, bound, unit, confidence, f"{detail}, window {window:g} s, delta {delta:g} s")


def asd_bound(
    e,
    T: float,
    band: tuple[float, float],
    mask: float | Callable[[np.ndarray], np.ndarray],
    *,
    unit: str = "rad/sqrt(Hz)",
    nperseg: int | None = None,
    axis=None,
    bins_per_decade: int | None = 10,
) -> RequirementResult:
    """Spectral requirement: the ASD of ``e`` stays below ``mask(f)`` on ``band``.

    Parameters
    ----------
    e : array_like, shape ``(n,)`` or ``(n, k)``
    T : float
        Sampling period [s].
    band : (float, float)
        Frequency band [Hz].
    mask : float or callable
        ASD bound [unit] (constant or a function of frequency [Hz]).
    unit : str
    nperseg : int, optional
        Welch segment length (default ``2 / (band[0] T)`` samples, at least 256, at most the record).
    bins_per_decade : int or None
        Average the PSD in logarithmic frequency bins before comparing (default 10 per decade; ``None``
        compares raw Welch bins, whose maximum overstates the density by the estimator's scatter).
    axis : {None, "norm", int}
        Every axis (worst counts), the norm is not meaningful spectrally and is rejected, or one axis.

    Returns
    -------
    RequirementResult
        ``value`` is the worst ratio ``ASD / mask`` on the band, ``bound`` is 1; ``detail`` names the
        worst frequency. Canuto (2008) for the GOCE spectral requirements.
    """
    a, _ = _series("e", e)
    if axis == "norm":
        raise InputError("axis: a spectral bound applies per axis; pass None (all axes) or an axis index")
    if axis is not None:
        a = a[:, [int(axis)]]
    f_lo, f_hi = band
    if not 0 < f_lo < f_hi <= 0.5 / T:
        raise InputError(f"band: expected 0 < f_lo < f_hi <= Nyquist {0.5 / T:g} Hz, got {band}")
    if nperseg is None:
        nperseg = min(a.shape[0], max(256, int(2.0 / (f_lo * T))))
    f, S = welch_psd(a, T, nperseg=nperseg)
    sel = (f >= f_lo) & (f <= f_hi)
    if not np.any(sel):
        raise InputError(f"band: no Welch frequency inside {band} Hz; use a longer record or nperseg")
    f, S = f[sel], S[sel]
    if bins_per_decade:
        # average the PSD in logarithmic bins: the max of raw Welch bins overstates a flat spectrum
        edges = 10 ** np.arange(np.log10(f_lo), np.log10(f_hi) + 1 / bins_per_decade, 1 / bins_per_decade)
        idx = np.digitize(f, edges)
        keep = np.unique(idx)
        f = np.array([np.exp(np.mean(np.log(f[idx == k]))) for k in keep])
        S = np.vstack([S[idx == k].mean(axis=0) for k in keep])
    asd = np.sqrt(S)
    m = mask(f) if callable(mask) else np.full(f.size, float(mask))
    m = np.asarray(m, dtype=float).reshape(-1, 1)
    ratio = asd / m
    i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    v = float(ratio[i, j])
    return RequirementResult(
        "ASD", v, 1.0, "ASD/mask", bool(v <= 1.0), float(1 - v),
        f"worst at {f[i]:.4g} Hz (axis {j}), ASD {asd[i, j]:.3g} {unit} vs mask {m[i, 0]:.3g}",
    )  # fmt: skip


def requirement_table(results: Sequence[RequirementResult], not_claimed: Sequence[str | None] | None = None) -> str:
    """Readable table of requirement results: name, value, bound, margin, PASS/FAIL, claimed, detail.

    Parameters
    ----------
    results : sequence of RequirementResult
    not_claimed : sequence of str or None, optional
        Per row, why the study does not claim it (``None``: claimed, the default for every row). A row
        that is reported but not claimed says so, so a FAIL there is not read next to "all claims hold"
        as a broken claim.

    Returns
    -------
    str
    """
    results = list(results)
    why = list(not_claimed) if not_claimed is not None else [None] * len(results)
    if len(why) != len(results):
        raise InputError(f"not_claimed: expected one entry per result ({len(results)}), got {len(why)}")
    lines = [f"{'requirement':<10} {'value':>12} {'bound':>12} {'margin':>8}  verdict  claimed  detail"]
    for r, w in zip(results, why):
        lines.append(
            f"{r.name:<10} {r.value:12.4g} {r.bound:12.4g} {r.margin:8.1%}  {'PASS' if r.passed else 'FAIL':<7}  "
            f"{'yes' if w is None else 'no':<7}  {r.unit}; {r.detail}" + ("" if w is None else f"; not claimed: {w}")
        )
    return "\n".join(lines)


__all__ = ["RequirementResult", "window_means", "ape", "mpe", "rpe", "pde", "asd_bound", "requirement_table"]
