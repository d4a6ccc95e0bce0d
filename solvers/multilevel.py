r"""Coarse-to-fine starts on grids: a pursuer of the ``k x l`` grid prolonged to the
``f k x f l`` grid.

The local minima of Problem 1 on the grids are circulations of flow (``solvers.hopping``);
a coarse grid's minimum is cheap to find (a local solve takes a second on the 8 x 8 grid,
minutes on the 20 x 20 one).  The prolongation keeps the
coarse circulation and lets the fine local solve refine it (the multigrid idea of a coarse
solution as the fine start).  Node ``(r, c)`` of the fine grid lies in block
``(r // f, c // f)``.  In flow coordinates ``F_c = Π_c P_c`` of the coarse chain,

    W_uv = F_c(B, B') / f                 u in B, v in B' a neighbour block, (u, v) an edge
                                          crossing their common boundary (f such edges),
    W_uv = F_c(B, B) / (number of edges   u, v in the same block B (self-loops included),
           within B)

then ``W + ε F_0`` (``F_0``: the flows of a random feasible chain of the fine problem, or of
its max-entropy chain; every edge positive, and the random one breaks the symmetry that a
symmetric coarse chain would pass on) is Sinkhorn-scaled to row and column sums ``π_p`` of
the fine problem (``restore_feasibility``), which gives a feasible chain on the fine grid.

Measured by ``meetingtime bench multilevel``: no lower minima than random starts (a
negative result, ``docs/search.md``).
"""

from __future__ import annotations

import numpy as np

from meetingtime import PursuerProblem
from meetingtime.errors import DimensionMismatchError, GraphError, InvalidOptionError

from .result import restore_feasibility

__all__ = ["prolong_grid_flows", "prolong_grid_start"]


def _node(r: int, c: int, cols: int) -> int:
    return r * cols + c  # meetingtime.graphs.grid's numbering


def prolong_grid_flows(F_c: np.ndarray, rows: int, cols: int, factor: int = 2) -> np.ndarray:
    """Flows ``W`` on the ``factor * rows x factor * cols`` grid from the flows ``F_c`` of a
    chain on the ``rows x cols`` grid (the module docstring's formula, before balancing).

    Parameters
    ----------
    F_c : ndarray, shape (rows * cols, rows * cols)
        Coarse flows ``F_c[B, B'] = π(B) P(B, B')``, nonzero only on grid edges and self-loops.
    rows, cols : int
        The coarse grid (node ``r * cols + c``, as :func:`meetingtime.graphs.grid`).
    factor : int
        Blocks of ``factor x factor`` fine nodes per coarse node.
    """
    F_c = np.asarray(F_c, dtype=float)
    n_c = rows * cols
    if F_c.shape != (n_c, n_c):
        raise DimensionMismatchError(f"coarse flows have shape {F_c.shape}, the {rows} x {cols} "
                                f"grid has {n_c} nodes")
    if int(factor) != factor or factor < 1:
        raise InvalidOptionError(f"factor must be a positive integer, got {factor!r}")
    f = int(factor)
    R, C = f * rows, f * cols
    W = np.zeros((R * C, R * C))
    for br in range(rows):
        for bc in range(cols):
            B = _node(br, bc, cols)
            # within the block: self-loops and the fine grid edges inside it
            inside = [(u, u) for u in _block(br, bc, f, C)]
            for r in range(f * br, f * br + f):
                for c in range(f * bc, f * bc + f):
                    for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                        rr, cc = r + dr, c + dc
                        if f * br <= rr < f * br + f and f * bc <= cc < f * bc + f:
                            inside.append((_node(r, c, C), _node(rr, cc, C)))
            for u, v in inside:
                W[u, v] += F_c[B, B] / len(inside)
            # across each boundary with a neighbour block: f parallel edges
            for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                nr, nc = br + dr, bc + dc
                if not (0 <= nr < rows and 0 <= nc < cols):
                    continue
                B2 = _node(nr, nc, cols)
                for s in range(f):
                    if dr == 0:  # horizontal neighbour: one edge per fine row of the block
                        r = f * br + s
                        c = f * bc + (f - 1 if dc == 1 else 0)
                    else:  # vertical neighbour: one edge per fine column
                        c = f * bc + s
                        r = f * br + (f - 1 if dr == 1 else 0)
                    W[_node(r, c, C), _node(r + dr, c + dc, C)] += F_c[B, B2] / f
    return W


def _block(br: int, bc: int, f: int, C: int) -> list[int]:
    return [_node(r, c, C) for r in range(f * br, f * br + f) for c in range(f * bc, f * bc + f)]


def prolong_grid_start(problem: PursuerProblem, P_c: np.ndarray, pi_c: np.ndarray,
                       rows: int, cols: int, factor: int = 2,
                       epsilon: float = 0.05, seed: int | None = None) -> np.ndarray:
    """A feasible start (edge vector) for ``problem``, a ``factor * rows x factor * cols``
    grid, from the chain ``P_c`` with stationary ``pi_c`` on the ``rows x cols`` grid.

    ``W`` of :func:`prolong_grid_flows` plus ``epsilon`` times the flows of
    ``problem.random_feasible(seed)`` (the max-entropy chain's with ``seed=None``), both
    normalised to total flow 1 so that every edge is positive, balanced to ``π_p`` by
    Sinkhorn scaling.
    """
    from meetingtime.relaxations import max_entropy_chain

    R, C = factor * rows, factor * cols
    if problem.n != R * C:
        raise DimensionMismatchError(f"the problem has {problem.n} nodes, the {R} x {C} grid "
                                f"{R * C}")
    W = prolong_grid_flows(np.asarray(pi_c)[:, None] * np.asarray(P_c), rows, cols, factor)
    if np.any(W[~problem.adjacency] != 0):
        raise GraphError(f"the problem's graph is not the {R} x {C} grid")
    if not epsilon > 0:
        raise InvalidOptionError(f"epsilon must be positive (every edge positive), got {epsilon!r}")
    pi = problem.pi_p
    P_0 = (max_entropy_chain(problem.adjacency, pi).P if seed is None
           else problem.to_matrix(problem.random_feasible(seed)))
    F_0 = pi[:, None] * P_0
    W = W / W.sum() + epsilon * F_0 / F_0.sum()
    return restore_feasibility(problem, problem.from_matrix(W / W.sum(1, keepdims=True)),
                               iters=100_000)
