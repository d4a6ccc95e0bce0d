"""The RLT bound after optimisation-based bound tightening of ``M`` (:func:`.rlt.obbt`):
``min``/``max`` of every ``M_v`` over the RLT polytope, envelopes rebuilt, repeated until
the bound on ``F`` stalls (within the time limit, default 60 s)."""

from __future__ import annotations

from . import rlt

NAME = "rlt-obbt"
REQUIRES = "cvxpy"


def available() -> bool:
    return True


def bound(problem, *, P0, F0, time_limit=None, **options):
    res = rlt.bound(problem, P0=P0, F0=F0, time_limit=time_limit or 60.0,
                    obbt_rounds=options.pop("obbt_rounds", 50), **options)
    res.method = NAME
    return res
