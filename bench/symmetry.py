r"""``meetingtime bench symmetry``: local solves from symmetric starts and in fixed subspaces.

The objective is invariant under the landscape symmetries of :mod:`meetingtime.symmetry`
(graph automorphisms fixing the evader, composed or not with time reversal).  On each grid,
from the same ``N`` random feasible chains (``problem.random_feasible(s)``, ``s < N``), SQP
(daqp) runs

* ``whole``: on the whole problem from the chain itself;
* ``start C``: on the whole problem from the chain symmetrized by the class representative
  ``C`` (``(x + T x) / 2``);
* ``restricted C``: on the fixed subspace of ``C`` only (``symmetry=C``), then on the whole
  problem from the restricted minimum (a first-order point of the whole problem, so the
  second solve usually stops at once; it can only go lower).

Each configuration runs in its own process (untimed 2 x 2 warm-up) with all its starts; the
report gives, per configuration, the distribution of the minima, the hits (within ``1e-6``
of ``F*``, the best of any run or ``--best``) and the mean time per start.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

from ._report import (
    commit,
    machine,
    read_start_rows,
    run_row,
    run_sweep,
    start_rows,
    start_sweep_arguments,
    write_csv,
)
from .isolate import forkserver_context
from .kinds import warm_up

__all__ = ["run_symmetry", "summarise"]

RTOL = 1e-6
FIXED_TOL = 1e-5  # a minimum within this of T x (max norm) counts as fixed by T
CSV_KEYS = ["grid", "mode", "symmetry", "index", "status", "objective", "restricted",
            "kkt", "feasible", "asymmetry", "seconds", "iterations", "fixed_by",
            "wall_seconds", "error"]


def _job(k: int, mode: str, name: str, n_starts: int) -> dict:
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.problems import build_problem

    from meetingtime.symmetry import (
        class_members,
        landscape_symmetries,
        relabellings,
        symmetry_classes,
    )

    warm_up("sqp", qp_solver="daqp")
    prob = build_problem(f"grid:{k}x{k}", "rw")
    syms, group = landscape_symmetries(prob), relabellings(prob)
    classes = symmetry_classes(prob, syms, group=group)
    members = {c.name: class_members(prob, c, syms, group=group) for c in classes}
    sym = {c.name: c for c in classes}.get(name) if name else None
    out = []
    for s in range(n_starts):
        t = time.perf_counter()
        x = prob.random_feasible(s)
        restricted = math.nan
        if mode == "start":
            x = sym.symmetrize(x)
        if mode == "restricted":
            r0 = design_pursuer(prob, method="sqp", qp_solver="daqp", x0=x, tol=1e-8,
                                symmetry=sym)
            restricted, x = r0.objective, prob.from_matrix(r0.P)
        res = design_pursuer(prob, method="sqp", qp_solver="daqp", x0=x, tol=1e-8)
        xr = prob.from_matrix(res.P)
        out.append({"index": s, "objective": res.objective, "restricted": restricted,
                    "kkt": res.kkt_residual, "feasible": res.verification.feasible,
                    "asymmetry": sym.asymmetry(xr) if sym is not None else math.nan,
                    # which classes fix the minimum (a conjugate of each may fix it instead)
                    "fixed_by": ";".join(
                        f"{c}:{min(t.asymmetry(xr) for t in ms):.1e}"
                        for c, ms in members.items()),
                    "seconds": time.perf_counter() - t, "iterations": res.iterations})
    return {"starts": out}


def run_symmetry(sides=(8, 10), n_starts: int = 16, workers: int = 1,
                 progress: bool = True, checkpoint: Path | None = None) -> list[dict]:
    """One row per (grid, configuration, start)."""
    from meetingtime.solvers.problems import build_problem

    from meetingtime.symmetry import symmetry_classes

    ctx = forkserver_context()
    jobs = []
    for k in sides:
        names = [c.name for c in symmetry_classes(build_problem(f"grid:{k}x{k}", "rw"))]
        jobs += [(k, "whole", "")] + [(k, mode, c) for c in names
                                      for mode in ("start", "restricted")]
    rows: list[dict] = []
    done: list[dict] = []

    def one(job):
        k, mode, name = job
        row = run_row(_job, k, mode, name, n_starts,
                      key={"grid": f"{k}x{k}", "mode": mode, "symmetry": name},
                      time_limit=120 * n_starts + 60, context=ctx, rows=done)
        new = start_rows(row, {"grid": row["grid"], "mode": mode, "symmetry": name})
        rows.extend(new)
        if checkpoint is not None:
            write_csv(rows, checkpoint, keys=CSV_KEYS)
        if progress:
            best = min((r["objective"] for r in new if r.get("objective") is not None),
                       default=math.nan)
            print(f"{row['grid']:6s} {mode:10s} {name:14s} {row['status']:7s} "
                  f"best {best:.8f}", flush=True)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(one, jobs))
    order = {(f"{k}x{k}", m, c): i for i, (k, m, c) in enumerate(jobs)}
    return sorted(rows, key=lambda r: (order[(r["grid"], r["mode"], r["symmetry"])],
                                       r["index"] if r["index"] != "" else -1))


def summarise(rows: list[dict], best: dict[str, float] | None = None) -> list[dict]:
    """Per (grid, configuration): hits to ``F*``, best/median/worst, mean seconds."""
    fstar = dict(best or {})
    for r in rows:
        if r["status"] == "ok" and r.get("feasible"):
            fstar[r["grid"]] = min(fstar.get(r["grid"], math.inf), r["objective"])
    out = []
    for key in dict.fromkeys((r["grid"], r["mode"], r["symmetry"]) for r in rows):
        rs = [r for r in rows if (r["grid"], r["mode"], r["symmetry"]) == key]
        ok = [r for r in rs if r["status"] == "ok" and r.get("feasible")]
        objs = sorted(r["objective"] for r in ok)
        F = fstar[key[0]]
        out.append({
            "grid": key[0], "mode": key[1], "symmetry": key[2], "runs": len(rs),
            "failed": len(rs) - len(ok), "fstar": F,
            "hits": sum(o <= F * (1 + RTOL) for o in objs),
            "best": objs[0] if objs else math.nan,
            "median": statistics.median(objs) if objs else math.nan,
            "worst": objs[-1] if objs else math.nan,
            "distinct": len({round(o, 6) for o in objs}),
            "seconds": statistics.fmean(r["seconds"] for r in ok) if ok else math.nan,
            "asymmetry": max((r["asymmetry"] for r in ok if not math.isnan(r["asymmetry"])),
                             default=math.nan),
        })
    return out


def write_report(rows: list[dict], out: Path, n_starts: int, workers: int,
                 command: str | None = None, best: dict | None = None) -> None:
    write_csv(rows, out / "symmetry.csv", keys=CSV_KEYS)
    summ = summarise(rows, best)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    L = ["# Symmetric starts and fixed-subspace searches", "",
         f"Generated by `{command or 'meetingtime bench symmetry'}` on {stamp}, commit "
         f"`{commit()}`.",
         f"Machine: {machine()}; {workers} configuration(s) at a time, each in its own "
         "process. Grid k x k vs the RW evader, pi_p = pi_e, SQP (daqp), KKT tolerance 1e-8. "
         f"Every configuration starts from the same {n_starts} random feasible chains "
         "(`problem.random_feasible(s)`). `whole`: SQP on the whole problem from the chain; "
         "`start C`: from the chain symmetrized by the symmetry class C "
         "(`meetingtime.symmetry.symmetry_classes`: `gJ` an automorphism of the grid, "
         "`+reversal` composed with time reversal, `reversal` alone); `restricted C`: SQP "
         "on the subspace fixed by C (`design_pursuer(..., symmetry=C)`), then on the whole "
         "problem from that minimum. Objectives are the whole problem's, recomputed by the "
         "core evaluator; a hit is within 1e-6 of F* (the best of any run here or the "
         "--best value). `asymmetry` is max |x - T x| of the final chains (0 up to rounding: "
         "the whole-problem solve kept the symmetry). Time per start includes both solves.",
         "",
         "| grid | F* | configuration | runs | hits | best | median | worst | distinct "
         "minima | final asymmetry | mean time per start (s) |",
         "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in summ:
        conf = s["mode"] if not s["symmetry"] else f"{s['mode']} {s['symmetry']}"
        asym = f"{s['asymmetry']:.1e}" if s["mode"] != "whole" and \
            not math.isnan(s["asymmetry"]) else ""
        L.append(f"| {s['grid']} | {s['fstar']:.6f} | {conf} | {s['runs']}"
                 f"{' (' + str(s['failed']) + ' failed)' if s['failed'] else ''} | "
                 f"{s['hits']} | {s['best']:.6f} | {s['median']:.6f} | {s['worst']:.6f} | "
                 f"{s['distinct']} | {asym} | {s['seconds']:.2f} |")
    L += ["", "## Which symmetry classes fix the best minimum found", ""]
    for grid in dict.fromkeys(r["grid"] for r in rows):
        ok = [r for r in rows if r["grid"] == grid and r["status"] == "ok" and r.get("feasible")]
        if not ok:
            continue
        b = min(ok, key=lambda r: r["objective"])
        vals = dict(p.split(":") for p in (b.get("fixed_by") or "").split(";") if p)
        fixed = [f"{c} ({float(v):.0e})" for c, v in vals.items() if float(v) <= FIXED_TOL]
        conf = b["mode"] if not b["symmetry"] else f"{b['mode']} {b['symmetry']}"
        L.append(f"- {grid}: {b['objective']:.8f} (`{conf}`, start {b['index']}): fixed by "
                 + (", ".join(fixed) if fixed else "no class")
                 + " (in parentheses the smallest max |x - T x| over the class's members; "
                 f"fixed: <= {FIXED_TOL:g}, entries of P_p lie in [0, 1])")
    (out / "symmetry.md").write_text("\n".join(L) + "\n")


def load_rows(path) -> list[dict]:
    return read_start_rows(path, {"objective", "restricted", "kkt", "asymmetry", "seconds",
                                  "wall_seconds"})


def add_arguments(p: argparse.ArgumentParser) -> None:
    start_sweep_arguments(p, "symmetry", starts=16, sides=(8, 10))


def _run(args) -> int:
    return run_sweep(
        args, "symmetry",
        lambda checkpoint: run_symmetry(args.sides, args.starts, args.workers, not args.quiet,
                                        checkpoint=checkpoint),
        lambda rows, cmd: write_report(rows, args.out, args.starts, args.workers,
                                       command=cmd, best=args.best),
        load_rows)
