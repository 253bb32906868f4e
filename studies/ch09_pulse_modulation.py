"""Ch 9: ON-OFF thrusters by pulse modulation (PWM, PWPF) and electric-thruster throttling, with their costs.

Claim (full run; quick numbers in parentheses): a 1 N ON-OFF thruster (steady Isp 220 s, a propellant waste of
5 ms of full thrust per pulse for the valve transients) follows a demanded mean thrust ``0.3 + 0.25 sin(2 pi t /
60 s)`` N over 240 s (120 s), 72 (36) N s in all (Canuto et al. (2018), Sec 9.2):

- PWM (period 1 s, minimum on-time 20 ms, impulse bit 0.02 N s) delivers each period's demanded impulse within
  half a 1-ms on-time step (0.46 mN s; demands below the impulse bit are dropped, none here), 10-s mean error
  <= 0.016 N, with 240 (120) pulses: the pulse transients cost 1.7 % propellant on top of the delivered impulse;
- PWPF (K_m = 4, tau_m = 0.2 s, U_on = 0.5, U_off = 0.1, sampled at 1 ms) fires 1652 (826) pulses, 6.9 times
  PWM, so modulation costs 15.5 % extra propellant; open loop it delivers only 53.4 (26.7) N s, 74 % of the
  demand, because its duty cycle is not the demand (dead zone below ``U_on / K_m = 0.125``, gain error up to
  0.087 for demands 0.15-0.85: an outer loop absorbs it), and the delivered impulse matches the closed-form
  static duty cycle integrated along the demand within 0.08 % (claimed 2 %);
- the PWPF static pulse train at 0.1-ms sampling reproduces the closed-form on- and off-times of
  :func:`pwpf_static` within 0.2 ms (claimed 1 ms) for constant demands 0.13-0.8, and an input just below the
  dead zone fires no pulse in 20 s (the closed form itself is tested against event-located integration);
- electric propulsion: the NSTAR full-power point (2.3 kW, Isp 3100 s, 92 mN; NASA Deep Space 1) has total
  efficiency 0.608, and :func:`~emcraft.symbolic.propulsion.throttle_thrust` at that efficiency gives 92 mN at
  2.3 kW, thrust proportional to power down to 0.5 kW (20 mN) and zero below.

Figures: demand vs delivered (10-s averages) and a 10-s zoom of the pulse trains; the static characteristics
(PWPF duty cycle closed form vs simulation, PWM with its dead zone) and the electric throttle curve.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..sim.plots import save as save_figure
from ..symbolic.propulsion import (
    electric_efficiency,
    pulse_propellant,
    pwm_on_time,
    pwpf_model,
    pwpf_static,
    throttle_thrust,
)
from .framework import StudyResult, claim, holds

NAME = "ch09-pulse-modulation"
CHAPTER = 9
CLAIM = (
    "ON-OFF 1 N thruster: PWM meets each period's impulse, PWPF tracks the 10-s mean; propellant cost of the "
    "pulses; PWPF static closed form = simulation; NSTAR efficiency and throttling"
)

NSTAR = {"power_W": 2300.0, "isp_s": 3100.0, "thrust_N": 0.092, "p_min_W": 500.0}
"""NSTAR ion engine (NASA Deep Space 1) full-power operating point and lowest throttle power."""


@dataclass(frozen=True)
class Config:
    """Study configuration (SI).

    Attributes
    ----------
    f_on, isp : float
        On-thrust [N] and steady specific impulse [s].
    waste_time : float
        Propellant waste per pulse as seconds of full thrust [s].
    duration, dt : float
        Run length and PWPF sample period [s].
    pwm_period, pwm_min_on : float
        PWM period and minimum on-time [s].
    k_m, tau_m, u_on, u_off : float
        PWPF filter gain, time constant [s] and trigger thresholds.
    mean, amplitude, wave_period : float
        Demand ``mean + amplitude sin(2 pi t / wave_period)`` [N, N, s].
    window : float
        Moving-average window of the tracking error [s].
    static_dt : float
        Sample period of the constant-input PWPF runs checked against the closed form [s].
    """

    f_on: float = 1.0
    isp: float = 220.0
    waste_time: float = 0.005
    duration: float = 240.0
    dt: float = 1e-3
    pwm_period: float = 1.0
    pwm_min_on: float = 0.02
    k_m: float = 4.0
    tau_m: float = 0.2
    u_on: float = 0.5
    u_off: float = 0.1
    mean: float = 0.3
    amplitude: float = 0.25
    wave_period: float = 60.0
    window: float = 10.0
    static_dt: float = 1e-4

    @classmethod
    def quick(cls) -> Config:
        """CI variant."""
        return cls(duration=120.0)


def _pwpf_run(cfg: Config, r: np.ndarray, dt: float | None = None) -> np.ndarray:
    """Fire sequence (0/1 per sample) of the PWPF modulator for the demand samples ``r`` (units of ``f_on``)."""
    M = pwpf_model(cfg.dt if dt is None else dt, k_m=cfg.k_m, tau_m=cfg.tau_m, u_on=cfg.u_on, u_off=cfg.u_off)
    x, u = ca.SX.sym("x", 2), ca.SX.sym("r")
    step = ca.Function("pwpf_step", [x, u], [M.F(0, x, u, ca.DM.zeros(0, 1), M.p())])
    X = step.mapaccum(r.size)(ca.DM.zeros(2), ca.DM(r).T)
    return np.asarray(X)[1]


def _pulses(fire: np.ndarray) -> int:
    return int(np.sum(np.diff(np.r_[0.0, fire]) > 0))


def run(cfg: Config) -> StudyResult:
    """Modulate the demand with PWM and PWPF, compare impulses and propellant; static and electric checks."""
    res = StudyResult()
    n = int(round(cfg.duration / cfg.dt))
    t = (np.arange(n) + 0.5) * cfg.dt
    demand = cfg.mean + cfg.amplitude * np.sin(2 * np.pi * t / cfg.wave_period)
    ideal = pulse_propellant(demand.sum() * cfg.dt / cfg.f_on, 0, cfg.f_on, cfg.isp)
    waste = cfg.f_on * cfg.waste_time / (cfg.isp * 9.80665)
    # PWM: one pulse at the start of each period, on-time from the period's mean demand
    per = int(round(cfg.pwm_period / cfg.dt))
    d_per = demand[: n // per * per].reshape(-1, per).mean(axis=1)
    tau = pwm_on_time(d_per, cfg.f_on, cfg.pwm_period, cfg.pwm_min_on)
    k_on = np.round(tau / cfg.dt).astype(int)
    pwm = (np.arange(per)[None, :] < k_on[:, None]).astype(float).ravel()
    imp_err_pwm = np.abs(pwm.reshape(-1, per).sum(axis=1) * cfg.dt * cfg.f_on - d_per * cfg.pwm_period).max()
    # PWPF
    pwpf = _pwpf_run(cfg, demand / cfg.f_on)
    w = int(round(cfg.window / cfg.dt))

    def moving(a):
        c = np.cumsum(np.r_[0.0, a])
        return (c[w:] - c[:-w]) / w

    err_pwpf = np.abs(moving(pwpf * cfg.f_on) - moving(demand))
    err_pwm = np.abs(moving(pwm * cfg.f_on) - moving(demand[: pwm.size]))
    for name, fire in (("pwm", pwm), ("pwpf", pwpf)):
        npulse = _pulses(fire)
        on = fire.sum() * cfg.dt
        prop = pulse_propellant(on, npulse, cfg.f_on, cfg.isp, waste)
        res.add(f"{name}_pulses", npulse, "-", "valve openings over the run")
        res.add(f"{name}_propellant_g", float(prop * 1e3), "g", "on-time propellant + waste per pulse")
        res.add(f"{name}_impulse_Ns", float(on * cfg.f_on), "N s", "delivered impulse")
        res.add(
            f"{name}_cost_pct",
            float(100 * (prop / pulse_propellant(on, 0, cfg.f_on, cfg.isp) - 1)),
            "%",
            "propellant of the pulse transients / propellant of the delivered impulse",
        )
    duty = pwpf_static(demand / cfg.f_on, cfg.k_m, cfg.tau_m, cfg.u_on, cfg.u_off)["duty"]
    res.add("demand_impulse_Ns", float(demand.sum() * cfg.dt), "N s", "demanded impulse")
    res.add("ideal_propellant_g", float(ideal * 1e3), "g", "proportional thruster, demanded impulse, Isp 220 s")
    res.add("pwm_period_impulse_error_Ns", float(imp_err_pwm), "N s", "max over periods (on-time grid: dt)")
    res.add("pwm_window_error_N", float(err_pwm.max()), "N", "10-s moving-average error")
    res.add("pwpf_window_error_N", float(err_pwpf[int(5 / cfg.dt) :].max()), "N", "10-s moving average, after 5 s")
    res.add(
        "pwpf_vs_quasistatic_pct",
        float(100 * abs(pwpf.sum() / duty.sum() - 1)),
        "%",
        "delivered impulse vs the static duty cycle integrated along the demand",
    )
    rr = np.linspace(0.15, 0.85, 71)
    res.add(
        "pwpf_duty_nonlinearity",
        float(np.abs(pwpf_static(rr, cfg.k_m, cfg.tau_m, cfg.u_on, cfg.u_off)["duty"] - rr).max()),
        "-",
        "max |duty - r| for r in [0.15, 0.85]: the open-loop gain error an outer loop absorbs",
    )
    # PWM dead zone and PWPF static characteristic
    r_lo = np.linspace(0.0, 0.05, 51)
    dz = pwm_on_time(r_lo * cfg.f_on, cfg.f_on, cfg.pwm_period, cfg.pwm_min_on)
    res.add("pwm_dead_zone_ok", bool(np.all((dz == 0) == (r_lo * cfg.pwm_period < cfg.pwm_min_on))), "bool")
    r_st = np.array([0.13, 0.2, 0.35, 0.5, 0.65, 0.8])
    st = pwpf_static(r_st, cfg.k_m, cfg.tau_m, cfg.u_on, cfg.u_off)
    sim_on, sim_off = [], []
    sdt = cfg.static_dt
    for rr, ton, toff in zip(r_st, st["t_on"], st["t_off"]):
        f = _pwpf_run(cfg, np.full(int(round((5 * cfg.tau_m + 6 * (ton + toff)) / sdt)), rr), sdt)
        d = np.diff(f)
        ons, offs = np.flatnonzero(d > 0), np.flatnonzero(d < 0)
        o = ons[-2]
        fo = offs[offs > o][0]
        sim_on.append((fo - o) * sdt)
        sim_off.append((ons[ons > fo][0] - fo) * sdt)
    sim_on, sim_off = np.array(sim_on), np.array(sim_off)
    res.add("pwpf_static_on_error_s", float(np.abs(sim_on - st["t_on"]).max()), "s", "simulated vs closed form")
    res.add("pwpf_static_off_error_s", float(np.abs(sim_off - st["t_off"]).max()), "s", "simulated vs closed form")
    dead = _pwpf_run(cfg, np.full(int(20 / cfg.dt), 0.99 * cfg.u_on / cfg.k_m))
    res.add("pwpf_dead_zone_pulses", _pulses(dead), "-", "constant input 0.99 U_on / K_m over 20 s")
    # electric propulsion
    eta = float(electric_efficiency(NSTAR["thrust_N"], NSTAR["isp_s"], NSTAR["power_W"]))
    P = np.linspace(0.0, 2.6e3, 261)
    Fe = throttle_thrust(P, NSTAR["isp_s"], eta, NSTAR["p_min_W"], NSTAR["power_W"])
    res.add("nstar_efficiency", eta, "-", "F Isp g0 / (2 P) at 2.3 kW, 3100 s, 92 mN")
    res.add("nstar_thrust_full_mN", float(1e3 * throttle_thrust(2.3e3, NSTAR["isp_s"], eta, 500.0, 2.3e3)), "mN")
    res.add("nstar_thrust_min_mN", float(1e3 * throttle_thrust(500.0, NSTAR["isp_s"], eta, 500.0, 2.3e3)), "mN")
    res.add("nstar_thrust_below_min_mN", float(1e3 * throttle_thrust(499.0, NSTAR["isp_s"], eta, 500.0, 2.3e3)), "mN")
    zoom = slice(int(30 / cfg.dt), int(40 / cfg.dt))
    res.data.update(
        t=t,
        demand=demand,
        pwm=pwm,
        pwpf=pwpf,
        avg=(t[w - 1 :] - 0.5 * cfg.window, moving(demand), moving(pwm * cfg.f_on), moving(pwpf * cfg.f_on)),
        zoom=zoom,
        static=(r_st, sim_on, sim_off, np.linspace(0.0, 1.2, 241)),
        electric=(P, Fe),
        cfg=cfg,
    )
    return res


def check(result: StudyResult) -> list:
    """The claims of the module docstring."""
    r = result
    dt = r.data["cfg"].dt
    return [
        claim("PWM impulse error per period", r["pwm_period_impulse_error_Ns"], "<=", 0.5 * dt * 1.0, "N s"),
        holds("PWM dead zone below the impulse bit", r["pwm_dead_zone_ok"]),
        claim("PWPF impulse = static duty along the demand", r["pwpf_vs_quasistatic_pct"], "<=", 2.0, "%"),
        claim("PWPF static on-time = closed form", r["pwpf_static_on_error_s"], "<=", 1e-3, "s"),
        claim("PWPF static off-time = closed form", r["pwpf_static_off_error_s"], "<=", 1e-3, "s"),
        claim("PWPF dead zone: no pulse", r["pwpf_dead_zone_pulses"], "<=", 0, "-"),
        claim("PWPF fires more pulses than PWM", r["pwpf_pulses"] - r["pwm_pulses"], ">", 0, "-"),
        claim("PWPF modulation costs more than PWM", r["pwpf_cost_pct"] - r["pwm_cost_pct"], ">", 0.0, "%"),
        claim("NSTAR total efficiency", r["nstar_efficiency"], ">=", 0.55),
        claim("NSTAR total efficiency", r["nstar_efficiency"], "<=", 0.65),
        claim("throttled thrust at 2.3 kW", abs(r["nstar_thrust_full_mN"] - 92.0), "<=", 1e-9, "mN"),
        claim("thruster off below the minimum power", r["nstar_thrust_below_min_mN"], "<=", 0.0, "mN"),
    ]


def plot(result: StudyResult, out_dir) -> list[Path]:
    """Time series (averages and zoomed pulse trains); static characteristics and the throttle curve."""
    import matplotlib.pyplot as plt

    d = result.data
    cfg = d["cfg"]
    ta, dm, pm, pp = d["avg"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6))
    ax1.plot(ta, dm, "k", lw=1, label="demand, 10-s mean")
    ax1.plot(ta, pm, label="PWM, 10-s mean")
    ax1.plot(ta, pp, label="PWPF, 10-s mean")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("thrust [N]")
    ax1.legend()
    z = d["zoom"]
    ax2.plot(d["t"][z], d["demand"][z], "k", lw=1, label="demand")
    ax2.step(d["t"][z], cfg.f_on * d["pwm"][z] + 1.2, where="post", label="PWM (offset 1.2 N)")
    ax2.step(d["t"][z], cfg.f_on * d["pwpf"][z], where="post", label="PWPF")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("thrust [N]")
    ax2.legend()
    p1 = save_figure(fig, Path(out_dir) / "pulse_modulation_time.png")
    r_st, son, soff, rr = d["static"]
    st = pwpf_static(rr, cfg.k_m, cfg.tau_m, cfg.u_on, cfg.u_off)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(rr, st["duty"], label="PWPF duty, closed form")
    ax1.plot(r_st, son / (son + soff), "o", label="PWPF duty, simulated")
    pwm = pwm_on_time(rr * cfg.f_on, cfg.f_on, cfg.pwm_period, cfg.pwm_min_on) / cfg.pwm_period
    ax1.plot(rr, pwm, "--", label="PWM duty (dead zone 0.02)")
    ax1.set_xlabel("demand / on-thrust [-]")
    ax1.set_ylabel("duty cycle [-]")
    ax1.legend()
    P, Fe = d["electric"]
    ax2.plot(P, 1e3 * Fe)
    ax2.set_xlabel("electric power [W]")
    ax2.set_ylabel("thrust [mN]")
    ax2.set_title("NSTAR-like throttling (Isp 3100 s)")
    p2 = save_figure(fig, Path(out_dir) / "pulse_modulation_static.png")
    return [p1, p2]
