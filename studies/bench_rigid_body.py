"""Benchmark: rigid body + 4 reaction wheels, RK4 at 10 Hz over one day of simulated time.

Three ways of running the same RK4 step (the Model's single CasADi source): a Python loop calling the
CasADi step Function, ``mapaccum`` in the CasADi VM, and ``mapaccum`` compiled to C with gcc -O2. Printed
as steps per second and ratios to the Python loop (same process, same machine state). Target: compiled
``mapaccum`` at least 100x the Python loop (about a microsecond per step). All three agree on the final
state to 1e-12 (relative).

Long runs: ``integrate(method="rk4", compiled=True, decimate=...)`` streams ``stream_steps`` steps in
chunks with decimated storage, in a child process whose wall time and peak resident memory are measured
(``resource.getrusage(RUSAGE_CHILDREN)``). Claim: 1e7 steps in under a minute and under 1 GB.
Reference: Canuto et al. (2018), Sec 7.2 and 7.7 (the model).
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..sim.integrate import rk4_map
from ..sim.plots import save as save_figure
from ..symbolic.codegen import compile_function, max_relative_difference
from ..symbolic.rigid_body import rigid_body_model
from .benchutil import record_load, timed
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
    repeats : int
        Timed repeats of each way (after one untimed warm-up call); the best is reported.
    stream_steps : int
        Steps of the streamed ``integrate`` run (child process).
    stream_decimate : int
        Stored sample every this many steps in that run.
    """

    dt: float = 0.1
    duration: float = 86400.0
    python_steps: int = 20_000
    chunk: int = 20_000
    repeats: int = 3
    stream_steps: int = 10_000_000
    stream_decimate: int = 1000

    @classmethod
    def quick(cls) -> Config:
        """CI variant: 2 h of simulated time, 4000 Python steps, 1e6 streamed steps."""
        return cls(duration=7200.0, python_steps=4000, chunk=8000, stream_steps=1_000_000, repeats=2)


_STREAM = """
import json, sys, time
import numpy as np
from emcraft.sim import integrate
from emcraft.symbolic.rigid_body import rigid_body_model
n, dec, dt, x0, u = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), json.loads(sys.argv[4]), json.loads(sys.argv[5])
m = rigid_body_model(np.diag([100.0, 200.0, 300.0]), n_wheels=4)
integrate(m, np.arange(1001) * dt, x0, u=u, method="rk4", compiled=True)  # compile (cached by content)
t0 = time.perf_counter()
tr = integrate(m, np.arange(n + 1) * dt, x0, u=u, method="rk4", compiled=True, decimate=dec)
print(json.dumps({"wall": time.perf_counter() - t0, "samples": int(tr.t.size), "x_end": list(tr.x[-1])}))
"""


def _stream(cfg, x0, u):
    """The streamed run in a child process (same interpreter and environment): its wall time and peak RSS
    (the parent's memory excluded)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out = subprocess.run(
        [sys.executable, "-c", _STREAM, str(cfg.stream_steps), str(cfg.stream_decimate), str(cfg.dt),
         json.dumps(list(map(float, x0))), json.dumps(list(map(float, u)))],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return json.loads(out.stdout.strip().splitlines()[-1]), max(peak_kb, before) / 1024.0


def run(cfg: Config) -> StudyResult:
    """Time the three ways and compare their states; then the streamed long run."""
    load = StudyResult()
    record_load(load, "start")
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
    def py_loop():
        x = ca.DM(x0)
        for i in range(cfg.python_steps):
            x = step(i * cfg.dt, x, u, w, pv)
        return np.asarray(x).ravel()

    # timed (warm-up call first, best of cfg.repeats): the loop, or the chunk calls (time grid, call, last
    # column); not timed: building and compiling the roll
    tm_py, x_py = timed(py_loop, cfg.repeats, per=cfg.python_steps)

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
        for k in range(n_chunks):
            tt = ca.DM(((k * cfg.chunk + np.arange(cfg.chunk)) * cfg.dt)[None, :])
            X = fun(xk, tt, U, W, P)
            xk = X[:, -1]
        return np.asarray(xk).ravel()

    vm_chunks = max(1, min(n_chunks, 4))
    tm_vm, x_vm = timed(lambda: roll(acc, vm_chunks), cfg.repeats, per=vm_chunks * cfg.chunk)
    tm_c, x_c = timed(lambda: roll(comp, n_chunks), cfg.repeats, per=n_chunks * cfg.chunk)
    t_py, t_vm, t_c = tm_py.best, tm_vm.best, tm_c.best
    x_c_short = roll(comp, vm_chunks)
    # agreement: python loop vs compiled over python_steps, VM vs compiled over the VM span
    X_short = np.asarray(comp(x0, ca.DM((np.arange(cfg.chunk) * cfg.dt)[None, :]), U, W, P))
    x_c_py = X_short[:, cfg.python_steps - 1] if cfg.python_steps <= cfg.chunk else x_py
    agree = max(max_relative_difference(x_py, x_c_py, 1e-12), max_relative_difference(x_vm, x_c_short, 1e-12))

    res = StudyResult()
    res.metrics.update(load.metrics)
    res.add("python_loop_us_per_step", t_py * 1e6, "us", f"Function.__call__ per step, {tm_py.note}")
    res.add("mapaccum_vm_us_per_step", t_vm * 1e6, "us", f"{vm_chunks} chunks of {cfg.chunk}, {tm_vm.note}")
    res.add("mapaccum_compiled_us_per_step", t_c * 1e6, "us", f"{n_chunks} chunks of {cfg.chunk}, {tm_c.note}")
    res.add("ratio_vm_vs_python", t_py / t_vm, "-")
    res.add("ratio_compiled_vs_python", t_py / t_c, "-")
    res.add("ratio_compiled_vs_vm", t_vm / t_c, "-")
    res.add("compiled_steps_per_s", 1.0 / t_c, "1/s")
    res.add("simulated_steps", float(n_total), "-")
    res.add("agreement_rel", agree, "-", "max relative difference of the states between the ways")
    st, peak_mb = _stream(cfg, x0, u)
    res.add("stream_steps", float(cfg.stream_steps), "-", f"integrate(rk4, compiled, decimate={cfg.stream_decimate})")
    res.add("stream_wall_s", st["wall"], "s", "child process, after compilation")
    res.add("stream_us_per_step", st["wall"] / cfg.stream_steps * 1e6, "us")
    res.add("stream_peak_rss_mb", peak_mb, "MB", "peak resident memory of the child process (interpreter included)")
    res.add("stream_samples", float(st["samples"]), "-")
    res.data.update(times=[t_py, t_vm, t_c])
    print(
        f"bench-rigid-body: {cfg.stream_steps:.0e} streamed RK4 steps in {st['wall']:.2f} s, peak RSS {peak_mb:.0f} MB; "
        f"compiled mapaccum {res['ratio_compiled_vs_python']:.0f}x the Python loop"
    )
    record_load(res, "end")
    return res


def check(result: StudyResult) -> list:
    """Target of the benchmark and agreement of the three ways."""
    return [
        claim("compiled mapaccum vs Python loop", result["ratio_compiled_vs_python"], ">=", 100.0, "x"),
        claim("states agree between the three ways", result["agreement_rel"], "<=", 1e-12, "-"),
        claim("streamed run peak memory", result["stream_peak_rss_mb"], "<=", 1024.0, "MB"),
        claim(
            "streamed run time scaled to 1e7 steps",
            result["stream_us_per_step"] * 10.0,
            "<=",
            60.0,
            "s",
            "wall time per step x 1e7 (the full run streams 1e7 steps)",
        ),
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
