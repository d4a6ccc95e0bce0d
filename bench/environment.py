"""What every stored run records about the software and the machine it ran on."""

from __future__ import annotations

import os
import platform
from functools import cache
from importlib import metadata

from ._report import commit, machine

__all__ = ["PACKAGES", "machine_info", "versions"]

PACKAGES = ("meetingtime", "numpy", "scipy", "networkx", "cvxpy", "qpsolvers", "osqp",
            "clarabel", "proxsuite", "piqp", "daqp", "quadprog", "highspy", "cvxopt", "scs",
            "qpalm", "ecos", "casadi", "pyscipopt", "dask", "distributed")


@cache
def versions() -> dict[str, str]:
    """Installed version of every package a run may use (``None`` if absent)."""
    out = {}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = None
    return out


@cache
def machine_info() -> dict:
    """CPU, cores, BLAS, Python, OS and the git commit of the code."""
    import numpy as np

    blas = ""
    try:
        b = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = f"{b.get('name')} {b.get('version')}"
    except Exception:  # pragma: no cover - older numpy
        pass
    return {"cpu": machine(), "cores": os.cpu_count(), "blas": blas,
            "python": platform.python_version(), "platform": platform.platform(),
            "host": platform.node(), "commit": commit()}
