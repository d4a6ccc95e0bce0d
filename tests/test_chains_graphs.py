"""Graphs, chain validation, stationary distributions, classes and periods."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from conftest import random_chain
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import meetingtime as mt
from meetingtime import graphs


def test_graph_generators_have_self_loops_and_are_connected():
    for A in (graphs.ring(5), graphs.complete(4), graphs.grid(3, 4),
              graphs.random_geometric(30, seed=1), graphs.erdos_renyi(20, 0.3, seed=2)):
        assert A.dtype == bool and np.all(np.diag(A))
        assert np.array_equal(A, A.T)
        assert graphs.is_strongly_connected(A)
    assert graphs.ring(5).sum() == 5 + 10
    assert graphs.grid(3, 3).sum() == 9 + 2 * 12  # 12 undirected grid edges
    assert np.array_equal(graphs.random_geometric(30, seed=1), graphs.random_geometric(30, seed=1))


def test_networkx_round_trip():
    G = nx.petersen_graph()
    A = graphs.from_networkx(G)
    H = graphs.to_networkx(A, self_loops=False)
    assert nx.is_isomorphic(H.to_undirected(), G)
    assert np.array_equal(graphs.from_networkx(H), A)


def test_strong_connectivity_of_directed_graph():
    A = np.eye(3, dtype=bool)
    A[0, 1] = A[1, 2] = True
    assert not graphs.is_strongly_connected(A)
    A[2, 0] = True
    assert graphs.is_strongly_connected(A)


@pytest.mark.parametrize("spec,n", [("ring:7", 7), ("complete:3", 3), ("grid:2x5", 10),
                                    ("rgg:20:0.5:3", 20), ("er:15:0.4:1", 15)])
def test_parse_graph(spec, n):
    assert graphs.parse_graph(spec).shape == (n, n)


def test_parse_graph_files(tmp_path):
    np.save(tmp_path / "a.npy", graphs.ring(4).astype(int))
    assert np.array_equal(graphs.parse_graph(str(tmp_path / "a.npy")), graphs.ring(4))
    (tmp_path / "e.txt").write_text("# a path\n0 1\n1 2\n")
    A = graphs.parse_graph(str(tmp_path / "e.txt"))
    assert A.sum() == 3 + 4
    with pytest.raises(mt.GraphError, match="cannot read graph"):
        graphs.parse_graph("hexagon:5")


def test_random_walk_is_equal_neighbour():
    P = mt.random_walk(graphs.grid(3, 3))
    assert np.allclose(P.sum(1), 1)
    assert P[4, 4] == pytest.approx(1 / 5) and P[0, 0] == pytest.approx(1 / 3)
    pi = mt.stationary_distribution(P)
    deg = graphs.grid(3, 3).sum(1)
    assert np.allclose(pi, deg / deg.sum())  # RW on an undirected graph: pi ∝ degree
    assert mt.is_reversible(P, pi)


# --- validation: malformed matrices all raise InvalidChainError, naming the problem ---
finite_floats = st.floats(0, 1, allow_nan=False)


@st.composite
def malformed(draw):
    n = draw(st.integers(1, 6))
    W = draw(arrays(np.float64, (n, n), elements=st.floats(0.01, 1)))
    P = W / W.sum(1, keepdims=True)
    kind = draw(st.sampled_from(["nan", "inf", "neg", "rowsum", "shape", "3d", "complex", "obj"]))
    i, j = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
    if kind == "nan":
        P[i, j] = np.nan
        return P, "not finite"
    if kind == "inf":
        P[i, j] = np.inf
        return P, "not finite"
    if kind == "neg":
        P[i, j] = -draw(st.floats(1e-6, 5))
        return P, "negative"
    if kind == "rowsum":
        P[i] *= draw(st.sampled_from([0.5, 0.99, 1.01, 3.0]))
        return P, "sums to"
    if kind == "shape":
        return np.ones((n, n + 1)) / (n + 1), "square"
    if kind == "3d":
        return np.ones((n, n, n)), "square"
    if kind == "complex":
        return P.astype(complex), "real"
    return np.array([["a"] * n] * n, dtype=object), "numeric"


@given(malformed())
def test_malformed_chains_raise(case):
    P, words = case
    with pytest.raises(mt.InvalidChainError, match=words):
        mt.validate_chain(P)
    with pytest.raises(mt.InvalidChainError):
        mt.meeting_times(P, P)


def test_invalid_chain_error_names_row_and_edge():
    P = mt.random_walk(graphs.ring(5))
    Q = P.copy()
    Q[2, 2] += 0.1
    with pytest.raises(mt.InvalidChainError, match="row 2"):
        mt.validate_chain(Q)
    R = P.copy()
    R[0, 0] -= 0.2
    R[0, 2] += 0.2
    with pytest.raises(mt.InvalidChainError, match=r"\(0, 2\) is not an edge"):
        mt.validate_chain(R, graphs.ring(5))
    assert issubclass(mt.InvalidChainError, ValueError)


def test_size_and_distribution_errors():
    P5, P6 = mt.random_walk(graphs.ring(5)), mt.random_walk(graphs.ring(6))
    with pytest.raises(mt.DimensionMismatchError, match="different node counts"):
        mt.meeting_times(P5, P6)
    with pytest.raises(mt.InvalidDistributionError, match="not stationary"):
        mt.mean_meeting_time(P5, P5, pi_p=np.array([0.5, 0.5, 0, 0, 0]))
    with pytest.raises(mt.InvalidDistributionError, match="sums to"):
        mt.mean_meeting_time(P5, P5, pi_p=np.ones(5))
    with pytest.raises(mt.DimensionMismatchError):
        mt.mean_meeting_time(P5, P5, pi_e=np.ones(4) / 4)
    with pytest.raises(mt.NonUniqueStationaryError, match="recurrent classes"):
        mt.mean_meeting_time(P5, np.eye(5))
    with pytest.raises(mt.UnknownMethodError, match="available"):
        mt.meeting_times(P5, P5, method="magic")


def test_dense_refuses_immediately_when_too_big():
    """n = 200: the n^2 x n^2 matrix needs 25 GB; the error comes before any allocation
    and names a method that fits."""
    P = sp.csr_array(mt.random_walk(graphs.grid(10, 20)))
    with pytest.raises(mt.MemoryBudgetError, match="method='krylov'"):
        mt.meeting_times(P, P, method="dense", memory_limit=4 * 2**30)


# --- stationary distributions, classes, periods ---
def test_stationary_of_reducible_chain_gives_one_per_class():
    P = np.zeros((5, 5))
    P[0, [1, 3]] = 0.5
    P[1, 2] = P[2, 1] = 1.0  # closed class {1, 2}, period 2
    P[3, 3] = P[4, 4] = 0.5
    P[3, 4] = P[4, 3] = 0.5  # closed class {3, 4}, aperiodic
    sd = mt.stationary_distributions(P)
    assert not sd.unique
    assert sd.structure.transient.tolist() == [0]
    classes = sorted(c.tolist() for c in sd.structure.recurrent)
    assert classes == [[1, 2], [3, 4]]
    for row in sd.basis:
        assert np.allclose(row @ P, row) and row.sum() == pytest.approx(1)
        assert row[0] == 0
    periods = dict(zip((tuple(c) for c in sd.structure.recurrent), sd.structure.periods,
                       strict=True))
    assert periods[(1, 2)] == 2 and periods[(3, 4)] == 1
    with pytest.raises(mt.NonUniqueStationaryError):
        mt.stationary_distribution(P)


@pytest.mark.parametrize("n,step,period", [(6, 1, 6), (6, 2, 3), (5, 1, 5)])
def test_period_of_tours(n, step, period):
    P = np.zeros((n, n))
    P[np.arange(n), (np.arange(n) + step) % n] = 1
    st_ = mt.chain_structure(P)
    if step == 1:
        assert st_.irreducible and st_.periods == (period,)
        assert np.allclose(mt.stationary_distribution(P), 1 / n)
    else:
        assert len(st_.recurrent) == 2 and set(st_.periods) == {period}


@given(st.integers(0, 10**6), st.sampled_from(["dense", "sparse", "reversible", "lazy_tour"]))
def test_stationary_distribution_is_stationary(seed, kind):
    P = random_chain(np.random.default_rng(seed), 8, kind)
    sd = mt.stationary_distributions(P)
    for row in sd.basis:
        assert np.allclose(row @ P, row, atol=1e-12)
        assert row.min() >= 0 and row.sum() == pytest.approx(1)


def test_grid_rw_period_with_and_without_self_loops():
    A = graphs.grid(3, 3)
    assert mt.chain_structure(mt.random_walk(A)).periods == (1,)
    B = A & ~np.eye(9, dtype=bool)
    P = B / B.sum(1, keepdims=True)
    assert mt.chain_structure(P).periods == (2,)  # bipartite without self-loops
