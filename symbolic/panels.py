"""Flat-panel geometry of a spacecraft for aerodynamic and radiation-pressure forces (Sec 4.3-4.4).

A spacecraft surface is approximated by ``n`` flat one-sided panels, each with an outward unit normal
``n_k`` (body frame B), an area ``A_k`` [m^2], a centre of pressure ``c_k`` relative to the centre of
mass (body frame) [m], and optical coefficients for radiation pressure: specular ``rho_s``, diffuse
``rho_d`` reflectivity and absorptivity ``1 - rho_s - rho_d``. A thin plate (a solar wing) is two panels
with opposite normals. Mutual shading of panels is neglected (the usual panel-method simplification,
Canuto et al. 2018, Sec 4.4; Wertz 1978, Sec. 17.2).

:func:`goce_like_panels` builds the GOCE-like model of the studies: an octagonal prism along x (flight
direction), its two end faces, and two fixed rear wings/fins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .arrays import check_finite
from .errors import InputError, ShapeError

NORMAL_TOL = 1e-6
"""Accepted ``| |n| - 1 |`` of a panel normal (unitless)."""


@dataclass(frozen=True)
class PanelModel:
    """A set of flat one-sided panels, body frame B, SI units; hashable (a static argument of ``dual``).

    Build it with :meth:`PanelModel.build` (checked); the fields are tuples.

    Attributes
    ----------
    normals : tuple of (float, float, float)
        Outward unit normals ``n_k`` in body components, ``n`` of them.
    areas : tuple of float
        Areas ``A_k`` [m^2], ``> 0``.
    centres : tuple of (float, float, float)
        Centres of pressure ``c_k`` relative to the centre of mass, body components [m].
    specular, diffuse : tuple of float
        Specular ``rho_s`` and diffuse ``rho_d`` reflectivities in ``[0, 1]`` with ``rho_s + rho_d <= 1``.
    names : tuple of str
        One label per panel.
    """

    normals: tuple
    areas: tuple
    centres: tuple
    specular: tuple
    diffuse: tuple
    names: tuple

    @classmethod
    def build(cls, normals, areas, centres, specular=0.0, diffuse=0.0, names=None) -> PanelModel:
        """Check and build a panel model.

        Parameters
        ----------
        normals : array_like, shape ``(n, 3)``
            Outward unit normals, body frame (unit within :data:`NORMAL_TOL`).
        areas : array_like, shape ``(n,)``
            Panel areas [m^2], each ``> 0``.
        centres : array_like, shape ``(n, 3)``
            Centres of pressure relative to the centre of mass, body frame [m].
        specular, diffuse : float or array_like of shape ``(n,)``
            Reflectivities (absorptivity is ``1 - specular - diffuse``).
        names : sequence of str, optional
            Labels (default ``panel_0 ...``).

        Returns
        -------
        PanelModel

        Raises
        ------
        ShapeError, NonFiniteError, InputError
            Wrong shapes, NaN/Inf, non-unit normals, non-positive areas, reflectivities outside ``[0, 1]``
            or summing above 1.
        """
        N = check_finite("normals", normals)
        if N.ndim != 2 or N.shape[1] != 3 or N.shape[0] < 1:
            raise ShapeError(f"normals: expected shape (n, 3) with n >= 1 panels, got {N.shape}")
        n = N.shape[0]
        err = np.abs(np.linalg.norm(N, axis=1) - 1.0)
        if np.any(err > NORMAL_TOL):
            k = int(np.argmax(err))
            raise InputError(
                f"normals: panel {k} has |n| = {np.linalg.norm(N[k]):.9g}, expected a unit vector "
                f"(tolerance {NORMAL_TOL:g}); divide it by its norm"
            )
        A = check_finite("areas", areas).reshape(-1)
        if A.shape != (n,):
            raise ShapeError(f"areas: expected shape ({n},) for {n} panels, got {A.shape}")
        if np.any(A <= 0):
            raise InputError(f"areas: every panel area must be > 0 [m^2], got min {A.min():g}")
        C = check_finite("centres", centres)
        if C.shape != (n, 3):
            raise ShapeError(f"centres: expected shape ({n}, 3), got {C.shape}")
        opt = []
        for nm, v in (("specular", specular), ("diffuse", diffuse)):
            a = check_finite(nm, v)
            a = np.full(n, float(a)) if a.ndim == 0 else a.reshape(-1)
            if a.shape != (n,):
                raise ShapeError(f"{nm}: expected a scalar or shape ({n},), got {a.shape}")
            if np.any(a < 0) or np.any(a > 1):
                raise InputError(f"{nm}: reflectivities must lie in [0, 1], got {a.min():g} .. {a.max():g}")
            opt.append(a)
        if np.any(opt[0] + opt[1] > 1 + 1e-12):
            k = int(np.argmax(opt[0] + opt[1]))
            raise InputError(
                f"specular + diffuse: panel {k} reflects {opt[0][k] + opt[1][k]:g} > 1 of the incident light; "
                "the absorptivity 1 - specular - diffuse must be >= 0"
            )
        if names is None:
            names = [f"panel_{k}" for k in range(n)]
        names = tuple(str(s) for s in names)
        if len(names) != n:
            raise ShapeError(f"names: expected {n} labels, got {len(names)}")
        tup = lambda a: tuple(tuple(float(x) for x in row) for row in a)  # noqa: E731
        return cls(
            normals=tup(N / np.linalg.norm(N, axis=1, keepdims=True)),
            areas=tuple(float(x) for x in A),
            centres=tup(C),
            specular=tuple(float(x) for x in opt[0]),
            diffuse=tuple(float(x) for x in opt[1]),
            names=names,
        )

    @property
    def n(self) -> int:
        """Number of panels."""
        return len(self.areas)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as numpy arrays: ``normals (n, 3)``, ``areas (n,)``, ``centres (n, 3)``, ..."""
        return {
            "normals": np.array(self.normals),
            "areas": np.array(self.areas),
            "centres": np.array(self.centres),
            "specular": np.array(self.specular),
            "diffuse": np.array(self.diffuse),
        }

    def projected_area(self, d_B) -> float:
        """Area seen from direction ``d_B`` (unit, body frame): ``sum_k A_k max(n_k . d, 0)`` [m^2]."""
        d = check_finite("d_B", d_B).reshape(-1)
        if d.shape != (3,) or np.linalg.norm(d) == 0:
            raise ShapeError(f"d_B: expected a non-zero (3,) direction, got {d}")
        d = d / np.linalg.norm(d)
        a = self.arrays()
        return float(np.sum(a["areas"] * np.maximum(a["normals"] @ d, 0.0)))


def goce_like_panels(
    length: float = 5.3,
    width: float = 1.0,
    wing_span: float = 1.0,
    wing_chord: float = 1.5,
    fin_span: float = 0.5,
    fin_chord: float = 1.0,
    com_B=(0.0, 0.0, 0.0),
    specular: float = 0.1,
    diffuse: float = 0.2,
) -> PanelModel:
    """GOCE-like panel model: octagonal prism along x, its end faces, two rear wings and two rear fins.

    Parameters
    ----------
    length : float
        Body length along x [m] (GOCE: 5.3 m, ESA fact sheet).
    width : float
        Octagon width across flats [m] (GOCE: ~1 m). The front face is ``2 (1 + sqrt 2) s^2`` with the
        side ``s = width tan(22.5 deg)``: 0.83 m^2 for 1 m (ESA quotes 0.8-1.1 m^2 cross-section).
    wing_span, wing_chord : float
        Each of the two fixed wings (in the body x-y plane, at the rear, normals +-z) [m] (proposal: GOCE's
        fixed wings and fins are not dimensioned in the public sources at hand).
    fin_span, fin_chord : float
        Each of the two rear fins (in the body x-z plane, normals +-y) [m] (proposal).
    com_B : array_like, shape ``(3,)``
        Centre of mass relative to the geometric centre of the prism, body frame [m].
    specular, diffuse : float
        Reflectivities of every panel (proposal: solar-cell/MLI-like values).

    Returns
    -------
    PanelModel
        18 panels: 8 sides, front (+x) and rear (-x) faces, both faces of the two wings and of the two
        fins, with centres relative to the centre of mass. The prism alone is centrally symmetric, so its
        free-molecular torque vanishes; the rear wings and fins give the weathercock (restoring) torque.

    Notes
    -----
    Body axes: x along track (flight direction), z towards nadir in the nominal LVLH-tracking attitude,
    y completing the triad. Canuto et al. (2018), Sec 4.4 (panel model) and Ch 12 (GOCE-like spacecraft).
    """
    dims = (("length", length), ("width", width), ("wing_span", wing_span), ("wing_chord", wing_chord))
    dims += (("fin_span", fin_span), ("fin_chord", fin_chord))
    for nm, v in dims:
        if not np.isfinite(v) or v <= 0:
            raise InputError(f"{nm}: expected a positive length [m], got {v}")
    com = check_finite("com_B", com_B).reshape(-1)
    if com.shape != (3,):
        raise ShapeError(f"com_B: expected shape (3,), got {com.shape}")
    s = width * math.tan(math.pi / 8)
    normals, areas, centres, names = [], [], [], []
    for k in range(8):
        ang = k * math.pi / 4
        nvec = (0.0, math.cos(ang), math.sin(ang))
        normals.append(nvec)
        areas.append(s * length)
        centres.append((0.0, 0.5 * width * nvec[1], 0.5 * width * nvec[2]))
        names.append(f"side_{k}")
    end = 2 * (1 + math.sqrt(2)) * s * s
    for sign, nm in ((1.0, "front"), (-1.0, "rear")):
        normals.append((sign, 0.0, 0.0))
        areas.append(end)
        centres.append((sign * 0.5 * length, 0.0, 0.0))
        names.append(nm)
    x_w = -0.5 * length + 0.5 * wing_chord
    for side, nm in ((1.0, "wing_pos_y"), (-1.0, "wing_neg_y")):
        y_w = side * (0.5 * width + 0.5 * wing_span)
        for nz, face in ((1.0, "zpos"), (-1.0, "zneg")):
            normals.append((0.0, 0.0, nz))
            areas.append(wing_span * wing_chord)
            centres.append((x_w, y_w, 0.0))
            names.append(f"{nm}_{face}")
    x_f = -0.5 * length + 0.5 * fin_chord
    for side, nm in ((1.0, "fin_pos_z"), (-1.0, "fin_neg_z")):
        z_f = side * (0.5 * width + 0.5 * fin_span)
        for ny, face in ((1.0, "ypos"), (-1.0, "yneg")):
            normals.append((0.0, ny, 0.0))
            areas.append(fin_span * fin_chord)
            centres.append((x_f, 0.0, z_f))
            names.append(f"{nm}_{face}")
    C = np.array(centres) - com
    return PanelModel.build(normals, areas, C, specular=specular, diffuse=diffuse, names=names)


__all__ = ["PanelModel", "goce_like_panels", "NORMAL_TOL"]
