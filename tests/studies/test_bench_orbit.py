"""bench-orbit runs; accuracies are asserted, the speed ratio is reported only (no wall-clock asserts)."""

from emcraft.studies.framework import run_study


def test_bench_orbit_runs(tmp_path):
    s = run_study("bench-orbit", quick=True, out_dir=tmp_path, figures=False)
    m = s["metrics"]
    assert m["rk4_compiled_error_m"]["value"] <= 1.0
    assert m["scipy_error_m"]["value"] <= 1.0
    assert m["reference_check_m"]["value"] <= 0.05
    # the defaults table: cvodes (Adams) within 1 cm of DOP853 rtol 1e-13 after the day; the former
    # default (BDF, rtol 1e-10) reported for comparison
    assert m["default_j2_cvodes_default_error_m"]["value"] <= 0.01
    assert m["default_j2_cvodes_bdf_rtol1e-10_error_m"]["value"] > 0
    assert s["claims"] and all(c["passed"] for c in s["claims"])
    # VM and compiled fixed-step paths compute the same numbers
    assert m["rk4_vm_error_m"]["value"] == m["rk4_compiled_error_m"]["value"]
    assert m["ratio_rk4_compiled_vs_scipy"]["value"] > 0
