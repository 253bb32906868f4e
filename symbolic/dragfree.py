"""Along-track drag-free control: truth and embedded-model sources (Canuto et al. 2018, Sec 11.2; Canuto,
Automatica 44(7) 2008).

The GOCE-like spacecraft flies drag-free along track: ion thrusters cancel the non-gravitational
acceleration ``a_ng = (F - D) / m`` measured by the accelerometers. Two CasADi Models are written here:

- :func:`drag_free_truth`: the truth along track. States ``v_ng`` (velocity accumulated by the
  non-gravitational acceleration [m/s]), ``F_thr`` (delivered thrust [N], first-order lag with a slew-rate
  limit), ``d_sto`` (stochastic drag acceleration [m/s^2], a leaky random walk whose amplitude spectral
  density falls as ``1/f`` above the leak frequency). The deterministic drag is a mean plus harmonics at
  one and two times the orbital frequency (density varies with latitude and local time).
- :func:`drag_free_controllable`: the controllable dynamics of the embedded model, ``dv/dt = F/m + d_k``
  with one disturbance input per disturbance component (``d_chain``, ``d_orb1``, ``d_orb2``), so the
  disturbance dynamics (integrator chain + orbital oscillators) attach with ``embedded_model(...,
  into=...)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .errors import ModelError
from .model import Model, symbols

TRUTH_PARAMS = ("mass", "drag_mean", "drag_h1", "drag_h2", "drag_phase2", "n_orb", "tau_thr", "slew_max", "tau_leak")


def drag_free_truth(
    *,
    mass: float,
    drag_mean: float,
    n_orb: float,
    drag_h1: float = 0.3,
    drag_h2: float = 0.1,
    drag_phase2: float = 0.7,
    tau_thr: float = 0.05,
    slew_max: float = 2.5e-3,
    tau_leak: float = 1600.0,
    name: str = "dragfree_truth",
) -> Model:
    """Truth along-track non-gravitational dynamics with an ion-thruster lag and slew limit.

    Parameters
    ----------
    mass : float
        Spacecraft mass [kg].
    drag_mean : float
        Mean drag force [N] (``rho v^2 Cd A / 2``).
    n_orb : float
        Orbital rate [rad/s].
    drag_h1, drag_h2 : float
        Relative amplitudes of the drag harmonics at ``n`` and ``2 n`` [-].
    drag_phase2 : float
        Phase of the second harmonic [rad].
    tau_thr : float
        Thruster time constant [s].
    slew_max : float
        Thrust slew-rate limit [N/s] (GOCE T5: 2.5 mN/s).
    tau_leak : float
        Correlation time of the stochastic drag [s]: its ASD is flat below ``1/(2 pi tau_leak)`` and falls
        as ``1/f`` above.
    name : str

    Returns
    -------
    Model
        Continuous. States ``v_ng, F_thr, d_sto``; input ``F_act`` [N] (the command after range and resolution);
        disturbance ``w_drag`` [m/s^3] (white, the stochastic drag's driver); outputs ``v_ng`` [m/s],
        ``a_ng`` [m/s^2] (non-gravitational acceleration, the drag-free residual), ``F_thr`` [N],
        ``drag_acc`` [m/s^2] (drag deceleration), ``zero_y, zero_z`` (cross-track accelerometer inputs).

    Notes
    -----
    ``a_ng = (F_thr - D(t)) / m - d_sto``, ``D(t) = D0 (1 + h1 sin(n t) + h2 sin(2 n t + phi2))``,
    ``dF/dt = clip((F_act - F)/tau, -slew, slew)``, ``d d_sto/dt = -d_sto / tau_leak + w``.
    Canuto et al. (2018), Sec 11.2; GOCE figures in ``studies/goce/data/goce.json``.
    """
    for arg, v in (
        ("mass", mass),
        ("drag_mean", drag_mean),
        ("n_orb", n_orb),
        ("tau_thr", tau_thr),
        ("slew_max", slew_max),
        ("tau_leak", tau_leak),
    ):
        if not np.isfinite(v) or v <= 0:
            raise ModelError(f"{arg}: expected a positive finite value, got {v}")
    t = ca.SX.sym("t")
    x = symbols("v_ng F_thr d_sto")
    u = symbols("F_act")
    w = symbols("w_drag")
    p = symbols(TRUTH_PARAMS)
    m, D0, h1, h2, ph2, n, tau, slew, tl = (p[i] for i in range(len(TRUTH_PARAMS)))
    D = D0 * (1 + h1 * ca.sin(n * t) + h2 * ca.sin(2 * n * t + ph2))
    a_ng = (x[1] - D) / m - x[2]
    Fdot = ca.fmin(ca.fmax((u[0] - x[1]) / tau, -slew), slew)
    rhs = ca.vertcat(a_ng, Fdot, -x[2] / tl + w[0])
    y = ca.vertcat(x[0], a_ng, x[1], D / m + x[2], 0, 0)
    defaults = dict(
        zip(TRUTH_PARAMS, (mass, drag_mean, drag_h1, drag_h2, drag_phase2, n_orb, tau_thr, slew_max, tau_leak))
    )
    units = {"v_ng": "m/s", "a_ng": "m/s^2", "F_thr": "N", "d_sto": "m/s^2", "drag_acc": "m/s^2", "F_act": "N"}
    return Model.build(
        name, t=t, x=x, u=u, w=w, p=p, rhs=rhs, y=y,
        outputs=["v_ng", "a_ng", "F_thr", "drag_acc", "zero_y", "zero_z"], defaults=defaults, units=units,
    )  # fmt: skip


def drag_free_controllable(mass: float, name: str = "dragfree_em") -> Model:
    """Controllable dynamics of the drag-free embedded model: ``dv/dt = F_cmd / m + d_chain + d_orb1 + d_orb2``.

    Parameters
    ----------
    mass : float
        Mass [kg] (nominal).
    name : str

    Returns
    -------
    Model
        Continuous, state ``v_ng`` [m/s], input ``F_cmd`` [N], disturbance inputs ``d_chain, d_orb1,
        d_orb2`` [m/s^2], output ``v_meas`` (the accumulated accelerometer increments). Canuto (2008).
    """
    if not np.isfinite(mass) or mass <= 0:
        raise ModelError(f"mass: expected a positive mass [kg], got {mass}")
    x = symbols("v_ng")
    u = symbols("F_cmd")
    w = symbols("d_chain d_orb1 d_orb2")
    return Model.build(
        name, x=x, u=u, w=w, rhs=u[0] / mass + w[0] + w[1] + w[2], y=x, outputs=["v_meas"],
        units={"v_ng": "m/s", "v_meas": "m/s", "F_cmd": "N"},
    )  # fmt: skip


def velocity_accumulator(T: float, name: str = "dv_accumulator") -> Model:
    """Discrete accumulator of accelerometer velocity increments: ``c(i+1) = c(i) + dv(i)``, output ``c(i)``.

    Parameters
    ----------
    T : float
        Period [s].

    Returns
    -------
    Model
        Discrete; state ``v_acc`` [m/s], input ``dv_in`` [m/s] (wire it to ``dy_meas_x``), output
        ``v_meas`` [m/s]. Composed after
        the accelerometer error model (``ErrorModel.model``) it gives the measured accumulated velocity
        the embedded model predicts. Canuto et al. (2018), Sec 8.4 (integrated measurements).
    """
    c = symbols("v_acc")
    dv = symbols("dv_in")
    return Model.build(name, x=c, u=dv, rhs=c + dv, y=c, outputs=["v_meas"], kind="discrete", T=float(T))


__all__ = ["TRUTH_PARAMS", "drag_free_truth", "drag_free_controllable", "velocity_accumulator"]
