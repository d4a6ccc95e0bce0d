"""``meetingtime bench bounds``: lower bounds and global certificates for a suite's instances.

For every design instance the incumbent is the best verified chain of the store (the runs
of ``bench run``), or an SQP multistart if there is none. Each bound method runs in its own
process with a wall-clock limit; its result goes to the store's ``bounds`` table, and the
``known`` table keeps the best lower bound per instance with ``certified`` set when the
relative gap to the incumbent's verified objective is <= 1e-4. ``bench report`` then shows
the bounds beside the best known objectives, and uses a certified optimum as the best known.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ._report import positive_seconds
from .environment import machine_info
from .isolate import forkserver_context, run_isolated
from .kinds import build_problem
from .store import ResultStore
from .suites import load_suite

__all__ = ["run_bounds"]

DEFAULT_METHODS = ("union", "hunter", "mccormick", "rlt", "rlt-obbt", "shor", "scip")


def _job(instance: dict, method: str, P0, time_limit: float) -> dict:
    from meetingtime.relaxations.bounds import lower_bound

    prob = build_problem(instance)
    res = lower_bound(prob, method, incumbent=P0, time_limit=time_limit)
    return {"lower_bound": res.lower_bound, "upper_bound": res.upper_bound, "gap": res.gap,
            "certified": res.certified, "bound_status": res.status,
            "bound_seconds": res.seconds, "details": res.details}


def _incumbent(instance: dict):
    from meetingtime.solvers import design_pursuer

    prob = build_problem(instance)
    return {"P": design_pursuer(prob, method="sqp", qp_solver="daqp", starts=4).P}


def run_bounds(suite_name: str, results: Path, methods=DEFAULT_METHODS, time_limit=600.0,
               instances=None, progress=True, rerun=False) -> list[dict]:
    suite = load_suite(suite_name)
    if instances:
        suite = suite.select(instances)
    ctx = forkserver_context()
    out = []
    with ResultStore(results) as store:
        done = {(r[0], r[1]) for r in store._con.execute(
            "SELECT instance, method FROM bounds WHERE suite = ?", (suite.name,))}
        for inst in suite.instances:
            P0, _ = store.best_chain(suite.name, inst.name)
            if P0 is None:
                r = run_isolated(_incumbent, inst.to_dict(), time_limit=600, context=ctx)
                P0 = r.get("P")
            for method in methods:
                if (inst.name, method) in done and not rerun:
                    continue
                r = run_isolated(_job, inst.to_dict(), method, P0, time_limit,
                                 time_limit=time_limit + min(30.0, 2.0 + time_limit),
                                 context=ctx)
                status = r["status"] if r["status"] != "ok" else r["bound_status"]
                row = {"suite": suite.name, "instance": inst.name, "method": method,
                       "status": status, "lower_bound": r.get("lower_bound"),
                       "upper_bound": r.get("upper_bound"), "gap": r.get("gap"),
                       "certified": r.get("certified", False),
                       "seconds": r.get("bound_seconds", r["wall_seconds"]),
                       "details_json": {**(r.get("details") or {}),
                                        "error": r.get("error", "")},
                       "commit_id": machine_info()["commit"]}
                store.put_bound(row)
                out.append(row)
                if progress:
                    lb, gap = row["lower_bound"], row["gap"]
                    lbs = "none" if lb is None else f"{lb:.10g}"
                    gaps = "none" if gap is None else f"{gap:.1e}"
                    print(f"{inst.name:18s} {method:10s} {str(status)[:28]:28s} lb {lbs}  "
                          f"gap {gaps}  {row['seconds']:.2f} s", flush=True)
            _update_known(store, suite.name, inst.name)
    return out


def _update_known(store: ResultStore, suite: str, instance: str) -> None:
    rows = store._con.execute("SELECT method, lower_bound, upper_bound, certified, status FROM "
                              "bounds WHERE suite = ? AND instance = ?", (suite, instance)
                              ).fetchall()
    good = [r for r in rows if r[1] is not None and np.isfinite(r[1])
            and "numerical error" not in (r[4] or "")]
    if not good:
        return
    best = max(good, key=lambda r: r[1])
    ub = min((r[2] for r in rows if r[2] is not None), default=None)
    certified = any(r[3] for r in good)
    src = ", ".join(sorted({r[0] for r in good if r[3]})) if certified else best[0]
    store.set_known(suite, instance, lower_bound=float(best[1]), upper_bound=ub,
                    certified=certified, source=src)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default="paper")
    p.add_argument("--results", type=Path, default=Path("bench/results"))
    p.add_argument("--methods", default=",".join(DEFAULT_METHODS))
    p.add_argument("--instances", default=None)
    p.add_argument("--time-limit", type=positive_seconds, default=600.0,
                   help="seconds per bound run")
    p.add_argument("--rerun", action="store_true")
    p.add_argument("-q", "--quiet", action="store_true")


def _run(args) -> int:
    rows = run_bounds(args.suite, args.results, tuple(args.methods.split(",")),
                      args.time_limit, args.instances.split(",") if args.instances else None,
                      not args.quiet, args.rerun)
    cert = sum(bool(r["certified"]) for r in rows)
    print(f"{len(rows)} bound runs ({cert} certify their instance); store: "
          f"{args.results}; run `meetingtime bench report` for the table")
    return 0
