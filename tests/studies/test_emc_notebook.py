"""The EMC design and pole trade-off notebooks (jupytext percent format) execute and print their results."""

from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = Path(__file__).resolve().parents[2] / "studies" / "notebooks"


def _run(name, tmp_path):
    nb = jupytext.read(NOTEBOOKS / name)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    return "".join(o.get("text", "") for o in outs), sum("image/png" in o.get("data", {}) for o in outs)


def test_emc_design_notebook_runs(tmp_path):
    out, n_png = _run("emc_design.py", tmp_path)
    assert "first-guess predictor bandwidth" in out and "stability inequality: eta" in out
    assert "(violated: True)" in out and "tracking performance margin" in out
    assert n_png >= 3  # S/V, stability, performance


def test_pole_tradeoff_notebook_runs(tmp_path):
    out, n_png = _run("pole_tradeoff.py", tmp_path)
    assert "bandwidths meeting both inequalities" in out and n_png >= 1
