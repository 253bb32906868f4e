"""ch11-drag-free: quick mode passes; the design pieces behave as stated."""

import numpy as np
import pytest

from emcraft.studies.framework import run_study
from emcraft.studies.goce.dragfree import DragFreeConfig as Config
from emcraft.studies.goce.dragfree import design, orbit
from emcraft.symbolic import ModelError
from emcraft.symbolic.dragfree import drag_free_truth


def test_mean_drag_is_a_few_millinewton():
    orb = orbit(Config())
    assert 3e-3 < orb["drag_mean"] < 8e-3  # N, docs/REFERENCE.md: "a few mN" at 255 km
    assert orb["f_orb"] == pytest.approx(1 / (89.6 * 60), rel=0.01)  # Hz, GOCE period ~89.6 min


def test_predictor_poles_as_placed():
    cfg = Config()
    d = design(cfg, orbit(cfg))
    pl = d["predictor"].placement
    np.testing.assert_allclose(np.sort(pl.achieved.real), np.sort(pl.requested.real), atol=1e-9)


def test_truth_rejects_bad_parameters():
    with pytest.raises(ModelError, match="mass"):
        drag_free_truth(mass=-1.0, drag_mean=1e-3, n_orb=1e-3)


def test_quick_study(tmp_path):
    s = run_study("ch11-drag-free", quick=True, out_dir=tmp_path)
    assert s["passed"], [c for c in s["claims"] if not c["passed"]]
    assert s["metrics"]["asd_ratio_worst"]["value"] < 1.0
