"""The onboard controller value: where ``design`` (which builds it) and ``sim`` (which runs it) meet.

A :class:`Controller` is a discrete step ``(t, z, y_meas, ref) -> (z_next, u, out)`` at period ``T``:

- ``z``: the controller's own state (embedded model / state predictor, noise estimator, reference
  generator, mode logic, previous command...), initial value ``z0``;
- ``y_meas``: the measurements available at ``t_i`` (named, e.g. ``q_meas_0..3``);
- ``ref``: external references or commands (may be empty);
- ``u``: the digital command; the simulator applies the command computed at ``t_i`` with a delay of
  ``delay_steps`` samples (default 1: the one-step computational delay of the book), holding it
  constant over one period (zero-order hold);
- ``out``: diagnostics worth logging (predicted outputs ``y_hat``, model error ``e_m``, disturbance
  estimates ``d_hat``, ...).

Reference: Canuto et al. (2018), Sec 14.1 (the EMC control unit: embedded model, noise estimator,
control law, reference generator).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .arrays import check_finite
from .errors import ModelError


@dataclass(frozen=True, eq=False)
class ControllerFields:
    """The one declaration of a controller's fields, shared by :class:`Controller` (a CasADi step) and
    :class:`emcraft.sim.closed_loop.PythonController` (a Python callable).

    Attributes
    ----------
    name : str
    step : casadi.Function or callable
        ``(t, z, y_meas, ref) -> (z_next, u, out)``.
    T : float
        Period [s].
    z0 : numpy.ndarray
        Initial controller state, shape ``(nz,)``.
    states, measurements, references, commands, diagnostics : tuple of str
        One name per scalar of ``z``, ``y_meas``, ``ref``, ``u``, ``out``.
    delay_steps : int
        Samples between computing ``u`` and applying it (1 = the book's computational delay).
    """

    name: str
    step: Any
    T: float
    z0: np.ndarray
    states: tuple[str, ...]
    measurements: tuple[str, ...]
    references: tuple[str, ...]
    commands: tuple[str, ...]
    diagnostics: tuple[str, ...] = ()
    delay_steps: int = 1

    def __post_init__(self):
        if not np.isfinite(self.T) or self.T <= 0:
            raise ModelError(f"T: a controller needs a sampling period > 0 [s], got {self.T}")
        if int(self.delay_steps) != self.delay_steps or self.delay_steps < 0:
            raise ModelError(f"delay_steps: expected an integer >= 0, got {self.delay_steps}")
        z0 = check_finite("z0", self.z0).reshape(-1)
        if z0.size != len(self.states):
            raise ModelError(f"z0: {z0.size} values for {len(self.states)} controller states")
        object.__setattr__(self, "z0", z0)
        for a in ("states", "measurements", "references", "commands", "diagnostics"):
            object.__setattr__(self, a, tuple(getattr(self, a)))


@dataclass(frozen=True, eq=False)
class Controller(ControllerFields):
    """A discrete controller step with named signals.

    Attributes
    ----------
    name : str
    step : casadi.Function
        ``(t, z, y_meas, ref) -> (z_next, u, out)``; input and output names of the Function are
        ``t, z, y_meas, ref`` and ``z_next, u, out``.
    T : float
        Period [s].
    z0 : numpy.ndarray
        Initial controller state, shape ``(nz,)``.
    states, measurements, references, commands, diagnostics : tuple of str
        One name per scalar of ``z``, ``y_meas``, ``ref``, ``u``, ``out``.
    delay_steps : int
        Samples between computing ``u`` and applying it (1 = the book's computational delay).
    """

    step: ca.Function

    def __post_init__(self):
        super().__post_init__()
        f = self.step
        if f.n_in() != 4 or f.n_out() != 3:
            raise ModelError(f"step: expected (t, z, y_meas, ref) -> (z_next, u, out), got {f}")
        sizes_in = (1, len(self.states), len(self.measurements), len(self.references))
        for k, (nm, n) in enumerate(zip(("t", "z", "y_meas", "ref"), sizes_in)):
            if f.numel_in(k) != n:
                raise ModelError(f"step: input {nm} has {f.numel_in(k)} elements, the names give {n}")
        sizes_out = (len(self.states), len(self.commands), len(self.diagnostics))
        for k, (nm, n) in enumerate(zip(("z_next", "u", "out"), sizes_out)):
            if f.numel_out(k) != n:
                raise ModelError(f"step: output {nm} has {f.numel_out(k)} elements, the names give {n}")

    @classmethod
    def build(
        cls,
        name: str,
        *,
        t: ca.SX,
        z: ca.SX | None = None,
        y_meas: ca.SX,
        ref: ca.SX | None,
        z_next: ca.SX | None = None,
        u: ca.SX,
        out: ca.SX | None = None,
        T: float,
        z0: Sequence[float] | np.ndarray | None = None,
        commands: Sequence[str],
        diagnostics: Sequence[str] = (),
        delay_steps: int = 1,
    ) -> Controller:
        """Build from CasADi symbols (``z``, ``y_meas``, ``ref`` made with ``symbols``) and expressions.

        Parameters
        ----------
        t, z, y_meas, ref : casadi.SX
            Scalar time and columns of named symbols (``ref`` may be None; ``z`` None or omitted for a
            stateless controller, e.g. a static feedback law).
        z_next, u, out : casadi.SX
            Expressions of the next state (None or omitted when stateless), the command and the
            diagnostics.
        T : float
            Period [s].
        z0 : array_like, optional
            Initial state, shape ``(nz,)``; default zeros.
        commands, diagnostics : sequence of str
            Names of the scalars of ``u`` and ``out``.
        delay_steps : int
        """
        from .model import names_of

        ref = ca.SX(0, 1) if ref is None else ref
        out = ca.SX(0, 1) if out is None else out
        z = ca.SX(0, 1) if z is None else z
        if z_next is None:
            if z.numel():
                raise ModelError(f"z_next: controller {name} has states {names_of(z)}; give their update z_next")
            z_next = ca.SX(0, 1)
        z0 = np.zeros(z.numel()) if z0 is None else z0
        f = ca.Function(
            f"{name}_step",
            [t, z, y_meas, ref],
            [ca.vec(z_next), ca.vec(u), ca.vec(out)],
            ["t", "z", "y_meas", "ref"],
            ["z_next", "u", "out"],
        )
        return cls(
            name=name,
            step=f,
            T=float(T),
            z0=np.asarray(z0, dtype=float),
            states=names_of(z),
            measurements=names_of(y_meas),
            references=names_of(ref),
            commands=tuple(commands),
            diagnostics=tuple(diagnostics),
            delay_steps=int(delay_steps),
        )


# ------------------------------------------------------------------------------------------- the algebra
_GROUPS = ("states", "measurements", "references", "commands", "diagnostics")


def _check_unique(what: str, names: Sequence[str]) -> None:
    seen: set[str] = set()
    dup = [n for n in names if n in seen or seen.add(n)]
    if dup:
        raise ModelError(f"{what}: the names {sorted(set(dup))} appear twice; rename one side first (rename(...))")


def _common_period(ctrls: Sequence[Controller], what: str) -> tuple[float, int]:
    if not ctrls:
        raise ModelError(f"{what}: expected at least one Controller")
    for c in ctrls:
        if not isinstance(c, Controller):
            raise ModelError(f"{what}: expected emcraft Controllers (CasADi steps), got {type(c).__name__}")
    T, d = ctrls[0].T, ctrls[0].delay_steps
    for c in ctrls[1:]:
        if abs(c.T - T) > 1e-12 * T:
            raise ModelError(f"{what}: {c.name} runs at T = {c.T} s, {ctrls[0].name} at {T} s; resample one of them")
        if c.delay_steps != d:
            raise ModelError(f"{what}: {c.name} has delay_steps {c.delay_steps}, {ctrls[0].name} {d}")
    return T, d


def _inputs(names: Sequence[str], table: dict) -> ca.SX:
    """Column of the symbols of ``names`` from ``table`` (created on first use: shared inputs are one symbol)."""
    from .model import symbols

    for n in names:
        if n not in table:
            table[n] = symbols([n])
    return ca.vertcat(*[table[n] for n in names]) if names else ca.SX(0, 1)


def rename(
    ctrl: Controller,
    mapping: Mapping[str, str] | None = None,
    *,
    prefix: str = "",
    suffix: str = "",
    name: str | None = None,
) -> Controller:
    """The same step with renamed signals: ``mapping[n]`` where given, else ``prefix + n + suffix``.

    Parameters
    ----------
    ctrl : Controller
    mapping : mapping of str to str, optional
        Old -> new names, over every group (states, measurements, references, commands, diagnostics).
    prefix, suffix : str
        Applied to every name not in ``mapping``.
    name : str, optional
        Name of the result (default ``ctrl.name``).

    Returns
    -------
    Controller
        The same ``step`` Function; the names within each group must stay unique.
    """
    import dataclasses

    mapping = dict(mapping or {})
    known = {n for g in _GROUPS for n in getattr(ctrl, g)}
    unknown = sorted(set(mapping) - known)
    if unknown:
        raise ModelError(f"mapping: {unknown} are not signals of {ctrl.name}; its signals: {sorted(known)}")
    new = {}
    for g in _GROUPS:
        names = tuple(mapping.get(n, f"{prefix}{n}{suffix}") for n in getattr(ctrl, g))
        _check_unique(f"rename {ctrl.name} {g}", names)
        new[g] = names
    return dataclasses.replace(ctrl, name=ctrl.name if name is None else name, **new)


def stack(ctrls: Sequence[Controller], *, name: str, suffixes: Sequence[str] | None = None) -> Controller:
    """Independent controllers side by side in one step (e.g. the three axes of an attitude controller).

    States, commands and diagnostics are concatenated in the order of ``ctrls``; measurements and
    references are the union by name (a name used by two controllers is one shared input). With
    ``suffixes`` (e.g. ``("_x", "_y", "_z")``) every signal of ``ctrls[k]`` is renamed with
    ``suffixes[k]`` first (:func:`rename`).

    Parameters
    ----------
    ctrls : sequence of Controller
        Same period and ``delay_steps``.
    name : str
    suffixes : sequence of str, optional

    Returns
    -------
    Controller
        One step; its linearization is block diagonal in the controllers' states.
    """
    ctrls = list(ctrls)
    T, delay = _common_period(ctrls, "stack")
    if suffixes is not None:
        if len(suffixes) != len(ctrls):
            raise ModelError(f"suffixes: expected one per controller ({len(ctrls)}), got {len(suffixes)}")
        ctrls = [rename(c, suffix=s) for c, s in zip(ctrls, suffixes)]
    from .model import symbols

    for g in ("states", "commands", "diagnostics"):
        _check_unique(f"stack {g}", [n for c in ctrls for n in getattr(c, g)])
    t = ca.SX.sym("t")
    table: dict = {}
    meas = list(dict.fromkeys(n for c in ctrls for n in c.measurements))
    refs = list(dict.fromkeys(n for c in ctrls for n in c.references))
    clash = set(meas) & set(refs)
    if clash:
        raise ModelError(f"stack: {sorted(clash)} is a measurement of one controller and a reference of another")
    y, r = _inputs(meas, table), _inputs(refs, table)
    zs, zn, us, outs = [], [], [], []
    for c in ctrls:
        z = symbols(list(c.states)) if c.states else ca.SX(0, 1)
        z_next, u, out = c.step(t, z, _inputs(c.measurements, table), _inputs(c.references, table))
        zs.append(z)
        zn.append(z_next)
        us.append(u)
        outs.append(out)
    return Controller.build(
        name, t=t, z=ca.vertcat(*zs), y_meas=y, ref=r, z_next=ca.vertcat(*zn), u=ca.vertcat(*us),
        out=ca.vertcat(*outs), T=T, z0=np.concatenate([c.z0 for c in ctrls]) if ctrls else np.zeros(0),
        commands=[n for c in ctrls for n in c.commands], diagnostics=[n for c in ctrls for n in c.diagnostics],
        delay_steps=delay,
    )  # fmt: skip


def series(
    first: Controller, second: Controller, *, name: str, wiring: Mapping[str, str] | None = None
) -> Controller:
    """``first`` feeding ``second`` in the same step (a predictor feeding a law, guidance feeding a controller).

    An input (measurement or reference) of ``second`` is wired to an output (command or diagnostic) of
    ``first`` of the same name, or as ``wiring`` says (``{second input: first output}``). The result's
    inputs are ``first``'s and ``second``'s unwired ones (shared names are one input), its commands are
    ``second``'s, its diagnostics ``first``'s commands and diagnostics then ``second``'s diagnostics.

    Parameters
    ----------
    first, second : Controller
        Same period; the result has ``second.delay_steps``.
    name : str
    wiring : mapping of str to str, optional

    Returns
    -------
    Controller
    """
    T, _ = _common_period([first, second], "series")
    from .model import symbols

    outs1 = list(first.commands) + list(first.diagnostics)
    ins2 = list(second.measurements) + list(second.references)
    if wiring is None:
        wiring = {n: n for n in ins2 if n in outs1}
    else:
        wiring = dict(wiring)
        bad_in = sorted(set(wiring) - set(ins2))
        bad_out = sorted(set(wiring.values()) - set(outs1))
        if bad_in:
            raise ModelError(f"wiring: {bad_in} are not inputs of {second.name}; its inputs: {ins2}")
        if bad_out:
            raise ModelError(f"wiring: {bad_out} are not outputs of {first.name}; its outputs: {outs1}")
    if not wiring:
        raise ModelError(
            f"series: no input of {second.name} ({ins2}) is named like an output of {first.name} ({outs1}); "
            "give wiring={second_input: first_output} or rename(...) one side"
        )
    _check_unique("series states", list(first.states) + list(second.states))
    _check_unique("series diagnostics", outs1 + list(second.diagnostics))
    t = ca.SX.sym("t")
    table: dict = {}
    meas = list(dict.fromkeys(list(first.measurements) + [n for n in second.measurements if n not in wiring]))
    refs = list(dict.fromkeys(list(first.references) + [n for n in second.references if n not in wiring]))
    clash = set(meas) & set(refs)
    if clash:
        raise ModelError(f"series: {sorted(clash)} is a measurement of one controller and a reference of the other")
    y, r = _inputs(meas, table), _inputs(refs, table)
    z1 = symbols(list(first.states)) if first.states else ca.SX(0, 1)
    z2 = symbols(list(second.states)) if second.states else ca.SX(0, 1)
    zn1, u1, o1 = first.step(t, z1, _inputs(first.measurements, table), _inputs(first.references, table))
    sig1 = ca.vertcat(u1, o1)
    fed = {k: sig1[outs1.index(v)] for k, v in wiring.items()}

    def col(names):
        return ca.vertcat(*[fed[n] if n in fed else _inputs([n], table) for n in names]) if names else ca.SX(0, 1)

    zn2, u2, o2 = second.step(t, z2, col(second.measurements), col(second.references))
    return Controller.build(
        name, t=t, z=ca.vertcat(z1, z2), y_meas=y, ref=r, z_next=ca.vertcat(zn1, zn2), u=u2,
        out=ca.vertcat(sig1, o2), T=T, z0=np.r_[first.z0, second.z0], commands=list(second.commands),
        diagnostics=outs1 + list(second.diagnostics), delay_steps=second.delay_steps,
    )  # fmt: skip


def choose(index, options: Sequence):
    """``options[index]`` for a CasADi (or numeric) integer-valued ``index``, by ``if_else`` (no sum).

    Only the chosen option reaches the result: a NaN or Inf in another option never does (a sum
    ``sum_k flag_k option_k`` would give ``0 * NaN = NaN``). An ``index`` outside ``0..n-1`` gives the last
    option. Options are scalars or columns of one shape.

    Parameters
    ----------
    index : casadi.SX or float
    options : sequence
    """
    if not len(options):
        raise ModelError("options: expected at least one option")
    if not isinstance(index, ca.SX | ca.MX):
        k = int(round(float(index)))
        return options[min(max(k, 0), len(options) - 1)] if 0 <= k < len(options) else options[-1]
    out = options[-1]
    for k in reversed(range(len(options) - 1)):
        out = ca.if_else(index == k, options[k], out)
    return out


def switch(
    modes,
    branches: Mapping[str, Controller],
    *,
    name: str,
    selector: str = "mode",
    handover: Mapping[str, Mapping[str, str]] | None = None,
    ramp: float | None = None,
    hold_inactive: bool = True,
    initial_mode: int = 0,
) -> Controller:
    """Mode logic choosing among named controllers, with bumpless transfer.

    Every step reads the mode index from the input ``selector`` (a reference unless a branch already has
    that input), keeps the previous mode when it is not a valid index (non-finite or out of range), and
    steps the branch of the active mode. The command is the active branch's, chosen by ``if_else``
    (:func:`choose`): an inactive branch never reaches the output, not even a NaN of it. With
    ``hold_inactive`` the inactive branches keep their state (a bad sample on an input they read cannot
    latch in them); otherwise they step too.

    Bumpless transfer, at the step a mode is entered:

    - ``handover[mode] = {state of the entering branch: state of any branch}`` copies states into the
      entering branch before it steps (state hand-over, e.g. the attitude estimate of coarse pointing into
      the fine-pointing predictor);
    - ``ramp`` [s]: the command jump at the switch is taken into an offset that decays linearly to zero
      over ``ramp`` seconds (reference ramp: the first command of the new mode equals the last one).

    Parameters
    ----------
    modes : sequence of str or ModeManager
        Mode names, in index order (a :class:`emcraft.symbolic.modes.ModeManager` gives its own).
    branches : mapping of str to Controller
        One controller per mode (a controller may serve several modes: one copy of its states). All have
        the same commands and period.
    name : str
    selector : str
        Name of the input carrying the mode index.
    handover : mapping, optional
    ramp : float, optional
    hold_inactive : bool
    initial_mode : int

    Returns
    -------
    Controller
        States: ``{name}_mode`` (mode of the last step), the branches' states (prefixed with the branch's
        name when two branches share a state name), then with ``ramp`` the offsets ``{command}_ramp`` and
        ``{name}_t_switch``. Diagnostics: ``mode_active`` and every branch's diagnostics prefixed
        ``{branch name}_`` (0 while that branch is inactive).
    """
    mode_names = [getattr(m, "name", m) for m in getattr(modes, "modes", modes)]
    if not mode_names or len(set(mode_names)) != len(mode_names):
        raise ModelError(f"modes: expected distinct mode names, got {mode_names}")
    missing = [m for m in mode_names if m not in branches]
    extra = sorted(set(branches) - set(mode_names))
    if missing or extra:
        raise ModelError(f"branches: every mode needs one controller; missing {missing}, unknown {extra}")
    if int(initial_mode) != initial_mode or not 0 <= initial_mode < len(mode_names):
        raise ModelError(f"initial_mode: expected an index in 0..{len(mode_names) - 1}, got {initial_mode}")
    if ramp is not None and not (np.isfinite(ramp) and ramp > 0):
        raise ModelError(f"ramp: expected a duration > 0 [s] or None, got {ramp}")
    distinct: list[Controller] = []
    for m in mode_names:
        if not any(branches[m] is c for c in distinct):
            distinct.append(branches[m])
    T, delay = _common_period(distinct, "switch")
    cmds = distinct[0].commands
    for c in distinct[1:]:
        if c.commands != cmds:
            raise ModelError(f"switch: {c.name} commands {list(c.commands)}, {distinct[0].name} {list(cmds)}")
    _check_unique("switch branch names", [c.name for c in distinct])
    from .model import symbols

    all_states = [n for c in distinct for n in c.states]
    shared = {n for n in all_states if all_states.count(n) > 1}
    snames = [[f"{c.name}_{n}" if n in shared else n for n in c.states] for c in distinct]
    t = ca.SX.sym("t")
    table: dict = {}
    meas = list(dict.fromkeys(n for c in distinct for n in c.measurements))
    refs = list(dict.fromkeys(n for c in distinct for n in c.references))
    if selector not in meas and selector not in refs:
        refs.append(selector)
    clash = set(meas) & set(refs)
    if clash:
        raise ModelError(f"switch: {sorted(clash)} is a measurement of one branch and a reference of another")
    y, r = _inputs(meas, table), _inputs(refs, table)
    mode_prev = symbols([f"{name}_mode"])
    sel = table[selector][0]
    n_modes = len(mode_names)
    valid = ca.logic_and(sel > -0.5, sel < n_modes - 0.5)  # False for NaN
    mode = ca.if_else(valid, ca.floor(sel + 0.5), mode_prev[0])
    zb = [symbols(s) if s else ca.SX(0, 1) for s in snames]
    by_name = {n: zb[i][j] for i, s in enumerate(snames) for j, n in enumerate(s)}
    handover = dict(handover or {})
    for m, copy in handover.items():
        if m not in mode_names:
            raise ModelError(f"handover: {m!r} is not a mode; modes: {mode_names}")
        b = distinct.index(next(c for c in distinct if c is branches[m]))
        for dst, src in copy.items():
            if dst not in snames[b] or src not in by_name:
                raise ModelError(
                    f"handover[{m!r}]: {dst!r} must be a state of {branches[m].name} ({snames[b]}) and {src!r} a "
                    f"state of a branch ({sorted(by_name)})"
                )
    zn_all, u_of, diag_names, diag = [], {}, ["mode_active"], [mode]
    for i, c in enumerate(distinct):
        active = ca.SX(0)
        for k, m in enumerate(mode_names):
            if branches[m] is c:
                active = ca.logic_or(active, mode == k)
        z_in = zb[i]
        for m, copy in handover.items():
            if branches[m] is not c:
                continue
            k = mode_names.index(m)
            entry = ca.logic_and(mode == k, mode_prev[0] != k)
            z_in = ca.vertcat(*[
                ca.if_else(entry, by_name[copy[n]], z_in[j]) if n in copy else z_in[j] for j, n in enumerate(snames[i])
            ]) if snames[i] else z_in  # fmt: skip
        zn, u, out = c.step(t, z_in, _inputs(c.measurements, table), _inputs(c.references, table))
        zn_all.append(ca.if_else(active, zn, z_in) if (hold_inactive and c.states) else zn)
        u_of[id(c)] = u
        diag_names += [f"{c.name}_{d}" for d in c.diagnostics]
        if c.diagnostics:
            diag.append(ca.if_else(active, out, ca.DM.zeros(out.numel())))
    u = choose(mode, [u_of[id(branches[m])] for m in mode_names])
    z = ca.vertcat(mode_prev, *zb)
    z_next = ca.vertcat(mode, *zn_all)
    z0 = np.r_[float(initial_mode), *[c.z0 for c in distinct]]
    if ramp is not None:
        off = symbols([f"{n}_ramp" for n in cmds])
        u_last = symbols([f"{n}_last" for n in cmds])
        t_sw = symbols([f"{name}_t_switch"])
        switched = mode != mode_prev[0]
        off_now = ca.if_else(switched, u_last - u, off)
        t_now = ca.if_else(switched, 0.0, t_sw[0])
        u = u + off_now * ca.fmax(0.0, 1.0 - t_now / ramp)
        z = ca.vertcat(z, off, u_last, t_sw)
        z_next = ca.vertcat(z_next, off_now, u, t_now + T)
        z0 = np.r_[z0, np.zeros(2 * len(cmds)), float(ramp)]
    _check_unique(f"switch {name} diagnostics", diag_names)
    return Controller.build(
        name, t=t, z=z, y_meas=y, ref=r, z_next=z_next, u=u, out=ca.vertcat(*diag), T=T, z0=z0,
        commands=list(cmds), diagnostics=diag_names, delay_steps=delay,
    )  # fmt: skip


__all__ = ["ControllerFields", "Controller", "rename", "stack", "series", "choose", "switch"]
