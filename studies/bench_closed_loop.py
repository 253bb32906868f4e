"""Benchmark of the closed-loop engine: stepped vs fused (CasADi VM) vs fused compiled, and campaign scaling.

Scenario (:mod:`emcraft.studies.wheel_pointing`): rigid body (150/200/250 kg m^2) + 4 reaction wheels on a pyramid
with saturated, quantised, lagged motors + constant and orbital-harmonic disturbance torque + star
tracker (5 urad per quaternion component) at 10 Hz + star-tracker-only predictor (3 states per axis) +
PD law with disturbance rejection, one-step computational delay, over one day (864 000 ticks).

Claim (full run): the fused mode compiled to C runs a 10 Hz tick in about 1 us, at least 100x the
stepped Python loop (ratio measured in the same process); a 16-run one-day campaign on 2 local workers
runs at least 1.8x faster than on 1 worker (run phase, workers warmed up); the campaign's memory stays
bounded (logs decimated to 10 s inside the fused roll; peak worker RSS and store size per run reported,
and extrapolated to a 100-run campaign). The machine is shared: the load average is reported with the
numbers, and the quick variant only checks ratios measured in one process (its absolute time per tick and
its scaling number are reported, not claimed).
"""

from __future__ import annotations

import os
import resource
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sim.montecarlo import CampaignStore, LoopRunner, Normal, UncertaintyClass, run_campaign
from .framework import StudyResult, best_time, claim
from .wheel_pointing import LoopDesign, attitude_loop, initial_state, pointing_error

NAME = "bench-closed-loop"
CHAPTER = 0
CLAIM = "fused compiled closed loop ~1 us per 10 Hz tick, >= 100x stepped; 2 workers >= 1.8x one worker"

X0 = initial_state([2e-3, -1e-3, 1.5e-3], [1e-4, -5e-5, 5e-5])


@dataclass(frozen=True)
class Config:
    """Benchmark sizes (durations in seconds of simulated time)."""

    duration: float = 86400.0
    stepped_steps: int = 3000
    vm_duration: float = 21600.0
    repeats: int = 3
    campaign_runs: int = 16
    campaign_duration: float = 86400.0
    log_every: int = 100
    scaling_target: float = 1.8
    claim_scaling: bool = True

    @classmethod
    def quick(cls) -> Config:
        """CI variant: 1 h, 4 runs of 10 min; absolute times and the scaling ratio are reported only."""
        return cls(
            duration=3600.0,
            stepped_steps=600,
            vm_duration=3600.0,
            repeats=2,
            campaign_runs=4,
            campaign_duration=600.0,
            claim_scaling=False,
        )


def _metrics(ds) -> dict:
    e = pointing_error(ds)
    t = ds["time"].values
    tail = e[t >= t[-1] / 2]
    return {"pointing_rms": float(np.sqrt(np.mean(tail**2))), "pointing_max": float(tail.max())}


def run(cfg: Config) -> StudyResult:
    """Measure the three modes and the campaign scaling."""
    res = StudyResult()
    load0 = os.getloadavg()
    loop = attitude_loop(LoopDesign())
    T = loop.T
    kw = dict(x0=X0, seed=1, log_every=cfg.log_every)
    n_day = int(round(cfg.duration / T))
    n_vm = int(round(cfg.vm_duration / T))
    # warm up: build the tick, generate and compile the chunk functions (cached on disk)
    loop.prepare(n_day, log_every=cfg.log_every, compiled=True)
    loop.prepare(n_vm, log_every=cfg.log_every, compiled=False)
    n_st = cfg.stepped_steps - cfg.stepped_steps % cfg.log_every
    t_st = best_time(lambda: loop.simulate(n_steps=n_st, mode="stepped", **kw), 1)[0] / n_st
    t_vm = best_time(lambda: loop.simulate(n_steps=n_vm, mode="fused", **kw), cfg.repeats)[0] / n_vm
    ds_c = None

    def compiled_run():
        nonlocal ds_c
        ds_c = loop.simulate(n_steps=n_day, mode="fused", compiled=True, **kw)

    t_cc = best_time(compiled_run, cfg.repeats)[0] / n_day
    # equal numbers: the first stepped ticks against the compiled run
    ds_s = loop.simulate(n_steps=n_st, mode="stepped", **kw)
    dev = float(np.max(np.abs(ds_s["x"].values - ds_c["x"].values[: ds_s.sizes["time"]])))
    res.add("us_per_step_stepped", t_st * 1e6, "us", f"stepped Python loop ({n_st} ticks)")
    res.add("us_per_step_fused_vm", t_vm * 1e6, "us", f"fused, CasADi VM ({n_vm} ticks, best of {cfg.repeats})")
    res.add("us_per_step_fused_compiled", t_cc * 1e6, "us", f"fused, gcc -O2 ({n_day} ticks, best of {cfg.repeats})")
    res.add("steps_per_s_stepped", 1 / t_st, "1/s")
    res.add("steps_per_s_fused_vm", 1 / t_vm, "1/s")
    res.add("steps_per_s_fused_compiled", 1 / t_cc, "1/s")
    res.add("ratio_vm_vs_stepped", t_st / t_vm, "-")
    res.add("ratio_compiled_vs_stepped", t_st / t_cc, "-")
    res.add("ratio_compiled_vs_vm", t_vm / t_cc, "-")
    res.add("stepped_vs_compiled_max_state_diff", dev, "-", "max |x_stepped - x_compiled| over the stepped window")
    e = pointing_error(ds_c)
    res.add("pointing_rms_day", float(np.sqrt(np.mean(e[ds_c["time"].values > 1000] ** 2))), "rad")
    # campaign scaling
    unc = UncertaintyClass({"p.J_B_xx": Normal(100.0, 3.0), "p.J_B_yy": Normal(200.0, 6.0)})
    runner = LoopRunner(
        loop,
        cfg.campaign_duration,
        simulate_kwargs={"x0": X0, "mode": "fused", "compiled": True, "log_every": cfg.log_every},
    )
    tmp = Path(tempfile.mkdtemp(prefix="bench_cl_"))
    rates, store_bytes, cpu_per_run, rss = {}, 0, {}, 0.0
    try:
        for w in (1, 2):
            s = run_campaign(
                tmp / f"w{w}.zarr", runner, unc, cfg.campaign_runs, seed=3, metrics=_metrics, workers=w, progress=False,
                name=NAME,
            )  # fmt: skip
            phase = s.wall_time_s - s.startup_time_s
            rates[w] = s.n_computed / phase
            res.add(f"campaign_{w}w_run_phase_s", phase, "s", f"{cfg.campaign_runs} runs after warm-up")
            res.add(f"campaign_{w}w_startup_s", s.startup_time_s, "s", "pool up, run function loaded and compiled")
            res.add(f"campaign_{w}w_failed", s.n_failed, "runs")
            res.add(f"campaign_{w}w_cpu_utilisation", s.cpu_time_s / (phase * w), "-",
                    "worker CPU time / (run phase x workers): below 1 when the shared cores are busy")  # fmt: skip
            store_bytes = sum(f.stat().st_size for f in (tmp / f"w{w}.zarr").rglob("*") if f.is_file())
            cpu_per_run[w] = s.cpu_time_s / max(s.n_computed, 1)
            rss = max([rss] + [r["worker_peak_rss_MiB"] for r in CampaignStore(tmp / f"w{w}.zarr").records()])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    res.add("scaling_2w_vs_1w", rates[2] / rates[1], "-", "campaign runs/s with 2 workers over 1 worker")
    res.add("cpu_per_run_1w_over_2w", cpu_per_run[1] / cpu_per_run[2], "-",
            "CPU seconds per run, 1 worker over 2 workers: 1 means no per-run overhead from parallelism")  # fmt: skip
    rss_children = rss
    rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    per_run = store_bytes / cfg.campaign_runs / 2**20
    day_factor = 86400.0 / cfg.campaign_duration
    res.add("peak_rss_worker_MiB", rss_children, "MiB", "largest worker peak RSS (ru_maxrss in the workers)")
    res.add("peak_rss_main_MiB", rss_self, "MiB")
    res.add("store_MiB_per_run", per_run, "MiB", f"{cfg.campaign_duration:g} s runs, log every {cfg.log_every} ticks")
    res.add("store_GiB_100_runs_one_day", per_run * day_factor * 100 / 1024, "GiB", "extrapolated")
    res.add("load_average_1min_start", load0[0], "-", "os.getloadavg() before the benchmark (2 cores shared)")
    res.add("load_average_1min_end", os.getloadavg()[0], "-")
    res.data["times"] = {"stepped": t_st, "vm": t_vm, "compiled": t_cc}
    res.data["rates"] = rates
    res.data["claim_scaling"] = cfg.claim_scaling
    res.data["scaling_target"] = cfg.scaling_target
    return res


def check(result: StudyResult) -> list:
    """Ratios against their targets."""
    out = [
        claim("fused compiled vs stepped", result["ratio_compiled_vs_stepped"], ">=", 100.0, "x", "issue 7 target"),
        claim("fused VM faster than stepped", result["ratio_vm_vs_stepped"], ">=", 10.0, "x"),
        claim(
            "stepped and compiled give the same states", result["stepped_vs_compiled_max_state_diff"], "<=", 1e-9, "-"
        ),
        claim("worker peak memory", result["peak_rss_worker_MiB"], "<=", 2048.0, "MiB", "bounded by decimated logs"),
        claim("worker peak memory measured", result["peak_rss_worker_MiB"], ">", 0.0, "MiB"),
        claim("100-run one-day store", result["store_GiB_100_runs_one_day"], "<=", 4.0, "GiB"),
    ]
    if result.data.get("claim_scaling", True):  # wall-clock claims: full run only (not in CI tests)
        out.append(
            claim(
                "fused compiled time per 10 Hz tick",
                result["us_per_step_fused_compiled"],
                "<=",
                3.0,
                "us",
                "target about 1 us; 3 us allows the shared machine's load",
            )
        )
        out.append(
            claim(
                "campaign scaling 2 workers vs 1",
                result["scaling_2w_vs_1w"],
                ">=",
                result.data["scaling_target"],
                "x",
                f"load average {result['load_average_1min_start']:.1f} at start on 2 cores",
            )  # fmt: skip
        )
    return out


def plot(result: StudyResult, out_dir) -> list:
    """Bar chart of time per tick in the three modes (log scale)."""
    import matplotlib.pyplot as plt

    from ..sim.plots import book_style, save

    with book_style():
        fig, ax = plt.subplots(figsize=(5.0, 3.2))
        t = result.data["times"]
        names = ["stepped", "fused VM", "fused compiled"]
        vals = [t["stepped"] * 1e6, t["vm"] * 1e6, t["compiled"] * 1e6]
        bars = ax.bar(names, vals, color=["C3", "C1", "C0"])
        ax.set_yscale("log")
        ax.set_ylabel("time per 10 Hz tick [us]")
        for b, v in zip(bars, vals):
            ax.text(b.get_x() + b.get_width() / 2, v * 1.1, f"{v:.3g} us", ha="center", fontsize=8)
        r = result.data["rates"]
        ax.set_title(f"closed attitude loop, 1 day at 10 Hz; campaign scaling 2w/1w = {r[2] / r[1]:.2f}", fontsize=9)
        return [save(fig, Path(out_dir) / "bench_closed_loop.png")]
