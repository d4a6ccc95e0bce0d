"""The union (Kac) bound: started from ``pi_p x pi_e``, both walkers are stationary at every
step, so they coincide at step ``t`` with probability ``s = pi_p^T pi_e`` and
``P(T <= t) <= t s``; hence ``F >= sum_{t>=0} (1 - t s)_+`` (``= (n + 1)/2`` for uniform
``pi``). Valid for every pursuer with stationary ``pi_p``, including those with infinite
meeting times. Tight for the paper's fast-evader instances (a stationary pursuer against a
tour attains it)."""

from __future__ import annotations

import numpy as np

from ._common import BoundResult, Clock, union_value

NAME = "union"
REQUIRES = ""


def available() -> bool:
    return True


def bound(problem, *, P0, F0, time_limit=None, **_) -> BoundResult:
    clock = Clock()
    s = float(problem.pi_p @ problem.pi_e)
    return BoundResult(NAME, union_value(s), F0, status="optimal", seconds=clock(), P=P0,
                       details={"s": s})


__all__ = ["NAME", "available", "bound", "np"]
