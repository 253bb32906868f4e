"""emcraft.sim: time-domain simulation (integration, closed loop, Monte Carlo, results, spectra, plots).
Imports emcraft.symbolic, never emcraft.design."""

from .results import frame_of, load_dataset, make_dataset, save_dataset, signal
from .closed_loop import GROUPS, ClosedLoop, PythonController, Sensor, actuator_model, white_noise_sensor
from .montecarlo import (
    CampaignStore,
    CampaignSummary,
    Custom,
    Fixed,
    LogUniform,
    LoopRunner,
    MetricSummary,
    Normal,
    RunSpec,
    UncertaintyClass,
    Uniform,
    run_campaign,
    run_spec,
    summarize,
)
from .integrate import Trajectory, integrate, rk4_map, roll_function, simulate_discrete
from .requirements import RequirementResult, ape, asd_bound, mpe, pde, requirement_table, rpe
from .spectra import Mask, asd, check_mask
from .pil import FlightProcess
