"""The GOCE-like mission: five modes around one mission state predictor, despin and Sun pointing with the
magnetic torquers, fine pointing with torquers and cold-gas thrusters, drag-free with ion thrusters, and the
generated onboard controller (Canuto et al. 2018, Ch 12; Canuto, Automatica 44(7) 2008).

The onboard step (one CasADi Function, exported to C) holds:

- the **mission state predictor**: a gyroless quaternion predictor for coarse pointing
  (:class:`emcraft.symbolic.quaternion_predictor.TorqueQuaternionPredictor`: rigid-body embedded model
  driven by the torque actually produced, gyroscopic term included, multiplicative correction, gains of
  the per-axis asymptotic pole placement at 10 mHz), three per-axis attitude predictors for fine
  pointing (axis inertia double integrator + torque disturbance, asymptotic pole placement, three gain
  sets), and the along-track drag-free predictor of ``ch11-drag-free`` (drag: random walk + orbital
  harmonic). Logic variables (one flag per mode, :mod:`emcraft.symbolic.modes`, plus ``despun`` inside
  coarse pointing) switch the measurements
  (coarse Earth/Sun sensor in mode 1, star tracker after), the gains and the laws. A star-tracker
  dropout (``st_valid = 0``) or an eclipse in coarse pointing (no Sun for the coarse sensor) makes the
  predictor coast and raises a flag;
- **coarse pointing** (mode 1, torquers only, no cold gas): after separation the B-dot law on the
  magnetometer (field direction through two 2 s filters, one-step difference, gain 4x the
  ``2 n (1 + sin xi_m) J_min`` of ``ch07-bdot-detumbling``) despins the spacecraft; ``despun`` latches when
  the field-direction rate has stayed below 3 mrad/s for 300 s. Then **Sun-nadir pointing**: the coarse
  Earth/Sun sensor's Sun and nadir directions give ``q_BS`` by TRIAD (Sun first: the solar wings' normal
  ``-y_B`` on the Sun, ``+z_B`` on the nadir projected orthogonal to it; for this dawn-dusk orbit the frame
  S is the orbital frame tilted by the Sun's 7.6 deg offset from the orbit normal), and an
  inertia-weighted PD (0.5 mHz, critically damped, no disturbance feedback: passive at any attitude)
  on the predicted attitude and rate, distributed by the inertia-weighted least-squares torquer
  allocation :func:`emcraft.symbolic.wheels.magnetic_allocation` (the plain projection let yaw
  demands spin the 16x lighter roll axis: the acquisition diverged);
- **fine pointing**: per-axis state feedback + disturbance rejection; the magnetic torquers give the
  part of the demand orthogonal to the measured field, the cold-gas thrusters (GOCE carries eight) the
  rest. The torque actually commanded is the command the embedded models see. At the coarse -> fine 1
  switch the attitude reference moves from S to the orbital frame without a bump: a reference offset
  ``r = theta_st - theta_hat`` is set (the predictor sees no step) and ramped to zero over one period of
  the yaw weathervane mode (:func:`reference_transfer_time`, 2160 s: a constant-rate ramp lasting one
  period of that lightly damped mode leaves it at rest); fine 2 is entered only when ``r = 0``;
- **two actuator variants** (``Config.actuation``; every run flies both, the second with ``flown_``
  metrics): ``"hybrid"`` as above; ``"magnetic"``, **as flown**: in the science modes (fine 2 and the two
  drag-free modes) the torquers only, commanded by the time-varying LQR of ``ch12-magnetic-pointing``
  (:func:`magnetic_lqr_gains`, gain table uploaded by time as 27 references), no cold gas; the
  cold-gas thrusters only damp the acquisition (fine 1). Why: with the torquers only, the yaw
  weathervane mode left by coarse pointing (tens of mrad) is hardly damped (yaw torque exists only away
  from the poles, and every yaw torque comes with a roll torque on the 16x lighter roll axis; the LQR
  and an inertia-weighted PD tried in fine 1 both left a +-70 mrad yaw oscillation over 3000 s);
- **drag-free**: the drag predictor of ``ch11`` runs from the start with the thrust actually commanded;
  the thrust is nominal in modes 1-3, the predicted drag fed forward in mode 4 (preparatory) and the
  ``ch11`` control law in mode 5 (normal), so the loop closes on a thrust that already matches the drag;
- the **mode manager**: (1) coarse pointing, (2) fine pointing 1, (3) fine pointing 2, (4) drag-free
  preparatory, (5) drag-free normal, with entry conditions on the despin, predicted rates and attitude
  errors, sensor validity, the reference offset and the drag model error. Requests that violate them are
  refused (the mode is kept) with the reasons.

Truth: GOCE-like inertia (pitch unstable in gravity gradient) on a 255 km circular dawn-dusk orbit of
96.7 deg (Sun from :func:`emcraft.symbolic.sun.sun_position` at 2009-11-01: 82 deg from the orbit plane,
no eclipse; the Earth's cylindrical shadow is modelled), gravity-gradient torque, magnetic torquers
(400 A m^2) in the IGRF-2020 tilted dipole rotating with the Earth, an environment torque (constant +
orbital harmonic, proposal) and the fins' weathervane stiffness (0.02 N m/rad, proposal; see
``goce.json``), the drag-free truth of ``ch11`` (ion thruster range, resolution, slew, lag); sensors:
star tracker (2/15 arcsec), coarse Earth/Sun sensor (Sun and nadir directions, 0.5 deg per axis, Sun
presence), magnetometer (100 nT), accelerometer (2e-11 m/s^2/sqrt(Hz)). Separation: 120 deg from the
orbital frame, rates (2, -1.5, 1) deg/s (quick: (0.5, -0.4, 0.3) deg/s).

Claims (full: separation -> despin -> Sun pointing -> fine 1 -> fine 2 -> DF prep -> one orbit of
drag-free normal, 23 200 s; quick: lower separation rates, a 20 min normal phase, 8 900 s); measured
values full / quick (seed 12):

- the mode sequence coarse -> fine 1 -> fine 2 -> drag-free preparatory -> drag-free normal is
  completed (fine 1 entered at 13 736 / 4 614 s); an early request of drag-free normal (during coarse
  pointing) is refused;
- coarse pointing with the torquers only: the despin ends (7 110 / 1 690 s after separation from 2.7 /
  0.7 deg/s) with the body rate below 0.3 deg/s (0.04 / 0.09 deg/s); over the last minute of coarse
  pointing (the hand-over) the solar wings' normal is within 8 deg of the Sun (3.3 / 3.6 deg); no cold-gas torque is
  commanded; the model error over the 60 s after the switch to fine 1 stays below 10 mrad, the coarse
  sensor's 1-sigma scale (2.7 / 3.8 mrad: the rate of S relative to O is the only mismatch); the
  reference transfer takes one yaw period, 2162 s;
- ECSS requirements in drag-free normal mode (bounds are proposals in ``studies/data/goce.json``):
  attitude APE and RPE (60 s windows, 99.7 %), attitude-error ASD on 5-100 mHz, residual
  non-gravitational acceleration ASD below 0.025 um/s^2/sqrt(Hz) on 5-100 mHz (APE 0.090 / 0.078 mrad of
  0.5, RPE 0.007 / 0.006 mrad of 0.05, attitude ASD ratio 0.42 / 0.42, acceleration ASD ratio 0.23 / 0.25);
- the stability inequalities hold: drag-free loop with the thruster lag (margin >= 0.5), each attitude
  axis with a 50 ms residual latency and a 10 % inertia error (margin >= 0.3); the drag-free
  performance inequality holds on 5-100 mHz;
- ion thrust within 1-20 mN and dipoles within 400 A m^2 at every sample; the thrust step at the
  drag-free switch below 2 mN; during a 30 s star-tracker dropout the predictor coasts (flag raised) and
  the attitude error stays within the APE bound;
- the generated C (gcc -O2 -Wall -Werror, no allocation, valgrind clean on the first 2000 steps) run by
  the C harness on the recorded inputs of the whole simulation equals the CasADi step (max relative
  difference <= 1e-12);
- as flown (``flown_``): the mode sequence is completed; in drag-free normal mode APE and RPE 60 s within
  the magnetic-only proposals 5 and 0.5 mrad (full 3.3 / 0.22 mrad, quick 0.97 / 0.15 mrad), the residual
  acceleration ASD below 0.025 um/s^2/sqrt(Hz) (ratio 0.23 / 0.25), no cold-gas torque in fine 2 and
  the drag-free modes, dipoles within 400 A m^2, thrust within 1-20 mN, its generated C equal to its
  CasADi step. Not claimed: the attitude-error ASD proposal of 100 urad/sqrt(Hz) is NOT met with the
  torquers only (14 / 8.3 x at the 5 mHz end of the band, yaw; the requirement table reports it as
  FAIL): the yaw moves by mrad at orbital frequencies with the torquers only (the LQR's ~1 mHz
  bandwidth, the lightly damped weathervane mode), and on 400 s Welch segments that motion reaches the
  5 mHz end of the band (the median in-band ASD is ~0.2 urad/sqrt(Hz), far below the mask); the hybrid
  meets it (ratio 0.42). A zero-phase high-pass before Welch was tried to separate leakage from in-band
  motion: ``sosfiltfilt`` start-up transients put more power at 2.5-5 mHz than they removed, so the
  estimator was left as it is (a longer record is the clean answer).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from dataclasses import replace as dataclasses_replace
from pathlib import Path

import casadi as ca
import numpy as np

from ..design.emc import (
    assemble_controller,
    design_control_law,
    design_predictor,
    embedded_model,
    integrator_chain,
    nominal_plant,
)
from ..design.inequalities import delay_uncertainty, parametric_uncertainty, stability_inequality
from ..design.poles import spread_geometric
from ..design.sensitivity import frequency_grid, loop_sensitivity
from ..sim.closed_loop import ClosedLoop, Sensor, actuator_model, white_noise_sensor
from ..sim.requirements import ape, asd_bound, requirement_table, rpe
from ..symbolic.attitude import dcm_from_quat, small_angle_error
from ..symbolic.codegen import export_controller, run_harness
from ..symbolic.constants import DEG, OMEGA_EARTH, R_EARTH
from ..symbolic.controller import Controller
from ..symbolic.dragfree import drag_free_truth, velocity_accumulator
from ..symbolic.errors import InputError
from ..symbolic.frames import dcm_EN, dcm_ON_from_rv
from ..symbolic.magnetic import dipole_field, igrf_dipole
from ..symbolic.model import Model, connect, names_of, rename, symbols
from ..symbolic.modes import Condition, Mode, ModeManager, mode_flags, select
from ..symbolic.rigid_body import orbital_attitude_model
from ..symbolic.sensor_errors import ErrorModel
from ..symbolic.sensors import ARCSEC, StarTracker
from ..symbolic.spectral import welch_psd, white_noise_sigma
from ..symbolic.wheels import magnetic_allocation, magnetic_torque, magnetorquer_command
from . import ch11_drag_free as df
from .framework import StudyResult, claim, holds
from .goce_data import goce, goce_inertia

NAME = "goce"
CHAPTER = 12
CLAIM = "GOCE-like mission: 5 modes around one predictor; ECSS pointing and drag-free requirements met; C == CasADi"

MODES = ("coarse", "fine1", "fine2", "df_prep", "df_normal")
TELEMETRY = ("rate_norm", "att_err", "st_valid", "df_em", "t_in_mode", "despun", "ref_offset")


@dataclass(frozen=True)
class Config:
    """Mission scenario (times in s from the start).

    Attributes
    ----------
    T : float
        Control period [s].
    initial_error_deg : float
        Initial attitude of B relative to the orbital frame O: a rotation about (1, 1, 1)/sqrt 3 [deg].
    initial_rate_deg_s : tuple of float
        Initial rate ``omega_BO_B`` after separation [deg/s] (despun in coarse pointing).
    epoch_jd : float
        Julian date of the run: the Sun declination (:func:`emcraft.symbolic.sun.sun_position`); the orbit
        is dawn-dusk (ascending node at 18 h local time). Default 2009-11-01 0h (GOCE science phase,
        proposal): the Sun is 82 deg from the orbit plane, no eclipse (eclipses need less than 74 deg at
        255 km: within ~2 weeks of the December solstice for this geometry).
    t_request_fine2, t_request_prep, t_request_normal : float
        Times of the mode requests [s] (fine 1 is entered automatically).
    t_early_request : float
        Time of the early (refused) drag-free request [s].
    normal_duration : float
        Time in drag-free normal mode after the request [s].
    dropout : tuple of float
        Star-tracker dropout window [s], relative to the start of drag-free normal.
    m_max : float
        Dipole limit per torquer [A m^2].
    tau_thr_max, tau_thr_quantum : float
        Cold-gas thruster torque limit and resolution per axis [N m] (proposal).
    f_pred, f_ctrl : tuple of float
        Predictor and control centre frequencies of the three gain sets [Hz] (coarse, fine 1, fine 2).
    tau_env, tau_env_orb : tuple of float
        Environment torque: constant and orbital-harmonic amplitude per axis [N m] (proposal).
    latency, inertia_error : float
        Residual actuation latency [s] and relative inertia error of the attitude stability inequality
        (proposals).
    sigma_coarse_deg, sigma_mag : float
        Coarse Earth/Sun sensor (per direction and transverse axis) [deg] and magnetometer [T] noise, 1 sigma.
    tau_bdot : float
        Time constant of each of the two first-order filters on the measured field direction before the
        B-dot difference [s].
    bdot_gain_factor : float
        B-dot gain relative to ``k = 2 n (1 + sin xi_m) J_min`` (Avanzini & Giulietti 2012; ``ch07``).
    despin_exit_rate, despin_calm_time : float
        Despin ends when the filtered field-direction rate stays below ``despin_exit_rate`` [rad/s] for
        ``despin_calm_time`` [s].
    ref_transfer_time : float or None
        Duration of the reference transfer from the Sun-nadir frame to the orbital frame in fine
        pointing 1 (a constant-rate ramp per axis) [s]; ``None`` (default): one period of the yaw
        weathervane mode (:func:`reference_transfer_time`), so that the ramp leaves that lightly damped mode
        at rest (a ramp of duration ``D`` excites it by ``sinc(omega D / 2)``).
    f_coarse_pred : float
        Centre frequency of the gyroless quaternion predictor of coarse pointing [Hz] (asymptotic pole
        placement of the per-axis model, poles spread 1.5x).
    f_coarse_law : float
        Natural frequency of the coarse-pointing PD law [Hz] (critically damped, inertia weighted: the
        same angular acceleration per axis), low against the field's rotation in body axes (~2 n) as the
        averaged magnetic control requires.
    actuation : {"hybrid", "magnetic"}
        Attitude actuation in fine pointing and drag-free (coarse pointing is torquers only either way):
        ``"hybrid"`` the torquers + the cold-gas thrusters for the part of the demand along the field;
        ``"magnetic"`` the torquers only, commanded by the time-varying LQR of
        :func:`magnetic_lqr_gains` (GOCE as flown; the gains are the 27 extra references ``K_i_j``).
    autonomous : bool
        Mode sequence without ground requests after coarse pointing (:func:`mode_manager`): for campaigns
        whose acquisition time varies (``goce-montecarlo`` from random separation states).
    fly_as_flown : bool
        With ``actuation="hybrid"``, :func:`run` also flies the ``"magnetic"`` variant (same seed) and
        reports it with ``flown_`` metrics and claims.
    lqr_period, lqr_theta, lqr_omega, lqr_dipole : float or tuple of float
        Gain-table step [s] and cost scales (attitude [rad], rate [rad/s], dipole [A m^2]) of the
        magnetic-only LQR (those of ``ch12-magnetic-pointing``).
    seed : int
    """

    T: float = goce("control_period")
    initial_error_deg: float = 120.0
    initial_rate_deg_s: tuple[float, float, float] = (2.0, -1.5, 1.0)
    epoch_jd: float = 2455136.5
    t_early_request: float = 60.0
    t_request_fine2: float = 16800.0
    t_request_prep: float = 17400.0
    t_request_normal: float = 17800.0
    normal_duration: float = 5400.0
    dropout: tuple[float, float] = (600.0, 630.0)
    m_max: float = goce("torquer_dipole_max")
    tau_thr_max: float = 0.01
    tau_thr_quantum: float = 1e-6
    f_pred: tuple[float, float, float] = (0.0015, 0.0025, 0.003)
    f_ctrl: tuple[float, float, float] = (0.002, 0.003, 0.004)
    tau_env: tuple[float, float, float] = (2e-5, 5e-5, 2e-5)
    tau_env_orb: tuple[float, float, float] = (1e-5, 3e-5, 1e-5)
    latency: float = 0.05
    inertia_error: float = 0.1
    sigma_coarse_deg: float = 0.5
    sigma_mag: float = 1e-7
    tau_bdot: float = 2.0
    bdot_gain_factor: float = 4.0
    despin_exit_rate: float = 3e-3
    despin_calm_time: float = 300.0
    ref_transfer_time: float | None = None
    f_coarse_pred: float = 0.01
    f_coarse_law: float = 5e-4
    actuation: str = "hybrid"
    autonomous: bool = False
    fly_as_flown: bool = True
    lqr_period: float = 5.0
    lqr_theta: tuple[float, float, float] = (3e-4, 1e-3, 3e-3)
    lqr_omega: tuple[float, float, float] = (1.0, 1.0, 1.0)
    lqr_dipole: float = 50.0
    seed: int = 12

    def __post_init__(self):
        if self.actuation not in ("hybrid", "magnetic"):
            raise InputError(
                f"actuation: expected 'hybrid' (torquers + cold-gas thrusters in fine pointing) or 'magnetic' "
                f"(torquers only, as GOCE flew), got {self.actuation!r}"
            )

    @classmethod
    def quick(cls) -> Config:
        """Separation rates 4x lower (despin in ~30 min), shortened phases and a 20 min normal phase (CI)."""
        return cls(initial_rate_deg_s=(0.5, -0.4, 0.3), t_request_fine2=7200.0, t_request_prep=7500.0,
                   t_request_normal=7700.0, normal_duration=1200.0)  # fmt: skip

    @property
    def duration(self) -> float:
        """Total simulated time [s]."""
        return self.t_request_normal + self.normal_duration


# ---------------------------------------------------------------------- requirements (proposals)
def requirements(actuation: str = "hybrid") -> dict:
    """Attitude and drag-free requirements (GOCE-like; attitude bounds are proposals, goce.json).

    ``actuation="magnetic"`` (torquers only, as flown) takes the APE and RPE bounds proposed for
    magnetic-only pointing (5 and 0.5 mrad), the others are the same. Canuto et al. (2018), Ch 12.
    """
    mag = "_magnetic" if actuation == "magnetic" else ""
    return {
        "ape": goce(f"attitude_ape_req{mag}_mrad") * 1e-3,
        "rpe": goce(f"attitude_rpe_60s_req{mag}_mrad") * 1e-3,
        "att_asd": goce("attitude_asd_req_urad_rhz") * 1e-6,
        "accel_asd": goce("drag_free_asd_req"),
        "band": tuple(goce("measurement_band_Hz")),
    }


# ---------------------------------------------------------------------- truth
def orbit(cfg: Config) -> dict:
    """Circular-orbit figures (shared with ``ch11-drag-free``).

    Canuto et al. (2018), Ch 12.
    """
    return df.orbit(df.Config(T=cfg.T))


def sun_direction(epoch_jd: float) -> np.ndarray:
    """Unit Sun direction in N for the dawn-dusk orbit of this study (ascending node at 18 h local time).

    The truth orbit has its node at right ascension 0, so the Sun is placed at right ascension -90 deg
    with the declination of :func:`emcraft.symbolic.sun.sun_position` at ``epoch_jd`` (constant over the
    run: the Sun moves ~1 deg/day). Returns shape ``(3,)``. Canuto et al. (2018), Ch 3.6 and 12.
    """
    from ..symbolic.sun import sun_position

    r = np.asarray(sun_position(float(epoch_jd)), dtype=float).reshape(3)
    dec = np.arcsin(r[2] / np.linalg.norm(r))
    return np.array([0.0, -np.cos(dec), np.sin(dec)])


def magnetic_environment(
    n: float, a: float, inc: float, tau_env, tau_env_orb, k_aero: float = 0.0, name: str = "mag_env", sun_N=None
) -> Model:
    """Magnetic torquer torque ``m x b_B`` in the rotating tilted dipole, plus the environment torque.

    The environment torque is a constant plus an orbital harmonic (``tau_env``, ``tau_env_orb`` [N m]) and
    the weathervane stiffness of the tail fins ``-k_aero (0, theta_y, theta_z)`` [N m/rad] on the small
    pitch and yaw angles of B relative to O (``theta = 2 sign(q0) q_1..3``).

    Inputs ``m_B_x..z`` [A m^2], the cold-gas thruster torque ``tau_thr_B_x..z`` [N m] and the attitude
    ``q_in_0..3`` (of B relative to O); outputs ``tau_mag_B_x..z`` (actuator torque ``m x b + tau_thr``)
    [N m], ``tau_env_B_x..z`` [N m], the field ``B_B_x..z`` [T], and the unit directions of the Sun
    ``s_B_x..z`` (``sun_N``, shape ``(3,)``, default that of :func:`sun_direction` at the default epoch)
    and of the nadir ``nadir_B_x..z`` (seen by the coarse Earth/Sun sensor) [-], and ``sun_visible``
    (0 in the Earth's cylindrical shadow, else 1). The orbit is
    circular (radius ``a``, inclination ``inc``, node at 0, argument of latitude ``n t``); the Earth
    turns at ``OMEGA_EARTH`` from ``theta = 0`` at ``t = 0``. Canuto et al. (2018), Ch 4.6 and 9.7.
    """
    t = ca.SX.sym("t")
    m = symbols("m_B_x m_B_y m_B_z")
    tau_thr = symbols("tau_thr_B_x tau_thr_B_y tau_thr_B_z")
    q = symbols("q_in_0 q_in_1 q_in_2 q_in_3")
    u_arg = n * t
    r_N = a * ca.vertcat(ca.cos(u_arg), ca.sin(u_arg) * np.cos(inc), ca.sin(u_arg) * np.sin(inc))
    v_N = a * n * ca.vertcat(-ca.sin(u_arg), ca.cos(u_arg) * np.cos(inc), ca.cos(u_arg) * np.sin(inc))
    D_EN = dcm_EN(OMEGA_EARTH * t)
    B_N = ca.mtimes(D_EN.T, dipole_field(ca.mtimes(D_EN, r_N), ca.DM(igrf_dipole(2020.0))))

    D_BN = ca.mtimes(dcm_from_quat(q), dcm_ON_from_rv(r_N, v_N))
    B_B = ca.mtimes(D_BN, B_N)
    s_N = sun_direction(Config.epoch_jd) if sun_N is None else np.asarray(sun_N, dtype=float).reshape(3)
    s_B = ca.mtimes(D_BN, ca.DM(s_N / np.linalg.norm(s_N)))
    nadir_B = ca.mtimes(D_BN, -r_N / a)
    # cylindrical shadow of the Earth (Sun at infinity): no Sun for the coarse sensor in eclipse
    s_dir = ca.DM(s_N / np.linalg.norm(s_N))
    along = ca.dot(r_N, s_dir)
    sun_visible = ca.if_else(ca.logic_and(along < 0, ca.norm_2(r_N - along * s_dir) < R_EARTH), 0, 1)
    tau_mag = magnetic_torque(m, B_B) + tau_thr
    theta = 2 * ca.sign(q[0]) * q[1:4]
    tau_env = ca.DM(tau_env) + ca.DM(tau_env_orb) * ca.sin(n * t + 0.4) - k_aero * ca.vertcat(0, theta[1], theta[2])
    y = ca.vertcat(tau_mag, tau_env, B_B, s_B, nadir_B, sun_visible)
    outs = [f"tau_mag_B_{c}" for c in "xyz"] + [f"tau_env_B_{c}" for c in "xyz"] + [f"B_B_{c}" for c in "xyz"]
    outs += [f"s_B_{c}" for c in "xyz"] + [f"nadir_B_{c}" for c in "xyz"] + ["sun_visible"]
    return Model.build(name, t=t, x=ca.SX(0, 1), u=ca.vertcat(m, tau_thr, q), rhs=ca.SX(0, 1), y=y, outputs=outs)


def truth(cfg: Config, orb: dict) -> Model:
    """Attitude (orbital frame, gravity gradient) + magnetic environment + drag-free truth, connected.

    Canuto et al. (2018), Ch 12.
    """
    a = R_EARTH + goce("mean_altitude_km") * 1e3
    body = orbital_attitude_model(goce_inertia("launch"), orbit_rate=orb["n"], name="goce_attitude")
    env = magnetic_environment(
        orb["n"], a, goce("inclination_deg") * DEG, cfg.tau_env, cfg.tau_env_orb, goce("aero_stiffness_pitch_yaw"),
        sun_N=sun_direction(cfg.epoch_jd),
    )  # fmt: skip
    dft = drag_free_truth(mass=goce("mass_launch"), drag_mean=orb["drag_mean"], n_orb=orb["n"])
    wiring = {f"tau_B_{c}": f"tau_mag_B_{c}" for c in "xyz"}
    wiring.update({f"tau_d_B_{c}": f"tau_env_B_{c}" for c in "xyz"})
    wiring.update({f"q_in_{k}": f"q_BO_{k}" for k in range(4)})
    return connect([body, env, dft], wiring, name="goce_truth")


def sensors(cfg: Config) -> list[Sensor]:
    """Star tracker, coarse Earth/Sun sensor, magnetometer, accelerometer, star-tracker validity.

    The coarse Earth/Sun sensor (GOCE's CESS) measures the unit Sun and nadir directions in B with white
    noise of ``sigma_coarse_deg`` on each component (``s_B_x..z_meas``, ``nadir_B_x..z_meas``) and
    whether it sees the Sun (``sun_visible_meas``, 0 in eclipse); the onboard step normalises the
    directions and builds the attitude by TRIAD, and coasts on its prediction without the Sun.

    Canuto et al. (2018), Ch 12.
    """
    st = StarTracker(sigma_cross=goce("star_tracker_noise_cross_arcsec") * ARCSEC,
                     sigma_boresight=goce("star_tracker_noise_boresight_arcsec") * ARCSEC, T=cfg.T)  # fmt: skip
    st_m = rename(st.model("B"), {f"q_BN_meas_{k}": f"q_st_{k}" for k in range(4)}, prefix="st_", name="star_tracker")
    cess_in = [f"s_B_{c}" for c in "xyz"] + [f"nadir_B_{c}" for c in "xyz"]
    acc = ErrorModel.from_accelerometer(asd_m_s2_rhz=df.Config().asd_accel).model(cfg.T, name="accelerometer")
    acc_m = connect([acc, velocity_accumulator(cfg.T)], {"dv_in": "dy_meas_x"}, name="accel_dv", outputs=["v_meas"])
    t = ca.SX.sym("t")
    t0, t1 = cfg.t_request_normal + cfg.dropout[0], cfg.t_request_normal + cfg.dropout[1]
    valid = ca.if_else(ca.logic_and(t >= t0, t < t1), 0, 1)
    val_m = Model.build("st_health", t=t, x=ca.SX(0, 1), rhs=ca.SX(0, 1), y=valid, outputs=["st_valid"])
    return [
        Sensor(st_m, cfg.T, wiring={f"st_q_BN_{k}": f"q_BO_{k}" for k in range(4)}),
        white_noise_sensor("cess", cess_in, cfg.sigma_coarse_deg * DEG, cfg.T),
        white_noise_sensor("cess_sun_presence", ["sun_visible"], 0.0, cfg.T),
        white_noise_sensor("magnetometer", [f"B_B_{c}" for c in "xyz"], cfg.sigma_mag, cfg.T),
        Sensor(acc_m, cfg.T, wiring={"y_true_x": "a_ng", "y_true_y": "zero_y", "y_true_z": "zero_z"}),
        Sensor(val_m, cfg.T),
    ]


# ---------------------------------------------------------------------- design
def axis_designs(cfg: Config) -> list[list[dict]]:
    """Per axis (x, y, z) and per gain set (coarse, fine 1, fine 2): predictor and control law.

    Canuto et al. (2018), Ch 12.
    """
    J = np.diag(goce_inertia("launch"))
    out = []
    for axis in range(3):
        x, u, w = symbols("theta omega"), symbols("tau"), symbols("d_tau")
        m = Model.build(f"axis_{'xyz'[axis]}", x=x, u=u, w=w, rhs=ca.vertcat(x[1], (u[0] + w[0]) / J[axis]),
                        y=x[0], outputs=["theta_meas"])  # fmt: skip
        em = embedded_model(m, cfg.T, disturbances=[integrator_chain("dt", 1, cfg.T)], into={"d_tau": "dt"},
                            noise=["theta", "omega", "dt_0"])  # fmt: skip
        sets = []
        for fp, fc in zip(cfg.f_pred, cfg.f_ctrl):
            pr = design_predictor(em, f=spread_geometric(fp, 1.5, 3))
            law = design_control_law(em, f=spread_geometric(fc, 1.3, 2))
            sets.append({"em": em, "predictor": pr, "law": law})
        out.append(sets)
    return out


# ---------------------------------------------------------------------- magnetic-only pointing (as flown)
def linear_attitude(orb: dict, k_aero: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Small-angle attitude dynamics about the orbital frame: ``d/dt (theta, omega) = A x + B_tau tau``.

    Linearised from :func:`emcraft.symbolic.rigid_body.orbital_attitude_model` (GOCE inertia, gravity
    gradient, orbital-rate coupling) at ``q_BO = 1``, plus the fins' weathervane stiffness ``k_aero`` on
    pitch and yaw [N m/rad] (default ``aero_stiffness_pitch_yaw`` of ``goce.json``, as :func:`truth`).
    Returns ``A`` (6, 6) [1/s, 1/s^2] and ``B_tau`` (6, 3) [1/(kg m^2)]. Canuto et al. (2018), Ch 7.4.
    """
    body = orbital_attitude_model(goce_inertia("launch"), orbit_rate=orb["n"])
    th, w, tau = ca.SX.sym("th", 3), ca.SX.sym("w", 3), ca.SX.sym("tau", 3)
    q = ca.vertcat(ca.sqrt(1 - ca.sumsqr(th) / 4), th / 2)
    xd = body.f(0.0, ca.vertcat(q, w), tau, ca.DM.zeros(3), body.p())
    rhs = ca.vertcat(2 * xd[1:4], xd[4:7])
    x = ca.vertcat(th, w)
    f = ca.Function("lin", [x, tau], [ca.jacobian(rhs, x), ca.jacobian(rhs, tau)])
    A, Bt = (np.asarray(v) for v in f(np.zeros(6), np.zeros(3)))
    k = goce("aero_stiffness_pitch_yaw") if k_aero is None else float(k_aero)
    A = A + Bt @ np.hstack([np.diag([0.0, -k, -k]), np.zeros((3, 3))])
    return A, Bt


def field_orbital(orb: dict, t: np.ndarray) -> np.ndarray:
    """Predicted field in the orbital frame [T], shape ``(n, 3)``, at times ``t`` [s], shape ``(n,)``: the
    :func:`magnetic_environment` model (IGRF-2020 tilted dipole rotating with the Earth, this study's
    circular orbit) at the nominal attitude. Canuto et al. (2018), Ch 4.6."""
    t = np.asarray(t, dtype=float).reshape(-1)
    a = R_EARTH + goce("mean_altitude_km") * 1e3
    env = magnetic_environment(orb["n"], a, goce("inclination_deg") * DEG, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    u = np.r_[np.zeros(6), 1.0, 0.0, 0.0, 0.0]
    y = np.asarray(env.h.map(t.size)(t.reshape(1, -1), ca.DM(0, 1), u, ca.DM(0, 1), ca.DM(0, 1)))
    return y[6:9].T


def magnetic_lqr_gains(
    orb: dict,
    horizon: float,
    *,
    period: float,
    theta: tuple,
    omega: tuple,
    dipole: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Time-varying LQR on the predicted field: dipole ``m = -K(t) (theta, omega, d)``.

    Discrete model at ``period`` (ZOH of the small-angle dynamics, :func:`linear_attitude`) with the
    torque ``m x b_O(t)`` of the predicted field (:func:`field_orbital`), augmented with a constant torque
    disturbance per axis (the EMC disturbance states, uncontrollable, not weighted); gains by
    :func:`emcraft.design.lq.time_varying_lqr` over ``horizon`` + one orbit (so that the end effect is
    gone), cost ``sum theta_i^2/theta_i^2 + omega_i^2/omega_i^2 + |m|^2/dipole^2`` (``omega = 1 rad/s``: rate
    not weighted). The field is periodic at orbital frequency up to the Earth's rotation, so the gains are
    a periodic-like schedule uploaded as a time table. Canuto et al. (2018), Ch 12 and Ch 13.

    Parameters
    ----------
    orb : dict
        From :func:`orbit`.
    horizon : float
        Time the table must cover [s].
    period : float
        Step of the recursion and of the table [s].
    theta, omega : tuple of float
        Per-axis cost scales on attitude [rad] and rate [rad/s].
    dipole : float
        Cost scale on the dipole [A m^2]. (Defaults of the mission: ``Config.lqr_*``.)

    Returns
    -------
    t_k : numpy.ndarray, (N,)
        Start times of the gain intervals [s].
    K : numpy.ndarray, (N, 3, 9)
        Gains, columns ``theta_x..z, omega_x..z, d_x..z`` [A m^2 per rad, per rad/s, per N m].
    """
    from scipy.linalg import expm

    from ..design.lq import time_varying_lqr
    from ..symbolic.attitude import skew

    A, Bt = linear_attitude(orb)
    M = np.zeros((9, 9))
    M[:6, :6], M[:6, 6:] = A, Bt
    E = expm(M * period)
    Ad, Bd = E[:6, :6], E[:6, 6:]
    Aa = np.block([[Ad, Bd], [np.zeros((3, 6)), np.eye(3)]])
    n_k = int(np.ceil((horizon + 2 * np.pi / orb["n"]) / period))
    t_k = np.arange(n_k) * period
    b = field_orbital(orb, t_k + period / 2)
    Ba = np.array([np.vstack([Bd @ -np.asarray(skew(bk)), np.zeros((3, 3))]) for bk in b])
    w = list(np.asarray(theta, dtype=float) ** -2) + list(np.asarray(omega, dtype=float) ** -2) + [0.0] * 3
    K = time_varying_lqr(Aa, Ba, np.diag(w) * period, np.eye(3) * dipole**-2 * period)
    return t_k, K


def magnetic_lqr_command(gains, x_hat, m_max: float, orb: dict):
    """Dipole of the time-varying LQR from the per-axis predictor states, saturated by scaling.

    Parameters
    ----------
    gains : casadi.SX, (27,)
        The current row of the :func:`magnetic_lqr_gains` table, row-major ``(3, 9)``.
    x_hat : casadi.SX, (9,)
        Per-axis predictor states ``(theta, omega, d)`` of x, y, z [rad, rad/s, N m].
    m_max : float
        Dipole limit per torquer [A m^2].
    orb : dict
        From :func:`orbit` (for the linear model of :func:`linear_attitude`).

    Returns
    -------
    (m_cmd (3,), m_raw (3,), s)
        Saturated (direction kept) and unsaturated dipole [A m^2], and the scale ``s`` in ``(0, 1]``. The per-axis predictors lump stiffness and
        coupling into ``d_hat``; the LQR model has them in ``A``, so the LQR sees ``d_hat - J A_omega x``
        (nothing counted twice). Canuto et al. (2018), Ch 12.
    """
    Kt = ca.reshape(gains, 9, 3).T
    A_lin, _ = linear_attitude(orb)
    x6 = ca.vertcat(x_hat[0::3], x_hat[1::3])
    d_eff = x_hat[2::3] - ca.mtimes(ca.DM(np.diag(np.diag(goce_inertia("launch"))) @ A_lin[3:6]), x6)
    m_raw = -ca.mtimes(Kt, ca.vertcat(x6, d_eff))
    s = ca.fmin(1, m_max / ca.fmax(ca.mmax(ca.fabs(m_raw)), 1e-300))
    return s * m_raw, m_raw, s


def attitude_inequalities(cfg: Config, designs) -> list[dict]:
    """Stability inequality of each attitude axis loop in the normal-mode gain set (fine 2).

    Uncertainties: a residual actuation latency ``cfg.latency`` beyond the one-step delay of the design
    and an inertia (gain) error of ``cfg.inertia_error`` (both proposals).

    Parameters
    ----------
    cfg : Config
    designs : list
        From :func:`axis_designs`.

    Returns
    -------
    list of dict
        Per axis: ``sensitivity`` and ``stability`` (``StabilityCheck``). Canuto et al. (2018), Ch 14.6.
    """
    out = []
    f = frequency_grid(cfg.T, 1e-5, 500)
    unc = [delay_uncertainty(cfg.latency), parametric_uncertainty(cfg.inertia_error)]
    for axis in range(3):
        d = designs[axis][2]
        ctrl = assemble_controller(d["predictor"], d["law"], None, name=f"att_{'xyz'[axis]}")
        sens = loop_sensitivity(ctrl, nominal_plant(d["em"]), f)
        out.append({"sensitivity": sens, "stability": stability_inequality(sens, unc)})
    return out


def mode_manager(actuation: str = "hybrid", autonomous: bool = False) -> ModeManager:
    """The five modes and their entry conditions (telemetry from the mission state predictor).

    Coarse pointing has two phases inside the mode, switched by the logic variable ``despun``: B-dot
    despin, then Sun-nadir pointing. Fine pointing 1 is entered automatically when the despin is over and
    the Sun-nadir pointing has settled; fine pointing 2 only when the reference transfer to the orbital
    frame is complete (``ref_offset = 0``). The attitude-error thresholds of fine 2 and of the drag-free
    modes are 3 and 1 mrad with the cold-gas thrusters (``actuation="hybrid"``) and 10 and 5 mrad with the
    torquers only (``"magnetic"``: the magnetic-only APE proposal is 5 mrad). With ``autonomous`` the sequence needs no ground request: fine 2, DF prep and DF normal are entered
    automatically when their conditions hold, after dwelling 300 s in fine 2 before DF prep (requests are
    still honoured). Canuto et al. (2018), Ch 12.
    """
    e2, e_df = (0.01, 5e-3) if actuation == "magnetic" else (3e-3, 1e-3)
    dwell = (Condition("t_in_mode", ">=", 300.0, "s"),) if autonomous else ()
    return ModeManager(
        [
            Mode("coarse"),
            Mode(
                "fine1",
                (
                    Condition("despun", ">=", 1.0),
                    Condition("t_in_mode", ">=", 600.0, "s"),
                    Condition("rate_norm", "<", 3e-4, "rad/s"),
                    Condition("att_err", "<", 0.05, "rad"),
                    Condition("st_valid", ">=", 1.0),
                ),
                ("coarse",),
                auto=True,
            ),
            Mode(
                "fine2",
                (
                    Condition("ref_offset", "<", 1e-9, "rad"),
                    Condition("att_err", "<", e2, "rad"),
                    Condition("st_valid", ">=", 1.0),
                ),
                ("fine1",),
                auto=autonomous,
            ),
            Mode(
                "df_prep",
                (Condition("att_err", "<", e_df, "rad"), Condition("st_valid", ">=", 1.0), *dwell),
                ("fine2",),
                auto=autonomous,
            ),
            Mode(
                "df_normal",
                (
                    Condition("t_in_mode", ">=", 120.0, "s"),
                    Condition("att_err", "<", e_df, "rad"),
                    Condition("df_em", "<", 1e-6, "m/s"),
                ),
                ("df_prep",),
                auto=autonomous,
            ),
        ],
        TELEMETRY,
    )


def bdot_gain(cfg: Config, orb: dict) -> float:
    """B-dot gain ``bdot_gain_factor * 2 n (1 + sin xi_m) J_min`` [N m s] (``ch07-bdot-detumbling``).

    Canuto et al. (2018), Ch 7.7; Avanzini & Giulietti, JGCD 35(4) 2012.
    """
    from . import ch07_bdot_detumbling as bd

    xi = bd.xi_m(goce("inclination_deg") * DEG)
    return cfg.bdot_gain_factor * bd.bdot_gain(orb["n"], xi, float(np.min(np.diag(goce_inertia("launch")))))


def reference_transfer_time(cfg: Config, orb: dict) -> float:
    """Duration of the Sun-nadir -> orbital frame reference ramp in fine pointing 1 [s].

    ``cfg.ref_transfer_time``, or one period ``2 pi / omega_yaw`` of the yaw weathervane mode of
    :func:`linear_attitude` (fins + gravity gradient, ``omega_yaw^2 = -A[5, 2]``): a constant-rate ramp
    lasting one period of a lightly damped mode leaves it at rest. Canuto et al. (2018), Ch 12.
    """
    if cfg.ref_transfer_time is not None:
        if not np.isfinite(cfg.ref_transfer_time) or cfg.ref_transfer_time <= 0:
            raise InputError(f"ref_transfer_time: expected a duration > 0 [s] or None, got {cfg.ref_transfer_time}")
        return float(cfg.ref_transfer_time)
    A, _ = linear_attitude(orb)
    w2 = -A[5, 2]
    if w2 <= 0:
        raise InputError("ref_transfer_time: the yaw mode is not oscillatory (no weathervane stiffness); set it")
    return float(2 * np.pi / np.sqrt(w2))


def coarse_predictor(cfg: Config):
    """Gyroless quaternion predictor of coarse pointing, gains by per-axis asymptotic pole placement.

    The per-axis embedded model of :func:`axis_designs` (double integrator + torque disturbance) placed
    at ``f_coarse_pred`` (poles spread 1.5x); its static gains ``G L`` per axis become the gains of
    :class:`emcraft.symbolic.quaternion_predictor.TorqueQuaternionPredictor`. Canuto et al. (2018),
    Ch 6.5, 12 and 14.3.
    """
    from ..symbolic.quaternion_predictor import TorqueQuaternionPredictor

    d = axis_designs(dataclasses_replace(cfg, f_pred=(cfg.f_coarse_pred,) * 3, f_ctrl=cfg.f_ctrl))
    K = np.array([(d[a][0]["predictor"].em.G @ d[a][0]["predictor"].L).ravel() for a in range(3)])
    return TorqueQuaternionPredictor(K[:, 0], K[:, 1], K[:, 2], goce_inertia("launch"), cfg.T)


#: Reference directions of the Sun-nadir frame S of coarse pointing: the solar wings' normal (-y_B) on the
#: Sun, +z_B on the nadir projected orthogonal to the Sun line (for a dawn-dusk orbit S is the orbital frame
#: rotated by the Sun's offset from the orbit normal, 90 deg - beta).
SUN_NADIR_FRAME = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])


def mission_controller(cfg: Config, orb: dict, designs, df_ctrl: Controller, mm: ModeManager) -> Controller:
    """The whole onboard step: mode logic, switched attitude predictors and laws, torquers, drag-free.

    - Coarse pointing (mode 1), magnetic torquers only: while ``despun = 0`` the B-dot law on the field
      direction (two first-order filters of time constant ``tau_bdot``, then a one-step difference)
      despins the spacecraft and the attitude predictors are held at the coarse measurement; ``despun``
      latches to 1 when the filtered field-direction rate has stayed below ``despin_exit_rate`` for
      ``despin_calm_time``. Then Sun-nadir pointing: the coarse Earth/Sun sensor's Sun and nadir
      directions give ``q_BS`` by TRIAD (:func:`emcraft.symbolic.determination.triad`, frame
      :data:`SUN_NADIR_FRAME`), the per-axis predictors run on ``theta_BS`` with the coarse gains and the
      torque demand is projected orthogonal to the measured field (no cold gas).
    - Fine pointing 1 (mode 2): the star tracker's ``theta_BO`` minus a reference offset ``r`` set at the
      switch to ``theta_BO - theta_hat`` (bumpless: the predictor sees no step) and brought to zero at
      ``ref_transfer_time``: the reference moves from the Sun-nadir frame to the orbital frame.
    - Modes 2-5: torquers + cold-gas thrusters (part of the demand along the field), drag-free as before.

    Parameters
    ----------
    cfg : Config
    orb : dict
        From :func:`orbit`.
    designs : list
        From :func:`axis_designs`.
    df_ctrl : Controller
        The ``ch11-drag-free`` controller.
    mm : ModeManager
        From :func:`mode_manager`.

    Returns
    -------
    Controller
        ``goce_obc``: measurements ``q_st_0..3`` (star tracker ``q_BO``), ``s_B_x..z_meas``,
        ``nadir_B_x..z_meas`` (coarse Earth/Sun sensor, B axes), ``B_B_x..z_meas`` [T], ``v_meas`` [m/s],
        ``st_valid``, ``sun_visible_meas``; references ``mode_request`` (and ``K_0_0..K_2_8``, the
        current row of the LQR gain table, with ``actuation="magnetic"``); commands ``m_cmd_x..z`` [A m^2], ``tau_cmd_x..z``
        [N m], ``F_cmd`` [N]. Canuto et al. (2018), Ch 12.
    """
    from ..symbolic.determination import triad

    T = cfg.T
    t = ca.SX.sym("t")
    mode = symbols("mode")
    t_in = symbols("t_in_mode")
    v_off = symbols("v_offset")
    xh = symbols([f"{v}_hat_{c}" for c in "xyz" for v in ("theta", "omega", "dtau")])
    tau_prev = symbols("tau_prev_x tau_prev_y tau_prev_z")
    bf1 = symbols("bf1_x bf1_y bf1_z")
    bf2 = symbols("bf2_x bf2_y bf2_z")
    despun = symbols("despun")
    t_calm = symbols("t_calm")
    r0 = symbols("r0_x r0_y r0_z")
    q_hat = symbols("q_BS_hat_0 q_BS_hat_1 q_BS_hat_2 q_BS_hat_3")
    w_hat = symbols("omega_BS_hat_x omega_BS_hat_y omega_BS_hat_z")
    d_hat = symbols("d_BS_hat_x d_BS_hat_y d_BS_hat_z")
    zdf = symbols([f"df_{s}" for s in df_ctrl.states])
    q_st = symbols([f"q_st_{k}" for k in range(4)])
    s_m = symbols("s_B_x_meas s_B_y_meas s_B_z_meas")
    n_m = symbols("nadir_B_x_meas nadir_B_y_meas nadir_B_z_meas")
    b = symbols("B_B_x_meas B_B_y_meas B_B_z_meas")
    v_meas = symbols("v_meas")
    st_valid = symbols("st_valid")
    sun_ok = symbols("sun_visible_meas")
    req = symbols("mode_request")
    magnetic = cfg.actuation == "magnetic"
    gains = symbols([f"K_{i}_{j}" for i in range(3) for j in range(9)]) if magnetic else ca.SX(0, 1)
    flags = mode_flags(mode[0], len(MODES))
    q_ref = ca.DM([1.0, 0.0, 0.0, 0.0])
    # coarse Earth/Sun sensor: attitude relative to the Sun-nadir frame by TRIAD (Sun first: the anchor)
    q_BS = triad(ca.horzcat(s_m, n_m).T, ca.DM(SUN_NADIR_FRAME))
    # reference transfer Sun-nadir -> orbital frame in fine 1: the offset r0 set at the switch, ramped to
    # zero over the transfer time (t_in_mode counts from the switch)
    D = reference_transfer_time(cfg, orb)
    r_off = flags[1] * r0 * ca.fmax(0, 1 - t_in[0] / D)
    th_st_raw = small_angle_error(q_st, q_ref)
    th_st = th_st_raw - r_off
    valid = st_valid[0]
    # B-dot despin: filtered field direction, one-step difference
    b_norm = ca.norm_2(b)
    a_f = T / cfg.tau_bdot
    bf1_next = bf1 + a_f * (b / b_norm - bf1)
    bf2_next = bf2 + a_f * (bf1_next - bf2)
    bdot = (bf2_next - bf2) / T
    m_bdot = -bdot_gain(cfg, orb) / b_norm * bdot
    m_bdot = m_bdot * ca.fmin(1, cfg.m_max / ca.fmax(ca.mmax(ca.fabs(m_bdot)), 1e-300))
    w_field = ca.norm_2(bdot)
    t_calm_next = ca.if_else(w_field < cfg.despin_exit_rate, t_calm[0] + T, 0.0)
    despun_next = ca.fmax(despun[0], flags[0] * (t_calm_next >= cfg.despin_calm_time))
    in_despin = flags[0] * (1 - despun[0])
    # Sun-nadir pointing: gyroless quaternion predictor (held at the measurement while despinning) and
    # an inertia-weighted PD on its prediction, no disturbance rejection (passive at any attitude)
    qp = coarse_predictor(cfg)
    # without the Sun (eclipse) the measurement is the prediction itself: zero model error, coasting
    q_BS_m = ca.if_else(sun_ok[0] > 0.5, q_BS, q_hat)
    qh_n, wh_n, dh_n, e_q = qp.step(q_hat, w_hat, d_hat, tau_prev, q_BS_m)
    q_BS_c = ca.if_else(ca.dot(q_BS_m, q_hat) < 0, -q_BS_m, q_BS_m)
    qh_n = in_despin * q_BS_c + (1 - in_despin) * qh_n
    wh_n, dh_n = (1 - in_despin) * wh_n, (1 - in_despin) * dh_n
    th_cs = small_angle_error(qh_n, q_ref)
    wc = 2 * np.pi * cfg.f_coarse_law
    J_B = np.diag(goce_inertia("launch"))
    tau_coarse = -ca.DM(J_B) * (wc**2 * th_cs + 2 * wc * wh_n)
    # in coarse pointing the coarse sensor is read; afterwards the star tracker (coasting when invalid)
    use_st = 1 - flags[0]
    th_meas = use_st * th_st
    gate = use_st * valid  # 0 when the star tracker is the source and it is invalid (or in coarse pointing)
    gain_set = [0, 1, 2, 2, 2]  # coarse, fine 1, fine 2 (also in the drag-free modes)
    x_next, tau_des, e_m_all = [], [], []
    for axis in range(3):
        xa = xh[3 * axis : 3 * axis + 3]
        cands, laws = [], []
        for sset in range(3):
            pr = designs[axis][sset]["predictor"]
            y_hat = xa[0]
            e_m = gate * (th_meas[axis] - y_hat)
            xn_, _, _, _, _ = pr.step(t, xa, ca.SX(0, 1), tau_prev[axis], y_hat + e_m)
            cands.append(xn_)
        xnext_a = select(flags, [cands[gain_set[k]] for k in range(len(MODES))])
        # in coarse pointing the axis predictor follows the quaternion predictor (warm start of fine 1)
        xnext_a = flags[0] * ca.vertcat(th_cs[axis], wh_n[axis], dh_n[axis]) + (1 - flags[0]) * xnext_a
        for sset in range(3):
            laws.append(designs[axis][sset]["law"].step(xnext_a, ca.DM.zeros(2, 1), ca.DM.zeros(1, 1)))
        tau_a = select(flags, [laws[gain_set[k]] for k in range(len(MODES))])
        x_next.append(xnext_a)
        tau_des.append(tau_a)
        e_m_all.append(gate * (th_meas[axis] - xa[0]))
    # science modes (fine 2, drag-free) with torquers only when actuation = "magnetic"
    sci = (flags[2] + flags[3] + flags[4]) if magnetic else 0
    tau_fine = ca.vertcat(*tau_des)
    if magnetic:
        # as flown: the time-varying LQR dipole on the per-axis predictor states
        m_lqr, m_raw, _ = magnetic_lqr_command(gains, ca.vertcat(*x_next), cfg.m_max, orb)
        tau_fine = sci * ca.cross(m_raw, b) + (1 - sci) * tau_fine
    tau_des = flags[0] * tau_coarse + (1 - flags[0]) * tau_fine
    # torque distribution: the magnetic torquers give the part of the demand orthogonal to the field,
    # the cold-gas thrusters the rest (the component along b, and what the dipole limit cuts) - not in
    # coarse pointing, which is magnetic only; during the despin the dipole is the B-dot law's
    m_fine, _, _ = magnetorquer_command(tau_des, b, cfg.m_max)
    if magnetic:
        m_fine = sci * m_lqr + (1 - sci) * m_fine
    # coarse: the dipole that best gives the demanded angular acceleration (inertia weighted), so that a
    # yaw demand does not spin the 16x lighter roll axis
    m_wls, _, _ = magnetic_allocation(tau_coarse, b, J_B, cfg.m_max)
    m_cmd = in_despin * m_bdot + (1 - in_despin) * (flags[0] * m_wls + (1 - flags[0]) * m_fine)
    tau_mag = ca.cross(m_cmd, b)
    # cold gas: never in coarse pointing; with actuation = "magnetic" only in fine 1 (the acquisition)
    tau_cmd = (1 - flags[0] - sci) * ca.fmin(ca.fmax(tau_des - tau_mag, -cfg.tau_thr_max), cfg.tau_thr_max)
    tau_ach = tau_mag + tau_cmd
    # drag-free: the predictor runs from the start with the applied thrust; the law acts in df_normal
    # bumpless transfer: the velocity accumulated before drag-free normal is moved into an offset at the
    # switch, so the law starts from v_hat = 0 instead of commanding the velocity gained so far
    v_rel = v_meas[0] - v_off[0]
    zdf_next, F_law, _ = df_ctrl.step(t, zdf, v_rel, ca.SX(0, 1))
    # before drag-free normal: the nominal thrust, then (preparatory mode) the predicted drag fed forward,
    # so that the loop closes on a thrust that already matches the drag at any drag level
    F_nom = orb["drag_mean"]
    # the predicted drag: the output of the embedded drag model (random walk + orbital harmonic)
    d_drag = sum(zdf[df_ctrl.states.index(n)] for n in df.drag_estimate_states(df_ctrl))
    F_ff = -goce("mass_launch") * d_drag
    lo_, hi_ = df.Config().thrust_range
    F_ff = ca.fmin(ca.fmax(F_ff, lo_), hi_)
    F_cmd = flags[4] * F_law[0] + flags[3] * F_ff + (1 - flags[3] - flags[4]) * F_nom
    zdf_next = ca.vertcat(zdf_next[:-1], F_cmd)  # the predictor's u_prev is the command actually sent
    # drag predictor model error: measured minus predicted accumulated velocity
    iv = df_ctrl.states.index("v_ng_hat")
    df_em = ca.fabs(v_rel - zdf[iv])
    xall = ca.vertcat(*x_next)
    rate_norm = ca.norm_2(ca.vertcat(xall[1], xall[4], xall[7]))
    att_err = ca.norm_2(ca.vertcat(xall[0], xall[3], xall[6]))
    ref_offset = ca.norm_2(r_off)
    tel = ca.vertcat(rate_norm, att_err, valid, df_em, t_in[0], despun[0], ref_offset)
    mode_next = mm.next_mode(mode[0], tel, req[0])
    t_in_next = ca.if_else(mode_next == mode[0], t_in[0] + T, 0.0)
    # the transfer offset, set at the coarse -> fine 1 switch so that the predictor sees no step
    to_fine = ca.logic_and(mode_next == 1, mode[0] == 0)
    r_set = th_st_raw - ca.vertcat(xall[0], xall[3], xall[6])
    r0_next = ca.if_else(to_fine, r_set, r0)
    switch = ca.logic_and(mode_next == 4, mode[0] != 4)
    shift = ca.if_else(switch, zdf_next[iv], 0.0)
    zdf_next = ca.vertcat(zdf_next[:iv], zdf_next[iv] - shift, zdf_next[iv + 1 :])
    v_off_next = v_off[0] + shift
    lo, hi = df.Config().thrust_range
    F_sat = ca.logic_or(F_cmd < lo, F_cmd > hi)
    z = ca.vertcat(mode, t_in, v_off, xh, tau_prev, bf1, bf2, despun, t_calm, r0, q_hat, w_hat, d_hat, zdf)
    z_next = ca.vertcat(mode_next, t_in_next, v_off_next, xall, tau_ach, bf1_next, bf2_next, despun_next,
                        t_calm_next, r0_next, qh_n, wh_n, dh_n, zdf_next)  # fmt: skip
    u = ca.vertcat(m_cmd, tau_cmd, F_cmd)
    out = ca.vertcat(mode[0], xall, ca.vertcat(*e_m_all), tau_des, tau_ach, use_st * (1 - valid), F_sat, df_em, rate_norm, att_err,
                     in_despin, w_field, ref_offset, th_cs, 1 - sun_ok[0])  # fmt: skip
    diag = (["mode_now"] + [f"{n}_next" for n in names_of(xh)] + [f"e_m_{c}" for c in "xyz"]
            + [f"tau_des_{c}" for c in "xyz"] + [f"tau_ach_{c}" for c in "xyz"]
            + ["st_coasting", "thrust_saturated", "df_em", "rate_norm_hat", "att_err_hat", "despinning",
               "field_rate", "ref_offset"] + [f"theta_BS_hat_{c}" for c in "xyz"] + ["sun_coasting"])  # fmt: skip
    z0 = np.r_[
        0.0,
        0.0,
        0.0,
        np.zeros(9),
        np.zeros(3),
        np.zeros(6),
        0.0,
        0.0,
        np.zeros(3),
        [1.0, 0, 0, 0],
        np.zeros(6),
        df_ctrl.z0,
    ]
    return Controller.build(
        "goce_obc_magnetic" if magnetic else "goce_obc", t=t, z=z,
        y_meas=ca.vertcat(q_st, s_m, n_m, b, v_meas, st_valid, sun_ok), ref=ca.vertcat(req, gains), z_next=z_next, u=u,
        out=out, T=T, z0=z0, commands=["m_cmd_x", "m_cmd_y", "m_cmd_z", "tau_cmd_x", "tau_cmd_y", "tau_cmd_z", "F_cmd"], diagnostics=diag,
    )  # fmt: skip


def build(cfg: Config) -> dict:
    """Design everything and assemble the closed loop.

    Canuto et al. (2018), Ch 12.
    """
    orb = orbit(cfg)
    dcfg = df.Config(T=cfg.T)
    df_design = df.design(dcfg, orb)
    df_ctrl = df_design["controller"]
    designs = axis_designs(cfg)
    mm = mode_manager(cfg.actuation, cfg.autonomous)
    ctrl = mission_controller(cfg, orb, designs, df_ctrl, mm)
    lo, hi = dcfg.thrust_range
    act = actuator_model(
        "obc_actuators",
        ["m_cmd_x", "m_cmd_y", "m_cmd_z", "tau_cmd_x", "tau_cmd_y", "tau_cmd_z", "F_cmd"],
        ["m_B_x", "m_B_y", "m_B_z", "tau_thr_B_x", "tau_thr_B_y", "tau_thr_B_z", "F_act"],
        lower=[-cfg.m_max] * 3 + [-cfg.tau_thr_max] * 3 + [lo],
        upper=[cfg.m_max] * 3 + [cfg.tau_thr_max] * 3 + [hi],
        quantum=[0.01] * 3 + [cfg.tau_thr_quantum] * 3 + [dcfg.resolution],
    )  # fmt: skip
    S_w = (2 * np.pi * 1e-3 * dcfg.asd_drag_1mHz) ** 2
    loop = ClosedLoop(truth(cfg, orb), ctrl, sensors(cfg), act, substeps=2,
                      process_noise={"w_drag": float(white_noise_sigma(S_w, cfg.T))}, name="goce_loop")  # fmt: skip
    return {"orb": orb, "controller": ctrl, "loop": loop, "actuator": act, "designs": designs, "modes": mm,
            "df": df_ctrl, "df_design": df_design, "df_cfg": dcfg}  # fmt: skip


def request_schedule(cfg: Config):
    """References by time: index of the requested mode (or -1), and with ``actuation="magnetic"`` the
    current row of the LQR gain table (:func:`magnetic_lqr_gains` over the run, uploaded by time).

    Canuto et al. (2018), Ch 12.
    """
    table = None
    if cfg.actuation == "magnetic":
        _, K = magnetic_lqr_gains(orbit(cfg), cfg.duration, period=cfg.lqr_period, theta=cfg.lqr_theta,
                                  omega=cfg.lqr_omega, dipole=cfg.lqr_dipole)  # fmt: skip
        table = K.reshape(K.shape[0], 27)

    def request(t: float) -> float:
        if cfg.t_early_request <= t < cfg.t_early_request + 10:
            return 4.0  # drag-free normal during coarse pointing: must be refused
        for t_req, k in ((cfg.t_request_normal, 4), (cfg.t_request_prep, 3), (cfg.t_request_fine2, 2)):
            if t >= t_req:
                return float(k)
        return -1.0

    def ref(t: float) -> np.ndarray:
        if table is None:
            return np.array([request(t)])
        return np.r_[request(t), table[min(int(t // cfg.lqr_period), table.shape[0] - 1)]]

    return ref


def mission_metrics(ds, mission: Config, settle: float = 100.0, mass: float = goce("mass_launch")) -> tuple[dict, dict]:
    """Requirement figures and mission checks of one run logged at every tick (shared by ``goce`` and
    ``goce-montecarlo``).

    Parameters
    ----------
    ds : xarray.Dataset
        A run of the mission loop logged at every tick.
    mission : Config
    settle : float
        Time after entering drag-free normal mode excluded from the requirements [s].
    mass : float
        Spacecraft mass [kg] (drag force = ``drag_acc * mass``, for the drag offset at the switch).

    Returns
    -------
    (dict, dict)
        Scalar metrics (margins ``1 - value/bound``, thrust and dipole extremes [N, A m^2], flags) and
        the arrays ``t, err (n, 3) [rad], a_ng [m/s^2], F [N], mode, sel`` used for them and
        ``requirements`` (the four ``RequirementResult``: APE, RPE, attitude ASD, acceleration ASD); the coarse-
        pointing figures and arrays of :func:`coarse_metrics` are included. When drag-free
        normal mode is never entered, the requirements are evaluated from ``t_request_normal + settle``
        and ``mode_sequence_completed`` is 0. Canuto et al. (2018), Ch 12.2; ECSS-E-ST-60-10C.
    """
    req = requirements(mission.actuation)
    t = ds["time"].values
    out, y = ds["out"], ds["y"]
    mode = out.sel(out_channel="mode_now").values
    entered = [float(t[np.argmax(mode == k)]) if np.any(mode == k) else np.inf for k in range(5)]
    seq_ok = bool(np.all(np.isfinite(entered)) and np.all(np.diff(entered) > 0))
    early = (t >= mission.t_early_request) & (t < mission.t_early_request + 10)
    q = np.column_stack([y.sel(y_channel=f"q_BO_{k}").values for k in range(4)])
    err = small_angle_error(q / np.linalg.norm(q, axis=1, keepdims=True), np.array([1.0, 0, 0, 0]))
    t_norm = entered[4] if np.isfinite(entered[4]) else mission.t_request_normal
    sel = t >= t_norm + settle
    T = mission.T
    r_ape = ape(err[sel], req["ape"])
    r_rpe = rpe(err[sel], T, 60.0, req["rpe"])
    r_asd = asd_bound(err[sel], T, req["band"], req["att_asd"], unit="rad/sqrt(Hz)")
    a_ng = y.sel(y_channel="a_ng").values
    r_acc = asd_bound(a_ng[sel], T, req["band"], req["accel_asd"], unit="m/s^2/sqrt(Hz)")
    F = y.sel(y_channel="F_thr").values
    m_app = ds["u_applied"].values[:, :3]
    k_sw = int(np.argmax(mode == 4)) if np.any(mode == 4) else len(t) - 1
    step = float(np.max(np.abs(F[k_sw : k_sw + 20] - F[k_sw])))
    # the thrust before drag-free normal is the nominal drag: the step at the switch grows with the drag
    # offset at that time (reported next to the step)
    f_drag = float(y.sel(y_channel="drag_acc").values[k_sw] * mass)
    ff_err = abs(f_drag - float(F[k_sw]))
    drop = (t >= mission.t_request_normal + mission.dropout[0]) & (t < mission.t_request_normal + mission.dropout[1])
    coast = out.sel(out_channel="st_coasting").values
    sat = out.sel(out_channel="thrust_saturated").values
    m = {
        "ape_att_value": r_ape.value,
        "ape_att_margin": r_ape.margin,
        "rpe_att_value": r_rpe.value,
        "rpe_att_margin": r_rpe.margin,
        "asd_att_ratio": r_asd.value,
        "asd_att_margin": r_asd.margin,
        "asd_acc_ratio": r_acc.value,
        "asd_acc_margin": r_acc.margin,
        "thrust_min": float(F.min()),
        "thrust_max": float(F.max()),
        "dipole_max": float(np.max(np.abs(m_app))),
        "thrust_step_at_switch": step,
        "thrust_step_drag_offset": ff_err,
        "thrust_saturated_fraction": float(np.mean(sat[sel])),
        "t_enter_df_normal": float(t_norm),
        "mode_sequence_completed": float(seq_ok),
        "early_request_refused": float(np.all(mode[early] < 4)),
        "coasting_flag_in_dropout": float(np.all(coast[drop] == 1) and np.all(coast[~drop & (t > 1)] == 0)),
        "ape_during_dropout": float(np.max(np.linalg.norm(err[drop], axis=1))) if drop.any() else 0.0,
    }
    m_coarse, a_coarse = coarse_metrics(ds, mission)
    m.update(m_coarse)
    return m, {"t": t, "err": err, "a_ng": a_ng, "F": F, "mode": mode, "sel": sel,
               "requirements": [r_ape, r_rpe, r_asd, r_acc], **a_coarse}  # fmt: skip


def coarse_metrics(ds, mission: Config, window: float = 60.0) -> tuple[dict, dict]:
    """Coarse-pointing figures of one run: despin, Sun pointing, magnetic-only actuation, bumpless switch.

    Parameters
    ----------
    ds : xarray.Dataset
        A run of the mission loop logged at every tick.
    mission : Config
    window : float
        Final part of coarse pointing over which the Sun-pointing error is taken [s].

    Returns
    -------
    (dict, dict)
        The metrics and the arrays ``w_norm`` (truth ``|omega_BO_B|`` [rad/s]) and ``sun_err`` (wings'
        normal from the Sun [rad]), shape ``(n,)``. Metrics: ``initial_rate`` and ``rate_at_despin_end`` (truth ``|omega_BO_B|``) [rad/s], ``t_despun`` [s]
        (``inf`` if the despin never ends), ``sun_error_max`` (angle of the solar wings' normal ``-y_B``
        from the Sun over the last ``window`` of coarse pointing) [rad], ``coarse_thruster_torque_max``
        (cold-gas torque commanded in coarse pointing), ``thruster_torque_max`` (in the whole run) and
        ``science_thruster_torque_max`` (in fine 2 and the drag-free modes) [N m], ``coarse_dipole_max`` [A m^2],
        ``fine1_model_error_max`` (largest attitude model error over the 60 s after entering fine
        pointing 1: the reference transfer is bumpless when it stays at the star tracker's noise) [rad]
        and ``ref_transfer_duration`` (time from fine 1 entry until the reference offset is zero) [s].
        Canuto et al. (2018), Ch 7.7 and 12.
    """
    t = ds["time"].values
    out, y = ds["out"], ds["y"]
    mode = out.sel(out_channel="mode_now").values
    desp = out.sel(out_channel="despinning").values
    w = np.column_stack([y.sel(y_channel=f"omega_BO_B_{c}").values for c in "xyz"])
    wn = np.linalg.norm(w, axis=1)
    coarse = mode == 0
    k_d = int(np.argmax(desp == 0)) if np.any(desp == 0) else None
    k_f = int(np.argmax(mode == 1)) if np.any(mode == 1) else None
    t_end_coarse = t[k_f] if k_f is not None else t[-1]
    last = coarse & (t >= t_end_coarse - window) & (desp == 0)
    s_y = y.sel(y_channel="s_B_y").values
    sun_err = np.arccos(np.clip(-s_y, -1.0, 1.0))
    tau_cmd = ds["u"].values[:, 3:6]
    m_app = ds["u_applied"].values[:, :3]
    em = np.column_stack([out.sel(out_channel=f"e_m_{c}").values for c in "xyz"])
    r_off = out.sel(out_channel="ref_offset").values
    if k_f is not None:
        after = (t > t[k_f]) & (t <= t[k_f] + 60.0)
        em_max = float(np.max(np.linalg.norm(em[after], axis=1))) if after.any() else np.inf
        zero = (t > t[k_f]) & (r_off == 0)
        transfer = float(t[np.argmax(zero)] - t[k_f]) if zero.any() else np.inf
    else:
        em_max, transfer = np.inf, np.inf
    metrics = {
        "initial_rate": float(wn[0]),
        "t_despun": float(t[k_d]) if k_d is not None else np.inf,
        "rate_at_despin_end": float(wn[k_d]) if k_d is not None else np.inf,
        "sun_error_max": float(np.max(sun_err[last])) if last.any() else np.inf,
        "coarse_thruster_torque_max": float(np.max(np.abs(tau_cmd[coarse]))) if coarse.any() else 0.0,
        "coarse_dipole_max": float(np.max(np.abs(m_app[coarse]))) if coarse.any() else 0.0,
        "thruster_torque_max": float(np.max(np.abs(tau_cmd))),
        "science_thruster_torque_max": float(np.max(np.abs(tau_cmd[mode >= 2]))) if np.any(mode >= 2) else 0.0,
        "fine1_model_error_max": em_max,
        "ref_transfer_duration": transfer,
    }
    return metrics, {"w_norm": wn, "sun_err": sun_err}


def initial_state(cfg: Config, orb: dict) -> dict:
    """Truth initial state: attitude about (1, 1, 1)/sqrt 3, separation rates, trimmed thrust.

    Canuto et al. (2018), Ch 12.
    """
    ax = np.ones(3) / np.sqrt(3)
    a = np.deg2rad(cfg.initial_error_deg)
    q = np.r_[np.cos(a / 2), np.sin(a / 2) * ax]
    x0 = {f"q_BO_{k}": q[k] for k in range(4)}
    w = np.deg2rad(np.asarray(cfg.initial_rate_deg_s, dtype=float))
    x0.update({f"omega_BO_B_{c}": w[i] for i, c in enumerate("xyz")})
    x0.update({"v_ng": 0.0, "F_thr": orb["drag_mean"], "d_sto": 0.0})
    return x0


def initial_controller_state(cfg: Config, ctrl: Controller) -> np.ndarray:
    """Controller state at switch-on: the attitude predictor starts from the small-angle error of the
    initial attitude (overwritten by the coarse measurement while despinning; it matters for runs that
    start in a later mode, e.g. ``bench-goce``), the field filters from zero.

    Canuto et al. (2018), Ch 12.
    """
    z0 = ctrl.z0.copy()
    a = np.deg2rad(cfg.initial_error_deg)
    th = 2 * np.sin(a / 2) * np.ones(3) / np.sqrt(3)
    for i, c in enumerate("xyz"):
        z0[ctrl.states.index(f"theta_hat_{c}")] = th[i]
    return z0


def run(cfg: Config) -> StudyResult:
    """Design, simulate the mission (fused, compiled), verify the requirements, export and check the C;
    with ``fly_as_flown`` also the magnetic-only variant (``flown_`` metrics)."""
    res = StudyResult()
    b = _fly(cfg, res, "", valgrind=True)
    ineq_df = df.inequalities(b["df_cfg"], b["df_design"])
    res.add("df_stability_margin", ineq_df["stability"].margin, "-", "drag-free loop, thruster lag")
    res.add("df_performance_margin_dB", ineq_df["performance"].margin_db, "dB", "drag-free, 5-100 mHz")
    ineq_att = attitude_inequalities(cfg, b["designs"])
    for c, q in zip("xyz", ineq_att):
        res.add(f"att_stability_margin_{c}", q["stability"].margin, "-",
                f"latency {cfg.latency} s, inertia +-{cfg.inertia_error}")  # fmt: skip
    res.data.update(sens=[ineq_df["sensitivity"]] + [q["sensitivity"] for q in ineq_att])
    if cfg.actuation == "hybrid" and cfg.fly_as_flown:
        fl = StudyResult()
        _fly(dataclasses_replace(cfg, actuation="magnetic"), fl, "flown_", valgrind=False)
        res.metrics.update(fl.metrics)
        res.data["flown"] = fl.data
    return res


_UNITS = {"ape_att_value": "rad", "rpe_att_value": "rad", "ape_during_dropout": "rad", "dipole_max": "A m^2"}
_UNITS |= {k: "N" for k in ("thrust_min", "thrust_max", "thrust_step_at_switch", "thrust_step_drag_offset")}
_UNITS |= {"t_enter_df_normal": "s", "t_despun": "s", "ref_transfer_duration": "s", "coarse_dipole_max": "A m^2"}
_UNITS |= {"initial_rate": "rad/s", "rate_at_despin_end": "rad/s", "sun_error_max": "rad"}
_UNITS |= {"coarse_thruster_torque_max": "N m", "thruster_torque_max": "N m", "fine1_model_error_max": "rad"}
_UNITS |= {"science_thruster_torque_max": "N m"}


def _fly(cfg: Config, res: StudyResult, prefix: str, valgrind: bool) -> dict:
    """One mission run: simulate, requirement metrics, the generated C against the CasADi step.

    Metrics go to ``res`` with ``prefix``; arrays to ``res.data``. Returns :func:`build`'s dict.
    """
    b = build(cfg)
    loop, ctrl, orb = b["loop"], b["controller"], b["orb"]
    sched = request_schedule(cfg)
    t0 = time.perf_counter()
    ds = loop.simulate(cfg.duration, x0=initial_state(cfg, orb), ref=sched, seed=cfg.seed,
                       z0=initial_controller_state(cfg, ctrl),
                       mode="fused", compiled=True, u0=[0, 0, 0, 0, 0, 0, orb["drag_mean"]])  # fmt: skip
    wall_sim = time.perf_counter() - t0
    t = ds["time"].values
    mode = ds["out"].sel(out_channel="mode_now").values
    res.add(f"{prefix}simulated_time", float(t[-1] - t[0]), "s")
    res.add(f"{prefix}simulation_wall_time", wall_sim, "s", "fused compiled, including code generation")
    m, arrays = mission_metrics(ds, cfg)
    for k, v in m.items():
        res.add(f"{prefix}{k}", v, _UNITS.get(k, "-"))
    req = requirements(cfg.actuation)
    err, sel = arrays["err"], arrays["sel"]
    res.add(f"{prefix}requirement_table", requirement_table(arrays["requirements"]), "-")
    entered = {MODES[k]: float(t[np.argmax(mode == k)]) if np.any(mode == k) else np.inf for k in range(5)}
    for k, v in entered.items():
        res.add(f"{prefix}t_enter_{k}", v, "s")
    # generated C on the recorded inputs vs the CasADi step
    rows = np.column_stack([t, ds["y_meas"].values, np.array([sched(tt) for tt in t])])
    from tempfile import mkdtemp

    c_dir = Path(mkdtemp(prefix=f"{ctrl.name}_"))
    ex = export_controller(ctrl, c_dir, units=_units(ctrl), notes=_notes())
    got = run_harness(ex, rows)
    ref = _vm_rows(ctrl, rows)
    scale = np.maximum(np.abs(ref), 1e-9)
    res.add(f"{prefix}c_vs_casadi_rel", float(np.max(np.abs(got - ref) / scale)), "-", f"{rows.shape[0]} steps")
    if valgrind:
        vg = run_harness(ex, rows[:2000], valgrind=True)
        res.add(f"{prefix}valgrind_clean", float(vg.shape[0] == 2000), "bool")
    res.data.update(t=t, mode=mode, err=err, a_ng=arrays["a_ng"], F=arrays["F"], m=ds["u_applied"].values[:, :3],
                    req=req, sel=sel, c_dir=c_dir, export=ex, entered=entered, w_norm=arrays["w_norm"], sun_err=arrays["sun_err"],
                    t_despun=m["t_despun"])  # fmt: skip
    return b


def _vm_rows(ctrl: Controller, rows: np.ndarray) -> np.ndarray:
    """The CasADi step over the same input rows as the harness: ``t, u, out, z_next`` per row."""
    n = rows.shape[0]
    ny, nr = len(ctrl.measurements), len(ctrl.references)
    s = [ca.SX.sym(ctrl.step.name_in(k), ctrl.step.sparsity_in(k)) for k in range(4)]
    zn, u, o = ctrl.step(*s)
    g = ca.Function("g", [s[1], s[0], s[2], s[3]], [zn, ca.vertcat(u, o, zn)])
    roll = g.mapaccum("g_roll", n)
    _, Y = roll(ctrl.z0, ca.DM(rows[:, :1].T), ca.DM(rows[:, 1 : 1 + ny].T), ca.DM(rows[:, 1 + ny : 1 + ny + nr].T))
    return np.column_stack([rows[:, 0], np.asarray(Y).T])


def _units(ctrl: Controller) -> dict:
    u = {f"q_st_{k}": "-" for k in range(4)}
    u |= {f"s_B_{c}_meas": "-" for c in "xyz"} | {f"nadir_B_{c}_meas": "-" for c in "xyz"}
    u |= {f"B_B_{c}_meas": "T" for c in "xyz"} | {"v_meas": "m/s", "st_valid": "-", "mode_request": "-"}
    u |= {"sun_visible_meas": "-"}
    u |= {f"m_cmd_{c}": "A m^2" for c in "xyz"} | {f"tau_cmd_{c}": "N m" for c in "xyz"} | {"F_cmd": "N"}
    col = ["A m^2/rad"] * 3 + ["A m^2 s/rad"] * 3 + ["A m^2/(N m)"] * 3
    u |= {f"K_{i}_{j}": col[j] for i in range(3) for j in range(9)}
    return u


def _notes() -> dict:
    n = {f"q_st_{k}": "star tracker q_BO (B relative to the orbital frame O)" for k in range(4)}
    n |= {f"s_B_{c}_meas": "coarse Earth/Sun sensor: Sun direction, body axes" for c in "xyz"}
    n |= {f"nadir_B_{c}_meas": "coarse Earth/Sun sensor: nadir direction, body axes" for c in "xyz"}
    n |= {"sun_visible_meas": "coarse Earth/Sun sensor sees the Sun (1) or not (0, eclipse)"}
    n |= {f"B_B_{c}_meas": "magnetometer, body axes" for c in "xyz"}
    n |= {"v_meas": "accumulated along-track velocity increments", "mode_request": "requested mode index or -1"}
    n |= {f"m_cmd_{c}": "torquer dipole, body axes" for c in "xyz"} | {"F_cmd": "ion thrust along +x_B"}
    n |= {f"tau_cmd_{c}": "cold-gas thruster torque, body axes (0 with actuation='magnetic')" for c in "xyz"}
    n |= {f"K_{i}_{j}": "magnetic-only LQR gain, row i of m = -K (theta, omega, d), current table row"
          for i in range(3) for j in range(9)}  # fmt: skip
    return n


def check(result: StudyResult) -> list:
    """Claims of the module docstring."""
    return [
        *requirement_claims(result),
        claim("drag-free stability inequality margin (thruster lag)", result["df_stability_margin"], ">=", 0.5, "-"),
        claim("drag-free performance inequality margin", result["df_performance_margin_dB"], ">=", 0.0, "dB"),
        claim(
            "attitude stability inequality margin (worst axis; latency + inertia error)",
            min(result[f"att_stability_margin_{c}"] for c in "xyz"),
            ">=",
            0.3,
            "-",
        ),
        claim("thrust step at the drag-free switch", result["thrust_step_at_switch"], "<=", 2e-3, "N"),
        claim("attitude error during the dropout", result["ape_during_dropout"], "<=", requirements()["ape"], "rad"),
        *coarse_claims(result),
        claim("generated C vs CasADi step over the whole run", result["c_vs_casadi_rel"], "<=", 1e-12, "-"),
        holds("valgrind clean on 2000 steps", result["valgrind_clean"] == 1),
    ] + (_check_flown(result) if "flown_ape_att_value" in result.metrics else [])


def coarse_claims(result: StudyResult) -> list:
    """Claims of coarse pointing (despin, Sun pointing, torquers only, bumpless hand-over), from the
    :func:`coarse_metrics` of a run; shared with ``goce-full-truth``. Canuto et al. (2018), Ch 12.
    """
    return [
        holds("despin completed in coarse pointing (B-dot, torquers only)", np.isfinite(result["t_despun"])),
        claim("body rate at the end of the despin", result["rate_at_despin_end"], "<=", 0.3 * DEG, "rad/s"),
        claim(
            "solar wings' normal from the Sun, last minute of coarse pointing (hand-over)",
            result["sun_error_max"],
            "<=",
            8 * DEG,
            "rad",
        ),  # fmt: skip
        claim("cold-gas torque commanded in coarse pointing", result["coarse_thruster_torque_max"], "<=", 0.0, "N m"),
        claim(
            "model error in the 60 s after coarse -> fine 1 (bumpless reference transfer)",
            result["fine1_model_error_max"],
            "<=",
            0.01,
            "rad",
        ),  # fmt: skip
    ]


def requirement_claims(result: StudyResult, prefix: str = "", label: str = "", attitude_asd: bool = True) -> list:
    """The mission checks of one run's :func:`mission_metrics` (metrics named ``prefix + name``), each
    claim named ``label + ...``: mode sequence completed, early request refused, APE, RPE, attitude ASD
    (unless ``attitude_asd`` is False) and residual acceleration ASD margins (bounds of the run's
    actuation, :func:`requirements`), ion thrust within 1-20 mN, dipoles within 400 A m^2, the coasting
    flag exactly in the star-tracker dropout. Shared by ``goce``, its as-flown variant and
    ``goce-full-truth``. Canuto et al. (2018), Ch 12; ECSS-E-ST-60-10C.
    """

    def r(name):
        return result[f"{prefix}{name}"]

    out = [
        holds(
            f"{label}mode sequence coarse -> fine1 -> fine2 -> df_prep -> df_normal", r("mode_sequence_completed") == 1
        ),
        holds(f"{label}early drag-free request refused", r("early_request_refused") == 1),
        claim(f"{label}APE margin (drag-free normal)", r("ape_att_margin"), ">=", 0.0, "-"),
        claim(f"{label}RPE 60 s margin (drag-free normal)", r("rpe_att_margin"), ">=", 0.0, "-"),
    ]
    if attitude_asd:
        out.append(claim(f"{label}attitude ASD margin on 5-100 mHz", r("asd_att_margin"), ">=", 0.0, "-"))
    return out + [
        claim(f"{label}residual acceleration ASD margin on 5-100 mHz", r("asd_acc_margin"), ">=", 0.0, "-"),
        claim(f"{label}ion thrust >= 1 mN", r("thrust_min"), ">=", 1e-3 * (1 - 1e-9), "N"),
        claim(f"{label}ion thrust <= 20 mN", r("thrust_max"), "<=", 20e-3 * (1 + 1e-9), "N"),
        claim(f"{label}dipole within 400 A m^2", r("dipole_max"), "<=", 400.0 * (1 + 1e-9), "A m^2"),
        holds(
            f"{label}coasting flag raised exactly during the star-tracker dropout", r("coasting_flag_in_dropout") == 1
        ),
    ]


def _check_flown(result: StudyResult) -> list:
    """Claims of the as-flown (magnetic torquers + ion thrusters) variant: the mission checks against the
    magnetic-only APE/RPE bounds (its margins), without the attitude ASD (not met, reported)."""
    return [
        *requirement_claims(result, "flown_", "as flown: ", attitude_asd=False),
        claim(
            "as flown: no cold-gas torque in fine 2 and drag-free",
            result["flown_science_thruster_torque_max"],
            "<=",
            0.0,
            "N m",
        ),  # fmt: skip
        claim("as flown: generated C vs CasADi step", result["flown_c_vs_casadi_rel"], "<=", 1e-12, "-"),
    ]


def plot_attitude_errors(ax, t, err, ape_bound: float) -> None:
    """Per-axis attitude error vs the orbital frame (log scale, mrad) with the APE bound.

    Parameters
    ----------
    ax : matplotlib Axes
    t : numpy.ndarray
        Time [s], shape ``(n,)``.
    err : numpy.ndarray
        Small-angle errors [rad], shape ``(n, 3)``.
    ape_bound : float
        APE requirement [rad]. Canuto et al. (2018), Ch 12.
    """
    tm = np.asarray(t) / 60
    for i, c in enumerate("xyz"):
        ax.semilogy(tm, np.abs(err[:, i]) * 1e3 + 1e-9, lw=0.6, label=f"axis {c}")
    ax.axhline(ape_bound * 1e3, color="r", ls="--", lw=0.8, label="APE bound")
    ax.set_ylim(1e-4, 500)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("attitude error vs LORF [mrad]")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)


def plot_acceleration_asd(ax, a_ng, sel, req: dict, label: str, T: float = 0.1) -> None:
    """Welch ASD of the residual non-gravitational acceleration on ``sel`` with the requirement.

    Parameters
    ----------
    ax : matplotlib Axes
    a_ng : numpy.ndarray
        Residual acceleration [m/s^2], shape ``(n,)``.
    sel : numpy.ndarray of bool
        Samples of the drag-free normal phase.
    req : dict
        From :func:`requirements`.
    label : str
    T : float
        Sampling period [s]. Canuto et al. (2018), Ch 11.2.
    """
    f, S = welch_psd(a_ng[sel], T, nperseg=min(4000, int(sel.sum())))
    ax.loglog(f[1:], np.sqrt(S[1:]), label=label)
    ax.hlines(req["accel_asd"], *req["band"], colors="r", label="requirement")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("ASD [m/s^2/sqrt(Hz)]")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)


def plot(result: StudyResult, out_dir: Path) -> list[Path]:
    """Mode timeline, attitude errors, acceleration ASD vs requirement, thrust and dipoles; copy the C."""
    import shutil

    import matplotlib.pyplot as plt

    d = result.data
    out_dir = Path(out_dir)
    fig, axes = plt.subplots(3, 2, figsize=(13, 11))
    tm = d["t"] / 60
    ax = axes[0, 0]
    ax.plot(tm, d["mode"] + 1, drawstyle="steps-post")
    ax.set_yticks(range(1, 6), ["coarse", "fine 1", "fine 2", "DF prep", "DF normal"])
    ax.set_xlabel("time [min]")
    ax.set_title("mode sequence")
    ax.grid(True, alpha=0.3)
    plot_attitude_errors(axes[0, 1], d["t"], d["err"], d["req"]["ape"])
    plot_acceleration_asd(axes[1, 0], d["a_ng"], d["sel"], d["req"], "residual a_ng (drag-free normal)")
    ax = axes[1, 1]
    ax.plot(tm, d["F"] * 1e3, label="ion thrust [mN]")
    ax2 = ax.twinx()
    ax2.plot(tm, d["m"], lw=0.4, alpha=0.6)
    ax2.set_ylabel("dipoles [A m^2]")
    ax.set_xlabel("time [min]")
    ax.set_ylabel("thrust [mN]")
    ax.grid(True, alpha=0.3)
    ax = axes[2, 0]
    ax.semilogy(tm, np.rad2deg(d["w_norm"]) + 1e-9, lw=0.7)
    ax.axvline(d["t_despun"] / 60, color="k", ls=":", lw=0.8, label="despin ends")
    ax.axhline(0.3, color="r", ls="--", lw=0.8, label="0.3 deg/s")
    ax.set_xlabel("time [min]")
    ax.set_ylabel("|omega_BO| [deg/s]")
    ax.set_title("coarse pointing: B-dot despin (torquers only)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[2, 1]
    ax.plot(tm, np.rad2deg(d["sun_err"]), lw=0.7)
    t_f1 = d["entered"]["fine1"] / 60
    ax.axvline(t_f1, color="k", ls=":", lw=0.8, label="fine pointing 1")
    ax.axhline(8.0, color="r", ls="--", lw=0.8, label="8 deg")
    ax.set_ylim(0, 60)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("wings' normal from the Sun [deg]")
    ax.set_title("Sun-nadir pointing, then transfer to the orbital frame")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.suptitle("GOCE-like mission (magnetic torquers + cold-gas thrusters + ion thrusters)")
    fig.tight_layout()
    path = out_dir / "goce_mission.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    from ..design.plots import plot_sensitivity

    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_sensitivity(d["sens"], labels=["drag-free", "attitude x", "attitude y", "attitude z"], ax=ax,
                     title="loop sensitivities S and V (normal mode)")  # fmt: skip
    fig.tight_layout()
    sv_path = out_dir / "goce_sensitivities.png"
    fig.savefig(sv_path, dpi=110)
    plt.close(fig)
    c_out = out_dir / "generated_c"
    c_out.mkdir(exist_ok=True)
    ex = d["export"]
    for p in (ex.c_file, ex.h_file, ex.io_header, ex.main_c):
        shutil.copy(p, c_out / p.name)
    paths = [path, sv_path]
    text = result["requirement_table"] + "\n"
    if "flown" in d:
        fl = d["flown"]
        fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
        plot_attitude_errors(axes[0], fl["t"], fl["err"], fl["req"]["ape"])
        axes[0].set_title("as flown: torquers only in fine 2 and drag-free (APE bound 5 mrad)")
        ax = axes[1]
        ax.plot(fl["t"] / 60, fl["m"], lw=0.4)
        ax.set_xlabel("time [min]")
        ax.set_ylabel("dipoles [A m^2]")
        ax.set_title("as flown: torquer dipoles")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        p_fl = out_dir / "goce_as_flown.png"
        fig.savefig(p_fl, dpi=110)
        plt.close(fig)
        paths.append(p_fl)
        text += "\nas flown (magnetic torquers + ion thrusters)\n" + result["flown_requirement_table"] + "\n"
    (out_dir / "requirements.txt").write_text(text)
    return paths
