"""Basilisk side of bench-closed-loop's like-for-like scenario (run as a script by that benchmark, in the interpreter that has Basilisk).

Rigid hub with 4 balanced reaction wheels (Honeywell HR16 torque limit, no friction, no minimum
torque), inertial pointing (``inertial3D`` + ``attTrackingError``), MRP PD feedback (``mrpPD``:
``L_r = -(K sigma_BR + P omega_BR)``), minimum-norm wheel torques (``rwMotorTorque``), exact navigation
(``simpleNav`` without noise), every module at the same rate, every tick recorded. The emcraft twin of
this scenario is built in :mod:`emcraft.studies.bench_closed_loop`.

This file imports neither emcraft nor CasADi: it runs in any interpreter where Basilisk (PyPI ``bsk``)
is installed, often a separate virtual environment because ``bsk`` pins its own matplotlib/pandas::

    python basilisk_rw.py spec.json out.npz

with ``spec.json`` the scenario numbers (:func:`run_basilisk`) and ``out.npz`` the recorded trajectory
and the wall time of the timed region (``ExecuteSimulation`` only: the set-up, ``InitializeSimulation``
and reading the recorders back are not timed).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def run_basilisk(spec: dict) -> dict:
    """Run the scenario in Basilisk; return the recorded arrays and the timed wall time.

    Parameters
    ----------
    spec : dict
        ``I_hub`` (9, row-major) [kg m^2], ``gs`` (4 x 3 spin axes in B), ``Js`` [kg m^2], ``u_max``
        [N m], ``K`` [N m], ``P`` [N m s], ``sigma0`` MRP, ``omega0`` [rad/s], ``Omega0_rpm`` (4,),
        ``T`` [s], ``duration`` [s], ``repeats``.

    Returns
    -------
    dict
        ``t`` (n,) [s], ``sigma_BN`` (n, 3), ``omega_BN_B`` (n, 3) [rad/s], ``Omega`` (n, 4) [rad/s],
        ``us`` (n, 4) commanded and ``u_current`` (n, 4) applied wheel torques [N m], ``wall_s`` the best
        wall time of ``ExecuteSimulation`` over the repeats, ``wall_all_s`` all of them.
    """
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpPD, rwMotorTorque
    from Basilisk.simulation import reactionWheelStateEffector, simpleNav, spacecraft
    from Basilisk.utilities import SimulationBaseClass, macros, simIncludeRW

    walls, out = [], {}
    for _ in range(int(spec.get("repeats", 1))):
        sim = SimulationBaseClass.SimBaseClass()
        proc = sim.CreateNewProcess("proc")
        dt = macros.sec2nano(spec["T"])
        proc.addTask(sim.CreateNewTask("task", dt))
        sc = spacecraft.Spacecraft()
        sc.ModelTag = "hub"
        sc.hub.mHub = 750.0
        sc.hub.IHubPntBc_B = np.reshape(spec["I_hub"], (3, 3)).tolist()
        sc.hub.sigma_BNInit = [[v] for v in spec["sigma0"]]
        sc.hub.omega_BN_BInit = [[v] for v in spec["omega0"]]
        fac = simIncludeRW.rwFactory()
        for g, om in zip(spec["gs"], spec["Omega0_rpm"]):
            fac.create("custom", list(g), Js=float(spec["Js"]), u_max=float(spec["u_max"]), Omega=float(om),
                       useRWfriction=False, useMinTorque=False, useMaxTorque=True)  # fmt: skip
        rws = reactionWheelStateEffector.ReactionWheelStateEffector()
        rws.ModelTag = "rws"
        fac.addToSpacecraft("rws", rws, sc)
        nav = simpleNav.SimpleNav()
        nav.ModelTag = "nav"
        ref = inertial3D.inertial3D()
        ref.ModelTag = "ref"
        ref.sigma_R0N = [0.0, 0.0, 0.0]
        err = attTrackingError.attTrackingError()
        err.ModelTag = "err"
        pd = mrpPD.mrpPD()
        pd.ModelTag = "pd"
        pd.K, pd.P = float(spec["K"]), float(spec["P"])
        mt = rwMotorTorque.rwMotorTorque()
        mt.ModelTag = "mt"
        mt.controlAxes_B = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        for m in (sc, rws, nav, ref, err, pd, mt):
            sim.AddModelToTask("task", m)
        vc = messaging.VehicleConfigMsgPayload()
        vc.ISCPntB_B = list(np.reshape(spec["I_hub"], 9))
        vc_msg = messaging.VehicleConfigMsg().write(vc)
        rw_cfg = fac.getConfigMessage()
        nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
        err.attNavInMsg.subscribeTo(nav.attOutMsg)
        err.attRefInMsg.subscribeTo(ref.attRefOutMsg)
        pd.guidInMsg.subscribeTo(err.attGuidOutMsg)
        pd.vehConfigInMsg.subscribeTo(vc_msg)
        mt.rwParamsInMsg.subscribeTo(rw_cfg)
        mt.vehControlInMsg.subscribeTo(pd.cmdTorqueOutMsg)
        rws.rwMotorCmdInMsg.subscribeTo(mt.rwMotorTorqueOutMsg)
        recs = {
            "sc": sc.scStateOutMsg.recorder(),
            "rw": rws.rwSpeedOutMsg.recorder(),
            "us": mt.rwMotorTorqueOutMsg.recorder(),
            "ua": [rws.rwOutMsgs[k].recorder() for k in range(len(spec["gs"]))],
        }
        for r in [recs["sc"], recs["rw"], recs["us"], *recs["ua"]]:
            sim.AddModelToTask("task", r)
        sim.InitializeSimulation()
        sim.ConfigureStopTime(macros.sec2nano(spec["duration"]))
        t0 = time.perf_counter()
        sim.ExecuteSimulation()
        walls.append(time.perf_counter() - t0)
        n4 = len(spec["gs"])
        out = {
            "t": recs["sc"].times() * macros.NANO2SEC,
            "sigma_BN": np.asarray(recs["sc"].sigma_BN),
            "omega_BN_B": np.asarray(recs["sc"].omega_BN_B),
            "Omega": np.asarray(recs["rw"].wheelSpeeds)[:, :n4],
            "us": np.asarray(recs["us"].motorTorque)[:, :n4],
            "u_current": np.column_stack([np.asarray(r.u_current) for r in recs["ua"]]),
        }
    out["wall_s"] = min(walls)
    out["wall_all_s"] = np.asarray(walls)
    return out


def main(argv: list[str]) -> int:
    """Command line: ``python basilisk_rw.py spec.json out.npz``.

    Parameters
    ----------
    argv : list of str
        ``[script, spec_json_path, out_npz_path]``: the scenario numbers read by :func:`run_basilisk` and the
        file that receives its recorded arrays.

    Returns
    -------
    int
        The exit status, 0.
    """
    with open(argv[1]) as fh:
        spec = json.load(fh)
    np.savez(argv[2], **run_basilisk(spec))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
