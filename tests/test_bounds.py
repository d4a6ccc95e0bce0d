"""Lower bounds (relaxations.bounds): valid against every feasible pursuer tried, SCIP's
certificate against brute force on n = 3, instances with infinite meeting times."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from meetingtime.relaxations import available_bound_methods, lower_bound, make_evader
from meetingtime.relaxations.bounds._common import hunter_bound, union_value
from meetingtime.relaxations.bounds.hunter import q_coefficients
from meetingtime.solvers import design_pursuer

import meetingtime as mt
from meetingtime import PursuerProblem, graphs


def _problem(graph, evader, uniform=False):
    ev = make_evader(evader, graph)
    n = graph.shape[0]
    pi_p = np.full(n, 1.0 / n) if uniform else ev.pi
    return PursuerProblem(graph, ev.P, ev.pi, pi_p)


INSTANCES = [
    ("ring4-rw", lambda: _problem(graphs.ring(4), "rw")),
    ("ring4-tour", lambda: _problem(graphs.ring(4), "tour")),  # some pursuers: F = inf
    ("complete4-rw", lambda: _problem(graphs.complete(4), "rw")),
    ("grid2x3-entropy", lambda: _problem(graphs.grid(2, 3), "entropy")),
    ("grid2x3-rw", lambda: _problem(graphs.grid(2, 3), "rw")),
]


def _objectives(prob, k=30):
    vals = []
    for s in range(k):
        ver = prob.verify(prob.to_matrix(prob.random_feasible(s, spread=6.0)))
        assert ver.feasible
        vals.append(ver.objective)
    sqp = design_pursuer(prob, method="sqp", qp_solver="daqp", starts=3)
    vals.append(sqp.objective)
    return np.array(vals), sqp.P


@pytest.mark.parametrize("name,make", INSTANCES, ids=[i[0] for i in INSTANCES])
def test_every_bound_is_below_every_feasible_pursuer(name, make):
    prob = make()
    vals, P_sqp = _objectives(prob)
    finite = vals[np.isfinite(vals)]
    lowest = finite.min()
    # (OBBT's 60 s default is cut to 15 s, two rounds on the 2 x 3 grid: every truncation
    # of the tightening is a valid bound, which is what is tested)
    limits = {"scip": 5, "rlt-obbt": 15}
    got = {}
    for method in available_bound_methods():
        kw = {"time_limit": limits[method]} if method in limits else {}
        r = got[method] = lower_bound(prob, method, incumbent=P_sqp, **kw)
        assert r.lower_bound <= lowest * (1 + 1e-6), (method, r.lower_bound, lowest)
        assert r.upper_bound <= lowest * (1 + 1e-9)  # the incumbent is re-verified
        assert np.isfinite(r.lower_bound) and r.lower_bound >= 1.0, (method, r)
    if "rlt-obbt" in got and "rlt" in got:  # tightening never loosens the RLT bound
        assert got["rlt-obbt"].lower_bound >= got["rlt"].lower_bound * (1 - 1e-6)


def test_tour_evader_has_infinite_pursuers_and_bounds_survive():
    prob = INSTANCES[1][1]()
    T = prob.P_e  # same tour as the evader: agents started apart never meet
    assert np.isinf(prob.verify(T).objective)
    r = lower_bound(prob, "hunter", incumbent=None)  # cheap incumbent: stationary etc.
    assert np.isfinite(r.upper_bound) and r.lower_bound <= r.upper_bound


def test_hunter_inequality_on_capture_curves():
    """P(T <= t) <= t s - (t - 1) q(P) for every pursuer, checked on the exact capture
    distribution; q(P) recomputed from the chain."""
    prob = _problem(graphs.grid(2, 3), "rw")
    s = float(prob.pi_p @ prob.pi_e)
    c = q_coefficients(prob)
    for seed in range(10):
        x = prob.random_feasible(seed)
        P = prob.to_matrix(x)
        q = float(c @ x)
        w = prob.pi_p * prob.pi_e
        assert q == pytest.approx(float(np.sum(w[:, None] * P * prob.P_e)))
        cdf = mt.capture_probability(P, prob.P_e, horizon=40,
                                     start=np.outer(prob.pi_p, prob.pi_e))
        t = np.arange(1, 41)
        assert np.all(cdf <= t * s - (t - 1) * q + 1e-12)
        assert prob.verify(P).objective >= hunter_bound(s, q) - 1e-9


def test_closed_forms():
    for n in (3, 5, 8):
        assert union_value(1.0 / n) == pytest.approx((n + 1) / 2)
        assert hunter_bound(1.0 / n, 0.0) == pytest.approx((n + 1) / 2)
    assert hunter_bound(0.2, 0.05) > hunter_bound(0.2, 0.0)


def test_rlt_proves_the_complete_graph_lemma_and_union_certifies_fast():
    prob = _problem(graphs.complete(5), "rw")
    r = lower_bound(prob, "rlt")
    assert r.lower_bound == pytest.approx(5.0, rel=1e-6) and r.certified
    fast = _problem(graphs.ring(5), "fast")
    r = lower_bound(fast, "union")  # the stationary pursuer attains (n+1)/2
    assert r.certified and r.lower_bound == pytest.approx(3.0)


@pytest.mark.skipif("scip" not in available_bound_methods(), reason="pyscipopt missing")
def test_scip_certificate_matches_brute_force_on_three_nodes():
    """Uniform pi_p on 3 nodes: the feasible pursuers are the doubly stochastic matrices,
    convex combinations of the 6 permutation matrices; a grid of step 1/8 on the weights
    (1,287 chains) is enumerated. SCIP's certified optimum must be below every grid value
    and within the grid's resolution of the best one."""
    rng = np.random.default_rng(3)
    A = graphs.complete(3)
    W = rng.random((3, 3)) + 0.2
    P_e = W / W.sum(1, keepdims=True)
    pi_e = mt.stationary_distribution(P_e)
    prob = PursuerProblem(A, P_e, pi_e, np.full(3, 1 / 3))
    perms = [np.eye(3)[list(p)] for p in itertools.permutations(range(3))]
    N, best = 8, np.inf
    for c in itertools.product(range(N + 1), repeat=5):
        if sum(c) > N:
            continue
        lam = np.array([*c, N - sum(c)]) / N
        P = sum(l * Q for l, Q in zip(lam, perms, strict=True))
        f = prob.verify(P).objective
        best = min(best, f)
    r = lower_bound(prob, "scip", time_limit=120)
    assert r.certified, r
    assert r.lower_bound <= best * (1 + 1e-6)
    assert r.upper_bound <= best * (1 + 1e-6)
    # the grid's best is near the certified optimum (resolution 1/8 of a 4-dim polytope)
    assert best <= r.upper_bound * 1.05


# --- every relaxation contains every pursuer: its constraints hold at the lifted point ----
def _lifted(prob, P):
    """A feasible pursuer's point in the relaxations' variables: edges ``x``, ``vec(M)``
    (column-major) and the products they stand for."""
    x = prob.from_matrix(P)
    M = mt.meeting_times(P, prob.P_e)
    Moff = M - np.diag(np.diag(M))
    Y = Moff @ prob.P_e.T
    return {"x": x, "M": M, "Mv": M.ravel(order="F"), "Wx": x[:, None] * Y[prob.cols]}


def _violations(constraints) -> float:
    return max(float(np.max(np.atleast_1d(c.violation()))) for c in constraints)


LIFT_INSTANCES = [INSTANCES[0], INSTANCES[2], INSTANCES[4],  # and pi_p != pi_e:
                  ("grid2x3-rw-uniform", lambda: _problem(graphs.grid(2, 3), "rw", True))]


@pytest.mark.parametrize("name,make", LIFT_INSTANCES, ids=[i[0] for i in LIFT_INSTANCES])
def test_every_relaxation_holds_at_every_feasible_pursuer(name, make):
    """A relaxation is valid when every feasible pursuer with ``F <= F_ub``, lifted to its
    variables (the products set to the products), satisfies each of its constraints:
    McCormick's envelopes and stationarity products, RLT's products and bound factors,
    Shor's rank-one moment matrix, the Hunter cuts. Checked at random pursuers and the
    SQP optimum, without the symmetry cuts (valid only in their orbit region)."""
    from meetingtime.relaxations.bounds import mccormick, shor
    from meetingtime.relaxations.bounds.rlt import RLT

    prob = make()
    chains = [prob.to_matrix(prob.random_feasible(s, spread=3.0)) for s in range(4)]
    chains.append(design_pursuer(prob, method="sqp", qp_solver="daqp", starts=1).P)
    F = [prob.verify(P).objective for P in chains]
    F_ub = max(F)
    mc = mccormick.build(prob, F_ub, symmetry=False)
    sh = shor.build(prob, F_ub, symmetry=False)
    rl = RLT(prob, F_ub, symmetry=False)
    Z_rlt = next(v for v in rl.problem.variables() if v.shape == (prob.m, prob.n ** 2))
    for P, f in zip(chains, F, strict=True):
        pt = _lifted(prob, P)
        scale = 1e-8 * (1 + np.abs(pt["M"]).max()) ** 2
        mc["x"].value, mc["M"].value = pt["x"], pt["M"]
        Wx = next(v for v in mc["constraints"][5].variables() if v.shape == (prob.m, prob.n))
        Wx.value = pt["Wx"]
        assert float(mc["F"].value) == pytest.approx(f, rel=1e-9)
        assert _violations(mc["constraints"]) <= scale, "mccormick"
        v = np.concatenate([[1.0], pt["x"], pt["Mv"]])
        sh["X"].value = np.outer(v, v)
        assert float(sh["F"].value) == pytest.approx(f, rel=1e-9)
        assert _violations(sh["constraints"]) <= scale, "shor"
        rl.x.value, rl.Mv.value = pt["x"], pt["Mv"]
        Z_rlt.value = np.outer(pt["x"], pt["Mv"])
        assert float(rl.F.value) == pytest.approx(f, rel=1e-9)
        assert _violations(rl.problem.constraints) <= scale, "rlt"


# --- every result explains itself ----------------------------------------------------------
DETAILS = {"union": {"s"}, "hunter": {"s", "q_min"}, "mccormick": {"solver", "variables", "orbit"},
           "rlt": {"products", "orbit", "solver"}, "shor": {"solver", "dimension", "orbit"},
           "rlt-obbt": {"products", "orbit", "solver", "obbt_rounds", "obbt_history"}}


@pytest.mark.parametrize("method", sorted(DETAILS))
def test_each_bound_method_says_what_it_compared_with_and_how(method):
    """The method's name, the incumbent it was given and that chain's verified objective,
    the solver's status, a positive time and the method's own details (its solver, its
    size, the symmetry orbit used, the LP's ``s`` and ``q_min``)."""
    from meetingtime.relaxations.bounds import BOUND_METHODS

    prob = INSTANCES[0][1]()  # ring4-rw
    P0 = prob.P_e.copy()  # the random walk: feasible for pi_p = pi_e
    F0 = prob.verify(P0).objective
    kw = {"time_limit": 10} if method == "rlt-obbt" else {}
    r = BOUND_METHODS[method].bound(prob, P0=P0, F0=F0, **kw)
    assert r.method == method and r.P is P0 and r.upper_bound == F0
    assert r.status == "optimal" or r.status.startswith("optimal"), r.status
    assert r.seconds > 0 and 1.0 <= r.lower_bound <= F0
    assert set(r.details) == DETAILS[method], r.details
    if "orbit" in DETAILS[method]:
        assert r.details["orbit"] > 0  # the ring's rotations and reflections
    if method == "shor":
        assert r.details["dimension"] == 1 + prob.m + prob.n ** 2
    if method in ("rlt", "rlt-obbt"):
        assert r.details["products"] == prob.m * prob.n ** 2
    if method == "hunter":
        assert r.details["s"] == pytest.approx(float(prob.pi_p @ prob.pi_e))
        assert r.details["q_min"] >= 0
    s = r.summary()
    assert s["method"] == method and s["lower_bound"] == r.lower_bound


@pytest.mark.parametrize("method", ["mccormick", "rlt", "shor", "scip"])
def test_a_relaxation_without_a_finite_incumbent_bounds_nothing(method):
    """No finite incumbent, no bounds on ``M``: the result says so and keeps the chain."""
    from meetingtime.relaxations.bounds import BOUND_METHODS

    if method not in available_bound_methods():
        pytest.skip(f"{method} is not installed")
    prob = INSTANCES[1][1]()  # ring4-tour
    T = prob.P_e.copy()  # the evader's own tour: agents apart never meet
    r = BOUND_METHODS[method].bound(prob, P0=T, F0=np.inf)
    assert (r.method, r.lower_bound, r.upper_bound, r.status) == (
        method, -np.inf, np.inf, "no finite incumbent")
    assert r.P is T


def test_shor_proves_the_complete_graph_lemma():
    """On the complete graph against a random-walk evader the random walk is optimal
    (F = n, the paper's lemma), and the Shor relaxation is tight there (to its solver's
    accuracy), as RLT is."""
    prob = INSTANCES[2][1]()  # complete4-rw
    r = lower_bound(prob, "shor")
    assert r.upper_bound == pytest.approx(4.0, rel=1e-12)
    assert r.lower_bound == pytest.approx(4.0, rel=1e-5) and r.lower_bound <= 4.0


@pytest.mark.parametrize("method", ["mccormick", "rlt", "shor"])
def test_a_relaxations_solver_and_time_limit_reach_the_solver(method):
    """The ``solver`` option is the solver used (and reported); a time limit too short to
    finish stops HiGHS (the LPs) or Clarabel (the SDP) with no bound claimed (``-inf``,
    the solver's own status); the two LP solvers give the same bound."""
    prob = INSTANCES[4][1]()  # grid2x3-rw
    solvers = ["CLARABEL"] if method == "shor" else ["HIGHS", "CLARABEL"]
    got = [lower_bound(prob, method, solver=s) for s in solvers]
    for r, s in zip(got, solvers, strict=True):
        assert r.details["solver"] == s and r.summary()["solver"] == s
    assert got[-1].lower_bound == pytest.approx(got[0].lower_bound, rel=1e-6)
    stopped = lower_bound(prob, method, solver=solvers[0], time_limit=1e-4)
    assert stopped.lower_bound == -np.inf and "limit" in stopped.status, stopped.status


@pytest.mark.skipif("scip" not in available_bound_methods(), reason="pyscipopt missing")
@pytest.mark.parametrize("formulation", ["rlt", "plain"])
@pytest.mark.parametrize("instance", [1, 4], ids=["ring4-tour", "grid2x3-rw"])
def test_scips_model_holds_at_every_feasible_pursuer(formulation, instance):
    """SCIP's bilinear model (either formulation, with the Kac rows and Hunter cuts),
    given a feasible pursuer's lifted point as a solution, accepts it: the global solve
    searches a set that contains every pursuer with ``F <= cutoff`` (the tour evader's
    moves have probability 1). The RLT formulation has the product variables, the plain
    one has none."""
    from meetingtime.relaxations.bounds import scip
    from meetingtime.relaxations.bounds._bilinear import Bilinear

    prob = INSTANCES[instance][1]()
    chains = [prob.to_matrix(prob.random_feasible(s, spread=3.0)) for s in range(3)]
    cutoff = max(prob.verify(P).objective for P in chains) * (1 + 1e-6)
    assert np.isfinite(cutoff)
    B = Bilinear.of(prob, cutoff)
    mdl, v = scip._model(B, formulation, verbose=False)
    assert (v["Z"] is not None) == (formulation == "rlt")
    orbit = scip._cuts(mdl, v, B, prob, cutoff, rlt=True, hunter=True, symmetry=False)
    assert orbit == (-1, [])
    n, m = prob.n, prob.m
    for P in chains:
        pt = _lifted(prob, P)
        Y = (pt["M"] - np.diag(np.diag(pt["M"]))) @ prob.P_e.T
        sol = mdl.createSol()
        for e in range(m):
            mdl.setSolVal(sol, v["x"][e], float(pt["x"][e]))
        for i in range(n):
            for j in range(n):
                mdl.setSolVal(sol, v["M"][i][j], float(pt["M"][i, j]))
                mdl.setSolVal(sol, v["Y"][i][j], float(Y[i, j]))
        mdl.setSolVal(sol, v["F"], float(np.sum(B.W * pt["M"])))
        if v["Z"] is not None:
            for e in range(m):
                for k in range(n * n):
                    mdl.setSolVal(sol, v["Z"][e][k], float(pt["x"][e] * pt["Mv"][k]))
        assert mdl.checkSol(sol, printreason=False, original=True)


def test_the_incumbent_is_moved_into_the_symmetry_broken_region_unchanged_in_value():
    """SCIP's symmetry cuts keep ``x_e0 >= x_e`` on an orbit; the incumbent is mapped by a
    graph automorphism into that region: a relabelled chain (the same entries), feasible,
    of the same objective, inside the region."""
    from meetingtime.relaxations.bounds._bilinear import symmetry_orbit
    from meetingtime.relaxations.bounds.scip import _into_orbit_region

    prob = _problem(graphs.ring(5), "rw")
    e0, orbit = symmetry_orbit(prob)
    assert e0 >= 0 and orbit
    moved = 0
    for seed in range(6):
        P = prob.to_matrix(prob.random_feasible(seed, spread=3.0))
        Q = _into_orbit_region(prob, P, e0, orbit)
        x = prob.from_matrix(Q)
        assert all(x[e0] >= x[e] - 1e-12 for e in orbit)
        assert sorted(Q.ravel()) == sorted(P.ravel())
        assert prob.verify(Q).feasible
        assert prob.verify(Q).objective == pytest.approx(prob.verify(P).objective, rel=1e-10)
        moved += not np.array_equal(Q, P)
    assert moved > 0


@pytest.mark.parametrize("method", ["mccormick", "rlt", "shor"])
def test_a_relaxation_that_no_pursuer_below_the_cutoff_satisfies_returns_the_cutoff(method):
    """With ``F <= F_ub`` below the relaxation's own minimum the model is infeasible: no
    pursuer beats ``F_ub``, which is then the bound (ring4-rw: the relaxations' minima are
    3.08 and 3.5, above the cutoff 2.9, itself above the union bound 2.5)."""
    from meetingtime.relaxations.bounds import BOUND_METHODS

    prob = INSTANCES[0][1]()
    P0 = prob.P_e.copy()
    r = BOUND_METHODS[method].bound(prob, P0=P0, F0=2.9)
    assert r.lower_bound == 2.9 and r.status == "infeasible: nothing beats the incumbent"
    assert r.upper_bound == 2.9 and r.P is P0


def test_bound_tightening_keeps_every_pursuers_meeting_times_and_never_loosens():
    """OBBT's bounds on ``M`` hold at every feasible pursuer with ``F <= F_ub`` (random
    ones and the SQP optimum), tighter than the a-priori ones, and the bound on ``F`` it
    records does not fall from round to round."""
    from meetingtime.relaxations.bounds.rlt import RLT, obbt

    prob = INSTANCES[0][1]()  # ring4-rw
    chains = [prob.to_matrix(prob.random_feasible(s, spread=3.0)) for s in range(4)]
    chains.append(design_pursuer(prob, method="sqp", qp_solver="daqp", starts=1).P)
    F_ub = max(prob.verify(P).objective for P in chains) * (1 + 1e-9)
    lp = RLT(prob, F_ub, symmetry=False)
    lo0, hi0 = lp.lo.copy(), lp.hi.copy()
    ob = obbt(lp, rounds=2, time_budget=60.0)
    assert not ob["infeasible"]
    assert (ob["lo"] >= lo0).all() and (ob["hi"] <= hi0).all()
    assert (ob["hi"] < hi0).any() and (ob["lo"] > lo0).any()
    assert np.all(np.diff(ob["history"]) >= -1e-9 * abs(ob["history"][-1]))
    for P in chains:
        Mv = mt.meeting_times(P, prob.P_e).ravel(order="F")
        assert (ob["lo"] <= Mv).all() and (Mv <= ob["hi"]).all()


def test_the_bound_registry_refuses_what_it_cannot_do_by_name(monkeypatch):
    """An unknown method, a method whose package is missing, and an option the method
    does not take are refused, each naming what is wrong and what would do."""
    from meetingtime.relaxations import bounds

    prob = INSTANCES[0][1]()
    with pytest.raises(mt.UnknownMethodError, match=r"'nope'; available: \['union'"):
        lower_bound(prob, "nope")
    with pytest.raises(mt.InvalidOptionError,
                       match=r"'mccormick' has no option hunter, tol; its options: solver, "
                             r"symmetry"):
        lower_bound(prob, "mccormick", tol=1e-3, hunter=False)
    with pytest.raises(mt.InvalidOptionError, match="'union' has no option solver; its "
                                                    "options: none"):
        lower_bound(prob, "union", solver="HIGHS")
    monkeypatch.setattr(bounds.shor, "available", lambda: False)
    assert "shor" not in bounds.available_bound_methods()
    assert "union" in bounds.available_bound_methods()
    with pytest.raises(mt.UnknownMethodError, match="bound method 'shor' needs cvxpy"):
        lower_bound(prob, "shor")


def test_lower_bound_compares_with_the_best_cheap_pursuer_when_given_none():
    from meetingtime.relaxations.bounds._common import incumbent_chain

    prob = INSTANCES[0][1]()
    P0, F0 = incumbent_chain(prob)
    r = lower_bound(prob, "hunter")
    assert r.upper_bound == pytest.approx(F0, rel=1e-12) and np.array_equal(r.P, P0)
    assert r.gap == pytest.approx((F0 - r.lower_bound) / F0)


def test_a_failed_hunter_lp_bounds_nothing_and_says_why(monkeypatch):
    from types import SimpleNamespace

    from meetingtime.relaxations.bounds import hunter

    prob = INSTANCES[0][1]()
    P0 = prob.P_e.copy()
    monkeypatch.setattr(hunter, "linprog", lambda *a, **k: SimpleNamespace(
        status=2, message="The problem is infeasible.", fun=None))
    r = hunter.bound(prob, P0=P0, F0=4.0)
    assert (r.method, r.lower_bound, r.upper_bound) == ("hunter", -np.inf, 4.0)
    assert r.status == "lp failed: The problem is infeasible." and r.P is P0
    assert r.seconds > 0


def test_hunters_bound_uses_the_least_consecutive_meeting_probability():
    """``q_min = min_P q(P)`` over the polytope (an LP solved here independently, on the
    dense constraints), rounded down by 1e-12 only; on the 4-ring the evader cannot be
    avoided once met (``q_min > 0``), so Hunter's bound beats the union bound."""
    from meetingtime.relaxations.bounds._common import hunter_bound, union_value
    from scipy.optimize import linprog

    prob = INSTANCES[0][1]()
    A, b = prob.constraints()
    lp = linprog(q_coefficients(prob), A_eq=A.toarray(), b_eq=b, bounds=(0, None))
    r = lower_bound(prob, "hunter")
    assert r.details["q_min"] == pytest.approx(lp.fun, abs=2e-12) and lp.fun > 0.01
    s = float(prob.pi_p @ prob.pi_e)
    assert r.lower_bound == pytest.approx(hunter_bound(s, lp.fun), rel=1e-9)
    assert r.lower_bound > union_value(s) + 0.5


@pytest.mark.parametrize("method", ["mccormick", "rlt", "shor"])
def test_a_relaxation_without_symmetry_cuts_uses_no_orbit_and_bounds_no_higher(method):
    prob = INSTANCES[0][1]()
    cut, plain = (lower_bound(prob, method, symmetry=s) for s in (True, False))
    assert cut.details["orbit"] > 0 and plain.details["orbit"] == 0
    assert plain.lower_bound <= cut.lower_bound * (1 + 1e-6)


def test_every_bound_method_without_an_optional_package_is_available():
    names = set(available_bound_methods())
    assert {"union", "hunter", "mccormick", "rlt", "rlt-obbt", "shor"} <= names


@pytest.mark.skipif("scip" not in available_bound_methods(), reason="pyscipopt missing")
@pytest.mark.parametrize("formulation", ["rlt", "plain"])
def test_scip_accepts_the_incumbent_as_its_starting_solution(formulation):
    """The incumbent, lifted (x, M, Y, the products, F), is given to SCIP as a solution
    that is feasible for its model, with the incumbent's objective."""
    from meetingtime.relaxations.bounds import scip
    from meetingtime.relaxations.bounds._bilinear import Bilinear

    prob = INSTANCES[4][1]()
    P = prob.to_matrix(prob.random_feasible(1, spread=3.0))
    F = prob.verify(P).objective
    B = Bilinear.of(prob, F * (1 + 1e-6))
    mdl, v = scip._model(B, formulation, verbose=False)
    scip._cuts(mdl, v, B, prob, F * (1 + 1e-6), rlt=True, hunter=True, symmetry=False)
    scip._start(mdl, v, B, P)
    sols = mdl.getSols()
    assert len(sols) == 1 and mdl.checkSol(sols[0], printreason=False, original=True)
    assert mdl.getSolObjVal(sols[0]) == pytest.approx(F, rel=1e-9)


@pytest.mark.skipif("scip" not in available_bound_methods(), reason="pyscipopt missing")
def test_scip_returns_its_own_better_chain_verified_and_says_how_it_searched():
    """Started from a poor incumbent on the 4-ring, SCIP finds a better chain within 5 s:
    its chain (renormalised from its solution) is feasible, its verified objective is the
    upper bound and beats the incumbent, and the details say what the search did."""
    from meetingtime.relaxations.bounds import scip

    prob = INSTANCES[0][1]()  # ring4-rw
    P0 = prob.to_matrix(prob.random_feasible(0, spread=3.0))
    F0 = prob.verify(P0).objective
    r = lower_bound(prob, "scip", incumbent=P0, time_limit=5)
    assert r.method == "scip" and r.status in ("optimal", "timelimit"), r
    v = prob.verify(r.P)
    assert v.feasible and r.upper_bound == pytest.approx(v.objective, rel=1e-12)
    assert r.upper_bound < F0 * (1 - 1e-3) and r.lower_bound <= r.upper_bound
    assert {"nodes", "scip_primal", "scip_gap", "orbit", "obbt_lb", "obbt_rounds",
            "obbt_seconds"} <= set(r.details) and r.seconds > 0
    assert r.details["scip_primal"] == pytest.approx(r.upper_bound, rel=1e-4)
    # an incumbent below the optimum: bound tightening proves that nothing beats it
    low = scip.bound(prob, P0=P0, F0=2.9, time_limit=5)
    assert (low.method, low.lower_bound, low.upper_bound) == ("scip", 2.9, 2.9)
    assert low.status == "optimal (bound tightening: nothing beats the incumbent)"
    assert low.P is P0 and low.seconds > 0 and low.details["obbt_history"][-1] == np.inf


def test_shor_refuses_a_moment_matrix_above_its_dimension_limit_and_takes_one_at_it():
    from meetingtime.relaxations.bounds import shor

    prob = INSTANCES[0][1]()
    N = 1 + prob.m + prob.n ** 2
    P0 = prob.P_e.copy()
    F0 = prob.verify(P0).objective
    with pytest.raises(mt.MemoryBudgetError, match=f"dimension {N} > max_dim = {N - 1}"):
        shor.bound(prob, P0=P0, F0=F0, max_dim=N - 1)
    assert shor.bound(prob, P0=P0, F0=F0, max_dim=N).details["dimension"] == N


def test_rlt_refuses_more_products_than_its_limit_and_takes_as_many():
    from meetingtime.relaxations.bounds import rlt

    prob = INSTANCES[0][1]()
    K = prob.m * prob.n ** 2
    P0 = prob.P_e.copy()
    F0 = prob.verify(P0).objective
    with pytest.raises(mt.MemoryBudgetError, match=f"m n\\^2 = {K:,} product variables "
                                                   f"\\(> max_products = {K - 1:,}\\)"):
        rlt.bound(prob, P0=P0, F0=F0, max_products=K - 1)
    assert rlt.bound(prob, P0=P0, F0=F0, max_products=K).details["products"] == K


def test_rlt_obbt_runs_the_rounds_it_is_given():
    """``obbt_rounds`` reaches the tightening (one round here, where the default would run
    until the bound stops moving), and the bound never falls below plain RLT's."""
    prob = INSTANCES[4][1]()  # grid2x3-rw
    plain = lower_bound(prob, "rlt")
    one = lower_bound(prob, "rlt-obbt", obbt_rounds=1, time_limit=60)
    assert one.details["obbt_rounds"] == 1 and len(one.details["obbt_history"]) == 2
    assert one.lower_bound >= plain.lower_bound * (1 - 1e-6)


def test_the_rlt_bound_is_its_lps_value_rounded_down_by_its_tolerance():
    """The LP's optimum is accurate to the solver's tolerance, not a rigorous dual bound:
    the bound reported is the value times ``1 - 1e-7`` (below it, never above)."""
    from meetingtime.relaxations.bounds.rlt import RLT

    prob = INSTANCES[0][1]()
    P0 = prob.P_e.copy()
    F0 = prob.verify(P0).objective
    value = RLT(prob, F0).lower_bound()
    r = lower_bound(prob, "rlt", incumbent=P0)
    assert r.lower_bound == pytest.approx(value * (1 - 1e-7), rel=1e-12)
    assert r.lower_bound < value


def test_an_automorphism_keeps_the_pursuers_stationary_distribution():
    """The ring's rotations and reflections that move node 0 change F when ``pi_p`` puts
    more weight on node 0: only the identity and the reflection through node 0 remain."""
    from meetingtime.relaxations.bounds._common import automorphisms

    A = graphs.ring(4)
    Q = mt.chains.random_walk(A)
    prob = PursuerProblem(A, Q, np.full(4, 0.25), np.array([0.4, 0.2, 0.2, 0.2]))
    auts = sorted(tuple(int(v) for v in a) for a in automorphisms(prob))
    assert auts == [(0, 1, 2, 3), (0, 3, 2, 1)]
