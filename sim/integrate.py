"""Time integration of a continuous :class:`~emcraft.symbolic.model.Model` on a time grid.

One signature, three implementations (docs/DESIGN.md test kind 5):

- ``"cvodes"``: CasADi's SUNDIALS CVODES (BDF/Adams with error control) over the whole grid in one call:
  the reference accuracy;
- ``"rk4"``: fixed-step classical RK4 (``substeps`` per grid interval) rolled with ``mapaccum`` in the
  CasADi VM, or compiled to C with gcc (``compiled=True``): the fast path;
- ``"scipy"``: :func:`scipy.integrate.solve_ivp` (DOP853 by default) with the CasADi right-hand side and
  its exact Jacobian: the cross-check.

Inputs ``u`` and ``w`` are held constant over each grid interval (zero-order hold), as a digital command
is. Reference: Canuto et al. (2018), Ch 13.2; Hairer, Norsett, Wanner, *Solving ODEs I* (RK4, DOP853).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..symbolic.arrays import check_finite
from ..symbolic.codegen import compile_function
from ..symbolic.errors import InputError, ModelError, NonFiniteError, SolverError
from ..symbolic.model import Model, rk4_step


@dataclass(frozen=True)
class Trajectory:
    """States and outputs of a model on a time grid.

    Attributes
    ----------
    t : numpy.ndarray
        Shape ``(n,)`` [s].
    x : numpy.ndarray
        Shape ``(n, nx)``.
    y : numpy.ndarray
        Shape ``(n, ny)``; outputs at the grid points with the inputs of the interval that starts there
        (the last point repeats the last interval's inputs).
    states, outputs : tuple of str
        Column names.
    method : str
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    method: str

    def state(self, name: str) -> np.ndarray:
        """Column of ``x`` by state name, shape ``(n,)``."""
        if name not in self.states:
            raise InputError(f"name: {name!r} is not a state; states are {list(self.states)}")
        return self.x[:, self.states.index(name)]

    def output(self, name: str) -> np.ndarray:
        """Column of ``y`` by output name, shape ``(n,)``."""
        if name not in self.outputs:
            raise InputError(f"name: {name!r} is not an output; outputs are {list(self.outputs)}")
        return self.y[:, self.outputs.index(name)]


def _signal(name: str, v, n_int: int, width: int) -> np.ndarray:
    """Inputs per interval: None -> zeros, (width,) -> held constant, (n_int, width) -> per interval."""
    if v is None:
        return np.zeros((n_int, width))
    a = check_finite(name, v)
    if a.ndim == 1 and a.size == width:
        return np.broadcast_to(a, (n_int, width)).copy()
    if a.shape == (n_int, width):
        return a
    if a.shape == (n_int + 1, width):
        return a[:-1]
    raise InputError(
        f"{name}: expected shape ({width},) or ({n_int}, {width}) (one row per grid interval), got {a.shape}"
    )


def _grid(t) -> np.ndarray:
    t = check_finite("t", t).reshape(-1)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InputError("t: expected a strictly increasing time grid with at least two points [s]")
    return t


_RK4_CACHE: dict = {}


def rk4_map(model: Model, dt: float, substeps: int = 1, compiled: bool = False) -> ca.Function:
    """The RK4 step of ``model`` over ``dt`` as a Function ``(t, x, u, w, p) -> x_next``.

    Cached per (model, dt, substeps, compiled); ``compiled=True`` returns the gcc-compiled step.
    """
    key = (id(model.dynamics), float(dt), int(substeps), bool(compiled))
    if key not in _RK4_CACHE:
        s = model.symbolic()
        xn = rk4_step(model.dynamics, s["t"], s["x"], s["u"], s["w"], s["p"], dt, substeps)
        f = ca.Function(
            f"{model.name}_rk4", [s["t"], s["x"], s["u"], s["w"], s["p"]], [xn], ["t", "x", "u", "w", "p"], ["x_next"]
        )
        _RK4_CACHE[key] = (compile_function(f).function if compiled else f, model.dynamics)
    return _RK4_CACHE[key][0]


def integrate(
    model: Model,
    t,
    x0,
    u=None,
    w=None,
    p=None,
    *,
    method: str = "cvodes",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    substeps: int = 1,
    compiled: bool = False,
    scipy_method: str = "DOP853",
    max_steps: int = 1_000_000,
) -> Trajectory:
    """Integrate a continuous model on a time grid.

    Parameters
    ----------
    model : Model
        Continuous model.
    t : array_like
        Strictly increasing grid, shape ``(n,)`` [s]. ``"rk4"`` needs a uniform grid.
    x0 : array_like
        Initial state, shape ``(nx,)``.
    u, w : array_like, optional
        Held inputs: shape ``(nu,)`` (constant) or ``(n - 1, nu)`` (one row per interval); zeros if omitted.
    p : mapping or array_like, optional
        Parameters (defaults if omitted), SI units.
    method : {"cvodes", "rk4", "scipy"}
    rtol, atol : float
        Tolerances of ``"cvodes"`` and ``"scipy"``.
    substeps : int
        RK4 steps per grid interval.
    compiled : bool
        ``"rk4"`` only: run the step compiled to C.
    scipy_method : str
        ``solve_ivp`` method (``"DOP853"``, ``"Radau"``, ...).
    max_steps : int
        Step budget of ``"cvodes"`` per interval.

    Returns
    -------
    Trajectory

    Raises
    ------
    ModelError
        Discrete model.
    InputError
        Bad grid, wrong shapes, non-finite values.
    SolverError
        The integrator failed (its status is in the message); the result went non-finite.
    """
    if model.kind != "continuous":
        raise ModelError(f"integrate: {model.name} is discrete; step model.F instead (emcraft.sim)")
    tg = _grid(t)
    n_int = tg.size - 1
    x0 = check_finite("x0", x0).reshape(-1)
    if x0.size != model.nx:
        raise InputError(f"x0: {model.name} has {model.nx} states {list(model.states)}, got {x0.size} values")
    U = _signal("u", u, n_int, model.nu)
    W = _signal("w", w, n_int, model.nw)
    pv = model.p(p)
    if method == "cvodes":
        X = _cvodes(model, tg, x0, U, W, pv, rtol, atol, max_steps)
    elif method == "rk4":
        dts = np.diff(tg)
        if np.max(np.abs(dts - dts[0])) > 1e-9 * max(1.0, abs(dts[0])):
            raise InputError("t: method='rk4' needs a uniform grid; use np.linspace or method='cvodes'")
        step = rk4_map(model, float(dts[0]), substeps, compiled=False)
        roll = roll_function(step, n_int, compiled)
        tcol = tg[:-1].reshape(1, -1)
        # casadi.DM inputs: numpy arrays would be converted element by element on every call
        P = np.tile(pv.reshape(-1, 1), (1, n_int)) if model.n_p else np.zeros((0, n_int))
        Xs = roll(ca.DM(tcol), ca.DM(x0), ca.DM(U.T), ca.DM(W.T), ca.DM(P))
        X = np.vstack([x0, np.asarray(Xs).T])
    elif method == "scipy":
        X = _scipy(model, tg, x0, U, W, pv, rtol, atol, scipy_method)
    else:
        raise InputError(f"method: expected 'cvodes', 'rk4' or 'scipy', got {method!r}")
    if not np.all(np.isfinite(X)):
        k = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
        raise NonFiniteError(
            f"integrate: the state of {model.name} went non-finite at t = {tg[k]:g} s ({method}); check x0, inputs and step size"
        )
    return Trajectory(tg, X, _outputs(model, tg, X, U, W, pv), model.states, model.outputs, method)


_ROLL_CACHE: dict = {}


def roll_function(step: ca.Function, n: int, compiled: bool = False) -> ca.Function:
    """``n`` steps of ``step: (t, x, u, w, p) -> x_next`` in one Function, rolled with ``mapaccum``.

    Parameters
    ----------
    step : casadi.Function
        A discrete step with the Model signature (``model.F`` or an RK4 step of ``model.f``).
    n : int
        Number of steps.
    compiled : bool
        Compile the rolled Function to C with gcc (cached by content hash).

    Returns
    -------
    casadi.Function
        ``(t, x0, u, w, p) -> X`` with ``t`` of shape ``(1, n)`` and ``u, w, p`` of shape ``(., n)`` (one
        column per step) and ``X`` of shape ``(nx, n)``: the states after each step. Pass ``casadi.DM``
        arguments on hot paths: numpy arrays are converted element by element on every call.
    """
    key = (id(step), int(n), bool(compiled))
    if key not in _ROLL_CACHE:
        # mapaccum threads its first input into its first output: put x first
        s = [ca.SX.sym(step.name_in(k), step.sparsity_in(k)) for k in range(step.n_in())]
        reordered = ca.Function("step_x_first", [s[1], s[0], s[2], s[3], s[4]], [step(*s)])
        acc = reordered.mapaccum("roll", int(n))
        x0, tt, uu, ww, pp = (ca.MX.sym(n_, acc.sparsity_in(k)) for k, n_ in enumerate(("x0", "t", "u", "w", "p")))
        roll = ca.Function(
            f"{step.name()}_roll", [tt, x0, uu, ww, pp], [acc(x0, tt, uu, ww, pp)], ["t", "x0", "u", "w", "p"], ["X"]
        )
        if compiled:
            roll = compile_function(roll).function
        _ROLL_CACHE[key] = (roll, step)
    return _ROLL_CACHE[key][0]


def simulate_discrete(
    model: Model, n_steps: int, x0, u=None, w=None, p=None, *, t0: float = 0.0, compiled: bool = False
) -> Trajectory:
    """Step a discrete Model ``n_steps`` times (one ``mapaccum`` call).

    Parameters
    ----------
    model : Model
        Discrete model (period ``model.T``).
    n_steps : int
        Number of steps.
    x0 : array_like
        Initial state, shape ``(nx,)``.
    u, w : array_like, optional
        Shape ``(nu,)`` (constant) or ``(n_steps, nu)``.
    p : mapping or array_like, optional
        Parameters (defaults if omitted).
    t0 : float
        Time of the first sample [s].
    compiled : bool
        Run the rolled step compiled to C.

    Returns
    -------
    Trajectory
        ``n_steps + 1`` samples at ``t0 + i T``. Canuto et al. (2018), Ch 13.2.
    """
    if model.kind != "discrete":
        raise ModelError(f"simulate_discrete: {model.name} is continuous; use integrate() or discretize() it")
    n = int(n_steps)
    if n < 1:
        raise InputError(f"n_steps: expected a positive integer, got {n_steps}")
    x0 = check_finite("x0", x0).reshape(-1)
    if x0.size != model.nx:
        raise InputError(f"x0: {model.name} has {model.nx} states {list(model.states)}, got {x0.size} values")
    U = _signal("u", u, n, model.nu)
    W = _signal("w", w, n, model.nw)
    pv = model.p(p)
    tg = t0 + model.T * np.arange(n + 1)
    roll = roll_function(model.F, n, compiled)
    P = np.tile(pv.reshape(-1, 1), (1, n)) if model.n_p else np.zeros((0, n))
    Xs = roll(ca.DM(tg[:-1].reshape(1, -1)), ca.DM(x0), ca.DM(U.T), ca.DM(W.T), ca.DM(P))
    X = np.vstack([x0, np.asarray(Xs).T])
    if not np.all(np.isfinite(X)):
        k = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
        raise NonFiniteError(f"simulate_discrete: the state of {model.name} went non-finite at t = {tg[k]:g} s")
    return Trajectory(tg, X, _outputs(model, tg, X, U, W, pv), model.states, model.outputs, "discrete")


def _outputs(model: Model, tg, X, U, W, pv) -> np.ndarray:
    Ue = np.vstack([U, U[-1:]]) if U.shape[0] else U
    We = np.vstack([W, W[-1:]]) if W.shape[0] else W
    hmap = model.output.map(tg.size)
    P = np.tile(pv.reshape(-1, 1), (1, tg.size))
    Y = hmap(ca.DM(tg.reshape(1, -1)), ca.DM(X.T), ca.DM(Ue.T), ca.DM(We.T), ca.DM(P))
    return np.asarray(Y).T.reshape(tg.size, model.ny)


def _cvodes(model, tg, x0, U, W, pv, rtol, atol, max_steps):
    """CVODES interval by interval (inputs held), rolled with mapaccum: one call over the grid.

    Time is normalised on each interval, ``t = t_k + dt_k tau`` with ``tau`` in [0, 1], so one integrator
    serves any grid and restarts exactly at the input discontinuities.
    """
    s = model.symbolic()
    tau, t0, dt = ca.SX.sym("tau"), ca.SX.sym("t_k"), ca.SX.sym("dt_k")
    rhs = ca.substitute(s["rhs"], s["t"], t0 + dt * tau) * dt
    par = ca.vertcat(s["u"], s["w"], s["p"], t0, dt)
    dae = {"x": s["x"], "t": tau, "p": par, "ode": rhs}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps}
    n = tg.size - 1
    P = np.vstack([U.T, W.T, np.tile(pv.reshape(-1, 1), (1, n)), tg[:-1].reshape(1, -1), np.diff(tg).reshape(1, -1)])
    try:
        I = ca.integrator(f"{model.name}_cvodes", "cvodes", dae, 0.0, 1.0, opts)
        roll = I.mapaccum("cvodes_roll", n, ["x0"], ["xf"])
        res = roll(x0=x0, p=P)
    except RuntimeError as exc:
        raise SolverError(f"cvodes failed on {model.name}: {str(exc)[-500:]}", status="cvodes") from None
    return np.vstack([x0, np.asarray(res["xf"]).T])


def _scipy(model, tg, x0, U, W, pv, rtol, atol, scipy_method):
    from scipy.integrate import solve_ivp

    s = model.symbolic()
    fj = ca.Function("fj", [s["t"], s["x"], s["u"], s["w"], s["p"]], [s["rhs"], ca.jacobian(s["rhs"], s["x"])])
    const = (U.size == 0 or np.all(U == U[0])) and (W.size == 0 or np.all(W == W[0]))
    pieces = [(0, tg.size - 1)] if const else [(k, k + 1) for k in range(tg.size - 1)]
    X = [x0]
    xk = x0
    for k0, k1 in pieces:
        uk, wk = U[k0], W[k0]

        def rhs(tt, xx, uk=uk, wk=wk):
            return np.asarray(fj(tt, xx, uk, wk, pv)[0]).reshape(-1)

        def jac(tt, xx, uk=uk, wk=wk):
            return np.asarray(fj(tt, xx, uk, wk, pv)[1])

        kw = {"jac": jac} if scipy_method in ("Radau", "BDF", "LSODA") else {}
        sol = solve_ivp(
            rhs, (tg[k0], tg[k1]), xk, method=scipy_method, t_eval=tg[k0 + 1 : k1 + 1], rtol=rtol, atol=atol, **kw
        )
        if not sol.success:
            raise SolverError(
                f"solve_ivp ({scipy_method}) failed on {model.name} at t = {tg[k0]:g} s: {sol.message}",
                status=str(sol.status),
            )
        X.extend(sol.y.T)
        xk = sol.y[:, -1]
    return np.vstack(X)


__all__ = ["Trajectory", "integrate", "rk4_map", "roll_function", "simulate_discrete"]
