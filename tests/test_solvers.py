"""The pursuer problem, our SQP over every QP backend, the peers, and verification."""

from __future__ import annotations

import json
from itertools import pairwise

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.relaxations import make_evader
from meetingtime.solvers import available_backends, available_methods, design_pursuer
from meetingtime.solvers.result import restore_feasibility

import meetingtime as mt
from meetingtime import graphs
from meetingtime.cli import main


def problem(graph, evader, uniform=True):
    A = graphs.parse_graph(graph)
    ev = make_evader(evader, A)
    n = A.shape[0]
    pi_p = np.full(n, 1 / n) if uniform else ev.pi
    return mt.PursuerProblem(A, ev.P, ev.pi, pi_p)


def tour_matrix(n, step=1):
    T = np.zeros((n, n))
    T[np.arange(n), (np.arange(n) + step) % n] = 1
    return T


# --- the problem object --------------------------------------------------------------------
def test_constraints_have_full_row_rank_and_describe_the_polytope():
    prob = problem("grid:3x3", "rw", uniform=False)
    A, b = prob.constraints()
    assert A.shape == (2 * prob.n - 1, prob.m)
    assert np.linalg.matrix_rank(A.toarray()) == 2 * prob.n - 1
    x = prob.random_feasible(3)
    assert np.allclose(A @ x, b, atol=1e-12) and x.min() >= 0
    assert np.allclose(prob.from_matrix(prob.to_matrix(x)), x)
    with pytest.raises(mt.InvalidChainError, match="not an edge"):
        prob.from_matrix(np.ones((9, 9)) / 9)


def test_problem_gradient_and_hessian_against_differences():
    prob = problem("grid:2x3", "entropy")
    x = prob.random_feasible(1)
    f, g = prob.value_and_gradient(x)
    assert f == pytest.approx(mt.mean_meeting_time(prob.to_matrix(x), prob.P_e, prob.pi_p,
                                                   prob.pi_e))
    A, _ = prob.constraints()
    rng = np.random.default_rng(0)
    # a feasible direction: project a random vector on the null space of A
    Z = np.linalg.svd(A.toarray())[2][A.shape[0]:].T
    d = Z @ rng.standard_normal(Z.shape[1])
    h = 1e-6
    with prob.allowing_infeasible():
        fd = (prob.objective(x + h * d) - prob.objective(x - h * d)) / (2 * h)
        gd = (prob.gradient(x + h * d) - prob.gradient(x - h * d)) / (2 * h)
    assert g @ d == pytest.approx(fd, rel=1e-6)
    H = prob.hessian(x)
    assert np.allclose(H, H.T)
    assert np.allclose(H @ d, gd, rtol=1e-5, atol=1e-6 * np.abs(gd).max())
    assert np.allclose(H @ d, prob.hvp(x, d), rtol=1e-10, atol=1e-12)


def test_verify_flags_infeasible_chains_and_recomputes_the_objective():
    prob = problem("ring:5", "rw")
    T = tour_matrix(5)
    v = prob.verify(T)
    assert v.feasible and v.objective == pytest.approx(56 / 11)
    bad = T * 1.01  # rows sum to 1.01, claims nothing
    assert not prob.verify(bad).feasible and "row_sum" in prob.verify(bad).message
    off = np.eye(5)
    off[0] = [0, 0, 1, 0, 0]  # 0 -> 2 is not an edge of the ring
    assert not prob.verify(off).feasible
    lazy = 0.5 * T + 0.5 * np.eye(5)
    v2 = prob.verify(lazy)
    assert v2.feasible and v2.objective == pytest.approx(
        mt.mean_meeting_time(lazy, prob.P_e, prob.pi_p, prob.pi_e), rel=1e-12)


def test_kkt_residual_is_small_at_an_optimum_and_large_elsewhere():
    prob = problem("ring:5", "rw")
    assert prob.kkt_residual(prob.from_matrix(tour_matrix(5))) < 1e-10
    assert prob.kkt_residual(prob.random_feasible(0)) > 1e-3


# --- our SQP ---------------------------------------------------------------------------------
def test_sqp_ring_against_random_walk_finds_a_hamiltonian_tour():
    """Table I: against the RW evader the best pursuer on a ring is a Hamiltonian tour,
    objective 56/11 for n = 5 (a global optimum: issue 7's SCIP certificate)."""
    prob = problem("ring:5", "rw")
    res = design_pursuer(prob, starts=3)
    assert res.verification.feasible and res.status == "converged"
    assert res.objective == pytest.approx(56 / 11, rel=1e-8)
    P = np.round(res.P, 6)
    assert np.all((P == 0) | (P == 1)) and mt.chain_structure(P).periods == (5,)


def test_sqp_complete_graph_objective_is_n_for_any_pursuer():
    prob = problem("complete:5", "rw")
    res = design_pursuer(prob, starts=2)
    assert res.objective == pytest.approx(5.0, rel=1e-10)


def test_sqp_fast_evader_on_even_ring_never_returns_an_infinite_pursuer():
    """Ring 6 vs a tour: the reverse tour never meets some pairs; started from a lazy
    reverse tour (finite), SQP must stay finite and reach staying put ((n + 1)/2)."""
    A = graphs.ring(6)
    u = np.full(6, 1 / 6)
    prob = mt.PursuerProblem(A, tour_matrix(6), u, u)
    x0 = prob.from_matrix(0.9 * tour_matrix(6, -1) + 0.1 * np.eye(6))
    f0 = prob.objective(x0)
    res = design_pursuer(prob, x0=x0)
    assert np.isfinite(res.objective) and res.objective <= f0
    assert res.objective == pytest.approx(3.5, rel=1e-6)
    assert all(np.isfinite(h["f"]) for h in res.history)


@pytest.mark.parametrize("hessian", ["hybrid", "lbfgs"])
def test_sqp_survives_a_trial_point_whose_evaluation_fails(hessian):
    """At n = 400 the core's GMRES once stopped short of its tolerance at an SQP trial point
    (``SolverError``) and the whole run was lost.  Here the 3rd trial evaluation and the
    2nd gradient evaluation are made to fail: the steps are rejected, the region shrinks,
    and SQP still converges to the minimum of an unperturbed run from the same start."""
    prob = problem("grid:3x3", "rw", uniform=False)
    x0 = prob.random_feasible(2)
    qp = "daqp" if hessian == "hybrid" else "clarabel"
    clean = design_pursuer(prob, qp_solver=qp, x0=x0, hessian=hessian)
    objective, value_and_gradient = prob.objective, prob.value_and_gradient
    calls = {"f": 0, "fg": 0}

    def failing_objective(x):
        calls["f"] += 1
        if calls["f"] == 3:
            raise mt.SolverError("GMRES stopped short (injected)")
        return objective(x)

    def failing_value_and_gradient(x):
        calls["fg"] += 1
        if calls["fg"] == 2:
            raise mt.SolverError("GMRES stopped short (injected)")
        return value_and_gradient(x)

    prob.objective, prob.value_and_gradient = failing_objective, failing_value_and_gradient
    res = design_pursuer(prob, qp_solver=qp, x0=x0, hessian=hessian)
    events = [h.get("event", "") for h in res.history]
    assert sum("evaluation failed" in e for e in events) == 2
    assert res.status == "converged" and res.verification.feasible
    assert res.objective == pytest.approx(clean.objective, rel=1e-7)


def test_sqp_takes_a_bfgs_step_where_the_exact_hessian_fails():
    """The hybrid model's periodic exact Hessian raising ``SolverError`` (its batched
    solves failed) gives way to a BFGS update, and the run still converges."""
    prob = problem("grid:3x3", "rw", uniform=False)
    x0 = prob.random_feasible(2)
    clean = design_pursuer(prob, qp_solver="daqp", x0=x0, refresh=3)

    def failing_hessian(x, *args, **kwargs):
        raise mt.SolverError("batched solves failed (injected)")

    prob.hessian = failing_hessian
    res = design_pursuer(prob, qp_solver="daqp", x0=x0, refresh=3)
    assert any("exact Hessian failed" in h.get("event", "") for h in res.history)
    assert res.status == "converged" and res.verification.feasible
    assert res.objective == pytest.approx(clean.objective, rel=1e-7)


@pytest.mark.parametrize("backend", available_backends())
def test_every_qp_backend_reaches_the_same_optimum(backend):
    prob = problem("grid:3x3", "rw", uniform=False)
    x0 = prob.random_feasible(1)
    res = design_pursuer(prob, qp_solver=backend, x0=x0, starts=1, time_limit=120)
    assert res.verification.feasible
    ref = design_pursuer(prob, qp_solver="daqp", x0=x0)
    assert res.objective == pytest.approx(ref.objective, rel=1e-6)
    assert res.kkt_residual < 1e-5


def test_multistart_finds_the_best_known_4x4_value():
    """4 x 4 grid vs RW (pi_p = pi_e): 17.3659 (IPOPT's answer in the issue, 17.37),
    while single starts can stop at 17.90 (where the issue's SLSQP stopped)."""
    prob = problem("grid:4x4", "rw", uniform=False)
    res = design_pursuer(prob, starts=3, qp_solver="daqp")
    assert res.objective == pytest.approx(17.3659313, rel=1e-7)
    assert res.kkt_residual < 1e-6
    assert len(res.extras["starts"]) == 3


def test_restore_feasibility_removes_small_violations():
    prob = problem("grid:3x3", "entropy")
    x = prob.random_feasible(2)
    noisy = x * (1 + 1e-7 * np.random.default_rng(0).standard_normal(x.size))
    y = restore_feasibility(prob, noisy)
    assert max(prob.feasibility(y).values()) < 1e-13
    assert np.abs(y - x).max() < 1e-5


# --- peers -------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", [m for m in available_methods() if m != "sqp"])
def test_peers_return_verified_results(method):
    prob = problem("grid:2x3", "rw", uniform=False)
    x0 = prob.random_feasible(0)
    res = design_pursuer(prob, method=method, x0=x0, time_limit=60)
    assert res.verification.feasible, res.verification.message
    assert res.objective == pytest.approx(mt.mean_meeting_time(
        np.clip(res.P, 0, None) / np.clip(res.P, 0, None).sum(1, keepdims=True),
        prob.P_e, prob.pi_p, prob.pi_e), rel=1e-8)
    assert res.objective <= prob.objective(x0) + 1e-9
    ours = design_pursuer(prob, x0=x0)
    assert ours.kkt_residual < 1e-7


def test_unknown_method_and_backend():
    prob = problem("ring:5", "rw")
    with pytest.raises(mt.UnknownMethodError, match="available"):
        design_pursuer(prob, method="simplex")
    with pytest.raises(mt.UnknownMethodError):
        design_pursuer(prob, qp_solver="gurobi")
    with pytest.raises(mt.UnknownMethodError, match="KNITRO"):
        design_pursuer(prob, method="knitro")


def test_every_listed_method_is_one_design_pursuer_runs(monkeypatch):
    """A method is listed only if it runs, even where a ``knitro`` module imports."""
    import sys
    import types

    monkeypatch.setitem(sys.modules, "knitro", types.ModuleType("knitro"))
    prob = problem("ring:5", "rw")
    for method in available_methods():
        qp = "piqp" if method == "sqp-lbfgs" else "daqp"  # its lifted QPs are sparse
        res = design_pursuer(prob, method=method, qp_solver=qp, time_limit=60)
        assert res.verification is not None, method


def test_cli_design_json(capsys, tmp_path):
    out_file = tmp_path / "P.npy"
    assert main(["design", "--graph", "ring:5", "--evader", "rw", "--pi-p", "uniform",
                 "--starts", "2", "--json", "--save", str(out_file), "--eval-rtol", "1e-11"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["objective"] == pytest.approx(56 / 11, rel=1e-8)
    assert out["evaluation"] == {"method": "auto", "eval_rtol": 1e-11}
    assert main(["design", "--graph", "ring:5", "--json"]) == 0  # the problem's default
    assert json.loads(capsys.readouterr().out)["evaluation"]["eval_rtol"] == \
        mt.PursuerProblem.eval_rtol
    assert np.allclose(np.load(out_file), np.array(out["P"]))


def test_fast_evader_over_all_chains_beats_the_reversible_optimum():
    """Min Kemeny over all chains (SQP with a stationary 'evader'): feasible, between the
    union bound (n+1)/2 and the reversible SDP optimum, and the tour where one exists."""
    import meetingtime.relaxations as rx
    from meetingtime.solvers import fast_evader

    A = graphs.grid(3, 3)
    ev = fast_evader(A)
    mt.validate_chain(ev.P, A)
    assert np.allclose(ev.pi @ ev.P, ev.pi, atol=1e-8)
    K = mt.kemeny_constant(ev.P)
    K_rev = mt.kemeny_constant(rx.make_evader("kemeny-reversible", A).P)
    assert 5.0 <= K < K_rev - 1.0
    tour = fast_evader(graphs.ring(7))
    assert mt.kemeny_constant(tour.P) == pytest.approx(4.0)


def nonreversible_evader_problem(graph, seed):
    """A pursuer problem whose evader is a random non-reversible chain on the graph (complex
    eigenvalue pairs on the evader's side too)."""
    A = graphs.parse_graph(graph)
    rng = np.random.default_rng(seed)
    P_e = A * rng.random(A.shape) ** 3
    P_e /= P_e.sum(1, keepdims=True)
    pi_e = mt.stationary_distribution(P_e)
    return mt.PursuerProblem(A, P_e, pi_e, np.full(A.shape[0], 1 / A.shape[0]))


@pytest.mark.parametrize("graph,evader,seed", [("grid:3x4", "rw", 2), ("grid:4x4", "entropy", 5),
                                               ("ring:7", "rw", 1), ("grid:3x4", None, 3),
                                               ("complete:6", None, 4), ("grid:3x4", None, -1)])
def test_structured_hessian_equals_m_solves(graph, evader, seed):
    """The O(n^4) spectral contraction (no solves) against the m explicit solves of the
    same capacitance system, for reversible (real) and non-reversible (real-form) bases of
    the pursuer, and non-reversible evaders (``evader=None``: complex pairs on both sides)."""
    metropolis, seed = seed < 0, abs(seed)
    prob = problem(graph, evader) if evader else nonreversible_evader_problem(graph, seed)
    prob.method = "krylov"
    x = prob.random_feasible(seed)
    if metropolis:  # a symmetric (Metropolis) pursuer: a real spectrum, the evader's complex
        A = graphs.parse_graph(graph).astype(float)
        deg = A.sum(1)
        P = A / np.maximum(deg[:, None], deg[None, :])
        np.fill_diagonal(P, 0.0)
        P += np.diag(1 - P.sum(1))
        x = prob.from_matrix(P)
    prob.value_and_gradient(x)
    _, mts, _, Lam, _ = prob._cache
    assert mts.system.has_rank_one_contractions
    Xt = np.where(mts.finite, mts.M, 0.0)
    np.fill_diagonal(Xt, 0.0)
    Q, T = Xt @ prob.P_e.T, Lam @ prob.P_e
    H1 = mts.system.rank_one_contractions(Q, T, prob.rows, prob.cols, batch=3)
    n, r, c = prob.n, prob.rows, prob.cols
    Cs = np.zeros((prob.m, n, n))
    Cs[np.arange(prob.m), r, :] = Q[c]
    Md = np.stack([mts.system.solve(C) for C in Cs])  # one GMRES solve per edge
    Md[:, np.arange(n), np.arange(n)] = 0.0
    ref = np.einsum("ah,kbh->abk", T, Md)[r, c, :]
    assert np.allclose(H1, ref, rtol=1e-9, atol=1e-10 * np.abs(ref).max())
    d = np.random.default_rng(seed).standard_normal(prob.m)
    assert np.allclose((H1 + H1.T) @ d, prob.hvp(x, d), rtol=1e-8,
                       atol=1e-10 * np.abs(H1).max())


def test_face_model_is_positive_definite_and_exact_on_the_face():
    from meetingtime.solvers.sqp import _face_model

    rng = np.random.default_rng(4)
    m, k = 12, 4
    A = rng.standard_normal((k, m))
    x = np.abs(rng.standard_normal(m))
    x[[1, 5, 7]] = 0.0  # active bounds
    F = np.flatnonzero(x > 0)
    N = np.linalg.svd(A[:, F])[2][k:].T  # null space of A[:, F]
    Rr = rng.standard_normal((m, m))
    H = Rr + Rr.T
    Z = N.T @ H[np.ix_(F, F)] @ N
    H[np.ix_(F, F)] += N @ (np.eye(N.shape[1]) * (1 - np.linalg.eigvalsh(Z).min())) @ N.T
    B = _face_model(H, A, x, 1e-8)
    assert np.linalg.eigvalsh(B).min() > 0
    for _ in range(5):  # directions that keep the equalities and the active bounds
        d = np.zeros(m)
        d[F] = N @ rng.standard_normal(N.shape[1])
        assert d @ B @ d == pytest.approx(d @ H @ d, rel=1e-10)
    Hn = -np.eye(m)  # negative curvature on the face is clipped to the floor, never kept
    assert np.linalg.eigvalsh(_face_model(Hn, A, x, 1e-8, flip=False)).min() > 0


def test_evaluating_a_bad_point_says_what_is_wrong():
    prob = problem("ring:5", "rw")
    x = prob.random_feasible(0)
    bad = x.copy()
    bad[0] = np.nan
    with pytest.raises(mt.MeetingTimeError, match="NaN"):
        prob.objective(bad)
    bad[0] = -1e-3
    with pytest.raises(mt.MeetingTimeError, match="negative"):
        prob.objective(bad)


def test_a_peer_stopped_by_its_time_limit_reports_its_iterations():
    prob = problem("grid:8x8", "rw")
    res = design_pursuer(prob, method="slsqp", time_limit=0.5)
    assert res.status == "time_limit" and res.iterations > 0
    assert res.verification.feasible  # the last iterate, restored and re-verified


def test_sqp_rejects_an_unknown_hessian_model():
    with pytest.raises(mt.UnknownMethodError, match="Hessian model"):
        design_pursuer(problem("ring:5", "rw"), method="sqp", model="bogus")


def test_sqp_initial_model_exact_starts_from_the_hessian_and_reaches_a_kkt_point():
    """``initial_model="exact"``: the first model is the exact Hessian (its ``m``
    Hessian-vector products are counted before any refresh is due), and the run still
    converges to a verified first-order point; the identity start computes none in its
    first steps."""
    prob = problem("grid:4x4", "rw", uniform=False)
    few = {"max_iter": 3, "refresh": 10}
    ident = design_pursuer(prob, qp_solver="daqp", **few)
    exact = design_pursuer(prob, qp_solver="daqp", initial_model="exact", **few)
    assert ident.nhev == 0 and exact.nhev >= prob.m
    full = design_pursuer(prob, qp_solver="daqp", tol=1e-9, initial_model="exact")
    assert full.status == "converged" and full.verification.feasible
    assert full.kkt_residual <= 1e-9
    with pytest.raises(mt.InvalidOptionError, match="initial_model"):
        design_pursuer(prob, qp_solver="daqp", initial_model="hessian")
    with pytest.raises(mt.InvalidOptionError, match="initial_model"):
        design_pursuer(prob, method="sqp-lbfgs", qp_solver="clarabel", initial_model="exact")


@pytest.mark.parametrize("hessian", ["hybrid", "exact"])
def test_sqp_gives_way_to_bfgs_when_the_hessian_would_take_too_long(hessian):
    """``hessian_time_limit``: an exact Hessian that would exceed it is a BFGS update (the
    identity at the start), recorded in the history; the run still converges (to a
    minimum of its own: the models differ, and so may the path)."""
    prob = problem("grid:4x4", "rw", uniform=False)
    kw = {"qp_solver": "daqp", "tol": 1e-8, "hessian": hessian,
          "initial_model": "exact", "refresh": 2}
    res = design_pursuer(prob, hessian_time_limit=1e-9, **kw)
    events = [h["event"] for h in res.history if "event" in h]
    assert events and all(e.startswith("exact Hessian failed: the exact Hessian needs about")
                          for e in events if "Hessian" in e)
    assert res.nhev == 0  # none was completed
    assert res.status == "converged" and res.verification.feasible
    ok = design_pursuer(prob, **kw)
    assert ok.nhev >= prob.m and not any("failed" in h.get("event", "") for h in ok.history)
    for bad in (0, -1.0, "60", True):
        with pytest.raises(mt.InvalidOptionError, match="hessian_time_limit"):
            design_pursuer(prob, qp_solver="daqp", hessian_time_limit=bad)


@pytest.mark.parametrize("flags", [["--eval-method", "krylov", "--blas-threads", "1"],
                                   ["--eval-method", "krylov", "--eval-rtol", "1e-12"],
                                   ["--eval-method", "dense", "--blas-threads", "none"]])
def test_cli_design_evaluation_method_and_threads_give_the_same_optimum(capsys, flags):
    assert main(["design", "--graph", "ring:5", "--evader", "rw", "--pi-p", "uniform",
                 "--json", *flags]) == 0
    assert json.loads(capsys.readouterr().out)["objective"] == pytest.approx(56 / 11,
                                                                            rel=1e-8)


def test_cli_design_rejects_a_bad_thread_count(capsys):
    with pytest.raises(SystemExit):
        main(["design", "--graph", "ring:5", "--blas-threads", "two"])
    assert "positive integer" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["0", "1", "-1e-9", "tiny"])
def test_cli_design_rejects_a_bad_eval_rtol(capsys, bad):
    with pytest.raises(SystemExit):
        main(["design", "--graph", "ring:5", f"--eval-rtol={bad}"])
    assert "number in (0, 1)" in capsys.readouterr().err


def test_gradient_after_objective_at_the_same_point_reuses_the_forward_solve():
    prob = problem("grid:3x3", "entropy")
    x = prob.random_feasible(4)
    prob.objective(x)
    f1, g1 = prob.value_and_gradient(x)  # the cached forward solve, an adjoint solve
    fresh = problem("grid:3x3", "entropy")
    f2, g2 = fresh.value_and_gradient(x)
    assert f1 == pytest.approx(f2, rel=1e-12)
    np.testing.assert_allclose(g1, g2, rtol=1e-10, atol=1e-12)


def test_kkt_accept_below_is_an_upper_bound_and_certifies_only_true_optima():
    prob = problem("ring:5", "rw", uniform=False)
    res = design_pursuer(prob, qp_solver="daqp")
    x = prob.from_matrix(res.P)
    full = prob.kkt_residual(x)
    cheap = prob.kkt_residual(x, accept_below=1e-6)
    assert full <= cheap + 1e-15 and cheap <= 1e-6
    y = prob.random_feasible(1)  # far from optimal: the cheap test must not certify it
    assert prob.kkt_residual(y, accept_below=1e-6) > 1e-6
    assert prob.kkt_residual(y, accept_below=1e-6) >= prob.kkt_residual(y) - 1e-15


def test_balance_flows_stops_at_rounding_level_with_an_unattainable_tolerance():
    from meetingtime.problem import balance_flows

    rng = np.random.default_rng(0)
    W = rng.random((6, 6)) * (rng.random((6, 6)) < 0.7) + np.eye(6)
    pi = rng.random(6)
    pi /= pi.sum()
    F = balance_flows(W, pi, tol=0.0)  # tol 0 is out of reach: must stop at a stall
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-12)
    np.testing.assert_allclose(F.sum(1), pi, rtol=1e-12)


def assert_diagonal_scaling(F, W, atol=1e-9):
    """``F = diag(u) W diag(v)``: ``log(F_ij / W_ij) = a_i + b_j`` on the support (least
    squares over the support fits it exactly)."""
    n = W.shape[0]
    r, c = np.nonzero(W)
    D = np.zeros((r.size, 2 * n))
    D[np.arange(r.size), r] = 1
    D[np.arange(r.size), n + c] = 1
    y = np.log(F[r, c] / W[r, c])
    ab = np.linalg.lstsq(D, y, rcond=None)[0]
    np.testing.assert_allclose(D @ ab, y, atol=atol)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 9), seed=st.integers(0, 10**6), spread=st.floats(0.5, 6.0))
def test_balance_flows_newton_is_the_sinkhorn_scaling(n, seed, spread):
    """Newton on the dual and Sinkhorn–Knopp find the same (unique) balancing
    diag(u) W diag(v) with row and column sums π, on a graph's support: connected,
    symmetric, with the self-loops (so every entry lies on a positive diagonal and the
    balancing exists), the weights themselves not symmetric."""
    from meetingtime.problem import _balance_newton, _balance_sinkhorn

    rng = np.random.default_rng(seed)
    S = rng.random((n, n)) < 0.3
    S = S | S.T | np.eye(n, dtype=bool) | np.roll(np.eye(n, dtype=bool), 1, axis=1)
    S |= S.T
    W = np.where(S, rng.random((n, n)) ** spread + 1e-3, 0.0)
    pi = rng.random(n) + 0.05
    pi /= pi.sum()
    F = _balance_newton(W, pi, 1e-15)
    assert F is not None
    np.testing.assert_allclose(F.sum(1), pi, rtol=1e-12)
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-13)
    assert ((F > 0) == (W > 0)).all()
    assert_diagonal_scaling(F, W)
    G = _balance_sinkhorn(W, pi, 1e-15, 200_000)
    np.testing.assert_allclose(F, G, rtol=1e-9, atol=1e-15)


def test_balance_flows_newton_converges_on_the_20x20_grid_and_agrees_with_sinkhorn():
    """The case it is for: random flows on the 400-node grid (Sinkhorn takes thousands of
    steps there); Newton must converge, not fall back."""
    from meetingtime.problem import _balance_newton, _balance_sinkhorn

    prob = problem("grid:20x20", "rw", uniform=False)
    rng = np.random.default_rng(3)
    W = np.where(prob.adjacency, rng.random((prob.n, prob.n)) ** 4 + 1e-3, 0.0)
    F = _balance_newton(W, prob.pi_p, 1e-15)
    assert F is not None
    np.testing.assert_allclose(F.sum(1), prob.pi_p, rtol=1e-13)
    np.testing.assert_allclose(F.sum(0), prob.pi_p, rtol=1e-13)
    np.testing.assert_allclose(F, _balance_sinkhorn(W, prob.pi_p, 1e-15, 100_000),
                               rtol=1e-9, atol=1e-18)
    # the README's "Sinkhorn–Knopp takes thousands (of steps) there": 1,000 are not enough
    G = _balance_sinkhorn(W, prob.pi_p, 1e-15, 1000)
    assert np.abs(G.sum(1) / prob.pi_p - 1).max() > 1e-12


@pytest.mark.parametrize("link", [0.0, 1e-21, 1e-8])
def test_balance_flows_newton_on_pieces_joined_by_vanishing_flows(link):
    """Two blocks of the support joined by flows of weight ``link`` (0: not joined), as
    the clipped QP steps of a near-deterministic pursuer give: each piece adds a gauge
    direction, near-singular or singular, which the regularised Newton step pins down.
    The result is balanced to rounding, a diagonal scaling of W, and the flows between
    the pieces balance; for link 1e-8 Sinkhorn–Knopp does not get there in 100,000 steps
    (row sums off by 1e-9, the flows between the pieces by 15 %)."""
    from meetingtime.problem import _balance_newton, _balance_sinkhorn

    rng = np.random.default_rng(5)
    B = rng.random((3, 3)) + 0.1
    W = np.block([[B, link * np.ones((3, 3))], [link * np.ones((3, 3)), B.T]])
    pi = np.array([0.1, 0.2, 0.1, 0.25, 0.15, 0.2])  # 0.4 / 0.6 per piece
    F = _balance_newton(W, pi, 1e-15)
    assert F is not None
    np.testing.assert_allclose(F.sum(1), pi, rtol=1e-13)
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-13)
    if link > 0:
        assert_diagonal_scaling(F, W)
        assert F[:3, 3:].sum() == pytest.approx(F[3:, :3].sum(), rel=1e-6)
    if link != 1e-8:  # pieces as good as separate: Sinkhorn converges on each
        np.testing.assert_allclose(F, _balance_sinkhorn(W, pi, 1e-15, 100_000), atol=1e-14)


def test_balance_flows_in_the_limit_and_without_any_balancing():
    """Supports without an exact balancing.  Upper-triangular W, uniform π: only the
    diagonal carries flow in the limit, and Newton goes there (its off-diagonal entries
    vanish; Sinkhorn–Knopp only creeps towards it).  [[0, 1], [1, 1]] with π = (0.7, 0.3)
    has no balancing even in the limit (the flow 0 -> 1 and 1 -> 0 are both π_0 > π_1):
    Newton gives up, Sinkhorn runs its ``max_iter`` steps, and the result is finite with
    exact column sums (the row sums cannot be).  A block-diagonal support (the gauge is
    not unique) is balanced too."""
    from meetingtime.problem import _balance_newton, balance_flows

    pi = np.full(3, 1 / 3)
    F = balance_flows(np.triu(np.ones((3, 3))), pi)
    np.testing.assert_allclose(F.sum(1), pi, rtol=1e-12)
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-13)
    assert np.abs(F - np.diag(pi)).max() < 1e-12
    W = np.array([[0.0, 1.0], [1.0, 1.0]])
    pi = np.array([0.7, 0.3])
    assert _balance_newton(W, pi, 1e-15) is None
    F = balance_flows(W, pi, max_iter=2000)
    assert np.isfinite(F).all()
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-12)
    assert np.abs(F.sum(1) - pi).max() > 0.1
    W2 = np.kron(np.eye(2), np.ones((2, 2)))
    pi2 = np.array([0.1, 0.2, 0.3, 0.4])
    F2 = balance_flows(W2, pi2)
    np.testing.assert_allclose(F2.sum(0), pi2, rtol=1e-12)
    np.testing.assert_allclose(F2.sum(1), pi2, rtol=1e-12)


@pytest.mark.parametrize(("zeros", "repeat", "delta"), [
    (0.25, False, 1e-12), (0.6, False, 1e-12), (0.25, True, 1e-12), (0.6, True, 0.0)])
def test_sparse_least_squares_multipliers_match_dense_lstsq(zeros, repeat, delta):
    """The sparse path of the KKT residual's least-squares multipliers gives dense
    ``lstsq``'s residual g_F - A_F λ: with A_F of full column rank, rank-deficient (60 %
    of the edges at zero: fewer free edges than constraints, as near a vertex minimum;
    a repeated constraint column) — the regularised LU with refinement — and with no
    regularisation (the LU is singular: LSQR)."""
    prob = problem("grid:4x5", "rw", uniform=False)
    At = sp.csr_array(prob._constraint_matrices()[2])
    if repeat:
        At = sp.hstack([At, At[:, [3]]], format="csr")
    rng = np.random.default_rng(0)
    x = np.where(rng.random(prob.m) < zeros, 0.0, prob.random_feasible(1))
    g = rng.standard_normal(prob.m)
    lam = mt.PursuerProblem._least_squares_multipliers(At, g, x, dense_max=0, delta=delta)
    free = x > 1e-9
    AF = At.toarray()[free]
    assert repeat or zeros < 0.5 or np.linalg.matrix_rank(AF) < AF.shape[1]
    ref = np.linalg.lstsq(AF, g[free], rcond=None)[0]
    np.testing.assert_allclose(g[free] - AF @ lam, g[free] - AF @ ref, atol=1e-12)


def test_verbatim_matrix_formulation_is_problem_1():
    from meetingtime.solvers._literal import literal_objective, matrix_formulation

    prob = problem("grid:2x3", "rw", uniform=False)
    form = matrix_formulation(prob)
    x = prob.random_feasible(5)
    z = form.lift(x)
    n = prob.n
    assert form.A.shape == (2 * n - 1 + int((~prob.adjacency).sum()), n * n)
    np.testing.assert_allclose(form.A @ z, form.b, atol=1e-14)
    np.testing.assert_array_equal(z.reshape(n, n, order="F"), prob.to_matrix(x))
    np.testing.assert_array_equal(form.drop(z), x)
    assert np.linalg.matrix_rank(form.A) == form.A.shape[0]  # the dependent row is out
    assert literal_objective(prob, matrix=True)(z) == pytest.approx(prob.objective(x),
                                                                     rel=1e-10)
    z_bad = z.copy()
    z_bad[np.flatnonzero(~prob.adjacency.ravel(order="F"))[0]] = 0.1
    assert form.off_graph(z_bad) == pytest.approx(0.1)


@pytest.mark.parametrize("method", ["sqp", "slsqp", "mirror"])
def test_a_misspelt_option_is_an_error_not_ignored(method):
    prob = problem("ring:5", "rw")
    with pytest.raises(mt.UnknownMethodError, match="no option raduis"):
        design_pursuer(prob, method=method, raduis=0.2)


def test_mirror_result_is_balanced_in_the_limit_or_projected():
    """Flows whose support has no total support (here an entry that must vanish) are
    balanced in the limit (Newton on the dual drives the entry to rounding level, where
    Sinkhorn's linear convergence stalled); flows whose support has no balancing at all
    (the flows 0 -> 1 and 1 -> 0 both must be π_0 > π_1) are not, and the mirror method
    then projects onto the polytope."""
    from meetingtime.solvers.mirror import _feasible

    A = graphs.complete(2)
    prob = mt.PursuerProblem(A, np.full((2, 2), 0.5), np.full(2, 0.5), np.full(2, 0.5))
    x = prob.from_matrix(np.array([[0.9, 0.1], [0.0, 1.0]]))
    y = restore_feasibility(prob, x, iters=2000)
    assert max(prob.feasibility(y).values()) <= 1e-12
    np.testing.assert_allclose(prob.to_matrix(y), np.eye(2), atol=1e-12)
    pi = np.array([0.7, 0.3])
    prob = mt.PursuerProblem(A, np.tile(pi, (2, 1)), pi, pi)
    x = prob.from_matrix(np.array([[0.0, 1.0], [0.5, 0.5]]))
    assert max(prob.feasibility(restore_feasibility(prob, x, iters=2000)).values()) > 1e-8
    y = _feasible(prob, x)
    assert max(prob.feasibility(y).values()) <= 1e-12
    assert np.all(y >= 0)


def test_verbatim_peer_reports_what_it_left_off_the_graph():
    prob = problem("grid:2x3", "rw", uniform=False)
    res = design_pursuer(prob, method="slsqp-fd-matrix", x0=prob.random_feasible(0))
    summary = res.summary()
    assert 0.0 <= summary["off_graph"] <= 1e-8
    assert summary["total_seconds"] >= res.wall_seconds
    ours = design_pursuer(prob, qp_solver="daqp", x0=prob.random_feasible(0))
    assert res.objective == pytest.approx(ours.objective, rel=1e-6)


def test_sqp_reaches_tol_where_decreases_fall_below_the_resolution_of_f():
    """On the 6 x 6 grid the last steps decrease F by less than 1e-15 |F|: SQP used to stop
    there ("no_progress", KKT 2.7e-8); steps that do not measurably increase F are now
    accepted and the KKT residual decides."""
    prob = problem("grid:6x6", "rw", uniform=False)
    res = design_pursuer(prob, qp_solver="daqp", tol=1e-8)
    assert res.status == "converged", res.status
    assert res.kkt_residual <= 1e-8
    assert res.verification.feasible


@pytest.mark.parametrize("seed", range(4))
def test_reduced_qp_is_the_full_qp_even_when_fixing_the_wrong_variables(seed):
    """The QP on the free variables (some held at zero) is certified against the full QP's
    KKT conditions; variables that must move are released, so the step is the full QP's,
    whatever was fixed (here: every variable at zero, or a random half of them)."""
    import scipy.sparse as sp
    from meetingtime.solvers.qp import solve_qp
    from meetingtime.solvers.sqp import _reduced_qp

    prob = problem("grid:4x4", "rw", uniform=False)
    rng = np.random.default_rng(seed)
    x = prob.random_feasible(seed)
    x[rng.random(x.size) < 0.4] = 0.0  # a face of the box (feasibility does not matter here)
    g = prob.gradient(prob.random_feasible(seed + 100))
    C = rng.standard_normal((x.size, x.size))
    B = C @ C.T / x.size + np.eye(x.size)
    A = sp.csr_array(prob.constraints()[0])
    lb, ub = np.maximum(-x, -0.2), np.full(x.size, 0.2)
    full = solve_qp(B, g, A, np.zeros(A.shape[0]), lb, ub, "daqp", eps_abs=1e-12)
    for fixed in ((x == 0), (x == 0) & (rng.random(x.size) < 0.5)):
        red, rounds = _reduced_qp(B, g, A, lb, ub, fixed, "daqp", eps_abs=1e-12)
        assert red.found and rounds >= 1
        np.testing.assert_allclose(red.x, full.x, atol=1e-8)
        z = g + B @ red.x - A.T @ red.y  # the full QP's bound multipliers
        assert np.all(z[np.isclose(red.x, lb)] >= -1e-8)
        assert np.all(np.abs(z[(red.x > lb + 1e-9) & (red.x < ub - 1e-9)]) <= 1e-7)


@pytest.mark.parametrize("backend", ["daqp", "proxqp", "piqp", "clarabel"])
@pytest.mark.parametrize("seed", range(3))
def test_row_sum_elimination_solves_the_same_qp(seed, backend):
    """The QP with one entry per row of P eliminated (solvers.rowsum) returns the direct
    QP's step, and multipliers of *every* row of A_eq that satisfy the full QP's KKT
    conditions (checked here from their definition, not by the module), also on the
    free variables of a reduced QP (rows of P left with one variable, empty rows)."""
    import scipy.sparse as sp
    from meetingtime.solvers.qp import solve_qp
    from meetingtime.solvers.rowsum import solve_qp_eliminating_row_sums

    prob = problem("grid:4x4", "rw", uniform=False)
    rng = np.random.default_rng(seed)
    x = prob.random_feasible(seed)
    x[rng.random(x.size) < 0.4] = 0.0
    g = prob.gradient(prob.random_feasible(seed + 100))
    C = rng.standard_normal((x.size, x.size))
    B = C @ C.T / x.size + np.eye(x.size)
    A = sp.csr_array(prob.constraints()[0])
    lb, ub = np.maximum(-x, -0.2), np.full(x.size, 0.2)
    for free in (np.arange(x.size), np.flatnonzero((x > 0) | (rng.random(x.size) < 0.3))):
        AF = A[:, free]
        rows = np.flatnonzero(np.diff(AF.indptr) > 0)
        Bf, gf, Af, lbf, ubf = B[np.ix_(free, free)], g[free], AF[rows], lb[free], ub[free]
        direct = solve_qp(Bf, gf, Af, np.zeros(rows.size), lbf, ubf, backend, eps_abs=1e-11)
        el = solve_qp_eliminating_row_sums(Bf, gf, Af, lbf, ubf, prob.rows[free],
                                           rows < prob.n, x[free], backend, eps_abs=1e-11)
        assert direct.found and el.found
        d = el.x
        np.testing.assert_allclose(d, direct.x, atol=1e-6)
        assert np.abs(Af @ d).max() <= 1e-9
        assert np.all(d >= lbf - 1e-9) and np.all(d <= ubf + 1e-9)
        w = gf + Bf @ d - Af.T @ el.y  # bound multipliers of the full QP
        tol = 1e-6 * max(1.0, np.abs(gf).max())
        inner = (d > lbf + 1e-7) & (d < ubf - 1e-7)
        assert np.abs(w[inner]).max() <= tol
        assert np.all(w[d <= lbf + 1e-7] >= -tol) and np.all(w[d >= ubf - 1e-7] <= tol)


def test_sqp_eliminating_the_row_sums_takes_the_same_path():
    prob = problem("grid:4x4", "rw", uniform=False)
    a = design_pursuer(prob, qp_solver="daqp", tol=1e-8, eliminate_row_sums=False,
                       reduce_qp=True)
    b = design_pursuer(prob, qp_solver="daqp", tol=1e-8, eliminate_row_sums=True,
                       reduce_qp=True)
    assert a.iterations == b.iterations and a.status == b.status == "converged"
    assert abs(a.objective - b.objective) <= 1e-10 * a.objective
    with pytest.raises(ValueError, match="eliminate_row_sums"):
        design_pursuer(prob, qp_solver="daqp", eliminate_row_sums="yes")


@pytest.mark.parametrize("graph", ["grid:4x4", "grid:6x6"])
def test_sqp_with_the_reduced_qp_takes_the_full_qps_path(graph):
    prob = problem(graph, "rw", uniform=False)
    a = design_pursuer(prob, qp_solver="daqp", tol=1e-8, reduce_qp=False)
    b = design_pursuer(prob, qp_solver="daqp", tol=1e-8, reduce_qp=True)
    assert b.extras["reduced_qp_rounds"] > 0
    assert a.iterations == b.iterations and a.status == b.status == "converged"
    assert abs(a.objective - b.objective) <= 1e-10 * a.objective
    np.testing.assert_allclose([h["f"] for h in b.history if "f" in h],
                               [h["f"] for h in a.history if "f" in h], rtol=1e-9)


def test_reduced_qp_holds_the_zeros_the_last_qp_held_at_their_bound(monkeypatch):
    """The prediction of the variables that stay at zero is the last QP's bound
    multiplier ``g + B d - A^T y > 0`` (the model term included): every variable the last
    step set to zero with a positive multiplier is held (a predictor from the reduced cost
    ``g - A^T y`` alone held few of them where steps are long)."""
    import meetingtime.solvers.sqp as sqp_mod

    calls = []
    orig = sqp_mod._reduced_qp

    def spy(B, g, A, lb, ub, fixed, backend, **kw):
        res, rounds = orig(B, g, A, lb, ub, fixed, backend, **kw)
        calls.append((B, g, A, lb, ub, fixed.copy(), res))
        return res, rounds

    monkeypatch.setattr(sqp_mod, "_reduced_qp", spy)
    prob = problem("grid:6x6", "rw", uniform=False)
    design_pursuer(prob, qp_solver="daqp", tol=1e-8, reduce_qp=True)
    assert len(calls) >= 5
    held = 0
    for (B, g, A, lb, ub, _, res), (_, _, _, lb_next, _, fixed, _) in pairwise(calls):
        d = np.clip(res.x, lb, ub)
        w = g + B @ d - A.T @ res.y
        zero_next = lb_next == 0  # (lb = max(-x, -radius): the next iterate's zeros)
        # zeros of the next iterate that this QP held at their bound with w > 0
        expect = zero_next & (w > 0)
        assert np.all(fixed[expect]), "a zero with a positive multiplier was not held"
        assert not np.any(fixed & ~zero_next)
        held += int(fixed.sum())
    assert held > 0


def test_curvature_backoff_reaches_the_same_kkt_point_and_is_checked():
    """Halving the model after steps that beat it by 1.5x is a change of path only: on the
    4 x 4 grid from the max-entropy start both settings converge to the best known 17.3659
    (the multistart test's value), and the default takes the backoff at least once."""
    prob = problem("grid:4x4", "rw", uniform=False)
    on = design_pursuer(prob, qp_solver="daqp", tol=1e-9)
    off = design_pursuer(prob, qp_solver="daqp", tol=1e-9, curvature_backoff=1.0)
    assert on.extras["curvature_backoffs"] > 0 and off.extras["curvature_backoffs"] == 0
    for res in (on, off):
        assert res.status == "converged" and res.verification.feasible
        assert res.objective == pytest.approx(17.3659313, rel=1e-7)
    other = design_pursuer(prob, qp_solver="clarabel", tol=1e-9)  # "auto": off, not active set
    assert other.extras["curvature_backoffs"] == 0 and other.status == "converged"
    for bad in (0.0, 1.5, -0.5, "on"):
        with pytest.raises(mt.InvalidOptionError, match="curvature_backoff"):
            design_pursuer(prob, qp_solver="daqp", curvature_backoff=bad)


def test_hessian_at_an_infeasible_iterate_uses_one_factorisation_and_is_exact():
    """IPOPT's interior iterates have rows off 1: the Krylov system then has no structured
    Hessian path; the m solves go through one sparse LU (they took minutes by GMRES at
    8 x 8) and the Hessian still matches differences of the gradient and the HVPs."""
    A = graphs.parse_graph("grid:3x3")
    ev = make_evader("rw", A)
    prob = mt.PursuerProblem(A, ev.P, ev.pi, ev.pi, method="krylov")
    x = prob.random_feasible(3) * 1.01  # rows sum to 1.01: infeasible
    rng = np.random.default_rng(1)
    d = rng.standard_normal(x.size)
    h = 1e-6
    with prob.allowing_infeasible():
        H = prob.hessian(x)
        gd = (prob.gradient(x + h * d) - prob.gradient(x - h * d)) / (2 * h)
        hv = prob.hvp(x, d)
    assert np.allclose(H, H.T)
    assert np.allclose(H @ d, gd, rtol=1e-5, atol=1e-6 * np.abs(gd).max())
    assert np.allclose(H @ d, hv, rtol=1e-9, atol=1e-11 * np.abs(hv).max())


def test_sqp_stops_before_an_iteration_that_would_overrun_its_time_limit():
    """The clock used to be read only between iterations: an iteration that starts just
    before the limit ran past it (a dense graph's QP with daqp, which takes no time limit,
    took tens of seconds, and the bench harness killed the run).  Here each iteration is
    made to take at least 0.25 s (a callback that sleeps): with a 1 s limit the run stops
    after the third, at about 0.75 s, not after the fourth, past 1 s."""
    import time

    prob = problem("grid:4x4", "rw")

    def slow(x, f):
        time.sleep(0.25)

    res = design_pursuer(prob, qp_solver="daqp", time_limit=1.0, tol=1e-14, callback=slow)
    assert res.status == "time_limit", res.status
    assert 2 <= res.iterations <= 4
    assert res.wall_seconds <= 1.0
    assert res.verification.feasible


def test_slsqp_stops_before_an_evaluation_that_would_come_after_its_time_limit():
    """The peers read the clock at each evaluation: with evaluations 0.25 s apart and a 1 s
    limit SLSQP stops at about 0.75 s, not at the first evaluation past 1 s (SLSQP's own
    subproblem at 2,754 variables took ~30 s between two evaluations and overran)."""
    import time

    prob = problem("grid:4x4", "rw")
    value_and_gradient = prob.value_and_gradient

    def slow(x):
        time.sleep(0.25)
        return value_and_gradient(x)

    prob.value_and_gradient = slow
    res = design_pursuer(prob, method="slsqp", time_limit=1.0, tol=1e-14)
    assert res.status == "time_limit", res.status
    # stopped at ~0.75 s, then one (slow) evaluation of the best point: ~1.0 s; the old
    # check stopped past 1 s and the same evaluation made it ~1.25 s
    assert res.wall_seconds <= 1.15
    assert res.verification.feasible


def test_the_committed_best_known_20x20_chain_is_feasible_with_the_objective_quoted():
    """The README and ``bench/results/hopping_lbfgs_20x20/`` quote 481.148574 for this chain."""
    from pathlib import Path

    from meetingtime.solvers.problems import build_problem

    path = Path(__file__).parents[1] / "bench/results/hopping_lbfgs_20x20/best_20x20_rw.csv"
    P = np.loadtxt(path, delimiter=",")
    prob = build_problem("grid:20x20", "rw")
    v = prob.verify(P)
    assert v.feasible, v.residuals
    assert max(v.residuals.values()) < 1e-12
    assert v.objective == pytest.approx(481.148574, abs=5e-7)


def test_cli_design_x0_continues_from_a_saved_design(capsys, tmp_path):
    """``--x0`` a chain ``--save`` wrote: the search restarts at that design (its
    objective again, in few iterations); a model name is a start too."""
    saved = tmp_path / "P.csv"
    assert main(["design", "--graph", "grid:3x3", "--evader", "rw", "--save", str(saved),
                 "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(["design", "--graph", "grid:3x3", "--evader", "rw", "--x0", str(saved),
                 "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["start"] == "x0"
    assert again["objective"] == pytest.approx(first["objective"], rel=1e-9)
    assert again["iterations"] < first["iterations"]
    assert main(["design", "--graph", "grid:3x3", "--evader", "rw", "--pi-p", "uniform",
                 "--x0", "rw", "--json"]) == 0  # the RW is not stationary for uniform pi
    out = json.loads(capsys.readouterr().out)
    assert out["start"] == "x0" and out["feasible"]


def test_cli_design_x0_bad_input_is_a_clear_error(capsys, tmp_path):
    assert main(["design", "--graph", "grid:3x3", "--x0", str(tmp_path / "none.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    wrong = tmp_path / "ring.npy"
    np.save(wrong, np.full((5, 5), 0.2))
    assert main(["design", "--graph", "grid:3x3", "--x0", str(wrong)]) == 2
    assert "5 states" in capsys.readouterr().err
    # a support on which node 0 is left but never entered: no chain on it has a
    # positive pi stationary
    A = graphs.grid(3, 3)
    P = np.where(A, 1.0, 0.0)
    P[:, 0] = 0.0
    np.save(wrong, P / P.sum(1, keepdims=True))
    assert main(["design", "--graph", "grid:3x3", "--x0", str(wrong)]) == 2
    err = capsys.readouterr().err
    assert "--x0" in err and "no positive entry" in err


@pytest.mark.parametrize("suffix", [".csv", ".npy"])
def test_save_chain_reads_back_exactly(tmp_path, suffix):
    """``meetingtime.cli.save_chain`` then ``load_model``: every entry to the last bit
    (``%.17g`` in a CSV), zeros included."""
    from meetingtime.io import load_model, save_chain

    A = graphs.grid(4, 4)
    rng = np.random.default_rng(3)
    P = np.where(A, rng.random(A.shape) ** 3, 0.0)
    P[0, 1] = 0.0  # an edge at zero
    P /= P.sum(1, keepdims=True)
    path = save_chain(tmp_path / f"P{suffix}", P)
    assert path.name == f"P{suffix}"
    np.testing.assert_array_equal(load_model(str(path), A), P)


def test_cli_design_save_with_another_suffix_fails_before_the_solve(capsys, tmp_path,
                                                                   monkeypatch):
    import meetingtime.solvers.cli as solvers_cli

    def no_solve(*args, **kwargs):
        raise AssertionError("the solve ran before --save was checked")

    monkeypatch.setattr(solvers_cli, "design_pursuer", no_solve)
    assert main(["design", "--graph", "grid:3x3", "--evader", "rw",
                 "--save", str(tmp_path / "P.txt")]) == 2
    assert "must end in .npy or .csv" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("method", ["sqp", "sqp-lbfgs"])
def test_a_local_solve_does_not_depend_on_earlier_evaluations_of_the_problem(method):
    """The evaluations' warm starts (last meeting times, adjoint, capacitance LU) change
    an evaluation within its tolerance only, but a solve's path amplifies that: each local
    method forgets them first (``PursuerProblem.reset_warm_starts``), so the same start
    gives the same chain bit for bit, whatever the problem evaluated before.  Without the
    reset both cases fail here (and the mirror method's, which resets alike; 70 s at this
    size, so not run here)."""
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.problems import build_problem

    prob = build_problem("grid:8x8", "rw")
    x = prob.random_feasible(1)
    kw = {"qp_solver": "piqp"}
    first = design_pursuer(prob, method=method, x0=x, tol=1e-8, **kw)
    for s in range(3):  # other chains evaluated in between, and another solve
        prob.value_and_gradient(prob.random_feasible(10 + s))
    design_pursuer(prob, method=method, x0=prob.random_feasible(7), tol=1e-8, **kw)
    again = design_pursuer(prob, method=method, x0=x, tol=1e-8, **kw)
    assert first.iterations == again.iterations
    assert np.array_equal(first.P, again.P) and first.objective == again.objective


def test_cli_design_x0_takes_one_chain_of_the_annuli_library(capsys, tmp_path):
    """``--x0 annuli:2-1``: the library's chain of that composition is the start — a
    solve from it equals ``design_pursuer`` from ``annuli_start`` bit for bit; a
    composition that does not fill the rings, a malformed one and a graph that is not a
    square grid are clear errors."""
    from meetingtime.solvers.patterns import annuli_start
    from meetingtime.solvers.problems import build_problem

    saved = tmp_path / "P.npy"
    assert main(["design", "--graph", "grid:6x6", "--evader", "rw", "--method", "sqp",
                 "--qp-solver", "daqp", "--x0", "annuli:2-1", "--save", str(saved),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    prob = build_problem("grid:6x6", "rw")
    ref = design_pursuer(prob, method="sqp", qp_solver="daqp",
                         x0=annuli_start(prob, (2, 1)))
    assert out["start"] == "x0" and out["objective"] == ref.objective
    assert np.array_equal(np.load(saved), ref.P)
    for spec, message in (("annuli:2-2", "summing to the 3 rings"),
                          ("annuli:2-x", "band widths in rings")):
        assert main(["design", "--graph", "grid:6x6", "--x0", spec]) == 2
        assert message in capsys.readouterr().err
    assert main(["design", "--graph", "ring:6", "--x0", "annuli:3"]) == 2
    assert "square k x k grid" in capsys.readouterr().err


def test_cli_design_x0_takes_one_chain_of_the_folded_library(capsys):
    """``--x0 folded-tongues:2-2-1``: a solve from it equals ``design_pursuer`` from
    ``folded_start`` bit for bit, and ``--patterns folded`` takes the library."""
    from meetingtime.solvers.patterns import folded_start
    from meetingtime.solvers.problems import build_problem

    prob = build_problem("grid:10x10", "rw")
    assert main(["design", "--graph", "grid:10x10", "--evader", "rw", "--method", "sqp",
                 "--qp-solver", "daqp", "--x0", "folded-tongues:2-2-1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = design_pursuer(prob, method="sqp", qp_solver="daqp",
                         x0=folded_start(prob, (2, 2, 1), tongues=True))
    assert out["objective"] == ref.objective
    assert main(["design", "--graph", "grid:8x8", "--method", "sqp", "--qp-solver", "daqp",
                 "--patterns", "folded", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["start"] == "folded:2-2"
    assert main(["design", "--graph", "grid:8x8", "--x0", "folded:3-1"]) == 2
    assert "(w, w) or (w, w, m)" in capsys.readouterr().err


def test_cli_design_x0_takes_the_field_of_a_chain_file(capsys, tmp_path):
    """``--x0 field:CHAIN``: the start from that chain's direction field — a solve from it
    equals ``design_pursuer`` from ``field_start`` bit for bit; a missing file is a clear
    error that names it."""
    from meetingtime.solvers.patterns import field_start
    from meetingtime.solvers.problems import build_problem

    prob = build_problem("grid:4x4", "rw")
    P = prob.to_matrix(prob.random_feasible(3))
    chain = tmp_path / "chain.csv"
    np.savetxt(chain, P, delimiter=",")
    assert main(["design", "--graph", "grid:4x4", "--evader", "rw", "--method", "sqp",
                 "--qp-solver", "daqp", "--x0", f"field:{chain}", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = design_pursuer(prob, method="sqp", qp_solver="daqp",
                         x0=field_start(prob, np.loadtxt(chain, delimiter=",")))
    assert out["start"] == "x0" and out["objective"] == ref.objective
    assert main(["design", "--graph", "grid:4x4", "--x0", f"field:{tmp_path}/no.csv"]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.parametrize("limit", [0, -1.0, float("nan"), "60", True])
def test_design_pursuer_rejects_a_time_limit_that_is_not_positive_seconds(limit, capsys):
    """A time limit of 0 s, negative, NaN, a string or a bool is a clear error (before,
    ``--time-limit -1`` returned the start with status ``time_limit``)."""
    from meetingtime.solvers.problems import build_problem

    prob = build_problem("grid:3x3", "rw")
    with pytest.raises(mt.InvalidOptionError, match="time_limit is wall-clock seconds"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", time_limit=limit)
    if isinstance(limit, float):  # the CLI refuses it while parsing, before any work
        with pytest.raises(SystemExit) as exc:
            main(["design", "--graph", "grid:3x3", "--time-limit", str(limit)])
        assert exc.value.code == 2
        assert "argument --time-limit: expected seconds > 0" in capsys.readouterr().err
