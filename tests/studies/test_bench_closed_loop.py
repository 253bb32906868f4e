"""bench-closed-loop: quick mode (the modes agree, the ratios meet their targets) and the like-for-like twin
against Basilisk itself (skipped where Basilisk is not installed)."""

import numpy as np
import pytest

from emcraft.studies.bench_closed_loop import (
    basilisk_python,
    basilisk_spec,
    basilisk_twin,
    run_basilisk,
    twin_vs_basilisk,
)
from emcraft.studies.framework import run_study


def test_quick(tmp_path):
    s = run_study("bench-closed-loop", quick=True, out_dir=tmp_path)
    assert s["passed"], s["claims"]
    m = s["metrics"]
    assert m["stepped_vs_compiled_max_state_diff"]["value"] <= 1e-9
    assert m["ratio_stepped_buffers_vs_dm_calls"]["value"] >= 5
    assert m["campaign_1w_failed"]["value"] == 0 and m["campaign_2w_failed"]["value"] == 0


@pytest.mark.skipif(
    basilisk_python() is None, reason="Basilisk (PyPI bsk) not importable here nor named by EMCRAFT_BSK_PYTHON"
)
def test_twin_agrees_with_basilisk():
    """The same scenario in Basilisk (RK4 on MRPs and relative wheel speeds) and in emcraft (RK4 on the
    quaternion and absolute wheel momenta): 10 min with the wheels saturated at first, every tick."""
    spec = basilisk_spec(600.0)
    loop, x0 = basilisk_twin(spec)
    ds = loop.simulate(n_steps=6000, x0=x0, mode="fused", compiled=True)
    bsk = run_basilisk(spec, basilisk_python())
    d = twin_vs_basilisk(ds, bsk, spec)
    assert d["ticks"] == 6000
    assert d["attitude"] < 1e-12  # rad
    assert d["omega"] < 1e-13  # rad/s
    assert d["Omega_rel"] < 1e-11
    assert d["u_applied"] < 1e-10  # N m: what the wheels delivered, after the 0.2 N m clip
    ua = ds["u_applied"].values
    assert np.max(np.abs(ua)) == pytest.approx(0.2, abs=1e-15) and np.max(np.abs(ds["u"].values)) > 0.3
