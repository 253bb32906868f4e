"""Quick modes of the foundation's studies pass their claims."""

import json

import pytest

from emcraft.studies.framework import run_study


@pytest.mark.parametrize("name", ["ch07-torque-free", "ch07-gravity-gradient-stability", "ch07-nutation-damping"])
def test_quick_study_passes(name, tmp_path):
    summary = run_study(name, quick=True, out_dir=tmp_path)
    assert summary["passed"], [c for c in summary["claims"] if not c["passed"]]
    assert (tmp_path / "summary.json").exists()
    assert all((tmp_path / p).exists() or __import__("pathlib").Path(p).exists() for p in summary["figures"])
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["metrics"] == summary["metrics"]


def test_torque_free_numbers(tmp_path):
    s = run_study("ch07-torque-free", quick=True, out_dir=tmp_path, figures=False)
    m = s["metrics"]
    assert m["energy_drift_rel"]["value"] < 1e-9 and m["unstable_axes"]["value"] == [2]


def test_bench_rigid_body_runs(tmp_path):
    """The benchmark runs and its three ways agree; the speed ratio is reported, not asserted."""
    s = run_study("bench-rigid-body", quick=True, out_dir=tmp_path, figures=False)
    m = s["metrics"]
    assert m["agreement_rel"]["value"] <= 1e-12
    assert m["ratio_compiled_vs_python"]["value"] > 0
    # the streamed long run (child process) stored the decimated samples; its time and memory are reported
    assert m["stream_samples"]["value"] == m["stream_steps"]["value"] / 1000 + 1
    assert m["stream_peak_rss_mb"]["value"] > 0
