"""The study contract, the registry and the runner behind ``emcraft run``.

A study is one module of :mod:`emcraft.studies` (named after its chapter, ``ch07_torque_free.py``) with:

- ``NAME`` (CLI name, ``"ch07-torque-free"``), ``CHAPTER`` (int, 0 for benchmarks), ``CLAIM`` (one line);
- a frozen dataclass ``Config`` with a classmethod ``quick()`` (the CI variant);
- ``run(cfg) -> StudyResult``: pure, returns numbers (metrics with units) and arrays for plots;
- ``check(result) -> list[Claim]``: the claim of the docstring turned into thresholds;
- ``plot(result, out_dir) -> list[Path]``: PNG figures.

:func:`run_study` runs one, writes the figures and ``summary.json`` (metrics with units, each claim with
its threshold, value and pass/fail, software versions, wall time) and returns the summary.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import pkgutil
import platform
import sys
import time
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..symbolic.errors import StudyError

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
    """Best wall time of ``repeats`` calls of ``fn()`` [s] and the last result (for benchmarks).

    The minimum over repeats is the least noisy estimate on a shared machine; benchmarks report ratios of
    such times measured in one process, never absolute limits (docs/DESIGN.md, "Tests").
    """
    best, out = float("inf"), None
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def study_modules() -> dict[str, types.ModuleType]:
    """All study modules of :mod:`emcraft.studies`, keyed by their CLI ``NAME``, sorted."""
    from .. import studies

    found: dict[str, types.ModuleType] = {}
    for info in pkgutil.iter_modules(studies.__path__):
        if info.name.startswith("_") or info.name in ("framework", "cli") or info.ispkg:
            continue
        mod = importlib.import_module(f"{studies.__name__}.{info.name}")
        name = getattr(mod, "NAME", None)
        if name is None:
            continue
        for attr in ("CHAPTER", "CLAIM", "Config", "run", "check", "plot"):
            if not hasattr(mod, attr):
                raise StudyError(f"study module {info.name} lacks {attr}; see emcraft.studies.framework")
        if name in found:
            raise StudyError(f"two study modules are named {name!r}: {found[name].__name__} and {mod.__name__}")
        found[name] = mod
    return dict(sorted(found.items(), key=lambda kv: (kv[1].CHAPTER == 0, kv[1].CHAPTER, kv[0])))


def get_study(name: str) -> types.ModuleType:
    """The study module called ``name``; an unknown name raises :class:`StudyError` listing the known."""
    mods = study_modules()
    if name not in mods:
        raise StudyError(f"unknown study {name!r}; known studies: {', '.join(mods)}")
    return mods[name]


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


def parse_overrides(config_cls, items: list[str]) -> dict[str, Any]:
    """``["n_steps=1000", "method=rk4"]`` -> typed keyword overrides of a study's ``Config``."""
    fields = {f.name: f for f in dataclasses.fields(config_cls)}
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise StudyError(f"--set {item!r}: expected KEY=VALUE")
        k, v = item.split("=", 1)
        if k not in fields:
            raise StudyError(f"--set {k}: not a field of {config_cls.__name__}; fields: {', '.join(fields)}")
        default = getattr(config_cls(), k)
        try:
            if isinstance(default, bool):
                out[k] = v.lower() in ("1", "true", "yes", "on")
            elif isinstance(default, int | float | str):
                out[k] = type(default)(v)
            else:
                out[k] = json.loads(v)
        except (ValueError, json.JSONDecodeError) as exc:
            raise StudyError(f"--set {k}={v}: cannot convert to {type(default).__name__} ({exc})") from None
    return out


def run_study(
    name: str,
    *,
    quick: bool = False,
    out_dir: str | Path | None = None,
    overrides: dict | None = None,
    figures: bool = True,
) -> dict:
    """Run a study, write its figures and ``summary.json``, return the summary.

    Parameters
    ----------
    name : str
        CLI name of the study (``emcraft list`` shows them).
    quick : bool
        Use ``Config.quick()`` (the CI variant).
    out_dir : str or Path, optional
        Output folder (default ``results/NAME``).
    overrides : dict, optional
        Config fields to override.
    figures : bool
        Write the figures.

    Returns
    -------
    dict
        The summary written to ``summary.json``; ``summary["passed"]`` is True iff every claim holds.
    """
    mod = get_study(name)
    cfg = mod.Config.quick() if quick else mod.Config()
    if overrides:
        cfg = dataclasses.replace(cfg, **overrides)
    out = Path(out_dir) if out_dir is not None else Path("results") / name
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = mod.run(cfg)
    wall_run = time.perf_counter() - t0
    claims = list(mod.check(result))
    paths: list[Path] = []
    if figures:
        import matplotlib

        matplotlib.use("Agg")
        paths = [Path(p) for p in (mod.plot(result, out) or [])]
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
]
