"""Array plumbing shared by every emcraft function: input checks and the CasADi/numpy dual dispatch.

The convention (docs/DESIGN.md, "Conventions"): a function written once with CasADi operations works on
CasADi ``SX``/``MX``/``DM`` (column vectors, returned as CasADi values) and on numpy arrays, where a batch
sits on the **first** axis (``(n, 4)`` quaternions give ``(n, 3, 3)`` matrices) and the output shape never
depends on the batch size. :func:`dual` builds that numpy path from the CasADi expression: the expression
is traced once into a cached :class:`casadi.Function` and evaluated column-wise over the batch, so the
algebra exists exactly once.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

from .errors import NonFiniteError, ShapeError

CASADI_TYPES = (ca.SX, ca.MX, ca.DM)
SYMBOLIC_TYPES = (ca.SX, ca.MX)


def is_casadi(x) -> bool:
    """True if ``x`` is a CasADi ``SX``, ``MX`` or ``DM`` value."""
    return isinstance(x, CASADI_TYPES)


def is_symbolic(x) -> bool:
    """True if ``x`` is a symbolic CasADi value (``SX`` or ``MX``)."""
    return isinstance(x, SYMBOLIC_TYPES)


def check_finite(name: str, x) -> np.ndarray:
    """Return ``x`` as a float array, raising :class:`NonFiniteError` if it holds NaN or Inf.

    Parameters
    ----------
    name : str
        Argument name used in the message.
    x : array_like
        Any numeric array.

    Returns
    -------
    numpy.ndarray
        ``x`` as ``float64``.
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: expected a numeric array, got {type(x).__name__} ({exc})") from None
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))
        where = tuple(int(i) for i in bad[0]) if bad.size else ()
        raise NonFiniteError(
            f"{name}: contains non-finite values (first at index {where}); clean the input or check "
            "the upstream computation"
        )
    return a


def as_batch(name: str, x, shape: tuple[int, ...]) -> tuple[np.ndarray, bool]:
    """Check a numpy argument of item shape ``shape``, possibly batched on the first axis.

    Parameters
    ----------
    name : str
        Argument name for messages.
    x : array_like
        Shape ``shape`` (single item) or ``(n, *shape)`` (batch).
    shape : tuple of int
        The item shape, e.g. ``(4,)`` for a quaternion, ``(3, 3)`` for a DCM, ``()`` for a scalar.

    Returns
    -------
    batch : numpy.ndarray
        Shape ``(n, *shape)``, finite ``float64``.
    batched : bool
        Whether the input carried a batch axis.
    """
    a = check_finite(name, x)
    if a.shape == tuple(shape):
        return a[None, ...], False
    if a.ndim == len(shape) + 1 and a.shape[1:] == tuple(shape):
        return a, True
    item = "scalar" if not shape else f"shape {tuple(shape)}"
    raise ShapeError(f"{name}: expected {item} or a batch of shape (n, {', '.join(map(str, shape))}), got {a.shape}")


def _casadi_shape(shape: tuple[int, ...]) -> tuple[int, int]:
    if len(shape) == 0:
        return (1, 1)
    if len(shape) == 1:
        return (shape[0], 1)
    if len(shape) == 2:
        return shape  # type: ignore[return-value]
    raise ShapeError(f"dual: item shapes have at most two axes, got {shape}")


def _pack(batch: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """(n, *shape) -> CasADi horizontal concatenation of n items."""
    n = batch.shape[0]
    r, c = _casadi_shape(shape)
    return batch.reshape(n, r, c).transpose(1, 0, 2).reshape(r, n * c)


def _unpack(packed, n: int, shape: tuple[int, ...]) -> np.ndarray:
    r, c = _casadi_shape(shape)
    a = np.asarray(packed, dtype=float).reshape(r, n, c).transpose(1, 0, 2)
    return a.reshape((n, *shape))


def numeric_guard(check):
    """Decorator: run ``check(*args, **kwargs)`` before the function on numeric calls (no CasADi argument).

    The CasADi path is never checked (symbols have no value); numpy and float calls are, so that a bad
    number raises a typed error naming the argument instead of returning a silent NaN.

    Parameters
    ----------
    check : callable
        Called with the decorated function's arguments; raises a typed error (:mod:`emcraft.symbolic.errors`).

    Returns
    -------
    callable
        The decorator.
    """

    def deco(f):
        @functools.wraps(f)
        def wrapper(*args, **kwargs):
            if not any(is_casadi(a) for a in (*args, *kwargs.values())):
                check(*args, **kwargs)
            return f(*args, **kwargs)

        return wrapper

    return deco


def dual(*in_shapes: tuple[int, ...], out: tuple[int, ...] | Sequence[tuple[int, ...]]):
    """Decorate a CasADi-written function so it also takes numpy arrays, batched on the first axis.

    Parameters
    ----------
    *in_shapes : tuple of int
        Item shape of each leading positional argument (``(4,)``, ``(3, 3)``, ``()``). Further positional
        or keyword arguments are static options (strings, numbers) and key the trace cache.
    out : tuple of int or sequence of tuple of int
        Item shape of the output, or a list of shapes for a function returning a tuple.

    Notes
    -----
    With CasADi arguments the function is called as written. With numpy arguments (or lists) each one is
    checked finite and of the declared shape, single items are broadcast against batches, the traced
    :class:`casadi.Function` is evaluated over the batch in one call, and results come back as ``float64``
    arrays of shape ``out`` (single) or ``(n, *out)`` (batch).
    """
    multi = len(out) > 0 and isinstance(out[0], tuple | list)  # type: ignore[index]
    out_shapes = [tuple(s) for s in out] if multi else [tuple(out)]  # type: ignore[arg-type]

    def deco(fn: Callable):
        cache: dict = {}
        k = len(in_shapes)
        names = fn.__code__.co_varnames[:k]

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            arrays, static = args[:k], args[k:]
            if any(is_casadi(a) for a in arrays):
                return fn(*args, **kwargs)
            batches, batched = [], False
            for nm, a, s in zip(names, arrays, in_shapes):
                b, was = as_batch(nm, a, s)
                batches.append(b)
                batched |= was
            n = max(b.shape[0] for b in batches)
            for i, b in enumerate(batches):
                if b.shape[0] not in (1, n):
                    raise ShapeError(
                        f"{names[i]}: batch of {b.shape[0]} does not match the batch of {n} of the other "
                        "arguments; pass equal batches or a single item"
                    )
                if b.shape[0] == 1 and n > 1:
                    batches[i] = np.broadcast_to(b, (n, *b.shape[1:]))
            key = (static, tuple(sorted(kwargs.items())))
            F = cache.get(key)
            if F is None:
                syms = [ca.SX.sym(nm, *_casadi_shape(s)) for nm, s in zip(names, in_shapes)]
                res = fn(*syms, *static, **kwargs)
                res = list(res) if multi else [res]
                F = ca.Function(fn.__name__, syms, [ca.SX(r) for r in res])
                cache[key] = F
            outs = F(*[_pack(b, s) for b, s in zip(batches, in_shapes)])
            outs = list(outs) if isinstance(outs, tuple | list) else [outs]
            results = [_unpack(o, n, s) for o, s in zip(outs, out_shapes)]
            if not batched:
                results = [r[0] for r in results]
            return tuple(results) if multi else results[0]

        wrapper.casadi_function_cache = cache  # type: ignore[attr-defined]
        return wrapper

    return deco


def period_ratio(
    name: str, period: float, base: float, base_name: str = "the base period T", rel_tol: float = 1e-9
) -> int:
    """Integer ratio ``period / base`` of two sampling periods (multi-rate loops and predictors).

    Parameters
    ----------
    name : str
        Argument name of ``period`` (in the message).
    period, base : float
        Periods [s], positive.
    base_name : str
        How the message names ``base``.
    rel_tol : float
        Relative tolerance on the ratio being an integer.

    Returns
    -------
    int
        ``k >= 1`` with ``period = k base``.

    Raises
    ------
    ModelError
        A non-positive or non-finite period, or a ratio that is not an integer >= 1.

    Notes
    -----
    Canuto et al. (2018), Sec 8.2 (sampled sensors) and Ch 14 (multi-rate EMC).
    """
    from .errors import ModelError

    for nm, v in ((name, period), (base_name, base)):
        if not np.isfinite(v) or v <= 0:
            raise ModelError(f"{nm}: expected a period > 0 [s], got {v}")
    r = period / base
    k = int(round(r))
    if k < 1 or abs(r - k) > rel_tol * max(1.0, r):
        raise ModelError(
            f"{name}: period {period:g} s is not an integer multiple of {base_name} = {base:g} s "
            f"(ratio {r:.9g}); choose periods that are multiples of it"
        )
    return k


__all__ = [
    "is_casadi",
    "is_symbolic",
    "check_finite",
    "as_batch",
    "dual",
    "numeric_guard",
    "period_ratio",
    "CASADI_TYPES",
]
