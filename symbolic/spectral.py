"""Spectral densities: white noise from a density, Welch estimates with one-sided scaling.

Convention (used everywhere in emcraft): **one-sided** power spectral density ``S(f)`` in ``unit^2/Hz``
for ``f >= 0``, so that the variance is ``int_0^{f_N} S(f) df`` with Nyquist frequency ``f_N = 1/(2 T)``;
amplitude spectral density ``sqrt(S)`` in ``unit/sqrt(Hz)``. A discrete white noise of standard deviation
``sigma`` sampled at ``T`` has the flat one-sided density ``S = 2 sigma^2 T``.

Reference: Canuto et al. (2018), Sec 13.7 (random processes); Welch (1967).
"""

from __future__ import annotations

import numpy as np

from .arrays import check_finite
from .errors import InputError


def white_noise_sigma(psd: float | np.ndarray, T: float) -> np.ndarray:
    """Standard deviation of discrete white noise with one-sided density ``psd`` at period ``T``.

    Parameters
    ----------
    psd : float or array_like
        One-sided PSD ``S`` [unit^2/Hz], ``>= 0``.
    T : float
        Sampling period [s], ``> 0``.

    Returns
    -------
    numpy.ndarray
        ``sigma = sqrt(S / (2 T))`` [unit].
    """
    s = check_finite("psd", psd)
    if np.any(s < 0):
        raise InputError(f"psd: a spectral density must be >= 0, got {s.min()}")
    if not np.isfinite(T) or T <= 0:
        raise InputError(f"T: expected a sampling period > 0 [s], got {T}")
    return np.sqrt(s / (2.0 * T))


def asd_to_psd(asd) -> np.ndarray:
    """``unit/sqrt(Hz)`` amplitude spectral density -> ``unit^2/Hz`` PSD (one-sided)."""
    a = check_finite("asd", asd)
    if np.any(a < 0):
        raise InputError(f"asd: an amplitude spectral density must be >= 0, got {a.min()}")
    return a**2


def welch_psd(x, T: float, nperseg: int | None = None, detrend: str = "constant", window: str = "hann"):
    """One-sided PSD estimate by Welch's method (scipy), batch over columns.

    Parameters
    ----------
    x : array_like
        Samples, shape ``(n,)`` or ``(n, k)`` (``k`` signals, time on the first axis).
    T : float
        Sampling period [s].
    nperseg : int, optional
        Segment length (default ``min(n, 2**floor(log2(n/8)))``, at least 16).
    detrend, window : str
        Passed to :func:`scipy.signal.welch`.

    Returns
    -------
    f : numpy.ndarray
        Frequencies [Hz], shape ``(m,)``.
    S : numpy.ndarray
        One-sided PSD [unit^2/Hz], shape ``(m,)`` or ``(m, k)``.
    """
    from scipy.signal import welch

    a = check_finite("x", x)
    if a.ndim not in (1, 2) or a.shape[0] < 16:
        raise InputError(f"x: expected shape (n,) or (n, k) with n >= 16 samples, got {a.shape}")
    if not np.isfinite(T) or T <= 0:
        raise InputError(f"T: expected a sampling period > 0 [s], got {T}")
    n = a.shape[0]
    if nperseg is None:
        nperseg = max(16, min(n, 2 ** int(np.floor(np.log2(max(n / 8, 16))))))
    f, S = welch(
        a, fs=1.0 / T, nperseg=nperseg, detrend=detrend, window=window, axis=0, scaling="density", return_onesided=True
    )
    return f, S


def band_rms(x, T: float, band: tuple[float, float]) -> np.ndarray:
    """RMS of the part of a signal inside a frequency band (ideal FFT band-pass, mean removed).

    Parameters
    ----------
    x : array_like
        Samples, shape ``(n,)`` or ``(n, k)`` (time on the first axis).
    T : float
        Sampling period [s].
    band : (float, float)
        ``[f_lo, f_hi]`` [Hz], ``0 <= f_lo < f_hi``.

    Returns
    -------
    numpy.ndarray
        RMS [unit], shape ``()`` or ``(k,)``; its square equals the integral of the one-sided
        periodogram over the band.
    """
    a = check_finite("x", x)
    if a.ndim not in (1, 2) or a.shape[0] < 2:
        raise InputError(f"x: expected shape (n,) or (n, k) with n >= 2, got {a.shape}")
    if not np.isfinite(T) or T <= 0:
        raise InputError(f"T: expected a sampling period > 0 [s], got {T}")
    lo, hi = float(band[0]), float(band[1])
    if not 0 <= lo < hi:
        raise InputError(f"band: expected 0 <= f_lo < f_hi [Hz], got {band}")
    n = a.shape[0]
    X = np.fft.rfft(a - a.mean(axis=0), axis=0)
    fr = np.fft.rfftfreq(n, T)
    X[(fr < lo) | (fr > hi)] = 0
    return np.std(np.fft.irfft(X, n, axis=0), axis=0)


__all__ = ["white_noise_sigma", "asd_to_psd", "welch_psd", "band_rms"]
