"""Active nutation damping of a spinning spacecraft (Canuto et al. 2018, Sec 7.4 and 7.6).

A body with ``J_B = diag(1200, 1000, 1500) kg m^2`` spins at 2 rpm about its major axis z with a 5 deg
nutation angle. The transverse torque law ``tau_xy = -sat(k (omega_x, omega_y))`` with
``k = J_t / tau_d`` (``J_t`` the mean transverse inertia, design damping time ``tau_d = 60 s``) damps the
nutation while leaving the spin almost unchanged. Claims:

- the eigenvalues of the exact Jacobian of the closed loop at the pure spin equal those of the
  analytic transverse dynamics to 1e-12; their real parts are ``-1/tau_d`` within 2 % (the transverse
  asymmetry shifts them) and their imaginary parts the undamped body nutation frequency
  ``lambda_n = Omega sqrt((J_z - J_x)(J_z - J_y)/(J_x J_y))`` within 2 %;
- the nutation angle ``theta_n = atan(|h_xy| / |h_z|)`` falls below 0.05 deg within ``5 tau_d`` (the design predicts ``ln(100) tau_d = 4.6 tau_d``), also
  with the torque limited to 0.2 N m per axis (thruster class);
- the spin rate changes by less than 1 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..design import eigenvalue_distance, linearize
from ..sim.integrate import integrate
from ..sim.plots import save as save_figure
from ..symbolic.laws import nutation_damping, nutation_damping_gain
from ..symbolic.model import Model, connect, symbols
from ..symbolic.rigid_body import RATE_STATES, rigid_body_model
from .framework import StudyResult, claim

NAME = "ch07-nutation-damping"
CHAPTER = 7
CLAIM = "transverse-torque nutation damping: poles as designed, nutation < 0.05 deg within 5 tau_d, spin kept"


@dataclass(frozen=True)
class Config:
    """Scenario.

    Attributes
    ----------
    J_diag : tuple of float
        Principal inertia [kg m^2]; z is the spin axis.
    spin_rpm : float
        Spin rate [rev/min].
    nutation_deg : float
        Initial nutation angle [deg].
    tau_d : float
        Design damping time [s].
    torque_max : float
        Transverse torque limit per axis [N m].
    threshold_deg : float
        Nutation angle to reach [deg].
    """

    J_diag: tuple[float, float, float] = (1200.0, 1000.0, 1500.0)
    spin_rpm: float = 2.0
    nutation_deg: float = 5.0
    tau_d: float = 60.0
    torque_max: float = 0.2
    threshold_deg: float = 0.05

    @classmethod
    def quick(cls) -> Config:
        """Same scenario (a few seconds)."""
        return cls()


def damping_loop(J_diag, gain: float, torque_max: float) -> Model:
    """Rigid body + saturated transverse rate feedback ``tau_xy = -sat(gain * omega_xy, torque_max)``.

    Parameters
    ----------
    J_diag : sequence of float
        Principal inertia [kg m^2].
    gain : float
        Rate gain [N m s/rad].
    torque_max : float
        Torque limit per axis [N m] (``inf`` for none).

    Returns
    -------
    Model
        States of :func:`emcraft.symbolic.rigid_body.rigid_body_model`; disturbance ``tau_d_B``.
    """
    body = rigid_body_model(np.diag(J_diag))
    w = symbols([n + "_meas" for n in RATE_STATES])
    tau = nutation_damping(w, gain, torque_max, spin_axis=2)
    law = Model.build(
        "nutation_law", x=ca.SX(0, 1), u=w, rhs=ca.SX(0, 1), y=tau, outputs=["tau_cmd_x", "tau_cmd_y", "tau_cmd_z"]
    )
    wiring = {n + "_meas": n for n in RATE_STATES}
    wiring.update({"tau_B_x": "tau_cmd_x", "tau_B_y": "tau_cmd_y", "tau_B_z": "tau_cmd_z"})
    return connect([body, law], wiring, name="nutation_loop", outputs=body.outputs)


def _nutation_angle(w: np.ndarray, J: np.ndarray) -> np.ndarray:
    h = w * J
    return np.arctan2(np.linalg.norm(h[:, :2], axis=1), np.abs(h[:, 2]))


def run(cfg: Config) -> StudyResult:
    """Design, linearize, simulate with and without the torque limit."""
    J = np.asarray(cfg.J_diag)
    Jt = 0.5 * (J[0] + J[1])
    Om = cfg.spin_rpm * 2 * np.pi / 60
    k = nutation_damping_gain(Jt, cfg.tau_d)
    lam_n = Om * np.sqrt((J[2] - J[0]) * (J[2] - J[1]) / (J[0] * J[1]))
    # initial transverse momentum for the nutation angle
    hz = J[2] * Om
    hxy = hz * np.tan(np.deg2rad(cfg.nutation_deg))
    w0 = np.array([hxy / J[0], 0.0, Om])
    x0 = np.r_[1.0, 0.0, 0.0, 0.0, w0]
    res = StudyResult()
    res.add("gain", k, "N m s/rad", "J_t / tau_d")
    res.add("nutation_frequency_design", lam_n, "rad/s", "Omega sqrt((Jz - Jx)(Jz - Jy)/(Jx Jy))")
    lin = linearize(damping_loop(J, k, np.inf), np.r_[1.0, 0, 0, 0, 0, 0, Om], np.zeros(0))
    ev = np.linalg.eigvals(lin.A[4:6, 4:6])
    a1, a2 = k / J[0], k / J[1]
    b1, b2 = (J[2] - J[1]) * Om / J[0], (J[2] - J[0]) * Om / J[1]
    disc = np.sqrt(complex(((a1 - a2) / 2) ** 2 - b1 * b2))
    analytic = np.array([-(a1 + a2) / 2 + disc, -(a1 + a2) / 2 - disc])
    res.add(
        "eig_vs_analytic_rel",
        float(eigenvalue_distance(ev, analytic) / abs(analytic[0])),
        "-",
        "exact 2x2 transverse dynamics",
    )
    res.add("eig_real", float(np.mean(ev.real)), "1/s")
    res.add("eig_imag", float(np.max(np.abs(ev.imag))), "rad/s")
    res.add("eig_real_error_rel", float(abs(np.mean(ev.real) + 1 / cfg.tau_d) * cfg.tau_d), "-")
    res.add("eig_imag_error_rel", float(abs(np.max(np.abs(ev.imag)) - lam_n) / lam_n), "-")
    t = np.linspace(0.0, 10 * cfg.tau_d, 6001)
    traces = {}
    for label, lim in (("unlimited", np.inf), ("limited", cfg.torque_max)):
        tr = integrate(damping_loop(J, k, lim), t, x0, rtol=1e-10, atol=1e-12)
        w = tr.x[:, 4:7]
        th = _nutation_angle(w, J)
        below = np.nonzero(th < np.deg2rad(cfg.threshold_deg))[0]
        # first time after which the angle stays below the threshold
        t_below = np.inf
        if below.size and below[-1] == th.size - 1:
            gaps = np.nonzero(np.diff(below) > 1)[0]
            t_below = float(t[below[gaps[-1] + 1] if gaps.size else below[0]])
        res.add(f"time_below_threshold_{label}", t_below, "s")
        res.add(f"spin_change_rel_{label}", float(abs(w[-1, 2] - Om) / Om), "-")
        traces[label] = (t, np.rad2deg(th), w)
    res.data.update(traces=traces, tau_d=cfg.tau_d, threshold=cfg.threshold_deg)
    return res


def check(result: StudyResult) -> list:
    """Claims of the module docstring."""
    tau = result.data["tau_d"]
    return [
        claim("Jacobian eigenvalues vs analytic transverse dynamics", result["eig_vs_analytic_rel"], "<=", 1e-12, "-"),
        claim("closed-loop real part vs -1/tau_d (relative)", result["eig_real_error_rel"], "<=", 0.02, "-"),
        claim("closed-loop nutation frequency vs design (relative)", result["eig_imag_error_rel"], "<=", 0.02, "-"),
        claim(
            "time to stay below 0.05 deg (unlimited torque)",
            result["time_below_threshold_unlimited"],
            "<=",
            5 * tau,
            "s",
        ),
        claim(
            "time to stay below 0.05 deg (0.2 N m limit)", result["time_below_threshold_limited"], "<=", 5 * tau, "s"
        ),
        claim("spin-rate change (limited torque)", result["spin_change_rel_limited"], "<=", 0.01, "-"),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Nutation angle and transverse rates."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for label, (t, th, w) in result.data["traces"].items():
        axes[0].semilogy(t, th, label=label)
        axes[1].plot(t, np.rad2deg(w[:, 0]), label=f"omega_x {label}")
    axes[0].axhline(result.data["threshold"], color="k", ls="--", lw=0.8, label="threshold")
    axes[0].axvline(5 * result.data["tau_d"], color="r", ls=":", lw=0.8, label="5 tau_d")
    axes[0].set_ylabel("nutation angle [deg]")
    axes[1].set_ylabel("transverse rate [deg/s]")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("active nutation damping")
    fig.tight_layout()
    path = Path(out_dir) / "nutation_damping.png"
    save_figure(fig, path)
    plt.close(fig)
    return [path]
