"""Shared pieces of the bounds: the result object, incumbents, valid bounds on ``M``,
the Hunter cuts and the instance's automorphism group (for symmetry breaking)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from meetingtime import PursuerProblem

__all__ = ["BoundResult", "automorphisms", "conic_outcome", "finish", "hunter_bound",
           "incumbent_chain", "m_bounds", "union_value"]

CERTIFY_GAP = 1e-4


@dataclass
class BoundResult:
    """A lower bound and what it was compared with.

    Attributes
    ----------
    lower_bound : float
        Valid lower bound on ``min_P F(P)`` over every feasible pursuer.
    upper_bound : float
        Verified objective (core evaluator) of the best pursuer ``P`` known.
    gap : float
        ``(upper - lower) / upper``.
    certified : bool
        ``gap <= 1e-4``: ``P`` is globally optimal to that tolerance.
    status : str
        ``"optimal"`` (the relaxation or SCIP finished), ``"time_limit"``, ...
    """

    method: str
    lower_bound: float
    upper_bound: float = np.inf
    gap: float = np.inf
    certified: bool = False
    status: str = ""
    seconds: float = 0.0
    P: np.ndarray | None = None
    details: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"method": self.method, "lower_bound": self.lower_bound,
                "upper_bound": self.upper_bound, "gap": self.gap, "certified": self.certified,
                "status": self.status, "seconds": self.seconds,
                **{k: v for k, v in self.details.items() if np.isscalar(v)}}


def _verified(problem: PursuerProblem, P) -> float:
    ver = problem.verify(P, tol=1e-8)
    return float(ver.objective) if ver.feasible and np.isfinite(ver.objective) else np.inf


def incumbent_chain(problem: PursuerProblem, P=None) -> tuple[np.ndarray, float]:
    """The given pursuer, or the best of a few cheap feasible ones, with its verified F."""
    cands = []
    if P is not None:
        cands.append(np.asarray(P, float))
    else:
        from ..entropy import max_entropy_chain

        n = problem.n
        cands.append(np.eye(n))  # pi_p is stationary for the identity, always
        R = (problem.P_e.T * problem.pi_e[None, :]) / problem.pi_e[:, None]
        if np.allclose(problem.pi_e, problem.pi_p) and np.all(R[~problem.adjacency] == 0):
            cands.append(R)
        cands.append(max_entropy_chain(problem.adjacency, problem.pi_p).P)
    vals = [_verified(problem, C) for C in cands]
    k = int(np.argmin(vals))
    return cands[k], vals[k]


def union_value(s: float) -> float:
    """``sum_{t>=0} (1 - t s)_+``: ``P(T > 0) = 1`` and ``P(T > t) >= 1 - t s``."""
    if s <= 0:
        return np.inf
    T = int(np.floor(1.0 / s))
    return float(sum(1.0 - t * s for t in range(T + 1)))


def hunter_bound(s: float, q: float) -> float:
    """``1 + sum_{t>=1} (1 - t s + (t - 1) q)_+`` (Hunter's bound with the path tree:
    ``P(T <= t) <= t s - (t - 1) q``, ``q`` = probability of meeting at two consecutive
    steps). Equals :func:`union_value` at ``q = 0``; increasing in ``q``."""
    if s <= 0:
        return np.inf
    if q >= s:  # agents that have met stay together: they meet at time 1 w.p. s, else never
        return np.inf if s < 1 else 1.0
    total, t = 1.0, 1
    while True:
        v = 1.0 - t * s + (t - 1) * q
        if v <= 0:
            return total
        total += v
        t += 1


def m_bounds(problem: PursuerProblem, F_ub: float) -> tuple[np.ndarray, np.ndarray]:
    """Valid bounds on ``M`` at any pursuer with ``F <= F_ub``: ``M >= 1`` and, since
    ``F = sum w_ij M_ij`` with ``sum w = 1``, ``M_ij <= 1 + (F_ub - 1) / w_ij``."""
    W = np.outer(problem.pi_p, problem.pi_e)
    lo = np.ones_like(W)
    with np.errstate(divide="ignore"):
        hi = np.where(W > 0, 1.0 + (F_ub - 1.0) / np.where(W > 0, W, 1.0), np.inf)
    return lo, hi


def automorphisms(problem: PursuerProblem, limit: int = 5000) -> list[np.ndarray]:
    """Node permutations ``sigma`` preserving the graph, ``P_e``, ``pi_p`` and ``pi_e``
    (so ``F(P) = F(P[sigma][:, sigma])`` for every pursuer): the instance's symmetry."""
    import networkx as nx
    from networkx.algorithms.isomorphism import DiGraphMatcher

    A, Pe = problem.adjacency, problem.P_e
    G = nx.DiGraph()
    for i in range(problem.n):
        G.add_node(i, key=(round(problem.pi_p[i], 10), round(problem.pi_e[i], 10),
                           round(Pe[i, i], 10), bool(A[i, i])))
    for i, j in zip(*np.nonzero(A | (Pe > 0)), strict=True):
        if i != j:
            G.add_edge(int(i), int(j), key=(bool(A[i, j]), round(Pe[i, j], 10)))
    gm = DiGraphMatcher(G, G, node_match=lambda a, b: a["key"] == b["key"],
                        edge_match=lambda a, b: a["key"] == b["key"])
    out = []
    for iso in gm.isomorphisms_iter():
        out.append(np.array([iso[i] for i in range(problem.n)]))
        if len(out) >= limit:
            break
    return out


def conic_outcome(status: str, value, F0: float, rel: float) -> tuple[float, str]:
    """Lower bound and status from a relaxation solved by cvxpy (``min F`` with
    ``F <= F0``): infeasible means nothing beats the incumbent (bound ``F0``); an optimal
    value is rounded down by ``rel`` (the solver's relative accuracy: a dual bound would be
    rigorous, the primal value is accurate to that, which the reports state)."""
    if status in ("infeasible", "infeasible_inaccurate"):
        return F0, "infeasible: nothing beats the incumbent"
    if status in ("optimal", "optimal_inaccurate") and value is not None:
        return float(value) * (1 - rel), status
    return -np.inf, status


def finish(problem: PursuerProblem, res: BoundResult) -> BoundResult:
    """Check the incumbent independently and compute the gap."""
    if res.P is not None:
        res.upper_bound = min(res.upper_bound, _verified(problem, res.P))
    ub, lb = res.upper_bound, res.lower_bound
    res.gap = float((ub - lb) / abs(ub)) if np.isfinite(ub) and np.isfinite(lb) else np.inf
    if lb > ub * (1 + 1e-7) and np.isfinite(ub):
        res.status += " (lower bound above a verified objective: numerical error)"
    # a conic solver's "inaccurate" optimum is not a certificate
    res.certified = bool(res.gap <= CERTIFY_GAP) and "inaccurate" not in res.status
    return res


class Clock:
    def __init__(self):
        self.t0 = time.perf_counter()

    def __call__(self) -> float:
        return time.perf_counter() - self.t0
