"""emcraft.design: offline design tools (linearization, EMC predictor and law design, inequalities,
Kalman, convex programs). Imports emcraft.symbolic, never emcraft.sim."""

from .linearize import Linearization, eigenvalue_distance, linearize
from .allocation import AllocationProblem, ClarabelAllocation
from .layout import BoxSet, EllipsoidSet, LayoutDesign, synthesize_walsh_layout, verify_layout
from .systems import (
    RankReport,
    StabilityReport,
    controllability,
    freqresp,
    lyapunov,
    observability,
    stability,
)
from .poles import (
    PlacementResult,
    complementary_eigenvalues,
    place,
    place_state_feedback,
    spread_geometric,
    spread_loguniform,
)
from .emc import (
    ControlLaw,
    EmbeddedModel,
    Predictor,
    ReferenceGenerator,
    assemble_controller,
    design_control_law,
    design_predictor,
    design_reference_generator,
    embedded_model,
    integrator_chain,
    nominal_plant,
    oscillator,
    predictor_from_gains,
    solve_disturbance_rejection,
)
from .sensitivity import (
    ClosedLoop,
    Sensitivity,
    closed_loop,
    frequency_grid,
    loop_sensitivity,
    predictor_sensitivity,
)
from .inequalities import (
    Uncertainty,
    delay_uncertainty,
    lag_uncertainty,
    parametric_uncertainty,
    performance_inequality,
    performance_inequality_sv,
    plant_uncertainty,
    resonance_uncertainty,
    stability_inequality,
)
from .kalman import KalmanPredictor, kalman_predictor
from .random import first_guess_bandwidth, output_psd, white_noise
from .disturbance_fit import DisturbanceFit, fit_psd, fit_series, log_bins
from .tuner import TuneResult, tune_spread
from .emc import NoiseEstimatorStructure, design_dynamic_predictor, noise_estimator_structure
from .attitude import AttitudeDesign, design_attitude_controller
