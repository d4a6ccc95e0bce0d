"""Module-level functions for the isolated-run tests (spawned processes import them)."""

import os
import time


def ok(x):
    return {"value": x * 2}


def hang():
    time.sleep(60)
    return {}


def crash():
    os._exit(3)


def boom():
    raise MemoryError("simulated")


# --- fake design methods for the harness tests: (problem, x0, settings, time_limit) ----------

def honest(problem, x0, settings, time_limit):
    """Returns the common start (feasible) and claims success."""
    return {"P": problem.to_matrix(x0), "found": True, "status": "converged"}


def slow(problem, x0, settings, time_limit):
    time.sleep(0.4)
    return honest(problem, x0, settings, time_limit)


def liar(problem, x0, settings, time_limit):
    """Claims success for a chain with a better objective than any feasible one could have
    here: rows that do not sum to one."""
    P = problem.to_matrix(x0) * 0.5
    return {"P": P, "found": True, "status": "converged", "objective": 1.0}


def hang_method(problem, x0, settings, time_limit):
    time.sleep(3600)


def segfault_method(problem, x0, settings, time_limit):
    import ctypes

    ctypes.string_at(0)  # reads address 0: SIGSEGV


def drop_column(src, dst, column: str) -> None:
    """Write the CSV ``src`` to ``dst`` without ``column``: an older report's CSV."""
    import csv

    with open(src) as fh:
        rows = [{k: v for k, v in r.items() if k != column} for r in csv.DictReader(fh)]
    with open(dst, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def hang_with_a_helper(pid_file: str):
    """Start a helper process (as a solver or a worker pool would), then hang."""
    import subprocess
    import time

    helper = subprocess.Popen(["sleep", "300"])
    with open(pid_file, "w") as f:
        f.write(str(helper.pid))
    time.sleep(300)
