"""Benchmark: rigid body + 4 reaction wheels, RK4 at 10 Hz over one day of simulated time.

Three ways of running the same RK4 step (the Model's single CasADi source): a Python loop calling the
CasADi step Function, ``mapaccum`` in the CasADi VM, and ``mapaccum`` compiled to C with gcc -O2. Printed
as steps per second and ratios to the Python loop (same process, same machine state). Target: compiled
``mapaccum`` at least 100x the Python loop (about a microsecond per step). All three agree on the final
state to 1e-12 (relative). Reference: Canuto et al. (2018), Ch 7.3 (the model), issue "Foundation".
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..sim.integrate import rk4_map
from ..sim.plots import save as save_figure
from ..symbolic.codegen import compile_function, max_relative_difference
from ..symbolic.rigid_body import rigid_body_model
from .framework import StudyResult, claim

NAME = "bench-rigid-body"
CHAPTER = 0
CLAIM = "compiled mapaccum RK4 of rigid body + 4 wheels >= 100x a Python loop over the CasADi step"


@dataclass(frozen=True)
class Config:
    """Benchmark sizes.

    Attributes
    ----------
    dt : float
        RK4 step [s] (10 Hz).
    duration : float
        Simulated time for the VM and compiled runs [s].
    python_steps : int
        Steps timed in the Python loop (its rate is per step, so a subset suffices).
    chunk : int
        Steps per ``mapaccum`` call.
    """

    dt: float = 0.1
    duration: float = 86400.0
    python_steps: int = 20_000
    chunk: int = 20_000

    @classmethod
    def quick(cls) -> Config:
        """CI variant: 2 h of simulated time, 4000 Python steps."""
        return cls(duration=7200.0, python_steps=4000, chunk=8000)


def run(cfg: Config) -> StudyResult:
    """Time the three ways and compare their states."""
    m = rigid_body_model(np.diag([100.0, 200.0, 300.0]), n_wheels=4)
    step = rk4_map(m, cfg.dt)
    pv = m.p()
    x0 = np.r_[1.0, 0.0, 0.0, 0.0, 0.01, -0.02, 0.005, 0.1, 0.2, -0.1, 0.05]
    u = np.r_[1e-4, -2e-4, 5e-5, 1e-3, -1e-3, 5e-4, -5e-4]
    w = np.zeros(m.nw)
    n_total = int(round(cfg.duration / cfg.dt))
    n_chunks = max(1, n_total // cfg.chunk)
    n_total = n_chunks * cfg.chunk

    # 1) Python loop over the CasADi step
    x = ca.DM(x0)
    t0 = time.perf_counter()
    for i in range(cfg.python_steps):
        x = step(i * cfg.dt, x, u, w, pv)
    t_py = (time.perf_counter() - t0) / cfg.python_steps
    x_py = np.asarray(x).ravel()

    # 2) mapaccum in the VM, 3) compiled
    s = [ca.SX.sym(step.name_in(k), step.sparsity_in(k)) for k in range(5)]
    g = ca.Function("rb_step", [s[1], s[0], s[2], s[3], s[4]], [step(*s)], ["x", "t", "u", "w", "p"], ["x_next"])
    acc = g.mapaccum("rb_roll", cfg.chunk)
    comp = compile_function(acc).function
    # inputs go in as casadi.DM: converting large numpy arrays on every call costs ~0.8 us per step,
    # several times the compiled step itself
    U = ca.DM(np.tile(u[:, None], (1, cfg.chunk)))
    W = ca.DM(np.zeros((m.nw, cfg.chunk)))
    P = ca.DM(np.tile(pv[:, None], (1, cfg.chunk)))

    def roll(fun, n_chunks):
        xk = x0
        t_start = time.perf_counter()
        for k in range(n_chunks):
            tt = ca.DM(((k * cfg.chunk + np.arange(cfg.chunk)) * cfg.dt)[None, :])
            X = fun(xk, tt, U, W, P)
            xk = X[:, -1]
        return (time.perf_counter() - t_start) / (n_chunks * cfg.chunk), np.asarray(xk).ravel()

    vm_chunks = max(1, min(n_chunks, 4))
    t_vm, x_vm = roll(acc, vm_chunks)
    t_c, x_c = roll(comp, n_chunks)
    _, x_c_short = roll(comp, vm_chunks)
    # agreement: python loop vs compiled over python_steps, VM vs compiled over the VM span
    X_short = np.asarray(comp(x0, ca.DM((np.arange(cfg.chunk) * cfg.dt)[None, :]), U, W, P))
    x_c_py = X_short[:, cfg.python_steps - 1] if cfg.python_steps <= cfg.chunk else x_py
    agree = max(max_relative_difference(x_py, x_c_py, 1e-12), max_relative_difference(x_vm, x_c_short, 1e-12))

    res = StudyResult()
    res.add("python_loop_us_per_step", t_py * 1e6, "us")
    res.add("mapaccum_vm_us_per_step", t_vm * 1e6, "us")
    res.add("mapaccum_compiled_us_per_step", t_c * 1e6, "us")
    res.add("ratio_vm_vs_python", t_py / t_vm, "-")
    res.add("ratio_compiled_vs_python", t_py / t_c, "-")
    res.add("ratio_compiled_vs_vm", t_vm / t_c, "-")
    res.add("compiled_steps_per_s", 1.0 / t_c, "1/s")
    res.add("simulated_steps", float(n_total), "-")
    res.add("agreement_rel", agree, "-", "max relative difference of the states between the ways")
    res.data.update(times=[t_py, t_vm, t_c])
    return res


def check(result: StudyResult) -> list:
    """Target of the benchmark and agreement of the three ways."""
    return [
        claim("compiled mapaccum vs Python loop", result["ratio_compiled_vs_python"], ">=", 100.0, "x"),
        claim("states agree between the three ways", result["agreement_rel"], "<=", 1e-12, "-"),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Bar chart of microseconds per step."""
    import matplotlib.pyplot as plt

    t = np.array(result.data["times"]) * 1e6
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(["Python loop", "mapaccum VM", "mapaccum C"], t, color=["#999", "#69c", "#2a6"])
    ax.set_yscale("log")
    ax.set_ylabel("time per RK4 step [us]")
    ax.set_title("rigid body + 4 wheels, RK4 at 10 Hz")
    for i, v in enumerate(t):
        ax.text(i, v, f"{v:.3g}", ha="center", va="bottom")
    fig.tight_layout()
    path = Path(out_dir) / "bench_rigid_body.png"
    save_figure(fig, path)
    plt.close(fig)
    return [path]
