"""Measurement error models of inertial sensors and their exact discretisation (Canuto et al. 2018, Sec 8.2).

The error of a rate sensor (gyro, rad/s) or of an accelerometer (m/s^2) along one axis is modelled, in
continuous time, as

    e(t) = b0 + C x(t) + v(t),        dx/dt = A x + G w(t),

with ``b0`` a constant bias, ``x`` the drift states (random walk, integrated random walk, first-order
Gauss-Markov "bias instability"), ``v`` white measurement noise of (two-sided) intensity ``r`` and ``w``
white process noise of intensity ``Qc`` (``E[w(t) w(s)^T] = Qc delta(t - s)``). Integrating sensors
deliver the **increment** ``Delta_i = int_{t_i}^{t_i + T} (y_true + e) dt`` (angle increment of a gyro,
velocity increment of an accelerometer); the average over the period is ``Delta_i / T``.

Exact discretisation (Van Loan 1978): the pair (increment error, next drift state) is jointly Gaussian,

    x_{i+1} = Ad x_i + w_x,     Delta_e_i = Cd x_i + w_D,     cov([w_D; w_x]) = Qd,

computed from one matrix exponential of the augmented system ``[x; z]``, ``dz/dt = C x + v``; closed forms
for the random walk / integrated random walk / Gauss-Markov cases are given and tested against it.

**Units and the one conversion point.** Inside emcraft noise is described by continuous *intensities*
``q`` (two-sided, SI): a white noise of intensity ``q`` integrated over ``T`` has variance ``q T``; its
average over ``T`` has variance ``q / T``; its one-sided PSD (the convention of
:mod:`emcraft.symbolic.spectral`) is ``S = 2 q``. Data-sheet units are converted once, here:

- angle random walk ARW ``N`` [deg/sqrt(h)] (IEEE Std 952: Allan deviation ``N / sqrt(tau)``):
  ``q_v = (N pi/180/60)^2`` [rad^2/s];
- rate random walk RRW ``K`` [deg/h/sqrt(h)] (Allan ``K sqrt(tau/3)``): ``q_u = (K pi/180/3600/60)^2``
  [rad^2/s^3];
- bias instability ``B`` [deg/h] (flicker floor of the Allan deviation, ``sqrt(2 ln 2 / pi) B = 0.664 B``):
  a flicker process has no finite state model; emcraft uses a first-order Gauss-Markov process whose Allan
  peak (0.6174 sigma_b at tau = 1.89 tau_c) equals the flicker floor, see :func:`bias_instability_to_gm`;
- accelerometer one-sided amplitude spectral density ``a`` [m/s^2/sqrt(Hz)]: ``q = a^2 / 2``
  [m^2/s^3]; velocity random walk VRW [m/s/sqrt(h)]: ``q = (VRW/60)^2``.

References: Canuto et al. (2018) Sec 8.2 (error models, discretisation, integrated measurements);
IEEE Std 952-1997 (Allan variance of gyros, Annex C); Farrenkopf, J. Guidance Control 1(4) 1978
(gyro random-walk model); Van Loan, IEEE TAC 23(3) 1978 (integrals of matrix exponentials).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.linalg import expm

from .arrays import check_finite
from .errors import InputError, ShapeError
from .model import Model, symbols

DEG = np.pi / 180.0
"""One degree [rad]."""


FLICKER_FLOOR = float(np.sqrt(2.0 * np.log(2.0) / np.pi))
"""Allan deviation floor of flicker noise divided by the bias instability coefficient B (IEEE 952), 0.664."""


# --------------------------------------------------------------------------- input checks
def _nonneg(name: str, value, unit: str) -> float:
    a = check_finite(name, value)
    if a.ndim != 0:
        raise ShapeError(f"{name}: expected a scalar [{unit}], got shape {a.shape}")
    if a < 0:
        raise InputError(
            f"{name}: a noise density/coefficient must be >= 0 [{unit}], got {float(a)}; pass its magnitude"
        )
    return float(a)


def _positive(name: str, value, unit: str) -> float:
    a = check_finite(name, value)
    if a.ndim != 0:
        raise ShapeError(f"{name}: expected a scalar [{unit}], got shape {a.shape}")
    if a <= 0:
        raise InputError(f"{name}: expected a value > 0 [{unit}], got {float(a)}")
    return float(a)


# --------------------------------------------------------------------------- data-sheet units -> SI
def arw_to_intensity(arw_deg_rth) -> float:
    """Angle random walk [deg/sqrt(h)] -> white rate-noise intensity ``q_v`` [rad^2/s].

    Parameters
    ----------
    arw_deg_rth : float
        ARW coefficient ``N`` of IEEE Std 952 (Allan deviation of the rate ``N / sqrt(tau)``), >= 0.

    Returns
    -------
    float
        ``q_v = (N pi / 180 / 60)^2``: the angle error grows with variance ``q_v t``; the one-sided rate
        PSD is ``2 q_v``. Canuto et al. (2018) Sec 8.2; IEEE Std 952-1997 Annex C.
    """
    n = _nonneg("arw_deg_rth", arw_deg_rth, "deg/sqrt(h)")
    return (n * DEG / 60.0) ** 2


def rrw_to_intensity(rrw_deg_h_rth) -> float:
    """Rate random walk [deg/h/sqrt(h)] -> bias random-walk intensity ``q_u`` [rad^2/s^3].

    Parameters
    ----------
    rrw_deg_h_rth : float
        RRW coefficient ``K`` (Allan deviation ``K sqrt(tau / 3)``), >= 0.

    Returns
    -------
    float
        ``q_u = (K pi / 180 / 3600 / 60)^2``: the bias variance grows as ``q_u t`` (Farrenkopf 1978 sigma_u^2).
    """
    k = _nonneg("rrw_deg_h_rth", rrw_deg_h_rth, "deg/h/sqrt(h)")
    return (k * DEG / 3600.0 / 60.0) ** 2


def deg_per_hour(x) -> float:
    """[deg/h] -> [rad/s] (bias, bias instability)."""
    a = check_finite("x", x)
    return float(a) * DEG / 3600.0


def asd_to_intensity(asd) -> float:
    """One-sided amplitude spectral density [unit/sqrt(Hz)] -> white-noise intensity ``q = asd^2/2`` [unit^2 s].

    Parameters
    ----------
    asd : float
        Data-sheet noise level, e.g. an accelerometer's m/s^2/sqrt(Hz) (one-sided, the convention of
        :mod:`emcraft.symbolic.spectral`), >= 0.

    Returns
    -------
    float
        Intensity ``q`` [unit^2/Hz = unit^2 s]; Allan deviation ``asd / sqrt(2 tau)``.
    """
    a = _nonneg("asd", asd, "unit/sqrt(Hz)")
    return a * a / 2.0


def vrw_to_intensity(vrw_m_s_rth) -> float:
    """Velocity random walk [m/s/sqrt(h)] -> acceleration white-noise intensity [m^2/s^3]: ``(VRW/60)^2``."""
    v = _nonneg("vrw_m_s_rth", vrw_m_s_rth, "m/s/sqrt(h)")
    return (v / 60.0) ** 2


def intensity_to_psd(q) -> float:
    """White-noise intensity (two-sided) -> one-sided PSD ``S = 2 q`` (convention of ``spectral``)."""
    return 2.0 * _nonneg("q", q, "unit^2 s")


def bias_instability_to_gm(bias_instability, tau_c) -> tuple[float, float]:
    """Bias instability ``B`` (SI rate unit) -> first-order Gauss-Markov ``(sigma_b, q_b)``.

    The Gauss-Markov process ``db/dt = -b / tau_c + w``, ``E w w = q_b delta``, has steady-state sigma
    ``sigma_b = sqrt(q_b tau_c / 2)`` and an Allan deviation peaking at ``GM_ALLAN_PEAK sigma_b`` near
    ``tau = 1.89 tau_c``. ``sigma_b`` is chosen so the peak equals the flicker floor ``0.664 B`` of
    IEEE Std 952; ``tau_c`` places the floor (pick it near the tau where the data sheet's floor sits).

    Parameters
    ----------
    bias_instability : float
        ``B`` in rad/s (use :func:`deg_per_hour`) or m/s^2, >= 0.
    tau_c : float
        Correlation time [s], > 0.

    Returns
    -------
    sigma_b : float
        Steady-state standard deviation [rad/s or m/s^2].
    q_b : float
        Driving intensity ``2 sigma_b^2 / tau_c``.
    """
    b = _nonneg("bias_instability", bias_instability, "rad/s")
    tc = _positive("tau_c", tau_c, "s")
    sigma = FLICKER_FLOOR * b / GM_ALLAN_PEAK
    return sigma, 2.0 * sigma**2 / tc


# --------------------------------------------------------------------------- exact discretisation
def van_loan(A, G, Qc, T) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``dx/dt = A x + G w``, ``E w w^T = Qc delta``, over period ``T``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    G : array_like, shape (n, m)
    Qc : array_like, shape (m, m), symmetric positive semidefinite intensity
    T : float
        Period [s], > 0.

    Returns
    -------
    Ad : numpy.ndarray, shape (n, n)
        ``expm(A T)``.
    Qd : numpy.ndarray, shape (n, n)
        ``int_0^T expm(A s) G Qc G^T expm(A^T s) ds`` (symmetrised). Van Loan, IEEE TAC 23(3) 1978;
        computed on ``T / 2^k`` and doubled exactly, so stiff ``A`` (``||A|| T >> 1``) loses no precision.
    """
    A = check_finite("A", A)
    G = check_finite("G", G)
    Qc = check_finite("Qc", Qc)
    T = _positive("T", T, "s")
    n = A.shape[0] if A.ndim == 2 else -1
    if A.ndim != 2 or A.shape != (n, n):
        raise ShapeError(f"A: expected a square matrix (n, n), got {A.shape}")
    if G.ndim != 2 or G.shape[0] != n:
        raise ShapeError(f"G: expected shape ({n}, m), got {G.shape}")
    m = G.shape[1]
    if Qc.shape != (m, m):
        raise ShapeError(f"Qc: expected shape ({m}, {m}) to match G, got {Qc.shape}")
    if not np.allclose(Qc, Qc.T) or np.min(np.linalg.eigvalsh((Qc + Qc.T) / 2)) < -1e-12 * max(1.0, np.abs(Qc).max()):
        raise InputError("Qc: an intensity matrix must be symmetric positive semidefinite; check the noise levels")
    # Van Loan's block exponential on a short step h = T / 2^k (||A|| h <= 1/2: no growth of expm(-A h)),
    # then exact doubling Ad(2h) = Ad(h)^2, Qd(2h) = Ad(h) Qd(h) Ad(h)^T + Qd(h): stable for stiff A.
    nrm = float(np.abs(A).sum(axis=1).max()) if n else 0.0
    k = max(0, int(np.ceil(np.log2(max(nrm * T / 0.5, 1e-300))))) if nrm > 0 else 0
    h = T / 2.0**k
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = G @ Qc @ G.T
    M[n:, n:] = A.T
    E = expm(M * h)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    for _ in range(k):
        Qd = Ad @ Qd @ Ad.T + Qd
        Ad = Ad @ Ad
    Ad = expm(A * T)  # the transition itself, to full precision
    return Ad, (Qd + Qd.T) / 2.0


def random_walk_increment_cov(q_v, q_u, T) -> np.ndarray:
    """Closed-form joint covariance of (increment error, bias step) of the Farrenkopf gyro model.

    Model: rate error ``b + v``, ``db/dt = u``; ``v``, ``u`` white with intensities ``q_v`` [rad^2/s],
    ``q_u`` [rad^2/s^3]. Over one period the angle-increment error is ``b_i T + w_D`` and
    ``b_{i+1} = b_i + w_b`` with

        cov([w_D; w_b]) = [[q_v T + q_u T^3 / 3, q_u T^2 / 2], [q_u T^2 / 2, q_u T]].

    Returns
    -------
    numpy.ndarray, shape (2, 2). Farrenkopf (1978); Canuto et al. (2018) Sec 8.2.
    """
    qv = _nonneg("q_v", q_v, "rad^2/s")
    qu = _nonneg("q_u", q_u, "rad^2/s^3")
    T = _positive("T", T, "s")
    return np.array([[qv * T + qu * T**3 / 3.0, qu * T**2 / 2.0], [qu * T**2 / 2.0, qu * T]])


def integrated_random_walk_cov(q, T) -> np.ndarray:
    """Closed-form covariance of the integrated random walk ``d(d, s)/dt = (s, w)`` over ``T``.

    Returns ``q [[T^3/3, T^2/2], [T^2/2, T]]`` for the state ``(d, s)`` (drift and drift rate),
    ``E w w = q delta``. Canuto et al. (2018) Sec 4.8 / 8.2.
    """
    q = _nonneg("q", q, "unit^2/s^3")
    T = _positive("T", T, "s")
    return q * np.array([[T**3 / 3.0, T**2 / 2.0], [T**2 / 2.0, T]])


def gauss_markov_cov(sigma, tau_c, T) -> tuple[float, float]:
    """Exact discretisation of ``db/dt = -b/tau_c + w`` with steady-state sigma ``sigma``.

    Returns
    -------
    phi : float
        ``exp(-T / tau_c)``.
    qd : float
        ``sigma^2 (1 - phi^2)``.
    """
    s = _nonneg("sigma", sigma, "unit")
    tc = _positive("tau_c", tau_c, "s")
    T = _positive("T", T, "s")
    phi = float(np.exp(-T / tc))
    return phi, s * s * (1.0 - phi * phi)


# --------------------------------------------------------------------------- one-axis error model
@dataclass(frozen=True)
class DiscreteError:
    """Exact discrete error model of one axis of an integrating sensor at period ``T``.

    ``x_{i+1} = Ad x_i + w_x``, increment error ``Delta_e_i = b0 T + Cd x_i + w_D``, with
    ``[w_D; w_x] = L xi``, ``xi ~ N(0, I)``, ``L L^T = Qd`` (lower Cholesky-like factor, robust to
    singular ``Qd``).

    Attributes
    ----------
    T : float
    Ad : numpy.ndarray, (n, n)
    Cd : numpy.ndarray, (n,)
    Qd : numpy.ndarray, (n + 1, n + 1)   first row/column: the increment
    L : numpy.ndarray, (n + 1, n + 1)
    b0 : float
    P0 : numpy.ndarray, (n, n)  initial (steady or zero) covariance of the drift states
    states : tuple of str
    """

    T: float
    Ad: np.ndarray
    Cd: np.ndarray
    Qd: np.ndarray
    L: np.ndarray
    b0: float
    P0: np.ndarray
    states: tuple[str, ...]

    @property
    def n(self) -> int:
        """Number of drift states per axis."""
        return self.Ad.shape[0]


def _psd_factor(Q: np.ndarray) -> np.ndarray:
    """Factor ``L`` with ``L L^T = Q`` for a symmetric PSD ``Q`` (Cholesky when possible, eig otherwise)."""
    try:
        return np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(Q)
        return V @ np.diag(np.sqrt(np.clip(lam, 0.0, None)))


@dataclass(frozen=True)
class ErrorModel:
    """Continuous-time error model of one sensor axis (identical on every axis, axes independent).

    Build it with :meth:`from_datasheet` (gyro) or :meth:`from_accelerometer`, or directly.

    Attributes
    ----------
    q_white : float
        Intensity of the white measurement noise ``v`` [unit^2 s] (rate noise of a gyro: ARW).
    q_rw : float
        Intensity of the bias random walk [unit^2/s] (RRW for a gyro).
    q_irw : float
        Intensity of the integrated random walk (drift whose rate walks) [unit^2/s^3]; 0 disables.
    sigma_gm, tau_gm : float
        Gauss-Markov bias instability, steady sigma [unit] and correlation time [s]; ``sigma_gm = 0``
        disables.
    b0 : float
        Constant bias [unit].
    quantum : float
        Increment quantum [unit s] (angle LSB of a gyro, velocity LSB of an accelerometer); 0 disables.
    saturation : float
        Largest measurable rate/acceleration magnitude [unit]; ``inf`` disables.
    scale_factor : float
        Scale-factor error ``k`` (measured = (1 + k) true), unitless.
    misalignment : numpy.ndarray, (3, 3)
        Small misalignment/non-orthogonality matrix ``M`` (measured = (I + k I + M) true); zero by default.
    unit : str
        ``"rad/s"`` or ``"m/s^2"``, for messages and plots.
    """

    q_white: float = 0.0
    q_rw: float = 0.0
    q_irw: float = 0.0
    sigma_gm: float = 0.0
    tau_gm: float = 1000.0
    b0: float = 0.0
    quantum: float = 0.0
    saturation: float = float("inf")
    scale_factor: float = 0.0
    misalignment: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    unit: str = "rad/s"

    def __post_init__(self):
        for nm in ("q_white", "q_rw", "q_irw", "sigma_gm", "quantum"):
            object.__setattr__(self, nm, _nonneg(nm, getattr(self, nm), "SI"))
        object.__setattr__(self, "tau_gm", _positive("tau_gm", self.tau_gm, "s"))
        b0 = check_finite("b0", self.b0)
        object.__setattr__(self, "b0", float(b0))
        sf = check_finite("scale_factor", self.scale_factor)
        object.__setattr__(self, "scale_factor", float(sf))
        sat = np.asarray(self.saturation, dtype=float)
        if sat.ndim != 0 or np.isnan(sat) or sat <= 0:
            raise InputError(
                f"saturation: expected a magnitude > 0 (inf to disable) [{self.unit}], got {self.saturation}"
            )
        object.__setattr__(self, "saturation", float(sat))
        M = check_finite("misalignment", self.misalignment)
        if M.shape != (3, 3):
            raise ShapeError(f"misalignment: expected a (3, 3) matrix, got shape {M.shape}")
        object.__setattr__(self, "misalignment", M)

    # ---------------------------------------------------------------- constructors
    @classmethod
    def from_datasheet(
        cls,
        *,
        arw_deg_rth: float = 0.0,
        bias_instability_deg_h: float = 0.0,
        tau_bias_s: float = 1000.0,
        rrw_deg_h_rth: float = 0.0,
        bias_deg_h: float = 0.0,
        quantum_rad: float = 0.0,
        saturation_deg_s: float = float("inf"),
        scale_factor_ppm: float = 0.0,
        misalignment_rad=None,
    ) -> ErrorModel:
        """Gyro error model from data-sheet figures (the only conversion point, see the module notes).

        Parameters
        ----------
        arw_deg_rth : angle random walk [deg/sqrt(h)]
        bias_instability_deg_h : bias instability [deg/h] (Gauss-Markov, correlation ``tau_bias_s`` [s])
        rrw_deg_h_rth : rate random walk [deg/h/sqrt(h)]
        bias_deg_h : constant bias [deg/h]
        quantum_rad : angle quantum [rad]
        saturation_deg_s : rate range [deg/s]
        scale_factor_ppm : scale-factor error [ppm]
        misalignment_rad : (3, 3) small misalignment matrix [rad]

        Returns
        -------
        ErrorModel in SI (rad/s). Canuto et al. (2018) Sec 8.2; IEEE Std 952.
        """
        sigma, _ = bias_instability_to_gm(
            deg_per_hour(_nonneg("bias_instability_deg_h", bias_instability_deg_h, "deg/h")), tau_bias_s
        )
        sat = (
            _positive("saturation_deg_s", saturation_deg_s, "deg/s") if np.isfinite(saturation_deg_s) else float("inf")
        )
        return cls(
            q_white=arw_to_intensity(arw_deg_rth),
            q_rw=rrw_to_intensity(rrw_deg_h_rth),
            sigma_gm=sigma,
            tau_gm=tau_bias_s,
            b0=deg_per_hour(bias_deg_h),
            quantum=quantum_rad,
            saturation=sat * DEG,
            scale_factor=float(check_finite("scale_factor_ppm", scale_factor_ppm)) * 1e-6,
            misalignment=np.zeros((3, 3)) if misalignment_rad is None else misalignment_rad,
            unit="rad/s",
        )

    @classmethod
    def from_accelerometer(
        cls,
        *,
        asd_m_s2_rhz: float = 0.0,
        bias_rw_asd: float = 0.0,
        drift_irw_asd: float = 0.0,
        bias_m_s2: float = 0.0,
        quantum_m_s: float = 0.0,
        saturation_m_s2: float = float("inf"),
        scale_factor_ppm: float = 0.0,
        misalignment_rad=None,
    ) -> ErrorModel:
        """Accelerometer error model from one-sided amplitude spectral densities.

        Parameters
        ----------
        asd_m_s2_rhz : white acceleration noise, one-sided ASD [m/s^2/sqrt(Hz)]
        bias_rw_asd : bias random walk, ASD of its derivative [m/s^3/sqrt(Hz)] (the bias ASD is
            ``bias_rw_asd / (2 pi f)``, the "1/f" rise below the measurement band)
        drift_irw_asd : integrated random walk, ASD of the second derivative [m/s^4/sqrt(Hz)]
        bias_m_s2 : constant bias [m/s^2]
        quantum_m_s : velocity-increment quantum [m/s]
        saturation_m_s2 : range [m/s^2]
        scale_factor_ppm, misalignment_rad : as :meth:`from_datasheet`

        Returns
        -------
        ErrorModel in SI (m/s^2). Canuto et al. (2018) Sec 8.4 (electrostatic accelerometers).
        """
        return cls(
            q_white=asd_to_intensity(asd_m_s2_rhz),
            q_rw=asd_to_intensity(bias_rw_asd),
            q_irw=asd_to_intensity(drift_irw_asd),
            b0=float(check_finite("bias_m_s2", bias_m_s2)),
            quantum=quantum_m_s,
            saturation=saturation_m_s2,
            scale_factor=float(check_finite("scale_factor_ppm", scale_factor_ppm)) * 1e-6,
            misalignment=np.zeros((3, 3)) if misalignment_rad is None else misalignment_rad,
            unit="m/s^2",
        )

    # ---------------------------------------------------------------- continuous form
    def continuous(self):
        """Drift state matrices ``(A, G, Qc, C, names)`` of the continuous model (one axis).

        States, in order, only those enabled: ``b_rw`` (random walk), ``d_irw, s_irw`` (integrated
        random walk: drift and its rate), ``b_gm`` (Gauss-Markov).
        """
        blocks = []
        if self.q_rw > 0:
            blocks.append((np.zeros((1, 1)), np.ones((1, 1)), np.array([[self.q_rw]]), np.array([1.0]), ("b_rw",)))
        if self.q_irw > 0:
            blocks.append(
                (
                    np.array([[0.0, 1.0], [0.0, 0.0]]),
                    np.array([[0.0], [1.0]]),
                    np.array([[self.q_irw]]),
                    np.array([1.0, 0.0]),
                    ("d_irw", "s_irw"),
                )
            )
        if self.sigma_gm > 0:
            q = 2.0 * self.sigma_gm**2 / self.tau_gm
            blocks.append(
                (np.array([[-1.0 / self.tau_gm]]), np.ones((1, 1)), np.array([[q]]), np.array([1.0]), ("b_gm",))
            )
        n = sum(b[0].shape[0] for b in blocks)
        m = sum(b[1].shape[1] for b in blocks)
        A, G, Qc, C = np.zeros((n, n)), np.zeros((n, m)), np.zeros((m, m)), np.zeros(n)
        i = j = 0
        names: list[str] = []
        for a, g, qc, c, nm in blocks:
            k, l = a.shape[0], g.shape[1]
            A[i : i + k, i : i + k] = a
            G[i : i + k, j : j + l] = g
            Qc[j : j + l, j : j + l] = qc
            C[i : i + k] = c
            names += nm
            i, j = i + k, j + l
        return A, G, Qc, C, tuple(names)

    def discretize(self, T: float) -> DiscreteError:
        """Exact discrete model of the increment error at period ``T`` (Van Loan on ``[x; z]``).

        Parameters
        ----------
        T : float
            Sampling period [s], > 0.

        Returns
        -------
        DiscreteError
            ``P0`` is the steady covariance of the Gauss-Markov state and zero for the walks (they start
            at zero: their variance grows without bound). Canuto et al. (2018) Sec 8.2.
        """
        T = _positive("T", T, "s")
        A, G, Qc, C, names = self.continuous()
        n, m = A.shape[0], G.shape[1]
        # augmented state [z; x]: dz/dt = C x + v, v white with intensity q_white
        Aa = np.zeros((n + 1, n + 1))
        Aa[0, 1:] = C
        Aa[1:, 1:] = A
        Ga = np.zeros((n + 1, m + 1))
        Ga[0, 0] = 1.0
        Ga[1:, 1:] = G
        Qa = np.zeros((m + 1, m + 1))
        Qa[0, 0] = self.q_white
        Qa[1:, 1:] = Qc
        Ead, Qd = van_loan(Aa, Ga, Qa, T)
        Ad, Cd = Ead[1:, 1:], Ead[0, 1:]
        P0 = np.zeros((n, n))
        if "b_gm" in names:
            k = names.index("b_gm")
            P0[k, k] = self.sigma_gm**2
        return DiscreteError(T, Ad, Cd, Qd, _psd_factor(Qd), self.b0, P0, names)

    # ---------------------------------------------------------------- simulation
    def simulate(self, y_true, T: float, seed: int | None = None, x0=None, integrated: bool = False) -> np.ndarray:
        """Numpy noise generator: measured averages (or increments) of a 3-axis sensor.

        Parameters
        ----------
        y_true : array_like, shape (n, 3)
            True rate [rad/s] or acceleration [m/s^2] averaged over each period, sensor axes.
        T : float
            Period [s].
        seed : int, optional
            Seed of :func:`numpy.random.default_rng` (reproducible).
        x0 : array_like, shape (3, n_states), optional
            Initial drift states (default: drawn from ``P0``).
        integrated : bool
            Return increments ``Delta`` [rad or m/s] instead of averages ``Delta / T``.

        Returns
        -------
        numpy.ndarray, shape (n, 3)
            Measurements after scale factor/misalignment, bias and drift, white noise, saturation and
            quantisation (with the residual carried from one sample to the next, so quantisation error
            does not accumulate in the integrated angle). Canuto et al. (2018) Sec 8.2.
        """
        y = check_finite("y_true", y_true)
        if y.ndim != 2 or y.shape[1] != 3:
            raise ShapeError(f"y_true: expected shape (n, 3) (samples, axes), got {y.shape}")
        d = self.discretize(T)
        rng = np.random.default_rng(seed)
        N, n = y.shape[0], d.n
        if x0 is None:
            x = rng.standard_normal((3, n)) @ np.sqrt(np.clip(d.P0, 0, None)).T
        else:
            x = check_finite("x0", x0)
            if x.shape != (3, n):
                raise ShapeError(f"x0: expected shape (3, {n}) (axes, drift states {d.states}), got {x.shape}")
            x = x.copy()
        xi = rng.standard_normal((N, 3, n + 1)) @ d.L.T  # (N, 3, 1+n): [w_D, w_x]
        err = np.empty((N, 3))
        for i in range(N):
            err[i] = x @ d.Cd + xi[i, :, 0]
            x = x @ d.Ad.T + xi[i, :, 1:]
        S = (1.0 + self.scale_factor) * np.eye(3) + self.misalignment
        inc = (y @ S.T + self.b0) * T + err
        if np.isfinite(self.saturation):
            inc = np.clip(inc, -self.saturation * T, self.saturation * T)
        if self.quantum > 0:
            acc = np.cumsum(inc, axis=0)
            counts = np.floor(acc / self.quantum)
            inc = np.diff(np.vstack([np.zeros((1, 3)), counts]), axis=0) * self.quantum
        return inc if integrated else inc / T

    def allan_variance(self, tau) -> np.ndarray:
        """Analytic Allan variance [unit^2] of the average-rate output at averaging times ``tau`` [s].

        Sum of the independent contributions (IEEE Std 952 Annex C): white ``q_white / tau``, random
        walk ``q_rw tau / 3``, Gauss-Markov (:func:`allan_variance_gauss_markov`), quantisation
        ``3 Q^2 / tau^2`` with the IEEE coefficient ``Q = quantum / sqrt(12)``, i.e. ``quantum^2 / (4 tau^2)`` (angle/velocity quantisation of the integrated output, residual carried). Constant bias,
        scale factor and misalignment do not contribute.

        Raises
        ------
        InputError
            If ``q_irw > 0``: the Allan variance of an integrated random walk is not stationary (its
            drift rate walks, so the expected value grows with the record length); use a Hadamard
            variance or the exact discrete covariance instead.
        """
        t = check_finite("tau", tau)
        if np.any(t <= 0):
            raise InputError("tau: averaging times must be > 0 [s]")
        if self.q_irw > 0:
            raise InputError(
                "allan_variance: q_irw > 0, and the Allan variance of an integrated random walk depends on the "
                "record length (not stationary); set q_irw = 0 or use the discrete covariance (discretize)"
            )
        av = self.q_white / t + self.q_rw * t / 3.0 + self.quantum**2 / (4.0 * t**2)
        if self.sigma_gm > 0:
            av = av + allan_variance_gauss_markov(t, self.sigma_gm, self.tau_gm)
        return av

    def model(self, T: float, name: str = "imu_errors") -> Model:
        """Discrete 3-axis CasADi :class:`Model` of the sensor at period ``T`` (for the simulator).

        States: the drift states of each axis (``b_rw_x`` ...) and the quantisation residuals
        ``res_x, res_y, res_z`` [unit s]. Inputs ``u``: the true average rate/acceleration over the
        period in sensor axes (``y_true_x, y_true_y, y_true_z``). Disturbances ``w``: standard normal
        ``xi_*`` (``(1 + n_states)`` per axis). Outputs: measured increments ``dy_meas_*`` [unit s].
        Saturation and quantisation (with residual carry) are in the expressions (``fmin/fmax``, ``floor``).
        The same random draws give the same numbers as :meth:`simulate` (tested).
        """
        d = self.discretize(T)
        n = d.n
        axes = "xyz"
        xs = symbols([f"{s}_{a}" for a in axes for s in d.states] + [f"res_{a}" for a in axes])
        u = symbols([f"y_true_{a}" for a in axes])
        w = symbols([f"xi{k}_{a}" for a in axes for k in range(n + 1)])
        S = (1.0 + self.scale_factor) * np.eye(3) + self.misalignment
        y_lin = ca.mtimes(ca.DM(S), u)
        rhs, out = [], []
        for j in range(3):
            xj = xs[j * n : (j + 1) * n]
            xij = ca.mtimes(ca.DM(d.L), w[j * (n + 1) : (j + 1) * (n + 1)])
            inc = (y_lin[j] + d.b0) * T + (ca.dot(ca.DM(d.Cd), xj) if n else 0) + xij[0]
            if np.isfinite(self.saturation):
                inc = ca.fmin(ca.fmax(inc, -self.saturation * T), self.saturation * T)
            res = xs[3 * n + j]
            if self.quantum > 0:
                meas = ca.floor((res + inc) / self.quantum) * self.quantum
            else:
                meas = inc
            rhs.append(ca.mtimes(ca.DM(d.Ad), xj) + xij[1:] if n else ca.SX(0, 1))
            out.append(meas)
            rhs_res = res + inc - meas
            out_res = rhs_res
            rhs.append(out_res)
        x_next = ca.vertcat(*[rhs[2 * j] for j in range(3)], *[rhs[2 * j + 1] for j in range(3)])
        y = ca.vertcat(*out)
        return Model.build(
            name,
            x=xs,
            u=u,
            w=w,
            rhs=x_next,
            y=y,
            outputs=[f"dy_meas_{a}" for a in axes],
            kind="discrete",
            T=T,
        )


def goce_gyro_errors(tau_bias_s: float = 300.0) -> ErrorModel:
    """Gyro error model with the GOCE-like proposal figures of docs/REFERENCE.md.

    ARW 0.003 deg/sqrt(h), bias instability 0.01 deg/h (Gauss-Markov, correlation ``tau_bias_s``).

    Parameters
    ----------
    tau_bias_s : float
        Correlation time of the bias-instability model [s].

    Returns
    -------
    ErrorModel (rad/s). Canuto et al. (2018) Sec 8.2 (proposal values, not a data sheet).
    """
    return ErrorModel.from_datasheet(arw_deg_rth=0.003, bias_instability_deg_h=0.01, tau_bias_s=tau_bias_s)


def allan_variance_gauss_markov(tau, sigma, tau_c) -> np.ndarray:
    """Allan variance of a first-order Gauss-Markov process of steady sigma ``sigma``, correlation ``tau_c``.

    ``sigma_A^2(tau) = (2 sigma^2 tau_c / tau) [1 - (tau_c / (2 tau)) (3 - 4 e^{-tau/tau_c} + e^{-2 tau/tau_c})]``
    (IEEE Std 952 Annex C, exponentially correlated noise, with ``q_c = 2 sigma^2 / tau_c``).

    Returns
    -------
    numpy.ndarray, same shape as ``tau``.
    """
    t = check_finite("tau", tau)
    s = _nonneg("sigma", sigma, "unit")
    tc = _positive("tau_c", tau_c, "s")
    r = t / tc
    return (2.0 * s * s * tc / t) * (1.0 - (3.0 - 4.0 * np.exp(-r) + np.exp(-2.0 * r)) / (2.0 * r))


def _gm_peak() -> tuple[float, float]:
    from scipy.optimize import minimize_scalar

    r = minimize_scalar(lambda lt: -allan_variance_gauss_markov(np.exp(lt), 1.0, 1.0), bounds=(-2, 4), method="bounded")
    return float(np.sqrt(-r.fun)), float(np.exp(r.x))


GM_ALLAN_PEAK, GM_ALLAN_PEAK_TAU = _gm_peak()
"""Peak Allan deviation of a first-order Gauss-Markov process over its steady sigma (0.6174), and the
averaging time of the peak over the correlation time (1.89); computed once from
:func:`allan_variance_gauss_markov`."""


def allan_deviation(y, T: float, taus=None, n_taus: int = 40) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Overlapping Allan deviation of a rate-like signal sampled at period ``T`` (IEEE Std 952).

    With ``theta_k = T sum_{j<k} y_j`` (the integrated signal) and ``tau = m T``:
    ``sigma^2(tau) = sum_k (theta_{k+2m} - 2 theta_{k+m} + theta_k)^2 / (2 tau^2 (N - 2m))``.

    Parameters
    ----------
    y : array_like, shape (n,) or (n, k)
        Averages over each period (rate [rad/s], acceleration [m/s^2]); several signals as columns.
    T : float
        Sampling period [s].
    taus : array_like, optional
        Averaging times [s] (rounded to multiples ``m T``, ``1 <= m <= (n - 1) / 2``); default ``n_taus``
        log-spaced values.
    n_taus : int

    Returns
    -------
    tau : numpy.ndarray, (M,)
        Averaging times used [s].
    adev : numpy.ndarray, (M,) or (M, k)
        Overlapping Allan deviation [unit of y].
    n_eff : numpy.ndarray, (M,)
        Number of overlapping differences ``N - 2m`` (for confidence: the relative error of the
        deviation is about ``1 / sqrt(2 (N / m - 1))`` for white noise).
    """
    a = check_finite("y", y)
    if a.ndim not in (1, 2):
        raise ShapeError(f"y: expected shape (n,) or (n, k), got {a.shape}")
    T = _positive("T", T, "s")
    N = a.shape[0]
    if N < 3:
        raise InputError(f"y: the Allan deviation needs at least 3 samples, got {N}")
    one = a.ndim == 1
    a2 = a[:, None] if one else a
    theta = np.vstack([np.zeros((1, a2.shape[1])), np.cumsum(a2, axis=0) * T])
    m_max = (N - 1) // 2
    if taus is None:
        ms = np.unique(np.round(np.logspace(0, np.log10(m_max), n_taus)).astype(int))
    else:
        t = check_finite("taus", taus).reshape(-1)
        ms = np.unique(np.clip(np.round(t / T).astype(int), 1, m_max))
    out = np.empty((ms.size, a2.shape[1]))
    for k, m in enumerate(ms):
        d = theta[2 * m :] - 2.0 * theta[m:-m] + theta[: -2 * m]
        out[k] = np.sqrt(np.mean(d * d, axis=0) / (2.0 * (m * T) ** 2))
    adev = out[:, 0] if one else out
    return ms * T, adev, (N + 1 - 2 * ms).astype(float)


def log_slope(tau, adev, tau_lo: float, tau_hi: float) -> float:
    """Least-squares slope of ``log adev`` vs ``log tau`` on ``[tau_lo, tau_hi]`` (-1/2 white, +1/2 walk)."""
    t = check_finite("tau", tau)
    s = check_finite("adev", adev)
    sel = (t >= tau_lo) & (t <= tau_hi)
    if sel.sum() < 2:
        raise InputError(f"log_slope: fewer than 2 averaging times in [{tau_lo}, {tau_hi}] s; widen the range")
    return float(np.polyfit(np.log(t[sel]), np.log(s[sel]), 1)[0])


__all__ = [
    "DEG",
    "GM_ALLAN_PEAK",
    "GM_ALLAN_PEAK_TAU",
    "FLICKER_FLOOR",
    "arw_to_intensity",
    "rrw_to_intensity",
    "deg_per_hour",
    "asd_to_intensity",
    "vrw_to_intensity",
    "intensity_to_psd",
    "bias_instability_to_gm",
    "van_loan",
    "random_walk_increment_cov",
    "integrated_random_walk_cov",
    "gauss_markov_cov",
    "DiscreteError",
    "ErrorModel",
    "goce_gyro_errors",
    "allan_variance_gauss_markov",
    "allan_deviation",
    "log_slope",
]
