"""Process helpers shared by ``solvers`` (worker pools) and ``bench`` (isolated runs)."""

from __future__ import annotations

import os
import threading
import time

__all__ = ["watch_parent"]


def watch_parent(parent: int, period: float = 1.0) -> threading.Thread:
    """End this process (exit code 70) once the process ``parent`` is gone, checked every
    ``period`` seconds in a daemon thread: a worker or child whose caller was killed,
    even with -9 (which a pool cannot tell its workers), does not outlive it.  Works for
    ``spawn`` and ``forkserver`` children alike (``os.kill(parent, 0)`` probes the pid)."""

    def watch():
        while True:
            time.sleep(period)
            try:
                os.kill(parent, 0)
            except ProcessLookupError:
                os._exit(70)
            except PermissionError:  # pragma: no cover - pid reused by another user
                os._exit(70)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread
