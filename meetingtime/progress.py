"""Progress of long work, reported to whoever listens: never printed by the library.

A caller that wants progress (the CLI's tqdm bars) listens for the duration of a call::

    with listening(lambda event, info: ...):
        design_pursuer(problem, starts=8)

and the library reports events where they happen: ``"start"`` when a start's local solve
(and its hopping) ends, ``"hop"`` after each local solve of basin hopping, with what is
known then (indices, totals, the objective, the incumbent).  The listener lives in a
:mod:`contextvars` variable, so it is local to the calling thread and task: no global
state, and a call with nobody listening pays one lookup per event.  Events from worker
processes are reported by the parent as each worker's start returns.
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Callable, Iterator

__all__ = ["active", "listening", "report"]

_LISTENER: contextvars.ContextVar[Callable[[str, dict], None] | None] = \
    contextvars.ContextVar("meetingtime_progress", default=None)


def report(event: str, **info) -> None:
    """Tell the listener, if any, that ``event`` happened (``info``: what is known)."""
    listener = _LISTENER.get()
    if listener is not None:
        listener(event, info)


def active() -> bool:
    """Whether anyone listens (to skip the cost of watching work nobody follows)."""
    return _LISTENER.get() is not None


@contextlib.contextmanager
def listening(callback: Callable[[str, dict], None]) -> Iterator[None]:
    """Send the events of the calls inside the block to ``callback(event, info)``."""
    token = _LISTENER.set(callback)
    try:
        yield
    finally:
        _LISTENER.reset(token)
