"""Executors: where the isolated runs of a sweep execute. Both yield finished rows to the
sweep, which writes them to the one store; neither ever writes results itself.

- :class:`LocalExecutor`: ``jobs`` runs at a time on this machine, each in its own process
  (forked from a preloaded forkserver) with a hard wall-clock limit.
- :class:`DaskExecutor`: the same isolated run submitted as a task (all at once, so a
  sweep claims its runs as it submits them) to a
  ``distributed`` cluster (an existing scheduler address, or a ``LocalCluster`` of ``n``
  worker processes). Workers are started non-daemonic so that each task can start its own
  child process (``distributed.worker.daemon = False``; remote workers need the same
  setting: ``DASK_DISTRIBUTED__WORKER__DAEMON=False``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

from .isolate import forkserver_context, run_isolated

__all__ = ["DaskExecutor", "LocalExecutor", "execute_task"]

def grace(limit: float) -> float:
    """Seconds past the method's own time limit before its process is killed: time for a
    method to notice the limit and return its best point (30 s at most)."""
    return min(30.0, 2.0 + limit)


def _child(kind: str, instance: dict, method: str, settings: dict, seed: int,
           time_limit: float) -> dict:
    import os
    import sys
    import tempfile
    import warnings

    from .kinds import RUNNERS

    # the solvers' own printing (C-level banners too) goes to a file kept with the run, not
    # to the sweep's terminal; so do warnings
    log = tempfile.TemporaryFile()
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log.fileno(), 1)
    os.dup2(log.fileno(), 2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = RUNNERS[kind](instance, method, settings, seed, time_limit)
    if caught:
        out["warnings"] = sorted({f"{w.category.__name__}: {w.message}"[:300] for w in caught})
    sys.stdout.flush()
    sys.stderr.flush()
    log.seek(0)
    text = log.read().decode(errors="replace")
    if text.strip():
        out["output"] = text[-2000:]
    return out


def execute_task(task: dict, context: str = "spawn") -> dict:
    """Run one task (a dict with kind, instance, method, settings, seed, time_limit) in its
    own process; returns the task with the run's outcome (``status`` ok/timeout/crash)."""
    limit = float(task["time_limit"])
    out = run_isolated(_child, task["kind"], task["instance"], task["method"],
                       task["settings"], task["seed"], limit, time_limit=limit + grace(limit),
                       context=context)
    return {**task, **out}


def _dask_task(task: dict) -> dict:
    return execute_task(task, "spawn")


class LocalExecutor:
    name = "local"

    def __init__(self, jobs: int = 1, context: str | None = None):
        self.jobs = max(1, int(jobs))
        self.context = context or forkserver_context()

    def map(self, tasks: Iterable[dict]) -> Iterator[dict]:
        """Run the tasks, ``jobs`` at a time; a task is taken from ``tasks`` only when a
        slot is free (the sweep claims it then, just before it starts)."""
        pool = ThreadPoolExecutor(self.jobs)
        it = iter(tasks)
        running = set()
        try:
            while True:
                while len(running) < self.jobs:
                    task = next(it, None)
                    if task is None:
                        break
                    running.add(pool.submit(execute_task, task, self.context))
                if not running:
                    return
                done, running = wait(running, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        finally:
            for f in running:
                f.cancel()
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        pass


class DaskExecutor:
    name = "dask"

    def __init__(self, scheduler: str | None = None, n_workers: int = 2):
        import dask
        from distributed import Client, LocalCluster

        self._cluster = None
        with dask.config.set({"distributed.worker.daemon": False}):
            if scheduler:
                self.client = Client(scheduler)
            else:
                self._cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                             processes=True, dashboard_address=None)
                self.client = Client(self._cluster)

    def map(self, tasks: Iterable[dict]) -> Iterator[dict]:
        from distributed import as_completed as dask_completed

        futs = [self.client.submit(_dask_task, t, pure=False) for t in tasks]
        try:
            for f in dask_completed(futs):
                yield f.result()
        finally:
            self.client.cancel(futs)

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
