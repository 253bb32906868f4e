"""Ch 5: HCW feedback that decouples radial and along-track motion (GOCE-like 255 km reference orbit).

Design (``emcraft.design.hcw.hcw_decoupled_feedback``): cancel the HCW coupling terms (``2 n yd``,
``-2 n xd``) and the radial gravity gradient ``3 n^2 x``, then close each axis as a double integrator with
PD gains: radial ``omega = 10 n``, along-track ``omega = 5 n``, cross-track ``omega = 7 n``, damping
``1/sqrt(2)``. Claims, all with numbers:

- the closed-loop poles of ``A - B K`` equal the designed ones (relative error <= 1e-9), and so do the poles
  of the exact linearization (``emcraft.design.linearize``) of the *nonlinear* relative two-body model in
  closed loop (<= 1e-6);
- decoupling: in a simulation of the nonlinear relative motion (exact two-body, 255 km), a 100 m radial
  offset does not move the spacecraft along-track (exactly: ``y = 0`` is invariant), and a 100 m
  along-track offset moves it radially by less than 1e-3 of the offset (only the second-order term
  ``3/2 n^2 y^2 / r0`` remains, measured 1.4e-7 of the offset); the same PD gains without the decoupling terms give a
  cross-coupling above 10 % of the offset (measured ~17 %);
- the radial offset decays below 1e-3 of its initial value within 8 designed time constants
  ``1 / (zeta omega)`` (envelope ``exp(-8) = 3.4e-4``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..design.hcw import hcw_decoupled_feedback
from ..design.linearize import linearize
from ..sim.integrate import integrate
from ..sim.plots import save as save_figure
from ..symbolic.constants import MU_EARTH, R_EARTH
from ..symbolic.model import Model
from ..symbolic.relative import relative_two_body_model
from .framework import StudyResult, claim

NAME = "ch05-hcw-feedback"
CHAPTER = 5
CLAIM = "decoupled HCW feedback: poles as designed (1e-9), radial step -> along-track < 1e-3 of it (nonlinear sim) vs > 10 % without decoupling"


@dataclass(frozen=True)
class Config:
    """Study settings.

    Attributes
    ----------
    alt : float
        Reference orbit altitude [m].
    w_radial, w_along, w_cross : float
        Closed-loop natural frequencies as multiples of the orbital rate ``n``.
    zeta : float
        Damping.
    offset : float
        Initial radial offset [m].
    n_time_constants : float
        Simulated span in radial time constants ``1 / (zeta omega_radial)``.
    n_grid : int
        Output points.
    """

    alt: float = 255e3
    w_radial: float = 10.0
    w_along: float = 5.0
    w_cross: float = 7.0
    zeta: float = 0.7071067811865476
    offset: float = 100.0
    n_time_constants: float = 16.0
    n_grid: int = 801

    @classmethod
    def quick(cls) -> Config:
        """CI variant: fewer output points (same physics)."""
        return cls(n_grid=201)


def _closed_loop(model: Model, K: np.ndarray, name: str) -> Model:
    s = model.symbolic()
    u = -ca.mtimes(ca.DM(K), s["x"])
    rhs = model.f(s["t"], s["x"], u, s["w"], s["p"])
    return Model.build(
        name, x=s["x"], w=s["w"], p=s["p"], t=s["t"], rhs=rhs, defaults=dict(zip(model.params, model.defaults))
    )


def run(cfg: Config) -> StudyResult:
    """Design, check the poles, simulate the nonlinear relative motion with and without decoupling."""
    r0 = R_EARTH + cfg.alt
    n = np.sqrt(MU_EARTH / r0**3)
    fb = hcw_decoupled_feedback(n, cfg.w_radial * n, cfg.w_along * n, cfg.w_cross * n, zeta=cfg.zeta)
    naive = hcw_decoupled_feedback(n, cfg.w_radial * n, cfg.w_along * n, cfg.w_cross * n, zeta=cfg.zeta, decouple=False)
    designed = np.sort_complex(fb.poles)
    ev = np.sort_complex(np.linalg.eigvals(fb.A_cl))
    pole_err = float(np.max(np.abs(ev - designed) / np.abs(designed)))
    ev_naive = np.sort_complex(np.linalg.eigvals(naive.A_cl))
    naive_shift = float(np.max(np.abs(ev_naive - designed) / np.abs(designed)))

    rel = relative_two_body_model(r0)
    cl = _closed_loop(rel, fb.K, "hcw_decoupled_cl")
    cl_naive = _closed_loop(rel, naive.K, "hcw_naive_cl")
    lin = linearize(cl)
    ev_lin = np.sort_complex(np.linalg.eigvals(lin.A))
    lin_err = float(np.max(np.abs(ev_lin - designed) / np.abs(designed)))

    tau = 1.0 / (cfg.zeta * cfg.w_radial * n)
    t = np.linspace(0.0, cfg.n_time_constants * tau, cfg.n_grid)
    x0 = np.array([cfg.offset, 0, 0, 0, 0, 0])
    tr = integrate(cl, t, x0, rtol=1e-12, atol=1e-12)
    tn = integrate(cl_naive, t, x0, rtol=1e-12, atol=1e-12)
    along_dec = float(np.max(np.abs(tr.x[:, 1])))
    along_naive = float(np.max(np.abs(tn.x[:, 1])))
    # the other direction: an along-track offset; only the second-order term 3/2 n^2 y^2 / r0 reaches x
    y0 = np.array([0, cfg.offset, 0, 0, 0, 0])
    ty = integrate(cl, t, y0, rtol=1e-12, atol=1e-12)
    tyn = integrate(cl_naive, t, y0, rtol=1e-12, atol=1e-12)
    radial_dec = float(np.max(np.abs(ty.x[:, 0])))
    radial_naive = float(np.max(np.abs(tyn.x[:, 0])))
    k8 = np.searchsorted(t, 8 * tau)
    radial_after = float(np.max(np.abs(tr.x[k8:, 0]))) / cfg.offset

    res = StudyResult()
    res.add("orbital_rate", n, "rad/s")
    res.add("pole_error_rel", pole_err, "-", "eig(A - B K) vs designed")
    res.add("pole_error_linearized_nonlinear_rel", lin_err, "-", "linearize(nonlinear closed loop) vs designed")
    res.add("pole_shift_without_decoupling_rel", naive_shift, "-", "same PD gains without the cancellation")
    res.add("along_track_peak_decoupled_m", along_dec, "m", f"after a {cfg.offset:g} m radial offset")
    res.add("along_track_peak_naive_m", along_naive, "m")
    res.add("radial_peak_decoupled_m", radial_dec, "m", f"after a {cfg.offset:g} m along-track offset")
    res.add("radial_peak_naive_m", radial_naive, "m")
    res.add("coupling_ratio_decoupled", max(along_dec, radial_dec) / cfg.offset, "-", "worst of both directions")
    res.add("coupling_ratio_naive", max(along_naive, radial_naive) / cfg.offset, "-")
    res.add("radial_residual_after_8tau", radial_after, "-", "max |x| / x0 after 8 time constants")
    res.add("K", fb.K.tolist(), "1/s^2, 1/s", "gain rows ux, uy, uz over (x, y, z, xd, yd, zd)")
    res.data.update(
        t=t, x=tr.x, x_naive=tn.x, xy=ty.x, xy_naive=tyn.x, designed=designed, ev=ev, ev_naive=ev_naive, tau=tau
    )
    return res


def check(result: StudyResult) -> list:
    """Poles as designed; decoupling by simulation; settling."""
    return [
        claim("closed-loop poles equal the designed ones", result["pole_error_rel"], "<=", 1e-9, "-"),
        claim(
            "linearized nonlinear closed loop has the designed poles",
            result["pole_error_linearized_nonlinear_rel"],
            "<=",
            1e-6,
            "-",
        ),
        claim(
            "cross-coupling / offset, decoupled (nonlinear sim, both directions)",
            result["coupling_ratio_decoupled"],
            "<=",
            1e-3,
            "-",
        ),
        claim(
            "cross-coupling / offset without decoupling",
            result["coupling_ratio_naive"],
            ">=",
            0.1,
            "-",
            "shows that the decoupling terms are needed",
        ),
        claim(
            "radial residual after 8 time constants",
            result["radial_residual_after_8tau"],
            "<=",
            1e-3,
            "-",
            "envelope exp(-8) = 3.4e-4",
        ),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Responses with and without decoupling; pole map."""
    import matplotlib.pyplot as plt

    d = result.data
    th = d["t"] / 60.0
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.8))
    axs[0].plot(th, d["x"][:, 0], label="radial x (decoupled)")
    axs[0].plot(th, d["x"][:, 1], label="along-track y (decoupled)")
    axs[0].plot(th, d["x_naive"][:, 0], "--", label="radial x (no decoupling)")
    axs[0].plot(th, d["x_naive"][:, 1], "--", label="along-track y (no decoupling)")
    axs[0].set_xlabel("time [min]")
    axs[0].set_ylabel("relative position [m]")
    axs[0].legend(fontsize=7)
    axs[0].set_title("100 m radial offset, nonlinear relative motion", fontsize=9)
    axs[1].semilogy(th, np.abs(d["xy"][:, 0]) + 1e-12, label="|x| decoupled")
    axs[1].semilogy(th, np.abs(d["xy_naive"][:, 0]) + 1e-12, "--", label="|x| no decoupling")
    axs[1].semilogy(th, np.abs(d["xy"][:, 1]) + 1e-12, ":", label="|y| decoupled")
    axs[1].set_xlabel("time [min]")
    axs[1].set_ylabel("|relative position| [m]")
    axs[1].set_title("100 m along-track offset: radial response", fontsize=9)
    axs[1].legend(fontsize=7)
    n = result["orbital_rate"]
    for ev, mk, lab in (
        (d["designed"], "o", "designed"),
        (d["ev"], "x", "A - BK decoupled"),
        (d["ev_naive"], "+", "no decoupling"),
    ):
        axs[2].plot(
            ev.real / n, ev.imag / n, mk, ms=9 if mk == "o" else 7, mfc="none" if mk == "o" else None, label=lab
        )
    axs[2].set_xlabel("Re / n")
    axs[2].set_ylabel("Im / n")
    axs[2].grid(True, alpha=0.3)
    axs[2].legend(fontsize=7)
    axs[2].set_title("closed-loop poles (units of n)", fontsize=9)
    fig.tight_layout()
    path = Path(out_dir) / "ch05_hcw_feedback.png"
    save_figure(fig, path)
    plt.close(fig)
    return [path]
