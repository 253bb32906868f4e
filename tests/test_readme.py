"""The README's set-up commands and its tour stay true."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_exactly_two_setup_commands():
    text = README.read_text()
    setup = text.split("## Set up", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```\n(.*?)```", setup, re.S)
    assert len(blocks) == 2, blocks
    assert blocks[0].strip().startswith("pip install . && emcraft run ")
    assert blocks[1].strip() == 'pip install ".[test]" && pytest'


def test_ci_calls_the_readme_test_command():
    ci = (README.parent / ".ci" / "run").read_text()
    assert 'pip install ".[test]" && pytest' in ci


def test_tour_runs():
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    exec(compile(code, "README tour", "exec"), {})


def test_design_your_own_spacecraft(tmp_path, monkeypatch):
    """The tutorial runs as written: the attitude error of every axis settles to the star-tracker noise
    level (2 arcsec, 1 sigma, filtered) and the three axes got identical poles."""
    import matplotlib

    matplotlib.use("Agg")
    text = README.read_text().split("## Design your own spacecraft", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README design your own spacecraft", "exec"), ns)
    assert (tmp_path / "microsat.png").stat().st_size > 10_000
    for e in ns["err_deg"].values():
        assert abs(e[-400:]).max().item() * 3600 < 6.0  # arcsec over the last 100 s
    res = ns["pr"].placement
    assert min(abs(ns["err_deg"][a][0]).item() for a in "xy") > 3.0  # it started degrees away
    poles = [np.sort_complex(np.linalg.eigvals(res.A_cl[np.ix_(b, b)])) for b in res.blocks]
    assert len(poles) == 3 and np.allclose(poles[0], poles[1], atol=1e-12) and np.allclose(poles[0], poles[2])
