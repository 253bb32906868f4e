"""ECSS-style requirement functions on synthetic signals with known answers."""

import numpy as np
import pytest

from emcraft.sim.requirements import ape, asd_bound, mpe, pde, requirement_table, rpe
from emcraft.symbolic import InputError, NonFiniteError

T = 0.1


def test_constant_bias():
    e = np.full((1000, 3), 1e-5) * np.array([1.0, 0.0, 0.0])
    assert ape(e, 2e-5).value == pytest.approx(1e-5, rel=1e-12)
    assert mpe(e, T, 10.0, 2e-5).value == pytest.approx(1e-5, rel=1e-12)
    assert rpe(e, T, 10.0, 1e-6).value == pytest.approx(0.0, abs=1e-18)
    assert pde(e, T, 10.0, 20.0, 1e-6).value == pytest.approx(0.0, abs=1e-18)
    r = ape(e, 0.5e-5)
    assert not r.passed and r.margin == pytest.approx(-1.0, rel=1e-12)


def test_sine_rpe_equals_amplitude():
    """RPE of A sin(2 pi t / P) with window P: the mean is zero, so the index is ~A."""
    t = np.arange(0, 600, T)
    A, P = 2e-6, 60.0
    e = A * np.sin(2 * np.pi * t / P)
    r = rpe(e, T, P, 1e-5, confidence=1.0)
    assert r.value == pytest.approx(A, rel=1e-3)
    # a window much shorter than the period removes the sine almost entirely from the RPE
    assert rpe(e, T, 1.0, 1e-5, confidence=1.0).value < 0.06 * A


def test_white_noise_ape_and_asd():
    rng = np.random.default_rng(0)
    sigma = 1e-6
    e = rng.standard_normal((200_000, 1)) * sigma
    r = ape(e, 1e-5, confidence=0.997, axis=0)
    assert r.value == pytest.approx(2.97 * sigma, rel=0.03)  # two-sided 99.7 % quantile of |N(0,1)|
    asd = np.sqrt(2 * sigma**2 * T)  # flat one-sided ASD of discrete white noise
    ok = asd_bound(e, T, (0.01, 4.0), 1.2 * asd)
    bad = asd_bound(e, T, (0.01, 4.0), 0.8 * asd)
    assert ok.passed and not bad.passed
    assert 1 / 1.2 * 0.9 < ok.value < 1.0


def test_table_and_bad_input():
    rows = [ape(np.ones(10) * 1e-6, 2e-6), rpe(np.ones(100) * 1e-6, T, 1.0, 1e-6)]
    text = requirement_table(rows)
    assert "APE" in text and "PASS" in text and "claimed" in text
    assert all(" yes " in line for line in text.splitlines()[1:])
    text = requirement_table(rows, [None, "reported only"])
    assert text.splitlines()[2].endswith("not claimed: reported only") and " no " in text.splitlines()[2]
    with pytest.raises(InputError, match="not_claimed: expected one entry per result"):
        requirement_table(rows, [None])
    with pytest.raises(NonFiniteError, match="e: contains non-finite"):
        ape(np.array([0.0, np.nan]), 1.0)
    with pytest.raises(InputError, match="window"):
        rpe(np.ones(10), T, 100.0, 1.0)
    with pytest.raises(InputError, match="band"):
        asd_bound(np.ones(100), T, (1.0, 10.0), 1.0)
    with pytest.raises(InputError, match="bound"):
        ape(np.ones(10), -1.0)
    with pytest.raises(InputError, match="confidence"):
        ape(np.ones(10), 1.0, confidence=1.5)
