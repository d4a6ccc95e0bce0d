"""Entrywise accuracy of the core against a 50-digit referee, the tolerance policy, the
Kemeny identities with their conditions, and Krylov's fallback on pairs it cannot solve."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.bench.accuracy import (
    make_chain,
    referee_hitting_times,
    referee_meeting_times,
    referee_stationary,
)

import meetingtime as mt
from meetingtime.linsolve import dense
from meetingtime.reduction import gth_stationary, reduction_hitting_times

GOAL = 1e-10  # the accuracy goal of the core: entrywise relative error


def rel_err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - b) / np.abs(b)))


@pytest.mark.parametrize("spec", ["decomposable:12:0:1e-8", "decomposable:16:3:1e-10",
                                  "periodic:9:1", "sparse:14:2"])
def test_stationary_and_hitting_times_entrywise(spec):
    P = make_chain(spec)
    assert rel_err(mt.stationary_distribution(P), referee_stationary(P)) <= GOAL
    assert rel_err(mt.hitting_times(P), referee_hitting_times(P)) <= GOAL


def test_the_referee_sees_what_the_fundamental_formula_loses():
    """The oracle is sharp enough to fail a method: the fundamental-matrix formula loses
    digits on a nearly decomposable chain where state reduction does not."""
    P = make_chain("decomposable:12:0:1e-8")
    ref = referee_hitting_times(P)
    assert rel_err(mt.hitting_times(P, method="fundamental"), ref) > 10 * GOAL
    assert rel_err(mt.hitting_times(P, method="reduction"), ref) <= GOAL


@pytest.mark.parametrize("n", [4, 6])
def test_dense_meeting_times_entrywise_on_nearly_decomposable_pairs(n):
    P, Q = make_chain(f"decomposable:{n}:0:1e-8"), make_chain(f"decomposable:{n}:5:1e-8")
    res = mt.solve_meeting_times(P, Q, method="dense")
    assert any("GTH" in note for note in res.system.stats.notes)
    assert rel_err(res.M, referee_meeting_times(P, Q)) <= GOAL


def test_gth_factors_agree_with_lu_on_a_well_conditioned_pair(monkeypatch):
    P, Q = make_chain("dense:5:1"), make_chain("sparse:5:2")
    fin = mt.finite_pairs(P, Q)
    lu = dense.DenseSystem(P, Q, fin)
    monkeypatch.setattr(dense, "GTH_RCOND", 2.0)  # force the state-reduction factors
    gth = dense.DenseSystem(P, Q, fin)
    assert gth._gth is not None and lu._gth is None
    rng = np.random.default_rng(0)
    C = rng.standard_normal((3, 5, 5))
    np.testing.assert_allclose(gth.solve(C[0]), lu.solve(C[0]), rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(gth.solve_adjoint(C[1]), lu.solve_adjoint(C[1]),
                               rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(gth.solve_many(C), lu.solve_many(C), rtol=1e-11, atol=1e-11)


@st.composite
def irreducible_chains(draw):
    n = draw(st.integers(2, 9))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    W = rng.random((n, n)) * (rng.random((n, n)) < 0.5)
    W += np.roll(np.eye(n), 1, axis=1) * (0.1 + rng.random(n))[:, None]  # a cycle
    return W / W.sum(axis=1, keepdims=True)


@settings(max_examples=60, deadline=None)
@given(irreducible_chains())
def test_state_reduction_solves_the_first_passage_equations(P):
    """``H = 1 1^T + P (H - Diag(H))`` and ``H_jj = 1 / π_j`` (Kac), by GTH's ``π``."""
    H = reduction_hitting_times(P)
    n = P.shape[0]
    Ht = H - np.diag(np.diag(H))
    np.testing.assert_allclose(H, 1.0 + P @ Ht, rtol=1e-11)
    pi = gth_stationary(P)
    np.testing.assert_allclose(pi @ P, pi, rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(np.diag(H), 1.0 / pi, rtol=1e-11)
    assert n == H.shape[0]


# --- the tolerance policy -----------------------------------------------------------

def test_float32_chains_and_rows_off_by_1e8_are_accepted_and_rescaled():
    P = make_chain("dense:7:0")
    P32 = P.astype(np.float32)
    assert np.abs(P32.astype(np.float64).sum(axis=1) - 1).max() > 1e-9
    V = mt.validate_chain(P32)
    assert V.dtype == np.float64
    np.testing.assert_allclose(V.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    off = P * (1 + 1e-8)
    np.testing.assert_allclose(mt.validate_chain(off).sum(axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(mt.stationary_distribution(off), mt.stationary_distribution(P),
                               rtol=1e-14)


@pytest.mark.parametrize("dtype, off", [(np.float64, 1e-6), (np.float32, 1e-2)])
def test_rows_off_by_more_than_the_dtype_allows_are_an_error(dtype, off):
    P = make_chain("dense:5:0")
    P[3] *= 1 + off
    with pytest.raises(mt.InvalidChainError, match=r"row 3 of P sums to 1\.0"):
        mt.validate_chain(P.astype(dtype))


def test_a_nonstochastic_iterate_is_left_as_it_is():
    P = make_chain("dense:5:0") * 0.9
    np.testing.assert_array_equal(mt.validate_chain(P, stochastic=False), P)


# --- the Kemeny identities, with their conditions ---------------------------------

def _trace_z(P):
    n = P.shape[0]
    pi = mt.stationary_distribution(P)
    return float(np.trace(np.linalg.inv(np.eye(n) - P + np.outer(np.ones(n), pi))))


@pytest.mark.parametrize("spec", ["dense:6:0", "periodic:5:0", "reversible:7:1"])
def test_kemeny_is_trace_z_for_irreducible_chains(spec):
    P = make_chain(spec)
    lam = np.linalg.eigvals(P)
    lam = np.delete(lam, np.argmin(np.abs(lam - 1)))
    K = mt.kemeny_constant(P)
    assert K == pytest.approx(_trace_z(P), rel=1e-11)
    assert K == pytest.approx(1 + float(np.sum(1 / (1 - lam)).real), rel=1e-10)


def test_a_tour_of_period_n_has_the_papers_kemeny_constant():
    n = 7
    assert mt.kemeny_constant(np.roll(np.eye(n), 1, axis=1)) == pytest.approx((n + 1) / 2)


def test_with_transient_states_kemeny_is_that_of_the_recurrent_class():
    C = make_chain("dense:4:3")
    P = np.zeros((6, 6))
    P[:4, :4] = C
    P[4] = [0.2, 0.1, 0, 0, 0.3, 0.4]
    P[5] = [0, 0, 0.5, 0, 0.25, 0.25]
    K = mt.kemeny_constant(P)
    assert K == pytest.approx(mt.kemeny_constant(C), rel=1e-12)
    assert abs(K - _trace_z(P)) > 0.1  # tr(Z) of the whole chain is not K


def test_an_absorbing_chain_has_kemeny_one_and_trace_z_above_one():
    P = np.array([[1.0, 0, 0], [0.5, 0.25, 0.25], [0.1, 0.3, 0.6]])
    assert mt.kemeny_constant(P) == pytest.approx(1.0)
    assert _trace_z(P) > 2.0


# --- Krylov on pairs it cannot solve ------------------------------------------------

def test_explicit_krylov_falls_back_with_a_warning_naming_the_method():
    P, Q = make_chain("decomposable:6:0:1e-8"), make_chain("decomposable:6:10:1e-8")
    with pytest.warns(mt.MethodFallbackWarning, match="solved by method='dense'"):
        res = mt.solve_meeting_times(P, Q, method="krylov")
    assert res.method == "dense"
    assert rel_err(res.M, referee_meeting_times(P, Q)) <= GOAL


def test_the_fallback_warning_points_at_the_callers_line():
    """By either door (``solve_meeting_times`` or ``meeting_times``).  (It inspects the call
    stack, which mutmut's trampolines lengthen: the mutation suite leaves it out.)"""
    P, Q = make_chain("decomposable:6:0:1e-8"), make_chain("decomposable:6:10:1e-8")
    for door in (mt.solve_meeting_times, mt.meeting_times):
        with pytest.warns(mt.MethodFallbackWarning) as rec:
            door(P, Q, method="krylov")
        assert rec[0].filename == __file__


def test_auto_falls_back_silently_but_says_so_in_the_notes():
    P, Q = make_chain("decomposable:30:0:1e-8"), make_chain("decomposable:30:10:1e-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error", mt.MethodFallbackWarning)
        res = mt.solve_meeting_times(P, Q, method="auto")
    if res.method != "krylov":  # the path auto took for n = 30 stalled
        assert any("krylov failed" in note for note in res.system.stats.notes)
    np.testing.assert_allclose(res.residual, 0.0, atol=1e-8)
