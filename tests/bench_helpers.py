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
