"""Progress of long computations, reported to whoever listens (the ``emcraft`` CLI draws bars).

The engines call :func:`report` (``"loop name", ticks done, ticks total``) after each chunk; nothing is
printed unless a listener is installed with :func:`listen`, so library calls stay silent. A listener
must be cheap and must not raise.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

Listener = Callable[[str, int, int], None]
_LISTENERS: list[Listener] = []


def report(label: str, done: int, total: int) -> None:
    """Tell the listeners that ``done`` of ``total`` units of the task ``label`` are finished.

    Parameters
    ----------
    label : str
        The task (a loop's name).
    done, total : int
        Units finished so far and in all (ticks).
    """
    for fn in tuple(_LISTENERS):
        fn(label, int(done), int(total))


@contextmanager
def listen(fn: Listener) -> Iterator[None]:
    """Install ``fn(label, done, total)`` as a progress listener for the duration of the ``with`` block.

    Parameters
    ----------
    fn : callable
        ``fn(label: str, done: int, total: int) -> None``; cheap, never raising.
    """
    _LISTENERS.append(fn)
    try:
        yield
    finally:
        _LISTENERS.remove(fn)


__all__ = ["report", "listen", "Listener"]
