"""Along-track drag-free control of a GOCE-like spacecraft with ion thrusters (Canuto et al. 2018, Ch 11.2;
Canuto, Automatica 44(7) 2008).

Truth (``emcraft.symbolic.dragfree.drag_free_truth``): 255 km circular orbit, mass 1050.8 kg, mean drag
``rho v^2 Cd A / 2`` from the exponential atmosphere (about 4.5 mN) with harmonics at 1x and 2x the orbital
frequency (30 % and 10 %), a stochastic drag whose ASD falls as ``1/f`` (``5e-7 m/s^2/sqrt(Hz)`` at 1 mHz,
proposal), the T5 ion thruster (1-20 mN, 12 uN resolution, 2.5 mN/s slew, 50 ms lag: proposal) and an
accelerometer delivering velocity increments (white ``2e-11 m/s^2/sqrt(Hz)``, proposal) at 10 Hz.

Embedded model: accumulated velocity ``v`` driven by the command and by a drag disturbance carried by an
**integrator chain plus an orbital harmonic** (:func:`emcraft.design.emc.summed_disturbance` of a random
walk and an undamped oscillator at the orbital frequency; four states ``v_ng, dch_0, h1_c, h1_s``, noise
on each): the random walk carries the stochastic drag (its ASD falls as ``1/f``, as the truth's), the
oscillator the once-per-orbit drag modulation. The static noise estimator (4 gains) is placed by
asymptotic pole placement: two poles spread around ``f0 = 0.08 Hz`` for ``v`` and the random walk, two
at 5 and 6.5 times the orbital frequency for the oscillator (the oscillator is separable from the walk
only over a fraction of an orbit). Richer drag models were tried: a longer chain with the oscillator
(order 2: the characteristic-polynomial equations have no real solution for these poles; order 3: the
embedded model is numerically unobservable, rank 5/6 at 3e-15, the chain and the oscillator are within
1.2e-4 of each other per 0.1 s step) and the oscillators at 1x and 2x the orbital frequency (rank 5/6);
the 2x harmonic (10 % of the drag in the truth) is left to the random walk. The control law (one pole
at 0.4 Hz) cancels the predicted drag (``P``) and the one-step computational delay is compensated by
the one-step prediction. (Before the harmonic, a triple chain with no oscillator: stability margin
0.89, performance margin 18.8 dB, ASD ratio 0.14; ``Config(chain_order=3, harmonics=())``.)

Claims (full run: one orbit; quick: 40 min):

- the stability inequality of the whole loop holds for the neglected thruster lag with margin >= 0.5
  (0.95);
- the performance inequality (drag through ``S``, accelerometer noise through ``V``, predicted) holds on
  5-100 mHz against the GOCE requirement 0.025 um/s^2/sqrt(Hz) (margin 15.1 dB);
- the simulated residual non-gravitational acceleration ASD (log-binned Welch) stays below
  0.025 um/s^2/sqrt(Hz) over 5-100 mHz (``emcraft.sim.requirements.asd_bound``; worst ratio 0.20);
- the thrust stays within 1-20 mN (2.9-6.2 mN) and the slew within 2.5 mN/s; the fused compiled run equals the stepped
  run (1e-9 relative on the residual acceleration over the first 200 s).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design.emc import (
    assemble_controller,
    design_control_law,
    design_predictor,
    embedded_model,
    integrator_chain,
    nominal_plant,
    oscillator,
    summed_disturbance,
)
from ..design.inequalities import lag_uncertainty, performance_inequality, stability_inequality
from ..design.poles import spread_geometric
from ..design.sensitivity import closed_loop, frequency_grid, loop_sensitivity
from ..sim.closed_loop import ClosedLoop, Sensor, actuator_model
from ..sim.requirements import asd_bound
from ..symbolic.atmosphere import density_exponential
from ..symbolic.constants import MU_EARTH, R_EARTH
from ..symbolic.dragfree import drag_free_controllable, drag_free_truth, velocity_accumulator
from ..symbolic.model import connect
from ..symbolic.sensor_errors import ErrorModel
from ..symbolic.spectral import welch_psd, white_noise_sigma
from .framework import StudyResult, claim
from .goce_data import goce

NAME = "ch11-drag-free"
CHAPTER = 11
CLAIM = "EMC drag-free: residual acceleration ASD < 0.025 um/s^2/sqrt(Hz) on 5-100 mHz, inequalities hold"


@dataclass(frozen=True)
class Config:
    """Scenario and design (proposals marked in the module docstring).

    Attributes
    ----------
    altitude_km : float
    T : float
        Control and accelerometer period [s].
    mass : float
        [kg].
    cd, area : float
        Drag coefficient [-] and cross-section [m^2].
    drag_h1, drag_h2 : float
        Relative drag harmonics at n and 2n.
    asd_drag_1mHz : float
        ASD of the stochastic drag acceleration at 1 mHz [m/s^2/sqrt(Hz)].
    asd_accel : float
        Accelerometer white noise [m/s^2/sqrt(Hz)].
    tau_thr, slew_max : float
        Thruster lag [s] and slew limit [N/s].
    thrust_range : tuple of float
        [N].
    resolution : float
        Thrust resolution [N].
    chain_order : int
        Order of the drag integrator chain of the embedded model.
    harmonics : tuple of int
        Multiples of the orbital frequency whose undamped oscillators join the chain in the drag model
        (:func:`emcraft.design.emc.summed_disturbance`); ``()``: the chain alone.
    harmonic_pole_ratio : float
        Prediction-error poles of each oscillator at ``ratio x`` and ``1.3 ratio x`` its frequency.
    f0_pred, alpha_pred : float
        Predictor spread centre [Hz] and ratio.
    f_ctrl : float
        Control pole [Hz].
    duration : float
        Simulated time [s].
    warmup : float
        Transient discarded before the spectra [s].
    band : tuple of float
        Requirement band [Hz].
    requirement : float
        ASD requirement [m/s^2/sqrt(Hz)].
    seed : int
    """

    altitude_km: float = goce("mean_altitude_km")
    T: float = goce("control_period")
    mass: float = goce("mass_launch")
    cd: float = goce("drag_coefficient")
    area: float = goce("cross_section")
    drag_h1: float = 0.3
    drag_h2: float = 0.1
    asd_drag_1mHz: float = 5e-7
    asd_accel: float = 2e-11
    tau_thr: float = 0.05
    slew_max: float = goce("ion_thrust_slew_mN_per_s") * 1e-3
    thrust_range: tuple[float, float] = tuple(v * 1e-3 for v in goce("ion_thrust_range_mN"))
    resolution: float = goce("ion_thrust_resolution_uN") * 1e-6
    chain_order: int = 1
    harmonics: tuple[int, ...] = (1,)
    harmonic_pole_ratio: float = 5.0
    f0_pred: float = 0.08
    alpha_pred: float = 1.6
    f_ctrl: float = 0.4
    duration: float = 5400.0
    warmup: float = 300.0
    band: tuple[float, float] = tuple(goce("measurement_band_Hz"))
    requirement: float = goce("drag_free_asd_req")
    seed: int = 11

    @classmethod
    def quick(cls) -> Config:
        """40 minutes of flight (CI)."""
        return cls(duration=2400.0)


def orbit(cfg: Config) -> dict:
    """Orbital rate, speed, density and mean drag of the circular orbit.

    Canuto et al. (2018), Ch 11.2; Canuto, Automatica 44(7) 2008.
    """
    a = R_EARTH + cfg.altitude_km * 1e3
    n = float(np.sqrt(MU_EARTH / a**3))
    v = n * a
    rho = float(density_exponential(cfg.altitude_km * 1e3))
    D0 = 0.5 * rho * v**2 * cfg.cd * cfg.area
    return {"n": n, "v": v, "rho": rho, "drag_mean": D0, "f_orb": n / (2 * np.pi)}


def design(cfg: Config, orb: dict) -> dict:
    """Embedded model, predictor, control law and the assembled Controller.

    Canuto et al. (2018), Ch 11.2; Canuto, Automatica 44(7) 2008.
    """
    T = cfg.T
    # drag model: random walk + orbital harmonic (module docstring: longer chains with the oscillator
    # are numerically unobservable or unplaceable at T = 0.1 s, the oscillator being 1.2e-4 from 1)
    chain = integrator_chain("dch", cfg.chain_order, T)
    f_orb = orb["n"] / (2 * np.pi)
    oscs = [oscillator(f"h{k}", k * f_orb, T) for k in cfg.harmonics]
    dist = summed_disturbance("dch", [chain, *oscs]) if oscs else chain
    em = embedded_model(
        drag_free_controllable(cfg.mass),
        T,
        disturbances=[dist],
        into={"d_chain": "dch"},
        noise=["v_ng"] + list(dist.states),
    )
    f = list(spread_geometric(cfg.f0_pred, cfg.alpha_pred, 1 + cfg.chain_order))
    for k in cfg.harmonics:  # the oscillator poles: slow, a few times their own frequency
        f += [cfg.harmonic_pole_ratio * k * f_orb * r for r in (1.0, 1.3)]
    pr = design_predictor(em, f=f)
    law = design_control_law(em, f=[cfg.f_ctrl])
    x_hat0 = np.zeros(em.nx)
    x_hat0[em.states.index("dch_0")] = -orb["drag_mean"] / cfg.mass
    ctrl = assemble_controller(pr, law, None, name="dragfree", x_hat0=x_hat0, u0=[orb["drag_mean"]])
    return {"em": em, "predictor": pr, "law": law, "controller": ctrl}


def drag_estimate_states(ctrl) -> list[str]:
    """Names of the predictor states of ``ctrl`` (from :func:`design`) whose sum is the predicted drag
    acceleration [m/s^2]: the chain's ``dch_0_hat`` and each oscillator's ``h{k}_c_hat``.

    Canuto et al. (2018), Ch 11.2.
    """
    return [n for n in ctrl.states if n == "dch_0_hat" or (n.startswith("h") and n.endswith("_c_hat"))]


def loop(cfg: Config, orb: dict, ctrl) -> ClosedLoop:
    """The closed loop: truth, ion-thruster electronics (range, resolution), accelerometer, controller.

    Canuto et al. (2018), Ch 11.2; Canuto, Automatica 44(7) 2008.
    """
    truth = drag_free_truth(
        mass=cfg.mass, drag_mean=orb["drag_mean"], n_orb=orb["n"], drag_h1=cfg.drag_h1, drag_h2=cfg.drag_h2,
        tau_thr=cfg.tau_thr, slew_max=cfg.slew_max,
    )  # fmt: skip
    act = actuator_model(
        "ion_electronics", ["F_cmd"], ["F_act"], lower=cfg.thrust_range[0], upper=cfg.thrust_range[1],
        quantum=cfg.resolution, units={"F_cmd": "N", "F_act": "N"},
    )  # fmt: skip
    accel = ErrorModel.from_accelerometer(asd_m_s2_rhz=cfg.asd_accel).model(cfg.T, name="accelerometer")
    sensor_model = connect(
        [accel, velocity_accumulator(cfg.T)], {"dv_in": "dy_meas_x"}, name="accel_dv", outputs=["v_meas"]
    )
    sensor = Sensor(sensor_model, cfg.T, wiring={"y_true_x": "a_ng", "y_true_y": "zero_y", "y_true_z": "zero_z"})
    # stochastic drag: ASD sqrt(S_w) / (2 pi f) above the leak frequency
    S_w = (2 * np.pi * 1e-3 * cfg.asd_drag_1mHz) ** 2
    sigma_w = float(white_noise_sigma(S_w, cfg.T))
    return ClosedLoop(truth, ctrl, [sensor], act, substeps=2, process_noise={"w_drag": sigma_w}, name="dragfree_loop")


def inequalities(cfg: Config, d: dict) -> dict:
    """Stability (neglected thruster lag) and performance (drag through S, accelerometer noise through V)
    inequalities of the drag-free loop designed by :func:`design`.

    Parameters
    ----------
    cfg : Config
    d : dict
        From :func:`design`.

    Returns
    -------
    dict
        ``sensitivity`` (whole loop), ``stability`` (``StabilityCheck``), ``performance``
        (``PerformanceCheck`` on ``cfg.band`` against ``cfg.requirement``). Canuto et al. (2018), Ch 14.6.
    """
    ctrl, em = d["controller"], d["em"]
    f = frequency_grid(cfg.T, 1e-5, 600)
    sens = loop_sensitivity(ctrl, nominal_plant(em), f)
    st = stability_inequality(sens, [lag_uncertainty(cfg.tau_thr)])
    cl = closed_loop(ctrl, nominal_plant(em))
    # the residual a_ng = dv/dt of the true velocity; inputs: disturbance acceleration, measurement noise
    S_drag = lambda ff: (cfg.asd_drag_1mHz * 1e-3 / ff) ** 2  # noqa: E731
    H_d = _accel_response(cl, ["dch_0_in"], f, cfg.T)
    H_n = _accel_response(cl, ["n_v_meas"], f, cfg.T)
    S_n = cfg.asd_accel**2 / (2 * np.pi * f) ** 2  # velocity PSD of the accumulated white acceleration noise
    perf = performance_inequality(f, [(H_d, S_drag), (H_n, S_n)], cfg.requirement**2, band=cfg.band)
    return {"sensitivity": sens, "stability": st, "performance": perf}


def run(cfg: Config) -> StudyResult:
    """Design, check the inequalities, simulate fused+compiled (and stepped for 200 s), measure the ASD."""
    orb = orbit(cfg)
    d = design(cfg, orb)
    ctrl = d["controller"]
    res = StudyResult()
    res.add("orbital_frequency", orb["f_orb"], "Hz")
    res.add("mean_drag", orb["drag_mean"], "N")
    ineq = inequalities(cfg, d)
    st, perf, sens = ineq["stability"], ineq["performance"], ineq["sensitivity"]
    res.add("stability_margin", st.margin, "-", "1 - max_f |V| |dP| (thruster lag)")
    res.add("stability_worst_frequency", st.worst_frequency, "Hz")
    res.add("performance_margin_dB", perf.margin_db, "dB", "predicted, on the requirement band")
    # ---- simulation
    lp = loop(cfg, orb, ctrl)
    x0 = {"v_ng": 0.0, "F_thr": orb["drag_mean"], "d_sto": 0.0}
    ds = lp.simulate(cfg.duration, x0=x0, u0=[orb["drag_mean"]], seed=cfg.seed, mode="fused", compiled=True)
    t = ds["time"].values
    y = ds["y"]
    a_ng = y.sel(y_channel="a_ng").values
    F = y.sel(y_channel="F_thr").values
    sel = t >= cfg.warmup
    req = asd_bound(a_ng[sel], cfg.T, cfg.band, cfg.requirement, unit="m/s^2/sqrt(Hz)")
    res.add("asd_ratio_worst", req.value, "-", "max over log bins of ASD(a_ng) / requirement on 5-100 mHz")
    res.add("asd_detail", req.detail, "-")
    res.add("thrust_min", float(F.min()), "N")
    res.add("thrust_max", float(F.max()), "N")
    res.add("slew_max_observed", float(np.max(np.abs(np.diff(F))) / cfg.T), "N/s")
    res.add("residual_rms", float(np.std(a_ng[sel])), "m/s^2", "all frequencies")
    # stepped == fused on the first 200 s
    n_cmp = int(round(200.0 / cfg.T))
    ds_s = lp.simulate(n_steps=n_cmp, x0=x0, u0=[orb["drag_mean"]], seed=cfg.seed, mode="stepped")
    a_s = ds_s["y"].sel(y_channel="a_ng").values
    rel = float(np.max(np.abs(a_s - a_ng[:n_cmp])) / np.max(np.abs(a_ng[:n_cmp])))
    res.add("stepped_vs_fused_rel", rel, "-")
    fw, S = welch_psd(a_ng[sel], cfg.T, nperseg=min(int(2 / (cfg.band[0] * cfg.T)), sel.sum()))
    drag = y.sel(y_channel="drag_acc").values
    _, Sd = welch_psd(drag[sel], cfg.T, nperseg=min(int(2 / (cfg.band[0] * cfg.T)), sel.sum()))
    res.data.update(f=fw, asd=np.sqrt(S), asd_drag=np.sqrt(Sd), t=t, F=F, a_ng=a_ng, sens=sens, stab=st, perf=perf,
                    band=cfg.band, req=cfg.requirement, range=cfg.thrust_range)  # fmt: skip
    return res


def _accel_response(cl, inputs, f, T):
    """Frequency response from ``inputs`` to the true non-gravitational acceleration ``(z - 1)/T v``."""
    H = cl.freqresp(inputs, ["v_meas"], f)
    z = np.exp(2j * np.pi * f * T)
    return np.abs(H[:, 0, 0] * (z - 1) / T)


def check(result: StudyResult) -> list:
    """Claims of the module docstring."""
    lo, hi = result.data["range"]
    return [
        claim("stability inequality margin (thruster lag)", result["stability_margin"], ">=", 0.5, "-"),
        claim(
            "performance inequality margin on 5-100 mHz (predicted)", result["performance_margin_dB"], ">=", 0.0, "dB"
        ),
        claim("simulated residual ASD / 0.025 um/s^2/sqrt(Hz) on 5-100 mHz", result["asd_ratio_worst"], "<=", 1.0, "-"),
        claim("thrust above the minimum", result["thrust_min"], ">=", lo * (1 - 1e-9), "N"),
        claim("thrust below the maximum", result["thrust_max"], "<=", hi * (1 + 1e-9), "N"),
        claim("thrust slew within the limit", result["slew_max_observed"], "<=", 2.5e-3 * 1.0001, "N/s"),
        claim("fused compiled run equals the stepped run", result["stepped_vs_fused_rel"], "<=", 1e-9, "-"),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """ASD of the residual acceleration vs the requirement; thrust; S and V of the loop."""
    import matplotlib.pyplot as plt

    from ..design.plots import plot_sensitivity

    d = result.data
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    m = d["f"] > 0
    ax.loglog(d["f"][m], d["asd_drag"][m], color="0.6", label="drag (open loop)")
    ax.loglog(d["f"][m], d["asd"][m], label="residual a_ng (closed loop)")
    ax.hlines(d["req"], *d["band"], colors="r", label="requirement 0.025 um/s^2/rtHz")
    ax.axvspan(*d["band"], color="r", alpha=0.05)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("ASD [m/s^2/sqrt(Hz)]")
    ax.set_title("drag-free residual acceleration")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    ax.plot(d["t"] / 60, d["F"] * 1e3)
    ax.axhline(d["range"][0] * 1e3, color="r", ls="--", lw=0.8)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("thrust [mN]")
    ax.set_title("ion thrust")
    ax.grid(True, alpha=0.3)
    plot_sensitivity(d["sens"], ax=axes[2])
    axes[2].set_title("loop S and V")
    fig.tight_layout()
    path = Path(out_dir) / "drag_free.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
