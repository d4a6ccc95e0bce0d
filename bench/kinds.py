"""What one run computes, per suite kind; executed inside the isolated child process.

Each ``run_<kind>(instance, method, settings, seed, time_limit)`` takes plain data and
returns a plain dict (the columns of a store row). The harness, not the method, does the
checking: for ``design`` runs the returned chain is re-verified by the core
(:meth:`meetingtime.PursuerProblem.verify`: row sums, stationarity of ``pi_p``, sign,
sparsity pattern, and the objective recomputed by the core evaluator), so a method's claim
of success (``found``) is scored separately from what holds (``feasible`` and the gap).

User methods
------------
A design method named ``package.module:function`` is called as
``function(problem, x0, settings, time_limit)`` and returns a
:class:`solvers.DesignResult` or a dict with at least ``P`` (the chain) and ``found``
(bool); it is verified like every other method.
"""

from __future__ import annotations

import importlib
import io
import time
import zlib

import numpy as np

from .settings import Settings

__all__ = ["RUNNERS", "build_problem", "decode_array", "encode_array", "split_method",
           "warm_up"]


def encode_array(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(a, float), allow_pickle=False)
    return zlib.compress(buf.getvalue())


def decode_array(b: bytes) -> np.ndarray:
    return np.load(io.BytesIO(zlib.decompress(b)), allow_pickle=False)


def split_method(name: str) -> tuple[str, str]:
    """``"sqp/daqp"`` -> ``("sqp", "daqp")``; ``"slsqp"`` -> ``("slsqp", "")``."""
    method, _, qp = name.partition("/")
    return method, qp


def build_problem(instance: dict):
    """The :class:`meetingtime.PursuerProblem` of a design instance (paper's convention:
    ``pi_p = pi_e`` unless ``pi_p == "uniform"``)."""
    from meetingtime.solvers.problems import build_problem as _build

    return _build(instance["graph"], instance["evader"], instance.get("pi_p", "evader"))


class _Trace:
    """Best feasible objective over time, recorded from the problem's evaluations (for the
    data profiles): ``(seconds since start, best f)`` each time a feasible point improves."""

    def __init__(self, problem, feas: float):
        self.t0 = time.perf_counter()
        self.best = np.inf
        self.points: list[tuple[float, float]] = []
        A, b = problem.constraints()
        self._A, self._b, self._feas = A, b, feas
        for name in ("objective", "value_and_gradient"):
            orig = getattr(problem, name)
            setattr(problem, name, self._wrap(orig, name == "value_and_gradient"))

    def _wrap(self, fn, pair: bool):
        def wrapped(x, *a, **k):
            out = fn(x, *a, **k)
            f = out[0] if pair else out
            if np.isfinite(f) and f < self.best:
                xa = np.asarray(x, float)
                if xa.min() >= -self._feas and \
                        np.abs(self._A @ xa - self._b).max() <= self._feas:
                    self.best = float(f)
                    self.points.append((time.perf_counter() - self.t0, self.best))
            return out
        return wrapped


def warm_up(method: str, **options) -> None:
    """An untimed solve of the 2 x 2 grid (vs the RW evader) with ``method`` and
    ``options`` (``qp_solver``, ...), run before a timed one in the same process: the
    libraries' imports and one-time initialisation (qpsolvers and its backends, CasADi's
    code generation, SciPy's lazy modules) are not part of a solve."""
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.problems import build_problem as grid_problem

    design_pursuer(grid_problem("grid:2x2", "rw"), method=method, tol=1e-6, **options)


def _call_user(name: str, problem, x0, settings: Settings, time_limit: float):
    module, _, attr = name.partition(":")
    fn = getattr(importlib.import_module(module), attr)
    return fn(problem, x0, settings, time_limit)


def run_design(instance: dict, method: str, settings: dict, seed: int,
               time_limit: float) -> dict:
    """One pursuer design from the seeded common start, verified by the core."""
    from meetingtime.solvers import design_pursuer, starting_points

    s = Settings(**settings)
    if ":" not in method:  # a user method is called cold: its own set-up is its business
        meth, qp = split_method(method)
        warm_up(meth, **({"qp_solver": qp} if qp else {}))
    t_build = time.perf_counter()
    prob = build_problem(instance)
    x0 = starting_points(prob, 1, seed)[0][1]
    f0 = float(prob.objective(x0))
    build_seconds = time.perf_counter() - t_build
    trace = _Trace(prob, s.feas)
    trace.points.append((0.0, f0))
    t = time.perf_counter()
    row: dict = {"n": prob.n, "m": prob.m, "f0": f0, "build_seconds": build_seconds}
    if ":" in method:
        res = _call_user(method, prob, x0, s, time_limit)
        if isinstance(res, dict):
            row.update(found=bool(res.get("found", False)),
                       solver_status=str(res.get("status", "")),
                       claimed_objective=res.get("objective"))
            P, res = np.asarray(res["P"], float), None
    else:
        meth, qp = split_method(method)
        opts = {"qp_eps": s.qp_eps} if meth in ("sqp", "sqp-lbfgs") else {}
        res = design_pursuer(prob, method=meth, qp_solver=qp or None, x0=x0, starts=1,
                             seed=seed, tol=s.tol, time_limit=time_limit, **opts)
    solve_seconds = time.perf_counter() - t
    if res is not None:
        P = res.P
        row.update(found=bool(res.success), solver_status=res.status,
                   claimed_objective=res.claimed_objective, kkt=res.kkt_residual,
                   iterations=res.iterations, nfev=res.nfev, ngev=res.ngev, nhev=res.nhev,
                   qp_solves=res.qp_solves, qp_failures=res.qp_failures,
                   eval_seconds=res.eval_seconds, qp_seconds=res.qp_seconds,
                   overhead_seconds=res.overhead_seconds, message=res.message[:500])
    # the harness's own check, with the preset's feasibility tolerance
    ver = prob.verify(P, tol=s.feas)
    trace.points.append((solve_seconds, float(ver.objective) if ver.feasible and
                         np.isfinite(ver.objective) else np.inf))
    row.update(solve_seconds=solve_seconds, objective=float(ver.objective),
               feasible=bool(ver.feasible), max_residual=max(ver.residuals.values(),
                                                             default=np.inf),
               residuals=dict(ver.residuals), verify_message=ver.message,
               trace=[(float(a), float(b)) for a, b in trace.points], P=encode_array(P))
    return row


def run_linsolve(instance: dict, method: str, settings: dict, seed: int,
                 time_limit: float) -> dict:
    """Meeting times by one evaluation method; residual recomputed matrix-free from ``M``."""
    from meetingtime.relaxations import make_evader

    import meetingtime as mt
    from meetingtime.graphs import parse_graph

    A = parse_graph(instance["graph"])
    ev = make_evader(instance["evader"], A)
    pu = make_evader(instance.get("pursuer", "rw"), A)
    t = time.perf_counter()
    try:
        res = mt.solve_meeting_times(pu.P, ev.P, method=method)
    except mt.MeetingTimeError as exc:  # e.g. MemoryBudgetError: an answer, not a crash
        return {"n": A.shape[0], "found": False, "solver_status": type(exc).__name__,
                "message": str(exc)[:500], "solve_seconds": time.perf_counter() - t,
                "feasible": False}
    seconds = time.perf_counter() - t
    X = np.where(res.finite, res.M, 0.0)
    residual = float(np.linalg.norm(res.system.apply(X) - res.finite) / np.linalg.norm(X))
    obj = float(pu.pi @ np.where(res.finite, res.M, np.inf) @ ev.pi) if res.finite.all() \
        else np.inf
    return {"n": A.shape[0], "found": True, "solver_status": res.method,
            "solve_seconds": seconds, "objective": obj, "max_residual": residual,
            "feasible": residual <= Settings(**settings).feas,
            "iterations": res.system.stats.iterations,
            "message": "; ".join(res.system.stats.notes)[:500]}


def run_qp(instance: dict, method: str, settings: dict, seed: int,
           time_limit: float) -> dict:
    """A recorded SQP subproblem sequence replayed by one backend (warm-started from its
    own previous solution); residuals recomputed by qpsolvers."""
    from meetingtime.solvers import sqp, starting_points
    from meetingtime.solvers.qp import solve_qp

    s = Settings(**settings)
    prob = build_problem(instance)
    x0 = starting_points(prob, 1, seed)[0][1]
    qps = sqp.solve(prob, x0, qp_solver="daqp", record_qps=True, qp_eps=s.qp_eps,
                    tol=s.tol).extras["qps"]
    threshold = 100 * s.qp_eps
    times, ok, found, prev, worst = [], 0, 0, None, 0.0
    t0 = time.perf_counter()
    for q in qps:
        left = time_limit - (time.perf_counter() - t0)
        r = solve_qp(q["H"], q["q"], q["A"], q["b"], q["lb"], q["ub"], method,
                     eps_abs=s.qp_eps, time_limit=max(1.0, left), initvals=prev)
        times.append(r.seconds)
        if r.found:
            found += 1
            res = max(r.primal_residual, r.dual_residual, abs(r.duality_gap))
            res = res if np.isfinite(res) else np.inf
            worst = max(worst, res)
            ok += bool(res <= threshold)
            prev = r.x
        else:
            worst = np.inf
    return {"n": prob.n, "m": prob.m, "qps": len(qps), "qp_solves": found,
            "qp_failures": len(qps) - found, "found": found == len(qps),
            "feasible": ok == len(qps), "max_residual": worst,
            "solve_seconds": float(sum(times)), "qp_seconds": float(sum(times)),
            "median_qp_ms": 1e3 * float(np.median(times)) if times else None,
            "solver_status": f"{ok}/{len(qps)} within {threshold:.0e}"}


def run_accuracy(instance: dict, method: str, settings: dict, seed: int,
                 time_limit: float) -> dict:
    """Entrywise error of one method against the 50-digit referee
    (:func:`bench.accuracy.measure`); a success is an error of at most ``1e-10``."""
    from .accuracy import measure

    return measure(instance, method, ACCURACY_GOAL)


ACCURACY_GOAL = 1e-10  # the core's goal: entrywise relative error on every chain family


def run_fuzz(instance: dict, method: str, settings: dict, seed: int,
             time_limit: float) -> dict:
    """``inputs`` generated inputs against one target (:func:`bench.fuzz.fuzz`, the
    instance's ``graph`` is ``TARGET:INPUTS``); a success is zero findings."""
    from .fuzz import fuzz

    target, _, inputs = instance["graph"].partition(":")
    t = time.perf_counter()
    out = fuzz(target, int(inputs), seed)
    found = out["uncaught"] + out["hangs"] + out["accepted_invalid"]
    return {"n": out["inputs"], "found": True, "feasible": found == 0,
            "max_residual": float(found), "solve_seconds": time.perf_counter() - t,
            "residuals": {k: out[k] for k in ("inputs", "refused", "uncaught", "hangs",
                                              "accepted_invalid")},
            "solver_status": "clean" if found == 0 else f"{found} findings",
            "message": " | ".join(out["findings"])[:2000]}


def run_mutation(instance: dict, method: str, settings: dict, seed: int,
                 time_limit: float) -> dict:
    """mutmut over one group of modules (:func:`bench.mutation.run_group`; the instance's
    ``graph`` is the group's name); a success is a score of at least
    :data:`MUTATION_GOAL` with every survivor explained in ``mutation_survivors.yaml``."""
    import tempfile

    from .mutation import MUTATION_GOAL, run_group, summarise

    with tempfile.TemporaryDirectory(prefix="meetingtime-mutation-") as tmp:
        out = run_group(instance["graph"], tmp, time_limit=max(time_limit - 60.0, 60.0))
    s = summarise(out)
    return {"n": s["mutants"], "found": out["exit_code"] == 0,
            "feasible": s["score"] >= MUTATION_GOAL and not s["unexplained"],
            "max_residual": float(len(s["unexplained"])), "solve_seconds": out["seconds"],
            "residuals": {k: s[k] for k in ("mutants", "killed", "survived", "no_tests",
                                            "equivalent", "timeout", "score")},
            "solver_status": f"score {s['score']:.1%}",
            "survivors": s["survivors"], "modules": s["modules"],
            "message": "" if out["exit_code"] == 0 else out["log_tail"][-1000:]}


RUNNERS = {"design": run_design, "linsolve": run_linsolve, "qp": run_qp,
           "accuracy": run_accuracy, "fuzz": run_fuzz, "mutation": run_mutation}
