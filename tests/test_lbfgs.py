"""The limited-memory model of SQP (``hessian="lbfgs"``, :mod:`solvers.lbfgs`)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.solvers import design_pursuer, starting_points
from meetingtime.solvers.lbfgs import LBFGSModel, lifted_qp
from meetingtime.solvers.problems import build_problem
from meetingtime.solvers.qp import solve_qp

import meetingtime as mt


def _bfgs_recursion(sigma, S, R):
    """Textbook BFGS from ``σ I`` through the pairs in order (Nocedal & Wright eq. 6.19)."""
    B = sigma * np.eye(S[0].size)
    for s, r in zip(S, R, strict=True):
        Bs = B @ s
        B = B - np.outer(Bs, Bs) / (s @ Bs) + np.outer(r, r) / (s @ r)
    return B


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 12), memory=st.integers(1, 5),
       pairs=st.integers(1, 9), indefinite=st.booleans())
def test_compact_model_is_the_bfgs_recursion_of_its_kept_pairs(seed, m, memory, pairs,
                                                                indefinite):
    rng = np.random.default_rng(seed)
    G = rng.standard_normal((m, m))
    H = G @ G.T + 0.1 * np.eye(m)
    if indefinite:  # a nonconvex objective: y^T s may be negative, damping must hold
        H -= 2.0 * np.eye(m)
    model = LBFGSModel(m, sigma=1.0, memory=memory)
    for _ in range(pairs):
        s = rng.standard_normal(m)
        model.update(s, H @ s)
    assert len(model.S) == min(memory, pairs)
    assert all(s @ r > 0 for s, r in zip(model.S, model.R, strict=True))
    B = _bfgs_recursion(model.sigma, model.S, model.R)
    scale = max(1.0, np.abs(B).max())
    assert np.abs(model.dense() - B).max() <= 1e-8 * scale
    d = rng.standard_normal(m)
    assert np.allclose(model @ d, B @ d, rtol=1e-8, atol=1e-8 * scale)
    assert np.linalg.eigvalsh((B + B.T) / 2).min() > 0


def test_lifted_qp_gives_the_dense_qp_step_of_the_clipped_model():
    prob = build_problem("grid:3x3", "rw")
    x = prob.random_feasible(1)
    model = LBFGSModel(prob.m, sigma=1.0, memory=4)
    for k in range(6):  # pairs from the problem's own gradients along random feasible moves
        y = prob.random_feasible(10 + k)
        s = 0.3 * (y - x)
        model.update(s, prob.gradient(x + s) - prob.gradient(x))
    g = prob.gradient(x)
    A, _ = prob.constraints()
    radius = 0.05
    lb, ub = np.maximum(-x, -radius), np.full(prob.m, radius)
    keep = model.lam > 1e-12 * model.sigma
    B_plus = model.sigma * np.eye(prob.m) + (model.U[:, keep] * model.lam[keep]) @ \
        model.U[:, keep].T
    lifted = lifted_qp(model, g, A, lb, ub, "clarabel", eps_abs=1e-10)
    dense = solve_qp(B_plus, g, A, np.zeros(A.shape[0]), lb, ub, "daqp", eps_abs=1e-12)
    assert lifted.found and dense.found
    assert np.abs(lifted.x - dense.x).max() < 1e-6
    # the multipliers of A d = 0 in the dense QP's convention (g + B d = A^T y + bounds)
    assert lifted.y.shape == (A.shape[0],)
    free = (np.abs(dense.x - lb) > 1e-7) & (np.abs(dense.x - ub) > 1e-7)
    assert np.abs((g + B_plus @ lifted.x - A.T @ lifted.y)[free]).max() < 1e-5


@pytest.mark.parametrize("qp_solver", ["clarabel", "piqp"])
def test_sqp_lbfgs_reaches_slsqps_minimum_from_the_same_start(qp_solver):
    prob = build_problem("grid:4x4", "rw")
    x0 = starting_points(prob, 1)[0][1]  # (random starts may end in different minima)
    ours = design_pursuer(prob, method="sqp-lbfgs", qp_solver=qp_solver, x0=x0, tol=1e-8)
    peer = design_pursuer(prob, method="slsqp", x0=x0, tol=1e-10)
    assert ours.verification.feasible and peer.verification.feasible
    assert ours.method == "sqp-lbfgs" and ours.qp_solver == qp_solver
    assert ours.kkt_residual <= 1e-7
    assert ours.objective == pytest.approx(peer.objective, rel=1e-7)
    # the objective is the core evaluator's, not the method's claim
    assert ours.objective == pytest.approx(
        mt.mean_meeting_time(ours.P, prob.P_e, prob.pi_p, prob.pi_e), rel=1e-10)


def test_lbfgs_options_are_checked():
    prob = build_problem("grid:3x3", "rw")
    with pytest.raises(mt.InvalidOptionError, match="dense backend"):
        design_pursuer(prob, method="sqp-lbfgs", qp_solver="daqp")
    with pytest.raises(mt.InvalidOptionError, match="curvature_backoff"):
        design_pursuer(prob, method="sqp-lbfgs", qp_solver="clarabel", curvature_backoff=0.5)
    with pytest.raises(mt.InvalidOptionError, match="unknown hessian"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", hessian="lbgfs")
    with pytest.raises(mt.InvalidOptionError, match="memory"):
        design_pursuer(prob, method="sqp-lbfgs", qp_solver="clarabel", memory=0)
