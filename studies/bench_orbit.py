"""Benchmark: one day of J2..J6 + drag propagation of a GOCE-like 255 km orbit, every integrator.

The same Model (``orbit_model(6, drag=True)``: zonal harmonics J2..J6, cannonball drag in the co-rotating
exponential atmosphere of Vallado's table, Cd 2.2, A 1.1 m^2, m 1050 kg) goes through
``emcraft.sim.integrate`` on a 60 s output grid. The reference is solve_ivp DOP853 at rtol 1e-13 (checked
against DOP853 at rtol 1e-12, whose difference is the reference's error scale).

1. **Defaults**: each method at what ``integrate`` does by default (cvodes Adams at its default
   tolerances, cvodes BDF at the former default rtol 1e-10, solve_ivp DOP853 at its default, RK4 with a
   10 s step in the VM and compiled): position error after one day and wall time, as a ratio of the wall
   time of DOP853 at rtol 1e-12 measured in the same process.
2. **Work-precision sweeps**: cvodes (Adams) and DOP853 over tolerances, RK4 over step sizes; the cheapest
   configuration of each within 1 m is timed (best of ``repeats``) against solve_ivp.

Claims: the compiled fixed-step path is at least 10x faster than solve_ivp (DOP853) at equal position
error (1 m after a day); cvodes at its defaults is within 1 cm of the reference. Measured numbers are in
``summary.json``. Canuto et al. (2018), Sec 3.4, 4.2 and 4.4 (the model); Hairer, Norsett, Wanner (1993) (RK4,
DOP853); Hindmarsh et al. (2005) (CVODES).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..sim.integrate import integrate
from ..sim.plots import save as save_figure
from ..symbolic.constants import R_EARTH
from ..symbolic.orbits import orbit_model, rv_from_elements
from ..symbolic.perturbed import sun_synchronous_inclination
from .framework import StudyResult, best_time, claim

NAME = "bench-orbit"
CHAPTER = 0
CLAIM = (
    "compiled fixed-step RK4 >= 10x faster than solve_ivp DOP853 at equal position error (1 m after one day, "
    "J2..J6 + drag, 255 km); cvodes at its defaults within 1 cm of DOP853 rtol 1e-13"
)


@dataclass(frozen=True)
class Config:
    """Benchmark settings.

    Attributes
    ----------
    duration : float
        Propagated time [s] (one day).
    alt : float
        Initial altitude above the equatorial radius [m].
    grid_dt : float
        Output grid [s] (every method returns the state on this grid).
    rk4_steps : tuple of float
        RK4 step sizes [s] tried (divisors of ``grid_dt``).
    scipy_rtols, cvodes_rtols : tuple of float
        Relative tolerances of the sweeps (absolute tolerance 1e-6 (scipy) and 1e-7 (cvodes) in m and m/s).
    ref_rtol : float
        Tolerance of the DOP853 reference run.
    default_rk4_step : float
        RK4 step of the "defaults" table [s].
    target_error : float
        Position error that defines "equal accuracy" [m].
    repeats : int
        Timing repetitions (best of).
    """

    duration: float = 86400.0
    alt: float = 255e3
    grid_dt: float = 60.0
    rk4_steps: tuple = (5.0, 6.0, 10.0, 12.0, 15.0, 20.0)
    scipy_rtols: tuple = (1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 1e-10)
    cvodes_rtols: tuple = (1e-9, 1e-10, 1e-11, 1e-12)
    ref_rtol: float = 1e-13
    default_rk4_step: float = 10.0
    target_error: float = 1.0
    repeats: int = 3

    @classmethod
    def quick(cls) -> Config:
        """CI variant: the same day, shorter sweeps, one repetition."""
        return cls(rk4_steps=(6.0, 10.0), scipy_rtols=(1e-8, 1e-9), cvodes_rtols=(1e-11,), repeats=1)


def _cvodes_steps(model, tg, x0, rtol, atol=1e-7, lmm="adams"):
    s = model.symbolic()
    dae = {
        "x": s["x"],
        "t": s["t"],
        "p": s["p"],
        "ode": ca.substitute(s["rhs"], ca.vertcat(s["u"], s["w"]), ca.DM.zeros(model.nu + model.nw)),
    }
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 10**6, "linear_multistep_method": lmm}
    I = ca.integrator("cv_count", "cvodes", dae, float(tg[0]), list(tg[1:]), opts)
    I(x0=x0, p=model.p())
    return int(I.stats()["nsteps"])


def _scipy_steps(model, tg, x0, rtol):
    from scipy.integrate import solve_ivp

    s = model.symbolic()
    f = ca.Function(
        "f",
        [s["t"], s["x"], s["p"]],
        [ca.substitute(s["rhs"], ca.vertcat(s["u"], s["w"]), ca.DM.zeros(model.nu + model.nw))],
    )
    pv = model.p()
    sol = solve_ivp(
        lambda t, x: np.asarray(f(t, x, pv)).ravel(), (tg[0], tg[-1]), x0, method="DOP853", rtol=rtol, atol=1e-6
    )
    return sol.t.size - 1


def run(cfg: Config) -> StudyResult:
    """Defaults table, then the sweeps; the cheapest configuration of each method within the target is timed."""
    load0 = os.getloadavg()[0]
    m = orbit_model(6, drag=True)
    a = R_EARTH + cfg.alt
    r0, v0 = rv_from_elements(a, 0.001, sun_synchronous_inclination(a), 0.3, np.pi / 2, 0.0)
    x0 = np.r_[r0, v0]
    tg = np.arange(0.0, cfg.duration + 0.5 * cfg.grid_dt, cfg.grid_dt)

    t_ref, ref = best_time(lambda: integrate(m, tg, x0, method="scipy", rtol=cfg.ref_rtol, atol=1e-9), 1)

    def err(tr):
        return float(np.max(np.linalg.norm(tr.x[:, :3] - ref.x[:, :3], axis=1)))

    res = StudyResult()
    # 1) every method at its defaults, against DOP853 rtol 1e-13 (accuracy) and DOP853 rtol 1e-12 (time
    # baseline, same process), on the smooth J2 model and on the J2..J6 + drag model of the sweeps (its
    # tabulated density has kinks at the band edges, which limit every method)
    sub = int(round(cfg.grid_dt / cfg.default_rk4_step))
    tables = {}
    for case, mc in (("j2", orbit_model(2)), ("j6_drag", m)):
        rc = ref if mc is m else integrate(mc, tg, x0, method="scipy", rtol=cfg.ref_rtol, atol=1e-9)
        integrate(mc, tg, x0, method="rk4", substeps=sub, compiled=True)  # compile once, outside the timing
        defaults = {
            "dop853_rtol1e-12": lambda mc=mc: integrate(mc, tg, x0, method="scipy", rtol=1e-12, atol=1e-9),
            "cvodes_default": lambda mc=mc: integrate(mc, tg, x0),
            "cvodes_bdf_rtol1e-10": lambda mc=mc: integrate(mc, tg, x0, cvodes_method="bdf", rtol=1e-10, atol=1e-12),
            "scipy_default": lambda mc=mc: integrate(mc, tg, x0, method="scipy"),
            "rk4_vm": lambda mc=mc: integrate(mc, tg, x0, method="rk4", substeps=sub),
            "rk4_compiled": lambda mc=mc: integrate(mc, tg, x0, method="rk4", substeps=sub, compiled=True),
        }
        table = {}
        for k, fn in defaults.items():
            w, tr = best_time(fn, cfg.repeats)
            table[k] = (float(np.max(np.linalg.norm(tr.x[:, :3] - rc.x[:, :3], axis=1))), w)
        w_base = table["dop853_rtol1e-12"][1]
        for k, (e, w) in table.items():
            res.add(f"default_{case}_{k}_error_m", e, "m", "max position error over the day vs DOP853 rtol 1e-13")
            res.add(f"default_{case}_{k}_wall_s", w, "s", "best of repeats")
            res.add(f"default_{case}_{k}_speed_vs_dop853", w_base / w, "x", "wall of DOP853 rtol 1e-12 / this")
        tables[case] = table
    res.data["defaults"] = tables

    rows = []  # (method, setting, error, wall, steps)
    for rt in cfg.cvodes_rtols:
        w, tr = best_time(lambda rt=rt: integrate(m, tg, x0, rtol=rt, atol=1e-7), 1)  # Adams
        rows.append(["cvodes", rt, err(tr), w, None])
    for rt in cfg.scipy_rtols:
        w, tr = best_time(lambda rt=rt: integrate(m, tg, x0, method="scipy", rtol=rt, atol=1e-6), 1)
        rows.append(["scipy", rt, err(tr), w, None])
    t_compile = 0.0
    for h in cfg.rk4_steps:
        sub = int(round(cfg.grid_dt / h))
        for comp in (False, True):
            tc0 = time.perf_counter()
            tr = integrate(m, tg, x0, method="rk4", substeps=sub, compiled=comp)  # warm-up (and compile)
            if comp:
                t_compile = max(t_compile, time.perf_counter() - tc0)
            w, tr = best_time(
                lambda sub=sub, comp=comp: integrate(m, tg, x0, method="rk4", substeps=sub, compiled=comp), 1
            )
            rows.append(["rk4_compiled" if comp else "rk4_vm", h, err(tr), w, int(round(cfg.duration / h))])

    def best(method):
        ok = [r for r in rows if r[0] == method and r[2] <= cfg.target_error]
        if not ok:
            return None
        if method.startswith("rk4"):
            return max(ok, key=lambda r: r[1])  # largest step within the target
        return max(ok, key=lambda r: r[1])  # loosest tolerance within the target

    chosen = {k: best(k) for k in ("cvodes", "scipy", "rk4_vm", "rk4_compiled")}
    # time the chosen configurations (best of repeats, same process)
    for k, r in chosen.items():
        if r is None:
            continue
        if k == "cvodes":
            r[3], _ = best_time(lambda r=r: integrate(m, tg, x0, rtol=r[1], atol=1e-7), cfg.repeats)
            r[4] = _cvodes_steps(m, tg, x0, r[1])
        elif k == "scipy":
            r[3], _ = best_time(lambda r=r: integrate(m, tg, x0, method="scipy", rtol=r[1], atol=1e-6), cfg.repeats)
            r[4] = _scipy_steps(m, tg, x0, r[1])
        else:
            sub = int(round(cfg.grid_dt / r[1]))
            comp = k == "rk4_compiled"
            r[3], _ = best_time(
                lambda sub=sub, comp=comp: integrate(m, tg, x0, method="rk4", substeps=sub, compiled=comp), cfg.repeats
            )

    res.add("reference_wall_s", t_ref, "s", f"DOP853 rtol {cfg.ref_rtol:g}")
    res.add("compile_s", t_compile, "s", "gcc time of the largest compiled RK4 roll (not in the timings)")
    res.add("n_grid", int(tg.size), "-", "output grid points")
    res.add(
        "reference_check_m",
        tables["j6_drag"]["dop853_rtol1e-12"][0],
        "m",
        "DOP853 rtol 1e-12 vs the rtol 1e-13 reference: the reference's own error scale",
    )
    for k, r in chosen.items():
        if r is None:
            best_err = min(e for m_, _, e, _, _ in rows if m_ == k)
            res.add(f"{k}_error_m", best_err, "m", "no configuration within the target: smallest error of the sweep")
            continue
        res.add(f"{k}_setting", r[1], "s" if k.startswith("rk4") else "-", "step [s] or rtol")
        res.add(f"{k}_error_m", r[2], "m", "max position error over the day vs the reference")
        res.add(f"{k}_wall_s", r[3], "s")
        res.add(f"{k}_steps", r[4], "-")
        res.add(f"{k}_steps_per_s", r[4] / r[3], "1/s")
    sc = chosen["scipy"]
    for k in ("cvodes", "rk4_vm", "rk4_compiled"):
        r = chosen[k]
        res.add(
            f"ratio_{k}_vs_scipy",
            (sc[3] / r[3]) if (r and sc) else float("nan"),
            "x",
            "wall time of solve_ivp / this, equal error",
        )
    res.data["sweep"] = [(r[0], r[1], r[2], r[3]) for r in rows]
    res.data["chosen"] = {k: (r[1], r[2], r[3]) for k, r in chosen.items() if r}
    res.add("load_average_1min_start", load0, "-", "os.getloadavg() before the benchmark (2 cores shared)")
    res.add("load_average_1min_end", os.getloadavg()[0], "-")
    for case, table in tables.items():
        w_base = table["dop853_rtol1e-12"][1]
        print(
            f"bench-orbit defaults, {case} (error after one day, speed vs DOP853 rtol 1e-12): "
            + ", ".join(f"{k} {e:.3g} m {w_base / w:.2f}x" for k, (e, w) in table.items())
        )
    print(
        "bench-orbit: speed ratios vs solve_ivp DOP853 at <= "
        f"{cfg.target_error:g} m: cvodes {res['ratio_cvodes_vs_scipy']:.2f}x, RK4 VM {res['ratio_rk4_vm_vs_scipy']:.2f}x, "
        f"RK4 compiled {res['ratio_rk4_compiled_vs_scipy']:.2f}x"
    )
    return res


def check(result: StudyResult) -> list:
    """The target ratio and the accuracy of the chosen configurations."""
    return [
        claim(
            "compiled RK4 vs solve_ivp DOP853 at equal error", result["ratio_rk4_compiled_vs_scipy"], ">=", 10.0, "x"
        ),
        claim("compiled RK4 position error after one day", result["rk4_compiled_error_m"], "<=", 1.0, "m"),
        claim("solve_ivp position error after one day", result["scipy_error_m"], "<=", 1.0, "m"),
        claim("cvodes within the target at some tolerance", result["cvodes_error_m"], "<=", 1.0, "m"),
        claim(
            "cvodes at its defaults after one day (J2)", result["default_j2_cvodes_default_error_m"], "<=", 0.01, "m"
        ),
        claim(
            "reference accuracy (DOP853 1e-12 vs 1e-13, J2)",
            result["default_j2_dop853_rtol1e-12_error_m"],
            "<=",
            0.002,
            "m",
            "the smooth-model reference is good to a fifth of the 1 cm default target",
        ),
        claim(
            "reference accuracy (DOP853 1e-12 vs 1e-13, J2..J6 + drag)",
            result["reference_check_m"],
            "<=",
            0.05,
            "m",
            "a twentieth of the 1 m target of the sweeps",
        ),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Position error vs setting for each method, and the wall times of the chosen configurations."""
    import matplotlib.pyplot as plt

    fig, (ax0, ax1, ax2) = plt.subplots(1, 3, figsize=(15, 4.2))
    tab = result.data["defaults"]["j2"]
    keys = list(tab)
    base = tab["dop853_rtol1e-12"][1]
    ax0.barh(keys, [max(tab[k][0], 1e-6) for k in keys], color="#69c")
    ax0.set_xscale("log")
    ax0.axvline(0.01, color="k", ls=":", lw=1)
    ax0.set_xlabel("position error after one day [m]")
    ax0.set_title("J2, at the defaults (labels: speed vs DOP853 rtol 1e-12)", fontsize=9)
    for i, k in enumerate(keys):
        ax0.text(max(tab[k][0], 1e-6), i, f" {base / tab[k][1]:.2f}x", va="center", fontsize=7)
    ax0.tick_params(axis="y", labelsize=7)
    sweep = result.data["sweep"]
    styles = {"cvodes": ("o-", "C0"), "scipy": ("s-", "C1"), "rk4_vm": ("v--", "C3"), "rk4_compiled": ("^-", "C2")}
    for meth, (mk, col) in styles.items():
        pts = sorted((w, e, s_) for m_, s_, e, w in sweep if m_ == meth)
        if not pts:
            continue
        ax1.loglog([p[0] for p in pts], [p[1] for p in pts], mk, color=col, label=meth)
        for w, e, s_ in pts:
            ax1.annotate(f"{s_:g}", (w, e), fontsize=6, xytext=(2, 2), textcoords="offset points")
    ax1.axhline(1.0, color="k", ls=":", lw=1)
    ax1.set_xlabel("wall time for one day [s]")
    ax1.set_ylabel("max position error over the day [m]")
    ax1.set_title("work-precision (labels: rtol or RK4 step [s])", fontsize=9)
    ax1.legend(fontsize=8)
    ch = result.data["chosen"]
    names = [k for k in ("scipy", "cvodes", "rk4_vm", "rk4_compiled") if k in ch]
    walls = [ch[k][2] for k in names]
    ax2.bar(names, walls, color=["#999", "#69c", "#c96", "#2a6"][: len(names)])
    ax2.set_yscale("log")
    ax2.set_ylabel("wall time for one day [s]")
    ax2.set_title("cheapest setting with error <= 1 m")
    for i, v in enumerate(walls):
        ax2.text(i, v, f"{v:.3g}", ha="center", va="bottom", fontsize=8)
    fig.tight_layout()
    path = Path(out_dir) / "bench_orbit.png"
    save_figure(fig, path)
    plt.close(fig)
    return [path]
