"""Ctrl-C of `emcraft run ch07-montecarlo`: one line, the finished runs kept in the output folder, and the
same command resumes the campaign to the numbers of an uninterrupted one (slow: three short campaigns)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

ARGS = ["ch07-montecarlo", "--quick", "--set", "n_runs=6", "--set", "duration=700", "--set", "settle=60"]
ARGS += ["--no-figures"]


def _cli(out, **kw):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    cmd = [sys.executable, "-m", "emcraft.studies.cli", "run", *ARGS, "--out", str(out)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _stored(out):
    runs = out / "campaign-quick.zarr" / "runs"
    return sum(1 for d in runs.glob("[0-9]*") if (d / ".zmetadata").exists()) if runs.exists() else 0


@pytest.mark.slow
def test_ctrl_c_keeps_runs_and_the_same_command_resumes(tmp_path):
    out = tmp_path / "out"
    p = _cli(out)
    t0 = time.monotonic()
    while _stored(out) < 2:
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 600
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("emcraft: interrupted") and "run the same command again to resume" in last
    assert "Traceback" not in err and "SystemError" not in err
    assert not (out / "summary.json").exists()
    kept = _stored(out)
    assert 2 <= kept < 6
    p = _cli(out)
    p.communicate(timeout=900)
    assert p.returncode in (0, 1)
    resumed = json.loads((out / "summary.json").read_text())
    assert resumed["metrics"]["n_computed_this_session"]["value"] == 6 - kept
    p = _cli(tmp_path / "ref")
    p.communicate(timeout=900)
    ref = json.loads((tmp_path / "ref" / "summary.json").read_text())
    assert ref["metrics"]["n_computed_this_session"]["value"] == 6
    for k in ("pass_rate", "pointing_max_worst", "pointing_rms_p95", "asd_ratio_worst_run"):
        assert resumed["metrics"][k]["value"] == ref["metrics"][k]["value"], k
