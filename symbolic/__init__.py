"""emcraft.symbolic: the single CasADi source of models and onboard algorithms.

Imports casadi, numpy and scipy only (never cvxpy, control, matplotlib or another emcraft package).
"""

from .arrays import as_batch, check_finite, dual, is_casadi, is_symbolic
from .codegen import compile_function, generate_c, round_trip
from .errors import (
    ConvergenceError,
    DesignError,
    EmcraftError,
    InertiaError,
    InfeasibleAllocation,
    InputError,
    ModelError,
    NonFiniteError,
    QuaternionError,
    ShapeError,
    SolverError,
    StudyError,
)
from .model import (
    Model,
    augment,
    connect,
    discretize,
    discretize_delayed,
    fix_parameters,
    linear_matrices,
    names_of,
    rename,
    rk4_step,
    symbols,
    with_defaults,
)
from .spectral import asd_to_psd, welch_psd, white_noise_sigma
from .controller import Controller
from .gravity import gravity_gradient_torque
from .gravity import (
    J_EARTH,
    gravity_acceleration,
    gravity_gradient_torque_attitude,
    gravity_potential,
    zonal_acceleration,
)
from .atmosphere import altitude, density, density_exponential, drag_acceleration, msis_available
from .orbits import (
    coe_from_rv,
    kepler_elliptic,
    kepler_hyperbolic,
    kepler_propagate,
    mee_from_rv,
    orbit_model,
    rv_from_coe,
    rv_from_elements,
    rv_from_mee,
    two_body_model,
    lambert,
    flyby,
)
from .perturbed import (
    frozen_eccentricity,
    gauss_model,
    j2_secular_rates,
    lagrange_model,
    sun_synchronous_inclination,
)
from .relative import hcw_matrices, hcw_model, hcw_stm, relative_two_body_model
from .cr3bp import cr3bp_model, jacobi_constant, lagrange_points
from .sensor_errors import (
    ErrorModel,
    allan_deviation,
    arw_to_intensity,
    asd_to_intensity,
    deg_per_hour,
    rrw_to_intensity,
    van_loan,
)
from .sensors import (
    GnssReceiver,
    HorizonSensor,
    Magnetometer,
    StarTracker,
    SunSensor,
    fuse_star_trackers,
)
from .thrusters import (
    ThrusterLayout,
    check_six_dof,
    hadamard,
    thruster_model,
    walsh_layout,
    walsh_wrench_function,
    wrench_matrix,
)
from .allocation import Allocator
from .gyro import RigEmbeddedModel, rig_controller, spinning_mass_gyro
from .panels import PanelModel, goce_like_panels
from .aero import (
    DRAG_COEFFICIENT,
    DiffuseGas,
    aero_force_torque,
    aero_force_torque_diffuse,
    aero_stiffness,
    atmosphere_relative_velocity,
)
from .sun import R_SUN, shadow_conical, shadow_cylindrical, sun_position
from .srp import SOLAR_PRESSURE_1AU, solar_pressure, srp_force_torque
from .magnetic import dipole_field, igrf_coefficients, igrf_dipole, igrf_field, igrf_ned
from .disturbances import (
    IntegratedRandomWalk,
    Oscillator,
    RandomWalk,
    WhiteNoise,
    component_psd,
    components_psd,
    discrete_psd,
    disturbance_model,
    simulate_disturbance,
)
from .wheels import (
    WheelArray,
    cmg_functions,
    cmg_pyramid_momentum,
    four_wheel_axes,
    imbalance_disturbance,
    magnetic_allocation,
    magnetic_torque,
    magnetorquer_command,
    pyramid_axes,
    wheel_friction,
)
from .propulsion import delta_v, delta_v_budget, k_out_of_n, mass_flow, propellant_mass, reliability
from .modes import Condition, Mode, ModeManager, mode_flags, select
from .errors import OrthogonalityError
from .attitude import (
    ORTHO_TOL,
    QUAT_UNIT_TOL,
    adjugate,
    axis_angle_from_quat,
    check_orthogonal,
    check_unit_quaternion,
    dcm_from_axis_angle,
    dcm_from_quat,
    dcm_from_small_angle,
    det3,
    great_circle_angle,
    great_circle_arc,
    orthogonality_error,
    proj_normal,
    proj_parallel,
    quat_compose,
    quat_conj,
    quat_error,
    quat_from_axis_angle,
    quat_from_dcm,
    quat_from_rotvec,
    quat_from_small_angle,
    quat_inv,
    quat_kinematics_matrix,
    quat_mul,
    quat_normalize,
    quat_positive,
    quat_rotate,
    quat_slerp,
    rotvec_from_quat,
    skew,
    small_angle_error,
    small_angle_error_dcm,
    triple_product,
    vector_triple_product,
    vee,
)
from .euler import (
    EULER_SEQUENCES,
    GIMBAL_LOCK_TOL,
    dcm_from_euler,
    elementary_dcm,
    euler_from_dcm,
    euler_from_quat,
    euler_rate_matrix,
    euler_rates,
    is_gimbal_lock,
    quat_from_euler,
)
from .flexible import (
    FlexMode,
    appendage_model,
    hub_inertia,
    hybrid_energy_momentum,
    pendulum_slosh_frequency,
    rigid_flexible_model,
    slosh_mode,
)
from .errors import ObservabilityError
from .determination import (
    METHODS as ATTITUDE_DETERMINATION_METHODS,
    angular_rate,
    attitude_observability,
    cone_intersection,
    davenport_q,
    esoq2,
    quest,
    sample_directions,
    triad,
    triad_covariance,
    wahba_covariance,
    wahba_loss,
    wahba_svd,
)
from .capture import CaptureEmbeddedModel
from .accelerometer import electrostatic_accelerometer, suspension_controller, suspension_embedded_models
from .timescales import (
    JD_J2000,
    MJD_OFFSET,
    TT_MINUS_TAI,
    calendar_from_jd,
    earth_rotation_angle,
    gmst_iau1982,
    gmst_iau2006,
    jd_from_mjd,
    julian_date,
    mjd_from_jd,
    tai_minus_utc,
    tai_to_tt,
    tai_to_utc,
    tt_to_tai,
    tt_to_utc,
    ut1_from_utc,
    utc_to_tai,
    utc_to_tt,
)
from .frames import (
    FRAMES,
    cartesian_from_spherical,
    dcm_EN,
    dcm_ON_from_rv,
    earth_angle,
    ecef_to_eci,
    ecef_to_eci_state,
    eci_to_ecef,
    eci_to_ecef_state,
    omega_ON_O,
    quat_ON_from_rv,
    spherical_from_cartesian,
)
from .spectral import band_rms
from .orbital_quaternion import multirate_gains, orbital_quaternion_predictor
from .mekf import Mekf, MekfResult, farrenkopf_continuous, farrenkopf_process_noise, farrenkopf_steady_state
from .sensor_errors import goce_gyro_errors
from .sensors import goce_star_trackers, mounting_from_boresight
from .quaternion_predictor import GyroQuaternionPredictor, TorqueQuaternionPredictor
# GCRF <-> ITRF (IAU 2006/2000A via ERFA), GAST, Earth orientation, ephemerides in the GCRF, third body,
# Earth radiation (issue 13)
from .timescales import EarthOrientation, gast, gast_iau2006a
from .frames import dcm_EN_iau2006, dcm_EN_model, gcrf_to_itrf, gcrf_to_itrf_state, itrf_to_gcrf, itrf_to_gcrf_state
from .sun import (
    earth_radiation_acceleration,
    moon_position,
    moon_position_erfa,
    sun_position_erfa,
    third_body_acceleration,
)
from .magnetic import decimal_year, igrf_validity
from .geopotential import egm2008_coefficients, geopotential_acceleration, geopotential_acceleration_inertial
