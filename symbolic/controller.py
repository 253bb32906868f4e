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

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arrays import check_finite
from .errors import ModelError


@dataclass(frozen=True, eq=False)
class Controller:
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

    name: str
    step: ca.Function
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
        object.__setattr__(self, "z0", z0)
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
        if z0.size != len(self.states):
            raise ModelError(f"z0: {z0.size} values for {len(self.states)} controller states")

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


__all__ = ["Controller"]
