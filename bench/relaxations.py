"""``meetingtime bench relaxations``: the convex special cases across sizes and solvers.

* max-entropy evader: Sinkhorn balancing vs each exponential-cone solver (CLARABEL, SCS,
  ECOS) on grids and random geometric graphs; time, entropy gap to balancing, row-sum and
  stationarity residuals of the solver's raw answer;
* Kemeny SDP over reversible chains: each SDP solver (CLARABEL, SCS, CVXOPT) on grids of
  growing size until it times out or fails (the report says which and why);
* best reversible pursuer vs the RW evader: the SDP against mirror descent.

Every run executes in its own process with a wall-clock limit (:mod:`bench.isolate`).
"""

from __future__ import annotations

import argparse
from datetime import UTC, datetime
from pathlib import Path

from ._report import commit, machine, positive_seconds, write_csv
from .isolate import run_isolated

__all__ = ["run_relaxations"]

ENTROPY_GRAPHS = [f"grid:{k}x{k}" for k in (3, 5, 10, 20, 30)] + [
    f"rgg:{n}::0" for n in (50, 100, 200, 500, 1000)]
KEMENY_GRAPHS = [f"grid:{k}x{k}" for k in (3, 4, 6, 8, 10, 15, 20)]
PURSUER_GRAPHS = [f"grid:{k}x{k}" for k in (3, 4, 5, 6, 8, 10, 15, 20)]


def _graph(spec: str):
    from meetingtime.graphs import parse_graph, random_geometric

    if spec.startswith("rgg:") and spec.endswith("::0"):
        return random_geometric(int(spec[4:-3]), seed=0)
    return parse_graph(spec)


def _entropy_job(spec: str, method: str, solver: str) -> dict:
    import time

    from meetingtime.relaxations import max_entropy_chain

    A = _graph(spec)
    t = time.perf_counter()
    r = max_entropy_chain(A, method=method, solver=solver)
    return {"seconds": time.perf_counter() - t, "objective": r.objective,
            "solver_status": r.status,
            "row_sum": r.residuals["row_sum"], "stationarity": r.residuals["stationarity"],
            "n": int(A.shape[0]), "edges": int(A.sum())}


def _kemeny_job(spec: str, solver: str) -> dict:
    import time

    from meetingtime.relaxations import min_kemeny_reversible

    A = _graph(spec)
    t = time.perf_counter()
    r = min_kemeny_reversible(A, solver=solver)
    return {"seconds": time.perf_counter() - t, "objective": r.objective,
            "solver_objective": r.solver_objective, "solver_status": r.status,
            "row_sum": r.residuals["row_sum"], "n": int(A.shape[0])}


def _pursuer_job(spec: str, method: str) -> dict:
    import time

    import numpy as np
    from meetingtime.relaxations import best_reversible_pursuer

    import meetingtime as mt

    A = _graph(spec)
    P_e = mt.random_walk(A)
    pi_e = mt.stationary_distribution(P_e)
    u = np.full(A.shape[0], 1 / A.shape[0])
    t = time.perf_counter()
    r = best_reversible_pursuer(A, P_e, pi_e, u, method=method)
    return {"seconds": time.perf_counter() - t, "objective": r.objective,
            "solver_status": r.status, "iterations": r.iterations, "n": int(A.shape[0])}


def run_relaxations(time_limit: float = 300.0, quick: bool = False, progress: bool = True):
    ent, kem, pur = [], [], []
    egraphs = ENTROPY_GRAPHS[:3] if quick else ENTROPY_GRAPHS
    for spec in egraphs:
        for method, solver in (("balancing", "-"), ("cvxpy", "CLARABEL"), ("cvxpy", "SCS"),
                               ("cvxpy", "ECOS")):
            row = {"graph": spec, "method": method, "solver": solver,
                   **run_isolated(_entropy_job, spec, method, solver, time_limit=time_limit)}
            ent.append(row)
            _say(progress, "entropy", row)
    for solver in ("CLARABEL", "SCS", "CVXOPT"):
        for spec in KEMENY_GRAPHS[:3] if quick else KEMENY_GRAPHS:
            row = {"graph": spec, "solver": solver,
                   **run_isolated(_kemeny_job, spec, solver, time_limit=time_limit)}
            kem.append(row)
            _say(progress, "kemeny", row)
            if row["status"] != "ok":
                break  # larger grids will not do better
    for method in ("sdp", "mirror"):
        for spec in PURSUER_GRAPHS[:2] if quick else PURSUER_GRAPHS:
            row = {"graph": spec, "method": method,
                   **run_isolated(_pursuer_job, spec, method, time_limit=time_limit)}
            pur.append(row)
            _say(progress, "pursuer", row)
            if row["status"] != "ok":
                break
    return ent, kem, pur


def _say(progress, what, row):
    if progress:
        print(f"{what:8s} {row['graph']:12s} {row.get('method', ''):9s} {row.get('solver', ''):9s}"
              f" {row['status']:8s} {row.get('wall_seconds', 0):8.2f} s", flush=True)


def _f(row, key, spec):
    v = row.get(key)
    return "" if v is None else format(v, spec)


def write_report(ent, kem, pur, out: Path, time_limit: float) -> None:
    import cvxpy

    out.mkdir(parents=True, exist_ok=True)
    best = {r["graph"]: r["objective"] for r in ent
            if r["method"] == "balancing" and r["status"] == "ok"}
    L = [
        "# Convex special cases: methods and solvers across sizes", "",
        f"Generated by `meetingtime bench relaxations --out {out}` on "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
        f"Machine: {machine()}; cvxpy {cvxpy.__version__}. Each run in its own process, "
        f"limit {time_limit:g} s. `rgg:N` is `random_geometric(N, seed=0)` "
        "(radius sqrt(2 log N / N)).", "",
        "## Maximum-entropy evader (uniform pi)", "",
        "Gap: balancing's entropy rate minus the solver's (recomputed from the cleaned chain). "
        "Residuals are those of the solver's raw answer.", "",
        "| graph | n | edges | method | solver | status | time (s) | entropy gap | row-sum res "
        "| stationarity res |",
        "|---|---:|---:|---|---|---|---:|---:|---:|---:|",
    ]
    for r in ent:
        gap = (best[r["graph"]] - r["objective"]) if r.get("objective") is not None and \
            r["graph"] in best else None
        status = r["status"] if r["status"] != "ok" else r.get("solver_status", "ok")
        L.append(f"| {r['graph']} | {r.get('n', '')} | {r.get('edges', '')} | {r['method']} | "
                 f"{r['solver']} | {status} {r.get('error', '')} | {_f(r, 'seconds', '.3f')} | "
                 f"{'' if gap is None else format(gap, '.1e')} | {_f(r, 'row_sum', '.1e')} | "
                 f"{_f(r, 'stationarity', '.1e')} |")
    L += ["", "## Kemeny SDP over reversible chains (uniform pi)", "",
          "Each solver runs on growing grids until it fails or times out (then stops).", "",
          "| graph | n | solver | status | time (s) | Kemeny (recomputed) | solver's value "
          "| row-sum res |", "|---|---:|---|---|---:|---:|---:|---:|"]
    for r in kem:
        L.append(f"| {r['graph']} | {r.get('n', '')} | {r['solver']} | {r['status']} "
                 f"{r.get('error', '')} | {_f(r, 'seconds', '.2f')} | {_f(r, 'objective', '.8f')} "
                 f"| {_f(r, 'solver_objective', '.8f')} | {_f(r, 'row_sum', '.1e')} |")
    L += ["", "## Best reversible pursuer vs the RW evader (uniform pi_p)", "",
          "| graph | n | method | status | time (s) | mean meeting time | iterations |",
          "|---|---:|---|---|---:|---:|---:|"]
    for r in pur:
        L.append(f"| {r['graph']} | {r.get('n', '')} | {r['method']} | {r['status']} "
                 f"{r.get('error', '')} | {_f(r, 'seconds', '.2f')} | {_f(r, 'objective', '.6f')} "
                 f"| {r.get('iterations', '')} |")
    (out / "relaxations.md").write_text("\n".join(L) + "\n")
    for name, rows in (("relaxations_entropy", ent), ("relaxations_kemeny", kem),
                       ("relaxations_pursuer", pur)):
        write_csv(rows, out / f"{name}.csv")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--time-limit", type=positive_seconds, default=300.0)
    p.add_argument("--quick", action="store_true", help="small sizes only")
    p.add_argument("-q", "--quiet", action="store_true")


def _run(args) -> int:
    ent, kem, pur = run_relaxations(args.time_limit, args.quick, not args.quiet)
    write_report(ent, kem, pur, args.out, args.time_limit)
    print(f"report: {args.out / 'relaxations.md'}")
    return 0
