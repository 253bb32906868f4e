"""Onboard measurement validation: per-channel finite and range checks feeding the predictors' gates.

Flight code must never propagate a bad sample. A :class:`MeasurementValidator` checks every sample of
each measurement (a group of channels read together: a quaternion, a unit vector, a field vector) before
the onboard step uses it:

- every channel must be finite and inside ``[lower, upper]`` (NaN and Inf fail every comparison with
  the finite bounds used here, so the test needs no ``isnan`` in the generated C);
- optionally the group's Euclidean norm must be inside ``norm_range`` (a quaternion near unit norm, a
  field magnitude of the orbit's range);
- optionally a validity flag channel given by the sensor itself (``st_valid``) must be finite and set.

A sample that fails is treated as a **dropout**: its ``valid`` flag is 0, the group is replaced by a
fallback (the last valid sample held in the validator's state, or an expression the caller gives: the
predictor's own prediction, so that the model error is zero and the predictor coasts), and the count of
rejected samples of that measurement goes up by one (a controller state, logged as a diagnostic). The
``valid`` flag is meant to be the correction gate of the state predictor (the embedded model runs open
loop while the measurement is missing: Canuto et al. (2018), Sec 14.3; the failure-detection and mode
logic of a control subsystem: Sec 12.3 and 12.4); when valid samples return the predictor corrects again
by itself. Every selection is an ``if_else``: the rejected value never reaches
the outputs, not even multiplied by zero.

Example::

    v = MeasurementValidator([
        Check("star_tracker", ("q_0", "q_1", "q_2", "q_3"), -1.0, 1.0, norm_range=(0.9, 1.1), flag="st_valid"),
        Check("magnetometer", ("B_x", "B_y", "B_z"), -1e-4, 1e-4, unit="T", norm_range=(1e-6, 1e-4), hold=True),
    ], measurements=ctrl_measurement_names)
    zv = symbols(v.states)                 # counters (and held samples), initial value v.z0
    r = v.step(y_meas, zv, fallback={"star_tracker": q_predicted})
    r.y, r.valid["star_tracker"], r.z_next, r.counters   # cleaned column, gate, next state, diagnostics

:func:`validated` puts such a validator in front of any :class:`~emcraft.symbolic.controller.Controller`
(measurements and references alike): the controller sees only cleaned samples, and a check with a
``flag`` channel drives the controller's own dropout flag (a star tracker's ``st_valid``, a Sun sensor's
visibility), so the predictors coast exactly as in a sensor-declared dropout.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import InputError, ModelError

_BIG = float(np.finfo(float).max)


def _bounds(name: str, value, n: int, default: float) -> tuple[float, ...]:
    v = np.broadcast_to(np.asarray(default if value is None else value, dtype=float), (n,))
    if np.any(np.isnan(v)):
        raise ModelError(f"{name}: expected numbers (or +-inf for no bound), got {value}")
    return tuple(float(np.clip(x, -_BIG, _BIG)) for x in v)


@dataclass(frozen=True)
class Check:
    """Validity test of one measurement (a group of channels read together).

    Attributes
    ----------
    name : str
        Measurement name (``"star_tracker"``): the flag is ``valid[name]``, the counter ``n_rejected_<name>``.
    channels : tuple of str
        Measurement channels of the group (names of the controller's ``y_meas``).
    lower, upper : float or tuple of float
        Admissible range per channel (scalar: all channels), in ``unit``; infinite means finite only.
    unit : str
        Unit of the channels and of ``norm_range``.
    norm_range : (float, float), optional
        Admissible Euclidean norm of the group.
    flag : str, optional
        A validity channel from the sensor (1 valid, 0 not); the sample is valid only if it is finite and
        ``> 0.5``. In the cleaned column it is replaced by the check's ``valid`` flag (0 or 1, never NaN);
        a flag shared by several checks (a Sun and an Earth head of one sensor) is 1 when all of them pass.
    hold : bool
        Fallback without a caller expression: the last valid sample (held in the validator's state,
        initial value ``initial``) instead of ``initial`` itself.
    initial : float or tuple of float
        Initial held value per channel (and the fallback when ``hold`` is False and none is given).
    """

    name: str
    channels: tuple[str, ...]
    lower: float | tuple[float, ...] = -np.inf
    upper: float | tuple[float, ...] = np.inf
    unit: str = "-"
    norm_range: tuple[float, float] | None = None
    flag: str | None = None
    hold: bool = False
    initial: float | tuple[float, ...] = 0.0

    def __post_init__(self):
        object.__setattr__(self, "channels", tuple(self.channels))
        if not self.name.isidentifier():
            raise ModelError(f"Check.name: expected an identifier, got {self.name!r}")
        if not self.channels:
            raise ModelError(f"Check {self.name}: channels: expected at least one channel")
        n = len(self.channels)
        lo = _bounds(f"Check {self.name}: lower", self.lower, n, -np.inf)
        hi = _bounds(f"Check {self.name}: upper", self.upper, n, np.inf)
        if any(a >= b for a, b in zip(lo, hi)):
            raise ModelError(f"Check {self.name}: expected lower < upper per channel, got {lo} and {hi}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        init = np.broadcast_to(np.asarray(self.initial, dtype=float), (n,))
        if not np.all(np.isfinite(init)):
            raise ModelError(f"Check {self.name}: initial: expected finite values, got {self.initial}")
        object.__setattr__(self, "initial", tuple(float(x) for x in init))
        if self.norm_range is not None:
            a, b = (float(x) for x in self.norm_range)
            if not (np.isfinite(a) and np.isfinite(b) and 0 <= a < b):
                raise ModelError(
                    f"Check {self.name}: norm_range: expected 0 <= low < high, finite, got {self.norm_range}"
                )
            object.__setattr__(self, "norm_range", (a, b))


@dataclass(frozen=True)
class Validated:
    """Result of :meth:`MeasurementValidator.step` (CasADi expressions).

    Attributes
    ----------
    y : casadi.SX
        The measurement column, rejected groups replaced by their fallback and flag channels by the
        ``valid`` flag, shape ``(ny,)``; channels no check names pass unchanged.
    valid : dict of str to casadi.SX
        Per measurement: 1 if the sample passed, else 0 (the predictor's correction gate).
    z_next : casadi.SX
        Next validator state (counters, then held samples), shape ``(len(states),)``.
    counters : casadi.SX
        Rejected-sample counts after this sample, one per check (diagnostics).
    """

    y: ca.SX
    valid: dict
    z_next: ca.SX
    counters: ca.SX


class MeasurementValidator:
    """Per-measurement finite/range/norm checks with dropout fallbacks and rejection counters.

    Parameters
    ----------
    checks : sequence of Check
    measurements : sequence of str
        The controller's measurement names, in ``y_meas`` order.

    Raises
    ------
    ModelError
        Unknown channels, a channel in two checks, repeated check names.
    """

    def __init__(self, checks: Sequence[Check], measurements: Sequence[str]):
        self.checks = tuple(checks)
        self.measurements = tuple(measurements)
        names = [c.name for c in self.checks]
        if len(set(names)) != len(names):
            raise ModelError(f"checks: repeated names in {names}")
        seen: dict[str, str] = {}
        for c in self.checks:
            for ch in (*c.channels, *((c.flag,) if c.flag else ())):
                if ch not in self.measurements:
                    raise ModelError(
                        f"Check {c.name}: unknown measurement {ch!r}; the controller measures {self.measurements}"
                    )
            for ch in c.channels:
                if ch in seen:
                    raise ModelError(f"Check {c.name}: channel {ch!r} is already checked by {seen[ch]}")
                seen[ch] = c.name
        for c in self.checks:
            if c.flag is not None and c.flag in seen:
                raise ModelError(f"Check {c.name}: flag {c.flag!r} is a checked channel of {seen[c.flag]}")

    @property
    def counter_names(self) -> tuple[str, ...]:
        """``n_rejected_<check>`` per check (state and diagnostic names)."""
        return tuple(f"n_rejected_{c.name}" for c in self.checks)

    @property
    def states(self) -> tuple[str, ...]:
        """Validator state names: the counters, then ``<channel>_held`` of the checks with ``hold``."""
        held = tuple(f"{ch}_held" for c in self.checks if c.hold for ch in c.channels)
        return self.counter_names + held

    @property
    def z0(self) -> np.ndarray:
        """Initial validator state: zero counts, the checks' initial held values."""
        held = [v for c in self.checks if c.hold for v in c.initial]
        return np.r_[np.zeros(len(self.checks)), held]

    def passed(self, check: Check, y_meas) -> ca.SX:
        """The ``valid`` flag (1/0) of one check on the raw measurement column."""
        ok = ca.SX(1)
        g = ca.vertcat(*[y_meas[self.measurements.index(ch)] for ch in check.channels])
        for k in range(len(check.channels)):
            ok = ca.logic_and(ok, ca.logic_and(g[k] >= check.lower[k], g[k] <= check.upper[k]))
        if check.norm_range is not None:
            nrm2 = ca.sumsqr(g)
            a, b = check.norm_range
            ok = ca.logic_and(ok, ca.logic_and(nrm2 >= a * a, nrm2 <= b * b))
        if check.flag is not None:
            fl = y_meas[self.measurements.index(check.flag)]
            ok = ca.logic_and(ok, ca.logic_and(fl > 0.5, fl <= _BIG))  # set and finite (+Inf is no flag)
        return ca.if_else(ok, 1.0, 0.0)

    def step(self, y_meas, z, fallback: Mapping[str, object] | None = None) -> Validated:
        """Validate one sample.

        Parameters
        ----------
        y_meas : casadi.SX
            Raw measurement column, shape ``(ny,)`` in :attr:`measurements` order.
        z : casadi.SX
            Validator state, shape ``(len(states),)`` (symbols named :attr:`states`).
        fallback : mapping of str to casadi.SX, optional
            Per check name, the value used for a rejected sample (shape ``(len(channels),)``), e.g. the
            predictor's prediction (coasting). Default: the held last valid sample with ``hold``, else
            the check's ``initial``.

        Returns
        -------
        Validated
        """
        fallback = dict(fallback or {})
        unknown = set(fallback) - {c.name for c in self.checks}
        if unknown:
            raise InputError(f"fallback: unknown checks {sorted(unknown)}; checks are {[c.name for c in self.checks]}")
        if y_meas.numel() != len(self.measurements):
            raise InputError(f"y_meas: expected {len(self.measurements)} channels, got {y_meas.numel()}")
        if z.numel() != len(self.states):
            raise InputError(f"z: expected {len(self.states)} validator states {self.states}, got {z.numel()}")
        y = [y_meas[k] for k in range(len(self.measurements))]
        valid, counters, held_next, flagged = {}, [], [], set()
        h = len(self.checks)
        for i, c in enumerate(self.checks):
            ok = self.passed(c, y_meas)
            valid[c.name] = ok
            counters.append(z[i] + ca.if_else(ok > 0.5, 0.0, 1.0))
            idx = [self.measurements.index(ch) for ch in c.channels]
            if c.name in fallback:
                fb = ca.vec(ca.SX(fallback[c.name]))
                if fb.numel() != len(idx):
                    raise InputError(f"fallback[{c.name!r}]: expected {len(idx)} values, got {fb.numel()}")
            elif c.hold:
                fb = z[h : h + len(idx)]
            else:
                fb = ca.DM(c.initial)
            for j, k in enumerate(idx):
                y[k] = ca.if_else(ok > 0.5, y_meas[k], fb[j])
            if c.flag is not None:  # a flag shared by several checks is set when all of them pass
                kf = self.measurements.index(c.flag)
                y[kf] = ok if kf not in flagged else ca.if_else(ca.logic_and(y[kf] > 0.5, ok > 0.5), 1.0, 0.0)
                flagged.add(kf)
            if c.hold:
                held_next += [ca.if_else(ok > 0.5, y_meas[k], z[h + j]) for j, k in enumerate(idx)]
                h += len(idx)
        cnt = ca.vertcat(*counters)
        return Validated(ca.vertcat(*y), valid, ca.vertcat(cnt, *held_next), cnt)


def validated(ctrl, checks: Sequence[Check], name: str | None = None):
    """A controller whose measurements and references are validated before its step sees them.

    Parameters
    ----------
    ctrl : emcraft.symbolic.controller.Controller
    checks : sequence of Check
        On names of ``ctrl.measurements`` or ``ctrl.references``. A check with a ``flag`` channel writes
        its ``valid`` flag there (the controller's own dropout/coasting flag); without one, use ``hold``
        (the last valid sample) or the check's constant ``initial``.
    name : str, optional
        Default ``ctrl.name`` (the C entry point stays ``<name>_step``).

    Returns
    -------
    Controller
        States ``ctrl.states`` then the validator's (counters ``n_rejected_<check>``, held samples),
        same measurements, references and commands, diagnostics ``ctrl.diagnostics`` then
        ``<check>_valid`` and ``n_rejected_<check>`` per check; ``z0`` extended with the validator's.
    """
    from .controller import Controller

    ny = len(ctrl.measurements)
    val = MeasurementValidator(checks, (*ctrl.measurements, *ctrl.references))
    clash = set(val.states) & set(ctrl.states)
    if clash:
        raise ModelError(f"validated: state names {sorted(clash)} of the validator clash with {ctrl.name}'s")
    s = [ca.SX.sym(ctrl.step.name_in(k), ctrl.step.sparsity_in(k)) for k in range(4)]
    t, z, y, r = s
    zv = ca.SX.sym("z_val", len(val.states))
    res = val.step(ca.vertcat(y, r), zv)
    zn, u, o = ctrl.step(t, z, res.y[:ny], res.y[ny:])
    flags = ca.vertcat(*res.valid.values())
    f = ca.Function(
        f"{name or ctrl.name}_step",
        [t, ca.vertcat(z, zv), y, r],
        [ca.vertcat(zn, res.z_next), u, ca.vertcat(o, flags, res.counters)],
        ["t", "z", "y_meas", "ref"],
        ["z_next", "u", "out"],
    )
    return Controller(
        name=name or ctrl.name,
        step=f,
        T=ctrl.T,
        z0=np.r_[ctrl.z0, val.z0],
        states=(*ctrl.states, *val.states),
        measurements=ctrl.measurements,
        references=ctrl.references,
        commands=ctrl.commands,
        diagnostics=(*ctrl.diagnostics, *(f"{c.name}_valid" for c in val.checks), *val.counter_names),
        delay_steps=ctrl.delay_steps,
    )


__all__ = ["Check", "MeasurementValidator", "Validated", "validated"]
