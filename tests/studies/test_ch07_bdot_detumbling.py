"""ch07-bdot-detumbling: quick mode passes its claims; gain and detumbling times."""

import numpy as np

from emcraft.studies.framework import run_study


def test_bdot_quick(tmp_path):
    s = run_study("ch07-bdot-detumbling", quick=True, out_dir=tmp_path)
    assert s["passed"], [c for c in s["claims"] if not c["passed"]]
    m = {k: v["value"] for k, v in s["metrics"].items()}
    # Avanzini & Giulietti (2012) gain recomputed from the GOCE-like figures: a = R_E + 255 km, J_min
    n = np.sqrt(3.986004418e14 / (6378137.0 + 255e3) ** 3)
    assert abs(m["orbit_rate"] - n) < 1e-12
    assert abs(m["k_opt"] - 2 * n * (1 + np.sin(np.deg2rad(m["xi_m"]))) * m["J_min"]) < 1e-9
    assert 85.0 < m["xi_m"] < 107.0  # 96.7 deg orbit on a dipole tilted ~9.4 deg
    assert m["t_below_0p5_opt"] < 2 * m["orbital_period"]
    assert m["final_rate"] < 0.3 and m["max_dipole"] <= 400.0 + 1e-9
    assert all(p.endswith(".png") for p in s["figures"])
