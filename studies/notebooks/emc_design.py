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
# # Embedded Model Control design, step by step (Canuto et al. 2018, Ch 14)
#
# One attitude axis: inertia ``J = 200 kg m^2``, control period ``T = 0.1 s``, a star tracker of 2 arcsec
# (1 sigma), a random-walk disturbance torque. The truth also has a lightly damped appendage mode at
# 1.5 Hz and 50 ms of latency that the embedded model neglects: the **stability inequality** decides
# whether the design survives them, the **performance inequality** whether it meets the pointing
# requirement. Every step below is a library call you can change; nothing is hidden in a study.

# %%
import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

from emcraft.design.emc import (
    assemble_controller,
    design_control_law,
    design_predictor,
    design_reference_generator,
    embedded_model,
    integrator_chain,
    nominal_plant,
)
from emcraft.design.inequalities import (
    delay_uncertainty,
    performance_inequality,
    resonance_uncertainty,
    stability_inequality,
)
from emcraft.design.plots import plot_performance, plot_sensitivity, plot_stability
from emcraft.design.poles import spread_geometric
from emcraft.design.random import first_guess_bandwidth
from emcraft.design.sensitivity import closed_loop, frequency_grid, loop_sensitivity, predictor_sensitivity
from emcraft.symbolic.model import Model, symbols

ARCSEC = np.pi / 180 / 3600
J, T = 200.0, 0.1  # kg m^2, s
f_mode, zeta, mu, latency = 1.5, 0.005, 0.3, 0.05  # neglected mode [Hz, -, -] and latency [s]
sigma_v = 2.0 * ARCSEC  # star tracker, rad
sigma_dtau = 2e-5  # N m per step: random-walk torque increment
band, req = (1e-3, 0.1), 5.0 * ARCSEC  # Hz; tracking-error ASD requirement [rad/sqrt(Hz)]

S_v = 2 * sigma_v**2 * T  # one-sided PSD of the measurement noise [rad^2/Hz]
S_w = 2 * sigma_dtau**2 * T / T**2  # of the torque derivative [N^2 m^2 s^-2 / Hz]

# %% [markdown]
# ## 1. The embedded model
# The rigid axis $J\ddot\theta = \tau + \tau_d$ written once in CasADi, plus the disturbance dynamics: a
# random walk $d$ entering like the command, and noise on every state (three gains to place).

# %%
x, u, w = symbols("theta omega"), symbols("tau"), symbols("tau_d")
rigid = Model.build("rigid_axis", x=x, u=u, w=w, rhs=ca.vertcat(x[1], (u[0] + w[0]) / J), y=x[0], outputs=["theta_meas"])
em = embedded_model(rigid, T, disturbances=[integrator_chain("d", 1, T)], into={"tau_d": "d"}, noise=["theta", "omega", "d_0"])
print(em)
for k, m in em.matrices().items():
    if k in ("Ad", "Bc", "Hc", "Cc"):
        print(k, "=\n", np.array2string(m, precision=6))

# %% [markdown]
# ## 2. Pole placement: predictor, control law, reference generator
# The first-guess predictor bandwidth balances the two noises (Sec 13.6); the three predictor poles are
# spread geometrically around it, the control poles twice as fast as the predictor's centre.

# %%
f0 = first_guess_bandwidth(S_w / J**2, S_v, 3)
f_pred = spread_geometric(f0, 2.0, 3)
pr = design_predictor(em, f=f_pred)
law = design_control_law(em, f=spread_geometric(2 * f0, 1.5, 2))
rg = design_reference_generator(em, f=spread_geometric(0.5 * f0, 1.5, 2))
ctrl = assemble_controller(pr, law, rg, name="emc_axis")
print(f"first-guess predictor bandwidth: {f0 * 1e3:.2f} mHz; predictor poles at {np.round(f_pred * 1e3, 2)} mHz")
print("predictor gains L =", pr.L.ravel(), " control gains K =", law.K.ravel())
print("requested eigenvalues", np.round(pr.placement.requested, 6))
print("achieved eigenvalues ", np.round(pr.placement.achieved.real, 6))

# %% [markdown]
# ## 3. Sensitivities: S (disturbance rejection) and V = I - S (noise transmission)
# $S$ rises with the slope of the disturbance model order below the bandwidth; $V$ rolls off above it.
# The asymptotes are the design's signature.

# %%
f = frequency_grid(T, 1e-4, 800)
nom = nominal_plant(em)
ls = loop_sensitivity(ctrl, nom, f)
sp = predictor_sensitivity(pr, f)
fig = plot_sensitivity([ls, sp], labels=["whole loop", "predictor"])
print(f"S low-frequency asymptote: order {sp.S_low.order}, coefficient {sp.S_low.coeff:.4g}")

# %% [markdown]
# ## 4. The stability inequality against the neglected dynamics
# $\eta(f) = |V(f)|\,|\partial P(f)| < 1$ at every frequency, with $\partial P$ the fractional model error
# of the appendage mode and of the latency (Sec 14.2).

# %%
unc = [resonance_uncertainty(f_mode, zeta, mu), delay_uncertainty(latency)]
stab = stability_inequality(ls, unc)
print(f"stability inequality: eta = {stab.eta:.3f} at {stab.worst_frequency:.3f} Hz, margin {stab.margin:.3f}")
ls_fast = loop_sensitivity(
    assemble_controller(
        design_predictor(em, f=spread_geometric(6 * f0, 2.0, 3)),
        design_control_law(em, f=spread_geometric(12 * f0, 1.5, 2)),
        rg, name="emc_axis_fast",
    ),
    nom, f,
)  # fmt: skip
stab_fast = stability_inequality(ls_fast, unc)
print(f"predictor 6x faster: eta = {stab_fast.eta:.2f} at {stab_fast.worst_frequency:.3f} Hz (violated: {stab_fast.eta >= 1})")
assert stab.eta < 1 < stab_fast.eta
fig = plot_stability([stab, stab_fast], ["nominal bandwidth", "6x faster"])

# %% [markdown]
# ## 5. The performance inequality
# The tracking-error PSD predicted through the closed loop, from the star-tracker noise and from the
# random-walk torque, against the requirement on the band.

# %%
cl = closed_loop(ctrl, nom)
Hn = cl.freqresp(["n_theta_meas"], ["theta_meas"], f)
Hd = cl.freqresp(["d_0_in"], ["theta_meas"], f)
S_tau = S_w / (2 * np.sin(np.pi * f * T) / T) ** 2
perf = performance_inequality(f, [(Hn, S_v), (Hd, S_tau)], req**2, band)
print(f"tracking performance margin {perf.margin_db:.2f} dB (positive: the requirement holds)")
fig = plot_performance(perf, unit="rad^2/Hz")
plt.show()
