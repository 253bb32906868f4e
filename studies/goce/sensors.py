"""Sensors of the GOCE-like mission: star tracker, coarse Earth/Sun sensor, magnetometer, accelerometer
(Canuto et al. 2018, Ch 8 and 12)."""

from __future__ import annotations

import casadi as ca

from ...sim.closed_loop import Sensor, white_noise_sensor
from ...symbolic.constants import DEG
from ...symbolic.dragfree import velocity_accumulator
from ...symbolic.model import Model, connect, rename
from ...symbolic.sensor_errors import ErrorModel
from ...symbolic.sensors import ARCSEC, StarTracker
from .config import Mission
from .data import goce
from .dragfree import DragFreeConfig


def sensors(cfg: Mission) -> list[Sensor]:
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
    acc = ErrorModel.from_accelerometer(asd_m_s2_rhz=DragFreeConfig().asd_accel).model(cfg.T, name="accelerometer")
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
