"""Random processes for design (Sec 13.7): white noise from a density, output spectra of linear systems.

One-sided PSD convention of :mod:`emcraft.symbolic.spectral` (``S`` in ``unit^2/Hz`` on ``[0, 1/(2T)]``;
discrete white noise of standard deviation ``sigma`` at period ``T`` has ``S = 2 sigma^2 T``). The Welch
estimate and the density-to-sigma conversion are re-used from there, not rewritten.

Reference: Canuto et al. (2018), Sec 13.7; Papoulis, *Probability, Random Variables and Stochastic
Processes*, Ch 9-10 (spectra of linear-system outputs).
"""

from __future__ import annotations

import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.errors import InputError
from ..symbolic.spectral import welch_psd, white_noise_sigma
from .systems import freqresp


def white_noise(psd, T: float, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
    """Samples of discrete white Gaussian noise with one-sided density ``psd`` at period ``T``.

    Parameters
    ----------
    psd : float or array_like
        One-sided PSD per channel [unit^2/Hz], scalar or shape ``(k,)``.
    T : float
        Period [s].
    n : int
        Number of samples.
    rng : numpy Generator or seed, optional

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)`` for a scalar ``psd``, ``(n, k)`` otherwise; standard deviation
        ``sqrt(psd / (2 T))`` (:func:`emcraft.symbolic.spectral.white_noise_sigma`).
    """
    sig = white_noise_sigma(psd, T)
    if int(n) != n or n < 1:
        raise InputError(f"n: expected a positive number of samples, got {n}")
    g = np.random.default_rng(rng)
    return g.standard_normal((int(n), *np.shape(sig))) * sig


def output_psd(A, B, C, D, f, S_in, T: float | None) -> np.ndarray:
    """One-sided PSD of the output of a linear system driven by independent stationary inputs.

    ``S_y(f) = H(f) diag(S_in(f)) H(f)^H`` (diagonal of it per output).

    Parameters
    ----------
    A, B, C, D : array_like
        State space (discrete with period ``T``, or continuous with ``T = None``).
    f : array_like
        Frequencies [Hz], shape ``(k,)``.
    S_in : float, array_like or callable
        Input one-sided PSDs [unit^2/Hz]: scalar (all inputs), ``(m,)`` per input, ``(k, m)`` per frequency
        and input, or a callable ``f -> (k, m)``.
    T : float or None

    Returns
    -------
    numpy.ndarray
        Shape ``(k, p)`` [output unit^2/Hz].

    Raises
    ------
    NonFiniteError
        Non-finite input spectra or a response pole on the grid.
    """
    fr = check_finite("f", f).reshape(-1)
    H = freqresp(A, B, C, D, fr, T)
    m = H.shape[2]
    S = S_in(fr) if callable(S_in) else S_in
    S = check_finite("S_in", S)
    if S.ndim == 0:
        S = np.full((fr.size, m), float(S))
    elif S.shape == (m,):
        S = np.broadcast_to(S, (fr.size, m))
    elif S.shape == (fr.size,) and m == 1:
        S = S.reshape(-1, 1)
    elif S.shape != (fr.size, m):
        raise InputError(f"S_in: expected a scalar, ({m},), ({fr.size}, {m}) or a callable, got {S.shape}")
    if np.any(S < 0):
        raise InputError("S_in: spectral densities must be >= 0")
    return np.einsum("kpm,km->kp", np.abs(H) ** 2, S)


def first_guess_bandwidth(S_w: float, S_v: float, n_integrators: int) -> float:
    """First-guess predictor bandwidth where the disturbance PSD crosses the noise PSD [Hz].

    A disturbance that is ``n`` integrations of white noise of density ``S_w`` has PSD
    ``S_w / (2 pi f)^(2 n)``; it crosses a white measurement noise ``S_v`` at
    ``2 pi f_p = (S_w / S_v)^(1 / (2 n))``.

    Parameters
    ----------
    S_w : float
        Density of the white noise driving the disturbance [unit^2 s^(-2n) /Hz].
    S_v : float
        Density of the measurement noise [unit^2/Hz].
    n_integrators : int
        Integrations between the white noise and the measured output.

    Returns
    -------
    float
        ``f_p`` [Hz].

    Notes
    -----
    Canuto et al. (2018), Sec 14.4 (noise-estimator bandwidth from the disturbance/noise spectra).
    """
    S_w = float(check_finite("S_w", S_w))
    S_v = float(check_finite("S_v", S_v))
    if S_w <= 0 or S_v <= 0:
        raise InputError(f"S_w, S_v: expected densities > 0, got {S_w}, {S_v}")
    if int(n_integrators) != n_integrators or n_integrators < 1:
        raise InputError(f"n_integrators: expected an integer >= 1, got {n_integrators}")
    return float((S_w / S_v) ** (1.0 / (2 * int(n_integrators))) / (2 * np.pi))


__all__ = ["white_noise", "welch_psd", "white_noise_sigma", "output_psd", "first_guess_bandwidth"]
