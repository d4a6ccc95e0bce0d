"""Every method agrees with the paper's Kronecker formula; finiteness by graph search;
Monte Carlo agrees within its confidence interval; the Kac-type identity."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import chain_pairs, random_chain
from hypothesis import given
from hypothesis import strategies as st

import meetingtime as mt
from meetingtime import graphs
from meetingtime.linsolve.dense import kronecker_matrix


def _reference(P_p, P_e):
    """Theorem 1 (iv) literally, on the pairs a direct reachability check calls finite."""
    n = P_p.shape[0]
    fin = _brute_force_finite(P_p, P_e)
    A = kronecker_matrix(P_p, P_e, fin)
    x = np.linalg.solve(A, fin.ravel(order="F").astype(float))
    return np.where(fin, x.reshape((n, n), order="F"), np.inf)


def _brute_force_finite(P_p, P_e):
    """Independent finiteness oracle: a state of the absorbing product chain is finite iff
    every off-diagonal state reachable from it (transitive closure by repeated squaring of
    the boolean matrix) can reach the diagonal."""
    n = P_p.shape[0]
    K = np.kron(P_e > 0, P_p > 0).astype(int)  # index i + n j
    diag = np.eye(n, dtype=bool).ravel(order="F")
    step = K.copy()
    step[:, diag] = 0  # walks continue only through off-diagonal pairs ...
    step[diag, :] = 0  # ... and stop once the walkers have met
    R = (np.eye(n * n, dtype=int) + step) > 0
    for _ in range(int(np.ceil(np.log2(n * n))) + 1):
        R = (R.astype(int) @ R.astype(int)) > 0
    hits = (K[:, diag].sum(1) > 0)
    can_meet = (R.astype(int) @ hits.astype(int)) > 0  # some reachable state steps into D
    # states reached after one real step (a diagonal start must leave first)
    reach = ((K.astype(int) @ R.astype(int)) > 0) & ~diag[None, :]
    reach |= np.eye(n * n, dtype=bool) & ~diag[:, None]
    bad = ~can_meet & ~diag
    finite = ~((reach.astype(int) @ bad.astype(int)) > 0)
    return finite.reshape((n, n), order="F")


@given(chain_pairs())
def test_finiteness_matches_brute_force(pair):
    P_p, P_e = pair
    assert np.array_equal(mt.finite_pairs(P_p, P_e), _brute_force_finite(P_p, P_e))


@given(chain_pairs())
@pytest.mark.parametrize("method", ["sparse", "krylov", "auto"])
def test_methods_agree_with_dense(method, pair):
    P_p, P_e = pair
    ref = mt.meeting_times(P_p, P_e, method="dense")
    M = mt.meeting_times(P_p, P_e, method=method)
    assert np.array_equal(np.isinf(M), np.isinf(ref))
    fin = np.isfinite(ref)
    assert np.allclose(M[fin], ref[fin], rtol=1e-9, atol=0)


@given(chain_pairs(n_max=5))
def test_dense_is_the_papers_formula(pair):
    P_p, P_e = pair
    ref = _reference(P_p, P_e)
    M = mt.meeting_times(P_p, P_e, method="dense")
    assert np.array_equal(np.isinf(M), np.isinf(ref))
    assert np.allclose(M[np.isfinite(M)], ref[np.isfinite(ref)], rtol=1e-10)


@pytest.mark.parametrize("kinds", [("dense", "reversible"), ("reversible", "reversible"),
                                   ("lazy_tour", "dense"), ("sparse", "lazy_tour")])
@pytest.mark.parametrize("n", [12, 30])
def test_krylov_larger_n(kinds, n):
    rng = np.random.default_rng(n)
    P_p, P_e = random_chain(rng, n, kinds[0]), random_chain(rng, n, kinds[1])
    ref = mt.meeting_times(P_p, P_e, method="sparse")
    M = mt.meeting_times(P_p, P_e, method="krylov")
    assert np.allclose(M, ref, rtol=1e-9)


def test_opposite_tours_odd_ring_are_finite_despite_unit_products():
    """Opposite tours on an odd ring: finite M although many eigenvalue products equal 1
    (the Stein preconditioner must deflate them all)."""
    n = 7
    C = np.zeros((n, n))
    C[np.arange(n), (np.arange(n) + 1) % n] = 1
    for method in ("dense", "sparse", "krylov"):
        M = mt.meeting_times(C.T, C, method=method)
        assert np.all(np.isfinite(M))
        g = (np.subtract.outer(np.arange(n), np.arange(n))) % n
        # gap g shrinks by 2 (mod n) per step: g even -> g/2, odd -> (g + n)/2, 0 -> n
        expect = np.where(g == 0, n, np.where(g % 2 == 0, g / 2, (g + n) / 2))
        assert np.allclose(M, expect)


def test_trap_pair_is_infinite_even_though_it_can_meet():
    """A pair that reaches the diagonal with probability 1/2 only has infinite mean: graph
    search must look for reachable never-meeting pairs, not just for a walk to the diagonal."""
    P_p = np.array([[0, 0.5, 0.5], [0, 1, 0], [0, 0, 1]])
    P_e = np.eye(3)
    M = mt.meeting_times(P_p, P_e)
    assert np.isinf(M[0, 1]) and np.isinf(M[0, 2])
    assert M[1, 1] == 1 and M[2, 2] == 1
    assert np.isinf(M[0, 0])  # from (0, 0) the evader sits at 0, the pursuer leaves forever
    res = mt.simulate_meeting(P_p, P_e, 0, 1, runs=2000, seed=3, max_steps=50)
    assert 0.4 < res.censored / 2000 < 0.6


@pytest.mark.parametrize("pair", [(0, 1), (2, 5), (3, 3)])
def test_monte_carlo_agrees(pair):
    A = graphs.grid(2, 3)
    rng = np.random.default_rng(7)
    P_p = random_chain(rng, 6, "dense") * A
    P_p /= P_p.sum(1, keepdims=True)
    P_e = mt.random_walk(A)
    M = mt.meeting_times(P_p, P_e)
    sim = mt.simulate_meeting(P_p, P_e, *pair, runs=40_000, seed=11)
    lo, hi = sim.confidence_interval(z=4.0)
    assert sim.censored == 0
    assert lo <= M[pair] <= hi


@given(chain_pairs(kinds=("dense", "sparse", "reversible")))
def test_kac_identity(pair):
    """sum_k pi_p[k] pi_e[k] M[k, k] = 1 for irreducible pairs (NOTES.md)."""
    P_p, P_e = pair
    if not (mt.chain_structure(P_p).irreducible and mt.chain_structure(P_e).irreducible):
        return
    M = mt.meeting_times(P_p, P_e)
    if not np.all(np.isfinite(M)):
        return
    pi_p, pi_e = mt.stationary_distribution(P_p), mt.stationary_distribution(P_e)
    assert np.sum(pi_p * pi_e * np.diag(M)) == pytest.approx(1.0, rel=1e-9)


def test_sparse_inputs_accepted_everywhere():
    A = graphs.grid(4, 4)
    P = mt.random_walk(A)
    S = sp.csr_array(P)
    ref = mt.meeting_times(P, P)
    for method in ("dense", "sparse", "krylov"):
        assert np.allclose(mt.meeting_times(S, S, method=method), ref, rtol=1e-10)
    assert mt.mean_meeting_time(S, P) == pytest.approx(mt.mean_meeting_time(P, P))
    assert np.allclose(mt.stationary_distribution(S), mt.stationary_distribution(P))
    assert np.allclose(mt.hitting_times(S), mt.hitting_times(P))
    assert np.allclose(mt.capture_probability(S, S, 5), mt.capture_probability(P, P, 5))


def test_warm_start_gives_the_same_answer():
    P = mt.random_walk(graphs.grid(5, 5))
    rng = np.random.default_rng(0)
    Q = random_chain(rng, 25, "dense")
    first = mt.solve_meeting_times(P, Q, method="krylov")
    P2 = 0.99 * P + 0.01 * np.eye(25)
    warm = mt.solve_meeting_times(P2, Q, method="krylov", x0=first.M)
    cold = mt.meeting_times(P2, Q, method="dense")
    assert np.allclose(warm.M, cold, rtol=1e-9)
    assert warm.residual < 1e-10


def test_reported_residual_is_small():
    P = mt.random_walk(graphs.grid(6, 6))
    for method in ("dense", "sparse", "krylov"):
        assert mt.solve_meeting_times(P, P, method=method).residual < 1e-12


def test_meeting_ends_the_walk_even_next_to_a_trap():
    """Found by hypothesis against an oracle that let walks continue after meeting: evader
    parked at 1, pursuer at 2 steps to 1 (meet) or stays; node 1's onward edge to the trap 0
    is irrelevant once met, so M[2, 1] = 1 / P_p[2, 1] is finite."""
    P_p = np.array([[1.0, 0, 0], [0.5, 0.25, 0.25], [0, 0.75, 0.25]])
    P_e = np.array([[1.0, 0, 0], [0, 1, 0], [0.3, 0, 0.7]])
    for method in ("dense", "sparse", "krylov"):
        M = mt.meeting_times(P_p, P_e, method=method)
        assert M[2, 1] == pytest.approx(1 / 0.75)
        assert np.isinf(M[1, 1])  # from (1, 1) the pursuer may fall into the trap 0


@pytest.mark.parametrize("err", [3e-9, 3e-7, 5e-6, 3e-5, 1e-4])
def test_krylov_on_rows_off_by_rounding_matches_sparse_lu(err):
    """An optimizer's iterate whose rows are off by ``err`` (SLSQP: 3e-7 at n = 400, and
    beyond 1e-5 on some steps): the capacitance form as refined approximate inverse, or as
    the preconditioner of GMRES on the full system where refinement does not converge,
    checked on the true residual."""
    rng = np.random.default_rng(7)
    n = 14
    P_p = random_chain(rng, n, "sparse")
    P_e = random_chain(rng, n, "reversible")
    P_p = P_p * (1 + err * rng.uniform(-1, 1, size=(n, 1)))  # rows sum to 1 +- err
    kry = mt.solve_meeting_times(P_p, P_e, "krylov", stochastic=False)
    ref = mt.solve_meeting_times(P_p, P_e, "sparse", stochastic=False)
    assert "capacitance" in kry.system.stats.notes
    assert np.allclose(kry.M, ref.M, rtol=1e-10, atol=0)
    assert kry.system.has_rank_one_contractions == (err <= 1e-8)


@given(chain_pairs(kinds=("dense", "sparse", "periodic", "lazy_tour", "reducible")))
def test_irreducible_with_loop_shortcut_never_claims_wrongly(pair):
    from meetingtime.finiteness import _irreducible_with_loop

    P_p, _ = pair
    if _irreducible_with_loop(P_p):
        s = mt.chain_structure(P_p)
        assert s.irreducible and s.periods == (1,)
    s = mt.chain_structure(P_p)
    if s.irreducible and np.diagonal(P_p).max() > 0:
        assert _irreducible_with_loop(P_p)  # complete on dense input


def test_problem_finiteness_cache_follows_the_support():
    """The problem reuses an all-finite answer for supersets of its support (finiteness
    is monotone); every answer must still equal a fresh graph search."""
    A = graphs.ring(4)
    P_e = np.roll(np.eye(4), 1, axis=1)  # a tour: the evader is periodic
    prob = mt.PursuerProblem(A, P_e, np.full(4, 0.25), np.full(4, 0.25))
    rng = np.random.default_rng(3)
    for _ in range(60):
        W = A * (rng.random((4, 4)) < rng.uniform(0.3, 1.0))
        W[np.arange(4), (np.arange(4) + rng.integers(0, 2, 4) * 2 - 1) % 4] = 1.0  # a step
        P = W / W.sum(1, keepdims=True)
        assert np.array_equal(prob._finite(P), mt.finite_pairs(P, P_e))


def test_capacitance_preconditioner_from_another_chain_changes_iterations_not_answers():
    # KrylovSystem(capacitance_preconditioner=LU of an earlier chain's bordered capacitance
    # matrix, same stationary distributions): the same solutions, forward and adjoint, in
    # fewer GMRES iterations; the chain's own LU makes GMRES converge at once
    from meetingtime.linsolve.krylov import KrylovSystem

    A = graphs.grid(5, 5)
    P_e = mt.random_walk(A)
    pi = mt.stationary_distribution(P_e)
    prob = mt.PursuerProblem(A, P_e, pi, pi)
    P1 = prob.to_matrix(prob.random_feasible(0))
    P2 = prob.to_matrix(0.9 * prob.random_feasible(0) + 0.1 * prob.random_feasible(1))
    finite = np.ones((25, 25), bool)
    C = np.ones((25, 25))
    cap1 = KrylovSystem(P1, P_e, finite)._capacitance_lu()
    cap2 = KrylovSystem(P2, P_e, finite)._capacitance_lu()
    plain = KrylovSystem(P2, P_e, finite)
    X, L = plain.solve(C), plain.solve_adjoint(C)
    for cap, most in ((cap1, None), (cap2, 4)):  # (own LU: at most 2 per GMRES call)
        s = KrylovSystem(P2, P_e, finite, capacitance_preconditioner=cap)
        np.testing.assert_allclose(s.solve(C), X, rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(s.solve_adjoint(C), L, rtol=1e-11, atol=1e-9)
        assert s.stats.iterations < plain.stats.iterations
        if most is not None:
            assert s.stats.iterations <= most


def _exact_capacitance(pre, n):
    """``K[:, k] = diag G~^{-1}(P Diag(e_k) Q^T)``: ``n`` applications, the definition."""
    return np.column_stack([pre.diag_inverse_of_sandwich_diag(np.eye(n)[k]) for k in range(n)])


@given(st.integers(12, 40), st.sampled_from(["dense", "sparse", "reversible", "lazy_tour"]),
       st.integers(0, 2**16))
def test_evader_kernel_capacitance_approaches_the_exact_matrix(n, kind, seed):
    """``EvaderKernel``: ``K ≈ Σ_t (V diag(c_t) V^{-1}) ∘ B_t (+ the unit column)`` against
    ``K`` built column by column, for pursuers in real form (complex pairs), with a real
    spectrum and reversible, against a reversible evader: the error falls with the kernel's
    tolerance (1e-4 -> 1e-12), so the formula is exact in the limit and not merely close."""
    from meetingtime.linsolve.stein import SteinPreconditioner, evader_kernel, spectral_basis

    rng = np.random.default_rng(seed)
    Q = random_chain(rng, n, "reversible")
    P = random_chain(rng, n, kind)
    bq = spectral_basis(Q)
    assert bq.kind == "symmetric"
    pre = SteinPreconditioner(P, Q, basis_e=bq)
    if pre.kind not in ("symmetric", "eig") or not pre._real:
        return  # (a pursuer with no eigenbasis: the half-Schur form, no kernel)
    K = _exact_capacitance(pre, n)
    scale = np.abs(K).max()
    errors = []
    for tol in (1e-4, 1e-12):
        ker = evader_kernel(bq, tol=tol, dtype=np.float64)
        assert ker is not None and ker.rank <= n - 1
        assert np.all(np.diff(ker.singular_values) <= 0)
        np.testing.assert_allclose(ker.G.T @ ker.G, np.eye(ker.rank), atol=1e-12)
        assert not ker.G[ker.unit].any()
        Kt = pre.capacitance_approximation(ker)
        errors.append(np.abs(Kt - K).max() / scale)
    assert errors[1] <= 1e-9
    assert errors[1] <= errors[0] or errors[0] <= 1e-9
    single = pre.capacitance_approximation(evader_kernel(bq))  # the default, a preconditioner
    assert np.abs(single - K).max() <= 1e-4 * scale


def test_evader_kernel_applies_only_where_its_formula_holds():
    """``None`` for no basis, an evader with complex eigenvalues, several unit eigenvalues
    (the fast evader ``P_e = I``), the eigenvalue -1 (a periodic evader, whose ``h(λ μ)``
    has a pole on the unit circle), a ``B`` over ``max_bytes``; and a preconditioner built
    on another basis object declines the kernel instead of using the wrong ``W``."""
    from meetingtime.linsolve.stein import SteinPreconditioner, evader_kernel, spectral_basis

    rng = np.random.default_rng(5)
    n = 15
    Q = random_chain(rng, n, "reversible")
    bq = spectral_basis(Q)
    assert evader_kernel(None) is None
    assert evader_kernel(spectral_basis(np.eye(n))) is None
    tour = spectral_basis(random_chain(rng, n, "lazy_tour"))
    assert tour.swap is not None and evader_kernel(tour) is None
    assert evader_kernel(bq, max_bytes=0) is None
    shift = np.roll(np.eye(12), 1, axis=1)
    bipartite = spectral_basis((shift + shift.T) / 2)  # the 12-ring's walk: μ = -1
    assert bipartite.kind == "symmetric" and evader_kernel(bipartite) is None
    ker = evader_kernel(bq)
    P = random_chain(rng, n, "dense")
    assert SteinPreconditioner(P, Q, basis_e=spectral_basis(Q)) \
        .capacitance_approximation(ker) is None
    assert SteinPreconditioner(P, Q, basis_e=bq).capacitance_approximation(ker) is not None
    for bad in ({"tol": 0.0}, {"tol": 1.0}, {"tol": "1e-6"}, {"tol": float("nan")},
                {"dtype": np.int64}, {"dtype": np.complex128}):
        with pytest.raises(mt.InvalidOptionError, match="evader_kernel"):
            evader_kernel(bq, **bad)


@pytest.mark.parametrize("kind", ["dense", "reversible"])
def test_kernel_preconditioner_changes_iterations_not_answers(kind):
    """``KrylovSystem(kernel_e=...)``: the LU of this chain's approximate capacitance matrix
    preconditions the capacitance GMRES; forward and adjoint solutions as without it, in
    at most two GMRES steps per call where the plain one takes many more."""
    from meetingtime.linsolve.krylov import KrylovSystem
    from meetingtime.linsolve.stein import evader_kernel, spectral_basis

    rng = np.random.default_rng(3)
    n = 30
    P_e = random_chain(rng, n, "reversible")
    P = random_chain(rng, n, kind)
    bq = spectral_basis(P_e)
    finite = np.ones((n, n), bool)
    C = rng.random((n, n))
    plain = KrylovSystem(P, P_e, finite, basis_e=bq)
    X, L = plain.solve(C), plain.solve_adjoint(C)
    s = KrylovSystem(P, P_e, finite, basis_e=bq, kernel_e=evader_kernel(bq))
    assert any(note.startswith("kernel rank") for note in s.stats.notes)
    np.testing.assert_allclose(s.solve(C), X, rtol=1e-10, atol=1e-10 * np.abs(X).max())
    np.testing.assert_allclose(s.solve_adjoint(C), L, rtol=1e-10, atol=1e-10 * np.abs(L).max())
    assert s.stats.iterations <= 4 < plain.stats.iterations


def test_problem_eval_kernel_gives_the_same_objective_and_gradient():
    """``PursuerProblem(eval_kernel=True)`` (the default, from ``n = KERNEL_MIN_N``) and
    ``False``: the same ``F`` and ``∇F`` to the evaluation tolerance; the sparse LU agrees."""
    from meetingtime.linsolve.stein import EvaderKernel
    from meetingtime.problem import KERNEL_MIN_N

    A = graphs.grid(10, 10)
    assert A.shape[0] >= KERNEL_MIN_N
    P_e = mt.random_walk(A)
    pi = mt.stationary_distribution(P_e)
    on = mt.PursuerProblem(A, P_e, pi, pi)
    off = mt.PursuerProblem(A, P_e, pi, pi, eval_kernel=False)
    for seed in (0, 1):
        x = on.random_feasible(seed)
        f1, g1 = on.value_and_gradient(x)
        f0, g0 = off.value_and_gradient(x)
        assert isinstance(on._kernel_e, EvaderKernel) and off._kernel_e is None
        assert f1 == pytest.approx(f0, rel=1e-10)
        np.testing.assert_allclose(g1, g0, rtol=1e-8, atol=1e-8 * np.abs(g0).max())
        assert f1 == pytest.approx(mt.mean_meeting_time(on.to_matrix(x), P_e, pi, pi,
                                                        method="sparse"), rel=1e-9)
    for bad in ("no", 1, None):
        with pytest.raises(mt.InvalidOptionError, match="eval_kernel"):
            mt.PursuerProblem(A, P_e, pi, pi, eval_kernel=bad)


def assert_deflated_stein_operator(pre, P, Q, rng, atol: float) -> None:
    """``pre`` is ``G~ = G + (rank-one deflation)`` of ``G(X) = X - P X Q^T`` written out:
    ``G~^{-1}`` inverts it, the adjoints are adjoints, and the low-rank helpers of the
    capacitance form equal the operators they shortcut."""
    n = P.shape[0]
    X, Y, C = (rng.standard_normal((n, n)) for _ in range(3))
    assert np.linalg.matrix_rank(pre.forward(X) - (X - P @ X @ Q.T), tol=1e-9) == 1
    assert np.allclose(pre.inverse(pre.forward(X)), X, atol=atol)
    assert np.allclose(pre.forward(pre.inverse(C)), C, atol=atol)
    assert np.allclose(pre.inverse_adjoint(pre.forward_adjoint(X)), X, atol=atol)
    assert np.sum(pre.forward(X) * Y) == pytest.approx(np.sum(X * pre.forward_adjoint(Y)))
    assert np.sum(pre.inverse(C) * Y) == pytest.approx(np.sum(C * pre.inverse_adjoint(Y)))
    d, e = rng.random(n), rng.random(n)
    ref = pre.inverse(P @ np.diag(d) @ Q.T)
    assert np.allclose(pre.inverse_of_sandwich_diag(d), ref, atol=1e-12)
    assert np.allclose(pre.diag_inverse_of_sandwich_diag(d), np.diag(ref), atol=1e-12)
    refa = pre.inverse_adjoint(np.diag(e))
    assert np.allclose(pre.adjoint_inverse_of_diag(e), refa, atol=1e-12)
    assert np.allclose(pre.diag_sandwich_of_adjoint_inverse_of_diag(e),
                       np.diag(P.T @ refa @ Q), atol=1e-12)


@pytest.mark.parametrize("kinds", [("dense", "reversible"), ("reversible", "dense"),
                                   ("dense", "dense"), ("reversible", "reversible")])
def test_stein_preconditioner_in_each_spectral_form(kinds):
    """The deflated Stein operator ``G~ = G + (deflation)`` in real form (the chain with
    complex pairs on one side), complex form (both sides) and the symmetric form, against
    ``G(X) = X - P X Q^T`` written out: ``G~ - G`` has rank one (λ = μ = 1 deflated),
    ``G~^{-1}`` inverts it, the adjoints are adjoints, and the low-rank helpers equal the
    operators they shortcut."""
    from meetingtime.linsolve.stein import SteinPreconditioner, spectral_basis

    rng = np.random.default_rng(11)
    n = 9
    P, Q = (random_chain(rng, n, k) for k in kinds)
    pre = SteinPreconditioner(P, Q)
    real_form = [spectral_basis(M).swap is not None for M in (P, Q)]
    assert pre.kind == ("symmetric" if kinds == ("reversible",) * 2 else "eig")
    assert pre._real == (sum(real_form) < 2)  # real arithmetic unless both have pairs
    assert_deflated_stein_operator(pre, P, Q, rng, atol=1e-12)


def defective_chain(n: int, r: float = 0.1) -> np.ndarray:
    """An irreducible, aperiodic chain with a Jordan block: the companion matrix of
    ``(λ - 1)(λ + r)^{n-1}`` (``0 -> 1 -> ... -> n-1``, the last row spread), which has
    no eigenbasis (the eigenvalue ``-r`` has one eigenvector for multiplicity ``n - 1``)."""
    coef = np.poly([1.0] + [-r] * (n - 1)).real  # λ^n + c_1 λ^{n-1} + ... + c_n
    P = np.zeros((n, n))
    P[np.arange(n - 1), np.arange(1, n)] = 1.0
    P[n - 1] = -coef[::-1][:n]  # λ^n = Σ_j a_j λ^j, a_j = -c_{n-j}
    assert (P >= 0).all() and np.allclose(P.sum(1), 1)
    return P


@pytest.mark.parametrize("other", ["reversible", "dense"])  # a real basis, complex pairs
@pytest.mark.parametrize("block", [48, 4])
@pytest.mark.parametrize("defective_side", ["pursuer", "evader"])
def test_half_schur_stein_with_one_defective_chain(defective_side, block, other):
    """One chain without an eigenbasis (as a near-deterministic optimal pursuer), the other
    reversible or with complex eigenvalues: the ``"half-schur"`` form (Schur of one,
    eigenbasis of the other) is the deflated Stein operator — ``G~ - G`` of rank one,
    ``G~^{-1}`` its inverse, the adjoints adjoints, with the rows in one block or in
    several — and the Krylov meeting times through it (the capacitance form: any deflation
    with ``G~(1 1^T) = 1 1^T`` serves) are the dense direct solve's."""
    from meetingtime.linsolve.stein import SteinPreconditioner, spectral_basis

    rng = np.random.default_rng(5)
    n = 9
    D, R = defective_chain(n), random_chain(rng, n, other)
    assert spectral_basis(D) is None and spectral_basis(R) is not None
    assert (spectral_basis(R).swap is not None) == (other == "dense")
    P, Q = (D, R) if defective_side == "pursuer" else (R, D)
    pre = SteinPreconditioner(P, Q)
    assert pre.kind == "half-schur" and pre.n_deflated == 1
    pre._half.block = block  # one block of rows, or blocks of 4 coupled by products
    assert_deflated_stein_operator(pre, P, Q, rng, atol=1e-10)
    kr = mt.solve_meeting_times(P, Q, "krylov")
    assert kr.system.stats.notes == ["stein:half-schur, deflated 1", "capacitance"]
    C = rng.random((n, n))  # the capacitance formulas exact, not refined
    dense = mt.solve_meeting_times(P, Q, "dense")
    assert np.allclose(kr.system._cap_forward(C, None), dense.system.solve(C), rtol=1e-9,
                       atol=1e-9)
    assert np.allclose(kr.system._cap_adjoint(C, None), dense.system.solve_adjoint(C),
                       rtol=1e-9, atol=1e-9)
    assert np.allclose(kr.M, dense.M, rtol=1e-10, atol=0)
    # the pursuer's rows off by 1e-5 (an optimizer's iterate): the formulas are then an
    # approximate inverse, and refinement on the true residual finishes
    Pn = P * (1 + 1e-5 * rng.standard_normal((n, n)) * (P > 0))
    kr = mt.solve_meeting_times(Pn, Q, "krylov", stochastic=False)
    assert kr.system.stats.notes[0].startswith("stein:half-schur")
    ref = mt.solve_meeting_times(Pn, Q, "dense", stochastic=False).M
    assert np.allclose(kr.M, ref, rtol=1e-10, atol=0)


@pytest.mark.parametrize("sizes", [(4, 4), (3, 3, 3), (1, 6)])
def test_capacitance_form_with_several_recurrent_pursuer_classes(sizes):
    """A pursuer with k closed classes (a node that only stays put is one) and transient
    nodes against an irreducible evader: k unit eigenvalue products, all deflated.  The
    k-class capacitance form (bordered by the pursuer's k right and left unit
    eigenvectors) gives the dense direct solve's meeting times and adjoint solutions, where
    the old route (GMRES on the full n^2 system) took 3,700 iterations at n = 400."""
    rng = np.random.default_rng(sum(sizes))
    n = sum(sizes) + 3
    P = np.zeros((n, n))
    start = 0
    for size in sizes:
        blk = slice(start, start + size)
        P[blk, blk] = 0.05 + rng.random((size, size))
        start += size
    P[start:] = 0.05 + rng.random((n - start, n))  # transient rows lead anywhere
    P /= P.sum(1, keepdims=True)
    Q = random_chain(rng, n, "dense")
    kr = mt.solve_meeting_times(P, Q, "krylov")
    assert f"capacitance, {len(sizes)} classes" in kr.system.stats.notes
    dense = mt.solve_meeting_times(P, Q, "dense")
    assert np.allclose(kr.M, dense.M, rtol=1e-10, atol=0)
    C = rng.random((n, n))
    assert np.allclose(kr.system.solve(C), dense.system.solve(C), rtol=1e-9, atol=1e-9)
    assert np.allclose(kr.system.solve_adjoint(C), dense.system.solve_adjoint(C),
                       rtol=1e-9, atol=1e-9)
    # the formulas are exact, not an approximate inverse that refinement finishes
    assert np.allclose(kr.system._capk_forward(C, None), dense.system.solve(C),
                       rtol=1e-9, atol=1e-9)
    assert np.allclose(kr.system._capk_adjoint(C, None), dense.system.solve_adjoint(C),
                       rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("restart,precond,warm", [(60, False, False), (60, True, True),
                                                  (7, False, True), (7, True, False)])
def test_dense_gmres_solves_what_numpy_solves(restart, precond, warm):
    """The small GMRES of the capacitance path against a direct solve: unpreconditioned,
    right-preconditioned by an LU of a nearby matrix (as with the last Hessian's
    capacitance matrix), warm-started, and restarted every 7 iterations."""
    import scipy.linalg as sla

    from meetingtime.linsolve.krylov import dense_gmres

    rng = np.random.default_rng(restart + 2 * precond + warm)
    n = 60
    A = np.eye(n) + 0.4 * rng.standard_normal((n, n)) / np.sqrt(n)
    b = rng.standard_normal(n)
    lu = sla.lu_factor(A + 0.05 * rng.standard_normal((n, n)) / np.sqrt(n))
    x, its = dense_gmres(lambda v: A @ v, b, 0.1 * rng.standard_normal(n) if warm else None,
                         (lambda v: sla.lu_solve(lu, v)) if precond else None,
                         rtol=1e-13, restart=restart, cycles=50)
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)
    assert np.allclose(x, np.linalg.solve(A, b), atol=1e-11)
    assert 0 < its < (12 if precond else 200)


def test_krylov_falls_back_to_preconditioned_gmres_when_refinement_stalls():
    """Rows off by 1e-4 with one refinement step allowed: refinement alone stops above
    ``rtol``, GMRES on the full system preconditioned by the capacitance formulas
    finishes, to the sparse LU's answer."""
    rng = np.random.default_rng(8)
    n = 14
    P_p = random_chain(rng, n, "dense")
    P_e = random_chain(rng, n, "reversible")
    P_p = P_p * (1 + 1e-4 * rng.uniform(-1, 1, size=(n, 1)))
    ref = mt.solve_meeting_times(P_p, P_e, "sparse", stochastic=False).M
    system = mt.meeting_system(P_p, P_e, "krylov", stochastic=False)
    system._refine_steps = 1
    C = np.ones((n, n))
    one_step = system._cap_forward(C, None)
    assert np.linalg.norm(system.apply(one_step) - C) > 1e3 * system.rtol * np.linalg.norm(C)
    calls = []
    gmres = system._gmres
    system._gmres = lambda *a: calls.append(1) or gmres(*a)
    assert np.allclose(system.solve(C), ref, rtol=1e-10, atol=0)
    assert calls  # the fallback ran


def test_gmres_spends_a_second_budget_before_giving_up():
    """GMRES that stops short of ``rtol`` continues once from where it stopped (at n = 400
    it had stopped at 6.7e-11 and the SQP run was lost): 2 cycles of 20 need 68 iterations
    here, so one budget fails and two agree with a single larger budget; a problem that two
    budgets do not solve still raises."""
    from meetingtime.linsolve.krylov import KrylovSystem

    A = graphs.grid(4, 4)
    P_e = mt.random_walk(A)
    pi = mt.stationary_distribution(P_e)
    prob = mt.PursuerProblem(A, P_e, pi, pi)
    P = prob.to_matrix(prob.random_feasible(0))
    finite, C = np.ones((16, 16), bool), np.ones((16, 16))

    def system(cycles):
        return KrylovSystem(P, P_e, finite, maxiter=cycles, restart=20, preconditioner="none")

    reference = system(8).solve(C)
    s = system(2)
    np.testing.assert_allclose(s.solve(C), reference, rtol=1e-10)
    assert 40 < s.stats.iterations <= 80
    with pytest.raises(mt.SolverError, match="GMRES stopped after 40 iterations"):
        system(1).solve(C)


@pytest.mark.parametrize("adjoint", [False, True])
def test_refinement_corrections_are_solved_to_the_accuracy_they_need(adjoint):
    """A first capacitance solve that stops at 1e-6 (as rounding stops it at a few 1e-12
    of ``||C||`` for adjoint solves at n = 400): refinement asks each correction for
    relative accuracy ``0.1 rtol / res`` only, yet ends within ``rtol`` on the true
    residual, at the dense answer, in fewer GMRES steps than full-accuracy corrections."""
    from meetingtime.linsolve.krylov import KrylovSystem

    A = graphs.grid(5, 5)
    P_e = mt.random_walk(A)
    pi = mt.stationary_distribution(P_e)
    prob = mt.PursuerProblem(A, P_e, pi, pi)
    P = prob.to_matrix(prob.random_feasible(3))
    finite, C = np.ones((25, 25), bool), np.random.default_rng(1).random((25, 25))
    ref = (mt.meeting_system(P, P_e, "dense").solve_adjoint(C) if adjoint
           else mt.meeting_system(P, P_e, "dense").solve(C))

    def run(loose: bool):
        s = KrylovSystem(P, P_e, finite)
        name = "_cap_adjoint" if adjoint else "_cap_forward"
        inner, asked = getattr(s, name), []

        def first_inexact(C, x0, rtol=None):
            asked.append(rtol)
            if rtol is None:
                rtol = 1e-6 if len(asked) == 1 else None
            elif not loose:
                rtol = None  # every correction to full accuracy (the old behaviour)
            return inner(C, x0, rtol=rtol)

        setattr(s, name, first_inexact)
        X = s.solve_adjoint(C) if adjoint else s.solve(C)
        op = s.apply_adjoint if adjoint else s.apply
        assert np.linalg.norm(op(X) - C) <= s.rtol * np.linalg.norm(C)
        np.testing.assert_allclose(X, ref, rtol=1e-10)
        return s.stats.iterations, asked

    its_loose, asked = run(True)
    its_full, _ = run(False)
    assert asked[0] is None and len(asked) >= 2
    assert all(r > 1e-12 for r in asked[1:])  # looser than the first solve's 1e-13
    assert its_loose < its_full


def test_problem_gradients_with_the_adjoint_warm_start_equal_cold_ones():
    """PursuerProblem warm-starts each adjoint solve from the last adjoint: the gradient
    along a path of chains equals a fresh problem's at every point."""
    A = graphs.grid(5, 5)
    P_e = mt.random_walk(A)
    pi = mt.stationary_distribution(P_e)
    warm = mt.PursuerProblem(A, P_e, pi, pi, method="krylov")
    x0, x1 = warm.random_feasible(0), warm.random_feasible(1)
    for t in (0.0, 0.01, 0.2, 0.21, 1.0):
        x = (1 - t) * x0 + t * x1
        f, g = warm.value_and_gradient(x)
        cold = mt.PursuerProblem(A, P_e, pi, pi, method="krylov")
        f_c, g_c = cold.value_and_gradient(x)
        assert f == pytest.approx(f_c, rel=1e-12)
        np.testing.assert_allclose(g, g_c, rtol=1e-9, atol=1e-12 * np.abs(g_c).max())
        assert warm._lam0 is not None or t == 0.0


def test_problem_eval_rtol_reaches_the_krylov_system_and_is_validated():
    """``PursuerProblem(eval_rtol=...)``: the optimizer's iterative evaluations solve to that
    relative residual (the system's ``rtol``), agree with a 1e-13 evaluation to about that
    accuracy, and a tolerance outside (0, 1) is refused."""
    A = graphs.grid(5, 5)
    P_e = mt.random_walk(A)
    pi = mt.stationary_distribution(P_e)
    tight = mt.PursuerProblem(A, P_e, pi, pi, method="krylov", eval_rtol=1e-13)
    loose = mt.PursuerProblem(A, P_e, pi, pi, method="krylov", eval_rtol=1e-6)
    x = tight.random_feasible(2)
    f_t, g_t = tight.value_and_gradient(x)
    f_l, g_l = loose.value_and_gradient(x)
    assert tight._cache[1].system.rtol == 1e-13 and loose._cache[1].system.rtol == 1e-6
    assert f_l == pytest.approx(f_t, rel=1e-5)
    assert f_l != f_t  # 1e-6 is not 1e-13: the option takes effect
    np.testing.assert_allclose(g_l, g_t, rtol=1e-4, atol=1e-6 * np.abs(g_t).max())
    assert mt.PursuerProblem(A, P_e, pi, pi).eval_rtol == 1e-10
    for bad in (0.0, 1.0, -1e-3, "1e-10", None, True, float("nan")):
        with pytest.raises(mt.InvalidOptionError, match="eval_rtol"):
            mt.PursuerProblem(A, P_e, pi, pi, eval_rtol=bad)
