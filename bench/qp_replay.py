"""``meetingtime bench qp``: the SQP's own QP subproblems replayed across every backend.

A sequence of related QPs — the warm-start setting qpbenchmark does not cover.  The QPs are
recorded from one deterministic SQP run (backend ``daqp``, the same start) on each
instance, then every backend solves the whole sequence in its own process with a
wall-clock limit, warm-started from its previous solution where it supports it.  Scoring
uses qpsolvers' residuals of the returned solution (primal residual, dual residual,
duality gap), not the backend's status: ``success`` means all three are below 1e-7.
"""

from __future__ import annotations

import argparse
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ._report import commit, invocation, machine, positive_seconds, write_csv
from .isolate import run_isolated

__all__ = ["run_qp_replay"]

INSTANCES = ("grid:4x4", "grid:6x6", "grid:10x10")
FORMS = ("direct", "rowsum")

WHY = """Why (the measurements above; the mechanisms are the backends' documented designs):
the subproblems are dense (a BFGS or exact Hessian) with `2n - 1` equalities and box bounds.
A dual active-set method on dense data (`daqp`) factors the Hessian once, adds the
equalities and the few active bounds one at a time with low-rank updates and returns exact
zeros: the smallest times and residuals at every size. Its set-up, the dense factorisation,
grows with the cube of the variables, so the `rowsum` form (n variables and n equalities
fewer, the n pivots' bounds as general inequality rows instead) is faster from 6 x 6 up; at
4 x 4 the elimination's own cost outweighs it. Every backend is faster in the `rowsum` form at
10 x 10 and at 6 x 6 (where `highs`'s total is its two 60 s limits either way) — fewer
variables and equality rows for each factorisation — and several reach the tolerance
on more QPs in it (at 10 x 10 `osqp`, `proxqp`, `quadprog`, `qpalm`). `quadprog`
(Goldfarb–Idnani, also dual active set) does the same work as `daqp` with slower dense
updates and falls far behind as `m` grows. ADMM with one cached factorisation of a fixed KKT
matrix (`scs`, `osqp`): `scs` is the runner-up at 10 x 10, `osqp` is erratic (a maximum
per-QP time of 2.7 s at 10 x 10 in the direct form). The interior-point solvers (`clarabel`,
`piqp`, `cvxopt`) factor a new KKT system at every interior iteration and do not use the
previous solution; `ecos` (the QP posed as an SOCP) misses the 1e-7 residuals, and so do
`qpalm` and `proxqp` on many QPs. `highs` has an active-set QP solver designed for sparse
problems; it misses the tolerance on some QPs from 6 x 6 up and spent the 60 s per-QP limit
on two of the 6 x 6 QPs in each form."""


def record(graph: str, max_qps: int | None = None):
    """The QPs of one SQP run (the first ``max_qps`` of them, if given)."""
    from meetingtime.solvers import sqp, starting_points
    from meetingtime.solvers.problems import build_problem

    prob = build_problem(graph, "rw")
    x0 = starting_points(prob, 1)[0][1]
    res = sqp.solve(prob, x0, qp_solver="daqp", record_qps=True,
                    max_iter=max_qps or 1000)
    return res.extras["qps"][:max_qps]


def _record_job(graph: str, max_qps: int | None, path: str) -> dict:
    import pickle

    qps = record(graph, max_qps)
    with open(path, "wb") as fh:
        pickle.dump(qps, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return {"qps": len(qps)}


def _solve(q: dict, backend: str, form: str, per_qp_limit: float, prev):
    from meetingtime.solvers.qp import solve_qp
    from meetingtime.solvers.rowsum import solve_qp_eliminating_row_sums

    if form == "rowsum":
        return solve_qp_eliminating_row_sums(
            q["H"], q["q"], q["A"], q["lb"], q["ub"], q["var_row"],
            np.arange(q["A"].shape[0]) < q["row_sums"], q["x"], backend, eps_abs=1e-9,
            time_limit=per_qp_limit, initvals=prev)
    return solve_qp(q["H"], q["q"], q["A"], q["b"], q["lb"], q["ub"], backend,
                    eps_abs=1e-9, time_limit=per_qp_limit, initvals=prev)


def _job(graph: str, backend: str, per_qp_limit: float, path: str,
         form: str = "direct") -> dict:
    import pickle
    import time

    with open(path, "rb") as fh:
        qps = pickle.load(fh)
    if qps:  # untimed warm-up: the backend's imports and first-call set-up are not solve time
        _solve(qps[0], backend, form, per_qp_limit, None)
    times, ok, found, prev = [], 0, 0, None
    worst = 0.0
    for q in qps:
        t = time.perf_counter()
        r = _solve(q, backend, form, per_qp_limit, prev)
        times.append(time.perf_counter() - t)
        if r.found:
            found += 1
            res = max(r.primal_residual, r.dual_residual, abs(r.duality_gap))
            worst = max(worst, res if np.isfinite(res) else np.inf)
            ok += bool(res <= 1e-7)
            prev = r.x
    return {"qps": len(qps), "found": found, "success": ok, "total_seconds": float(sum(times)),
            "median_ms": 1e3 * float(np.median(times)) if times else None,
            "max_ms": 1e3 * float(np.max(times)) if times else None,
            "worst_residual": worst, "m": int(qps[0]["q"].size) if qps else 0}


def run_qp_replay(instances=INSTANCES, time_limit: float = 600.0, progress: bool = True,
                  max_qps: int | None = None, forms=FORMS, backends=None):
    """Record each instance's QPs once (one isolated SQP run, to a temporary file), then
    replay them in one isolated process per backend and QP form (``"direct"``: as
    recorded; ``"rowsum"``: the row sums eliminated first, :mod:`solvers.rowsum`, the
    form sqp uses with ``daqp`` from ``m >= 100``; its time includes the elimination)."""
    from meetingtime.solvers import available_backends

    rows = []
    with tempfile.TemporaryDirectory(prefix="meetingtime-qps-") as tmp:
        for graph in instances:
            path = str(Path(tmp) / f"{graph.replace(':', '_')}.pkl")
            rec = run_isolated(_record_job, graph, max_qps, path, time_limit=time_limit)
            if rec["status"] != "ok":
                rows.append({"instance": graph, "backend": "(recording)", **rec})
                continue
            for backend in backends or available_backends():
                for form in forms:
                    out = run_isolated(_job, graph, backend, 60.0, path, form,
                                       time_limit=time_limit)
                    row = {"instance": graph, "backend": backend, "form": form, **out}
                    rows.append(row)
                    if progress:
                        print(f"{graph:11s} {backend:9s} {form:7s} {row['status']:8s} "
                              f"{row.get('success', '')}/{row.get('qps', '')} "
                              f"{row.get('total_seconds', row.get('wall_seconds', 0)):8.3f} s",
                              flush=True)
    return rows


def write_report(rows, out: Path, time_limit: float, max_qps: int | None = None,
                 forms=FORMS) -> None:
    out.mkdir(parents=True, exist_ok=True)
    L = ["# SQP subproblems replayed across QP backends", "",
         "Generated by `" + (invocation("qp") or f"meetingtime bench qp --out {out}"
                             + (f" --max-qps {max_qps}" if max_qps else "")
                             + ("" if tuple(forms) == FORMS
                                else f" --forms {','.join(forms)}")) + "` on "
         f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
         f"Machine: {machine()}. QPs recorded from one SQP run (daqp) per instance "
         + (f"(its first {max_qps} QPs) " if max_qps else "") +
         "(the graph vs the RW evader, pi_p = pi_e); dense BFGS/exact Hessian, 2n - 1 equalities, "
         "box bounds (nonnegativity and trust region). eps_abs = 1e-9 where the backend "
         "has a tolerance; success: primal and dual residuals and duality gap <= 1e-7 "
         f"(recomputed by qpsolvers). Limit {time_limit:g} s per sequence, 60 s per QP "
         "where the backend supports a time limit; each backend first solves the first QP "
         "once, untimed (imports and first-call set-up are not solve time).", "",
         "QP form `direct`: the QP as recorded; `rowsum`: the row sums eliminated first "
         "(`solvers.rowsum`, one variable fewer per node, the pivots' bounds as two-sided "
         "rows; time includes the elimination and the recovery of the step and of every "
         "multiplier; residuals are those of the eliminated QP).", "",
         "| instance | m | backend | QP form | status | success / QPs | found | total (s) "
         "| median (ms) | max (ms) | worst residual |",
         "|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        L.append(f"| {r['instance']} | {r.get('m', '')} | {r['backend']} "
                 f"| {r.get('form', 'direct')} | {r['status']} "
                 f"{r.get('error', '')} | {r.get('success', '')} / {r.get('qps', '')} "
                 f"| {r.get('found', '')} | {r.get('total_seconds', 0):.3f} "
                 f"| {r.get('median_ms') or 0:.2f} | {r.get('max_ms') or 0:.1f} "
                 f"| {r.get('worst_residual', float('nan')):.1e} |")
    L += ["", "## Fastest backends (every QP solved to 1e-7)", ""]
    for inst in dict.fromkeys(r["instance"] for r in rows):
        ok = sorted((r for r in rows if r["instance"] == inst and r["status"] == "ok"
                     and r.get("qps") and r.get("success") == r.get("qps")),
                    key=lambda r: r["total_seconds"])
        if ok:
            L.append(f"- {inst}: " + ", ".join(
                f"{r['backend']} ({r.get('form', 'direct')}) {r['total_seconds']:.3g} s"
                for r in ok[:4]))
    L += ["", WHY]
    (out / "qp_replay.md").write_text("\n".join(L) + "\n")
    write_csv(rows, out / "qp_replay.csv")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--time-limit", type=positive_seconds, default=600.0)
    p.add_argument("--instances", default=",".join(INSTANCES))
    p.add_argument("--max-qps", type=int, default=None,
                   help="replay only the first K QPs of each run (large instances)")
    p.add_argument("--backends", default=None,
                   help="comma-separated QP backends (default: every installed one)")
    p.add_argument("--forms", default=",".join(FORMS),
                   help="QP forms: direct (as recorded), rowsum (row sums eliminated)")
    p.add_argument("-q", "--quiet", action="store_true")


def _run(args) -> int:
    forms = tuple(args.forms.split(","))
    bad = set(forms) - set(FORMS)
    if bad:
        from meetingtime import InvalidOptionError

        raise InvalidOptionError(f"unknown QP form(s) {sorted(bad)}; use {list(FORMS)}")
    backends = tuple(args.backends.split(",")) if args.backends else None
    if backends:
        from meetingtime.solvers.qp import get_backend

        for b in backends:
            get_backend(b)  # unknown or not installed: a clear error before any run
    rows = run_qp_replay(tuple(args.instances.split(",")), args.time_limit, not args.quiet,
                         args.max_qps, forms, backends)
    write_report(rows, args.out, args.time_limit, args.max_qps, forms)
    print(f"report: {args.out / 'qp_replay.md'}")
    return 0
