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
# # Thruster layout and propellant-optimal distribution, step by step (Canuto et al. 2018, Sec 9.3)
#
# Eight proportional micro-thrusters at the corners of a box (half-sizes ``a, b, c``), each pointing along
# a Walsh pattern of one direction ``(alpha, beta, gamma)``: the thrust-to-wrench matrix ``B`` (6 x 8)
# maps thrusts ``u`` [N] to the body force [N] and torque [N m]. We
#
# 1. build ``B`` for one geometry and check the Walsh property (``B B^T`` diagonal);
# 2. write the propellant-optimal distribution as a linear program in cvxpy, solve it with Clarabel and
#    compare it with the exact runtime law that flies (``emcraft.symbolic.allocation.Allocator``);
# 3. measure a layout by the largest thrust it needs over the requirement set (an LP per vertex of the
#    demand box), sweep the box length and the direction by hand, and compare with the convex synthesis
#    ``emcraft.design.layout.synthesize_walsh_layout``.

# %%
import itertools

import cvxpy as cp
import matplotlib.pyplot as plt
import numpy as np

from emcraft.design.layout import BoxSet, synthesize_walsh_layout, verify_layout
from emcraft.symbolic.allocation import Allocator
from emcraft.symbolic.thrusters import walsh_layout

u_min, u_max = 10e-6, 1000e-6  # N: bias thrust and maximum of each thruster
force = BoxSet([0.2e-3, 0.4e-3, 0.4e-3])  # N, half-widths of the force requirement box
torque = BoxSet([0.1e-3, 0.5e-3, 0.5e-3])  # N m

# %% [markdown]
# ## 1. One geometry and its wrench matrix

# %%
arm = np.array([2.0, 0.25, 0.45])  # m: box half-sizes a, b, c (a hand-picked first guess)
direction = np.array([0.45, 0.7, 0.55])
direction /= np.linalg.norm(direction)
lay = walsh_layout(arm, direction, u_min, u_max)
B = lay.B
np.set_printoptions(precision=3, suppress=True)
print("B (rows: F_x F_y F_z tau_x tau_y tau_z) =\n", B)
print("B B^T diagonal:", np.allclose(B @ B.T, np.diag(np.diag(B @ B.T))))

fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
r, d = lay.r_B, lay.d_B
for k in range(8):
    for a_, (i, j) in zip(ax, ((0, 1), (0, 2))):
        a_.plot(r[k, i], r[k, j], "ko", ms=4)
        a_.arrow(r[k, i], r[k, j], 0.3 * d[k, i], 0.3 * d[k, j], head_width=0.04, color="C0")
        a_.annotate(str(k + 1), (r[k, i], r[k, j]), textcoords="offset points", xytext=(4, 4), fontsize=7)
for a_, lab in zip(ax, ("y [m]", "z [m]")):
    a_.set_xlabel("x [m]")
    a_.set_ylabel(lab)
ax[0].set_title("thrusters seen from +z (arrows: thrust direction)")
ax[1].set_title("seen from -y")
fig.tight_layout()

# %% [markdown]
# ## 2. Propellant-optimal distribution as a linear program
# Minimise the total thrust (propellant flow is proportional to it) subject to delivering the demanded
# wrench exactly and to the thrust range: $\min_u \mathbf{1}^T u$ s.t. $B u = v$, $u_{min} \le u \le u_{max}$.

# %%
v = np.r_[0.1e-3, -0.2e-3, 0.3e-3, 0.05e-3, -0.3e-3, 0.2e-3]  # [N; N m]
u = cp.Variable(8, name="u")
demand = cp.Parameter(6, name="v")
lp = cp.Problem(cp.Minimize(cp.sum(u)), [B @ u == demand, u >= u_min, u <= u_max])
print(lp)
demand.value = v
lp.solve(solver=cp.CLARABEL)
print("status", lp.status, " total thrust", round(lp.value * 1e6, 3), "uN")
u_cvx = u.value

alloc = Allocator.from_layout(lay)
u_lp = np.asarray(alloc(v, "propellant")[0]).ravel()  # the exact runtime law (what flies)
u_bias = np.asarray(alloc(v, "bias")[0]).ravel()  # pseudo-inverse + common bias
rel = np.abs(u_lp - u_cvx).max() / np.abs(u_cvx).max()
print(f"runtime vs cvxpy: {rel:.2e} relative; totals: LP {u_lp.sum() * 1e6:.2f} uN, bias law {u_bias.sum() * 1e6:.2f} uN")
assert rel < 1e-5 and u_lp.sum() <= u_bias.sum() + 1e-12

fig, ax = plt.subplots(figsize=(7, 3))
k = np.arange(1, 9)
ax.bar(k - 0.2, u_bias * 1e6, width=0.4, label="bias law (pseudo-inverse)")
ax.bar(k + 0.2, u_lp * 1e6, width=0.4, label="propellant-optimal LP")
ax.axhline(u_min * 1e6, color="0.3", ls=":", lw=0.8, label="bias thrust $u_{min}$")
ax.set_xlabel("thruster")
ax.set_ylabel(r"thrust [$\mu$N]")
ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1))
ax.set_title("one demand, two distribution laws")
fig.tight_layout()

# %% [markdown]
# The LP is a parametric (DPP) problem: re-solving it for 200 random demands of the requirement box shows
# what the runtime law saves over the bias law along a whole demand history.

# %%
rng = np.random.default_rng(0)
V = np.hstack([force.sample(200, rng), torque.sample(200, rng)])
sums = []
for vk in V:
    demand.value = vk
    lp.solve(solver=cp.CLARABEL)
    sums.append((lp.value, np.asarray(alloc(vk, "bias")[0]).sum()))
sums = np.array(sums) * 1e6
print(f"mean total thrust: LP {sums[:, 0].mean():.1f} uN, bias law {sums[:, 1].mean():.1f} uN "
      f"({100 * (1 - sums[:, 0].mean() / sums[:, 1].mean()):.1f} % propellant saved)")  # fmt: skip

# %% [markdown]
# ## 3. The largest thrust a layout needs, and the synthesis
# Over a box requirement set the worst demand is a vertex (the LP value is convex in the demand), so the
# peak thrust of a layout is the largest of 64 LPs $\min t$ s.t. $B u = v_j$, $u_{min} \le u \le t$.

# %%
verts = np.array(list(itertools.product(*[(-h, h) for h in np.r_[force.half_widths, torque.half_widths]])))
t = cp.Variable(name="peak")
Bp = cp.Parameter((6, 8), name="B")
peak_lp = cp.Problem(cp.Minimize(t), [Bp @ u == demand, u >= u_min, u <= t])


def peak_thrust(arm, direction):
    """Largest thrust [N] over the vertices of the requirement box for the Walsh layout (arm, direction)."""
    Bp.value = walsh_layout(arm, direction / np.linalg.norm(direction), u_min, 10.0).B
    worst = 0.0
    for vj in verts:
        demand.value = vj
        peak_lp.solve(solver=cp.CLARABEL)
        worst = max(worst, peak_lp.value)
    return worst


print(f"this geometry needs up to {peak_thrust(arm, direction) * 1e6:.1f} uN")
lengths = np.linspace(0.5, 2.5, 9)
peaks = [peak_thrust(np.r_[a, arm[1], arm[2]], direction) for a in lengths]
design = synthesize_walsh_layout(force, torque, u_min, u_max, r_max=(2.5, 0.45, 0.45), r_min=(0.5, 0.2, 0.2), n_grid=4)
print("synthesis: arm", np.round(design.arm_B, 3), "direction", np.round(design.dir_B, 3),
      f"worst-case largest thrust {design.u_peak * 1e6:.1f} uN")  # fmt: skip
check = peak_thrust(design.arm_B, design.dir_B)
print(f"vertex LPs on the synthesised layout: {check * 1e6:.1f} uN")
assert abs(check - design.u_peak) <= 1e-3 * design.u_peak  # two formulations, one number

fig, ax = plt.subplots(figsize=(8, 3.6))
ax.plot(lengths, np.array(peaks) * 1e6, "o-", label="hand sweep of a (b, c and direction of step 1)")
ax.axhline(design.u_peak * 1e6, color="C2", ls="--", label="convex synthesis (arm and direction free)")
ax.axhline(u_max * 1e6, color="C3", ls=":", label="$u_{max}$")
ax.set_xlabel("box half-length a [m]")
ax.set_ylabel(r"largest thrust needed [$\mu$N]")
ax.legend(loc="upper right")
ax.set_title("the requirement set sets the thrust: longer arms need less for the torques")
fig.tight_layout()

# %% [markdown]
# ## Verification by sampling the requirement set

# %%
ver = verify_layout(design.layout, force, torque, n_samples=2000)
print(ver)
assert ver.all_met
print(f"worst-case largest thrust {design.u_peak * 1e6:.1f} uN; runtime vs cvxpy {rel:.1e}")
