"""``meetingtime bench design``: our SQP against the peers, side by side, same start.

Grids ``k x k`` against the RW evader with ``π_p = π_e`` (the paper's convention).  Every
method starts from the same point (the max-entropy chain with 5 % of a seeded random
chain mixed in, ``starting_points(problem, 1)``) and runs in its own process with a
wall-clock limit (:mod:`bench.isolate`); a method that exceeds it is recorded as
``timeout``.  The best known value per instance is the best verified objective of any run
(plus an SQP multistart run), and each run's relative gap to it is reported.  A run whose
chain fails the independent feasibility check (``feasible`` = no) does not count towards the
best known value: a lower objective there comes from the infeasibility.
"""

from __future__ import annotations

import argparse
import csv
from datetime import UTC, datetime
from pathlib import Path

from ._report import (
    best_known_values,
    commit,
    grid_sides,
    invocation,
    machine,
    positive_int,
    positive_seconds,
    write_csv,
)
from .isolate import run_isolated
from .kinds import warm_up

__all__ = ["run_design"]

# (method, qp_solver, largest grid side it is run at)
PLAN = (
    ("sqp", "daqp", 20), ("sqp", "osqp", 6), ("sqp", "piqp", 8), ("sqp", "proxqp", 8),
    ("sqp-lbfgs", "piqp", 30),
    ("slsqp", "", 20), ("ipopt", "", 10), ("trust-constr", "", 5), ("mirror", "", 6),
    ("slsqp-fd", "", 6), ("ipopt-casadi", "", 5), ("trust-constr-fd", "", 3),
    ("slsqp-fd-matrix", "", 5), ("ipopt-casadi-matrix", "", 4),
)
SIDES = (3, 4, 5, 6, 8, 10, 20)
MULTISTART_PEER_SIDES = (8, 10)  # where one start lands SQP and SLSQP in different minima


def _job(k: int, method: str, qp_solver: str, starts: int, time_limit: float) -> dict:
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.problems import build_problem

    kw = {"qp_solver": qp_solver} if qp_solver else {}
    warm_up(method, **kw)
    prob = build_problem(f"grid:{k}x{k}", "rw")
    res = design_pursuer(prob, method=method, starts=starts, seed=0, tol=tolerance(k),
                         time_limit=time_limit, **kw)
    return {"objective": res.objective, "solver_status": res.status,
            "kkt": res.kkt_residual, "feasible": res.verification.feasible,
            "seconds": res.extras.get("total_seconds", res.wall_seconds),
            "eval_seconds": res.eval_seconds, "qp_seconds": res.qp_seconds,
            "iterations": res.iterations, "nfev": res.nfev, "ngev": res.ngev, "n": prob.n,
            "m": prob.m}


def tolerance(k: int) -> float:
    """KKT tolerance of every method on the ``k x k`` grid: 1e-8, and the issue's target
    1e-6 from 20 x 20 up."""
    return 1e-6 if k >= 20 else 1e-8


def _time_cell(r: dict) -> str:
    """The run's time; for repeated runs the median with the range."""
    t = f"{r.get('seconds', 0):.2f}"
    if int(r.get("repeats") or 1) > 1 and r.get("seconds_min") is not None:
        t += f" ({float(r['seconds_min']):.2f}–{float(r['seconds_max']):.2f}, {r['repeats']} runs)"
    return t


def _median_run(outs: list[dict]) -> dict:
    """Of repeated runs, the one with the median time (the machine is noisy), with the
    spread and the repeat count; a run that did not finish is kept as it is (a timeout or
    crash is not averaged away)."""
    if len(outs) == 1 or any(o["status"] != "ok" for o in outs):
        return next((o for o in outs if o["status"] != "ok"), outs[0]) | {"repeats": len(outs)}
    times = sorted(float(o["seconds"]) for o in outs)
    med = sorted(outs, key=lambda o: float(o["seconds"]))[(len(outs) - 1) // 2]
    return med | {"repeats": len(outs), "seconds_min": times[0], "seconds_max": times[-1]}


def run_design(sides=SIDES, time_limit: float = 600.0, progress: bool = True,
               methods=None, repeat: int = 1) -> list[dict]:
    rows = []
    for k in sides:
        plan = [(m, q, 1) for m, q, kmax in PLAN if k <= kmax]
        if k < 20:  # multistart, for the best known value (beyond the limit at 20 x 20)
            plan.append(("sqp", "daqp", 4))
        if k in MULTISTART_PEER_SIDES:  # the fair peer from the same 4 starts
            plan.append(("slsqp", "", 4))
        if methods:
            plan = [p for p in plan if p[0] in methods]
        for method, qp, starts in plan:
            outs = []
            for _ in range(repeat):  # a run that did not finish is not run again
                outs.append(run_isolated(_job, k, method, qp, starts, time_limit,
                                         time_limit=time_limit + 30))
                if outs[-1]["status"] != "ok" or outs[-1].get("solver_status") == "time_limit":
                    break
            out = _median_run(outs)
            row = {"grid": f"{k}x{k}", "method": method, "qp_solver": qp, "starts": starts,
                   "limit": time_limit, **out}
            if row["status"] == "timeout":
                row["seconds"] = row["wall_seconds"]
            rows.append(row)
            if progress:
                print(f"{row['grid']:6s} {method:16s} {qp:7s} x{starts} {row['status']:8s} "
                      f"{row.get('seconds', float('nan')):9.2f} s  "
                      f"{row.get('objective', float('nan')):.8g}", flush=True)
    return rows


def write_report(rows: list[dict], out: Path, time_limit: float,
                 command: str | None = None, merged: bool = False,
                 known: dict | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    best = dict(known or {})
    for r in rows:
        if r["status"] == "ok" and r.get("feasible"):
            best[r["grid"]] = min(best.get(r["grid"], float("inf")), r["objective"])
    L = ["# Pursuer design: our SQP against the peers", "",
         f"Generated by `{command or f'meetingtime bench design --out {out}'}`"
         f"{' (the rows of the --merge file kept where not rerun)' if merged else ''} on "
         f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
         f"Machine: {machine()}. Grid k x k vs the RW evader, pi_p = pi_e. One start "
         f"(the same for every method) unless `starts` says otherwise; limit {time_limit:g} s "
         "per run (timeouts are recorded, not dropped; with --repeat a run that did not "
         "finish in the limit is not run again). Objective recomputed by the core "
         "evaluator; gap = (objective - best known) / best known, the best known being the "
         "best verified objective of any run here" + (
             " or the --best value (" + ", ".join(f"{g} {v:.6f}" for g, v in known.items())
             + ", found elsewhere: by `meetingtime bench basins` or `bench hopping`, "
             "bench/results/basins.md and hopping.md, and at 20 x 20 by the long searches "
             "of bench/results/best_known_20x20/)"
             if known else "") + ". KKT tolerance 1e-8 "
         "(1e-6 from 20 x 20 up) for every method; BLAS threads as `design_pursuer` sets "
         "them (one up to n = 100). Each run is preceded, in its process, by an untimed "
         "warm-up solve of the 2 x 2 grid with the same method (imports and one-time library "
         "initialisation are not timed).", "",
         "Methods: `sqp` is ours (the QP backend named); the paper-literal peers evaluate the "
         "dense Kronecker formula of Theorem 1 — `slsqp-fd-matrix` (SciPy SLSQP, finite "
         "differences) and `ipopt-casadi-matrix` (IPOPT, CasADi's exact AD) take Problem 1 "
         "verbatim (all n² entries of P_p, p_ij = 0 off the graph as equality rows), "
         "`slsqp-fd`, `trust-constr-fd` and `ipopt-casadi` the same on the edge variables; "
         "the fair peers `slsqp`, `trust-constr` and `ipopt` get our adjoint gradient (and "
         "`ipopt` our exact Hessian). `sqp-lbfgs` is our SQP with the limited-memory model "
         "and sparse lifted QPs (`hessian=\"lbfgs\"`), the one run beyond 20 x 20. "
         "`mirror` is our entropic mirror descent. Every method "
         "has the same 2n - 1 independent equality rows.", "",
         "| grid | method | QP backend | starts | status | feasible | time (s) | eval (s) "
         "| QP (s) | objective | gap | KKT | iterations |",
         "|---|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        obj = r.get("objective")
        gap = (obj - best[r["grid"]]) / best[r["grid"]] if obj is not None and \
            r["grid"] in best else None
        st = r["status"] if r["status"] != "ok" else r.get("solver_status", "ok")
        if r["status"] == "crash" and r.get("error"):
            st += f": {str(r['error'])[:90]}"
        feas = "" if r["status"] != "ok" else ("yes" if r.get("feasible") else "**no**")
        L.append(f"| {r['grid']} | {r['method']} | {r['qp_solver']} | {r['starts']} | {st} "
                 f"| {feas} | {_time_cell(r)} | {r.get('eval_seconds', 0):.2f} "
                 f"| {r.get('qp_seconds', 0):.2f} | {'' if obj is None else f'{obj:.8f}'} "
                 f"| {'' if gap is None else f'{gap:.1e}'} "
                 f"| {'' if r.get('kkt') is None else format(r['kkt'], '.1e')} "
                 f"| {r.get('iterations', '')} |")
    other = [r for r in rows if r.get("limit") not in (None, time_limit)]
    if other:
        L += ["", "Runs with another time limit (from a --merge file): " + "; ".join(
            f"{r['grid']} {r['method']} x{r['starts']}: {float(r['limit']):g} s" for r in other)
            + "."]
    by = {(r["grid"], r["method"], r["qp_solver"], r["starts"]): r for r in rows}
    L += ["", "## Speed-ups of SQP (daqp, one start), time ratio peer / SQP", ""]
    L += _speedups(by, rows, 1, PEERS, time_limit)
    L += ["", "## Speed-ups of SQP with the limited-memory model (`sqp-lbfgs`, piqp, one start), "
          "time ratio peer / ours", ""]
    L += _speedups(by, rows, 1, ("sqp", *PEERS), time_limit, ours_key=("sqp-lbfgs", "piqp"))
    L += ["", "## With 4 starts (the same 4 for both): SQP (daqp) against SLSQP with our "
          "gradient, best of 4, time ratio peer / SQP", ""]
    L += _speedups(by, rows, 4, ("slsqp",), time_limit)
    (out / "design.md").write_text("\n".join(L) + "\n")
    write_csv(rows, out / "design.csv")


PEERS = ("slsqp-fd-matrix", "ipopt-casadi-matrix", "slsqp-fd", "ipopt-casadi", "slsqp", "ipopt",
         "trust-constr")


def _speedups(by: dict, rows: list[dict], starts: int, peers, time_limit: float,
              ours_key: tuple[str, str] = ("sqp", "daqp")) -> list[str]:
    """One line per grid: each peer's time over ours (method and QP backend
    ``ours_key``), with a note where the objectives differ (a speed-up only counts at
    equal or better objective).  A peer ``sqp`` is SQP with ``daqp``."""
    out = []
    for grid in dict.fromkeys(r["grid"] for r in rows):
        ours = by.get((grid, *ours_key, starts))
        if not ours or ours["status"] != "ok":
            continue
        name = "SQP" if ours_key == ("sqp", "daqp") else f"{ours_key[0]} ({ours_key[1]})"
        parts = []
        for peer in peers:
            p = by.get((grid, peer, "daqp" if peer == "sqp" else "", starts))
            if not p:
                continue
            if p["status"] == "crash":
                parts.append(f"{peer} crashed")
                continue
            ratio = float(p.get("seconds") or time_limit) / max(float(ours["seconds"]), 1e-9)
            worse = p["status"] != "ok" or float(p.get("objective") or 1e300) > \
                float(ours["objective"]) * (1 + 1e-6)
            better = p["status"] == "ok" and float(p.get("objective") or 1e300) < \
                float(ours["objective"]) * (1 - 1e-6)
            tag = ">=" if p["status"] == "timeout" or \
                p.get("solver_status") == "time_limit" else ""
            note = (" (peer's objective worse)" if worse else
                    f" (**{name}'s objective worse**: not a like-for-like speed-up)" if better
                    else "")
            parts.append(f"{peer} {tag}{ratio:.1f}x{note}")
        if parts:
            out.append(f"- {grid}: {name} {ours['seconds']:.2f} s; " + "; ".join(parts))
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--time-limit", type=positive_seconds, default=600.0)
    p.add_argument("--sides", type=grid_sides, default=SIDES)
    p.add_argument("--methods", default=None, help="comma-separated subset of the plan")
    p.add_argument("--merge", default=None,
                   help="design.csv of an earlier run: its rows are kept unless rerun here")
    p.add_argument("--repeat", type=positive_int, default=1,
                   help="run each job this many times and keep the median time")
    p.add_argument("--best", type=best_known_values, default={},
                   help="best known values found elsewhere, e.g. '10x10=116.253475'")
    p.add_argument("-q", "--quiet", action="store_true")


def _load_csv(path: Path) -> list[dict]:
    rows = []
    with Path(path).open() as fh:
        for r in csv.DictReader(fh):
            out = {}
            for k, v in r.items():
                if v in ("", None):
                    if k in ("qp_solver", "error", "solver_status"):
                        out[k] = ""
                    continue
                try:
                    out[k] = int(v) if k in ("starts", "iterations", "nfev", "ngev", "n",
                                             "m", "repeats") \
                        else float(v) if k not in ("grid", "method", "qp_solver", "status",
                                                   "solver_status", "error", "feasible") else v
                except ValueError:
                    out[k] = v
            out["feasible"] = out.get("feasible") == "True"
            rows.append(out)
    return rows


def _run(args) -> int:
    methods = set(args.methods.split(",")) if args.methods else None
    rows = run_design(args.sides, args.time_limit,
                      not args.quiet, methods, args.repeat)
    if args.merge:  # write the CSV of this run first, so nothing is lost if the merge fails
        write_report(rows, args.out / "partial", args.time_limit)
        key = lambda r: (r["grid"], r["method"], r.get("qp_solver") or "", int(r["starts"]))  # noqa: E731
        new = {key(r) for r in rows}
        old = [r for r in _load_csv(args.merge) if key(r) not in new]
        rows = sorted(old + rows, key=lambda r: int(r["grid"].split("x")[0]))
    cmd = invocation("design")
    known = args.best
    write_report(rows, args.out, args.time_limit, command=cmd, merged=bool(args.merge),
                 known=known)
    print(f"report: {args.out / 'design.md'}")
    return 0
