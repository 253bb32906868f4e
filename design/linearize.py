"""Exact linearization of a :class:`~emcraft.symbolic.model.Model` about an operating point.

The Jacobians come from CasADi's algorithmic differentiation of the single symbolic source (no finite
differences). Reference: Canuto et al. (2018), Sec 13.2 (linearization of nonlinear state equations).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from ..symbolic.errors import DesignError
from ..symbolic.model import Model, linear_matrices, symbols


@dataclass(frozen=True)
class Linearization:
    """``dx = A dx + B du + G dw``, ``dy = C dx + D du + Dw dw`` about ``(t0, x0, u0, w0, p)``.

    For a discrete model the first equation is ``dx(i+1) = A dx(i) + ...`` and ``T`` is its period.

    Attributes
    ----------
    A, B, G, C, D, Dw : numpy.ndarray
        Shapes ``(nx, nx)``, ``(nx, nu)``, ``(nx, nw)``, ``(ny, nx)``, ``(ny, nu)``, ``(ny, nw)``.
    f0 : numpy.ndarray
        Dynamics at the point (``xdot`` or ``x_next``), shape ``(nx,)``: zero at an equilibrium.
    y0 : numpy.ndarray
        Output at the point, shape ``(ny,)``.
    states, inputs, disturbances, outputs : tuple of str
    T : float or None
    """

    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Dw: np.ndarray
    f0: np.ndarray
    y0: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    disturbances: tuple[str, ...]
    outputs: tuple[str, ...]
    T: float | None

    def ss(self, inputs: str = "u") -> control.StateSpace:
        """As a ``control.StateSpace`` (continuous, or discrete with ``dt = T``).

        Parameters
        ----------
        inputs : {"u", "w", "uw"}
            Which inputs the system has: commands, disturbances, or both (``[u; w]``).
        """
        if inputs == "u":
            B, D, names = self.B, self.D, self.inputs
        elif inputs == "w":
            B, D, names = self.G, self.Dw, self.disturbances
        elif inputs == "uw":
            B, D, names = np.hstack([self.B, self.G]), np.hstack([self.D, self.Dw]), self.inputs + self.disturbances
        else:
            raise ValueError(f"inputs: expected 'u', 'w' or 'uw', got {inputs!r}")
        dt = 0 if self.T is None else self.T
        return control.ss(
            self.A, B, self.C, D, dt, states=list(self.states), inputs=list(names), outputs=list(self.outputs)
        )

    def model(
        self,
        *,
        states: Sequence[str] | None = None,
        inputs: Sequence[str] | None = None,
        disturbances: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
        name: str = "linear",
        rtol: float = 1e-9,
    ) -> Model:
        """The linearization as a linear :class:`~emcraft.symbolic.model.Model` in deviation variables.

        ``dx' = A dx + B du + G dw`` (continuous, or ``dx(i+1) = ...`` discrete at ``T``), ``dy = C dx + D du +
        Dw dw``, restricted to the chosen signals; the signal names are those of the linearized model (each
        stands for its deviation from the operating point). It feeds
        :func:`~emcraft.design.emc.embedded_model` directly.

        Parameters
        ----------
        states, inputs, disturbances, outputs : sequence of str, optional
            Signals to keep (default all), in the order given. Dropped inputs and disturbances are held at
            the operating point (zero deviation).
        name : str
        rtol : float
            A dropped state is accepted only if it does not drive the kept states or outputs: entries of
            ``A[kept, dropped]`` and ``C[outputs, dropped]`` below ``rtol`` times the largest of ``A``, ``C``.

        Returns
        -------
        Model
            Linear, time invariant, no parameters; continuous when the linearized model was, else discrete.

        Raises
        ------
        DesignError
            An unknown name (the message lists the available ones); a dropped state that drives a kept
            state or output (named, with the coefficient: keep it, or treat it as a disturbance); a point
            that is not an equilibrium of the kept states (``f0 != 0`` for a continuous model).
        """

        def pick(arg, names, avail):
            if names is None:
                return list(range(len(avail)))
            out = []
            for n in names:
                if n not in avail:
                    raise DesignError(f"{arg}: {n!r} is not one of the linearized {arg} {list(avail)}")
                out.append(avail.index(n))
            return out

        S = pick("states", states, self.states)
        U = pick("inputs", inputs, self.inputs)
        W = pick("disturbances", disturbances, self.disturbances)
        Y = pick("outputs", outputs, self.outputs)
        drop = [k for k in range(len(self.states)) if k not in S]
        big = max(float(np.abs(self.A).max(initial=0.0)), float(np.abs(self.C).max(initial=0.0)), 1e-300)
        for M, rows, what in ((self.A, S, self.states), (self.C, Y, self.outputs)):
            if drop and rows:
                sub = np.abs(M[np.ix_(rows, drop)])
                if sub.max() > rtol * big:
                    i, j = np.unravel_index(int(np.argmax(sub)), sub.shape)
                    raise DesignError(
                        f"states: the dropped state {self.states[drop[j]]!r} drives {what[rows[i]]!r} (coefficient "
                        f"{M[rows[i], drop[j]]:.3g}); keep it in states, or linearize where it decouples"
                    )
        if self.T is None and S and np.abs(self.f0[S]).max() > rtol * max(1.0, big):
            k = S[int(np.argmax(np.abs(self.f0[S])))]
            raise DesignError(
                f"x_op: the operating point is not an equilibrium (d{self.states[k]}/dt = {self.f0[k]:.3g}); the "
                "deviation model would miss this drift. Linearize at an equilibrium or model the drift as a disturbance"
            )
        x = symbols([self.states[k] for k in S])
        u = symbols([self.inputs[k] for k in U]) if U else None
        w = symbols([self.disturbances[k] for k in W]) if W else None
        rhs = ca.mtimes(ca.DM(self.A[np.ix_(S, S)]), x)
        y = ca.mtimes(ca.DM(self.C[np.ix_(Y, S)]), x)
        if U:
            rhs += ca.mtimes(ca.DM(self.B[np.ix_(S, U)]), u)
            y += ca.mtimes(ca.DM(self.D[np.ix_(Y, U)]), u)
        if W:
            rhs += ca.mtimes(ca.DM(self.G[np.ix_(S, W)]), w)
            y += ca.mtimes(ca.DM(self.Dw[np.ix_(Y, W)]), w)
        kind = "continuous" if self.T is None else "discrete"
        return Model.build(name, x=x, u=u, w=w, rhs=rhs, y=y, outputs=[self.outputs[k] for k in Y], kind=kind, T=self.T)

    def eig(self) -> np.ndarray:
        """Eigenvalues of ``A``, sorted by real part (continuous) or modulus (discrete)."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(np.abs(ev) if self.T else ev.real)]


def linearize(
    model: Model, x_op=None, u_op=None, *, w_op=None, p: Mapping[str, float] | np.ndarray | None = None, t: float = 0.0
) -> Linearization:
    """Exact Jacobians of a model about an operating point.

    Parameters
    ----------
    model : Model
        Continuous or discrete model.
    x_op, u_op, w_op : array_like, optional
        Operating point, shapes ``(nx,)``, ``(nu,)``, ``(nw,)``; zeros if omitted. It need not be an
        equilibrium (``f0`` reports the drift).
    p : mapping or array_like, optional
        Parameters (defaults if omitted), SI units.
    t : float
        Time of the operating point [s].

    Returns
    -------
    Linearization

    Notes
    -----
    Canuto et al. (2018), Sec 13.2. The Jacobians are CasADi's exact derivatives of the symbolic model.
    """
    m = linear_matrices(model, t, x_op, u_op, w_op, p)
    return Linearization(
        A=m["A"],
        B=m["B"],
        G=m["G"],
        C=m["C"],
        D=m["D"],
        Dw=m["Dw"],
        f0=m["f0"],
        y0=m["y0"],
        states=model.states,
        inputs=model.inputs,
        disturbances=model.disturbances,
        outputs=model.outputs,
        T=model.T,
    )


def eigenvalue_distance(a, b) -> float:
    """Largest distance between two eigenvalue multisets of equal size (greedy nearest matching).

    Parameters
    ----------
    a, b : array_like, shape ``(n,)``
        Complex eigenvalues (e.g. of ``Linearization.A`` and the designed ones).

    Returns
    -------
    float
        ``max_k |a_k - b_pi(k)|`` for the matching that pairs each ``a_k`` with its nearest unused ``b``.
        Canuto et al. (2018), Sec 13.3 (used to check placed poles).
    """
    a = np.asarray(a, dtype=complex).ravel()
    rest = list(np.asarray(b, dtype=complex).ravel())
    if a.size != len(rest):
        raise ValueError(f"b: expected {a.size} eigenvalues to match, got {len(rest)}")
    worst = 0.0
    for x in a:
        k = int(np.argmin([abs(x - y) for y in rest]))
        worst = max(worst, float(abs(x - rest.pop(k))))
    return worst


__all__ = ["Linearization", "linearize", "eigenvalue_distance"]
