# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Pole placement against the requirements: a trade-off sweep (Canuto et al. 2018, Sec 14.3-14.4)
#
# The predictor bandwidth is the EMC designer's main knob. Too slow, and the random-walk disturbance is
# not rejected: the **performance inequality** fails. Too fast, and the star-tracker noise and the
# neglected appendage mode come through $V$: the **stability inequality** fails. Here we sweep the
# bandwidth of the axis of the ``emc_design`` notebook (same numbers), evaluate both inequalities at each
# design, and read off the bandwidths that meet both; then we see how the window closes when the
# pointing requirement tightens.

# %%
import casadi as ca
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter

from emcraft.design.emc import (
    assemble_controller,
    design_control_law,
    design_predictor,
    design_reference_generator,
    embedded_model,
    integrator_chain,
    nominal_plant,
)
from emcraft.design.inequalities import delay_uncertainty, performance_inequality, resonance_uncertainty, stability_inequality
from emcraft.design.poles import spread_geometric
from emcraft.design.random import first_guess_bandwidth
from emcraft.design.sensitivity import closed_loop, frequency_grid, loop_sensitivity
from emcraft.symbolic.model import Model, symbols

ARCSEC = np.pi / 180 / 3600
J, T = 200.0, 0.1
sigma_v, sigma_dtau = 2.0 * ARCSEC, 2e-5
S_v, S_w = 2 * sigma_v**2 * T, 2 * sigma_dtau**2 * T / T**2
band = (1e-3, 0.1)
unc = [resonance_uncertainty(1.5, 0.005, 0.3), delay_uncertainty(0.05)]
x, u, w = symbols("theta omega"), symbols("tau"), symbols("tau_d")
rigid = Model.build("rigid_axis", x=x, u=u, w=w, rhs=ca.vertcat(x[1], (u[0] + w[0]) / J), y=x[0], outputs=["theta_meas"])
em = embedded_model(rigid, T, disturbances=[integrator_chain("d", 1, T)], into={"tau_d": "d"}, noise=["theta", "omega", "d_0"])
nom = nominal_plant(em)
f = frequency_grid(T, 1e-4, 600)
S_tau = S_w / (2 * np.sin(np.pi * f * T) / T) ** 2
f0 = first_guess_bandwidth(S_w / J**2, S_v, 3)


def evaluate(f_pred_centre, req_arcsec):
    """Stability eta and tracking performance margin [dB] of the design with this predictor centre [Hz]."""
    pr = design_predictor(em, f=spread_geometric(f_pred_centre, 2.0, 3))
    law = design_control_law(em, f=spread_geometric(2 * f_pred_centre, 1.5, 2))
    rg = design_reference_generator(em, f=spread_geometric(0.5 * f_pred_centre, 1.5, 2))
    ctrl = assemble_controller(pr, law, rg, name="axis")
    eta = stability_inequality(loop_sensitivity(ctrl, nom, f), unc).eta
    cl = closed_loop(ctrl, nom)
    Hn = cl.freqresp(["n_theta_meas"], ["theta_meas"], f)
    Hd = cl.freqresp(["d_0_in"], ["theta_meas"], f)
    perf = performance_inequality(f, [(Hn, S_v), (Hd, S_tau)], (req_arcsec * ARCSEC) ** 2, band)
    return eta, perf.margin_db


# %% [markdown]
# ## The sweep
# Predictor centre from a quarter to eight times the first-guess bandwidth, requirement 5 arcsec/sqrt(Hz).

# %%
factors = np.geomspace(0.25, 8, 13)
rows = np.array([evaluate(k * f0, 5.0) for k in factors])
eta, margin = rows[:, 0], rows[:, 1]
ok = (eta < 1) & (margin > 0)
print(f"first guess {f0 * 1e3:.1f} mHz; bandwidths meeting both inequalities: "
      f"{', '.join(f'{k * f0 * 1e3:.0f}' for k in factors[ok])} mHz")  # fmt: skip

fig, ax = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
ax[0].loglog(factors * f0 * 1e3, eta, "o-", label=r"$\max_f \eta(f)$")
ax[0].axhline(1.0, color="C3", ls="--", label="stability bound")
ax[0].set_ylabel(r"stability $\eta$ [-]")
ax[1].semilogx(factors * f0 * 1e3, margin, "s-", color="C1", label="tracking margin, 5 arcsec/$\\sqrt{Hz}$")
ax[1].axhline(0.0, color="C3", ls="--", label="requirement")
ax[1].set_ylabel("performance margin [dB]")
ax[1].set_xlabel("predictor centre frequency [mHz]")
for a in ax:
    a.axvspan(factors[ok].min() * f0 * 1e3 if ok.any() else np.nan, factors[ok].max() * f0 * 1e3 if ok.any() else np.nan,
              color="C2", alpha=0.12, label="both hold")  # fmt: skip
    a.legend(loc="upper left", bbox_to_anchor=(1.01, 1))
    a.xaxis.set_minor_formatter(NullFormatter())
ax[0].set_title("predictor bandwidth: performance from below, stability from above")
fig.tight_layout()

# %% [markdown]
# ## Tighter requirements close the window
# The feasible bandwidth range for three requirement levels: a tighter pointing requirement needs a
# faster predictor, until the stability inequality forbids it.

# %%
fig, ax = plt.subplots(figsize=(7.5, 3.2))
for j, req in enumerate((8.0, 5.0, 4.0)):
    m = np.array([evaluate(k * f0, req)[1] for k in factors])
    good = (eta < 1) & (m > 0)
    ax.semilogx(factors * f0 * 1e3, m, "o-", label=f"{req:g} arcsec/$\\sqrt{{Hz}}$")
    span = f"{factors[good].min() * f0 * 1e3:.0f}-{factors[good].max() * f0 * 1e3:.0f} mHz" if good.any() else "none"
    print(f"requirement {req:g} arcsec/sqrt(Hz): feasible predictor centres {span}")
ax.axhline(0.0, color="C3", ls="--")
ax.set_xlabel("predictor centre frequency [mHz]")
ax.set_ylabel("performance margin [dB]")
ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1))
ax.xaxis.set_minor_formatter(NullFormatter())
fig.tight_layout()
plt.show()
