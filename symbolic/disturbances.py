"""Embedded model of disturbances: discrete-time stochastic state equations and their spectra (Sec 4.8).

Canuto et al. (2018), Sec 4.8 and 14.2: a disturbance ``d`` is the output of a discrete-time state equation
``x(i+1) = A x(i) + G w(i)``, ``d = C x + D w`` driven by unit-variance white noise ``w`` whose eigenvalues
(all of ``A``) lie on (or, for a fitted truth model, just inside) the unit circle:

- :class:`RandomWalk` ``x+ = x + sigma w``: one-sided PSD ``2 T sigma^2 / |1 - z^-1|^2``, i.e. an
  amplitude spectral density falling as ``1/f`` below the Nyquist frequency;
- :class:`IntegratedRandomWalk` of order ``n``: a chain ``x_k+ = x_k + x_{k+1}``, ``x_n+ = x_n + sigma w``,
  ``d = x_1``; PSD ``2 T sigma^2 / |1 - z^-1|^(2n)`` (``1/f^n`` ASD);
- :class:`Oscillator` at frequency ``f0`` (e.g. 1x and 2x the orbital frequency): the rotation
  ``x+ = r R(theta) x + sigma w`` with ``theta = 2 pi f0 T sqrt(1 - zeta^2)``, ``r = exp(-2 pi f0 zeta T)``
  (``zeta = 0``: undamped, eigenvalues on the unit circle) and two independent unit noises, ``d = x_1``;
- :class:`WhiteNoise` ``d = sigma v`` (a floor): PSD ``2 T sigma^2``.

With ``z = exp(j 2 pi f T)`` the one-sided PSD of the output is ``S(f) = 2 T sum_k |H_k(z)|^2`` for the
transfer functions ``H_k`` from each unit noise ``w_k`` (``emcraft.symbolic.spectral`` convention).
:func:`disturbance_model` builds the :class:`~emcraft.symbolic.model.Model` of a sum of components,
:func:`component_psd` / :func:`components_psd` give the closed-form PSDs, and :func:`discrete_psd` the PSD
of any linear discrete Model from its matrices (the two agree: a test checks it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arrays import check_finite
from .errors import InputError, ModelError
from .model import Model, linear_matrices, symbols


def _pos(name: str, v, allow_zero: bool = False) -> float:
    v = float(check_finite(name, v))
    if v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name}: expected a value {'>= 0' if allow_zero else '> 0'}, got {v}")
    return v


@dataclass(frozen=True)
class RandomWalk:
    """Random walk ``x+ = x + sigma w`` [unit]; ``sigma`` per sample [unit]."""

    sigma: float

    def __post_init__(self):
        object.__setattr__(self, "sigma", _pos("sigma", self.sigma, allow_zero=True))


@dataclass(frozen=True)
class IntegratedRandomWalk:
    """Chain of ``order`` discrete integrators driven at the last one by ``sigma w``; output the first."""

    order: int
    sigma: float

    def __post_init__(self):
        if not isinstance(self.order, int | np.integer) or self.order < 1:
            raise InputError(f"order: expected an integer >= 1 (1 is a random walk), got {self.order!r}")
        object.__setattr__(self, "order", int(self.order))
        object.__setattr__(self, "sigma", _pos("sigma", self.sigma, allow_zero=True))


@dataclass(frozen=True)
class Oscillator:
    """Harmonic oscillator at ``f0`` [Hz] with damping ratio ``zeta`` in ``[0, 1)`` driven by ``sigma w``."""

    f0: float
    sigma: float
    zeta: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "f0", _pos("f0", self.f0))
        object.__setattr__(self, "sigma", _pos("sigma", self.sigma, allow_zero=True))
        z = float(check_finite("zeta", self.zeta))
        if not 0 <= z < 1:
            raise InputError(f"zeta: expected a damping ratio in [0, 1), got {z}")
        object.__setattr__(self, "zeta", z)


@dataclass(frozen=True)
class WhiteNoise:
    """White noise ``d = sigma v`` added to the output (a flat PSD floor ``2 T sigma^2``)."""

    sigma: float

    def __post_init__(self):
        object.__setattr__(self, "sigma", _pos("sigma", self.sigma, allow_zero=True))


Component = RandomWalk | IntegratedRandomWalk | Oscillator | WhiteNoise


def _check_T(T) -> float:
    T = float(check_finite("T", T))
    if T <= 0:
        raise InputError(f"T: expected a sampling period > 0 [s], got {T}")
    return T


def check_components(components) -> list:
    """The components as a list; raises :class:`InputError` if empty or of an unknown kind."""
    comps = list(components)
    if not comps:
        raise InputError("components: give at least one component (RandomWalk, Oscillator, ...)")
    for c in comps:
        if not isinstance(c, RandomWalk | IntegratedRandomWalk | Oscillator | WhiteNoise):
            raise InputError(f"components: {c!r} is not a RandomWalk, IntegratedRandomWalk, Oscillator or WhiteNoise")
    return comps


def oscillator_matrix(f0: float, zeta: float, T: float) -> np.ndarray:
    """State matrix ``r R(theta)`` of :class:`Oscillator` (``R`` the 2x2 rotation), shape ``(2, 2)``."""
    theta = 2 * math.pi * f0 * T * math.sqrt(1 - zeta**2)
    r = math.exp(-2 * math.pi * f0 * zeta * T)
    c, s = math.cos(theta), math.sin(theta)
    return r * np.array([[c, s], [-s, c]])


def component_psd(component, f, T: float) -> np.ndarray:
    """Closed-form one-sided PSD of one component at frequencies ``f`` [Hz].

    Parameters
    ----------
    component : RandomWalk, IntegratedRandomWalk, Oscillator or WhiteNoise
    f : array_like, shape ``(m,)``
        Frequencies in ``(0, 1/(2T)]`` [Hz] (``f = 0`` is infinite for walks).
    T : float
        Sampling period [s].

    Returns
    -------
    S : numpy.ndarray, shape ``(m,)`` [unit^2/Hz]. Canuto et al. (2018), Sec 4.8 and 13.7.
    """
    T = _check_T(T)
    f = check_finite("f", f)
    z = np.exp(2j * np.pi * f * T)
    c = component
    if isinstance(c, WhiteNoise):
        return np.full(f.shape, 2 * T * c.sigma**2)
    if isinstance(c, RandomWalk):
        return 2 * T * c.sigma**2 / np.abs(1 - 1 / z) ** 2
    if isinstance(c, IntegratedRandomWalk):
        return 2 * T * c.sigma**2 / np.abs(1 - 1 / z) ** (2 * c.order)
    if isinstance(c, Oscillator):
        A = oscillator_matrix(c.f0, c.zeta, T)
        # H(z) = e1^T (z I - A)^-1 [e1 e2] sigma; (zI - A)^-1 = adj / det for 2x2
        det = (z - A[0, 0]) * (z - A[1, 1]) - A[0, 1] * A[1, 0]
        h1 = (z - A[1, 1]) / det
        h2 = A[0, 1] / det
        return 2 * T * c.sigma**2 * (np.abs(h1) ** 2 + np.abs(h2) ** 2)
    raise InputError(f"component: unknown component {c!r}")


def components_psd(components: Sequence, f, T: float) -> np.ndarray:
    """PSD of the sum of independent components: ``sum_k component_psd(c_k, f, T)`` [unit^2/Hz]."""
    comps = check_components(components)
    return sum(component_psd(c, f, T) for c in comps)


def disturbance_model(components: Sequence, T: float, name: str = "dist", output: str | None = None) -> Model:
    """Discrete-time Model of a sum of stochastic components (the embedded disturbance dynamics).

    Parameters
    ----------
    components : sequence of RandomWalk, IntegratedRandomWalk, Oscillator, WhiteNoise
    T : float
        Sampling period [s].
    name : str
        Model name and prefix of every signal (``dist_c0_x1``, ``dist_c0_w1``, ...).
    output : str, optional
        Name of the single output ``d`` (default ``name``).

    Returns
    -------
    Model
        ``kind="discrete"``, states of every component in order, unit-variance white disturbances ``w``
        (one per random walk/chain/white component, two per oscillator), parameters ``{name}_c{k}_sigma``
        (and ``_f0``, ``_zeta`` for oscillators) with the components' values as defaults, and the output
        ``d = sum of the component outputs``.

    Notes
    -----
    Canuto et al. (2018), Sec 4.8 (embedded disturbance model); ``augment`` embeds it in a plant.
    """
    T = _check_T(T)
    comps = check_components(components)
    xs, ws, ps, rhs, defaults = [], [], [], [], {}
    y = 0
    for k, c in enumerate(comps):
        pre = f"{name}_c{k}"
        sig = symbols([f"{pre}_sigma"])
        ps.append(sig)
        defaults[f"{pre}_sigma"] = c.sigma
        if isinstance(c, WhiteNoise):
            v = symbols([f"{pre}_v"])
            ws.append(v)
            y = y + sig[0] * v[0]
            continue
        if isinstance(c, RandomWalk | IntegratedRandomWalk):
            n = 1 if isinstance(c, RandomWalk) else c.order
            x = symbols([f"{pre}_x{i + 1}" for i in range(n)])
            w = symbols([f"{pre}_w"])
            nxt = [x[i] + x[i + 1] for i in range(n - 1)] + [x[n - 1] + sig[0] * w[0]]
            xs.append(x)
            ws.append(w)
            rhs.append(ca.vertcat(*nxt))
            y = y + x[0]
            continue
        # oscillator with symbolic f0, zeta
        pf = symbols([f"{pre}_f0", f"{pre}_zeta"])
        ps.append(pf)
        defaults[f"{pre}_f0"], defaults[f"{pre}_zeta"] = c.f0, c.zeta
        x = symbols([f"{pre}_x1", f"{pre}_x2"])
        w = symbols([f"{pre}_w1", f"{pre}_w2"])
        theta = 2 * math.pi * pf[0] * T * ca.sqrt(1 - pf[1] ** 2)
        r = ca.exp(-2 * math.pi * pf[0] * pf[1] * T)
        cth, sth = ca.cos(theta), ca.sin(theta)
        nxt = ca.vertcat(
            r * (cth * x[0] + sth * x[1]) + sig[0] * w[0],
            r * (-sth * x[0] + cth * x[1]) + sig[0] * w[1],
        )
        xs.append(x)
        ws.append(w)
        rhs.append(nxt)
        y = y + x[0]
    if not xs:
        raise ModelError("components: a disturbance model needs at least one state (not white noise only)")
    return Model.build(
        name,
        x=ca.vertcat(*xs),
        w=ca.vertcat(*ws),
        p=ca.vertcat(*ps),
        rhs=ca.vertcat(*rhs),
        y=ca.SX(y),
        outputs=[output or name],
        defaults=defaults,
        kind="discrete",
        T=T,
    )


def discrete_psd(model: Model, f, p=None, output: int = 0) -> np.ndarray:
    """One-sided PSD of an output of a linear discrete Model driven by unit-variance white ``w``.

    Parameters
    ----------
    model : Model
        ``kind="discrete"``, affine in ``x`` and ``w`` (checked through its Jacobians at ``x = 0``).
    f : array_like, shape ``(m,)``
        Frequencies [Hz].
    p : mapping or array, optional
        Parameter values (default: the defaults).
    output : int
        Index of the output.

    Returns
    -------
    S : numpy.ndarray, shape ``(m,)``: ``2 T sum_k |C (zI - A)^-1 G_k + Dw_k|^2`` [unit^2/Hz].

    Raises
    ------
    ModelError
        Continuous model, or output index out of range.
    """
    if model.kind != "discrete":
        raise ModelError(f"discrete_psd: {model.name} is continuous; discretize it first")
    if not 0 <= output < model.ny:
        raise ModelError(f"output: index {output} out of range for {model.ny} outputs {model.outputs}")
    f = check_finite("f", f).reshape(-1)
    mats = linear_matrices(model, p=p)
    A, G, C, Dw = mats["A"], mats["G"], mats["C"][output], mats["Dw"][output]
    n = model.nx
    S = np.empty(f.size)
    for i, fi in enumerate(f):
        z = np.exp(2j * np.pi * fi * model.T)
        H = C @ np.linalg.solve(z * np.eye(n) - A, G) + Dw
        S[i] = 2 * model.T * np.sum(np.abs(H) ** 2)
    return S


def simulate_disturbance(components: Sequence, T: float, n: int, seed: int | None = None) -> np.ndarray:
    """One realisation of the sum of components, ``n`` samples, zero initial state.

    Parameters
    ----------
    components : sequence of components
    T : float
        Sampling period [s].
    n : int
        Number of samples.
    seed : int, optional
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    d : numpy.ndarray, shape ``(n,)``. Uses the same matrices as :func:`disturbance_model` (vectorised
    with ``scipy.signal.lfilter`` for the walks).
    """
    from scipy.signal import lfilter

    T = _check_T(T)
    comps = check_components(components)
    if int(n) != n or n < 1:
        raise InputError(f"n: expected a positive number of samples, got {n}")
    n = int(n)
    rng = np.random.default_rng(seed)
    d = np.zeros(n)
    for c in comps:
        if isinstance(c, WhiteNoise):
            d += c.sigma * rng.standard_normal(n)
        elif isinstance(c, RandomWalk | IntegratedRandomWalk):
            order = 1 if isinstance(c, RandomWalk) else c.order
            # output x1(i) of the chain: zero initial state, noise enters x_n(i+1)
            x = c.sigma * rng.standard_normal(n)
            x = np.concatenate([[0.0], x[:-1]])
            for _ in range(order):
                x = lfilter([1.0], [1.0, -1.0], x)
                x = np.concatenate([[0.0], x[:-1]]) if _ < order - 1 else x
            d += x
        else:
            # x1 + j x2 obeys the complex AR(1) z+ = r exp(-j theta) z + sigma (w1 + j w2)
            A = oscillator_matrix(c.f0, c.zeta, T)
            pole = A[0, 0] - 1j * A[0, 1]
            w = c.sigma * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
            zc = lfilter([1.0], [1.0, -pole], np.concatenate([[0.0], w[:-1]]))
            d += zc.real
    return d


__all__ = [
    "RandomWalk",
    "IntegratedRandomWalk",
    "Oscillator",
    "WhiteNoise",
    "oscillator_matrix",
    "check_components",
    "component_psd",
    "components_psd",
    "disturbance_model",
    "discrete_psd",
    "simulate_disturbance",
]
