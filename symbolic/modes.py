"""Mode logic of an onboard controller: modes, entry conditions, logic variables (Canuto et al. 2018, Ch 12).

The GOCE-like mission runs one state predictor through several modes by switching its inputs and gains
with **logic variables** (one flag per mode). This module states the modes and their entry conditions
once and exports them two ways:

- numerically, :meth:`ModeManager.request` accepts or refuses a mode request on telemetry and says why
  (a refusal names every violated condition with its value and threshold);
- symbolically, :meth:`ModeManager.next_mode` is a CasADi expression (``if_else`` only, no branches in
  C) that the controller step carries in its state, so the mode logic goes into the generated C with the
  rest of the onboard step; :func:`mode_flags` and :func:`select` turn the mode index into logic
  variables and switch signals or gains by conditional selection (``if_else``, never
  ``flag x option`` sums: a non-finite value in an inactive mode's branch never reaches the output).

A request is granted when the requested mode is a permitted successor of the current mode and every
entry condition of the requested mode holds; otherwise the current mode is kept (and, onboard, the
refusal is visible in the diagnostics). Automatic transitions (``auto=True``) fire without a request as
soon as their conditions hold.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .errors import InputError, ModelError

_OPS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}
_CA_OPS = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


@dataclass(frozen=True)
class Condition:
    """``telemetry[signal] op threshold``.

    Attributes
    ----------
    signal : str
        Telemetry name (e.g. ``"rate_norm"`` [rad/s], ``"st_valid"`` [-]).
    op : {"<", "<=", ">", ">="}
    threshold : float
    unit : str
    """

    signal: str
    op: str
    threshold: float
    unit: str = "-"

    def __post_init__(self):
        if self.op not in _OPS:
            raise ModelError(f"op: expected one of {sorted(_OPS)}, got {self.op!r}")
        if not np.isfinite(self.threshold):
            raise ModelError(f"threshold of {self.signal}: expected a finite number, got {self.threshold}")

    def holds(self, value: float) -> bool:
        """Whether the condition holds for a numeric value."""
        return bool(_OPS[self.op](value, self.threshold))

    def __str__(self) -> str:
        return f"{self.signal} {self.op} {self.threshold:g} {self.unit}"


@dataclass(frozen=True)
class Mode:
    """One mode: a name, the modes it may be entered from, its entry conditions.

    Attributes
    ----------
    name : str
    entry : tuple of Condition
        All must hold to enter the mode.
    predecessors : tuple of str
        Modes from which it may be requested (empty: from any mode).
    auto : bool
        Enter automatically from a predecessor when the conditions hold.
    """

    name: str
    entry: tuple[Condition, ...] = ()
    predecessors: tuple[str, ...] = ()
    auto: bool = False


@dataclass(frozen=True)
class Decision:
    """Outcome of a mode request: the mode kept or entered, and the reasons of a refusal."""

    accepted: bool
    mode: str
    reasons: tuple[str, ...] = field(default_factory=tuple)


class ModeManager:
    """Modes and their transitions, evaluated numerically or as CasADi expressions.

    Parameters
    ----------
    modes : sequence of Mode
        In index order (index 0 is the safe/initial mode).
    telemetry : sequence of str
        Names of the telemetry signals the conditions use, in the order of the symbolic vector.

    Raises
    ------
    ModelError
        Duplicate mode names, unknown predecessors, conditions on unknown telemetry.
    """

    def __init__(self, modes: Sequence[Mode], telemetry: Sequence[str]):
        self.modes = tuple(modes)
        self.names = tuple(m.name for m in self.modes)
        self.telemetry = tuple(telemetry)
        if len(set(self.names)) != len(self.names):
            raise ModelError(f"modes: repeated names in {self.names}")
        for m in self.modes:
            for p in m.predecessors:
                if p not in self.names:
                    raise ModelError(f"mode {m.name}: unknown predecessor {p!r}; modes are {self.names}")
            for c in m.entry:
                if c.signal not in self.telemetry:
                    raise ModelError(
                        f"mode {m.name}: condition on unknown telemetry {c.signal!r}; telemetry is {self.telemetry}"
                    )

    def index(self, name: str) -> int:
        """Index of a mode by name; unknown names raise :class:`InputError`."""
        if name not in self.names:
            raise InputError(f"mode: unknown mode {name!r}; modes are {self.names}")
        return self.names.index(name)

    def request(self, current: str, requested: str, telemetry: Mapping[str, float]) -> Decision:
        """Decide a mode request on numeric telemetry.

        Parameters
        ----------
        current, requested : str
            Mode names.
        telemetry : mapping of str to float
            Values of the telemetry signals (units as in the conditions).

        Returns
        -------
        Decision
            Accepted with the new mode, or refused with the current mode and every violated reason.
        """
        self.index(current)
        m = self.modes[self.index(requested)]
        reasons = []
        if requested == current:
            return Decision(True, current)
        if m.predecessors and current not in m.predecessors:
            reasons.append(f"{requested} can be entered only from {', '.join(m.predecessors)} (now {current})")
        for c in m.entry:
            if c.signal not in telemetry:
                raise InputError(f"telemetry: missing {c.signal!r} needed by the entry conditions of {requested}")
            v = float(telemetry[c.signal])
            if not np.isfinite(v):
                reasons.append(f"{c.signal} is not finite ({v})")
            elif not c.holds(v):
                reasons.append(f"entry condition {c} violated: {c.signal} = {v:.6g} {c.unit}")
        if reasons:
            return Decision(False, current, tuple(reasons))
        return Decision(True, requested)

    def step(self, current: str, telemetry: Mapping[str, float], requested: str | None = None) -> Decision:
        """One sample of the logic: a granted request wins; otherwise the first automatic transition
        (lowest index) whose conditions hold. ``accepted`` is False when a request was refused (its
        reasons are kept), whatever the automatic logic then did."""
        refusal: Decision | None = None
        if requested is not None:
            d = self.request(current, requested, telemetry)
            if d.accepted:
                return d
            refusal = d
        reasons = refusal.reasons if refusal else ()
        for m in self.modes:
            if m.auto and m.name != current and (not m.predecessors or current in m.predecessors):
                if self.request(current, m.name, telemetry).accepted:
                    return Decision(refusal is None, m.name, reasons)
        return Decision(refusal is None, current, reasons)

    def next_mode(self, mode, telemetry, request):
        """The mode index after one sample, as a CasADi expression (``if_else`` only).

        Parameters
        ----------
        mode : casadi.SX
            Current mode index (a float holding an integer).
        telemetry : casadi.SX
            Column of the telemetry signals in :attr:`telemetry` order.
        request : casadi.SX
            Requested mode index, or ``-1`` for none (automatic transitions only).

        Returns
        -------
        casadi.SX
            Next mode index. Same rules as :meth:`step`.
        """

        def allowed(k: int):
            m = self.modes[k]
            ok = ca.SX(1)
            if m.predecessors:
                pred = ca.SX(0)
                for p in m.predecessors:
                    pred = ca.logic_or(pred, mode == self.index(p))
                ok = ca.logic_and(ok, pred)
            for c in m.entry:
                ok = ca.logic_and(ok, _CA_OPS[c.op](telemetry[self.telemetry.index(c.signal)], c.threshold))
            return ok

        nxt = mode
        # automatic transitions, lowest index first (evaluate in reverse so the first one wins)
        for k in reversed(range(len(self.modes))):
            if self.modes[k].auto:
                nxt = ca.if_else(ca.logic_and(mode != k, allowed(k)), k, nxt)
        # an explicit request overrides automatic transitions when granted
        for k in range(len(self.modes)):
            nxt = ca.if_else(ca.logic_and(request == k, allowed(k)), k, nxt)
        return nxt


def mode_flags(mode, n_modes: int):
    """Logic variables: ``flags[k] = 1`` if ``mode == k`` else 0 (CasADi column or numpy vector)."""
    if isinstance(mode, ca.SX | ca.MX):
        return ca.vertcat(*[ca.if_else(mode == k, 1, 0) for k in range(n_modes)])
    return (np.arange(n_modes) == int(round(float(mode)))).astype(float)


def select(flags, options: Sequence):
    """The option of the active mode, by conditional selection: switch a signal or a gain matrix.

    Inactive options never reach the result: the CasADi expression is a chain of ``if_else`` (C
    ``c ? a : b``), so a NaN or Inf in the option of an inactive mode does not propagate (a sum
    ``sum_k flags[k] options[k]`` would give ``0 * NaN = NaN``). With no flag set the result is zero.

    Parameters
    ----------
    flags : casadi.SX or numpy.ndarray
        Logic variables from :func:`mode_flags`, shape ``(n_modes,)`` (a flag is set when ``> 0.5``).
    options : sequence
        One value per mode (scalars, vectors, matrices of one shape; CasADi or numeric).

    Returns
    -------
    casadi.SX or numpy.ndarray
        The option whose flag is set, of the options' shape.
    """
    n = flags.numel() if hasattr(flags, "numel") else len(flags)
    if len(options) != n:
        raise InputError(f"options: expected one option per mode ({n} flags, {len(options)} options given)")
    if isinstance(flags, ca.SX | ca.MX) or any(isinstance(o, ca.SX | ca.MX) for o in options):
        opts = [o if isinstance(o, ca.SX | ca.MX) else ca.DM(np.asarray(o, dtype=float)) for o in options]
        shape = opts[0].shape
        if any(o.shape != shape for o in opts):
            raise InputError(f"options: expected one shape for all modes, got {[o.shape for o in opts]}")
        out = ca.SX.zeros(*shape) if not any(isinstance(o, ca.MX) for o in opts) else ca.MX.zeros(*shape)
        for k in reversed(range(n)):
            out = ca.if_else(flags[k] > 0.5, opts[k], out)
        return out
    on = [k for k in range(n) if float(flags[k]) > 0.5]
    if not on:
        return np.zeros_like(np.asarray(options[0], dtype=float))
    return np.asarray(options[on[0]], dtype=float)


__all__ = ["Condition", "Mode", "Decision", "ModeManager", "mode_flags", "select"]
