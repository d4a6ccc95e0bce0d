"""One place that builds an evader by name for a graph (paper §IV-A).

=================  ==================================================================
name               chain
=================  ==================================================================
``rw``             equal-neighbour random walk (its own stationary distribution)
``entropy``        maximum entropy rate with stationary ``π`` (uniform by default);
                   alias ``unpredictable``
``fast``           the fast evader (paper §IV-A): minimal Kemeny constant. With uniform
                   ``π`` on a graph with a Hamiltonian cycle, the tour — a *global*
                   minimiser: every chain with uniform ``π`` has ``K >= (n + 1)/2`` (the
                   union bound, see ``relaxations.bounds``) and a tour attains it. Else the
                   minimum over ``π``-reversible chains (the SDP), which ``solvers``
                   refines over all chains (``solvers.fast_evader``); alias ``kemeny``
``kemeny-reversible``  minimal Kemeny constant over ``π``-reversible chains (the SDP)
``stationary``     the identity chain with distribution ``π`` (corollary of §III)
``tour``           a Hamiltonian tour (a permutation matrix), where the graph has one
=================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from meetingtime import GraphError, UnknownMethodError, random_walk, stationary_distribution
from meetingtime.graphs import as_adjacency

from ._common import check_pi
from .entropy import max_entropy_chain
from .kemeny import min_kemeny_reversible

__all__ = ["EVADERS", "Evader", "hamiltonian_tour", "make_evader"]


@dataclass(frozen=True)
class Evader:
    """An evader model on a graph: its chain ``P``, stationary distribution ``pi``, name."""

    name: str
    P: np.ndarray
    pi: np.ndarray


def hamiltonian_tour(adjacency, *, max_steps: int = 1_000_000) -> np.ndarray:
    """A Hamiltonian cycle as a permutation matrix (``P[v_k, v_{k+1}] = 1``).

    Depth-first search with Warnsdorff's rule (fewest onward moves first) and a step budget.
    Rings and complete graphs take the natural order 0 -> 1 -> ... -> n-1 -> 0 when it is a
    cycle of the graph.

    Raises
    ------
    GraphError
        If the search proves there is none, or gives up after ``max_steps`` steps.
    """
    A = as_adjacency(adjacency, self_loops=False)
    n = A.shape[0]
    np.fill_diagonal(A, False)
    if n == 1:
        return np.ones((1, 1))
    natural = np.arange(n)
    if np.all(A[natural, np.roll(natural, -1)]):
        return _perm(natural)
    nbrs = [np.flatnonzero(A[i]) for i in range(n)]
    path, used, steps = [0], np.zeros(n, bool), 0
    used[0] = True
    stack = [iter(_order(nbrs, 0, used))]
    while stack:
        steps += 1
        if steps > max_steps:
            raise GraphError(f"no Hamiltonian tour found within {max_steps} search steps")
        nxt = next(stack[-1], None)
        if nxt is None:
            stack.pop()
            used[path.pop()] = False
            continue
        used[nxt] = True
        path.append(nxt)
        if len(path) == n:
            if A[nxt, 0]:
                return _perm(np.array(path))
            used[path.pop()] = False
            continue
        stack.append(iter(_order(nbrs, nxt, used)))
    raise GraphError("the graph has no Hamiltonian tour")


def _order(nbrs, v, used):
    free = [int(u) for u in nbrs[v] if not used[u]]
    return sorted(free, key=lambda u: sum(not used[w] for w in nbrs[u]))


def _perm(order: np.ndarray) -> np.ndarray:
    n = order.size
    P = np.zeros((n, n))
    P[order, np.roll(order, -1)] = 1.0
    return P


def _rw(A, pi=None, **_):
    P = random_walk(A)
    if pi is not None:
        raise UnknownMethodError("the rw evader has its own stationary distribution; omit pi")
    return P, stationary_distribution(P)


def _entropy(A, pi=None, **kw):
    pi = check_pi(pi, A.shape[0])
    return max_entropy_chain(A, pi, **kw).P, pi


def _kemeny_reversible(A, pi=None, **kw):
    pi = check_pi(pi, A.shape[0])
    return min_kemeny_reversible(A, pi, **kw).P, pi


def _fast(A, pi=None, **kw):
    n = A.shape[0]
    uniform = pi is None or np.allclose(pi, 1.0 / n, rtol=0, atol=1e-12)
    if uniform and n >= 3:
        try:
            return hamiltonian_tour(A), np.full(n, 1.0 / n)
        except GraphError:
            pass
    return _kemeny_reversible(A, pi, **kw)


def _stationary(A, pi=None, **_):
    return np.eye(A.shape[0]), check_pi(pi, A.shape[0])


def _tour(A, pi=None, **_):
    if pi is not None:
        raise UnknownMethodError("a tour's stationary distribution is uniform; omit pi")
    return hamiltonian_tour(A), np.full(A.shape[0], 1.0 / A.shape[0])


EVADERS: dict[str, Callable] = {
    "rw": _rw, "entropy": _entropy, "unpredictable": _entropy, "kemeny": _fast,
    "fast": _fast, "kemeny-reversible": _kemeny_reversible, "stationary": _stationary,
    "tour": _tour,
}


def make_evader(name: str, adjacency, pi=None, **options) -> Evader:
    """Build the evader ``name`` on the graph (see the module table); ``options`` go to the
    underlying method (e.g. ``solver=`` for ``kemeny``, ``method=`` for ``entropy``)."""
    if name not in EVADERS:
        raise UnknownMethodError(f"unknown evader {name!r}; available: {sorted(EVADERS)}")
    A = as_adjacency(adjacency)
    P, pi = EVADERS[name](A, pi, **options)
    return Evader(name, P, np.asarray(pi, float))


# --- factories for the CLI's --pursuer/--evader (entry-point group meetingtime.models) ---
def entropy_model(A):
    return make_evader("entropy", A).P


def kemeny_model(A):
    return make_evader("kemeny", A).P


def tour_model(A):
    return make_evader("tour", A).P
