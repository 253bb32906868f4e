"""goce-pil: the GOCE flight software as its own program over a pipe equals the in-process loop."""

import dataclasses

import numpy as np
import pytest

from emcraft.sim import FlightProcess
from emcraft.studies import ch12_goce_pil as pil
from emcraft.studies import goce
from emcraft.studies.framework import run_study
from emcraft.symbolic.codegen import export_controller


def test_goce_flight_software_in_its_own_process_equals_the_casadi_loop(tmp_path):
    """200 s from separation (B-dot despin): split loop with the program vs the fused in-process loop."""
    m = goce.Mission.quick()
    b = goce.build(m)
    loop, ctrl, orb = b["loop"], b["controller"], b["orb"]
    fsw = dataclasses.replace(ctrl, z0=goce.initial_controller_state(m, ctrl))
    kw = dict(n_steps=2000, x0=goce.initial_state(m, orb), ref=goce.request_schedule(m), seed=1,
              u0=[0, 0, 0, 0, 0, 0, orb["drag_mean"]])  # fmt: skip
    ref = loop.with_controller(fsw).simulate(mode="fused", compiled=True, **kw)
    ex = export_controller(fsw, tmp_path, goce.io_units(fsw), goce.io_notes(), pil=True)
    header = ex.io_header.read_text()
    assert "[?]" not in header and "GOCE_OBC_STEP_PIL_IN_BYTES" in header
    with FlightProcess(fsw, ex) as proc:
        ds = loop.with_controller(proc.controller).simulate(mode="split", compiled=True, **kw)
    for g in ("u", "z", "out", "x"):
        assert pil._rel(ds[g].values, ref[g].values) <= 1e-12, g
    assert np.ptp(ds["u"].values[:, 0]) > 0  # the B-dot law commanded dipoles
    assert len(proc.step_times) == 2000 and np.median(proc.step_times) < 0.01 * fsw.T


@pytest.mark.slow
def test_quick_study(tmp_path):
    s = run_study("goce-pil", quick=True, out_dir=tmp_path)
    failed = [c for c in s["claims"] if not c["passed"]]
    assert not failed, failed
    m = s["metrics"]
    assert m["modes_visited"]["value"] == list(goce.MODES)
    assert m["rel_diff_u"]["value"] <= 1e-12 and 0 < m["step_time_median"]["value"] <= m["step_time_max"]["value"]
    assert (tmp_path / "goce_pil.png").exists()
