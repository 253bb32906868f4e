"""bench-orbit runs; accuracies are asserted, the speed ratios are reported only (no wall-clock asserts)."""

import pytest

from emcraft.studies import bench_orbit
from emcraft.studies.framework import run_study


@pytest.mark.slow
def test_bench_orbit_runs(tmp_path):
    s = run_study("bench-orbit", quick=True, out_dir=tmp_path, figures=False)
    m = s["metrics"]
    assert m["rk4_compiled_error_m"]["value"] <= 1.0
    assert m["scipy_error_m"]["value"] <= 1.0
    assert m["reference_check_m"]["value"] <= 0.05
    # VM and compiled fixed-step paths compute the same numbers
    assert m["rk4_vm_error_m"]["value"] == m["rk4_compiled_error_m"]["value"]
    assert m["ratio_rk4_compiled_vs_scipy"]["value"] > 0
    # the defaults table: cvodes (Adams) within 1 cm of DOP853 rtol 1e-13 after the day; the former
    # default (BDF, rtol 1e-10) reported for comparison
    assert m["default_j2_cvodes_default_error_m"]["value"] <= 0.01
    assert m["default_j2_cvodes_bdf_rtol1e-10_error_m"]["value"] > 0
    assert s["claims"] and all(c["passed"] for c in s["claims"])


def test_bench_orbit_defaults_table_short_arc():
    """The defaults table on a 3 h arc (the default suite's quick variant of the benchmark)."""
    cfg = bench_orbit.Config(duration=10800.0, rk4_steps=(10.0,), scipy_rtols=(1e-9,), cvodes_rtols=(1e-11,), repeats=1)
    r = bench_orbit.run(cfg)
    assert r["default_j2_cvodes_default_error_m"] <= 0.01
    assert r["default_j6_drag_cvodes_default_error_m"] <= 0.01
    assert r["default_j2_cvodes_bdf_rtol1e-10_error_m"] > r["default_j2_cvodes_default_error_m"]
    assert r["default_j2_rk4_vm_error_m"] == r["default_j2_rk4_compiled_error_m"]
    assert r["default_j2_cvodes_default_speed_vs_dop853"] > 0
