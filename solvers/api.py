"""``design_pursuer``: one entry point for every pursuer-design method, with multistart."""

from __future__ import annotations

import importlib
import inspect
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.managers import SyncManager
from types import ModuleType

import numpy as np
from threadpoolctl import threadpool_limits

from meetingtime import (
    DimensionMismatchError,
    InvalidOptionError,
    PursuerProblem,
    SolverError,
    UnknownMethodError,
    is_reversible,
    time_reversal,
)
from meetingtime._process import watch_parent
from meetingtime.progress import report

from . import ipopt_casadi, mirror, scipy_methods, sqp
from .hopping import (
    SharedIncumbent,
    check_cutoff,
    check_focus,
    check_inner,
    check_intensify,
    check_options,
    check_radius,
    staged_basin_hopping,
)
from .patterns import pattern_starts
from .relink import relink
from .result import DesignResult, restore_feasibility

__all__ = ["METHODS", "available_methods", "design_pursuer", "starting_points"]

BLAS_SINGLE_THREAD_MAX_N = 100  # one BLAS thread up to here (see design_pursuer)

# name -> (module, fixed keyword arguments)
METHODS: dict[str, tuple[ModuleType, dict]] = {
    "sqp": (sqp, {}),
    # SQP with the limited-memory model and sparse lifted QPs (solvers.lbfgs): many edges
    "sqp-lbfgs": (sqp, {"hessian": "lbfgs"}),
    "mirror": (mirror, {}),
    **{v: (scipy_methods, {"variant": v}) for v in scipy_methods.NAMES},
    **{v: (ipopt_casadi, {"variant": v}) for v in ipopt_casadi.NAMES},
}


def available_methods() -> list[str]:
    """Methods usable on this machine (the IPOPT ones need casadi): every name listed is
    one :func:`design_pursuer` runs.  KNITRO is not a method: no licence to test it."""
    return [name for name, (mod, _) in METHODS.items()
            if mod is not ipopt_casadi or ipopt_casadi.available()]


def starting_points(problem: PursuerProblem, starts: int, seed: int = 0):
    """``(label, x0)`` pairs: the max-entropy chain with ``π_p`` (the random walk's
    analogue), the evader's time reversal where it is feasible and differs from it, the
    best reversible pursuer (mirror descent, when the evader is reversible and
    ``n <= 400``), then random feasible chains with seeds ``seed, seed + 1, ...``.

    A deterministic start equal to one before it (to ``1e-9``) is left out: for the
    random-walk evader with ``π_p = π_e`` the max-entropy chain *is* the evader and its
    own reversal (of the chains on the graph with the random walk's stationary
    distribution, the random walk, each row uniform, has the largest entropy rate; and it
    is reversible), and so is the max-entropy evader with uniform ``π``; the two
    would differ only in the 5 % of noise below (found in the 20 x 20 portfolio study)."""
    from meetingtime.relaxations import best_reversible_pursuer, max_entropy_chain

    pts = [("maxent", problem.from_matrix(max_entropy_chain(problem.adjacency,
                                                             problem.pi_p).P))]
    pe, Pe = problem.pi_e, problem.P_e
    if np.allclose(pe, problem.pi_p) and not np.allclose(Pe, np.eye(problem.n)):
        R = time_reversal(Pe, pe)  # stationary pi_e
        x_rev = problem.from_matrix(R / R.sum(1, keepdims=True))
        if np.all(R[~problem.adjacency] == 0) and not _is_start(x_rev, pts):
            pts.append(("evader_reversal", x_rev))
    if starts > len(pts) and problem.n <= 400 and is_reversible(Pe, pe, tol=1e-9) \
            and not np.allclose(Pe, np.eye(problem.n)):
        # (to 1e-6, not 1e-8: a start, mixed with 5 % of a random chain below anyway)
        rev = best_reversible_pursuer(problem.adjacency, Pe, pe, problem.pi_p, method="mirror",
                                      tol=1e-6)
        x_rev = problem.from_matrix(rev.P)
        if not _is_start(x_rev, pts):
            pts.append(("best_reversible", x_rev))
    # deterministic starts are symmetric and may sit on symmetric saddle points: mix in 5 %
    # of a random chain (seeded) so that the method can leave the symmetric subspace
    rng_pts = []
    for i, (label, x) in enumerate(pts[:max(1, starts)]):  # (only the starts returned)
        noise = problem.random_feasible(10_000 + seed + i)
        rng_pts.append((label, restore_feasibility(problem, 0.95 * x + 0.05 * noise)))
    pts = rng_pts
    k = 0
    while len(pts) < starts:
        pts.append((f"random:{seed + k}", problem.random_feasible(seed + k)))
        k += 1
    return pts[:max(1, starts)]


def _is_start(x: np.ndarray, pts: list) -> bool:
    """Whether the edge vector ``x`` equals (to ``1e-9``) one of the starts ``pts``."""
    return any(np.allclose(x, y, rtol=0.0, atol=1e-9) for _, y in pts)


def design_pursuer(problem: PursuerProblem, method: str = "sqp", qp_solver: str | None = None,
                   starts: int = 1, seed: int = 0, x0=None, tol: float = 1e-8,
                   time_limit: float | None = None, blas_threads: int | str | None = "auto",
                   hops: int = 0, hop_alpha: float | tuple = 0.8, hop_patience: int | None = None,
                   hop_radius: int | tuple[int, ...] | None = None,
                   hop_intensify: tuple | None = None,
                   hop_polish_gap: float = 0.0, hop_cutoff: tuple[float, float] | None = None,
                   hop_share: bool | str = False, workers: int = 1, portfolio=None,
                   patterns: str | None = None, hop_relink: float = 0.0,
                   hop_focus: float = 0.0, hop_inner: float = 1.0,
                   **options) -> DesignResult:
    """Design the pursuer minimising the mean meeting time (Problem 1).

    Parameters
    ----------
    problem : PursuerProblem
    method : str
        One of :func:`available_methods` (``"sqp"``: ours, SQP over a QP backend).
    qp_solver : str, optional
        QP backend for ``"sqp"`` and ``"sqp-lbfgs"`` (:func:`solvers.qp.available_backends`);
        default the measured-fastest for the method's QPs,
        :func:`meetingtime.solvers.sqp.default_qp_solver` (``daqp``; ``piqp`` for
        ``sqp-lbfgs``).
    starts : int
        Number of starting points (:func:`starting_points`); the best verified result
        is returned, with every start's summary in ``extras["starts"]``.
    x0 : array_like, optional
        A starting chain (``n x n``) or edge vector, used as the first start; the others
        are the first of :func:`starting_points` that differ from it.
    time_limit : float, optional
        Wall-clock budget in seconds for the whole call (shared by the starts).
    blas_threads : int, "auto" or None
        BLAS threads during the call (``threadpoolctl``), the same for every method:
        ``"auto"`` is one thread for ``n <= 100`` — at these sizes waking a second thread
        costs more than it saves (compare ``meetingtime design --graph grid:4x4 --method
        sqp --qp-solver daqp --blas-threads auto`` and ``--blas-threads none``) — and
        the library default above; ``None`` leaves the default.  With ``workers > 1``,
        ``"auto"`` is one thread in each worker (the workers fill the cores).
    workers : int
        Run the starts (each with its own hopping) in this many processes at once
        (``concurrent.futures.ProcessPoolExecutor``, ``forkserver`` start method where the
        platform has it): independent runs, start ``i`` with hop seed ``(seed, i)`` as in
        a serial call, so start 0 is the run ``workers=1`` makes; the best verified result
        is returned.  ``time_limit`` is the wall-clock budget of the whole call, process
        start-up included; the first ``workers`` starts begin together and always run, a
        later one only while budget is left.  A budget search on two cores is
        ``starts=2, workers=2, hops=10**6, time_limit=T`` (two independent hopping runs of
        ``T`` seconds).  Each start's improvements (seconds since the call began, best so
        far) are in ``extras["starts"][i]["improvements"]``.  As with any
        ``multiprocessing`` code, a script that calls this needs the
        ``if __name__ == "__main__":`` guard (the workers import the main module).
    portfolio : sequence of dict, optional
        An algorithm portfolio (Gomes & Selman 2001): start ``i`` runs with the method's
        options ``{**options, **portfolio[i % len(portfolio)]}``, e.g. ``({},
        {"curvature_backoff": 1.0})``; each start's entry is in
        ``extras["starts"][i]["options"]``.  Keys must be options of ``method`` not also in
        ``options``, and there must be at least as many starts as entries.
    hops : int
        Monotonic basin hopping after each start (:func:`solvers.hopping.basin_hopping`):
        ``hops`` times, perturb the start's best minimum and solve again with the same
        method, keeping the lower verified minimum.  0: plain multistart.  The starts share
        ``time_limit`` (``hops=10**6, time_limit=T``: hop for ``T`` seconds).
    hop_alpha : float or sequence of float
        Weight ``0 < α <= 1`` of the random chain in a hop (``1``: a restart); a sequence
        runs the hopping in stages (:func:`solvers.hopping.staged_basin_hopping`).
    hop_patience : int, optional
        End a start's hopping after this many hops in a row without a new best.
    hop_radius : int or tuple of int, optional
        ``r``: a hop redraws the flows within graph distance ``r`` of a random node and mixes
        ``hop_alpha`` of a random chain in elsewhere (:class:`solvers.hopping.BallPerturbation`);
        several radii: each hop draws one.  ``None``: the whole chain is mixed.
    hop_focus : float
        With ``hop_radius``: the probability that a ball hop is centred where the last
        improvement changed the chain (0: uniform centres).
    hop_inner : float
        With ``hop_radius``: the weight ``0 < β <= 1`` of the random flows inside the ball,
        ``(1 - β) F + β F_rand`` (partial redraws); ``1``: the ball redrawn.
    hop_intensify : (float, int), (float, int, int) or a sequence of these, optional
        ``(α_i, p)``: every new best is first polished by an inner hopping with weight
        ``α_i`` until ``p`` hops in a row fail; ``(α_i, p, r_i)``: by ball hops of radius
        ``r_i``.  A sequence runs them in turn (variable neighbourhood descent).  With
        ``hops=0`` it polishes each start's minimum.
    hop_polish_gap : float
        With ``hop_intensify``, polish also the minima within this relative gap above the
        incumbent (each once).  ``0``: new bests only.
    hop_cutoff : (float, float) or a sequence of such tiers, optional
        ``(δ, κ)``: a hop's local solve stops once its KKT residual is ``<= κ`` while its
        objective is above ``(1 + δ)`` times the incumbent's (``sqp`` and ``sqp-lbfgs``
        only); ``(δ, κ, "polish")`` cuts the polishes' solves only; tiers and trend tiers
        as :mod:`solvers.cutoff` describes.
    hop_share : bool or "merge"
        With ``workers > 1`` and hopping: the workers share their incumbent
        (:class:`solvers.hopping.SharedIncumbent`, in a manager process), and a worker above
        it solves from it at its next hop; ``"merge"``: it then relinks its own incumbent's
        patches into it (:func:`solvers.relink.relink`).  Not reproducible from the seed
        (which worker adopts when depends on timing).
    patterns : str, optional
        A start library (:mod:`solvers.patterns`: ``"annuli"``, ``"folded"``): its first
        chains are the starts after ``x0``; with hopping, its other chains are dealt out in
        turn to the starts, whose first outer hops solve from them.
    hop_relink : float
        With ``starts > 1``: the share ``0 <= f < 1`` of ``time_limit`` kept for relinking
        the best start's chain with the others' patch by patch (:func:`solvers.relink.relink`).

    Returns
    -------
    DesignResult
        ``objective`` recomputed by the core evaluator; ``verification`` holds the
        independent feasibility check.

    Notes
    -----
    Which of the search options measured best, and which did not pay:
    ``docs/search.md``.
    """
    if method == "knitro":
        raise UnknownMethodError("KNITRO is not a method of meetingtime (no licence to test "
                                 f"it); available: {available_methods()}")
    if method not in METHODS:
        raise UnknownMethodError(f"unknown method {method!r}; available: {available_methods()}")
    mod, fixed = METHODS[method]
    check_options(hops, hop_alpha, hop_patience, hop_radius, hop_intensify, hop_polish_gap,
                  hop_cutoff, hop_focus)
    if hop_cutoff is not None and mod is not sqp:
        raise InvalidOptionError(f"hop_cutoff needs a method that stops at a cutoff "
                                 f"(sqp, sqp-lbfgs), not {method!r}")
    if hop_cutoff is not None and hops == 0 and hop_intensify is None:
        raise InvalidOptionError("hop_cutoff applies to the local solves of basin hopping: "
                                 "give hops > 0 or hop_intensify (or the SQP's own cutoff)")
    check_inner(hop_inner, hop_radius, hop_intensify)
    if hop_focus and hops == 0 and hop_intensify is None:
        raise InvalidOptionError("hop_focus draws the centres of basin hopping's ball hops: "
                                 "give hops > 0 (or hop_intensify)")
    if mod is ipopt_casadi and not ipopt_casadi.available():
        raise UnknownMethodError("IPOPT needs casadi (pip install casadi)")
    if time_limit is not None and (isinstance(time_limit, bool) or not isinstance(
            time_limit, int | float | np.integer | np.floating) or not time_limit > 0):
        raise InvalidOptionError(f"time_limit is wall-clock seconds > 0 (or None), not "
                                 f"{time_limit!r}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InvalidOptionError(f"workers must be an integer >= 1, not {workers!r}")
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise InvalidOptionError(f"starts must be an integer >= 1, not {starts!r}")
    if isinstance(tol, bool) or not isinstance(tol, int | float | np.integer | np.floating) \
            or not (tol > 0 and np.isfinite(tol)):
        raise InvalidOptionError(f"tol must be a finite number > 0, not {tol!r}")
    if not (isinstance(hop_share, bool | np.bool_) or hop_share == "merge"):
        raise InvalidOptionError(f"hop_share must be True, False or 'merge', not "
                                 f"{hop_share!r}")
    relink_share = _check_relink(hop_relink, starts)
    t0 = time.perf_counter()
    pts = []
    if x0 is not None:
        x0 = np.asarray(x0, float)
        if x0.shape not in ((problem.n, problem.n), (problem.m,)):
            raise DimensionMismatchError(
                f"x0 must be an {problem.n} x {problem.n} chain or a vector of the "
                f"{problem.m} edge variables, not of shape {x0.shape}")
        pts.append(("x0", problem.from_matrix(x0) if x0.ndim == 2 else x0))
    library: list = []
    if patterns is not None:
        library = pattern_starts(problem, patterns)
        n_first = max(starts - len(pts), 0)
        pts += library[:n_first]
        library = library[n_first:]
    if starts > len(pts):
        more = starting_points(problem, starts - len(pts), seed)
        if pts and any(np.array_equal(p[1], pts[0][1]) for p in more):
            # a start equal to x0 is not solved twice: the next one takes its place
            more = [p for p in starting_points(problem, starts, seed)
                    if not np.array_equal(p[1], pts[0][1])]
        pts += more[:starts - len(pts)]
    accepted = [k for k, v in inspect.signature(mod.solve).parameters.items()
                if v.kind is v.KEYWORD_ONLY and k not in ("time_limit", "start", "variant")]
    unknown = sorted(set(options) - set(accepted))
    if unknown:  # a misspelt option must not be silently ignored by a peer
        raise UnknownMethodError(f"method {method!r} has no option {', '.join(unknown)}; "
                                 f"its options: {', '.join(sorted(accepted))}")
    kw = dict(fixed, tol=tol, **options)
    if mod is sqp:
        kw["qp_solver"] = qp_solver or sqp.default_qp_solver(fixed.get("hessian", "hybrid"))
    portfolio = _check_portfolio(portfolio, method, accepted, options)
    if portfolio is not None and len(portfolio) > len(pts):
        raise InvalidOptionError(f"a portfolio of {len(portfolio)} entries needs as many "
                                 f"starts, not {len(pts)}: entry i runs from start i")
    every = (options, *(portfolio or ()))  # the options of some start
    if hop_cutoff is not None and any("cutoff" in o for o in every):
        raise InvalidOptionError("give hop_cutoff (relative to the incumbent) or the SQP's "
                                 "own cutoff (in the options or the portfolio), not both")
    if workers > 1 and any(o.get("callback") is not None for o in every):
        raise InvalidOptionError("a callback runs in the worker processes, where it cannot "
                                 "reach the caller: give workers=1 with a callback")
    hopping = {"hops": hops, "alpha": hop_alpha, "patience": hop_patience, "seed": seed,
               "radius": check_radius(hop_radius), "intensify": check_intensify(hop_intensify),
               "polish_gap": float(hop_polish_gap), "cutoff": check_cutoff(hop_cutoff),
               "focus": check_focus(hop_focus, hop_radius), "inner": float(hop_inner)}
    parallel = workers > 1 and len(pts) > 1
    if hop_share and not (parallel and (hops > 0 or hop_intensify is not None)):
        raise InvalidOptionError("hop_share shares the incumbent between the hopping runs of "
                                 "worker processes: give workers > 1, starts > 1 and hops > 0 "
                                 "(or hop_intensify)")
    hopping["share"] = "merge" if hop_share == "merge" else bool(hop_share)
    if library and (hops > 0 or hop_intensify is not None):
        # dealt out in turn: start i of s takes the library's chains i, s + i, 2 s + i, ...
        hopping["library"] = [library[i::len(pts)] for i in range(len(pts))]
    if blas_threads == "auto":
        blas_threads = 1 if parallel or problem.n <= BLAS_SINGLE_THREAD_MAX_N else None
    budget = None if time_limit is None else time_limit * (1.0 - relink_share)
    if parallel:
        best, results = _run_parallel(problem, mod, pts, kw, budget, hopping, workers,
                                      blas_threads, portfolio)
    else:
        with threadpool_limits(limits=blas_threads, user_api="blas"):
            best, results = _run_starts(problem, mod, pts, kw, budget, t0, hopping,
                                        portfolio)
    if relink_share > 0:
        with threadpool_limits(limits=blas_threads, user_api="blas"):
            best = _relink_ends(problem, mod, kw, portfolio, best, results, t0, time_limit,
                                hopping["cutoff"])
    best.extras["total_seconds"] = time.perf_counter() - t0
    # how the objective and gradient were evaluated (the verified objective uses the core's
    # own defaults whatever these are)
    best.extras["evaluation"] = {"method": problem.method, "eval_rtol": problem.eval_rtol}
    return best


def _check_portfolio(portfolio, method: str, accepted: list[str],
                     options: dict) -> tuple[dict, ...] | None:
    """``portfolio`` of :func:`design_pursuer` as a tuple of dicts (``None``: none); raise
    :class:`meetingtime.InvalidOptionError` for an empty one or an entry that is not a
    mapping, :class:`UnknownMethodError` for an option ``method`` does not have (as for
    ``**options``), and :class:`meetingtime.InvalidOptionError` for one also given in
    ``options``."""
    if portfolio is None:
        return None
    if isinstance(portfolio, dict) or not isinstance(portfolio, list | tuple) or \
            not portfolio or not all(isinstance(e, dict) for e in portfolio):
        raise InvalidOptionError("portfolio must be a non-empty sequence of dicts of the "
                                 "method's options, e.g. ({}, {'curvature_backoff': 1.0}), "
                                 f"not {portfolio!r}")
    for entry in portfolio:
        unknown = sorted(set(entry) - set(accepted))
        if unknown:
            raise UnknownMethodError(f"method {method!r} has no option {', '.join(unknown)} "
                                     f"(in portfolio); its options: {', '.join(sorted(accepted))}")
        both = sorted(set(entry) & set(options))
        if both:
            raise InvalidOptionError(f"{', '.join(both)} given both as an option and in the "
                                     "portfolio: give it in one place")
    return tuple(dict(e) for e in portfolio)


def _start_options(kw: dict, portfolio: tuple[dict, ...] | None, i: int) -> tuple[dict, dict]:
    """Start ``i``'s method options and its portfolio entry (``{}`` without one)."""
    entry = {} if portfolio is None else portfolio[i % len(portfolio)]
    return {**kw, **entry}, entry


def _solve_start(problem, mod, i: int, label: str, x, kw: dict, left: float | None,
                 hopping: dict, began: float,
                 portfolio: tuple[dict, ...] | None = None) -> tuple[DesignResult, dict]:
    """Start ``i`` (its hopping, if any) with ``left`` seconds; ``(result, summary)``.
    ``began``: seconds after the call began at which this start began; ``kw``: the
    method's options, updated by start ``i``'s ``portfolio`` entry."""
    t_start = time.perf_counter()
    kw, entry = _start_options(kw, portfolio, i)
    if hopping["hops"] > 0 or hopping["intensify"] is not None:
        def local(x_, limit, **cut):
            return mod.solve(problem, x_, time_limit=limit, start=label, **kw, **cut)

        res = staged_basin_hopping(problem, local, x, hops=hopping["hops"],
                                   alpha=hopping["alpha"], patience=hopping["patience"],
                                   seed=(hopping["seed"], i), time_limit=left,
                                   radius=hopping["radius"], intensify=hopping["intensify"],
                                   polish_gap=hopping["polish_gap"], cutoff=hopping["cutoff"],
                                   share=hopping.get("store"),
                                   share_merge=hopping.get("share") == "merge",
                                   focus=hopping.get("focus", 0.0),
                                   inner=hopping.get("inner", 1.0),
                                   library=hopping["library"][i] if "library" in hopping
                                   else ())
        hist = res.extras["hopping"]["history"]
        improvements = [(began + h["seconds"], h["best"]) for h in hist if h.get("accepted")]
        # the library's chains this start solved from, each with its local minimum
        library = [(h["library"], h["objective"]) for h in hist if "library" in h]
    else:
        res = mod.solve(problem, x, time_limit=left, start=label, **kw)
        improvements, library = [], []
    seconds = time.perf_counter() - t_start
    if not improvements and res.verification.feasible and np.isfinite(res.objective):
        improvements = [(began + seconds, res.objective)]
    summary = {"start": label, "objective": res.objective, "status": res.status,
               "kkt": res.kkt_residual, "seconds": seconds, "began": began,
               "feasible": res.verification.feasible, "improvements": improvements,
               **({"options": entry} if portfolio is not None else {}),
               **({"library": library} if library else {}),
               **({k: res.extras["hopping"][k] for k in ("hops", "accepted", "cut", "adopted",
                                                         "merged", "centred",
                                                         "centred_accepted", "focused",
                                                         "focused_accepted")
                   if k in res.extras["hopping"]} if "hopping" in res.extras else {})}
    return res, summary


def _check_relink(hop_relink, starts: int) -> float:
    """``hop_relink`` of :func:`design_pursuer` as a float; raise
    :class:`meetingtime.InvalidOptionError` out of ``[0, 1)`` or without other starts."""
    try:
        f = float(hop_relink)
    except (TypeError, ValueError):
        f = np.nan
    if isinstance(hop_relink, bool) or not 0.0 <= f < 1.0:
        raise InvalidOptionError(f"hop_relink is the share of the time limit kept for "
                                 f"relinking, 0 <= f < 1, not {hop_relink!r}")
    if f > 0 and starts < 2:
        raise InvalidOptionError("hop_relink relinks the best start's chain with the other "
                                 "starts' chains: give starts >= 2")
    return f


def _relink_ends(problem, mod, kw, portfolio, best: DesignResult, results, t0: float,
                 time_limit: float | None, cutoff) -> DesignResult:
    """The best verified result relinked with the other verified ones
    (:func:`solvers.relink.relink`) in what is left of ``time_limit``; ``best`` as it is
    when it is not verified or no other result is."""
    ok = [r for r in results
          if r is not best and r.verification.feasible and np.isfinite(r.objective)]
    began = time.perf_counter() - t0
    if not (best.verification.feasible and np.isfinite(best.objective)) or not ok:
        best.extras["relink"] = {"tried": 0, "accepted": 0, "seconds": 0.0, "history": [],
                                 "began": began}
        return best
    opts = _start_options(kw, portfolio, 0)[0]

    def local(x_, limit, **cut):
        return mod.solve(problem, x_, time_limit=limit, start="relink", **opts, **cut)

    left = None if time_limit is None else max(0.0, time_limit - began)
    out = relink(problem, local, best, sorted(ok, key=lambda r: r.objective),
                 time_limit=left, cutoff=cutoff)
    out.extras["relink"]["began"] = began
    return out


def _better(res: DesignResult, best: DesignResult | None, best_ok: bool) -> tuple[bool, bool]:
    """``(take res, res verified)``: a verified finite result beats an unverified one, then
    the lower objective wins (the earlier start on a tie)."""
    ok = bool(res.verification.feasible and np.isfinite(res.objective))
    return best is None or (ok and (not best_ok or res.objective < best.objective)), ok


def _run_starts(problem, mod, pts, kw, time_limit, t0, hopping,
                portfolio=None) -> tuple[DesignResult, list[DesignResult]]:
    best, best_ok, summaries, results = None, False, [], []
    for i, (label, x) in enumerate(pts):
        left = None if time_limit is None else time_limit - (time.perf_counter() - t0)
        if left is not None and left <= 0 and best is not None:
            break  # the first start always runs
        res, summary = _solve_start(problem, mod, i, label, x, kw, left, hopping,
                                    began=time.perf_counter() - t0, portfolio=portfolio)
        summaries.append(summary)
        results.append(res)
        take, ok = _better(res, best, best_ok)
        if take:
            best, best_ok = res, ok
        report("start", index=i, total=len(pts), objective=res.objective,
               best=best.objective)
    best.extras["starts"] = summaries
    return best, results


def _problem_spec(problem: PursuerProblem) -> dict:
    """What rebuilds ``problem`` in a worker (its caches, LU factors among them, stay)."""
    return {"adjacency": problem.adjacency, "P_e": problem.P_e, "pi_e": problem.pi_e,
            "pi_p": problem.pi_p, "method": problem.method, "name": problem.name,
            "strict": problem.strict}


def _worker_start(spec: dict, module: str, i: int, label: str, x, kw: dict,
                  deadline: float | None, wall0: float, hopping: dict, blas_threads,
                  always: bool, portfolio=None):
    """One start in a worker process: ``None`` when the budget is spent before it began
    (unless ``always``); else ``(result, summary)``.  ``deadline``, ``wall0``: the call's
    end and beginning in ``time.time()`` seconds (the one clock the processes share)."""
    now = time.time()
    left = None if deadline is None else deadline - now
    if left is not None and left <= 0 and not always:
        return None
    problem = PursuerProblem(**spec)
    with threadpool_limits(limits=blas_threads, user_api="blas"):
        return _solve_start(problem, importlib.import_module(module), i, label, x, kw,
                            None if left is None else max(left, 0.0), hopping,
                            began=now - wall0, portfolio=portfolio)


def _context():
    """``forkserver`` where the platform has it (safe with threads, cheap forks), else
    ``spawn``."""
    name = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    return mp.get_context(name)


def _run_parallel(problem, mod, pts, kw, time_limit, hopping, workers: int,
                  blas_threads, portfolio=None) -> tuple[DesignResult, list[DesignResult]]:
    """The starts in ``workers`` processes (:func:`design_pursuer`, ``workers``):
    ``(the best verified result, every result)``."""
    wall0 = time.time()
    deadline = None if time_limit is None else wall0 + time_limit
    spec = _problem_spec(problem)
    if not hopping.get("share"):
        return _pool_starts(mod, pts, kw, hopping, workers, blas_threads, portfolio, spec,
                            deadline, wall0)
    # the incumbent the workers share, in a manager process (gone with its caller, as a
    # worker is)
    manager = SyncManager(ctx=_context())
    manager.start(watch_parent, (os.getpid(),))
    with manager:
        return _pool_starts(mod, pts, kw, {**hopping, "store": SharedIncumbent.create(manager)},
                            workers, blas_threads, portfolio, spec, deadline, wall0)


def _pool_starts(mod, pts, kw, hopping, workers, blas_threads, portfolio, spec, deadline,
                 wall0) -> tuple[DesignResult, list[DesignResult]]:
    """The starts of :func:`_run_parallel` in a process pool: ``(the best verified result,
    every result)``."""
    with ProcessPoolExecutor(max_workers=min(workers, len(pts)), mp_context=_context(),
                             initializer=watch_parent, initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(_worker_start, spec, mod.__name__, i, label, x, kw, deadline,
                               wall0, hopping, blas_threads, i < workers, portfolio)
                   for i, (label, x) in enumerate(pts)]
        try:
            done = []
            for i, f in enumerate(futures):
                done.append(f.result())
                if done[-1] is not None:
                    report("start", index=i, total=len(futures),
                           objective=done[-1][0].objective,
                           best=min(d[0].objective for d in done if d is not None))
        except BrokenProcessPool as exc:
            raise SolverError(
                "a worker process of design_pursuer(workers > 1) died; a script that "
                "starts workers needs the `if __name__ == \"__main__\":` guard (the "
                "workers import the main module), see the traceback above") from exc
        except BaseException:
            # the other starts may hop for their whole budget (or for ever, without one):
            # end them, so that leaving the pool does not wait for them
            for f in futures:
                f.cancel()
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                proc.terminate()
            raise
    best, best_ok, summaries, results = None, False, [], []
    for out in done:
        if out is None:  # (not begun: the budget was spent)
            continue
        res, summary = out
        summaries.append(summary)
        results.append(res)
        take, ok = _better(res, best, best_ok)
        if take:
            best, best_ok = res, ok
    best.extras["starts"] = summaries
    best.extras["workers"] = workers
    return best, results
