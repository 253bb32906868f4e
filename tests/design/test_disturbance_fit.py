"""Fit of an embedded disturbance model to a PSD or a time series (Sec 4.8)."""

import numpy as np
import pytest

from emcraft.design.disturbance_fit import fit_psd, fit_series, log_bins, welch_kernel
from emcraft.symbolic import ConvergenceError, InputError
from emcraft.symbolic.disturbances import Oscillator, RandomWalk, WhiteNoise, components_psd, simulate_disturbance

T = 1.0
TRUE = [RandomWalk(1e-2), Oscillator(0.01, 0.01, 0.02), WhiteNoise(0.05)]
INIT = [RandomWalk(0.0), Oscillator(0.01, 0.0, 0.1), WhiteNoise(0.0)]


def test_fit_recovers_exact_parameters_from_the_exact_psd():
    f = np.linspace(1e-4, 0.5, 5000)
    fit = fit_psd(f, components_psd(TRUE, f, T), INIT, T, (1e-3, 0.4))
    got = [fit.components[0].sigma, fit.components[1].sigma, fit.components[1].zeta, fit.components[2].sigma]
    np.testing.assert_allclose(got, [1e-2, 0.01, 0.02, 0.05], rtol=1e-6)
    assert fit.rms_db < 1e-6
    m = fit.model(name="d")
    assert m.kind == "discrete" and m.nx == 3


def test_fit_recovers_parameters_from_a_realisation():
    d = simulate_disturbance(TRUE, T, 2**18, seed=5)
    fit = fit_series(d, T, INIT, (1e-3, 0.4), nperseg=8192)
    rw, osc, wn = fit.components
    assert abs(rw.sigma / 1e-2 - 1) < 0.05
    assert abs(osc.sigma / 0.01 - 1) < 0.05
    assert abs(osc.zeta / 0.02 - 1) < 0.3
    assert abs(wn.sigma / 0.05 - 1) < 0.03
    assert fit.rms_db < 0.5 and fit.max_db < 1.5  # dB


def test_log_bins_and_bad_input():
    f = np.linspace(0.0, 1.0, 1001)
    fc, Sb, groups = log_bins(f, np.ones_like(f), (0.01, 1.0), 10)
    assert fc.size == 20 and np.allclose(Sb, 1.0) and sum(g.size for g in groups) == 990
    with pytest.raises(InputError, match="band: expected 0 < f_min < f_max"):
        log_bins(f, f, (0.5, 0.1))
    with pytest.raises(InputError, match="band: only 1 frequency bin"):
        fit_psd(f, np.ones_like(f), INIT, T, (0.1005, 0.1015))
    with pytest.raises(InputError, match="S: the PSD must be > 0"):
        fit_psd(f, np.zeros_like(f), INIT, T, (0.01, 0.4))
    with pytest.raises(InputError, match="zeta_max"):
        fit_psd(f, np.ones_like(f), INIT, T, (0.01, 0.4), zeta_max=2.0)
    with pytest.raises(ConvergenceError, match="least_squares failed"):
        fit_psd(f[1:], components_psd(TRUE, f[1:], T), INIT, T, (1e-2, 0.4), max_nfev=1)


def test_welch_aware_fit_recovers_the_power_of_a_deterministic_line():
    # a sinusoid of amplitude A (power A^2 / 2) in white noise: its Welch signature is the window's main
    # lobe; the expected-Welch fit models it with a nearly undamped oscillator of the same variance
    n, A, f0, sig = 2**16, 0.3, 0.0123, 0.01
    t = np.arange(n) * T
    x = A * np.sin(2 * np.pi * f0 * t + 0.4) + sig * np.random.default_rng(1).standard_normal(n)
    fit = fit_series(x, T, [Oscillator(f0, 0.0, 0.01), WhiteNoise(0.0)], (2e-3, 0.4), nperseg=4096)
    osc, wn = fit.components
    r = np.exp(-2 * np.pi * osc.f0 * osc.zeta * T)
    assert abs(osc.sigma**2 / (1 - r**2) / (A**2 / 2) - 1) < 0.02  # line power within 2 %
    assert abs(wn.sigma / sig - 1) < 0.05 and osc.zeta < 1e-5
    assert fit.rms_db < 0.6
    # the plain PSD fit cannot: a resonance is not a window main lobe
    plain = fit_series(
        x, T, [Oscillator(f0, 0.0, 0.01), WhiteNoise(0.0)], (2e-3, 0.4), nperseg=4096, welch_nperseg=None
    )
    assert plain.max_db > 3 * fit.max_db


def test_welch_kernel_is_normalised_hann():
    d, K = welch_kernel(1024, 0.5)
    df = 1 / (1024 * 0.5)
    assert abs(K.sum() - 1) < 1e-12
    i0 = np.argmin(np.abs(d))
    assert abs(K[np.argmin(np.abs(d - df))] / K[i0] - 0.25) < 1e-9  # Hann: |W(1 bin)|^2 = 1/4 |W(0)|^2
    assert K[np.argmin(np.abs(d - 2 * df))] / K[i0] < 1e-20  # first null at 2 bins
