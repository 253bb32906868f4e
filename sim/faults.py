"""Sensor faults for robustness tests: bursts of non-finite or wild samples on chosen channels.

:func:`with_bursts` returns a copy of a :class:`~emcraft.sim.closed_loop.Sensor` whose output channels
read a given value (NaN, Inf, an outlier) during given time windows, so that the closed loop shows what
the flight software does with bad samples (it must validate them onboard, coast and recover:
:mod:`emcraft.symbolic.validation`). The engine accepts non-finite *measurements*; it still stops with
:class:`~emcraft.symbolic.errors.NonFiniteError` when the truth, the controller state or the commands go
non-finite. Canuto et al. (2018), Sec 12.3 (failure detection and isolation among the control modes).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from ..symbolic.errors import InputError
from ..symbolic.model import Model
from .closed_loop import Sensor


def with_bursts(sensor: Sensor, bursts: Mapping[str, Sequence[tuple[float, float, float]]]) -> Sensor:
    """The sensor with ``value`` on a channel during each window ``[t0, t1)`` [s].

    Parameters
    ----------
    sensor : Sensor
    bursts : mapping of str to sequence of (float, float, float)
        ``{output_channel: [(t0, t1, value), ...]}``; ``value`` may be NaN or +-Inf.

    Returns
    -------
    Sensor
        Same period, noise, wiring, initial state and age channel.
    """
    m = sensor.model
    unknown = sorted(set(bursts) - set(m.outputs))
    if unknown:
        raise InputError(f"bursts: {unknown} are not outputs of sensor {m.name}; it has {list(m.outputs)}")
    s = m.symbolic()
    t, y = s["t"], s["y"]
    ys = [y[k] for k in range(m.ny)]
    for ch, wins in bursts.items():
        k = m.outputs.index(ch)
        for t0, t1, v in wins:
            if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
                raise InputError(f"bursts[{ch!r}]: expected windows t0 < t1 [s], got ({t0}, {t1})")
            ys[k] = ca.if_else(ca.logic_and(t >= t0, t < t1), float(v), ys[k])
    model = Model.build(
        m.name,
        t=t,
        x=s["x"],
        u=s["u"],
        w=s["w"],
        p=s["p"],
        rhs=s["rhs"],
        y=ca.vertcat(*ys),
        outputs=list(m.outputs),
        defaults=dict(zip(m.params, m.defaults)),
        kind=m.kind,
        T=m.T,
        units=dict(m.units),
    )
    return Sensor(model, sensor.period, sensor.noise, dict(sensor.wiring), sensor.x0, sensor.age_channel)


def bursts_on(sensors: Sequence[Sensor], bursts: Mapping[str, Sequence[tuple[float, float, float]]]) -> list[Sensor]:
    """:func:`with_bursts` over a sensor suite: each channel is found in the sensor that outputs it.

    Parameters
    ----------
    sensors : sequence of Sensor
    bursts : mapping of str to sequence of (float, float, float)
        ``{channel: [(t0, t1, value), ...]}`` over all the sensors' outputs.

    Returns
    -------
    list of Sensor
        The suite with the affected sensors replaced.
    """
    owner = {ch: k for k, s in enumerate(sensors) for ch in s.model.outputs}
    unknown = sorted(set(bursts) - set(owner))
    if unknown:
        raise InputError(f"bursts: no sensor outputs {unknown}; the suite outputs {sorted(owner)}")
    out = list(sensors)
    for k in sorted({owner[ch] for ch in bursts}):
        out[k] = with_bursts(sensors[k], {ch: w for ch, w in bursts.items() if owner[ch] == k})
    return out


__all__ = ["with_bursts", "bursts_on"]
