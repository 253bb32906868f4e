"""Monte Carlo campaign of the closed attitude loop over its uncertainty class (Canuto et al. 2018, Ch 7, 14).

Loop (:mod:`emcraft.studies.wheel_pointing`): rigid body with 4 reaction wheels (saturated at 0.2 N m, quantised,
lagged), constant + orbital-harmonic + white disturbance torque, star tracker at 10 Hz (5 urad per
quaternion component), star-tracker-only predictor with disturbance state and PD law with disturbance
rejection designed on the nominal inertia diag(150, 200, 250) kg m^2, one-step delay.

Uncertainty class: principal inertia moments Normal(nominal, 3 %) and products of inertia
Normal(0, 2 kg m^2) in the truth (the controller keeps the nominal design); initial attitude error a
rotation about a uniformly random axis by Uniform(0, 0.2 deg); initial rate Normal(0, 5e-5 rad/s) per
axis; star-tracker and torque noise seeds per run. 100 runs over 3 h (quick: 8 runs over 30 min).

Claim: after the 600 s transient the pointing error (angle of the truth attitude from the reference)
stays below 10 urad in at least 95 % of the runs (the pass rate of the pointing claim), with no failed
run; the 95th percentile of the per-run RMS error is below 4 urad; the attitude-error ASD of the worst
run stays below the (proposal) mask 2e-5 rad/sqrt(Hz) on 2-500 mHz.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sim.montecarlo import CampaignStore, Custom, LoopRunner, Normal, UncertaintyClass, run_campaign
from ..sim.spectra import Mask, check_mask
from .framework import StudyResult, campaign_store, claim, progress_enabled
from .wheel_pointing import LoopDesign, attitude_loop, initial_state, pointing_error

NAME = "ch07-montecarlo"
CHAPTER = 7
CLAIM = "pointing error < 10 urad after 600 s in >= 95 % of 100 Monte Carlo runs over the uncertainty class"


@dataclass(frozen=True)
class Config:
    """Campaign size and requirement.

    Attributes
    ----------
    n_runs : int
        Monte Carlo runs.
    duration : float
        Simulated time per run [s].
    settle : float
        Transient excluded from the pointing figures [s].
    requirement : float
        Pointing-error bound after the transient [rad].
    pass_rate : float
        Claimed fraction of runs meeting the requirement [-].
    rms_p95_bound : float
        Bound on the 95th percentile of the per-run RMS pointing error [rad].
    asd_mask : float
        Attitude-error ASD mask of the worst run on 2-500 mHz [rad/sqrt(Hz)].
    seed : int
        Campaign seed (run ``k`` depends only on ``(seed, k)``).
    workers : int
        Local process pool size (0: in this process).
    scheduler : str
        Dask scheduler address.
    store : str
        Campaign store folder.
    log_every : int
        Ticks between logged samples.

    ``store`` keeps the campaign (and lets an interrupted one resume); empty: ``OUT/campaign.zarr`` in the
    output folder of ``emcraft run`` (so the same command resumes it), a temporary folder when ``run`` is
    called directly.
    ``scheduler``: a Dask scheduler address (empty: the ``EMCRAFT_SCHEDULER`` environment variable, else
    a local pool of ``workers`` processes).
    """

    n_runs: int = 100
    duration: float = 10800.0
    settle: float = 600.0
    requirement: float = 10e-6
    pass_rate: float = 0.95
    rms_p95_bound: float = 4e-6
    asd_mask: float = 2e-5
    seed: int = 2018
    workers: int = 2
    scheduler: str = ""
    store: str = ""
    log_every: int = 10

    @classmethod
    def quick(cls) -> Config:
        """8 runs over 30 min."""
        return cls(n_runs=8, duration=1800.0)


def _mask(cfg: Config):
    return Mask((2e-3, 0.5), (cfg.asd_mask, cfg.asd_mask), unit="rad/sqrt(Hz)", name="ASD mask (proposal)")


def _random_attitude(rng) -> np.ndarray:
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    return axis * np.deg2rad(0.2) * rng.random()


def uncertainty() -> UncertaintyClass:
    """The uncertainty class of the module docstring (Canuto et al. 2018, Sec 14.1).

    Returns
    -------
    UncertaintyClass
        Variables ``J_B_diag`` (3,) and ``J_B_products`` (3,) [kg m^2], ``theta0`` (3,) [rad], ``omega0``
        (3,) [rad/s].
    """
    J = LoopDesign().J_B
    return UncertaintyClass(
        {
            "J_B_diag": Normal(list(J), [0.03 * j for j in J]),
            "J_B_products": Normal([0.0, 0.0, 0.0], [2.0, 2.0, 2.0]),
            "theta0": Custom(_random_attitude, "rotation vector: uniform axis, angle Uniform(0, 0.2 deg)"),
            "omega0": Normal([0.0, 0.0, 0.0], [5e-5, 5e-5, 5e-5]),
        }
    )


def to_kwargs(sample: dict) -> dict:
    """Sample -> ``ClosedLoop.simulate`` keyword arguments (truth inertia, initial state).

    Parameters
    ----------
    sample : dict
        A draw of :func:`uncertainty`.

    Returns
    -------
    dict
        ``{"x0": {...}, "p": {"J_B_xx": ..., ...}}`` in SI units.
    """
    Jd, Jp = sample["J_B_diag"], sample["J_B_products"]
    p = {"J_B_xx": Jd[0], "J_B_yy": Jd[1], "J_B_zz": Jd[2], "J_B_xy": Jp[0], "J_B_xz": Jp[1], "J_B_yz": Jp[2]}
    return {"x0": initial_state(sample["theta0"], sample["omega0"]), "p": {k: float(v) for k, v in p.items()}}


class Metrics:
    """Per-run figures of merit after the transient (picklable).

    Parameters
    ----------
    settle : float
        Transient excluded from the figures [s].

    Returns
    -------
    Calling it on a run dataset returns ``pointing_max``, ``pointing_rms`` [rad] and
    ``wheel_momentum_max`` [N m s] (Canuto et al. 2018, Ch 12, pointing requirements).
    """

    def __init__(self, settle: float):
        self.settle = settle

    def __call__(self, ds) -> dict:
        e = pointing_error(ds)
        t = ds["time"].values
        tail = e[t >= self.settle]
        hw = ds["x"].sel(x_channel=[f"h_w_{k}" for k in range(1, 5)]).values
        return {
            "pointing_max": float(tail.max()),
            "pointing_rms": float(np.sqrt(np.mean(tail**2))),
            "wheel_momentum_max": float(np.abs(hw).max()),
        }


def campaign_name(cfg: Config) -> str:
    """Name stored with the campaign.

    Parameters
    ----------
    cfg : Config

    Returns
    -------
    str
        Includes what the runs depend on besides the seed and the uncertainty class, so a store of a run
        with another duration or logging is refused, not mixed.
    """
    return f"{NAME} duration={cfg.duration:g}s log_every={cfg.log_every}"


def run(cfg: Config) -> StudyResult:
    """Run the campaign and summarise it."""
    res = StudyResult()
    loop = attitude_loop(LoopDesign())
    runner = LoopRunner(
        loop,
        cfg.duration,
        to_kwargs=to_kwargs,
        simulate_kwargs={"mode": "fused", "compiled": True, "log_every": cfg.log_every},
    )
    store, tmp = campaign_store(cfg.store)
    try:
        s = run_campaign(
            store,
            runner,
            uncertainty(),
            cfg.n_runs,
            seed=cfg.seed,
            metrics=Metrics(cfg.settle),
            metric_units={"pointing_max": "rad", "pointing_rms": "rad", "wheel_momentum_max": "N m s"},
            name=campaign_name(cfg),
            workers=cfg.workers,
            scheduler=cfg.scheduler or os.environ.get("EMCRAFT_SCHEDULER") or None,
            progress=progress_enabled(),
        )
        st = CampaignStore(store)
        m = st.metrics()
        ok = m["status"].values == "ok"
        stack = st.stack("x", ["q_BN_1", "q_BN_2", "q_BN_3"])
        qv = stack.transpose("run", "time", "x_channel").values
        err = 2 * np.arcsin(np.clip(np.linalg.norm(qv, axis=2), 0, 1))
        res.data["time"] = stack["time"].values
        res.data["error"] = err
        res.data["runs"] = stack["run"].values
        res.data["pointing_max"] = m["pointing_max"].values[ok]
        # ASD of the attitude error of the worst run (per axis), for the spectral figure
        worst = s.metrics["pointing_max"].worst_run
        ds_w = st.run(worst)
        res.data["worst_theta"] = 2 * ds_w["x"].sel(x_channel=["q_BN_1", "q_BN_2", "q_BN_3"]).values
        res.data["worst_time"] = ds_w["time"].values
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    pm = res.data["pointing_max"]
    rate = float(np.mean(pm <= cfg.requirement)) if pm.size else 0.0
    res.add("n_runs", s.n_runs, "runs")
    res.add("n_ok", s.n_ok, "runs")
    res.add("n_failed", s.n_failed, "runs", "non-finite runs (marked failed with their seeds)")
    res.add("n_computed_this_session", s.n_computed, "runs", "the others were in the store (a resumed campaign)")
    res.add(
        "pass_rate",
        rate,
        "-",
        f"fraction of runs with pointing error <= {cfg.requirement * 1e6:g} urad after {cfg.settle:g} s",
    )
    for k, ms in s.metrics.items():
        res.add(f"{k}_mean", ms.mean, ms.unit)
        res.add(f"{k}_p95", ms.percentiles[95.0], ms.unit)
        res.add(f"{k}_worst", ms.worst, ms.unit, f"run {ms.worst_run}, seed {ms.worst_seed}")
    res.add("campaign_wall_time", s.wall_time_s, "s")
    if s.n_computed:  # throughput of the runs computed now (none when the store held them all)
        res.add("runs_per_cpu_s", s.n_computed / max(s.cpu_time_s, 1e-9), "1/s",
                f"runs of {cfg.duration:g} s per worker CPU second (simulate + metrics in the worker; "
                f"{s.n_computed} runs, {cfg.workers} workers; the 2-worker speed-up is in bench-closed-loop)")  # fmt: skip
        res.add("runs_per_wall_s", s.n_computed / max(s.wall_time_s - s.startup_time_s, 1e-9), "1/s",
                "run phase, after the pool start-up and the workers' warm-up")  # fmt: skip
    t = res.data["worst_time"]
    sel = t >= cfg.settle
    spec = check_mask(res.data["worst_theta"][sel], _mask(cfg), T=float(t[1] - t[0]), nperseg=int(sel.sum()) // 4)
    res.add("asd_ratio_worst_run", spec.value, "-", f"max ASD/mask of the worst run: {spec.detail}")
    res.data["cfg"] = cfg
    return res


def check(result: StudyResult) -> list:
    """Pass rate of the pointing claim, no failed run, RMS percentile."""
    cfg = result.data["cfg"]
    return [
        claim(
            "pass rate of the pointing claim",
            result["pass_rate"],
            ">=",
            cfg.pass_rate,
            "-",
            f"pointing error <= {cfg.requirement * 1e6:g} urad after {cfg.settle:g} s",
        ),  # fmt: skip
        claim("failed runs", result["n_failed"], "<=", 0, "runs"),
        claim("95th percentile of the per-run RMS error", result["pointing_rms_p95"], "<=", cfg.rms_p95_bound, "rad"),
        claim(
            "worst-run attitude ASD / mask on 2-500 mHz",
            result["asd_ratio_worst_run"],
            "<=",
            1.0,
            "-",
            f"mask {cfg.asd_mask:g} rad/sqrt(Hz) (proposal)",
        ),  # fmt: skip
    ]


def plot(result: StudyResult, out_dir) -> list:
    """Envelope of the pointing error, histogram of the per-run peak, ASD of the worst run."""
    import matplotlib.pyplot as plt
    import xarray as xr
    from matplotlib.ticker import MaxNLocator

    from ..sim.plots import book_style, plot_asd, plot_envelope, save
    from ..sim.spectra import asd

    cfg = result.data["cfg"]
    out = Path(out_dir)
    paths = []
    with book_style():
        stack = xr.DataArray(
            result.data["error"], dims=("run", "time"), coords={"run": result.data["runs"], "time": result.data["time"]}
        )
        ax = plot_envelope(
            stack, percentiles=(50.0, 95.0), scale=1e6, unit="urad", bound=cfg.requirement, log=True,
            label="pointing error (1 min peak)", time_scale=1 / 60, time_unit="min", worst_after=cfg.settle,
            window=max(1, int(round(60.0 / float(stack["time"].values[1] - stack["time"].values[0])))),
            title=f"{stack.sizes['run']} runs over the uncertainty class; pass rate {result['pass_rate'] * 100:.0f} %",
        )  # fmt: skip
        ax.axvline(cfg.settle / 60, color="0.5", lw=0.8, ls="-.")
        ax.set_ylim(0.1, None)
        paths.append(save(ax, out / "ch07_montecarlo_envelope.png"))
        fig, ax = plt.subplots(figsize=(5.0, 3.2))
        ax.hist(result.data["pointing_max"] * 1e6, bins=20, color="C0", alpha=0.8)
        ax.axvline(cfg.requirement * 1e6, color="k", ls="--", label="requirement")
        ax.set_xlabel(f"peak pointing error after {cfg.settle:g} s [urad]")
        ax.set_ylabel("runs")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend()
        paths.append(save(fig, out / "ch07_montecarlo_peaks.png"))
        t = result.data["worst_time"]
        sel = t >= cfg.settle
        f, a = asd(result.data["worst_theta"][sel], T=float(t[1] - t[0]), nperseg=int(sel.sum()) // 4)
        ax = plot_asd(f, a, labels=["x", "y", "z"], mask=_mask(cfg), unit="rad/sqrt(Hz)",
                      title="attitude error ASD of the worst run")  # fmt: skip
        paths.append(save(ax, out / "ch07_montecarlo_asd.png"))
    return paths
