"""Stochastic embedded disturbance models and their spectral densities (Sec 4.8)."""

import numpy as np
import pytest

from emcraft.symbolic import InputError, ModelError
from emcraft.symbolic.disturbances import (
    IntegratedRandomWalk,
    Oscillator,
    RandomWalk,
    WhiteNoise,
    components_psd,
    discrete_psd,
    disturbance_model,
    simulate_disturbance,
)
from emcraft.symbolic.model import linear_matrices
from emcraft.symbolic.spectral import welch_psd

T = 0.5
COMPS = [RandomWalk(2e-3), IntegratedRandomWalk(2, 1e-6), Oscillator(0.02, 0.03, 0.01), WhiteNoise(0.02)]


def test_model_psd_equals_closed_form_and_eigenvalues():
    m = disturbance_model(COMPS, T, name="d")
    assert m.kind == "discrete" and m.T == T and m.nx == 1 + 2 + 2 and m.nw == 1 + 1 + 2 + 1
    assert m.outputs == ("d",)
    f = np.logspace(-4, np.log10(1 / (2 * T)), 40)
    np.testing.assert_allclose(discrete_psd(m, f), components_psd(COMPS, f, T), rtol=1e-10)
    lam = np.abs(np.linalg.eigvals(linear_matrices(m)["A"]))
    assert np.all(lam <= 1 + 1e-15)
    undamped = disturbance_model([Oscillator(0.01, 1.0)], T)
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(linear_matrices(undamped)["A"])), 1.0, atol=1e-14)
    # the random walk PSD is 2 T sigma^2 / (4 sin^2(pi f T)): ASD ~ 1/f at low frequency
    S = components_psd([RandomWalk(1.0)], [1e-4], T)[0]
    assert abs(S / (2 * T / (2 * np.pi * 1e-4 * T) ** 2) - 1) < 1e-6


def test_simulated_realisation_matches_the_psd():
    comps = [RandomWalk(1e-2), Oscillator(0.05, 0.02, 0.02), WhiteNoise(0.05)]
    d = simulate_disturbance(comps, T, 2**17, seed=11)
    f, S = welch_psd(d, T, nperseg=4096)
    sel = f > 5 / (4096 * T)
    ratio = S[sel] / components_psd(comps, f[sel], T)
    # Welch with ~63 segments: mean ratio within 3 %, log scatter ~0.55 dB
    assert abs(np.mean(ratio) - 1) < 0.03
    assert np.std(10 * np.log10(ratio)) < 0.8
    # the Model's F reproduces the simulator sample by sample (same noise stream)
    m = disturbance_model([IntegratedRandomWalk(2, 1.0)], T)
    rng = np.random.default_rng(3)
    w = rng.standard_normal(6)
    x = np.zeros(2)
    out = []
    for i in range(6):
        out.append(float(np.asarray(m.h(0, x, [], [w[i]], m.p())).ravel()[0]))
        x = np.asarray(m.F(0, x, [], [w[i]], m.p())).ravel()
    np.testing.assert_allclose(simulate_disturbance([IntegratedRandomWalk(2, 1.0)], T, 6, seed=3), out, atol=1e-12)


def test_bad_input_is_typed():
    with pytest.raises(InputError, match="zeta: expected a damping ratio in"):
        Oscillator(0.01, 1.0, zeta=1.2)
    with pytest.raises(InputError, match="f0: expected a value > 0"):
        Oscillator(0.0, 1.0)
    with pytest.raises(InputError, match="order: expected an integer >= 1"):
        IntegratedRandomWalk(0, 1.0)
    with pytest.raises(InputError, match="sigma: expected a value >= 0"):
        RandomWalk(-1.0)
    with pytest.raises(InputError, match="T: expected a sampling period > 0"):
        disturbance_model([RandomWalk(1.0)], 0.0)
    with pytest.raises(InputError, match="components: give at least one"):
        components_psd([], [0.1], T)
    with pytest.raises(ModelError, match="at least one state"):
        disturbance_model([WhiteNoise(1.0)], T)
    with pytest.raises(ModelError, match="discretize it first"):
        from emcraft.symbolic.model import Model, symbols

        x = symbols("a")
        discrete_psd(Model.build("c", x=x, rhs=-x), [0.1])


def test_disturbance_model_generated_c_round_trip():
    from emcraft.symbolic.codegen import round_trip

    assert round_trip(disturbance_model(COMPS, T).F) < 1e-12
