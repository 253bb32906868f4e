"""Study ch09-pulse-modulation in quick mode."""

from emcraft.studies.framework import run_study


def test_ch09_pulse_modulation_quick(tmp_path):
    s = run_study("ch09-pulse-modulation", quick=True, out_dir=tmp_path)
    assert s["passed"], [c for c in s["claims"] if not c["passed"]]
    m = s["metrics"]
    assert m["pwm_pulses"]["value"] == 120 and m["pwpf_pulses"]["value"] > m["pwm_pulses"]["value"]
    assert abs(m["pwm_impulse_Ns"]["value"] - m["demand_impulse_Ns"]["value"]) < 0.05
    assert 0 < m["pwm_cost_pct"]["value"] < m["pwpf_cost_pct"]["value"]
    assert m["pwpf_static_on_error_s"]["value"] <= 1e-3
    assert len(s["figures"]) == 2 and all((tmp_path / p.split("/")[-1]).exists() for p in s["figures"])
