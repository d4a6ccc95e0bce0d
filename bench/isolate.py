"""Run a function in a fresh process with a hard wall-clock limit.

A hang is killed, with every process it started (the run leads its own process group),
and reported as ``timeout``; a crash (segfault, ``MemoryError``, an
exception) as ``crash`` with the reason; otherwise ``ok`` with the function's result (a
picklable dict) and the process's peak resident memory growth during the call.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import resource
import signal
import time
import traceback

from meetingtime._process import watch_parent

__all__ = ["forkserver_context", "run_isolated"]


def _child(fn, args, kwargs, queue, parent) -> None:
    os.setpgid(0, 0)  # its own process group: a timeout kills the run and all it started
    watch_parent(parent)  # end if the sweep that started it is gone (killed, even -9)
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    try:
        out = fn(*args, **kwargs)
    except BaseException as exc:  # reported, not raised: the sweep goes on
        queue.put({"status": "crash", "error": f"{type(exc).__name__}: {exc}",
                   "traceback": traceback.format_exc(limit=5)})
        return
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    queue.put({"status": "ok", "peak_mib": (peak - base) / 1024, **out})


def _kill_group(p) -> None:
    """SIGKILL the run's process group (the run and every process it started, e.g.
    design_pursuer's workers or a solver's helper); the run alone if it has not yet made
    its group."""
    try:
        if os.getpgid(p.pid) == p.pid:
            os.killpg(p.pid, signal.SIGKILL)
            return
    except (ProcessLookupError, PermissionError):
        pass
    p.kill()


def run_isolated(fn, *args, time_limit: float, context: str = "spawn", **kwargs) -> dict:
    """``fn(*args, **kwargs)`` (a module-level function returning a dict) in a fresh
    process; returns the dict plus ``status``, ``wall_seconds`` and ``peak_mib``.

    ``context="forkserver"`` forks each run from a server process that has imported the
    preloaded modules (:func:`forkserver_context`): the same isolation, without paying
    the imports (about 0.6 s here) at every run."""
    ctx = mp.get_context(context)
    q = ctx.Queue()
    # not daemonic: the function may start processes of its own (design_pursuer's
    # workers, which end with it); the orphan guard ends the child if the sweep is gone
    p = ctx.Process(target=_child, args=(fn, args, kwargs, q, os.getpid()), daemon=False)
    t = time.perf_counter()
    p.start()
    out = None
    deadline = t + time_limit
    while out is None:
        try:
            out = q.get(timeout=max(0.01, min(0.5, deadline - time.perf_counter())))
        except Exception:  # queue.Empty
            if not p.is_alive():
                break
            if time.perf_counter() >= deadline:
                _kill_group(p)
                p.join()
                return {"status": "timeout", "wall_seconds": time.perf_counter() - t,
                        "error": f"killed after {time_limit:g} s"}
    p.join(5)
    wall = time.perf_counter() - t
    if out is None:
        return {"status": "crash", "wall_seconds": wall,
                "error": f"process died with exit code {p.exitcode}"}
    return {**out, "wall_seconds": wall}


def forkserver_context(preload=("numpy", "scipy", "meetingtime", "meetingtime.relaxations",
                                 "meetingtime.solvers",
                                 "meetingtime.bench.kinds")) -> str:
    """Set up the ``forkserver`` start method with ``preload`` (POSIX); returns the context
    name to pass to :func:`run_isolated` (``"spawn"`` where forkserver is unavailable)."""
    if "forkserver" not in mp.get_all_start_methods():
        return "spawn"
    mp.get_context("forkserver").set_forkserver_preload(list(preload))
    return "forkserver"
