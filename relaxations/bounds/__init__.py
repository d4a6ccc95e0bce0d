"""Lower bounds on Problem 1 and global certificates: how good can any pursuer be?

One module per method, one signature ``bound(problem, *, incumbent, time_limit, **options)
-> BoundResult`` and a registry (like :mod:`solvers.qp`):

==============  ===========================================================================
method          lower bound on ``min_P F(P)``
==============  ===========================================================================
``union``       Kac/union bound ``sum_{t>=0} (1 - t s)_+``, ``s = pi_p^T pi_e`` (closed form)
``hunter``      Hunter's (tree Bonferroni) bound on the capture time with the consecutive-
                meeting probability ``q(P)``, minimised over pursuers by an LP (ours; beats
                the union bound whenever the evader cannot be avoided once met)
``mccormick``   McCormick relaxation of the bilinear meeting-time system (``m n`` products
                ``x_e Y[k, j]``) with the stationarity RLT products, Hunter cuts, M bounds
``rlt``         level-1 RLT: products ``x_e M_v`` (``m n^2``) with every equality times every
                ``M_v`` and the bound factors (cvxpy + HiGHS); proves the complete-graph lemma
``rlt-obbt``    the RLT bound after optimisation-based bound tightening of ``M``
``shor``        Shor SDP relaxation of the same bilinear system with the RLT products (cvxpy)
``scip``        global solve of the bilinear program by SCIP (spatial branch and bound) on
                the RLT formulation with Hunter cuts, symmetry breaking, bounds on ``M``
                tightened by OBBT and the incumbent: best solution, proven bound and gap
                (pyscipopt, optional)
==============  ===========================================================================

:func:`lower_bound` dispatches; every result says which pursuer it was compared with
(``upper_bound``: an incumbent's *verified* objective) and the relative ``gap``.
"""

from __future__ import annotations

import inspect
from types import ModuleType

from meetingtime import InvalidOptionError, PursuerProblem, UnknownMethodError

from . import hunter, mccormick, rlt, rlt_obbt, scip, shor, union
from ._common import BoundResult, finish, incumbent_chain

__all__ = ["BOUND_METHODS", "BoundResult", "available_bound_methods", "lower_bound"]

BOUND_METHODS: dict[str, ModuleType] = {m.NAME: m for m in (union, hunter, mccormick, rlt,
                                                             rlt_obbt, shor, scip)}


def available_bound_methods() -> list[str]:
    """Methods usable here (``scip`` needs pyscipopt)."""
    return [k for k, m in BOUND_METHODS.items() if m.available()]


def lower_bound(problem: PursuerProblem, method: str = "hunter", *, incumbent=None,
                time_limit: float | None = None, **options) -> BoundResult:
    """A lower bound on the optimal mean meeting time of ``problem``.

    Parameters
    ----------
    problem : PursuerProblem
    method : str
        One of :data:`BOUND_METHODS` (see the module docstring).
    incumbent : array_like, optional
        A feasible pursuer (e.g. the SQP optimum); its verified objective is the upper
        bound, it tightens the bounds on ``M`` of the relaxations and seeds SCIP. Default:
        the best of the identity, the evader's reversal and the max-entropy chain.
    time_limit : float, optional
        Seconds (SCIP and the conic solvers).

    Returns
    -------
    BoundResult
        ``lower_bound``, ``upper_bound`` (verified), ``gap``, ``P`` (best pursuer known),
        ``certified`` (gap <= 1e-4), ``status``, ``seconds``.
    """
    if method not in BOUND_METHODS:
        raise UnknownMethodError(f"unknown bound method {method!r}; available: "
                                 f"{list(BOUND_METHODS)}")
    mod = BOUND_METHODS[method]
    if not mod.available():
        raise UnknownMethodError(f"bound method {method!r} needs {mod.REQUIRES}")
    _check_options(mod, method, options)
    P0, F0 = incumbent_chain(problem, incumbent)
    return finish(problem, mod.bound(problem, P0=P0, F0=F0, time_limit=time_limit, **options))


def _check_options(mod, method: str, options: dict) -> None:
    """An option the method does not take is an error, never silently ignored."""
    takes = {k for k, v in inspect.signature(mod.bound).parameters.items()
             if v.kind is v.KEYWORD_ONLY and k not in ("P0", "F0", "time_limit")}
    unknown = sorted(set(options) - takes)
    if unknown:
        raise InvalidOptionError(f"bound method {method!r} has no option "
                                 f"{', '.join(unknown)}; its options: "
                                 f"{', '.join(sorted(takes)) or 'none'}")
