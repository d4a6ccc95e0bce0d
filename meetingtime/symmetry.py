r"""Symmetries of the pursuer problem's landscape: maps of ``P_p`` that leave ``F`` unchanged.

``F(P_p) = (π_e ⊗ π_p)^T vec(M)`` is the mean meeting time of the product chain started
from its stationary distribution ``π_p ⊗ π_e``, ``F = Σ_{t>=0} Pr(X_s ≠ Y_s, 1 <= s <= t)``.
Two maps of the pursuer leave it unchanged:

* **Relabelling** by a graph automorphism ``g`` that fixes ``P_e``, ``π_e`` and ``π_p``
  (``P_e[g(u), g(v)] = P_e[u, v]``): ``P_p ↦ P_p[g, g]`` relabels every meeting time.
* **Time reversal** ``P_p ↦ P_p^* = Π_p^{-1} P_p^T Π_p`` together with the evader's,
  ``P_e ↦ P_e^*``: the event "no meeting at times ``1..t``" of a *stationary* pair of
  chains has the same probability for the time-reversed pair (reverse the path of length
  ``t + 1`` and shift by one step, which stationarity allows).  So
  ``F(P_p, P_e) = F(P_p^*, P_e^*)``: for a reversible evader ``F(P_p) = F(P_p^*)``, and in
  general ``g ∘ reversal`` is a symmetry when ``g`` maps ``P_e^*`` to ``P_e``.

On the edge variables both are *permutations with positive scales*,
``(T x)_e = c_e x_{σ(e)}``: relabelling ``σ(u, v) = (g(u), g(v))``, ``c = 1``; reversal
composed with ``g``: ``σ(u, v) = (g(v), g(u))``, ``c_{uv} = π_p(v) / π_p(u)`` (the flows
``F = Π_p P_p`` are transposed and relabelled).  ``T`` maps the feasible polytope onto
itself (row sums and stationarity of ``π_p`` are exchanged or relabelled), so for an
involution (``T^2 = I``) the average ``(x + T x) / 2`` of a feasible point is feasible and
fixed by ``T``.  Since ``F(T x) = F(x)``, ``T^T ∇F(x) = ∇F(x)`` on the fixed subspace,
and a first-order point of the problem restricted to ``Fix(T)`` is one of the whole problem
(a descent direction ``d`` gives the symmetric descent direction ``(d + T d) / 2``).

``meetingtime bench symmetry`` measures what symmetric starts
and searches restricted to a fixed subspace (``design_pursuer(..., symmetry=T)``, half the
variables for an involution without fixed edges) find on grids, and which symmetries fix the
best minima found.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .chains import time_reversal
from .errors import InvalidOptionError

__all__ = ["EdgeSymmetry", "class_members", "landscape_symmetries", "relabellings",
           "symmetry_classes"]


@dataclass(frozen=True, eq=False)
class EdgeSymmetry:
    """An involution ``(T x)_e = scale_e · x_{sigma(e)}`` of the edge variables with
    ``F(T x) = F(x)`` (module docstring).

    Attributes
    ----------
    perm : ndarray of int
        The node automorphism ``g`` (``perm[u] = g(u)``, an involution).
    reversal : bool
        Whether ``T`` composes ``g`` with time reversal.
    sigma, scale : ndarray
        The edge map and its positive scales.
    name : str
        A short description (``"g3+reversal"``: the automorphism's index and kind).
    """

    perm: np.ndarray
    reversal: bool
    sigma: np.ndarray
    scale: np.ndarray
    name: str

    def apply(self, x: np.ndarray) -> np.ndarray:
        """``T x``."""
        return self.scale * np.asarray(x, float)[self.sigma]

    def symmetrize(self, x: np.ndarray) -> np.ndarray:
        """``(x + T x) / 2``: feasible if ``x`` is, and fixed by ``T``."""
        x = np.asarray(x, float)
        return 0.5 * (x + self.apply(x))

    def asymmetry(self, x: np.ndarray) -> float:
        """``max |x - T x|``."""
        x = np.asarray(x, float)
        return float(np.abs(x - self.apply(x)).max())

    @cached_property
    def basis(self) -> sp.csr_array:
        """``S`` (``m x k``, one positive entry per row) with ``Fix(T) = {S z}``: one column
        per orbit ``{e, σ(e)}``, ``x_e = z`` at its representative (the smaller index) and
        ``x_{σ(e)} = x_e / c_e``; ``x >= 0`` exactly when ``z >= 0``."""
        m = self.sigma.size
        rep = np.minimum(np.arange(m), self.sigma)
        reps, col = np.unique(rep, return_inverse=True)
        vals = np.where(np.arange(m) == rep, 1.0, 1.0 / self.scale[rep])
        return sp.csr_array((vals, (np.arange(m), col)), shape=(m, reps.size))

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        """``z`` with ``S z = x`` for a fixed point ``x`` (its representatives' values)."""
        m = self.sigma.size
        rep = np.minimum(np.arange(m), self.sigma)
        return np.asarray(x, float)[np.unique(rep)]

    @property
    def fixed_nodes(self) -> int:
        return int((self.perm == np.arange(self.perm.size)).sum())


def _automorphisms(adjacency: np.ndarray, labels: np.ndarray, limit: int):
    """Automorphisms of the directed graph (self-loops dropped) preserving ``labels``,
    at most ``limit`` of them (networkx's VF2)."""
    import networkx as nx
    from networkx.algorithms.isomorphism import DiGraphMatcher

    n = adjacency.shape[0]
    G = nx.DiGraph()
    for u in range(n):
        G.add_node(u, label=labels[u])
    r, c = np.nonzero(adjacency & ~np.eye(n, dtype=bool))
    G.add_edges_from(zip(r.tolist(), c.tolist(), strict=True))
    matcher = DiGraphMatcher(G, G, node_match=lambda a, b: a["label"] == b["label"])
    out = []
    for mapping in matcher.isomorphisms_iter():
        out.append(np.fromiter((mapping[u] for u in range(n)), int, n))
        if len(out) >= limit:
            break
    return out


def _labels(problem, limit: int, tol: float) -> np.ndarray:
    """Node labels for the automorphism search: nodes may only map to nodes with the same
    values of ``π_p`` and ``π_e`` (to ``tol``); the options checked here once."""
    if not (isinstance(limit, int | np.integer) and limit >= 1):
        raise InvalidOptionError(f"limit must be a positive integer, not {limit!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise InvalidOptionError(f"tol must be a positive number, not {tol!r}")
    key = np.round(np.c_[problem.pi_p, problem.pi_e] / tol).astype(np.int64)
    return np.unique(key, axis=0, return_inverse=True)[1].ravel()


def landscape_symmetries(problem, limit: int = 10_000, tol: float = 1e-12) -> list[EdgeSymmetry]:
    """Every involutive symmetry ``T`` of ``problem``'s objective (module docstring):
    ``g`` and ``g ∘ reversal`` for the graph automorphisms ``g`` with ``g^2 = id`` that fix
    ``π_p``, ``π_e`` and map ``P_e`` (plain) or ``P_e^*`` (with reversal) to ``P_e``.  The
    identity is left out; reversal alone is included when ``P_e`` is reversible.

    Parameters
    ----------
    problem : PursuerProblem
    limit : int
        At most this many automorphisms are enumerated (complete graphs have ``n!``).
    tol : float
        Tolerance of the entrywise comparisons of ``P_e`` and the distributions.
    """
    labels = _labels(problem, limit, tol)
    A, P_e = problem.adjacency, problem.P_e
    pi_p, pi_e = problem.pi_p, problem.pi_e
    n = problem.n
    R_e = time_reversal(P_e, pi_e)
    idx = -np.ones((n, n), dtype=np.int64)
    idx[problem.rows, problem.cols] = np.arange(problem.m)
    out = []
    ident = np.arange(n)
    for j, g in enumerate(_automorphisms(A, labels, limit)):
        if not np.array_equal(g[g], ident):
            continue
        for rev in (False, True):
            if not rev and np.array_equal(g, ident):
                continue
            target = R_e if rev else P_e
            if np.abs(target[np.ix_(g, g)] - P_e).max() > tol:
                continue
            r, c = problem.rows, problem.cols
            if rev:
                sigma = idx[g[c], g[r]]
                scale = pi_p[c] / pi_p[r]
            else:
                sigma = idx[g[r], g[c]]
                scale = np.ones(problem.m)
            if (sigma < 0).any():  # not an edge map (a directed graph's reversal)
                continue
            kind = "reversal" if np.array_equal(g, ident) else \
                f"g{j}+reversal" if rev else f"g{j}"
            out.append(EdgeSymmetry(g, rev, sigma, scale, kind))
    return out


def relabellings(problem, limit: int = 10_000, tol: float = 1e-12) -> list[np.ndarray]:
    """The graph automorphisms ``g`` (as ``perm[u] = g(u)``, identity included) that fix
    ``π_p``, ``π_e`` and ``P_e``: the relabelling symmetries, a group (up to ``limit``)."""
    labels = _labels(problem, limit, tol)
    P_e = problem.P_e
    return [h for h in _automorphisms(problem.adjacency, labels, limit)
            if np.abs(P_e[np.ix_(h, h)] - P_e).max() <= tol]


def _conjugates(sym: EdgeSymmetry, group) -> set:
    return {(sym.reversal, tuple(h[sym.perm[np.argsort(h)]])) for h in group}


def symmetry_classes(problem, symmetries: list[EdgeSymmetry] | None = None,
                     limit: int = 10_000, group: list[np.ndarray] | None = None
                     ) -> list[EdgeSymmetry]:
    """One representative per conjugacy class: ``T`` and ``h T h^{-1}`` (``h`` a relabelling
    symmetry, :func:`relabellings`; pass ``group`` to reuse it) give the same restricted
    landscapes up to relabelling."""
    syms = landscape_symmetries(problem, limit) if symmetries is None else symmetries
    group = relabellings(problem, limit) if group is None else group
    seen, reps = set(), []
    for s in syms:
        conj = _conjugates(s, group)
        if not conj & seen:
            reps.append(s)
        seen |= conj
    return reps


def class_members(problem, rep: EdgeSymmetry, symmetries: list[EdgeSymmetry] | None = None,
                  limit: int = 10_000, group: list[np.ndarray] | None = None
                  ) -> list[EdgeSymmetry]:
    """The symmetries conjugate to ``rep`` (``rep`` among them)."""
    syms = landscape_symmetries(problem, limit) if symmetries is None else symmetries
    group = relabellings(problem, limit) if group is None else group
    conj = _conjugates(rep, group)
    return [s for s in syms if (s.reversal, tuple(s.perm)) in conj]
