"""Figures of simulation results in the book's style: time series, errors, ASD against masks, envelopes.

Style (Canuto et al. 2018 figures): white background, thin solid lines, light grid, labelled axes with
units in brackets, legends without frames, time in seconds (or hours/orbits when the study says so).
Every function draws on a given or new ``matplotlib`` Axes and returns it; :func:`save` writes a PNG.
matplotlib is imported lazily, so :mod:`emcraft.sim` stays importable without a display.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import xarray as xr

from ..symbolic.errors import InputError
from .results import signal

BOOK_RC = {
    "figure.figsize": (6.4, 3.6),
    "figure.dpi": 110,
    "savefig.dpi": 130,
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "legend.fontsize": 8,
}
"""matplotlib rc parameters of the book style."""


TAB10 = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
"""matplotlib's ``tab10`` colours (``C0``..``C9``)."""
LINESTYLES = ("-", "--", "-.", ":")
"""Line styles of the style cycle: the ten ``tab10`` colours solid, then dashed, dash-dotted, dotted."""


@contextmanager
def book_style():
    """Context manager applying :data:`BOOK_RC` and a cycle of 40 distinct colour/line-style pairs."""
    import matplotlib as mpl
    from cycler import cycler

    cyc = cycler(linestyle=list(LINESTYLES)) * cycler(color=TAB10)
    with mpl.rc_context({**BOOK_RC, "axes.prop_cycle": cyc}):
        yield


def _line_points(ax, line, n_min: int = 200) -> np.ndarray:
    """Display coordinates of a line's vertices, densified so that a short line is sampled too."""
    xy = np.asarray(line.get_xydata(), dtype=float)
    if xy.ndim != 2 or xy.shape[0] == 0:
        return np.zeros((0, 2))
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if xy.shape[0] == 0:
        return np.zeros((0, 2))
    pts = line.get_transform().transform(xy)
    if 1 < pts.shape[0] < n_min:
        s = np.linspace(0, pts.shape[0] - 1, n_min)
        i = np.minimum(np.floor(s).astype(int), pts.shape[0] - 2)
        f = (s - i)[:, None]
        pts = pts[i] * (1 - f) + pts[i + 1] * f
    return pts


def legend_overlap(ax, renderer=None) -> float:
    """Largest fraction of any visible line's (or scatter's) points that falls under the axes' legend.

    Parameters
    ----------
    ax : matplotlib Axes
    renderer : optional
        The canvas renderer (drawn once when omitted).

    Returns
    -------
    float
        0 when the legend covers no data (or there is no legend), up to 1.
    """
    leg = ax.get_legend()
    if leg is None or not leg.get_visible():
        return 0.0
    if renderer is None:
        ax.figure.canvas.draw()
        renderer = ax.figure.canvas.get_renderer()
    box = leg.get_window_extent(renderer)
    axbox = ax.get_window_extent(renderer)
    worst = 0.0
    sets = [_line_points(ax, ln) for ln in ax.get_lines() if ln.get_visible()]
    for c in ax.collections:
        if not c.get_visible():
            continue
        segs = c.get_segments() if hasattr(c, "get_segments") else []  # hlines/vlines: LineCollection
        for seg in segs:
            seg = np.asarray(seg, dtype=float)
            if seg.ndim == 2 and seg.shape[0] >= 2 and np.all(np.isfinite(seg)):
                s = np.linspace(0.0, 1.0, 200)[:, None]
                pts = c.get_transform().transform(seg[0] + s * (seg[-1] - seg[0]))
                sets.append(pts)
        offs = np.asarray(c.get_offsets(), dtype=float)
        if not segs and offs.ndim == 2 and offs.shape[0] and not np.allclose(offs, 0.0):
            sets.append(c.get_offset_transform().transform(offs))
    for pts in sets:
        inside_ax = (
            (pts[:, 0] >= axbox.x0) & (pts[:, 0] <= axbox.x1) & (pts[:, 1] >= axbox.y0) & (pts[:, 1] <= axbox.y1)
        )
        if not inside_ax.any():
            continue
        p = pts[inside_ax]
        under = (p[:, 0] >= box.x0) & (p[:, 0] <= box.x1) & (p[:, 1] >= box.y0) & (p[:, 1] <= box.y1)
        worst = max(worst, float(under.mean()))
    return worst


_GREEK = "alpha beta gamma delta epsilon eta theta kappa lambda mu nu xi pi rho sigma tau phi chi psi omega".split()
_GREEK_RE = None


def mathtext_label(text: str) -> str:
    """A plain label with units in mathtext: ``"ASD [um/s^2/sqrt(Hz)]"`` -> ``ASD [$\\mu$m/s$^{2}$/$\\sqrt{Hz}$]``.

    Inside the brackets: ``^N`` exponents, ``sqrt(X)``, the ``u`` micro prefix of ``um``, ``urad``,
    ``us``, ``uN``, ``ug``. Outside them: frame-annotated symbols ``omega_BO`` -> ``$\\omega_{BO}$``
    (Greek names only, so ``V_kep`` stays as written). Labels already holding ``$`` are left alone.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    import re

    global _GREEK_RE
    if not text or "$" in text:
        return text
    if _GREEK_RE is None:
        _GREEK_RE = re.compile(r"(\|?)\b(" + "|".join(_GREEK) + r")(?:_([A-Za-z0-9]+))?\b(\|?)")

    def unit(m):
        u = m.group(1)
        u = re.sub(r"sqrt\(([^()]+)\)", r"$\\sqrt{\1}$", u)
        u = re.sub(r"\^\(?(-?[0-9.]+(?:/[0-9]+)?)\)?", r"$^{\1}$", u)
        u = re.sub(r"(?<![A-Za-z])u(m|rad|s|N|g|Nm|T)\b", r"$\\mu$\1", u)
        return "[" + u + "]"

    def greek(m):
        bar1, name, sub, bar2 = m.groups()
        inner = "\\" + name + (f"_{{{sub}}}" if sub else "")
        if bar1 and bar2:
            inner = f"|{inner}|"
        else:
            inner = (bar1 or "") + inner + (bar2 or "")
        return f"${inner}$"

    parts = re.split(r"(\[[^\[\]]*\])", text)
    out = []
    for part in parts:
        if part.startswith("[") and part.endswith("]"):
            out.append(unit(re.match(r"\[(.*)\]", part)))
        else:
            out.append(_GREEK_RE.sub(greek, part))
    return "".join(out)


def mathtext_labels(fig) -> None:
    """Apply :func:`mathtext_label` to every axis label, title and legend entry of ``fig``.

    Parameters
    ----------
    fig : matplotlib Figure
    """
    for ax in fig.axes:
        ax.set_xlabel(mathtext_label(ax.get_xlabel()))
        ax.set_ylabel(mathtext_label(ax.get_ylabel()))
        ax.set_title(mathtext_label(ax.get_title()))
        leg = ax.get_legend()
        if leg is not None:
            for t in leg.texts:
                t.set_text(mathtext_label(t.get_text()))


def place_legends(fig, *, max_inside: int = 6, tolerance: float = 0.01) -> None:
    """Keep every axes legend off the data: inside where it covers none, else outside on the right.

    A legend of more than ``max_inside`` entries, or one that covers more than ``tolerance`` of a line's
    points at its place and at matplotlib's ``"best"`` place, goes outside the axes (upper left of the
    right margin); :func:`save` then makes room for it.

    Parameters
    ----------
    fig : matplotlib Figure
    max_inside : int
    tolerance : float
    """
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        if len(leg.texts) <= max_inside:
            if legend_overlap(ax, r) <= tolerance:
                continue
            leg.set_loc("best")
            fig.canvas.draw()
            if legend_overlap(ax, r) <= tolerance:
                continue
        leg.set_loc("upper left")
        leg.set_bbox_to_anchor((1.01, 1.0), transform=ax.transAxes)


def _axes(ax):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    return ax


def _label(name: str, unit: str, scale_unit: str | None) -> str:
    u = scale_unit if scale_unit is not None else unit
    return f"{name} [{u}]" if u else name


def plot_signals(
    ds: xr.Dataset,
    names: Sequence[str],
    *,
    group: str | None = None,
    ax=None,
    scale: float = 1.0,
    unit: str | None = None,
    time_scale: float = 1.0,
    time_unit: str = "s",
    title: str | None = None,
):
    """Time series of named signals of a closed-loop dataset.

    Parameters
    ----------
    ds : xarray.Dataset
    names : sequence of str
        Signal names (see :func:`emcraft.sim.results.signal`).
    group : str, optional
        Signal group when names are ambiguous.
    ax : matplotlib Axes, optional
    scale, unit : float, str
        Multiply the values by ``scale`` and label them with ``unit`` (e.g. ``1e6, "urad"``).
    time_scale, time_unit : float, str
        Time axis scaling (``1 / 3600, "h"``).
    title : str, optional
    """
    ax = _axes(ax)
    u0 = ""
    for n in names:
        s = signal(ds, n, group)
        u0 = s.attrs["units"]
        ax.plot(s["time"].values * time_scale, s.values * scale, label=n)
    ax.set_xlabel(f"time [{time_unit}]")
    ax.set_ylabel(_label("", u0, unit).strip() or "value")
    if len(names) > 1:
        ax.legend(ncol=min(4, len(names)))
    if title:
        ax.set_title(title)
    return ax


def plot_error(
    t,
    error,
    *,
    labels: Sequence[str] | None = None,
    bound: float | None = None,
    ax=None,
    unit: str = "",
    time_unit: str = "s",
    log: bool = False,
    title: str | None = None,
):
    """Error time series with an optional symmetric bound (dashed).

    Parameters
    ----------
    t : array_like
        Times, shape ``(n,)`` (in ``time_unit``).
    error : array_like
        Shape ``(n,)`` or ``(n, k)`` in ``unit``.
    labels : sequence of str, optional
    bound : float, optional
        Requirement drawn at ``+-bound`` (``+bound`` only with ``log``).
    ax : matplotlib Axes, optional
    unit, time_unit : str
    log : bool
        Plot ``|error|`` on a log axis.
    title : str, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    e = np.asarray(error, dtype=float)
    e = e[:, None] if e.ndim == 1 else e
    t = np.asarray(t, dtype=float)
    for j in range(e.shape[1]):
        y = np.abs(e[:, j]) if log else e[:, j]
        ax.plot(t, y, label=(labels[j] if labels else None))
    if bound is not None:
        ax.axhline(bound, color="k", ls="--", lw=0.8, label="bound")
        if not log:
            ax.axhline(-bound, color="k", ls="--", lw=0.8)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel(f"time [{time_unit}]")
    ax.set_ylabel(f"error [{unit}]" if unit else "error")
    if labels or bound is not None:
        ax.legend()
    if title:
        ax.set_title(title)
    return ax


def plot_asd(
    f,
    asd,
    *,
    labels: Sequence[str] | None = None,
    mask=None,
    band: Sequence[float] | None = None,
    ax=None,
    unit: str = "",
    title: str | None = None,
):
    """ASD curves (log-log) with an optional requirement mask (:class:`emcraft.sim.spectra.Mask`)."""
    ax = _axes(ax)
    f = np.asarray(f, dtype=float)
    a = np.asarray(asd, dtype=float)
    a = a[:, None] if a.ndim == 1 else a
    sel = f > 0
    for j in range(a.shape[1]):
        ax.loglog(f[sel], a[sel, j], label=(labels[j] if labels else None))
    if mask is not None:
        lo, hi = band if band is not None else mask.band
        fm = np.geomspace(lo, hi, 200)
        ax.loglog(fm, mask(fm), "k--", lw=1.2, label=getattr(mask, "name", "mask"))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"ASD [{unit}]" if unit else "ASD")
    if labels or mask is not None:
        ax.legend()
    if title:
        ax.set_title(title)
    return ax


def plot_envelope(
    stack: xr.DataArray,
    *,
    percentiles: Sequence[float] = (50.0, 95.0),
    ax=None,
    scale: float = 1.0,
    unit: str = "",
    time_scale: float = 1.0,
    time_unit: str = "s",
    worst: bool = True,
    worst_after: float | None = None,
    window: int | None = None,
    bound: float | None = None,
    log: bool = False,
    label: str = "",
    title: str | None = None,
):
    """Monte Carlo envelope of one signal over runs: percentile bands, the median and the worst run.

    Parameters
    ----------
    stack : xarray.DataArray
        Dims ``(run, time)`` (e.g. ``CampaignStore.stack(...)`` with one channel selected, or a derived
        error norm).
    percentiles : sequence of float
        Upper percentiles drawn as bands from the minimum (``(50, 95)``: median line and 95 % band).
    worst : bool
        Draw the run with the largest peak (labelled with its run index).
    worst_after : float, optional
        Pick the worst run by its peak after this time [s] (e.g. after the transient).
    window : int, optional
        Reduce each run to its peak ``|value|`` over non-overlapping windows of this many samples first
        (a readable envelope of noisy signals: "1 min peak").
    bound : float, optional
        Requirement drawn as a dashed line.
    """
    ax = _axes(ax)
    if "run" not in stack.dims or "time" not in stack.dims or stack.ndim != 2:
        raise InputError(f"stack: expected a DataArray with dims (run, time), got {stack.dims}")
    v = stack.transpose("run", "time").values * scale
    t_raw = stack["time"].values
    if window is not None and window > 1:
        n = (v.shape[1] // int(window)) * int(window)
        v = np.abs(v[:, :n]).reshape(v.shape[0], -1, int(window)).max(axis=2)
        t_raw = t_raw[:n].reshape(-1, int(window))[:, 0]
    t = t_raw * time_scale
    if worst:
        sel = t_raw >= worst_after if worst_after is not None else np.ones(t.size, bool)
        k = int(np.argmax(np.max(np.abs(v[:, sel]), axis=1)))
        ax.plot(t, v[k], color="C3", lw=0.7, alpha=0.8, label=f"worst run {int(stack['run'].values[k])}")
    lo = np.min(v, axis=0)
    for p in sorted(percentiles, reverse=True):
        hi = np.percentile(v, p, axis=0)
        if p == 50.0:
            ax.plot(t, hi, color="C0", lw=1.2, label="median")
        else:
            ax.fill_between(t, lo, hi, color="C0", alpha=0.15 + 0.25 * (p < 90), lw=0, label=f"{p:g} % of runs")
    ax.plot(t, np.max(v, axis=0), color="k", lw=0.6, ls=":", label=f"max of {v.shape[0]} runs")
    if bound is not None:
        ax.axhline(bound * scale, color="k", ls="--", lw=0.9, label="requirement")
    if log:
        ax.set_yscale("log")
    ax.set_xlabel(f"time [{time_unit}]")
    ax.set_ylabel(f"{label} [{unit}]" if unit else label)
    ax.legend()
    if title:
        ax.set_title(title)
    return ax


def save(ax_or_fig, path: str | Path, *, dpi: float | None = None) -> Path:
    """Save a figure as PNG and close it: units in mathtext (:func:`mathtext_labels`), every legend kept
    off the data (:func:`place_legends`).

    Parameters
    ----------
    ax_or_fig : matplotlib Axes or Figure
    path : str or Path
    dpi : float, optional
        Default ``savefig.dpi`` of the rc (130 in :func:`book_style`).

    Returns
    -------
    Path
    """
    import matplotlib.pyplot as plt

    fig = ax_or_fig.figure if hasattr(ax_or_fig, "figure") and not hasattr(ax_or_fig, "savefig") else ax_or_fig
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mathtext_labels(fig)
    place_legends(fig)
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    if not isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):  # constrained layout places legends itself
        fig.tight_layout()  # again after the legends moved: room for them
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


__all__ = [
    "BOOK_RC",
    "LINESTYLES",
    "mathtext_label",
    "mathtext_labels",
    "legend_overlap",
    "place_legends",
    "book_style",
    "plot_signals",
    "plot_error",
    "plot_asd",
    "plot_envelope",
    "save",
]
