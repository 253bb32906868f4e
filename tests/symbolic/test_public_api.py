"""The curated public API of emcraft.symbolic: ``__all__`` grouped by chapter, complete and importable."""

import ast
import types
from pathlib import Path

import emcraft.symbolic as S

INIT = Path(S.__file__)


def test_all_is_complete_unique_and_importable():
    assert len(S.__all__) == len(set(S.__all__)), "a name is listed twice in __all__"
    missing = [n for n in S.__all__ if not hasattr(S, n)]
    assert not missing, missing
    public = {n for n, v in vars(S).items() if not n.startswith("_") and not isinstance(v, types.ModuleType)}
    assert public == set(S.__all__), (sorted(public - set(S.__all__)), sorted(set(S.__all__) - public))


def test_star_import_gives_exactly_all():
    ns: dict = {}
    exec("from emcraft.symbolic import *", ns)
    assert set(ns) - {"__builtins__"} == set(S.__all__)


def test_every_name_comes_from_a_symbolic_module_and_all_follows_the_chapter_groups():
    tree = ast.parse(INIT.read_text())
    imported = [a.asname or a.name for node in tree.body if isinstance(node, ast.ImportFrom) and node.level == 1
                for a in node.names]  # fmt: skip
    assert imported == list(dict.fromkeys(imported)), "a name is imported twice"
    assert imported == list(S.__all__), "__all__ must list the names in the order (chapter groups) they are imported"
    groups = [ln for ln in INIT.read_text().splitlines() if ln.startswith("# --- ")]
    assert any("Ch 2" in g for g in groups) and any("Ch 9" in g for g in groups)
