r"""Structured starts for the square grid: alternating annuli of circulation, and folded.

The good minima of Problem 1 on the grids are circulations: most nodes send most of their
mass one way, along lanes a few nodes wide, and neighbouring lanes flow in opposite
directions (``meetingtime design ... --save P.csv`` and a look at ``argmax`` of each row of
the best 20 x 20 chains).  The *annuli* start builds such a chain directly.  On the
``k x k`` grid (node ``r k + c``) the node ``(r, c)`` lies on the square ring

    d(r, c) = min(r, c, k - 1 - r, k - 1 - c),        d = 0, ..., ⌈k/2⌉ - 1

(``d = 0`` the boundary).  A composition ``parts = (w_1, w_2, ...)`` of the ``⌈k/2⌉``
rings groups them, from the outside in, into bands of ``w_1, w_2, ...`` consecutive rings;
every node of an even band (the first, the third, ...) sends the weight ``ω`` to its
successor along its ring counter-clockwise, of an odd band clockwise, and ``1 - ω``
uniformly to its neighbours and itself (so every edge is positive).  Its flows
``F = Π_p P`` are then balanced to row and column sums ``π_p``
(:func:`solvers.result.restore_feasibility`), which makes it a feasible point of Problem 1
for any ``π_p`` on the grid.  A node alone on the innermost ring (odd ``k``) has no
successor and only the uniform part.

:func:`annuli_compositions` lists the compositions whose bands are ``min(widths)`` to
``max(widths)`` rings wide, the innermost band allowed narrower (what is left over), and
:func:`annuli_starts` their chains — the start library of
``design_pursuer(..., patterns="annuli")``.

On the 20 x 20 grid against the RW evader a local solve from the split ``(4, 4, 2)`` ended
lower than any search from random starts had, and the best known minima come from this
library and the folded one (``docs/search.md``).

*Folded annuli* (:func:`folded_starts`, ``patterns="folded"``, even ``k``).  The direction
field of the best 20 x 20 minima (each node's most likely successor,
:func:`solvers.relink.direction_field`) is a cover of the grid by a few long cycles, not by
concentric rings: the two outer bands of four rings form one ribbon of four lanes folded back
on itself on the right side, so that ring ``i`` and ring ``7 - i`` are one cycle, and the
inner band of two rings is filled by two nested tongues of rings 6 and 7 dipping down from
the top.  :func:`folded_successors` builds that field for bands ``(w, w, m)`` on any even
grid, the fold with or without the tongues; the chain is built from it as the annuli start
is (``ω`` on the successor).  The geometry was read off the best known chain, so at
20 x 20 the start ``folded-tongues:4-4-2`` has its field at every node (a test); the other
grids are out of sample (``meetingtime bench basins`` compares the two libraries).
:func:`field_start` builds the same kind of start from any chain's field.
"""

from __future__ import annotations

import math

import numpy as np

from meetingtime import InvalidOptionError, PursuerProblem, graphs

from .result import restore_feasibility

__all__ = ["PATTERNS", "annuli_compositions", "annuli_start", "annuli_starts",
           "annuli_successors", "field_start", "folded_compositions", "folded_start",
           "folded_starts", "folded_successors", "grid_side", "pattern_starts"]

DEFAULT_WIDTHS = (3, 4, 5)


def grid_side(adjacency: np.ndarray) -> int | None:
    """``k`` if ``adjacency`` is the ``k x k`` grid of :func:`meetingtime.graphs.grid`
    (self-loops, node ``r k + c``), else ``None``."""
    n = adjacency.shape[0]
    k = math.isqrt(n)
    if k * k != n or k < 2:
        return None
    return k if np.array_equal(np.asarray(adjacency, bool), graphs.grid(k, k)) else None


def _annuli_side(problem: PursuerProblem) -> int:
    """``k`` of ``problem``'s ``k x k`` grid; :class:`InvalidOptionError` for any other graph."""
    k = grid_side(problem.adjacency)
    if k is None:
        raise InvalidOptionError("the annuli starts are for the square k x k grid "
                                 "(meetingtime.graphs.grid(k, k))")
    return k


def _ring_step(r: int, c: int, k: int) -> tuple[int, int]:
    """The counter-clockwise step ``(dr, dc)`` of ``(r, c)`` along its ring (``(0, 0)`` for
    the centre of an odd grid): left along the top side, down the left side, right along
    the bottom, up the right side."""
    d = min(r, c, k - 1 - r, k - 1 - c)
    lo, hi = d, k - 1 - d
    if lo == hi:
        return 0, 0
    if r == lo and c > lo:
        return 0, -1
    if c == lo and r < hi:
        return 1, 0
    if r == hi and c < hi:
        return 0, 1
    return -1, 0


def _check_weight(weight: float) -> None:
    if not 0.0 < float(weight) < 1.0:
        raise InvalidOptionError(f"weight must lie in (0, 1), not {weight!r}")


def _successor_start(problem: PursuerProblem, sigma: np.ndarray, weight: float) -> np.ndarray:
    """``ω`` on each node's successor ``sigma[u]`` (an edge or the self-loop), ``1 - ω``
    uniformly on its neighbours and itself, the flows balanced to ``π_p``: an edge vector."""
    A = np.asarray(problem.adjacency, bool)
    n = A.shape[0]
    Q = np.where(A, (1.0 - weight) / A.sum(axis=1, keepdims=True), 0.0)
    Q[np.arange(n), sigma] += weight
    return restore_feasibility(problem, problem.from_matrix(Q), iters=100_000)


def _check_parts(parts, k: int) -> tuple[int, ...]:
    rings = (k + 1) // 2
    parts = tuple(int(w) for w in parts)
    if any(w < 1 for w in parts) or sum(parts) != rings:
        raise InvalidOptionError(f"parts must be positive band widths summing to the "
                                 f"{rings} rings of the {k} x {k} grid, not {parts!r}")
    return parts


def annuli_successors(k: int, parts) -> np.ndarray:
    """``σ[r k + c]``, the successor of ``(r, c)`` along its ring in the annuli start of
    the bands ``parts``: counter-clockwise in the even bands, clockwise in the odd ones,
    itself for the centre of an odd grid."""
    parts = _check_parts(parts, k)
    band = np.repeat(np.arange(len(parts)), parts)
    sigma = np.empty(k * k, dtype=int)
    for r in range(k):
        for c in range(k):
            if band[min(r, c, k - 1 - r, k - 1 - c)] % 2 == 0:
                dr, dc = _ring_step(r, c, k)
            else:  # clockwise: the counter-clockwise step of the mirror image (c, r)
                dc, dr = _ring_step(c, r, k)
            sigma[r * k + c] = (r + dr) * k + (c + dc)
    return sigma


def annuli_start(problem: PursuerProblem, parts, weight: float = 0.85) -> np.ndarray:
    """The annuli start (module docstring) as an edge vector of ``problem``.

    Parameters
    ----------
    parts : sequence of int
        Band widths in rings, from the boundary in, summing to ``⌈k/2⌉``.
    weight : float
        ``ω``, the weight on the successor along the ring, ``0 < ω < 1``.
    """
    k = _annuli_side(problem)
    sigma = annuli_successors(k, parts)
    _check_weight(weight)
    return _successor_start(problem, sigma, weight)


def field_start(problem: PursuerProblem, P, weight: float = 0.85) -> np.ndarray:
    r"""The start built from the direction field of the chain ``P``, as an edge vector.

    Every node ``u`` sends the weight ``ω`` to its most likely successor under ``P``,
    ``σ(u) = argmax_v P[u, v]`` (:func:`solvers.relink.direction_field`), and ``1 - ω``
    uniformly to its neighbours and itself; the flows are then balanced to ``π_p`` as in
    :func:`annuli_start`.  So the start keeps only which way each node mostly moves and
    forgets every probability of ``P``: the annuli start with the field of a given chain
    instead of the rings'.  Any graph: ``P`` must be a chain of ``problem``'s graph.

    On the 20 x 20 grid against the RW evader one local solve from the field start of a
    local minimum ends with that minimum's direction field at all but a few nodes.

    Parameters
    ----------
    P : (n, n) array
        A stochastic matrix on ``problem``'s edges (row sums 1, zero off the edges).
    weight : float
        ``ω``, ``0 < ω < 1``.
    """
    from meetingtime.chains import validate_chain
    from meetingtime.errors import InvalidChainError

    P = np.asarray(P, float)
    n = problem.adjacency.shape[0]
    if P.shape != (n, n):
        raise InvalidChainError(f"the field's chain is {P.shape}, not {n} x {n} like the graph")
    _check_weight(weight)
    validate_chain(P, problem.adjacency, name="the field's chain")
    return _successor_start(problem, P.argmax(axis=1), weight)


def folded_successors(k: int, parts, tongues: bool = False) -> np.ndarray:
    r"""The successors of the folded annuli start (module docstring) on the ``k x k`` grid.

    ``parts = (w, w)`` or ``(w, w, m)``: the annuli successors of those bands
    (:func:`annuli_successors`), then the *fold*: for ``i = 0, ..., w - 1`` the ring ``i``
    of the outer band and the ring ``j = 2w - 1 - i`` of the second are joined on the
    right side by two bridges, row ``j`` running right from the column ``k - 1 - j`` of
    ring ``j`` to the column ``k - 1 - i`` of ring ``i`` (and there up, along ring ``i``),
    and row ``2w + i`` running left from column ``k - 1 - i`` to column ``k - j``, next to
    ring ``j``'s (which runs down).  Each pair of rings becomes one cycle, the two bands
    one ribbon of ``w`` lanes folded back on itself.  With ``tongues`` (even ``k``,
    ``1 <= m <= w``) the ``m`` rings of the inner band are filled by nested tongues of the
    second band's innermost rings: for ``t = 0, ..., m - 1`` ring ``2w - 1 - t`` leaves its
    top row down the column ``2w + t``, runs right along the row ``k - 1 - 2w - t`` and
    back up the column ``k - 1 - 2w - t``.  Every node then has one predecessor: the
    successors are a permutation, a cover of the grid by cycles.
    """
    parts = _check_parts(parts, k)
    if k % 2 or len(parts) not in (2, 3) or parts[0] != parts[1]:
        raise InvalidOptionError(f"the folded starts are for an even grid side and bands "
                                 f"(w, w) or (w, w, m), not k = {k}, parts {parts!r}")
    w, m = parts[0], (parts[2] if len(parts) == 3 else 0)
    if tongues and not 1 <= m <= w:
        raise InvalidOptionError(f"tongues fill an inner band of 1 to w = {w} rings, not "
                                 f"{m}")
    sigma = annuli_successors(k, parts)

    def go(r: int, c: int, r2: int, c2: int) -> None:
        sigma[r * k + c] = r2 * k + c2

    for i in range(w):
        j, outer = 2 * w - 1 - i, k - 1 - i
        for c in range(k - 1 - j, outer):  # the upper bridge, right along row j
            go(j, c, j, c + 1)
        go(j, outer, j - 1, outer)
        low = 2 * w + i
        for c in range(k - j, outer + 1):  # the lower bridge, left along row 2w + i
            go(low, c, low, c - 1)
    if tongues:
        for t in range(m):
            ring, left, right = 2 * w - 1 - t, 2 * w + t, k - 1 - 2 * w - t
            for r in range(ring, right):
                go(r, left, r + 1, left)
            for c in range(left, right):
                go(right, c, right, c + 1)
            for r in range(right, ring, -1):
                go(r, right, r - 1, right)
            go(ring, right, ring, right + 1)
    return sigma


def folded_start(problem: PursuerProblem, parts, tongues: bool = False,
                 weight: float = 0.85) -> np.ndarray:
    """The folded annuli start of :func:`folded_successors` as an edge vector, built as
    :func:`annuli_start` builds its chain."""
    k = _annuli_side(problem)
    sigma = folded_successors(k, parts, tongues)
    _check_weight(weight)
    return _successor_start(problem, sigma, weight)


def folded_compositions(k: int) -> list[tuple[int, ...]]:
    """The bands of the folded starts on the ``k x k`` grid (even ``k``): ``(w, w, m)``
    with ``m = k/2 - 2w`` rings left for the inner band, ``0 <= m <= w`` (``(w, w)`` for
    ``m = 0``), the widest ``w`` first; none for odd ``k``."""
    rings = (k + 1) // 2
    if k % 2:
        return []
    return [(w, w, rings - 2 * w) if rings > 2 * w else (w, w)
            for w in range(rings // 2, 0, -1) if rings - 2 * w <= w]


def folded_starts(problem: PursuerProblem, weight: float = 0.85) -> list[tuple[str, np.ndarray]]:
    """``(label, x0)`` for every composition of :func:`folded_compositions`: the fold
    alone (``"folded:w-w-m"``) and, where the inner band allows them, with tongues
    (``"folded-tongues:w-w-m"``).  :class:`InvalidOptionError` for an odd grid side."""
    k = _annuli_side(problem)
    if k % 2:
        raise InvalidOptionError(f"the folded starts are for an even grid side, not {k}")
    out = []
    for parts in folded_compositions(k):
        text = "-".join(map(str, parts))
        out.append((f"folded:{text}", folded_start(problem, parts, False, weight)))
        if len(parts) == 3 and parts[2] <= parts[0]:
            out.append((f"folded-tongues:{text}", folded_start(problem, parts, True, weight)))
    return out


def annuli_compositions(k: int, widths=DEFAULT_WIDTHS) -> list[tuple[int, ...]]:
    """The band widths of the annuli starts on the ``k x k`` grid: the compositions of its
    ``⌈k/2⌉`` rings into bands of ``min(widths)`` to ``max(widths)`` rings, the innermost
    band also narrower (the rings left over), in lexicographic order from the widest
    first band.  Where no band fits (small grids) the single band of all rings."""
    lo, hi = min(widths), max(widths)
    if lo < 1:
        raise InvalidOptionError(f"band widths must be positive, not {widths!r}")
    rings = (k + 1) // 2
    out: list[tuple[int, ...]] = []

    def extend(prefix: tuple[int, ...], left: int) -> None:
        if left == 0:
            out.append(prefix)
            return
        for w in range(min(hi, left), 0, -1):
            if w >= lo or w == left:  # a narrow band only innermost
                extend((*prefix, w), left - w)

    extend((), rings)
    return out or [(rings,)]


def annuli_starts(problem: PursuerProblem, widths=DEFAULT_WIDTHS,
                  weight: float = 0.85) -> list[tuple[str, np.ndarray]]:
    """``(label, x0)`` for every composition of :func:`annuli_compositions`, labelled
    ``"annuli:w1-w2-..."``."""
    k = _annuli_side(problem)
    return [("annuli:" + "-".join(map(str, parts)), annuli_start(problem, parts, weight))
            for parts in annuli_compositions(k, widths)]


PATTERNS = {"annuli": annuli_starts, "folded": folded_starts}


def pattern_starts(problem: PursuerProblem, name: str) -> list[tuple[str, np.ndarray]]:
    """The start library ``name`` (a key of :data:`PATTERNS`) of ``problem``."""
    if name not in PATTERNS:
        raise InvalidOptionError(f"unknown start pattern {name!r}; known: "
                                 f"{', '.join(sorted(PATTERNS))}")
    return PATTERNS[name](problem)
