"""Spectral analysis of simulated signals: PSD/ASD of dataset signals and requirement masks.

Convention (:mod:`emcraft.symbolic.spectral`): one-sided PSD ``S(f)`` [unit^2/Hz], ASD ``sqrt(S)``
[unit/sqrt(Hz)], Welch estimates by :func:`emcraft.symbolic.spectral.welch_psd`. A requirement mask is
an ASD bound given by corner points and interpolated linearly in log-log axes (:class:`Mask`); the
verdict on a band is :func:`emcraft.sim.requirements.asd_bound` (log-bin averaged Welch estimate), so a
mask is checked in one place only.

Reference: Canuto et al. (2018), Sec 13.7 (spectral densities) and Ch 12 (GOCE spectral requirements);
Welch (1967).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..symbolic.arrays import check_finite
from ..symbolic.errors import InputError
from ..symbolic.spectral import welch_psd
from .requirements import RequirementResult, asd_bound
from .results import signal


@dataclass(frozen=True)
class Mask:
    """An ASD requirement mask through corner points, log-log interpolated (constant beyond the ends).

    Attributes
    ----------
    f : tuple of float
        Corner frequencies [Hz], strictly increasing, ``> 0``.
    asd : tuple of float
        Bound at the corners [unit/sqrt(Hz)], ``> 0``.
    unit : str
        Unit of the bound (``"rad/sqrt(Hz)"``).
    name : str
    """

    f: tuple
    asd: tuple
    unit: str = ""
    name: str = "mask"

    def __post_init__(self):
        f, a = check_finite("f", self.f).reshape(-1), check_finite("asd", self.asd).reshape(-1)
        if f.size != a.size or f.size < 1:
            raise InputError(f"Mask: {f.size} corner frequencies for {a.size} bounds; give one bound per corner")
        if np.any(f <= 0) or np.any(np.diff(f) <= 0) or np.any(a <= 0):
            raise InputError("Mask: corner frequencies must be > 0 and increasing, bounds > 0")
        object.__setattr__(self, "f", tuple(f.tolist()))
        object.__setattr__(self, "asd", tuple(a.tolist()))

    @property
    def band(self) -> tuple[float, float]:
        """``(f_first, f_last)`` [Hz]."""
        return (self.f[0], self.f[-1])

    def __call__(self, f) -> np.ndarray:
        """The bound at frequencies ``f`` [Hz] (any shape), [unit/sqrt(Hz)]."""
        f = np.asarray(f, dtype=float)
        lf = np.log(np.clip(f, 1e-300, None))
        return np.exp(np.interp(lf, np.log(self.f), np.log(self.asd)))


def _values(x, name: str | None, group: str | None) -> tuple[np.ndarray, float | None]:
    if isinstance(x, xr.Dataset):
        if name is None:
            raise InputError("name: give the signal name to analyse in the dataset")
        da = signal(x, name, group)
        t = da["time"].values
        T = float(np.median(np.diff(t))) if t.size > 1 else None
        return da.values, T
    if isinstance(x, xr.DataArray):
        t = x["time"].values if "time" in x.coords else None
        T = float(np.median(np.diff(t))) if t is not None and t.size > 1 else None
        return x.values, T
    return check_finite("x", x), None


def asd(
    x,
    name: str | None = None,
    *,
    T: float | None = None,
    group: str | None = None,
    nperseg: int | None = None,
    detrend: str = "constant",
) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectral density of a signal.

    Parameters
    ----------
    x : xarray.Dataset, xarray.DataArray or array_like
        A closed-loop dataset (with ``name``), a DataArray over ``time`` or samples ``(n,)``/``(n, k)``.
    name, group : str, optional
        Signal to take from a dataset.
    T : float, optional
        Sampling period [s]; read from the ``time`` coordinate when omitted.
    nperseg : int, optional
        Welch segment length.
    detrend : str

    Returns
    -------
    f : numpy.ndarray
        Frequencies [Hz].
    asd : numpy.ndarray
        One-sided ASD [unit/sqrt(Hz)], shape ``(m,)`` or ``(m, k)``.
    """
    v, T_data = _values(x, name, group)
    T = T if T is not None else T_data
    if T is None:
        raise InputError("T: give the sampling period [s] for raw samples")
    f, S = welch_psd(v, T, nperseg=nperseg, detrend=detrend)
    return f, np.sqrt(S)


def check_mask(
    x,
    mask: Mask,
    name: str | None = None,
    *,
    T: float | None = None,
    group: str | None = None,
    band: Sequence[float] | None = None,
    nperseg: int | None = None,
) -> RequirementResult:
    """Verdict of a signal against an ASD mask on its band (worst ratio ASD/mask <= 1 passes).

    Delegates to :func:`emcraft.sim.requirements.asd_bound` with the mask as a callable; ``band``
    defaults to the mask's corner range clipped to the Nyquist frequency.
    """
    v, T_data = _values(x, name, group)
    T = T if T is not None else T_data
    if T is None:
        raise InputError("T: give the sampling period [s] for raw samples")
    lo, hi = band if band is not None else mask.band
    hi = min(hi, 0.5 / T)
    return asd_bound(v, T, (lo, hi), mask, unit=mask.unit, nperseg=nperseg)


__all__ = ["Mask", "asd", "check_mask"]
