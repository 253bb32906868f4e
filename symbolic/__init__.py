"""emcraft.symbolic: the single CasADi source of models and onboard algorithms.

Imports casadi, numpy and scipy only (never cvxpy, control, matplotlib or another emcraft package).

The public API, grouped by the chapters of Canuto et al. (2018); ``__all__`` lists it in this order
(the documentation's API reference follows the same groups).
"""

# --- Values, errors and plumbing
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
    OrthogonalityError,
    ObservabilityError,
)
from .arrays import (
    as_batch,
    check_finite,
    dual,
    is_casadi,
    is_symbolic,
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
from .controller import (
    Controller,
)
from .codegen import (
    compile_function,
    generate_c,
    round_trip,
)
from .spectral import (
    asd_to_psd,
    welch_psd,
    white_noise_sigma,
    band_rms,
)

# --- Ch 2 - Attitude representation, frames and time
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
    dcm_EN_iau2006,
    dcm_EN_model,
    gcrf_to_itrf,
    gcrf_to_itrf_state,
    itrf_to_gcrf,
    itrf_to_gcrf_state,
)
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
    EarthOrientation,
    gast,
    gast_iau2006a,
)

# --- Ch 3 - Orbital dynamics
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
from .relative import (
    hcw_matrices,
    hcw_model,
    hcw_stm,
    relative_two_body_model,
)
from .cr3bp import (
    cr3bp_model,
    jacobi_constant,
    lagrange_points,
)

# --- Ch 4 - The environment
from .gravity import (
    gravity_gradient_torque,
    J_EARTH,
    gravity_acceleration,
    gravity_gradient_torque_attitude,
    gravity_potential,
    zonal_acceleration,
)
from .geopotential import (
    egm2008_coefficients,
    geopotential_acceleration,
    geopotential_acceleration_inertial,
)
from .atmosphere import (
    altitude,
    density,
    density_exponential,
    drag_acceleration,
    msis_available,
)
from .panels import (
    PanelModel,
    goce_like_panels,
)
from .aero import (
    DRAG_COEFFICIENT,
    DiffuseGas,
    aero_force_torque,
    aero_force_torque_diffuse,
    aero_stiffness,
    atmosphere_relative_velocity,
)
from .srp import (
    SOLAR_PRESSURE_1AU,
    solar_pressure,
    srp_force_torque,
)
from .sun import (
    R_SUN,
    shadow_conical,
    shadow_cylindrical,
    sun_position,
    earth_radiation_acceleration,
    moon_position,
    moon_position_erfa,
    sun_position_erfa,
    third_body_acceleration,
)
from .magnetic import (
    dipole_field,
    igrf_coefficients,
    igrf_dipole,
    igrf_field,
    igrf_ned,
    decimal_year,
    igrf_validity,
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

# --- Ch 5 - Perturbed orbits
from .perturbed import (
    frozen_eccentricity,
    gauss_model,
    j2_secular_rates,
    lagrange_model,
    sun_synchronous_inclination,
)

# --- Ch 6-7 - Attitude kinematics and dynamics
from .quaternion_predictor import (
    GyroQuaternionPredictor,
    TorqueQuaternionPredictor,
)

# --- Ch 8 - Sensors
from .sensors import (
    GnssReceiver,
    HorizonSensor,
    Magnetometer,
    StarTracker,
    SunSensor,
    fuse_star_trackers,
    goce_star_trackers,
    mounting_from_boresight,
)
from .sensor_errors import (
    ErrorModel,
    allan_deviation,
    arw_to_intensity,
    asd_to_intensity,
    deg_per_hour,
    rrw_to_intensity,
    van_loan,
    goce_gyro_errors,
)
from .gyro import (
    RigEmbeddedModel,
    rig_controller,
    spinning_mass_gyro,
)
from .accelerometer import (
    electrostatic_accelerometer,
    suspension_controller,
    suspension_embedded_models,
)
from .capture import (
    CaptureEmbeddedModel,
)

# --- Ch 9 - Actuators
from .propulsion import (
    delta_v,
    delta_v_budget,
    k_out_of_n,
    mass_flow,
    propellant_mass,
    reliability,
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
from .allocation import (
    Allocator,
)

# --- Ch 10 - Attitude determination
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
from .mekf import (
    Mekf,
    MekfResult,
    farrenkopf_continuous,
    farrenkopf_process_noise,
    farrenkopf_steady_state,
)

# --- Ch 11 - Orbital control and prediction
from .orbital_quaternion import (
    multirate_gains,
    orbital_quaternion_predictor,
)

# --- Ch 12 - Attitude control: modes
from .modes import (
    Condition,
    Mode,
    ModeManager,
    mode_flags,
    select,
)

__all__ = [
    # Values, errors and plumbing
    "ConvergenceError",
    "DesignError",
    "EmcraftError",
    "InertiaError",
    "InfeasibleAllocation",
    "InputError",
    "ModelError",
    "NonFiniteError",
    "QuaternionError",
    "ShapeError",
    "SolverError",
    "StudyError",
    "OrthogonalityError",
    "ObservabilityError",
    # Values, errors and plumbing
    "as_batch",
    "check_finite",
    "dual",
    "is_casadi",
    "is_symbolic",
    # Values, errors and plumbing
    "Model",
    "augment",
    "connect",
    "discretize",
    "discretize_delayed",
    "fix_parameters",
    "linear_matrices",
    "names_of",
    "rename",
    "rk4_step",
    "symbols",
    "with_defaults",
    # Values, errors and plumbing
    "Controller",
    # Values, errors and plumbing
    "compile_function",
    "generate_c",
    "round_trip",
    # Values, errors and plumbing
    "asd_to_psd",
    "welch_psd",
    "white_noise_sigma",
    "band_rms",
    # Ch 2 - Attitude representation, frames and time
    "ORTHO_TOL",
    "QUAT_UNIT_TOL",
    "adjugate",
    "axis_angle_from_quat",
    "check_orthogonal",
    "check_unit_quaternion",
    "dcm_from_axis_angle",
    "dcm_from_quat",
    "dcm_from_small_angle",
    "det3",
    "great_circle_angle",
    "great_circle_arc",
    "orthogonality_error",
    "proj_normal",
    "proj_parallel",
    "quat_compose",
    "quat_conj",
    "quat_error",
    "quat_from_axis_angle",
    "quat_from_dcm",
    "quat_from_rotvec",
    "quat_from_small_angle",
    "quat_inv",
    "quat_kinematics_matrix",
    "quat_mul",
    "quat_normalize",
    "quat_positive",
    "quat_rotate",
    "quat_slerp",
    "rotvec_from_quat",
    "skew",
    "small_angle_error",
    "small_angle_error_dcm",
    "triple_product",
    "vector_triple_product",
    "vee",
    # Ch 2 - Attitude representation, frames and time
    "EULER_SEQUENCES",
    "GIMBAL_LOCK_TOL",
    "dcm_from_euler",
    "elementary_dcm",
    "euler_from_dcm",
    "euler_from_quat",
    "euler_rate_matrix",
    "euler_rates",
    "is_gimbal_lock",
    "quat_from_euler",
    # Ch 2 - Attitude representation, frames and time
    "FRAMES",
    "cartesian_from_spherical",
    "dcm_EN",
    "dcm_ON_from_rv",
    "earth_angle",
    "ecef_to_eci",
    "ecef_to_eci_state",
    "eci_to_ecef",
    "eci_to_ecef_state",
    "omega_ON_O",
    "quat_ON_from_rv",
    "spherical_from_cartesian",
    "dcm_EN_iau2006",
    "dcm_EN_model",
    "gcrf_to_itrf",
    "gcrf_to_itrf_state",
    "itrf_to_gcrf",
    "itrf_to_gcrf_state",
    # Ch 2 - Attitude representation, frames and time
    "JD_J2000",
    "MJD_OFFSET",
    "TT_MINUS_TAI",
    "calendar_from_jd",
    "earth_rotation_angle",
    "gmst_iau1982",
    "gmst_iau2006",
    "jd_from_mjd",
    "julian_date",
    "mjd_from_jd",
    "tai_minus_utc",
    "tai_to_tt",
    "tai_to_utc",
    "tt_to_tai",
    "tt_to_utc",
    "ut1_from_utc",
    "utc_to_tai",
    "utc_to_tt",
    "EarthOrientation",
    "gast",
    "gast_iau2006a",
    # Ch 3 - Orbital dynamics
    "coe_from_rv",
    "kepler_elliptic",
    "kepler_hyperbolic",
    "kepler_propagate",
    "mee_from_rv",
    "orbit_model",
    "rv_from_coe",
    "rv_from_elements",
    "rv_from_mee",
    "two_body_model",
    "lambert",
    "flyby",
    # Ch 3 - Orbital dynamics
    "hcw_matrices",
    "hcw_model",
    "hcw_stm",
    "relative_two_body_model",
    # Ch 3 - Orbital dynamics
    "cr3bp_model",
    "jacobi_constant",
    "lagrange_points",
    # Ch 4 - The environment
    "gravity_gradient_torque",
    "J_EARTH",
    "gravity_acceleration",
    "gravity_gradient_torque_attitude",
    "gravity_potential",
    "zonal_acceleration",
    # Ch 4 - The environment
    "egm2008_coefficients",
    "geopotential_acceleration",
    "geopotential_acceleration_inertial",
    # Ch 4 - The environment
    "altitude",
    "density",
    "density_exponential",
    "drag_acceleration",
    "msis_available",
    # Ch 4 - The environment
    "PanelModel",
    "goce_like_panels",
    # Ch 4 - The environment
    "DRAG_COEFFICIENT",
    "DiffuseGas",
    "aero_force_torque",
    "aero_force_torque_diffuse",
    "aero_stiffness",
    "atmosphere_relative_velocity",
    # Ch 4 - The environment
    "SOLAR_PRESSURE_1AU",
    "solar_pressure",
    "srp_force_torque",
    # Ch 4 - The environment
    "R_SUN",
    "shadow_conical",
    "shadow_cylindrical",
    "sun_position",
    "earth_radiation_acceleration",
    "moon_position",
    "moon_position_erfa",
    "sun_position_erfa",
    "third_body_acceleration",
    # Ch 4 - The environment
    "dipole_field",
    "igrf_coefficients",
    "igrf_dipole",
    "igrf_field",
    "igrf_ned",
    "decimal_year",
    "igrf_validity",
    # Ch 4 - The environment
    "FlexMode",
    "appendage_model",
    "hub_inertia",
    "hybrid_energy_momentum",
    "pendulum_slosh_frequency",
    "rigid_flexible_model",
    "slosh_mode",
    # Ch 4 - The environment
    "IntegratedRandomWalk",
    "Oscillator",
    "RandomWalk",
    "WhiteNoise",
    "component_psd",
    "components_psd",
    "discrete_psd",
    "disturbance_model",
    "simulate_disturbance",
    # Ch 5 - Perturbed orbits
    "frozen_eccentricity",
    "gauss_model",
    "j2_secular_rates",
    "lagrange_model",
    "sun_synchronous_inclination",
    # Ch 6-7 - Attitude kinematics and dynamics
    "GyroQuaternionPredictor",
    "TorqueQuaternionPredictor",
    # Ch 8 - Sensors
    "GnssReceiver",
    "HorizonSensor",
    "Magnetometer",
    "StarTracker",
    "SunSensor",
    "fuse_star_trackers",
    "goce_star_trackers",
    "mounting_from_boresight",
    # Ch 8 - Sensors
    "ErrorModel",
    "allan_deviation",
    "arw_to_intensity",
    "asd_to_intensity",
    "deg_per_hour",
    "rrw_to_intensity",
    "van_loan",
    "goce_gyro_errors",
    # Ch 8 - Sensors
    "RigEmbeddedModel",
    "rig_controller",
    "spinning_mass_gyro",
    # Ch 8 - Sensors
    "electrostatic_accelerometer",
    "suspension_controller",
    "suspension_embedded_models",
    # Ch 8 - Sensors
    "CaptureEmbeddedModel",
    # Ch 9 - Actuators
    "delta_v",
    "delta_v_budget",
    "k_out_of_n",
    "mass_flow",
    "propellant_mass",
    "reliability",
    # Ch 9 - Actuators
    "ThrusterLayout",
    "check_six_dof",
    "hadamard",
    "thruster_model",
    "walsh_layout",
    "walsh_wrench_function",
    "wrench_matrix",
    # Ch 9 - Actuators
    "WheelArray",
    "cmg_functions",
    "cmg_pyramid_momentum",
    "four_wheel_axes",
    "imbalance_disturbance",
    "magnetic_allocation",
    "magnetic_torque",
    "magnetorquer_command",
    "pyramid_axes",
    "wheel_friction",
    # Ch 9 - Actuators
    "Allocator",
    # Ch 10 - Attitude determination
    "ATTITUDE_DETERMINATION_METHODS",
    "angular_rate",
    "attitude_observability",
    "cone_intersection",
    "davenport_q",
    "esoq2",
    "quest",
    "sample_directions",
    "triad",
    "triad_covariance",
    "wahba_covariance",
    "wahba_loss",
    "wahba_svd",
    # Ch 10 - Attitude determination
    "Mekf",
    "MekfResult",
    "farrenkopf_continuous",
    "farrenkopf_process_noise",
    "farrenkopf_steady_state",
    # Ch 11 - Orbital control and prediction
    "multirate_gains",
    "orbital_quaternion_predictor",
    # Ch 12 - Attitude control: modes
    "Condition",
    "Mode",
    "ModeManager",
    "mode_flags",
    "select",
]
