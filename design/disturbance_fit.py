"""Fit an embedded disturbance model to a spectral density or a time series (Sec 4.8).

The stochastic components of :mod:`emcraft.symbolic.disturbances` (random walks, integrated random walks,
oscillators at known frequencies, a white floor) have closed-form PSDs. Their parameters (every
``sigma``; optionally the oscillators' damping ``zeta`` and frequency ``f0``) are fitted by nonlinear least
squares on the **logarithm** of the PSD over a band, with data and model averaged over the same
logarithmically spaced frequency bins (so each decade weighs the same and the Welch scatter is smoothed).
The optimiser is ``scipy.optimize.least_squares`` (trust-region reflective, bounded); its status is
checked and a failure raises :class:`~emcraft.symbolic.errors.ConvergenceError`.

Canuto et al. (2018), Sec 4.8 (embedded model of disturbances fitted to spectral densities) and Sec 13.7.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.disturbances import (
    IntegratedRandomWalk,
    Oscillator,
    RandomWalk,
    WhiteNoise,
    check_components,
    component_psd,
    components_psd,
    disturbance_model,
    oscillator_matrix,
)
from ..symbolic.errors import ConvergenceError, InputError, ShapeError
from ..symbolic.model import Model
from ..symbolic.spectral import welch_psd

ZETA_BOUNDS = (1e-4, 0.9)
"""Bounds of a fitted oscillator damping ratio [-]."""


@dataclass(frozen=True)
class DisturbanceFit:
    """Result of :func:`fit_psd` / :func:`fit_series`.

    Attributes
    ----------
    components : tuple
        Fitted components (same kinds and order as the initial ones).
    T : float
        Sampling period [s].
    f : numpy.ndarray
        Bin-centre frequencies (geometric mean of each bin) [Hz], shape ``(m,)``.
    S_data, S_model : numpy.ndarray
        Bin-averaged data and fitted-model PSDs [unit^2/Hz], shape ``(m,)``.
    err_db : numpy.ndarray
        ``10 log10(S_model / S_data)`` per bin [dB].
    rms_db, max_db : float
        RMS and maximum absolute ``err_db`` over the band [dB].
    nfev : int
        Function evaluations of the optimiser.
    message : str
        The optimiser's message.
    """

    components: tuple
    T: float
    f: np.ndarray
    S_data: np.ndarray
    S_model: np.ndarray
    err_db: np.ndarray
    rms_db: float
    max_db: float
    nfev: int
    message: str

    def psd(self, f) -> np.ndarray:
        """PSD of the fitted model at frequencies ``f`` [Hz] (closed form, not bin-averaged)."""
        return components_psd(self.components, f, self.T)

    def model(self, name: str = "dist", output: str | None = None) -> Model:
        """The fitted discrete disturbance :class:`~emcraft.symbolic.model.Model` (see ``disturbance_model``)."""
        return disturbance_model(self.components, self.T, name=name, output=output)


def log_bins(f, S, band: tuple[float, float], bins_per_decade: int = 10):
    """Average a PSD over logarithmically spaced bins inside a band.

    Parameters
    ----------
    f, S : array_like, shape ``(m,)``
        Frequencies [Hz] and PSD values.
    band : (float, float)
        ``(f_min, f_max)`` [Hz], ``0 < f_min < f_max``.
    bins_per_decade : int

    Returns
    -------
    fc : numpy.ndarray, shape ``(k,)``
        Geometric centre of each non-empty bin [Hz].
    Sb : numpy.ndarray, shape ``(k,)``
        Mean of ``S`` in each bin.
    groups : list of numpy.ndarray
        Indices into ``f`` of each bin.
    """
    f = check_finite("f", f).reshape(-1)
    S = check_finite("S", S).reshape(-1)
    if f.shape != S.shape:
        raise ShapeError(f"S: expected the shape of f {f.shape}, got {S.shape}")
    lo, hi = (float(v) for v in band)
    if not 0 < lo < hi:
        raise InputError(f"band: expected 0 < f_min < f_max [Hz], got {band}")
    if int(bins_per_decade) != bins_per_decade or bins_per_decade < 1:
        raise InputError(f"bins_per_decade: expected a positive integer, got {bins_per_decade}")
    nb = max(1, int(math.ceil(bins_per_decade * math.log10(hi / lo))))
    edges = np.logspace(math.log10(lo), math.log10(hi), nb + 1)
    fc, Sb, groups = [], [], []
    for a, b in zip(edges[:-1], edges[1:]):
        idx = np.nonzero((f >= a) & (f < b))[0]
        if idx.size:
            fc.append(math.sqrt(a * b))
            Sb.append(float(np.mean(S[idx])))
            groups.append(idx)
    if len(fc) < 2:
        raise InputError(
            f"band: only {len(fc)} frequency bin(s) of the data fall in {band} Hz; use a longer record "
            "(finer resolution) or a wider band"
        )
    return np.array(fc), np.array(Sb), groups


def welch_kernel(nperseg: int, T: float, window: str = "hann", bins: int = 8, oversample: int = 8):
    """Spectral window of a Welch estimate: offsets and weights with ``E[S_hat(f)] = sum_m K_m S(f + d_m)``.

    Parameters
    ----------
    nperseg : int
        Welch segment length [samples].
    T : float
        Sampling period [s].
    window : str
        Window name for :func:`scipy.signal.get_window` (Welch's default ``"hann"``).
    bins, oversample : int
        Half-width of the kernel in frequency bins ``1/(nperseg T)`` and samples per bin.

    Returns
    -------
    d : numpy.ndarray, shape ``(2 bins oversample + 1,)``
        Frequency offsets [Hz].
    K : numpy.ndarray
        Weights summing to 1: ``T |W(d)|^2 / sum w^2`` (``W`` the window's DTFT), renormalised on the grid.

    Notes
    -----
    The expected value of a Welch estimate is the true PSD convolved with this kernel (Welch 1967); a line
    (deterministic harmonic) appears as the kernel's main lobe, which a fitted resonance reproduces only
    approximately unless the model is convolved too.
    """
    from scipy.signal import get_window

    if int(nperseg) != nperseg or nperseg < 16:
        raise InputError(f"nperseg: expected an integer segment length >= 16, got {nperseg}")
    w = get_window(window, int(nperseg))
    df = 1.0 / (nperseg * T)
    d = np.arange(-bins * oversample, bins * oversample + 1) * df / oversample
    n = np.arange(int(nperseg))
    W = np.exp(-2j * np.pi * np.outer(d, n) * T) @ w
    K = np.abs(W) ** 2
    return d, K / K.sum()


def _spec(components, fit_zeta, fit_f0):
    """Parameter layout: list of (component index, field, transform)."""
    spec = []
    for k, c in enumerate(components):
        spec.append((k, "sigma"))
        if isinstance(c, Oscillator):
            if fit_zeta:
                spec.append((k, "zeta"))
            if fit_f0:
                spec.append((k, "f0"))
    return spec


def _apply(components, spec, theta):
    comps = list(components)
    for (k, field), v in zip(spec, theta):
        comps[k] = dataclasses.replace(comps[k], **{field: float(math.exp(v))})
    return comps


def _initial(components, f_raw, S_raw, band, T):
    """Replace sigma <= 0 by a scale that makes the component alone meet the data at its own frequency."""
    lo, hi = band
    out = []
    for c in components:
        if c.sigma > 0:
            out.append(c)
            continue
        if isinstance(c, RandomWalk | IntegratedRandomWalk):
            f_ref = lo
        elif isinstance(c, WhiteNoise):
            f_ref = hi
        else:
            f_ref = c.f0
        i = int(np.argmin(np.abs(np.log(f_raw / f_ref))))
        unit = component_psd(dataclasses.replace(c, sigma=1.0), [f_raw[i]], T)[0]
        out.append(dataclasses.replace(c, sigma=math.sqrt(max(S_raw[i], 1e-300) / unit)))
    return out


def fit_psd(
    f,
    S,
    components: Sequence,
    T: float,
    band: tuple[float, float],
    bins_per_decade: int = 10,
    fit_zeta: bool = True,
    fit_f0: bool = False,
    f0_tolerance: float = 0.2,
    max_nfev: int = 2000,
    zeta_max: float = ZETA_BOUNDS[1],
    welch_nperseg: int | None = None,
    welch_window: str = "hann",
    zeta_min: float | None = None,
) -> DisturbanceFit:
    """Fit component parameters to a one-sided PSD over a band (log least squares on binned spectra).

    Parameters
    ----------
    f, S : array_like, shape ``(m,)``
        Frequencies [Hz] and one-sided PSD [unit^2/Hz] (e.g. from ``welch_psd``), ``S > 0`` in the band.
    components : sequence of RandomWalk, IntegratedRandomWalk, Oscillator, WhiteNoise
        Kinds, order and initial values; ``sigma <= 0``... pass ``sigma=0`` to let the fit initialise it.
    T : float
        Sampling period of the model [s] (the data's, for a Welch estimate).
    band : (float, float)
        Fitted band [Hz].
    bins_per_decade : int
        Logarithmic bins per decade.
    fit_zeta, fit_f0 : bool
        Also fit each oscillator's damping (within :data:`ZETA_BOUNDS`) / frequency (within
        ``+-f0_tolerance`` relative).
    max_nfev : int
        Budget of the optimiser.
    zeta_max : float
        Upper bound of a fitted damping ratio (``<= ZETA_BOUNDS[1]``); a small bound keeps the fitted
        oscillators close to the undamped embedded-model class.
    welch_nperseg : int, optional
        When ``S`` is a Welch estimate with this segment length, compare the data with the model's
        *expected Welch estimate* (the model PSD convolved with :func:`welch_kernel`) instead of the model
        PSD itself: lines and leakage are then modelled, not absorbed into the fitted damping. Oscillators
        and white noise use the exact expected Welch estimate from their autocovariance
        ``sigma^2 / (1 - r^2) r^k cos(theta k)`` and the window's autocorrelation (Welch 1967); walks, which
        are not stationary, use the closed-form PSD convolved with :func:`welch_kernel`.
    welch_window : str
        Welch window (``"hann"`` as in ``welch_psd``).
    zeta_min : float, optional
        Lower bound of a fitted damping ratio (default ``ZETA_BOUNDS[0] = 1e-4`` against a PSD, ``1e-7``
        against a Welch estimate, where a line's Welch signature is computed exactly and a nearly undamped
        oscillator is the right model of a deterministic harmonic).

    Returns
    -------
    DisturbanceFit

    Raises
    ------
    InputError, ShapeError
        Bad shapes, non-positive PSD in the band, too few bins.
    ConvergenceError
        The optimiser failed (its status and message are in the exception message).

    Notes
    -----
    Canuto et al. (2018), Sec 4.8. Residual per bin: ``log(mean_bin S_model) - log(mean_bin S_data)``.
    """
    from scipy.optimize import least_squares

    T = float(check_finite("T", T))
    if T <= 0:
        raise InputError(f"T: expected a sampling period > 0 [s], got {T}")
    comps = check_components(components)
    zeta_max = float(check_finite("zeta_max", zeta_max))
    if not 2 * ZETA_BOUNDS[0] < zeta_max <= ZETA_BOUNDS[1]:
        raise InputError(f"zeta_max: expected a bound in ({2 * ZETA_BOUNDS[0]:g}, {ZETA_BOUNDS[1]:g}], got {zeta_max}")
    fc, Sb, groups = log_bins(f, S, band, bins_per_decade)
    f_raw = check_finite("f", f).reshape(-1)
    S_raw = check_finite("S", S).reshape(-1)
    if np.any(Sb <= 0):
        raise InputError("S: the PSD must be > 0 in the fitted band; remove zero bins or change the band")
    sel = np.concatenate(groups)
    comps = _initial(comps, f_raw[sel], S_raw[sel], band, T)
    ov = 8
    if zeta_min is None:
        zeta_min = ZETA_BOUNDS[0] if welch_nperseg is None else 1e-7
    zeta_min = float(check_finite("zeta_min", zeta_min))
    if not 0 < zeta_min < zeta_max:
        raise InputError(f"zeta_min: expected 0 < zeta_min < zeta_max = {zeta_max:g}, got {zeta_min}")
    floors = {k: zeta_min for k, c in enumerate(comps) if isinstance(c, Oscillator)}
    spec = _spec(comps, fit_zeta, fit_f0)
    theta0, lo_b, hi_b = [], [], []
    for k, field in spec:
        v = getattr(comps[k], field)
        if field == "sigma":
            lo_b.append(-np.inf)
            hi_b.append(np.inf)
        elif field == "zeta":
            v = min(max(v, 2 * floors[k]), zeta_max / 2) if 2 * floors[k] < zeta_max else floors[k] * 1.01
            lo_b.append(math.log(floors[k]))
            hi_b.append(math.log(zeta_max))
        else:
            lo_b.append(math.log(v * (1 - f0_tolerance)))
            hi_b.append(math.log(v * (1 + f0_tolerance)))
        theta0.append(math.log(v))
    fs = f_raw[sel]
    if welch_nperseg is not None:
        d_k, K = welch_kernel(welch_nperseg, T, welch_window, oversample=ov)
        df = 1.0 / (welch_nperseg * T)
        if fs.size > 1 and not np.allclose(np.diff(fs), df, rtol=1e-6):
            raise InputError(
                f"welch_nperseg: the frequencies are not a Welch grid of spacing 1/(nperseg T) = {df:g} Hz; "
                "pass the segment length used for S, or welch_nperseg=None"
            )
        # walks (non-stationary, smooth spectra): kernel convolution of the closed form, needed only at the
        # low-frequency end where the PSD varies over a bin; above 50 bins the PSD itself is used
        n_conv = int(np.searchsorted(fs, fs[0] + 50 * df))
        # the shifted frequencies f_i + d_m lie on one fine grid of spacing df / ov: evaluate it once
        nyq = 0.5 / T
        fine = fs[0] + d_k[0] + np.arange(max(n_conv - 1, 0) * ov + d_k.size) * df / ov
        fine = np.abs(fine)  # the one-sided PSD is even in f and symmetric about Nyquist
        fine = np.where(fine > nyq, 2 * nyq - fine, fine)
        # Welch's constant detrend removes each segment's mean: no power leaks from |f| < 1 bin
        keep = (fine >= df).astype(float)
        fine = np.maximum(fine, df)
        # oscillators and white noise (stationary): exact expected Welch estimate from the autocovariance
        # E[S_hat(f_p)] = 2 T sum_k R(k) c_w(k) exp(-j 2 pi p k / N) / sum w^2, c_w the window autocorrelation
        from scipy.signal import fftconvolve, get_window

        N = int(welch_nperseg)
        win = get_window(welch_window, N)
        c_w = fftconvolve(win, win[::-1])[N - 1 :]
        lags = np.arange(N)
        p_idx = np.rint(fs / df).astype(int)
        w2 = float(np.sum(win**2))

        cos_cache: dict[float, np.ndarray] = {}

        def stationary(cs):
            R = np.zeros(N)
            for c in cs:
                if isinstance(c, WhiteNoise):
                    R[0] += c.sigma**2
                elif isinstance(c, Oscillator):
                    A = oscillator_matrix(c.f0, c.zeta, T)
                    r = math.hypot(A[0, 0], A[0, 1])
                    th = math.atan2(A[0, 1], A[0, 0])
                    cs_th = cos_cache.get(th)
                    if cs_th is None:
                        cs_th = cos_cache.setdefault(th, np.cos(th * lags))
                    R += (c.sigma**2 / (1 - r * r)) * np.exp(math.log(r) * lags) * cs_th
            a = R * c_w
            F = np.fft.rfft(a)
            return 2 * T * (2 * F.real - a[0])[p_idx] / w2

    counts = np.array([g.size for g in groups])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    logSb = np.log(Sb)

    def binned(cs):
        if welch_nperseg is None:
            Sm = components_psd(cs, fs, T)
        else:
            walks = [c for c in cs if isinstance(c, RandomWalk | IntegratedRandomWalk)]
            Sm = stationary(cs)
            if walks:
                low = np.convolve(components_psd(walks, fine, T) * keep, K[::-1], mode="valid")[::ov][:n_conv]
                Sm = Sm + np.concatenate([low, components_psd(walks, fs[n_conv:], T)])
        return np.add.reduceat(Sm, starts) / counts

    def resid(theta):
        return np.log(binned(_apply(comps, spec, theta))) - logSb

    res = least_squares(resid, np.array(theta0), bounds=(lo_b, hi_b), method="trf", max_nfev=max_nfev, x_scale=1.0)
    if res.status <= 0:
        raise ConvergenceError(
            f"fit_psd: least_squares failed (status {res.status}: {res.message}) after {res.nfev} evaluations; "
            "check the initial components and the band"
        )
    fitted = _apply(comps, spec, res.x)
    Sm = binned(fitted)
    err = 10 * np.log10(Sm / Sb)
    return DisturbanceFit(
        components=tuple(fitted),
        T=T,
        f=fc,
        S_data=Sb,
        S_model=Sm,
        err_db=err,
        rms_db=float(np.sqrt(np.mean(err**2))),
        max_db=float(np.max(np.abs(err))),
        nfev=int(res.nfev),
        message=str(res.message),
    )


def fit_series(
    x,
    T: float,
    components: Sequence,
    band: tuple[float, float],
    nperseg: int | None = None,
    **kwargs,
) -> DisturbanceFit:
    """Fit a disturbance model to a time series: Welch PSD (``welch_psd``) then :func:`fit_psd`.

    Parameters
    ----------
    x : array_like, shape ``(n,)``
        Samples at period ``T`` (the mean is removed by Welch's constant detrend).
    T : float
        Sampling period [s].
    components, band, **kwargs
        As :func:`fit_psd`.
    nperseg : int, optional
        Welch segment length (default as ``welch_psd``: about eight segments). The fit compares with the
        model's expected Welch estimate for this segment length (``welch_nperseg``) unless told otherwise.

    Returns
    -------
    DisturbanceFit
    """
    a = check_finite("x", x)
    if a.ndim != 1:
        raise ShapeError(f"x: expected one time series of shape (n,), got {a.shape}")
    if nperseg is None:
        nperseg = max(16, min(a.size, 2 ** int(np.floor(np.log2(max(a.size / 8, 16))))))
    f, S = welch_psd(a, T, nperseg=nperseg)
    kwargs.setdefault("welch_nperseg", nperseg)
    return fit_psd(f[1:], S[1:], components, T, band, **kwargs)


__all__ = ["DisturbanceFit", "ZETA_BOUNDS", "log_bins", "welch_kernel", "fit_psd", "fit_series"]
