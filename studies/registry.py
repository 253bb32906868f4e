"""The study registry without imports: names, chapters, claims and Config fields read from the sources.

``emcraft list`` and ``emcraft run NAME --help`` must answer in well under a second, so they must not
import the study modules (each pulls in CasADi, SciPy, xarray and builds its models). A study module is
any ``.py`` file under ``studies/`` (subpackages included; files and folders starting with ``_``, the
``notebooks`` and ``data`` folders and the framework modules excluded) whose top level assigns literal
``NAME``, ``CHAPTER`` and ``CLAIM``. They are read from the module's syntax tree, and so are the fields of
its ``Config`` dataclass (name, annotation, default, and the one-line description and unit of the
numpydoc ``Attributes`` section of the ``Config`` docstring). ``tests/studies/test_cli.py`` checks that
what is read here equals what the imported modules say.

This module imports only the standard library.
"""

from __future__ import annotations

import ast
import difflib
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

STUDIES_DIR = Path(__file__).resolve().parent
PACKAGE = __name__.rsplit(".", 1)[0]  # "emcraft.studies"
_NOT_STUDIES = {"framework.py", "cli.py", "registry.py", "__init__.py", "__main__.py"}
_SKIP_DIRS = {"notebooks", "data", "__pycache__"}


@dataclass(frozen=True)
class ConfigField:
    """One field of a study's ``Config`` as written in its source.

    Attributes
    ----------
    name : str
    annotation : str
        The annotation as written (``"tuple[float, float]"``).
    default : str
        The default as written, or its literal value (``"100"``, ``"goce('control_period')"``).
    doc : str
        First sentence of its entry in the ``Config`` docstring (empty when it has none).
    unit : str
        Unit in brackets in that entry (``"s"``, ``"A m^2"``), empty when none is stated.
    quick : str or None
        The value ``Config.quick()`` sets, when ``quick`` is a plain ``cls(...)`` call that sets it.
    """

    name: str
    annotation: str
    default: str
    doc: str = ""
    unit: str = ""
    quick: str | None = None


@dataclass(frozen=True)
class StudyInfo:
    """A study found in the sources.

    Attributes
    ----------
    name : str
        CLI name (``NAME``).
    chapter : int
        ``CHAPTER`` (0 for benchmarks).
    claim : str
        ``CLAIM``.
    module : str
        Dotted module name (``"emcraft.studies.ch07_montecarlo"``).
    path : Path
        Source file.
    """

    name: str
    chapter: int
    claim: str
    module: str
    path: Path

    def config_fields(self) -> list[ConfigField]:
        """The fields of the study's ``Config`` read from its source (see :func:`config_fields`)."""
        return config_fields(self.path)

    def config_doc(self) -> str:
        """The summary line of the ``Config`` docstring (empty when it has none)."""
        cls = _config_class(_tree(self.path), self.path)
        doc = ast.get_docstring(cls) if cls is not None else None
        return (doc or "").strip().split("\n\n")[0].replace("\n", " ")


def _study_files() -> list[Path]:
    out = []
    for p in sorted(STUDIES_DIR.rglob("*.py")):
        rel = p.relative_to(STUDIES_DIR)
        if any(part.startswith("_") or part in _SKIP_DIRS for part in rel.parts[:-1]):
            continue
        if p.name in _NOT_STUDIES or p.name.startswith("_"):
            continue
        out.append(p)
    return out


@cache
def _tree_cached(path: Path, mtime: float) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _tree(path: Path) -> ast.Module:
    return _tree_cached(path, path.stat().st_mtime)


def _top_constants(tree: ast.Module, names: set[str]) -> dict[str, object]:
    found: dict[str, object] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            target, value = node.targets[0].id, node.value
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.value is not None:
            target, value = node.target.id, node.value
        else:
            continue
        if target in names:
            try:
                found[target] = ast.literal_eval(value)
            except ValueError:
                found[target] = _NotLiteral(ast.unparse(value))
    return found


@dataclass(frozen=True)
class _NotLiteral:
    source: str


_HEADER = re.compile(r"^(NAME|CHAPTER|CLAIM)\s*(?::[^=\n]*)?=", re.M)


def _header_constants(text: str) -> dict[str, object]:
    """Top-level ``NAME``/``CHAPTER``/``CLAIM`` assignments, parsing only their own lines (fast)."""
    lines = text.splitlines()
    found: dict[str, object] = {}
    for m in _HEADER.finditer(text):
        first = text.count("\n", 0, m.start())
        for n in range(1, 41):
            try:
                tree = ast.parse("\n".join(lines[first : first + n]))
            except SyntaxError:
                continue
            found.update(_top_constants(tree, {m.group(1)}))
            break
    return found


def discover() -> dict[str, StudyInfo]:
    """Every study module under ``studies/``, keyed by ``NAME``, sorted by chapter (benchmarks last).

    Raises
    ------
    RuntimeError
        When a module assigns ``NAME`` but ``NAME``, ``CHAPTER`` or ``CLAIM`` is missing or not a literal
        (the registry reads them without importing), or when two modules share a ``NAME``. (The framework
        turns it into :class:`emcraft.symbolic.errors.StudyError`.)
    """
    found: dict[str, StudyInfo] = {}
    for path in _study_files():
        consts = _header_constants(path.read_text(encoding="utf-8"))
        if "NAME" not in consts:
            continue
        rel = path.relative_to(STUDIES_DIR).with_suffix("")
        module = ".".join((PACKAGE, *rel.parts))
        bad = [
            k
            for k, typ in (("NAME", str), ("CHAPTER", int), ("CLAIM", str))
            if not isinstance(consts.get(k), typ) or isinstance(consts.get(k), bool)
        ]
        if bad:
            raise RuntimeError(
                f"study module {module} ({path}): {', '.join(bad)} must be assigned a literal "
                f"(NAME and CLAIM strings, CHAPTER an int) at the module's top level so that `emcraft list` "
                f"can read them without importing the module"
            )
        name = consts["NAME"]
        if name in found:
            raise RuntimeError(f"two study modules are named {name!r}: {found[name].module} and {module}")
        found[name] = StudyInfo(name, consts["CHAPTER"], consts["CLAIM"], module, path)  # type: ignore[arg-type]
    return dict(sorted(found.items(), key=lambda kv: (kv[1].chapter == 0, kv[1].chapter, kv[0])))


def suggest(name: str, known) -> list[str]:
    """Up to three known names close to ``name`` (for "did you mean ...").

    Parameters
    ----------
    name : str
    known : iterable of str

    Returns
    -------
    list of str
    """
    known = list(known)
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
    if not close:
        close = [k for k in known if name and (name in k or k in name)][:3]
    return close


def _config_class(tree: ast.Module, path: Path | None = None, name: str = "Config") -> ast.ClassDef | None:
    """The ``Config`` class of a study's syntax tree; a ``Config`` imported from a module of the studies
    package (``from .goce.config import Mission as Config``: the scenario of a mission package) is read
    from that module's source."""
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == name:
            return node
    if path is None:
        return None
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level >= 1 and node.module:
            for alias in node.names:
                if (alias.asname or alias.name) != name:
                    continue
                base = Path(path).parent
                for _ in range(node.level - 1):
                    base = base.parent
                src = base.joinpath(*node.module.split("."))
                src = src / "__init__.py" if src.is_dir() else src.with_suffix(".py")
                if src.is_file() and STUDIES_DIR in src.resolve().parents:
                    return _config_class(_tree(src), src, alias.name)
    return None


_ENTRY = re.compile(r"^(?P<names>[A-Za-z_][\w]*(?:\s*,\s*[A-Za-z_][\w]*)*)\s*(?::\s*(?P<type>.*))?$")


def _attribute_docs(doc: str) -> dict[str, str]:
    """``{field: description}`` from the numpydoc ``Attributes``/``Parameters`` section of a docstring."""
    lines = doc.splitlines()
    heads = [i for i in range(len(lines) - 1) if lines[i].strip() and set(lines[i + 1].strip()) == {"-"}]
    out: dict[str, str] = {}
    for k, h in enumerate(heads):
        if lines[h].strip() not in ("Attributes", "Parameters"):
            continue
        stop = heads[k + 1] if k + 1 < len(heads) else len(lines)
        base = None
        names: list[str] = []
        cur: list[str] = []
        for line in lines[h + 2 : stop]:
            if not line.strip():
                continue
            indent = len(line) - len(line.lstrip())
            m = _ENTRY.match(line.strip())
            if m and (base is None or indent <= base):
                for n in names:
                    out[n] = " ".join(cur).strip()
                base = indent if base is None else base
                names = [s.strip() for s in m.group("names").split(",")]
                cur = []
            else:
                cur.append(line.strip())
        for n in names:
            out[n] = " ".join(cur).strip()
    return out


_UNIT = re.compile(r"\s*\[([^\[\]]+)\]")
_ROLE = re.compile(r":(?:func|class|mod|meth|attr|data|obj):`~?([^`]+)`")


def _first_sentence(text: str) -> str:
    text = _ROLE.sub(r"\1", text).replace("``", "")
    text = re.sub(r"\s+", " ", text)
    m = re.search(r"(?<!\be\.g)(?<!\bi\.e)\.\s", text + " ")
    return text[: m.start() + 1] if m else text


def _call_kwargs(node: ast.AST) -> dict[str, str] | None:
    """Keyword sources of ``cls(...)`` / ``Config(...)`` / ``replace(cls(), ...)`` in ``quick``."""
    if not isinstance(node, ast.Call):
        return None
    f = node.func
    fname = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
    if fname in ("cls", "Config"):
        return {k.arg: _value_source(k.value) for k in node.keywords if k.arg}
    if fname == "replace" and node.args:
        inner = _call_kwargs(node.args[0]) or {}
        inner.update({k.arg: _value_source(k.value) for k in node.keywords if k.arg})
        return inner
    return None


def _value_source(node: ast.AST) -> str:
    try:
        return repr(ast.literal_eval(node))
    except ValueError:
        return ast.unparse(node)


def config_fields(path: str | Path) -> list[ConfigField]:
    """The fields of the ``Config`` dataclass of the study module at ``path``, read from its source.

    Parameters
    ----------
    path : str or Path
        Source file of a study module.

    Returns
    -------
    list of ConfigField
        In declaration order; empty when the module defines no ``Config`` class.
    """
    tree = _tree(Path(path))
    cls = _config_class(tree, Path(path))
    if cls is None:
        return []
    docs = _attribute_docs(ast.get_docstring(cls) or "")
    quick: dict[str, str] = {}
    for node in cls.body:
        if isinstance(node, ast.FunctionDef) and node.name == "quick":
            for sub in ast.walk(node):
                if isinstance(sub, ast.Return) and sub.value is not None:
                    quick = _call_kwargs(sub.value) or {}
    out = []
    for node in cls.body:
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        ann = ast.unparse(node.annotation)
        if ann.startswith("ClassVar"):
            continue
        value = node.value
        if isinstance(value, ast.Call) and getattr(value.func, "id", getattr(value.func, "attr", "")) == "field":
            kw = {k.arg: k.value for k in value.keywords}
            if "default" in kw:
                default = _value_source(kw["default"])
            elif "default_factory" in kw:
                fac = kw["default_factory"]
                default = ast.unparse(fac.body if isinstance(fac, ast.Lambda) else fac) + (
                    "" if isinstance(fac, ast.Lambda) else "()"
                )
            else:
                default = "(required)"
        else:
            default = _value_source(value) if value is not None else "(required)"
        text = docs.get(node.target.id, "")
        units = _UNIT.findall(text)
        out.append(
            ConfigField(
                node.target.id,
                ann,
                default,
                _first_sentence(_UNIT.sub("", text).replace(" .", ".").strip()),
                units[0] if len(set(units)) == 1 else ", ".join(dict.fromkeys(units)),
                quick.get(node.target.id),
            )
        )
    return out


__all__ = ["ConfigField", "StudyInfo", "discover", "suggest", "config_fields", "STUDIES_DIR"]
