"""The one door to SciPy's ``Rotation`` (docs/DESIGN.md: only this module may call it).

SciPy's ``Rotation`` is **active** and scalar-last by default. Here it is always called with
``scalar_first=True``, and the frame relation is explicit: the emcraft attitude ``q_BN`` (passive,
``dcm_BN`` maps N components to B components) is the SciPy rotation whose matrix is ``dcm_BN.T``: the
active rotation that carries the N axes onto the B axes, ``R.apply(v) = dcm_BN.T @ v``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .arrays import as_batch


def to_scipy(q_BN) -> Rotation:
    """SciPy ``Rotation`` of the attitude ``q_BN`` (shape ``(4,)`` or ``(n, 4)``, scalar first).

    ``to_scipy(q_BN).as_matrix() == dcm_from_quat(q_BN).T``: the same four numbers, read by SciPy as an
    active rotation. Reference: SciPy docs, ``Rotation.from_quat``; Canuto et al. (2018), Sec 2.6.
    """
    b, batched = as_batch("q_BN", q_BN, (4,))
    r = Rotation.from_quat(b, scalar_first=True)
    return r if batched else r[0]


def from_scipy(rot: Rotation) -> np.ndarray:
    """``q_BN`` (scalar first, ``q0 >= 0``) of a SciPy ``Rotation`` as mapped by :func:`to_scipy`.

    Returns shape ``(4,)`` for a single rotation, ``(n, 4)`` for a stack.
    """
    return rot.as_quat(scalar_first=True, canonical=True)


def align_vectors_q(v_B, v_N, weights=None) -> np.ndarray:
    """Wahba solution by SciPy ``Rotation.align_vectors``: the ``q_BN`` that best maps ``v_N`` onto ``v_B``.

    Parameters
    ----------
    v_B, v_N : array_like
        Shape ``(m, 3)``: the same directions in body and reference components.
    weights : array_like, optional
        Shape ``(m,)``.

    Returns
    -------
    q_BN : shape ``(4,)`` (scalar first, ``q0 >= 0``). The SciPy baseline of the Ch 10 benchmarks.

    Notes
    -----
    ``align_vectors(a, b)`` returns the active ``R`` with ``a ~ R b``; here ``R = dcm_BN``, whose SciPy
    image under :func:`to_scipy` is ``R.inv()``.
    """
    rot, _ = Rotation.align_vectors(np.asarray(v_B, float), np.asarray(v_N, float), weights=weights)
    return from_scipy(rot.inv())


__all__ = ["to_scipy", "from_scipy", "align_vectors_q"]
