"""Propulsion basics and reliability figures (Canuto et al. 2018, Sec 9.1-9.2).

- Tsiolkovsky: ``dv = Isp g0 ln(m0 / mf)``; exhaust speed ``c = Isp g0``; mass flow ``mdot = F / c``;
  propellant for a delta-V ``m_p = m0 (1 - exp(-dv / c))``; burn time ``m_p / mdot``.
- Delta-V budgets: a list of manoeuvres with a margin, turned into propellant with the rocket equation
  applied in sequence (each manoeuvre starts with the mass left by the previous one).
- Reliability with constant failure rate ``lambda`` [1/s]: ``R(t) = exp(-lambda t)``; series ``prod R_i``;
  parallel (active redundancy) ``1 - prod (1 - R_i)``; k-out-of-n identical units
  ``sum_{i>=k} C(n, i) R^i (1 - R)^(n - i)``; MTTF ``1 / lambda``.

- Electric propulsion (Sec 9.2): the jet power ``F c / 2`` is a fraction ``eta`` (total efficiency) of the
  electric power, so ``F = 2 eta P / (Isp g0)``: at a given power, thrust trades against specific impulse;
  a thruster throttles between ``P_min`` and ``P_max`` (thrust proportional to the power at fixed ``Isp``
  and efficiency), off below ``P_min``.
- ON-OFF thrusters (Sec 9.2): a thruster of thrust ``F_on`` delivers a demanded mean thrust by modulation.
  Pulse-width modulation (PWM) fires ``tau = T_p F_d / F_on`` in each period ``T_p``, clipped to ``[0, T_p]``;
  on-times below the minimum on-time ``tau_min`` (minimum impulse bit ``I_bit = F_on tau_min``) are not
  fired. The pulse-width pulse-frequency modulator (PWPF) is a first-order filter ``tau_m x' = K_m (r - y) -
  x`` driving a Schmitt trigger (on above ``U_on``, off below ``U_off``); for a constant input ``r`` (in units
  of ``F_on``) the filter relaxes exponentially between the thresholds, so ``T_on = tau_m ln((U_on - K_m (r -
  1)) / (U_off - K_m (r - 1)))``, ``T_off = tau_m ln((K_m r - U_off) / (K_m r - U_on))`` and the duty cycle
  ``T_on / (T_on + T_off)`` follows ``r`` (:func:`pwpf_static`). Each pulse costs, besides the ideal
  propellant ``F_on t_on / (Isp g0)``, a fixed waste (valve opening/closing transients), so modulation costs
  propellant in proportion to the number of pulses (:func:`pulse_propellant`).

Scalar functions accept floats or numpy arrays (element-wise) and CasADi expressions.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import casadi as ca
import numpy as np

from .arrays import check_finite, is_casadi
from .constants import G0
from .errors import InputError
from .model import Model, symbols


def _positive(name: str, x, allow_zero: bool = False) -> np.ndarray:
    a = check_finite(name, x)
    bad = a < 0 if allow_zero else a <= 0
    if np.any(bad):
        raise InputError(f"{name}: expected values {'>= 0' if allow_zero else '> 0'}, got {a[bad].ravel()[0]:g}")
    return a


def exhaust_velocity(isp):
    """Effective exhaust speed ``c = Isp g0`` [m/s] from the specific impulse ``isp`` [s] (g0 = 9.80665)."""
    return isp * G0 if is_casadi(isp) else _positive("isp", isp) * G0


def delta_v(isp, m0, mf):
    """Tsiolkovsky delta-V ``Isp g0 ln(m0 / mf)`` [m/s].

    Parameters
    ----------
    isp : float or array_like
        Specific impulse [s], ``> 0``.
    m0, mf : float or array_like
        Initial and final mass [kg], ``m0 >= mf > 0``.

    Returns
    -------
    float or numpy.ndarray or casadi
        Delta-V [m/s]. Canuto et al. (2018), Sec 9.2.
    """
    if any(is_casadi(a) for a in (isp, m0, mf)):
        return isp * G0 * ca.log(m0 / mf)
    i, a, b = _positive("isp", isp), _positive("m0", m0), _positive("mf", mf)
    if np.any(b > a):
        raise InputError("mf: the final mass cannot exceed the initial mass m0 (mass is expelled, not gained)")
    return i * G0 * np.log(a / b)


def propellant_mass(dv, m0, isp):
    """Propellant for a delta-V from initial mass ``m0``: ``m0 (1 - exp(-dv / (Isp g0)))`` [kg].

    Parameters
    ----------
    dv : float or array_like
        Delta-V [m/s], ``>= 0``.
    m0 : float or array_like
        Initial mass [kg].
    isp : float or array_like
        Specific impulse [s].
    """
    if any(is_casadi(a) for a in (dv, m0, isp)):
        return m0 * (1 - ca.exp(-dv / (isp * G0)))
    d, a, i = _positive("dv", dv, True), _positive("m0", m0), _positive("isp", isp)
    return a * -np.expm1(-d / (i * G0))


def mass_flow(thrust, isp):
    """Mass flow ``F / (Isp g0)`` [kg/s] of a thruster of thrust ``thrust`` [N] and specific impulse [s]."""
    if is_casadi(thrust) or is_casadi(isp):
        return thrust / (isp * G0)
    return _positive("thrust", thrust, True) / exhaust_velocity(isp)


def burn_time(dv, m0, thrust, isp):
    """Burn time [s] of a constant-thrust manoeuvre: propellant mass / mass flow."""
    return propellant_mass(dv, m0, isp) / mass_flow(thrust, isp)


@dataclass(frozen=True)
class DeltaVBudget:
    """A delta-V budget turned into propellant.

    Attributes
    ----------
    items : tuple of (str, float)
        Manoeuvres and their delta-V [m/s] (before margin).
    margin : float
        Relative margin applied to every item (0.1 = 10 %).
    dv_total : float
        Sum with margin [m/s].
    propellant : float
        Propellant mass [kg] (rocket equation in sequence).
    per_item : tuple of float
        Propellant per item [kg].
    m_final : float
        Mass after the budget [kg].
    """

    items: tuple
    margin: float
    dv_total: float
    propellant: float
    per_item: tuple
    m_final: float


def delta_v_budget(items, m0: float, isp: float, margin: float = 0.0) -> DeltaVBudget:
    """Propellant of a sequence of manoeuvres.

    Parameters
    ----------
    items : mapping or sequence of (str, float)
        ``{"orbit raising": 120.0, ...}`` delta-V [m/s], in flight order.
    m0 : float
        Wet mass at the start [kg].
    isp : float
        Specific impulse [s].
    margin : float
        Relative margin ``>= 0`` on every delta-V.

    Returns
    -------
    DeltaVBudget
        Canuto et al. (2018), Sec 9.2. The total propellant equals the rocket equation for the summed
        delta-V (exponentials compose); the per-item split depends on the order.
    """
    pairs = tuple(items.items()) if hasattr(items, "items") else tuple(tuple(p) for p in items)
    if not pairs:
        raise InputError("items: expected at least one (name, delta-V [m/s]) pair")
    _positive("margin", margin, True)
    m = float(_positive("m0", m0))
    per = []
    for name, dv in pairs:
        dvm = float(_positive(f"items[{name!r}]", dv, True)) * (1 + margin)
        mp = float(propellant_mass(dvm, m, isp))
        per.append(mp)
        m -= mp
    total = sum(float(dv) for _, dv in pairs) * (1 + margin)
    return DeltaVBudget(pairs, float(margin), total, float(sum(per)), tuple(per), m)


def reliability(failure_rate, t):
    """Survival probability ``exp(-lambda t)`` with constant failure rate ``lambda`` [1/s] over ``t`` [s]."""
    if is_casadi(failure_rate) or is_casadi(t):
        return ca.exp(-failure_rate * t)
    return np.exp(-_positive("failure_rate", failure_rate, True) * _positive("t", t, True))


def _prob(name: str, r) -> np.ndarray:
    a = check_finite(name, r)
    if np.any((a < 0) | (a > 1)):
        raise InputError(f"{name}: a reliability is a probability in [0, 1], got {a.ravel()}")
    return a


def series(*r) -> float:
    """Reliability of units in series (all needed): ``prod R_i``."""
    return float(np.prod([_prob("r", x) for x in r]))


def parallel(*r) -> float:
    """Reliability of active redundancy (any one suffices): ``1 - prod (1 - R_i)``."""
    return float(1 - np.prod([1 - _prob("r", x) for x in r]))


def k_out_of_n(r: float, k: int, n: int) -> float:
    """Reliability of ``n`` identical units of reliability ``r`` when ``k`` must work.

    ``sum_{i=k}^{n} C(n, i) r^i (1 - r)^(n - i)``; ``k = n`` is series, ``k = 1`` is parallel.
    """
    rr = float(_prob("r", r))
    if not (int(k) == k and int(n) == n and 0 <= k <= n):
        raise InputError(f"k, n: expected integers 0 <= k <= n, got k = {k}, n = {n}")
    return float(sum(comb(int(n), i) * rr**i * (1 - rr) ** (int(n) - i) for i in range(int(k), int(n) + 1)))


def mttf(failure_rate: float) -> float:
    """Mean time to failure ``1 / lambda`` [s] of a constant-rate unit."""
    lam = float(_positive("failure_rate", failure_rate))
    return 1.0 / lam


FIT = 1e-9 / 3600.0
"""One FIT (failure in time) = one failure per 1e9 device-hours, in 1/s."""


def electric_thrust(power, isp, efficiency):
    """Thrust ``F = 2 eta P / (Isp g0)`` [N] of an electric thruster (Canuto et al. 2018, Sec 9.2).

    Parameters
    ----------
    power : float or array_like or casadi
        Electric input power [W], ``>= 0``.
    isp : float or array_like
        Specific impulse [s], ``> 0``.
    efficiency : float or array_like
        Total efficiency ``eta = F c / (2 P)`` in ``(0, 1]``.
    """
    if any(is_casadi(a) for a in (power, isp, efficiency)):
        return 2 * efficiency * power / (isp * G0)
    return 2 * _efficiency(efficiency) * _positive("power", power, True) / exhaust_velocity(isp)


def _efficiency(efficiency) -> np.ndarray:
    eta = _positive("efficiency", efficiency)
    if np.any(eta > 1):
        raise InputError(f"efficiency: expected a total efficiency in (0, 1], got {np.max(eta):g}")
    return eta


def electric_power(thrust, isp, efficiency):
    """Electric power ``P = F Isp g0 / (2 eta)`` [W] for a thrust [N], inverse of :func:`electric_thrust`."""
    if any(is_casadi(a) for a in (thrust, isp, efficiency)):
        return thrust * isp * G0 / (2 * efficiency)
    return _positive("thrust", thrust, True) * exhaust_velocity(isp) / (2 * _efficiency(efficiency))


def electric_efficiency(thrust, isp, power):
    """Total efficiency ``eta = F Isp g0 / (2 P)`` of a measured operating point (thrust [N], Isp [s], power [W]):
    the jet power over the electric power, inverse of :func:`electric_thrust`."""
    return _positive("thrust", thrust) * exhaust_velocity(isp) / (2 * _positive("power", power))


def throttle_thrust(power, isp, efficiency, p_min: float, p_max: float):
    """Thrust [N] of an electric thruster throttled by the available power [W] at fixed ``Isp`` and efficiency.

    The thruster runs at ``min(P, p_max)`` when ``P >= p_min`` and is off below ``p_min`` (no stable discharge);
    numpy (element-wise) or CasADi (branch-free ``if_else``); thrust from :func:`electric_thrust`.
    """
    if not (0 <= p_min < p_max):
        raise InputError(f"p_min, p_max: expected 0 <= p_min < p_max [W], got {p_min:g} and {p_max:g}")
    if is_casadi(power):
        return ca.if_else(power >= p_min, electric_thrust(ca.fmin(power, p_max), isp, efficiency), 0)
    P = check_finite("power", power)
    return np.where(P >= p_min, electric_thrust(np.clip(P, 0.0, p_max), isp, efficiency), 0.0)


def pwm_on_time(demand, f_on: float, period: float, min_on_time: float = 0.0):
    """On-time [s] of pulse-width modulation of an ON-OFF thruster over one period.

    Parameters
    ----------
    demand : float or array_like or casadi
        Demanded mean thrust over the period [N].
    f_on : float
        Thrust when on [N].
    period : float
        Modulation period ``T_p`` [s].
    min_on_time : float
        Minimum on-time ``tau_min`` [s] (minimum impulse bit ``f_on tau_min``): shorter pulses are not fired.

    Returns
    -------
    ``tau = clip(T_p demand / f_on, 0, T_p)``, 0 where ``tau < tau_min``. Canuto et al. (2018), Sec 9.2.
    """
    if not (f_on > 0 and period > 0 and 0 <= min_on_time <= period):
        raise InputError(
            f"f_on, period, min_on_time: expected f_on > 0 [N], period > 0 [s], 0 <= min_on_time <= period, got "
            f"{f_on:g}, {period:g}, {min_on_time:g}"
        )
    if is_casadi(demand):
        tau = ca.fmin(ca.fmax(period * demand / f_on, 0), period)
        return ca.if_else(tau >= min_on_time, tau, 0)
    tau = np.clip(period * check_finite("demand", demand) / f_on, 0.0, period)
    return np.where(tau >= min_on_time, tau, 0.0)


def _pwpf_check(k_m, tau_m, u_on, u_off):
    if not (k_m > 0 and tau_m > 0 and 0 <= u_off < u_on):
        raise InputError(
            f"k_m, tau_m, u_on, u_off: expected k_m > 0, tau_m > 0 [s], 0 <= u_off < u_on, got {k_m:g}, {tau_m:g}, "
            f"{u_on:g}, {u_off:g}"
        )


def pwpf_static(r, k_m: float, tau_m: float, u_on: float, u_off: float) -> dict:
    """Steady pulse train of the PWPF modulator for a constant input ``r`` (fraction of the on-thrust).

    Parameters
    ----------
    r : float or array_like
        Constant demand in units of the on-thrust, ``0 <= r``.
    k_m, tau_m : float
        Filter gain [-] and time constant [s].
    u_on, u_off : float
        Schmitt-trigger on and off thresholds, ``0 <= u_off < u_on``.

    Returns
    -------
    dict
        ``t_on``, ``t_off`` [s], ``frequency`` [Hz], ``duty`` [-]; ``t_on = inf`` (always on) where ``K_m (r - 1) >=
        U_off`` and no pulse (``t_off = inf``, duty 0) where ``K_m r <= U_on`` (the dead zone ``r <= U_on /
        K_m``). The minimum pulse width is ``t_on`` at ``r = U_on / K_m``. Canuto et al. (2018), Sec 9.2.
    """
    _pwpf_check(k_m, tau_m, u_on, u_off)
    r = np.asarray(_positive("r", r, True), dtype=float)
    lo_on = u_off - k_m * (r - 1)  # > 0 when the filter falls through U_off while on
    with np.errstate(divide="ignore", invalid="ignore"):
        t_on = np.where(lo_on > 0, tau_m * np.log((u_on - k_m * (r - 1)) / np.where(lo_on > 0, lo_on, 1.0)), np.inf)
        up = k_m * r - u_on
        t_off = np.where(up > 0, tau_m * np.log((k_m * r - u_off) / np.where(up > 0, up, 1.0)), np.inf)
        period = t_on + t_off
        duty = np.where(np.isinf(t_off), 0.0, np.where(np.isinf(t_on), 1.0, t_on / period))
        freq = np.where(np.isfinite(period), 1.0 / period, 0.0)
    return {"t_on": t_on, "t_off": t_off, "frequency": freq, "duty": duty}


def pwpf_model(T: float, *, k_m: float, tau_m: float, u_on: float, u_off: float, name: str = "pwpf") -> Model:
    """Discrete PWPF modulator of one ON-OFF thruster (period ``T``, exact filter discretisation).

    States ``x_pwpf`` (filter output) and ``y_pwpf`` (trigger, 0 or 1); input ``r`` (demand in units of the
    on-thrust); output ``y_pwpf`` (1 = fire over the next period). Step: ``y+ = 1`` if ``x > U_on``, ``0`` if
    ``x < U_off``, else ``y``; ``x+ = e^(-T/tau_m) x + (1 - e^(-T/tau_m)) K_m (r - y+)`` (zero-order hold of the
    filter input over the period). Parameters ``k_m, tau_m, u_on, u_off`` with these defaults. Pulse edges land
    on the sample grid, so the steady on/off times equal :func:`pwpf_static` within one period ``T``.
    """
    _pwpf_check(k_m, tau_m, u_on, u_off)
    if not (np.isfinite(T) and T > 0):
        raise InputError(f"T: expected a period > 0 [s], got {T}")
    x = symbols(["x_pwpf", "y_pwpf"])
    u = symbols(["r"])
    p = symbols("k_m tau_m u_on u_off")
    km, tm, on, off = ca.vertsplit(p)
    f, y = x[0], x[1]
    y_next = ca.if_else(f > on, 1, ca.if_else(f < off, 0, y))
    a = ca.exp(-T / tm)
    f_next = a * f + (1 - a) * km * (u[0] - y_next)
    return Model.build(
        name,
        x=x,
        u=u,
        p=p,
        rhs=ca.vertcat(f_next, y_next),
        y=y_next,
        outputs=["fire"],
        defaults={"k_m": k_m, "tau_m": tau_m, "u_on": u_on, "u_off": u_off},
        kind="discrete",
        T=T,
    )


def pulse_propellant(on_time, n_pulses, f_on: float, isp: float, waste_per_pulse: float = 0.0):
    """Propellant [kg] of an ON-OFF thruster: ``f_on t_on / (Isp g0) + n_pulses m_w``.

    Parameters
    ----------
    on_time : float or array_like
        Total on-time [s].
    n_pulses : float or array_like
        Number of pulses (valve openings).
    f_on : float
        On-thrust [N].
    isp : float
        Steady-state specific impulse [s].
    waste_per_pulse : float
        Propellant lost at each opening/closing transient [kg] (short pulses have a lower effective Isp).
    """
    t = _positive("on_time", on_time, True)
    n = _positive("n_pulses", n_pulses, True)
    w = float(_positive("waste_per_pulse", waste_per_pulse, True))
    return f_on * t / exhaust_velocity(isp) + n * w


__all__ = [
    "FIT",
    "exhaust_velocity",
    "delta_v",
    "propellant_mass",
    "mass_flow",
    "burn_time",
    "DeltaVBudget",
    "delta_v_budget",
    "reliability",
    "series",
    "parallel",
    "k_out_of_n",
    "mttf",
    "electric_thrust",
    "electric_power",
    "electric_efficiency",
    "throttle_thrust",
    "pwm_on_time",
    "pwpf_static",
    "pwpf_model",
    "pulse_propellant",
]
