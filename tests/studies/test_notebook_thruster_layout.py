"""The thruster-layout notebook (jupytext percent format) executes without error."""

from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parents[2] / "studies" / "notebooks" / "thruster_layout.py"


def test_thruster_layout_notebook_runs(tmp_path):
    nb = jupytext.read(NOTEBOOK)
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    out = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "runtime vs cvxpy" in out and "worst-case largest thrust" in out and "vertex LPs on the synthesised layout" in out
    n_png = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert n_png >= 3
