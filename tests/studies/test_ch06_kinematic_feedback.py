"""ch06-kinematic-feedback: gains, poles and the quick study."""

import numpy as np
import pytest

from emcraft.design import linearize
from emcraft.studies.ch06_kinematic_feedback import closed_loop
from emcraft.studies.framework import run_study
from emcraft.symbolic.laws import kinematic_gains as chain_gains


def test_p_gain_closed_form():
    """P law: de/dt = -k_p e / 2, so the pole p needs k_p = 2 p; sampled: lambda = 1 - k_p T / 2."""
    assert chain_gains([0.4], "P")["k_p"] == pytest.approx(0.8, rel=1e-15)
    assert chain_gains([0.4], "P", T=0.1)["k_p"] == pytest.approx(0.8, rel=1e-15)


@pytest.mark.parametrize("law", ["P", "PI", "PD", "PID"])
@pytest.mark.parametrize("T", [None, 0.2])
def test_poles_as_designed(law, T):
    poles = (0.2, 0.35, 0.6)
    cl, _ = closed_loop(law, poles, T)
    x = np.zeros(cl.nx)
    x[0] = 1.0
    ev = np.sort_complex(np.linalg.eigvals(linearize(cl, x, np.zeros(0)).A))
    n = {"P": 1, "PI": 2, "PD": 2, "PID": 3}[law]
    want = np.tile(1 - np.array(poles[:n]) * T if T else -np.array(poles[:n]), 3)
    want = np.sort_complex(np.r_[want, 1.0 if T else 0.0])
    np.testing.assert_allclose(ev.real, want.real, atol=1e-9)
    np.testing.assert_allclose(ev.imag, 0.0, atol=1e-6)


def test_bad_poles():
    with pytest.raises(ValueError, match="p_k > 0"):
        chain_gains([-0.1], "P")


def test_quick_study(tmp_path):
    s = run_study("ch06-kinematic-feedback", quick=True, out_dir=tmp_path)
    assert s["passed"], [c for c in s["claims"] if not c["passed"]]
