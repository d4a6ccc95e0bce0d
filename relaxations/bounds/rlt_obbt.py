"""The RLT bound after optimisation-based bound tightening of ``M`` (:func:`.rlt.obbt`):
``min``/``max`` of every ``M_v`` over the RLT polytope, envelopes rebuilt, repeated until
the bound on ``F`` stalls (within the time limit, default 60 s)."""

from __future__ import annotations

from . import rlt

NAME = "rlt-obbt"
REQUIRES = "cvxpy"


def available() -> bool:
    return True


def bound(problem, *, P0, F0, time_limit=None, obbt_rounds: int = 50,
          solver: str | None = None, symmetry: bool = True, **_):
    """:func:`.rlt.bound` with ``obbt_rounds`` rounds of tightening (at most; it stops
    when the bound stalls) within ``time_limit`` (default 60 s)."""
    res = rlt.bound(problem, P0=P0, F0=F0, time_limit=time_limit or 60.0,
                    obbt_rounds=obbt_rounds, solver=solver, symmetry=symmetry)
    res.method = NAME
    return res
