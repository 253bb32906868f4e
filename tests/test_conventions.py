"""Convention tests (docs/DESIGN.md test kind 6): the SciPy ``Rotation`` door and docstring coverage.

1. Only ``symbolic/rotation_interop.py`` may import or call ``scipy.spatial.transform`` (``Rotation`` is
   active and scalar-last by default); every ``from_quat`` / ``as_quat`` call anywhere in the package
   passes ``scalar_first=True``. Checked on the syntax tree of every ``.py`` file of the installed
   packages (notebooks included), so aliases (``import scipy.spatial.transform as T``, ``from
   scipy.spatial import transform``, ``importlib.import_module("scipy.spatial.transform")``) are caught.
2. Every public function and class of ``emcraft.symbolic``, ``emcraft.design``, ``emcraft.sim`` and
   ``emcraft.studies`` has a docstring with a numpydoc ``Parameters`` / ``Returns`` (``Yields``,
   ``Attributes`` for classes) section or a reference (book chapter ``Ch N``, a paper ``Author et al.
   (year)``, or a cross-reference ``:func:`...```). Public = no leading underscore, defined in the module
   (not imported), and listed in ``__all__`` when the module has one; a study module's ``run``,
   ``check``, ``plot`` and ``Config`` are always included (their reference may be the study module's
   docstring; benchmarks, ``CHAPTER = 0``, need none). Private modules (``_name.py``) are skipped. Exceptions need a non-empty docstring; public methods of public classes need a non-empty
   docstring (properties are attributes, documented by the class). The failure lists exactly the
   offending objects with the reason.

``python tests/test_conventions.py`` prints the current docstring report (all offenders, known or not).
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

PACKAGES = ("emcraft.symbolic", "emcraft.design", "emcraft.sim", "emcraft.studies")
ROTATION_DOOR = "symbolic/rotation_interop.py"
QUAT_METHODS = ("from_quat", "as_quat")

# ------------------------------------------------------------------------------------ 1. SciPy Rotation


def _package_files() -> list[tuple[str, Path]]:
    """(``"symbolic/attitude.py"``-style relative name, path) of every ``.py`` file of the four packages."""
    out = []
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        for root in mod.__path__:
            root = Path(root)
            for p in sorted(root.rglob("*.py")):
                if "__pycache__" in p.parts:
                    continue
                out.append((f"{pkg.split('.')[-1]}/{p.relative_to(root).as_posix()}", p))
    return out


def _dotted(node) -> str:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
    return ".".join(reversed(parts))


def rotation_violations(source: str, rel: str) -> list[str]:
    """Problems of one source file: SciPy ``transform`` use outside the door, ``*_quat`` without
    ``scalar_first=True`` anywhere. Returns ``"file:line: what"`` strings."""
    tree = ast.parse(source, filename=rel)
    out: list[str] = []
    door = rel == ROTATION_DOOR
    docstrings = set()
    spatial = {"spatial"}  # names bound to scipy.spatial in this file
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            spatial |= {a.asname for a in node.names if a.name == "scipy.spatial" and a.asname}
        if isinstance(node, ast.ImportFrom) and node.module == "scipy":
            spatial |= {a.asname or a.name for a in node.names if a.name == "spatial"}
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            if node.body and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant):
                docstrings.add(id(node.body[0].value))
    for node in ast.walk(tree):
        bad = None
        if isinstance(node, ast.ImportFrom) and node.module:
            names = {a.name for a in node.names}
            if node.module.startswith("scipy.spatial.transform") or (
                node.module == "scipy.spatial" and "transform" in names
            ):
                bad = f"imports from {node.module} ({', '.join(sorted(names))})"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("scipy.spatial.transform"):
                    bad = f"imports {a.name}"
        elif (
            isinstance(node, ast.Attribute)
            and node.attr == "transform"
            and _dotted(node.value).split(".")[-1] in spatial
        ):
            bad = f"uses {_dotted(node)}"
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and node.value.strip().startswith("scipy.spatial.transform")
            and id(node) not in docstrings
        ):
            bad = f"names {node.value!r} in a string (a dynamic import)"
        if bad and not door:
            out.append(f"{rel}:{node.lineno}: {bad}; only {ROTATION_DOOR} may use scipy.spatial.transform")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in QUAT_METHODS:
            ok = any(
                k.arg == "scalar_first" and isinstance(k.value, ast.Constant) and k.value.value is True
                for k in node.keywords
            )
            if not ok:
                out.append(
                    f"{rel}:{node.lineno}: .{node.func.attr}(...) without scalar_first=True (SciPy is scalar-last "
                    "by default; emcraft quaternions are scalar first)"
                )
    return out


def test_rotation_detector_catches_the_known_patterns():
    """The checker itself can fail: each snippet below must be reported outside the door."""
    bad = [
        "from scipy.spatial.transform import Rotation\n",
        "from scipy.spatial.transform import Rotation as R, Slerp\n",
        "import scipy.spatial.transform as T\n",
        "from scipy.spatial import transform\n",
        "import scipy\nr = scipy.spatial.transform.Rotation.identity()\n",
        "import importlib\nm = importlib.import_module('scipy.spatial.transform')\n",
        "import scipy.spatial as sp\nr = sp.transform.Rotation\n",
        "q = rot.as_quat()\n",
        "r = R.from_quat(q, scalar_first=False)\n",
        "r = R.from_quat(q, **kw)\n",
    ]
    for src in bad:
        assert rotation_violations(src, "sim/x.py"), src
    assert rotation_violations("q = rot.as_quat()\n", ROTATION_DOOR)
    doc = '"""Never use scipy.spatial.transform directly."""\n'
    assert rotation_violations(doc, "sim/x.py") == []
    good = "from .rotation_interop import to_scipy\nq = to_scipy(q).as_quat(scalar_first=True)\nx = dcm_from_quat(q)\n"
    assert rotation_violations(good, "sim/x.py") == []
    assert rotation_violations("from scipy.spatial.transform import Rotation\n", ROTATION_DOOR) == []


def test_only_rotation_interop_uses_scipy_rotation_and_always_scalar_first():
    files = _package_files()
    assert any(rel == ROTATION_DOOR for rel, _ in files), f"{ROTATION_DOOR} not found in the installed package"
    problems = []
    for rel, path in files:
        problems += rotation_violations(path.read_text(), rel)
    assert not problems, "SciPy Rotation convention broken:\n  " + "\n  ".join(problems)
    text = next(p for r, p in files if r == ROTATION_DOOR).read_text()
    assert "scalar_first=True" in text and re.search(r"\.from_quat\(", text) and re.search(r"\.as_quat\(", text)


# ------------------------------------------------------------------------------------ 2. docstrings

# Public objects that were already in main, without a proper docstring, when this check was introduced
# (main at 8b82fbc, 2026-12-14 03:37 UTC). They are reported to their owners; delete an entry when it is
# fixed (the stale-entry test below lists the ones that pass now). Do NOT add new entries: document the
# new object instead (numpydoc Parameters/Returns, or a one-line reference to the book chapter/paper).
KNOWN_GAPS = frozenset(
    {
        "emcraft.design.inequalities.parametric_uncertainty",
        "emcraft.design.layout.sample_requirements",
        "emcraft.design.poles.check_gamma",
        "emcraft.design.poles.target_coefficients",
        "emcraft.design.sensitivity.frequency_grid",
        "emcraft.sim.integrate.rk4_map",
        "emcraft.sim.montecarlo.CampaignSummary",
        "emcraft.sim.montecarlo.Custom",
        "emcraft.sim.montecarlo.Fixed",
        "emcraft.sim.montecarlo.LogUniform",
        "emcraft.sim.montecarlo.Normal",
        "emcraft.sim.montecarlo.Uniform",
        "emcraft.sim.montecarlo.run_spec",
        "emcraft.sim.requirements.requirement_table",
        "emcraft.sim.results.frame_of",
        "emcraft.sim.results.save_dataset",
        "emcraft.studies.ch04_goce_aero_disturbance.density_fluctuation",
        "emcraft.studies.ch04_goce_aero_disturbance.lvlh_dcm",
        "emcraft.studies.ch08_rate_integrating_gyro.closed_loop_model",
        "emcraft.studies.ch08_rate_integrating_gyro.freq_response",
        "emcraft.studies.cli.main",
        "emcraft.studies.framework.format_summary",
        "emcraft.studies.framework.holds",
        "emcraft.studies.framework.parse_overrides",
        "emcraft.studies.goce.data.goce_entry",
        "emcraft.studies.goce.data.goce_inertia",
        "emcraft.symbolic.allocation.scaled_demand_residual",
        "emcraft.symbolic.arrays.is_casadi",
        "emcraft.symbolic.arrays.is_symbolic",
        "emcraft.symbolic.atmosphere.msis_available",
        "emcraft.symbolic.codegen.cache_dir",
        "emcraft.symbolic.codegen.max_relative_difference",
        "emcraft.symbolic.cr3bp.pseudo_potential",
        "emcraft.symbolic.disturbances.IntegratedRandomWalk",
        "emcraft.symbolic.disturbances.Oscillator",
        "emcraft.symbolic.disturbances.RandomWalk",
        "emcraft.symbolic.disturbances.WhiteNoise",
        "emcraft.symbolic.disturbances.components_psd",
        "emcraft.symbolic.flexible.hub_inertia",
        "emcraft.symbolic.flexible.pendulum_slosh_frequency",
        "emcraft.symbolic.modes.Decision",
        "emcraft.symbolic.modes.mode_flags",
        "emcraft.symbolic.orbits.mean_motion",
        "emcraft.symbolic.orbits.orbital_period",
        "emcraft.symbolic.propulsion.burn_time",
        "emcraft.symbolic.propulsion.exhaust_velocity",
        "emcraft.symbolic.propulsion.k_out_of_n",
        "emcraft.symbolic.propulsion.mass_flow",
        "emcraft.symbolic.propulsion.mttf",
        "emcraft.symbolic.propulsion.parallel",
        "emcraft.symbolic.propulsion.reliability",
        "emcraft.symbolic.propulsion.series",
        "emcraft.symbolic.relative.hcw_bounded_velocity",
        "emcraft.symbolic.rigid_body.inertia_from_k",
        "emcraft.symbolic.rigid_body.inertia_matrix",
        "emcraft.symbolic.rigid_body.inertia_params",
        "emcraft.symbolic.sensor_errors.deg_per_hour",
        "emcraft.symbolic.sensor_errors.intensity_to_psd",
        "emcraft.symbolic.sensor_errors.log_slope",
        "emcraft.symbolic.sensor_errors.vrw_to_intensity",
        "emcraft.symbolic.spectral.asd_to_psd",
        "emcraft.symbolic.thrusters.check_thrust_range",
    }
)


SECTION = re.compile(r"^\s*(Parameters|Returns|Yields|Attributes|Other Parameters)\s*\n\s*-{3,}\s*$", re.M)
REFERENCE = re.compile(
    r"\bCh(?:apter|\.)?\s*\d+"  # a book chapter: "Ch 2.6", "Chapter 7"
    r"|\bSec\s*\d+\.\d+"  # a section of the book: "Sec 9.3"
    r"|\bet al\b"  # a paper: "Canuto et al. (2018)"
    r"|\((?:1[89]|20)\d\d[a-z]?\)"  # a year in a citation: "(2014)"
    r"|\b[A-Z][A-Za-z-]+(?: (?:&|and) [A-Z][A-Za-z-]+)?,? (?:1[89]|20)\d\d[a-z]?\b"  # "Vallado 2013", "Shuster & Oh 1981"
    r"|\bReferences?\b"  # "Reference: ..." or a References section
    r"|:(?:func|class|meth|mod|data|attr|obj):`"  # a cross-reference to another documented object
    r"|\b(?:IERS|IAU|ECSS|SOFA|IGRF|WGS-?84|EGM\d+|CIRA|NRLMSISE|ISO)\b"  # a standard or a published model
)


def _is_auto_doc(obj) -> bool:
    """Docstrings Python writes by itself: dataclasses and namedtuples get ``Name(field, ...)``."""
    doc = obj.__doc__ or ""
    return inspect.isclass(obj) and doc.startswith(f"{obj.__name__}(")


def _own_doc(obj) -> str:
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__")
        if doc is None or _is_auto_doc(obj):
            return ""
        return inspect.cleandoc(doc)
    return inspect.cleandoc(getattr(obj, "__doc__", None) or "")


def docstring_problem(obj) -> str | None:
    """Why ``obj`` (a public function or class) fails the rule, or None."""
    doc = _own_doc(obj)
    if not doc:
        return "no docstring" if not _is_auto_doc(obj) else "no docstring (only the automatic dataclass signature)"
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return None
    if SECTION.search(doc) or REFERENCE.search(doc):
        return None
    return "no Parameters/Returns section and no reference (Ch N, Author et al. (year), a standard, :func:`x`)"


def _iter_modules():
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        yield mod
        for info in pkgutil.walk_packages(mod.__path__, prefix=f"{pkg}."):
            if any(part.startswith("_") for part in info.name.split(".")):
                continue  # a private module (``studies/_helpers.py``) is not public API
            yield importlib.import_module(info.name)


def _public_objects(mod):
    names = getattr(mod, "__all__", None)
    study = hasattr(mod, "NAME") and mod.__name__.startswith("emcraft.studies.")
    for name, obj in vars(mod).items():
        if name.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) != mod.__name__:
            continue
        if names is not None and name not in names and not (study and name in ("run", "check", "plot", "Config")):
            continue
        yield name, obj


def _public_methods(cls):
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    for name, attr in vars(cls).items():
        if name.startswith("_") or name in fields:
            continue
        fn = attr.__func__ if isinstance(attr, classmethod | staticmethod) else attr
        if inspect.isfunction(fn):  # properties are attributes: the class docstring documents them
            yield name, fn


STUDY_CONTRACT = ("run", "check", "plot", "Config")


def _is_study(mod) -> bool:
    return mod.__name__.startswith("emcraft.studies.") and hasattr(mod, "NAME")


def docstring_report() -> list[str]:
    """``module.qualname: reason`` for every offending public object of the four packages.

    A study's ``run``/``check``/``plot``/``Config`` implement the contract of
    :mod:`emcraft.studies.framework`; they need their own non-empty docstring, and the reference may sit in
    the module docstring (which states the claim and the chapter).
    """
    problems = []
    seen = set()
    for mod in _iter_modules():
        study = _is_study(mod)
        bench = study and getattr(mod, "CHAPTER", None) == 0  # benchmarks measure speed, no book reference
        study_ref = study and (bench or bool(REFERENCE.search(inspect.cleandoc(mod.__doc__ or ""))))
        for name, obj in _public_objects(mod):
            key = f"{mod.__name__}.{name}"
            if key in seen:
                continue
            seen.add(key)
            why = docstring_problem(obj)
            if why and study and name in STUDY_CONTRACT and _own_doc(obj):
                why = None if study_ref else "study module docstring has no reference (book chapter 'Ch N')"
            if why:
                problems.append(f"{key}: {why}")
            if inspect.isclass(obj) and not issubclass(obj, BaseException):
                for mname, fn in _public_methods(obj):
                    if fn is not None and not inspect.cleandoc(fn.__doc__ or ""):
                        problems.append(f"{key}.{mname}: method without a docstring")
        if study:
            for attr in STUDY_CONTRACT:
                if not hasattr(mod, attr):
                    problems.append(f"{mod.__name__}.{attr}: study module lacks it")
    return sorted(problems)


def test_docstring_checker_can_fail():
    def undocumented(x):
        return x

    def vague(x):
        """Do the thing."""
        return x

    def sectioned(x):
        """Do the thing.

        Parameters
        ----------
        x : float
        """
        return x

    def cited(x):
        """Skew matrix; Canuto et al. (2018), Ch 2.2."""
        return x

    def crossref(x):
        """Batch form of :func:`cited`."""
        return x

    @dataclasses.dataclass(frozen=True)
    class Config:
        n: int = 1

    @dataclasses.dataclass(frozen=True)
    class Documented:
        """A value.

        Attributes
        ----------
        n : int
        """

        n: int = 1

    class Oops(ValueError):
        """Something is wrong."""

    assert docstring_problem(undocumented) == "no docstring"
    assert "no Parameters/Returns section" in docstring_problem(vague)
    assert "automatic dataclass" in docstring_problem(Config)
    assert docstring_problem(sectioned) is None
    assert docstring_problem(cited) is None
    assert docstring_problem(crossref) is None
    assert docstring_problem(Documented) is None
    assert docstring_problem(Oops) is None


def test_public_api_is_documented():
    problems = [p for p in docstring_report() if p.split(": ", 1)[0] not in KNOWN_GAPS]
    assert not problems, (
        f"{len(problems)} public object(s) lack a proper docstring (numpydoc Parameters/Returns section or a "
        "reference to the book chapter/paper; see tests/test_conventions.py):\n  " + "\n  ".join(problems)
    )


def test_known_gaps_are_still_gaps():
    """Entries of KNOWN_GAPS that are now documented (or gone) are listed as a skip reason, to be deleted."""
    current = {p.split(": ", 1)[0] for p in docstring_report()}
    stale = sorted(KNOWN_GAPS - current)
    if stale:
        pytest.skip("fixed or removed, delete from KNOWN_GAPS: " + ", ".join(stale))


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_module_of_the_package_imports(pkg):
    """The docstring and Rotation checks see every module: each one imports cleanly."""
    mod = importlib.import_module(pkg)
    names = [info.name for info in pkgutil.walk_packages(mod.__path__, prefix=f"{pkg}.")]
    for n in names:
        importlib.import_module(n)


if __name__ == "__main__":
    print("\n".join(docstring_report()))


# ---------------------------------------------------------------------------------------------------
# citations of the book: "Canuto et al. (2018), Sec X.Y" with X.Y one of docs/BOOK_CONTENTS.md
# ---------------------------------------------------------------------------------------------------

REPO = Path(__file__).resolve().parents[1]
BOOK_CITATION = re.compile(r"\b(Ch|Sec)\s+(\d+\.\d+(?:\s*(?:-|–|,|and|/)\s*\d+\.\d+)*)")
"""A section of the book: ``Sec 9.3``, ``Sec 8.6-8.10``, ``Sec 4.8 and 14.2``. Other works' sections are
written ``Sec. 3.7`` (with a dot) and are not checked; ``Ch 12`` (a whole chapter) is allowed."""


def book_sections() -> set[str]:
    """The section numbers listed in the repository's copy of the book's contents."""
    return set(re.findall(r"^- (\d+\.\d+) ", (REPO / "docs" / "BOOK_CONTENTS.md").read_text(), re.M))


def citation_problems(text: str, where: str, sections: set[str]) -> list[str]:
    """Book citations in ``text`` that use the form ``Ch X.Y`` or name a section the book does not have."""
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        for m in BOOK_CITATION.finditer(line):
            if m.group(1) == "Ch":
                out.append(f"{where}:{i}: '{m.group(0)}': cite a section as 'Sec X.Y' (the chapter alone as 'Ch X')")
            for num in re.findall(r"\d+\.\d+", m.group(2)):
                if num not in sections:
                    out.append(f"{where}:{i}: '{m.group(0)}': the book has no section {num} (docs/BOOK_CONTENTS.md)")
    return out


def test_citation_checker_can_fail():
    secs = book_sections()
    assert len(secs) > 80 and {"2.5", "8.10", "14.4"} <= secs and "2.8" not in secs
    bad = "Canuto et al. (2018), Ch 7.2.\nframes (Sec 2.8) and Sec 14.3-14.6\nVallado (2013), Sec. 3.7; Ch 12; Sec 9.3"
    found = citation_problems(bad, "x", secs)
    assert len(found) == 3 and "'Ch 7.2'" in found[0] and "2.8" in found[1] and "14.6" in found[2]


def test_book_citations_name_sections_the_book_has():
    secs = book_sections()
    problems = []
    for f in sorted([*REPO.rglob("*.py"), *REPO.rglob("*.md")]):
        rel = f.relative_to(REPO)
        # the book's list itself, and this file (it holds the checker's counter-examples)
        if ".git" in rel.parts or rel.as_posix() in ("docs/BOOK_CONTENTS.md", "tests/test_conventions.py"):
            continue
        if {"_gen", "_build", ".ci-venv", ".venv"} & set(rel.parts):  # generated docs pages, virtualenvs
            continue
        problems += citation_problems(f.read_text(errors="ignore"), rel.as_posix(), secs)
    assert not problems, "\n".join(problems[:40])
