"""Gravity-gradient attitude stability: the Lagrange and DeBra-Delp regions (Canuto et al. 2018, Sec 7.5).

Claim: over a grid of physically realisable inertia ratios ``(kR, kY)`` in ``[-1, 1]^2`` (41 x 41 points;
quick 21 x 21), the eigenvalues of the exact Jacobian (``emcraft.design.linearize``) of the nonlinear
circular-orbit attitude model at the LVLH equilibrium are all on the imaginary axis (``max Re < 1e-9 n``)
exactly where the analytic conditions hold (pitch ``kP > 0``; roll-yaw ``kR kY > 0``,
``1 + 3 kR + kR kY > 4 sqrt(kR kY)``): 100 % agreement away from a 1e-6 band around the boundaries.
The linearized eigenvalues equal the analytic roots of ``s^2 + 3 n^2 kP`` and
``s^4 + n^2 (1 + 3 kR + kR kY) s^2 + 4 n^4 kR kY`` to 1e-9 relative. The GOCE-like inertia (launch,
with products of inertia; x along-track) is pitch unstable (``kP = (I1 - I3)/I2 < 0``), with a real
eigenvalue ``n sqrt(-3 kP)`` (e-folding time of about 9 min at 255 km).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import eigenvalue_distance, linearize
from ..sim.plots import save as save_figure
from ..symbolic.constants import MU_EARTH, R_EARTH
from ..symbolic.rigid_body import (
    gravity_gradient_coefficients,
    gravity_gradient_stability,
    inertia_from_k,
    inertia_params,
    orbital_attitude_model,
)
from .framework import StudyResult, claim, holds
from .goce.data import goce, goce_inertia

NAME = "ch07-gravity-gradient-stability"
CHAPTER = 7
CLAIM = "linearized GG eigenvalues agree with the Lagrange/DeBra-Delp conditions everywhere; GOCE is pitch unstable"

X_EQ = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Config:
    """Grid and orbit.

    Attributes
    ----------
    n_grid : int
        Points per axis of the ``(kR, kY)`` grid.
    altitude_km : float
        Circular-orbit altitude [km].
    boundary_band : float
        Points whose analytic conditions are within this margin of a boundary are not scored.
    """

    n_grid: int = 41
    altitude_km: float = goce("mean_altitude_km")
    boundary_band: float = 1e-6

    @classmethod
    def quick(cls) -> Config:
        """CI variant: 21 x 21 grid."""
        return cls(n_grid=21)


def _margins(kR: float, kP: float, kY: float) -> float:
    b = 1 + 3 * kR + kR * kY
    return min(abs(kP), abs(kR * kY), abs(b), abs(b * b - 16 * kR * kY), abs(kR), abs(kY))


def _analytic_eigs(kR: float, kP: float, kY: float, n: float) -> np.ndarray:
    pitch = np.sqrt(complex(-3 * kP)) * n
    s2 = np.roots([1.0, (1 + 3 * kR + kR * kY) * n**2, 4 * kR * kY * n**4]).astype(complex)
    ry = np.sqrt(s2)
    return np.concatenate([[pitch, -pitch], ry, -ry, [0.0]])


def run(cfg: Config) -> StudyResult:
    """Sweep the inertia-ratio plane, linearize, compare; analyse the GOCE-like inertia."""
    a = R_EARTH + cfg.altitude_km * 1e3
    n = float(np.sqrt(MU_EARTH / a**3))
    model = orbital_attitude_model(orbit_rate=n)
    ks = np.linspace(-1.0, 1.0, cfg.n_grid)
    stable_lin = np.full((cfg.n_grid, cfg.n_grid), np.nan)
    stable_ana = np.full_like(stable_lin, np.nan)
    scored_mask = np.zeros_like(stable_lin, dtype=bool)
    region = np.zeros_like(stable_lin)  # 0 unphysical, 1 unstable, 2 Lagrange, 3 DeBra-Delp
    agree = scored = 0
    eig_err = 0.0
    for i, kR in enumerate(ks):
        for j, kY in enumerate(ks):
            J = inertia_from_k(kR, kY)
            if J is None:
                continue
            kR_, kP_, kY_ = gravity_gradient_coefficients(J)
            st = gravity_gradient_stability(kR_, kP_, kY_)
            ana = st["pitch"] and st["roll_yaw"]
            L = linearize(model, X_EQ, np.zeros(3), p={**inertia_params(J), "n_orb": n})
            ev = np.linalg.eigvals(L.A)
            lin = bool(np.max(ev.real) < 1e-9 * n)
            stable_lin[j, i], stable_ana[j, i] = lin, ana
            region[j, i] = 2 if st["lagrange"] else 3 if st["debra_delp"] else 1
            if _margins(kR_, kP_, kY_) > cfg.boundary_band:
                scored += 1
                scored_mask[j, i] = True
                agree += int(lin == ana)
                eig_err = max(eig_err, eigenvalue_distance(ev, _analytic_eigs(kR_, kP_, kY_, n)) / n)
    # GOCE-like body, with products of inertia
    Jg = goce_inertia("launch")
    kRg, kPg, kYg = gravity_gradient_coefficients(Jg)
    stg = gravity_gradient_stability(kRg, kPg, kYg)
    Lg = linearize(model, X_EQ, np.zeros(3), p={**inertia_params(Jg), "n_orb": n})
    evg = np.linalg.eigvals(Lg.A)
    res = StudyResult()
    res.add("orbit_rate", n, "rad/s", f"circular orbit at {cfg.altitude_km} km")
    res.add("grid_points_scored", scored, "-", "physical points away from the boundaries")
    res.add("agreement_fraction", agree / max(scored, 1), "-", "linearized stability == analytic conditions")
    res.add("eig_error_rel", eig_err, "-", "max |lambda_lin - lambda_analytic| / n over scored points")
    res.add("goce_kR_kP_kY", [kRg, kPg, kYg], "-", "GOCE-like launch inertia")
    res.add("goce_pitch_stable_analytic", float(stg["pitch"]), "bool")
    res.add("goce_max_real_eig", float(np.max(evg.real)), "rad/s", "largest real part of the linearization")
    res.add("goce_efolding_time", float(1.0 / np.max(evg.real)), "s", "1 / max Re(lambda)")
    res.add("goce_pitch_growth_analytic", float(n * np.sqrt(max(-3 * kPg, 0.0))), "rad/s", "n sqrt(-3 kP)")
    res.data.update(
        ks=ks, stable_lin=stable_lin, stable_ana=stable_ana, region=region, scored=scored_mask, goce=(kRg, kYg)
    )
    return res


def check(result: StudyResult) -> list:
    """Claims of the module docstring."""
    growth = result["goce_pitch_growth_analytic"]
    return [
        claim("linearized vs analytic stability agreement", result["agreement_fraction"], ">=", 1.0, "-"),
        claim("linearized vs analytic eigenvalues (relative to n)", result["eig_error_rel"], "<=", 1e-9, "-"),
        holds("GOCE-like inertia pitch unstable (analytic)", result["goce_pitch_stable_analytic"] == 0.0),
        claim(
            "GOCE-like max real eigenvalue vs n sqrt(-3 kP) (relative error)",
            abs(result["goce_max_real_eig"] - growth) / growth,
            "<=",
            1e-3,
            "-",
            "products of inertia perturb the diagonal result slightly",
        ),
    ]


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Stability map in the (kR, kY) plane with the linearized verdicts and the GOCE-like point."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    ks = result.data["ks"]
    region = result.data["region"]
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    cmap = ListedColormap(["#ffffff", "#f4c7c3", "#b7e1cd", "#9fc5e8"])
    ax.pcolormesh(ks, ks, region, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    lin = result.data["stable_lin"]
    KR, KY = np.meshgrid(ks, ks)
    m = (lin == 1) & result.data["scored"]
    ax.plot(KR[m], KY[m], "k.", ms=2.5, label="linearized: stable (off-boundary points)")
    kRg, kYg = result.data["goce"]
    ax.plot([kRg], [kYg], "r*", ms=14, label="GOCE-like (pitch unstable)")
    ax.plot(ks, ks, "k--", lw=0.8, label=r"$k_P = 0$ ($k_R = k_Y$)")
    ax.set_xlabel(r"$k_R = (J_2 - J_3)/J_1$")
    ax.set_ylabel(r"$k_Y = (J_2 - J_1)/J_3$")
    ax.set_title("gravity-gradient stability: green Lagrange, blue DeBra-Delp,\nred unstable, white unphysical")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path = Path(out_dir) / "gg_stability_map.png"
    save_figure(fig, path)
    plt.close(fig)
    return [path]
