"""Markov chains on graphs: validation, the random walk, stationary distributions,
communicating classes and periods.

A transition matrix ``P`` is row-stochastic: ``P >= 0`` and ``P 1 = 1`` (paper §II).
Dense arrays and :mod:`scipy.sparse` matrices are accepted everywhere.

Tolerance policy.  A chain is accepted when every row sums to one within
``sqrt(eps)`` of its own dtype (``1.5e-8`` for float64, ``3.5e-4`` for float32: half the
digits the dtype carries, enough for rows rounded entry by entry); larger deviations are
an error naming the row and its sum.  An accepted chain is computed in float64, its rows
rescaled to sum to one when they are off by more than float64 rounding, so every method
answers for the same stochastic chain.  ``stochastic=False`` (an optimizer's iterate)
checks signs only and leaves the rows as they are.

Stationary distributions are computed by the GTH algorithm
(:func:`meetingtime.reduction.gth_stationary`), entrywise accurate even for nearly
decomposable chains, up to ``GTH_MAX_N`` states per class; larger classes by a (sparse) LU
solve.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gcd

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .errors import (
    DimensionMismatchError,
    InvalidChainError,
    InvalidDistributionError,
    NonUniqueStationaryError,
)
from .graphs import as_adjacency
from .reduction import gth_stationary

__all__ = [
    "ChainStructure",
    "StationaryDistributions",
    "chain_structure",
    "check_distribution",
    "is_reversible",
    "random_walk",
    "row_sum_tolerance",
    "stationary_distribution",
    "stationary_distributions",
    "time_reversal",
    "validate_chain",
]

NEGATIVE_TOL = 1e-9  # entries down to -1e-9 pass as rounding (an optimizer's iterate)
RESCALE_TOL = 1e-13  # rows off by more than rounding are rescaled (see the module doc)
GTH_MAX_N = 1000  # GTH is O(n^3 / 3) in n NumPy steps; above, one LU solve (a cost bound)


def row_sum_tolerance(dtype) -> float:
    """``sqrt(eps)`` of a floating dtype, of float64 for integers and booleans."""
    dt = np.dtype(dtype)
    return float(np.sqrt(np.finfo(dt if np.issubdtype(dt, np.floating) else np.float64).eps))


def validate_chain(P, adjacency=None, *, tol: float | None = None, name: str = "P",
                   stochastic: bool = True):
    """Check that ``P`` is a transition matrix (on the graph ``adjacency``).

    Parameters
    ----------
    P : array_like or scipy.sparse matrix
        Candidate transition matrix.
    adjacency : array_like, optional
        If given, every positive entry of ``P`` must be an edge of this graph.
    tol : float, optional
        Allowed deviation of each row sum from 1 (and of negative entries from 0);
        default :func:`row_sum_tolerance` of ``P``'s dtype for the rows (the module's
        policy) and ``NEGATIVE_TOL`` for the signs.
    name : str
        Name used in error messages.
    stochastic : bool
        Check the row sums (default).  ``False`` accepts any nonnegative matrix: the
        meeting-time equations are still defined (optimizers evaluate infeasible iterates).

    Returns
    -------
    numpy.ndarray or scipy.sparse.csr_array
        ``P`` as float64 (dense stays dense, sparse becomes CSR), rows rescaled to sum
        to one when ``stochastic`` and off by more than rounding; tiny negative entries
        within ``tol`` are kept as they are.

    Raises
    ------
    InvalidChainError
        Naming the first offending row or entry: not 2-D square, empty, not numeric,
        NaN/inf, a negative entry, a row sum off by more than ``tol``, an edge outside
        the graph.
    """
    neg_tol = NEGATIVE_TOL if tol is None else tol
    if sp.issparse(P):
        if P.ndim != 2 or P.shape[0] != P.shape[1]:
            raise InvalidChainError(f"{name} must be a square 2-D matrix, got shape {P.shape}")
        if not (np.issubdtype(P.dtype, np.number) or P.dtype == bool) \
                or np.issubdtype(P.dtype, np.complexfloating):  # as for dense input
            raise InvalidChainError(f"{name} must have real numeric entries, got dtype "
                                    f"{P.dtype}")
        tol = row_sum_tolerance(P.dtype) if tol is None else tol
        M = sp.csr_array(P, dtype=np.float64, copy=True)  # sum_duplicates works in place
        M.sum_duplicates()
        data, rows = M.data, np.repeat(np.arange(M.shape[0]), np.diff(M.indptr))
        cols = M.indices
        row_sums = np.asarray(M.sum(axis=1)).ravel()
    else:
        try:
            arr = np.asarray(P)
        except Exception as exc:
            raise InvalidChainError(f"{name} is not array-like: {exc}") from exc
        if arr.dtype == object or not (
            np.issubdtype(arr.dtype, np.number) or arr.dtype == bool
        ) or np.issubdtype(arr.dtype, np.complexfloating):
            raise InvalidChainError(f"{name} must have real numeric entries, got dtype {arr.dtype}")
        if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
            raise InvalidChainError(f"{name} must be a square 2-D matrix, got shape {arr.shape}")
        tol = row_sum_tolerance(arr.dtype) if tol is None else tol
        M = arr.astype(np.float64)
        rows, cols = np.nonzero(M)
        data = M[rows, cols]
        row_sums = None
    n = M.shape[0]
    if n == 0:
        raise InvalidChainError(f"{name} has no states")
    bad = ~np.isfinite(data)
    if bad.any():
        k = np.flatnonzero(bad)[0]
        raise InvalidChainError(f"{name}[{rows[k]}, {cols[k]}] = {data[k]} is not finite")
    neg = data < -neg_tol
    if neg.any():
        k = np.flatnonzero(neg)[0]
        raise InvalidChainError(f"{name}[{rows[k]}, {cols[k]}] = {data[k]:.3g} is negative")
    if row_sums is None:
        row_sums = M.sum(axis=1)
    off = np.abs(row_sums - 1.0) > (tol if stochastic else np.inf)
    if off.any():
        i = np.flatnonzero(off)[0]
        raise InvalidChainError(
            f"row {i} of {name} sums to {float(row_sums[i])!r}, not 1 (tolerance {tol:g})"
        )
    if stochastic:
        M = _rescaled(M, row_sums)
    if adjacency is not None:
        A = as_adjacency(adjacency, self_loops=False)
        if A.shape[0] != n:
            raise DimensionMismatchError(
                f"{name} has {n} states but the graph has {A.shape[0]} nodes"
            )
        outside = (data > tol) & ~A[rows, cols]
        if outside.any():
            k = np.flatnonzero(outside)[0]
            raise InvalidChainError(
                f"{name}[{rows[k]}, {cols[k]}] = {data[k]:.3g} but ({rows[k]}, {cols[k]}) "
                "is not an edge of the graph"
            )
    return M


def _rescaled(M, row_sums: np.ndarray):
    """``M`` with rows divided by their sums where those are off by more than rounding
    (a copy; ``M`` untouched when no row is)."""
    off = np.abs(row_sums - 1.0) > RESCALE_TOL
    if not off.any():
        return M
    scale = np.where(off & (row_sums > 0), 1.0 / np.where(row_sums > 0, row_sums, 1.0), 1.0)
    if sp.issparse(M):
        return sp.csr_array(sp.diags_array(scale) @ M)
    return M * scale[:, None]


def random_walk(adjacency) -> np.ndarray:
    """The paper's equal-neighbour random walk: ``p_ij = 1 / deg(i)`` on the edges of the
    graph, self-loops included (§IV-A)."""
    A = as_adjacency(adjacency).astype(float)
    return A / A.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class ChainStructure:
    """Communicating classes of a chain.

    Attributes
    ----------
    classes : tuple of ndarray
        All communicating classes (strongly connected components of the support).
    recurrent : tuple of ndarray
        The closed (recurrent) classes; a chain has one stationary distribution per class.
    transient : ndarray
        States in no closed class.
    periods : tuple of int
        Period of each recurrent class.
    """

    classes: tuple[np.ndarray, ...]
    recurrent: tuple[np.ndarray, ...]
    transient: np.ndarray
    periods: tuple[int, ...]

    @property
    def irreducible(self) -> bool:
        return len(self.classes) == 1

    @property
    def aperiodic(self) -> bool:
        """True when every recurrent class has period 1."""
        return all(d == 1 for d in self.periods)


def _support(P) -> sp.csr_array:
    """The pattern of ``P``'s positive entries, as a new 0/1 CSR matrix: stored zeros are
    no transitions, and ``P`` itself is never modified (a CSR view of a sparse ``P`` shares
    its index arrays, which ``eliminate_zeros`` rewrites in place)."""
    if sp.issparse(P):
        S = sp.csr_array(P, dtype=np.float64, copy=True)
        S.data = (S.data > 0).astype(np.float64)
    else:
        S = sp.csr_array((np.asarray(P) > 0).astype(np.float64))
    S.eliminate_zeros()
    return S


def _period(S: sp.csr_array, members: np.ndarray) -> int:
    """Period of a closed class: gcd of level[u] + 1 - level[v] over its edges (BFS levels)."""
    sub = S[members][:, members].tocsr()
    order, pred = breadth_first_order(sub, 0, directed=True, return_predecessors=True)
    level = np.full(len(members), -1)
    level[0] = 0
    for v in order[1:]:
        level[v] = level[pred[v]] + 1
    r, c = sub.nonzero()
    d = 0
    for diff in np.unique(np.abs(level[r] + 1 - level[c])):
        d = gcd(d, int(diff))
    return d if d > 0 else 1


def chain_structure(P) -> ChainStructure:
    """Communicating, recurrent and transient classes and periods of ``P``."""
    S = _support(P)
    n_comp, labels = connected_components(S, directed=True, connection="strong")
    classes = tuple(np.flatnonzero(labels == c) for c in range(n_comp))
    r, c = S.nonzero()
    leaves = np.zeros(n_comp, dtype=bool)
    np.logical_or.at(leaves, labels[r], labels[r] != labels[c])
    recurrent = tuple(classes[k] for k in range(n_comp) if not leaves[k])
    transient = np.flatnonzero(np.isin(labels, np.flatnonzero(leaves)))
    loop = S.diagonal() != 0  # a class with a self-loop is aperiodic: no BFS needed
    periods = tuple(1 if loop[cls].any() else _period(S, cls) for cls in recurrent)
    return ChainStructure(classes, recurrent, transient, periods)


@dataclass(frozen=True)
class StationaryDistributions:
    """All extreme stationary distributions of a chain: one per recurrent class.

    Every stationary distribution is a convex combination of the rows of ``basis``.
    """

    basis: np.ndarray
    structure: ChainStructure

    @property
    def unique(self) -> bool:
        return self.basis.shape[0] == 1

    @property
    def pi(self) -> np.ndarray:
        """The stationary distribution, if unique."""
        if not self.unique:
            raise NonUniqueStationaryError(
                f"the chain has {self.basis.shape[0]} recurrent classes "
                f"({[c.tolist() for c in self.structure.recurrent]}); its stationary "
                "distribution is not unique: give one explicitly"
            )
        return self.basis[0]


def _class_stationary(P, members: np.ndarray) -> np.ndarray:
    """``pi^T P_C = pi^T``, ``sum pi = 1`` on one closed class: GTH up to ``GTH_MAX_N``
    states, else an LU solve with one equation replaced by the normalisation."""
    m = len(members)
    if m == 1:
        return np.ones(1)
    if m <= GTH_MAX_N:
        PC = sp.csr_array(P)[members][:, members].toarray() if sp.issparse(P) \
            else np.asarray(P)[np.ix_(members, members)]
        return gth_stationary(PC)
    if sp.issparse(P):
        PC = sp.csr_array(P)[members][:, members]
        A = (sp.eye_array(m, format="csr") - PC.T).tolil()
        A[m - 1, :] = np.ones(m)
        b = np.zeros(m)
        b[-1] = 1.0
        x = spla.spsolve(A.tocsc(), b)
    else:
        PC = np.asarray(P)[np.ix_(members, members)]
        A = np.eye(m) - PC.T
        A[-1, :] = 1.0
        b = np.zeros(m)
        b[-1] = 1.0
        x = np.linalg.solve(A, b)
    x = np.clip(x, 0.0, None)
    return x / x.sum()


def stationary_distributions(P) -> StationaryDistributions:
    """Every extreme stationary distribution of ``P``, correct for reducible and periodic
    chains: one distribution per recurrent class, zero on transient states."""
    P = validate_chain(P)
    st = chain_structure(P)
    n = P.shape[0]
    basis = np.zeros((len(st.recurrent), n))
    for k, members in enumerate(st.recurrent):
        basis[k, members] = _class_stationary(P, members)
    return StationaryDistributions(basis, st)


def stationary_distribution(P) -> np.ndarray:
    """The unique stationary distribution ``pi`` (``pi^T P = pi^T``, ``sum pi = 1``).

    Raises
    ------
    NonUniqueStationaryError
        If ``P`` has several recurrent classes (the message lists them); use
        :func:`stationary_distributions` for all of them.
    """
    return stationary_distributions(P).pi


def check_distribution(pi, P=None, *, tol: float = 1e-8, name: str = "pi") -> np.ndarray:
    """Check that ``pi`` is a probability vector (stationary for ``P`` if given).

    Raises
    ------
    InvalidDistributionError
        If ``pi`` has the wrong shape, a negative or non-finite entry, does not sum to 1,
        or ``||pi^T P - pi^T||_inf > tol``.
    """
    v = np.asarray(pi, dtype=float)
    if v.ndim != 1:
        raise InvalidDistributionError(f"{name} must be a vector, got shape {v.shape}")
    if P is not None and v.shape[0] != P.shape[0]:
        raise DimensionMismatchError(f"{name} has {v.shape[0]} entries, the chain {P.shape[0]}")
    if not np.all(np.isfinite(v)):
        raise InvalidDistributionError(f"{name} has a non-finite entry")
    if (v < -tol).any():
        i = np.flatnonzero(v < -tol)[0]
        raise InvalidDistributionError(f"{name}[{i}] = {v[i]:.3g} is negative")
    if abs(v.sum() - 1) > tol * max(1, v.size):
        raise InvalidDistributionError(f"{name} sums to {float(v.sum())!r}, not 1")
    if P is not None:
        res = np.abs(P.T @ v - v).max()
        if res > tol:
            raise InvalidDistributionError(
                f"{name} is not stationary for its chain: ||pi^T P - pi^T||_inf = {res:.3g}"
            )
    return v


def is_reversible(P, pi, *, tol: float = 1e-10) -> bool:
    """Detailed balance ``pi_i p_ij = pi_j p_ji`` for all ``i, j``."""
    F = sp.diags_array(np.asarray(pi)) @ P if sp.issparse(P) else np.asarray(pi)[:, None] * P
    D = F - F.T
    return float(abs(D).max()) <= tol


def time_reversal(P, pi) -> np.ndarray:
    """``P^* = Π^{-1} P^T Π``, ``p^*_ij = π_j p_ji / π_i``: the chain run backwards in time
    from its stationary ``π`` (positive entries); ``P^* = P`` exactly for reversible chains."""
    P = P.toarray() if sp.issparse(P) else np.asarray(P, dtype=float)
    pi = np.asarray(pi, dtype=float)
    return (P.T * pi[None, :]) / pi[:, None]
