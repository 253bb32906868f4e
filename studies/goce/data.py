"""The GOCE-like spacecraft figures (``studies/goce/data/goce.json``), each with its source.

Entries marked ``proposal`` are engineering placeholders (docs/REFERENCE.md); studies take them as Config
defaults that a user can override.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np

_PATH = Path(__file__).with_name("data") / "goce.json"


@cache
def _raw() -> dict:
    return json.loads(_PATH.read_text())


def goce(key: str):
    """Value of one GOCE-like figure (float or tuple), in the unit stated by :func:`goce_entry`."""
    e = goce_entry(key)
    v = e["value"]
    return tuple(v) if isinstance(v, list) else float(v)


def goce_entry(key: str) -> dict:
    """The full entry (value, unit, source, proposal) of one figure; unknown keys list the known ones."""
    data = _raw()
    if key not in data or key.startswith("_"):
        known = ", ".join(k for k in data if not k.startswith("_"))
        raise KeyError(f"unknown GOCE figure {key!r}; known: {known}")
    return dict(data[key])


def goce_inertia(epoch: str = "launch") -> np.ndarray:
    """GOCE-like inertia matrix ``J_B`` [kg m^2], body axes (x along track), ``epoch`` 'launch' or 'end'.

    Off-diagonals use the products of inertia of the mass-properties file with the convention
    ``J = [[Ixx, -Ixy, -Izx], [-Ixy, Iyy, -Iyz], [-Izx, -Iyz, Izz]]`` (launch values; the file gives no
    end-of-mission products, so the launch ones are kept).
    """
    if epoch not in ("launch", "end"):
        raise ValueError(f"epoch: expected 'launch' or 'end', got {epoch!r}")
    d = goce(f"inertia_{epoch}_diag")
    ixy, izx, iyz = goce("inertia_launch_products")
    return np.array([[d[0], -ixy, -izx], [-ixy, d[1], -iyz], [-izx, -iyz, d[2]]])


@cache
def goce_aero_stiffness() -> tuple[float, float]:
    """Aerodynamic (weathervane) pitch and yaw stiffness of the GOCE-like panel model [N m/rad].

    ``K = -d tau_B / d theta_B`` (positive: restoring) at the nominal attitude (body x along the
    relative wind), the exact Jacobian of :func:`emcraft.symbolic.aero.aero_stiffness` for the 18-panel
    :func:`emcraft.symbolic.panels.goce_like_panels` geometry (``length``, ``width`` of this file; rear
    wings 2 x 1.5 m^2 at 1.9 m aft, fins 2 x 0.5 m^2 at 2.15 m aft), the density of the exponential
    atmosphere at ``mean_altitude_km`` (6.5e-11 kg/m^3) and the circular speed (7.75 km/s), with the
    diffuse-re-emission gas of :class:`emcraft.symbolic.aero.DiffuseGas` (900 K, 19 g/mol, speed ratio 8.7,
    wall 300 K, energy accommodation 0.93). Roughly ``q [A_plate l_plate C_N_alpha + A_edge l_edge C_t0]``
    with ``C_N_alpha = 2/S (2/sqrt(pi) + sqrt(pi) r/2) = 0.66`` /rad for the plates facing the rotation
    (wings in pitch, fins in yaw) and the grazing skin friction ``C_t0 = 2/(S sqrt(pi)) = 0.13`` of the
    plates turning edge-wise (fins in pitch, wings in yaw); the closed centrally symmetric prism gives
    none. Computed once (cached). Canuto et al. (2018), Sec 4.4 and Ch 12; Sentman (1961).

    Returns
    -------
    (k_pitch, k_yaw) : tuple of float
        About body y and z [N m/rad]: 7.86e-3 and 4.20e-3. The entry ``aero_stiffness_pitch_yaw`` of
        goce.json (0.02, used by the ``goce`` truth and ``ch12-magnetic-pointing``) states the discrepancy.
    """
    from ...symbolic.aero import aero_stiffness
    from ...symbolic.atmosphere import density_exponential
    from ...symbolic.constants import MU_EARTH, R_EARTH
    from ...symbolic.panels import goce_like_panels

    h = goce("mean_altitude_km") * 1e3
    speed = float(np.sqrt(MU_EARTH / (R_EARTH + h)))
    rho = float(np.asarray(density_exponential(h)))
    K = aero_stiffness(goce_like_panels(length=goce("length"), width=goce("width")), rho, speed)
    return float(K[1, 1]), float(K[2, 2])
