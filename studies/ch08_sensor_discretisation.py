"""ch08-sensor-discretisation: Allan deviation of simulated gyro/accelerometer outputs matches the parameters.

Claim (Canuto et al. 2018 Sec 8.2; IEEE Std 952): the exact discrete error models of
:mod:`emcraft.symbolic.sensor_errors` reproduce their data-sheet parameters. For three sensors simulated
with the numpy noise generator (several seeds, three axes):

- tactical gyro (ARW 0.15 deg/sqrt(h), RRW 10 deg/h/sqrt(h), 1 urad angle quantum, T = 0.05 s): the
  overlapping Allan deviation has slope -1/2 +- 0.05 at short tau and +1/2 +- 0.15 at long tau; the ARW
  read from the -1/2 line is within 3 % of 0.15 deg/sqrt(h) and the RRW read from the +1/2 line within
  20 % of 10 deg/h/sqrt(h); the curve stays within 10 % (short tau) / 25 % (long tau) of the analytic one;
- bias-instability-dominated gyro (ARW 0.0003 deg/sqrt(h), B = 0.01 deg/h as a Gauss-Markov bias,
  tau_c = 100 s): the Allan floor equals 0.664 B within 15 %;
- GOCE-class electrostatic accelerometer (white ASD 2e-12 m/s^2/sqrt(Hz), bias random walk rising as 1/f
  below 5 mHz, T = 0.1 s): slope -1/2 +- 0.05 at short tau; the white level read from the -1/2 line
  gives the ASD within 3 %.

The exact discretisation itself is checked against a fine-step (T/50) simulation: the sample variance of
the increment error over T is within 3 % of the Van Loan value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sim.plots import save as save_figure
from ..symbolic.sensor_errors import DEG, FLICKER_FLOOR, ErrorModel, allan_deviation, log_slope
from .framework import StudyResult, claim

NAME = "ch08-sensor-discretisation"
CHAPTER = 8
CLAIM = "Allan deviation of simulated gyro/accelerometer outputs: slopes -1/2, +1/2 and levels match the data sheet"


@dataclass(frozen=True)
class Config:
    """Study configuration.

    Attributes
    ----------
    n_gyro : int
        Samples per run of the tactical gyro (T = 0.05 s).
    n_fine : int
        Samples per run of the fine gyro (T = 0.1 s).
    n_acc : int
        Samples per run of the accelerometer (T = 0.1 s).
    seeds : int
        Independent runs (three axes each) averaged in the Allan variance.
    arw_deg_rth, rrw_deg_h_rth : float
        Tactical gyro figures.
    fine_arw_deg_rth, fine_bias_instability_deg_h, fine_tau_s : float
        Fine gyro figures (B as in docs/REFERENCE.md, ARW low enough that the floor is visible).
    acc_asd : float
        Accelerometer white ASD [m/s^2/sqrt(Hz)].
    acc_corner_hz : float
        Frequency below which the accelerometer noise rises as 1/f [Hz].
    """

    n_gyro: int = 400_000
    n_fine: int = 200_000
    n_acc: int = 200_000
    seeds: int = 4
    arw_deg_rth: float = 0.15
    rrw_deg_h_rth: float = 10.0
    fine_arw_deg_rth: float = 0.0003
    fine_bias_instability_deg_h: float = 0.01
    fine_tau_s: float = 100.0
    acc_asd: float = 2e-12
    acc_corner_hz: float = 5e-3

    @classmethod
    def quick(cls) -> Config:
        """CI variant: shorter records."""
        return cls(n_gyro=120_000, n_fine=60_000, n_acc=40_000, seeds=3)


def _adev(err: ErrorModel, T: float, n: int, seeds: int, taus):
    av = 0.0
    for s in range(seeds):
        y = err.simulate(np.zeros((n, 3)), T, seed=1000 + s)
        tau, ad, _ = allan_deviation(y, T, taus=taus)
        av = av + np.mean(ad**2, axis=1)
    return tau, np.sqrt(av / seeds)


def run(cfg: Config) -> StudyResult:
    """Simulate the three sensors, compute Allan deviations, read the parameters back."""
    res = StudyResult()
    # ---------------------------------------------------------------- tactical gyro
    T = 0.05
    gyro = ErrorModel.from_datasheet(arw_deg_rth=cfg.arw_deg_rth, rrw_deg_h_rth=cfg.rrw_deg_h_rth, quantum_rad=1e-6)
    L = cfg.n_gyro * T
    taus = np.unique(np.round(np.logspace(np.log10(T), np.log10(L / 6), 40) / T)) * T
    tau, ad = _adev(gyro, T, cfg.n_gyro, cfg.seeds, taus)
    ana = np.sqrt(gyro.allan_variance(tau))
    t_cross = np.sqrt(3 * gyro.q_white / gyro.q_rw)
    short = (tau >= 0.5) & (tau <= t_cross / 30)
    long_ = (tau >= 3 * t_cross) & (tau <= L / 6)
    res.add("gyro_crossover_tau", t_cross, "s", "tau where ARW and RRW contributions are equal")
    res.add("gyro_slope_short", log_slope(tau, ad, 0.5, t_cross / 30), "-", "log-log slope, white rate noise")
    res.add("gyro_slope_long", log_slope(tau, ad, 3 * t_cross, L / 6), "-", "log-log slope, rate random walk")
    # ARW: sigma(tau) sqrt(tau) on the -1/2 region (remove the RRW contribution, it is < 3 % there)
    arw_est = np.median(ad[short] * np.sqrt(tau[short])) / (DEG / 60.0)
    rrw_est = np.median(ad[long_] * np.sqrt(3.0 / tau[long_])) / (DEG / 3600.0 / 60.0)
    res.add("gyro_arw_est", arw_est, "deg/sqrt(h)", f"ARW read from the Allan deviation (set {cfg.arw_deg_rth})")
    res.add("gyro_rrw_est", rrw_est, "deg/h/sqrt(h)", f"RRW read from the Allan deviation (set {cfg.rrw_deg_h_rth})")
    res.add("gyro_arw_rel_err", abs(arw_est / cfg.arw_deg_rth - 1), "-", "relative error of the ARW")
    res.add("gyro_rrw_rel_err", abs(rrw_est / cfg.rrw_deg_h_rth - 1), "-", "relative error of the RRW")
    mid = tau <= t_cross
    res.add("gyro_max_dev_short", float(np.max(np.abs(ad[mid] / ana[mid] - 1))), "-", "vs analytic, tau <= crossover")
    res.add("gyro_max_dev_long", float(np.max(np.abs(ad[~mid] / ana[~mid] - 1))), "-", "vs analytic, tau > crossover")
    res.data["gyro"] = (tau, ad, ana)
    # ---------------------------------------------------------------- fine gyro, bias instability
    T = 0.1
    fine = ErrorModel.from_datasheet(
        arw_deg_rth=cfg.fine_arw_deg_rth,
        bias_instability_deg_h=cfg.fine_bias_instability_deg_h,
        tau_bias_s=cfg.fine_tau_s,
    )
    L = cfg.n_fine * T
    taus = np.unique(np.round(np.logspace(np.log10(T), np.log10(L / 6), 40) / T)) * T
    tau_f, ad_f = _adev(fine, T, cfg.n_fine, cfg.seeds, taus)
    ana_f = np.sqrt(fine.allan_variance(tau_f))
    # the floor: the flat part around the Gauss-Markov peak (1.89 tau_c) where white noise is small
    sel = (tau_f >= 1.0 * cfg.fine_tau_s) & (tau_f <= 4.0 * cfg.fine_tau_s)
    floor = float(np.max(ad_f[sel])) / (DEG / 3600.0)
    target = FLICKER_FLOOR * cfg.fine_bias_instability_deg_h
    res.add("fine_floor", floor, "deg/h", f"Allan floor (target 0.664 B = {target:.4g} deg/h)")
    res.add("fine_floor_rel_err", abs(floor / target - 1), "-", "relative error of the floor vs 0.664 B")
    res.data["fine"] = (tau_f, ad_f, ana_f)
    # ---------------------------------------------------------------- accelerometer
    T = 0.1
    c = cfg.acc_asd * 2 * np.pi * cfg.acc_corner_hz
    acc = ErrorModel.from_accelerometer(asd_m_s2_rhz=cfg.acc_asd, bias_rw_asd=c)
    L = cfg.n_acc * T
    taus = np.unique(np.round(np.logspace(np.log10(T), np.log10(L / 6), 40) / T)) * T
    tau_a, ad_a = _adev(acc, T, cfg.n_acc, cfg.seeds, taus)
    ana_a = np.sqrt(acc.allan_variance(tau_a))
    ta_cross = np.sqrt(3 * acc.q_white / acc.q_rw)
    sel = (tau_a >= T) & (tau_a <= ta_cross / 30)
    asd_est = float(np.median(ad_a[sel] * np.sqrt(2 * tau_a[sel])))
    res.add("acc_slope_short", log_slope(tau_a, ad_a, T, ta_cross / 30), "-", "log-log slope, white acceleration noise")
    res.add("acc_asd_est", asd_est, "m/s^2/sqrt(Hz)", f"white ASD read from the Allan deviation (set {cfg.acc_asd})")
    res.add("acc_asd_rel_err", abs(asd_est / cfg.acc_asd - 1), "-", "relative error of the ASD")
    res.add("acc_max_dev", float(np.max(np.abs(ad_a / ana_a - 1))), "-", "max relative deviation vs analytic")
    res.data["acc"] = (tau_a, ad_a, ana_a)
    # ---------------------------------------------------------------- exact discretisation vs fine step
    Tc, sub, n = 1.0, 50, 20_000
    e = ErrorModel(q_white=2.0, q_rw=0.5, sigma_gm=1.0, tau_gm=3.0)
    d = e.discretize(Tc)
    rng = np.random.default_rng(7)
    df = e.discretize(Tc / sub)
    x = np.zeros((n, df.n))  # every drift state starts at 0, so (increment, x(Tc)) has covariance Qd
    inc = np.zeros(n)
    for _ in range(sub):
        xi = rng.standard_normal((n, df.n + 1)) @ df.L.T
        inc += x @ df.Cd + xi[:, 0]
        x = x @ df.Ad.T + xi[:, 1:]
    # exact: from x0 = 0 the increment and the next state have covariance Qd
    cov_sim = np.cov(np.column_stack([inc, x]).T)
    rel = np.abs(np.diag(cov_sim) / np.diag(d.Qd) - 1)
    res.add("exact_vs_finestep_var_err", float(np.max(rel)), "-", "max relative error of the variances")
    res.add("exact_increment_var", float(d.Qd[0, 0]), "unit^2 s^2", "Van Loan variance of the increment error")
    return res


def check(result: StudyResult) -> list:
    """Claims of the module docstring."""
    r = result
    return [
        claim("gyro slope at short tau", abs(r["gyro_slope_short"] + 0.5), "<=", 0.05, "-", "white rate noise: -1/2"),
        claim("gyro slope at long tau", abs(r["gyro_slope_long"] - 0.5), "<=", 0.15, "-", "rate random walk: +1/2"),
        claim("ARW read back", r["gyro_arw_rel_err"], "<=", 0.03, "-", "vs data sheet"),
        claim("RRW read back", r["gyro_rrw_rel_err"], "<=", 0.20, "-", "vs data sheet"),
        claim("gyro vs analytic, short tau", r["gyro_max_dev_short"], "<=", 0.10, "-"),
        claim("gyro vs analytic, long tau", r["gyro_max_dev_long"], "<=", 0.25, "-"),
        claim("bias-instability floor", r["fine_floor_rel_err"], "<=", 0.15, "-", "0.664 B (IEEE 952)"),
        claim("accelerometer slope at short tau", abs(r["acc_slope_short"] + 0.5), "<=", 0.05, "-"),
        claim("accelerometer ASD read back", r["acc_asd_rel_err"], "<=", 0.03, "-"),
        claim("exact discretisation vs fine step", r["exact_vs_finestep_var_err"], "<=", 0.03, "-", "20000 samples"),
    ]


def plot(result: StudyResult, out_dir) -> list[Path]:
    """Allan deviation curves, simulated vs analytic."""
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, key, scale, unit, title in (
        (axs[0], "gyro", 1 / (DEG / 3600), "deg/h", "tactical gyro (ARW + RRW + quantisation)"),
        (axs[1], "fine", 1 / (DEG / 3600), "deg/h", "fine gyro (ARW + bias instability)"),
        (axs[2], "acc", 1.0, "m/s^2", "electrostatic accelerometer (white + 1/f)"),
    ):
        tau, ad, ana = result.data[key]
        ax.loglog(tau, ad * scale, "o", ms=3, label="simulated (overlapping ADEV)")
        ax.loglog(tau, ana * scale, "-", label="analytic from the parameters")
        ax.set_xlabel("averaging time tau [s]")
        ax.set_ylabel(f"Allan deviation [{unit}]")
        ax.set_title(title, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / "allan_deviation.png"
    save_figure(fig, p)
    plt.close(fig)
    return [p]
