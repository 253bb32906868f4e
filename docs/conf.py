"""Sphinx configuration of the emcraft documentation (build: ``python docs/build.py``)."""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# emcraft is importable either installed or through the folder that holds a link named "emcraft" to the
# repository (docs/build.py makes one in docs/_build/pkg when emcraft is not installed)
if os.environ.get("EMCRAFT_DOCS_PATH"):
    sys.path.insert(0, os.environ["EMCRAFT_DOCS_PATH"])

project = "emcraft"
author = "emcraft developers"
copyright = "2026, emcraft developers"  # noqa: A001
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_nb",
]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext", ".py": "myst-nb"}
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
nb_execution_mode = os.environ.get("EMCRAFT_DOCS_EXECUTE", "cache")
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_execution_cache_path = str(Path(__file__).parent / "_build" / "jupyter_cache")
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
exclude_patterns = ["_build", "BOOK_CONTENTS.md", "README.md", "**/.ipynb_checkpoints", "build.py", "conf.py"]
suppress_warnings = ["myst.header", "myst.xref_missing", "ref.python"]  # ref.python: a type word (n, f, N) matches several attributes
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True  # "Attributes" as a field list: no duplicate descriptions of dataclass fields
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_mock_imports = []
nitpicky = False
html_theme = "alabaster"
html_title = "emcraft"
html_static_path = []
