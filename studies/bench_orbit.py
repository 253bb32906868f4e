"""Benchmark: one day of J2..J6 + drag propagation of a GOCE-like 255 km orbit, four integrators.

The same Model (``orbit_model(6, drag=True)``: zonal harmonics J2..J6, cannonball drag in the co-rotating
exponential atmosphere of Vallado's table, Cd 2.2, A 1.1 m^2, m 1050 kg) goes through
``emcraft.sim.integrate`` with

- ``"cvodes"`` (SUNDIALS, variable step, on a 60 s output grid) at several tolerances,
- ``"rk4"`` fixed step (``substeps`` RK4 steps per 60 s grid interval, rolled with ``mapaccum``), in the
  CasADi VM and compiled to C with gcc (``compiled=True``), at several step sizes,
- ``"scipy"`` ``solve_ivp`` DOP853 at several tolerances.

Each run's position error is measured over the day against the tightest cvodes run (rtol 1e-13); the
cheapest configuration of each method that keeps the error below 1 m is timed (best of ``repeats``), and
the speed is printed as ratios against solve_ivp measured in the same process. Claim: the compiled
fixed-step path is at least 10x faster than solve_ivp (DOP853) at equal position error (1 m after a day).
Measured (full run, shared 2-core machine): DOP853 rtol 3e-9 reaches 0.52 m in 0.89 s (292 steps), RK4 with
a 10 s step 0.55 m in 0.020 s compiled (0.44 M steps/s, 46x) and 0.076 s in the VM (12x); cvodes (BDF, the
default of ``integrate``) needs rtol 2e-13 for 0.34 m and is as slow as DOP853. The reference's own error
is ~0.1 m (DOP853 at rtol 1e-13 against it).
Canuto et al. (2018) Ch 3-5 (the model); Hairer, Norsett, Wanner (1993) (RK4, DOP853).
"""

from __future__ import annotations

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
CLAIM = "compiled fixed-step RK4 >= 10x faster than solve_ivp DOP853 at equal position error (1 m after one day, J2..J6 + drag, 255 km)"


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
        Relative tolerances tried (absolute tolerance 1e-6 (scipy) and 1e-7 (cvodes) in m and m/s).
    ref_rtol : float
        Tolerance of the cvodes reference run.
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
    cvodes_rtols: tuple = (1e-11, 1e-12, 2e-13)
    ref_rtol: float = 1e-13
    target_error: float = 1.0
    repeats: int = 3

    @classmethod
    def quick(cls) -> Config:
        """CI variant: the same day, shorter sweeps, one repetition."""
        return cls(rk4_steps=(6.0, 10.0), scipy_rtols=(1e-8, 1e-9), cvodes_rtols=(2e-13,), repeats=1)


def _cvodes_steps(model, tg, x0, rtol):
    s = model.symbolic()
    dae = {
        "x": s["x"],
        "t": s["t"],
        "p": s["p"],
        "ode": ca.substitute(s["rhs"], ca.vertcat(s["u"], s["w"]), ca.DM.zeros(model.nu + model.nw)),
    }
    I = ca.integrator(
        "cv_count", "cvodes", dae, float(tg[0]), list(tg[1:]), {"abstol": 1e-6, "reltol": rtol, "max_num_steps": 10**6}
    )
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
    """Run the sweeps, find the cheapest configuration of each method within the target error, time it."""
    m = orbit_model(6, drag=True)
    a = R_EARTH + cfg.alt
    r0, v0 = rv_from_elements(a, 0.001, sun_synchronous_inclination(a), 0.3, np.pi / 2, 0.0)
    x0 = np.r_[r0, v0]
    tg = np.arange(0.0, cfg.duration + 0.5 * cfg.grid_dt, cfg.grid_dt)

    t_ref, ref = best_time(lambda: integrate(m, tg, x0, rtol=cfg.ref_rtol, atol=1e-7), 1)

    def err(tr):
        return float(np.max(np.linalg.norm(tr.x[:, :3] - ref.x[:, :3], axis=1)))

    rows = []  # (method, setting, error, wall, steps)
    for rt in cfg.cvodes_rtols:
        w, tr = best_time(lambda rt=rt: integrate(m, tg, x0, rtol=rt, atol=1e-7), 1)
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

    res = StudyResult()
    res.add("reference_wall_s", t_ref, "s", f"cvodes rtol {cfg.ref_rtol:g}")
    res.add("compile_s", t_compile, "s", "gcc time of the largest compiled RK4 roll (not in the timings)")
    res.add("n_grid", int(tg.size), "-", "output grid points")
    # independent check of the reference: DOP853 at rtol 1e-13 (a different method family)
    res.add(
        "reference_check_m",
        err(integrate(m, tg, x0, method="scipy", rtol=1e-13, atol=1e-8)),
        "m",
        "DOP853 rtol 1e-13 vs the cvodes reference: the reference's own error scale",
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
            "reference accuracy (DOP853 1e-13 vs cvodes 1e-13)",
            result["reference_check_m"],
            "<=",
            0.2,
            "m",
            "the reference is good to a fifth of the 1 m target",
        ),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Position error vs setting for each method, and the wall times of the chosen configurations."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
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
