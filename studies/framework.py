"""The study contract, the registry and the runner behind ``emcraft run``.

A study is one module of :mod:`emcraft.studies` (named after its chapter, ``ch07_torque_free.py``) with:

- ``NAME`` (CLI name, ``"ch07-torque-free"``), ``CHAPTER`` (int, 0 for benchmarks), ``CLAIM`` (one line);
- a frozen dataclass ``Config`` with a classmethod ``quick()`` (the CI variant);
- ``run(cfg) -> StudyResult``: pure, returns numbers (metrics with units) and arrays for plots;
- ``check(result) -> list[Claim]``: the claim of the docstring turned into thresholds;
- ``plot(result, out_dir) -> list[Path]``: PNG figures (drawn in :func:`emcraft.sim.plots.book_style`;
  save them with :func:`emcraft.sim.plots.save`, which keeps legends off the data);
- optionally ``write_results(result, out_dir) -> list[Path]``: results that are not figures (generated
  C, requirement tables, campaign stores), written also with ``--no-figures``.

Long studies report progress: :func:`phase` prints a line per phase or mode transition, the closed-loop
engine's chunks and Monte Carlo runs draw tqdm bars on a TTY (:func:`progress_enabled`), and a campaign
keeps its store in the output folder (:func:`campaign_store`) so that an interrupted ``emcraft run``
resumes.

:func:`run_study` runs one, writes the figures and ``summary.json`` (metrics with units, each claim with
its threshold, value and pass/fail, software versions, wall time) and returns the summary.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import os
import platform
import sys
import tempfile
import time
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.progress import listen
from ..symbolic.errors import StudyError
from . import registry

_OPS = {
    "<=": lambda v, t: v <= t,
    "<": lambda v, t: v < t,
    ">=": lambda v, t: v >= t,
    ">": lambda v, t: v > t,
}


@dataclass(frozen=True)
class Metric:
    """A measured number with its unit.

    Attributes
    ----------
    value : float or list
    unit : str
        SI or a suffix-stated unit (``"rad"``, ``"um/s^2/sqrt(Hz)"``, ``"-"``).
    description : str
    """

    value: Any
    unit: str
    description: str = ""


@dataclass(frozen=True)
class Claim:
    """One claim of a study: ``value op threshold`` in ``unit``.

    Attributes
    ----------
    name : str
    value : float
    op : {"<=", "<", ">=", ">"}
    threshold : float
    unit : str
    passed : bool
    note : str
    """

    name: str
    value: float
    op: str
    threshold: float
    unit: str
    passed: bool
    note: str = ""


def claim(name: str, value: float, op: str, threshold: float, unit: str = "-", note: str = "") -> Claim:
    """Build a :class:`Claim`; a non-finite value never passes.

    Parameters
    ----------
    name : str
        Short statement (``"energy drift over 1e6 steps"``).
    value : float
        Measured value.
    op : {"<=", "<", ">=", ">"}
    threshold : float
    unit : str
    note : str
        Where the threshold comes from.
    """
    if op not in _OPS:
        raise StudyError(f"claim {name!r}: op must be one of {sorted(_OPS)}, got {op!r}")
    v = float(value)
    passed = bool(math.isfinite(v) and _OPS[op](v, float(threshold)))
    return Claim(name, v, op, float(threshold), unit, passed, note)


def holds(name: str, condition: bool, note: str = "") -> Claim:
    """A yes/no claim (value 1 if it holds, threshold 1)."""
    return claim(name, 1.0 if condition else 0.0, ">=", 1.0, "bool", note)


@dataclass
class StudyResult:
    """What ``run`` returns: metrics (reported in ``summary.json``) and arrays (for ``plot`` only).

    Attributes
    ----------
    metrics : dict of str to Metric
    data : dict of str to Any
        Time series and grids for the figures; not written to the summary.
    """

    metrics: dict[str, Metric] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)

    def add(self, name: str, value, unit: str, description: str = "") -> None:
        """Record a metric."""
        self.metrics[name] = Metric(value, unit, description)

    def __getitem__(self, name: str):
        return self.metrics[name].value


def best_time(fn, repeats: int = 1) -> tuple[float, Any]:
    """Best wall time of ``repeats`` calls of ``fn()`` [s] after one untimed warm-up call, and the last result.

    The minimum over repeats is the least noisy estimate on a shared machine; benchmarks report ratios of
    such times measured in one process, never absolute limits (docs/DESIGN.md, "Tests"). The helpers
    behind it (median, load) are in :mod:`emcraft.studies.benchutil`.
    """
    from .benchutil import timed

    t, out = timed(fn, repeats, warmup=1)
    return t.best, out


def study_modules() -> dict[str, types.ModuleType]:
    """All study modules of :mod:`emcraft.studies`, imported, keyed by their CLI ``NAME``, sorted.

    This imports every study (seconds); :func:`emcraft.studies.registry.discover` lists them without
    importing any.
    """
    found: dict[str, types.ModuleType] = {}
    for name, info in _registry().items():
        mod = importlib.import_module(info.module)
        for attr in ("CHAPTER", "CLAIM", "Config", "run", "check", "plot"):
            if not hasattr(mod, attr):
                raise StudyError(f"study module {info.module} lacks {attr}; see emcraft.studies.framework")
        found[name] = mod
    return found


def _registry():
    try:
        return registry.discover()
    except RuntimeError as exc:
        raise StudyError(str(exc)) from None


def unknown_study_message(name: str, known) -> str:
    """``unknown study 'x'; did you mean ...?`` followed by the known names."""
    close = registry.suggest(name, known)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown study {name!r}{hint} (known studies: {', '.join(known)}; `emcraft list` shows their claims)"


def get_study(name: str) -> types.ModuleType:
    """The study module called ``name`` (only that one is imported).

    Parameters
    ----------
    name : str
        CLI name (``emcraft list``).

    Returns
    -------
    module

    Raises
    ------
    StudyError
        Unknown name: the message suggests the closest names and lists the known ones.
    """
    found = _registry()
    if name not in found:
        raise StudyError(unknown_study_message(name, found))
    return importlib.import_module(found[name].module)


# ---------------------------------------------------------------------- --set KEY=VALUE

_TRUE, _FALSE = ("true", "1"), ("false", "0")


def _type_name(tp) -> str:
    if tp is type(None):
        return "None"
    if isinstance(tp, type) and typing.get_origin(tp) is None:
        return tp.__name__
    return str(tp).replace("typing.", "")


def _split_sequence(text: str) -> list[str]:
    t = text.strip()
    if len(t) >= 2 and t[0] + t[-1] in ("()", "[]"):
        t = t[1:-1]
    parts = [x.strip() for x in t.split(",")]
    if parts and parts[-1] == "":  # "(1,)" and "1,"
        parts = parts[:-1]
    if any(x == "" for x in parts):
        raise ValueError("empty element")
    return parts


def parse_value(text: str, tp, key: str = "value"):
    """Convert the text of ``--set key=text`` to the type ``tp`` of a Config field, strictly.

    Parameters
    ----------
    text : str
    tp : type
        The field's resolved annotation: ``bool`` (``true/false/1/0`` only), ``int`` (``1e3`` accepted
        when integral), ``float`` (finite), ``str``, ``X | None`` / ``Optional[X]`` (``none``),
        ``Literal[...]``, ``tuple[X, ...]`` / ``tuple[X, Y]`` / ``list[X]`` (``1,2,3`` or ``(1,2,3)``),
        other types from their JSON form.
    key : str
        Field name, for the message.

    Raises
    ------
    StudyError
        The text is not a value of that type; the message says what is expected.
    """
    t = text.strip()
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    expected = _type_name(tp)

    def bad(what: str):
        return StudyError(f"--set {key}={text}: {key} expects {what}, got {text!r}")

    if tp is typing.Any:
        return t
    if origin in (typing.Union, types.UnionType):
        if type(None) in args and t.lower() in ("none", "null"):
            return None
        rest = [a for a in args if a is not type(None)]
        errors = []
        for a in rest:
            try:
                return parse_value(text, a, key)
            except StudyError as exc:
                errors.append(str(exc).split(": ", 1)[-1])
        alts = " or ".join(_type_name(a) for a in rest) + (" or none" if type(None) in args else "")
        raise bad(alts)
    if origin is typing.Literal:
        for a in args:
            if str(a) == t or repr(a) == t:
                return a
        raise bad("one of " + ", ".join(repr(a) for a in args))
    if tp is bool:
        if t.lower() in _TRUE:
            return True
        if t.lower() in _FALSE:
            return False
        raise bad("a bool: true, false, 1 or 0")
    if tp is int:
        try:
            return int(t)
        except ValueError:
            pass
        try:
            f = float(t)
        except ValueError:
            raise bad("an int (e.g. 100 or 1e3)") from None
        if math.isfinite(f) and f.is_integer():
            return int(f)
        raise bad("an int (e.g. 100 or 1e3; a whole number)")
    if tp is float:
        try:
            f = float(t)
        except ValueError:
            raise bad("a float (e.g. 0.1 or 1e-3)") from None
        if not math.isfinite(f):
            raise bad("a finite float")
        return f
    if tp is str:
        if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"":
            return t[1:-1]
        return text
    if origin in (tuple, list) or tp in (tuple, list):
        container = origin or tp
        try:
            parts = _split_sequence(t) if t not in ("()", "[]", "") else []
        except ValueError:
            raise bad(f"{expected} written as 1,2,3 or (1,2,3)") from None
        if container is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
            if len(parts) != len(args):
                raise bad(f"{expected}: {len(args)} comma-separated values, e.g. ({', '.join('...' for _ in args)})")
            elems = list(args)
        else:
            elems = [args[0] if args else float] * len(parts)
        vals = []
        for part, et in zip(parts, elems):
            try:
                vals.append(parse_value(part, et, key))
            except StudyError:
                raise bad(f"{expected} (element {part!r} is not a {_type_name(et)})") from None
        return tuple(vals) if container is tuple else vals
    try:
        return json.loads(t)
    except json.JSONDecodeError:
        raise bad(f"{expected} in JSON form") from None


def parse_overrides(config_cls, items: list[str]) -> dict[str, Any]:
    """``["n_steps=1000", "method=rk4"]`` -> typed keyword overrides of a study's ``Config``.

    Each value is parsed strictly by the field's annotation (:func:`parse_value`). A dotted key
    (``mission.seed=3``) sets a field of a nested Config dataclass.

    Raises
    ------
    StudyError
        Not ``KEY=VALUE``; an unknown field (with "did you mean"); a value of the wrong type.
    """
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise StudyError(f"--set {item!r}: expected KEY=VALUE (e.g. --set n_runs=10)")
        key, v = item.split("=", 1)
        key = key.strip()
        path = key.split(".")
        cls = config_cls
        for depth, part in enumerate(path):
            fields = {f.name: f for f in dataclasses.fields(cls)}
            if part not in fields:
                close = registry.suggest(part, fields)
                hint = f"; did you mean {' or '.join(close)}?" if close else ""
                where = ".".join(path[:depth]) or cls.__qualname__
                raise StudyError(
                    f"--set {key}: {part!r} is not a field of {where}{hint} (fields: {', '.join(fields)}; "
                    "`emcraft run NAME --help` lists them with types and defaults)"
                )
            tp = typing.get_type_hints(cls).get(part, fields[part].type)
            if depth < len(path) - 1:
                if not (isinstance(tp, type) and dataclasses.is_dataclass(tp)):
                    raise StudyError(f"--set {key}: {'.'.join(path[: depth + 1])} is a {_type_name(tp)}, not a Config")
                cls = tp
        value = parse_value(v, tp, key)
        _set_path(out, path, value)
    return out


def _set_path(out: dict, path: list[str], value) -> None:
    d = out
    for part in path[:-1]:
        d = d.setdefault(part, {})
        if not isinstance(d, dict):
            raise StudyError(f"--set {'.'.join(path)}: {part} is set both as a whole and field by field")
    d[path[-1]] = value


def _replace(cfg, overrides: dict):
    kw = {}
    for k, v in overrides.items():
        kw[k] = _replace(getattr(cfg, k), v) if isinstance(v, dict) and dataclasses.is_dataclass(getattr(cfg, k)) else v
    return dataclasses.replace(cfg, **kw)


def make_config(mod: types.ModuleType, *, quick: bool = False, overrides: dict | None = None):
    """The study's ``Config`` (quick or full) with the overrides applied.

    Parameters
    ----------
    mod : module
        A study module.
    quick : bool
        Start from ``Config.quick()``.
    overrides : dict, optional
        From :func:`parse_overrides`.

    Returns
    -------
    Config

    Raises
    ------
    StudyError
        The Config refuses the values (its own checks, wrapped with the study's name).
    """
    try:
        cfg = mod.Config.quick() if quick else mod.Config()
        return _replace(cfg, overrides) if overrides else cfg
    except (ValueError, TypeError) as exc:
        raise StudyError(f"{mod.NAME}: bad configuration: {exc}") from exc


# ---------------------------------------------------------------------- output folder and progress

_CURRENT: dict[str, Any] = {"out": None, "quiet": True, "t0": None, "name": "", "quick": False}


def output_dir() -> Path | None:
    """The output folder of the study :func:`run_study` is running (None outside it)."""
    return _CURRENT["out"]


def campaign_store(store: str, default_name: str = "campaign.zarr") -> tuple[Path, Path | None]:
    """Where a Monte Carlo study keeps its campaign store.

    Parameters
    ----------
    store : str
        The study's ``Config.store`` (empty: the default).
    default_name : str
        Folder name of the store inside the output folder.

    Returns
    -------
    path : Path
        ``store`` when given; else ``OUT/default_name`` inside the output folder of the running study
        (``campaign-quick.zarr`` for ``--quick``), so an interrupted ``emcraft run`` resumes where it
        stopped; else (``run`` called outside
        :func:`run_study`) a temporary folder.
    tmp : Path or None
        The temporary folder to remove when done (None when the store is kept).
    """
    if store:
        return Path(store), None
    out = output_dir()
    if out is not None:
        if _CURRENT["quick"]:  # a --quick and a full run into the same folder keep separate campaigns
            default_name = default_name.replace(".zarr", "") + "-quick.zarr"
        return out / default_name, None
    tmp = Path(tempfile.mkdtemp(prefix="emcraft_campaign_"))
    return tmp / default_name, tmp


def progress_enabled() -> bool:
    """True when progress bars should be drawn: inside :func:`run_study` without ``quiet``, on a TTY."""
    return not _CURRENT["quiet"] and sys.stderr.isatty()


def phase(message: str) -> None:
    """Print ``[  12.3 s] NAME: message`` to stderr (a phase or mode transition of a long study).

    Silent outside :func:`run_study` and with ``quiet``.
    """
    if _CURRENT["quiet"]:
        return
    t0 = _CURRENT["t0"] or time.perf_counter()
    _clear_bar()
    print(f"[{time.perf_counter() - t0:7.1f} s] {_CURRENT['name']}: {message}", file=sys.stderr, flush=True)


_BAR: dict[str, Any] = {"bar": None, "label": None}


def _clear_bar() -> None:
    if _BAR["bar"] is not None:
        _BAR["bar"].close()
        _BAR["bar"] = _BAR["label"] = None


def _progress_listener(label: str, done: int, total: int) -> None:
    if not progress_enabled():
        return
    from tqdm.auto import tqdm

    bar = _BAR["bar"]
    if bar is None or _BAR["label"] != label or bar.total != total or done < bar.n:
        _clear_bar()
        bar = _BAR["bar"] = tqdm(
            total=total, desc=f"  {label}", unit="tick", unit_scale=True, leave=False, file=sys.stderr
        )
        _BAR["label"] = label
    bar.update(done - bar.n)
    if done >= total:
        _clear_bar()


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("emcraft", "casadi", "numpy", "scipy", "cvxpy", "clarabel", "control", "matplotlib"):
        try:
            mod = importlib.import_module(pkg)
            out[pkg] = str(getattr(mod, "__version__", "?"))
        except ImportError:
            out[pkg] = "not installed"
    return out


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.generic):
        return _jsonable(v.item())
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, int | float | str | bool) or v is None:
        return v
    return repr(v)


def check_output_dir(out: str | Path) -> Path:
    """The output folder as a Path, checked before a run starts (it need not exist yet).

    Parameters
    ----------
    out : str or Path

    Returns
    -------
    Path

    Raises
    ------
    StudyError
        ``out`` is an existing file, or a folder (or its nearest existing parent) not writable.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StudyError(f"--out {out}: exists and is not a folder; give a folder (created when missing)")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise StudyError(f"--out {out}: {probe} is a file, so the folder cannot be created")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise StudyError(f"--out {out}: {probe} is not writable; choose another folder")
    return out


def _missing_ancestors(out: Path) -> list[Path]:
    missing = []
    p = out
    while not p.exists():
        missing.append(p)
        p = p.parent
    return missing


def run_study(
    name: str,
    *,
    quick: bool = False,
    out_dir: str | Path | None = None,
    overrides: dict | None = None,
    figures: bool = True,
    quiet: bool = True,
) -> dict:
    """Run a study, write its results, figures and ``summary.json``, return the summary.

    Parameters
    ----------
    name : str
        CLI name of the study (``emcraft list`` shows them).
    quick : bool
        Use ``Config.quick()`` (the CI variant).
    out_dir : str or Path, optional
        Output folder (default ``results/NAME``); created when missing, removed again when a failed or
        interrupted run leaves it empty. A ``summary.json`` of an earlier run is removed when the run
        starts: the folder holds one only after a run that finished.
    overrides : dict, optional
        Config fields to override (nested dicts for nested Config dataclasses).
    figures : bool
        Write the figures (``plot``). Results that are not figures (a study's optional
        ``write_results(result, out_dir) -> list[Path]``: generated C, requirement tables) are always written.
    quiet : bool
        No phase lines and no progress bars on stderr (bars are drawn only on a TTY anyway).

    Returns
    -------
    dict
        The summary written to ``summary.json``; ``summary["passed"]`` is True iff every claim holds.

    Raises
    ------
    StudyError
        Unknown study, bad overrides, bad output folder (all before anything runs).
    """
    mod = get_study(name)
    cfg = make_config(mod, quick=quick, overrides=overrides)
    out = check_output_dir(out_dir if out_dir is not None else Path("results") / name)
    created = _missing_ancestors(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    t0 = time.perf_counter()
    saved = dict(_CURRENT)
    _CURRENT.update(out=out, quiet=bool(quiet), t0=t0, name=name, quick=bool(quick))
    try:
        with listen(_progress_listener):
            phase("run" + (" (quick)" if quick else ""))
            result = mod.run(cfg)
            wall_run = time.perf_counter() - t0
            claims = list(mod.check(result))
            written = list(getattr(mod, "write_results", lambda r, o: [])(result, out) or [])
            paths: list[Path] = []
            if figures:
                import matplotlib

                matplotlib.use("Agg")
                from ..sim.plots import book_style

                phase("figures")
                with book_style():
                    paths = [Path(p) for p in (mod.plot(result, out) or [])]
    except BaseException:
        for d in created:  # the deepest first
            try:
                d.rmdir()  # only when empty
            except OSError:
                break
        raise
    finally:
        _clear_bar()
        _CURRENT.update(saved)
    wall = time.perf_counter() - t0
    summary = {
        "study": name,
        "chapter": mod.CHAPTER,
        "claim": mod.CLAIM,
        "quick": quick,
        "config": _jsonable(dataclasses.asdict(cfg)),
        "metrics": {
            k: {"value": _jsonable(m.value), "unit": m.unit, "description": m.description}
            for k, m in result.metrics.items()
        },
        "claims": [_jsonable(dataclasses.asdict(c)) for c in claims],
        "passed": all(c.passed for c in claims) and bool(claims),
        "figures": [str(p) for p in paths],
        "results": [str(p) for p in written],
        "versions": _versions(),
        "wall_time_s": {"run": wall_run, "total": wall},
        "argv": sys.argv,
    }
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2))
    tmp.replace(out / "summary.json")
    return summary


def _fmt(v) -> str:
    """Number with 6 significant digits; non-finite values arrive as strings from the JSON form."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        return f"{v:.6g}"
    return str(v)


def format_summary(summary: dict) -> str:
    """Readable table of a summary: metrics, then claims with PASS/FAIL."""
    lines = [
        f"{summary['study']} (Ch {summary['chapter']}){' [quick]' if summary['quick'] else ''}: {summary['claim']}",
        "",
    ]
    if summary["metrics"]:
        w = max(len(k) for k in summary["metrics"])
        lines.append("metrics")
        for k, m in summary["metrics"].items():
            v = m["value"]
            vs = _fmt(v)
            if len(vs) > 60:
                vs = vs[:57] + "..."
            lines.append(f"  {k:<{w}}  {vs} {m['unit']}")
        lines.append("")
    lines.append("claims")
    for c in summary["claims"]:
        mark = "PASS" if c["passed"] else "FAIL"
        lines.append(f"  [{mark}] {c['name']}: {_fmt(c['value'])} {c['op']} {_fmt(c['threshold'])} {c['unit']}")
    lines.append("")
    n_ok = sum(c["passed"] for c in summary["claims"])
    lines.append(f"{n_ok}/{len(summary['claims'])} claims hold; wall time {summary['wall_time_s']['total']:.1f} s")
    return "\n".join(lines)


__all__ = [
    "Metric",
    "Claim",
    "claim",
    "holds",
    "StudyResult",
    "study_modules",
    "get_study",
    "run_study",
    "format_summary",
    "parse_overrides",
    "parse_value",
    "make_config",
    "check_output_dir",
    "output_dir",
    "campaign_store",
    "phase",
    "progress_enabled",
]
