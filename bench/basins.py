r"""``meetingtime bench basins``: local minima and the expected time to the best known value.

Problem 1 is nonconvex and, on grids from 6 x 6 up, has many local minima: which one a
local method reaches from one start is a property of the start *and* of the method's path,
so a one-start comparison is a coin flip.  This benchmark runs every method from the same
``N`` starts (:func:`solvers.starting_points` with seed 0: the max-entropy chain, the
evader's reversal, the best reversible pursuer, then seeded random chains; a structured
start equal to an earlier one is left out), each start in
its own process (forked from a preloaded server, :mod:`bench.isolate`) with a wall-clock
limit, and reports

* the distribution of the local minima each method reaches (best, quartiles, worst);
* the success rate ``s``: the share of starts that reach the best known value ``F*``
  within ``1e-6`` relative (``F*`` = the best verified objective of any run here, or the
  ``--best`` value given);
* the *expected running time* to ``F*`` (COCO/BBOB's ERT, Hansen et al. 2012, "COCO:
  performance assessment"): the time of all runs, successful or not, over the number of
  successes, i.e. the expected wall time of independent restarts until one reaches ``F*``:

      ERT = (Σ_runs t_run) / #successes   (∞ if no run succeeds).

  An ERT ratio between two methods is a speed-up at equal objective that does not depend on
  which basin one particular start happens to lie in.

``sqp-no-backoff`` is our SQP with ``curvature_backoff=1`` (:func:`solvers.sqp.solve`): the
ablation that shows what the model backoff after over-performing steps buys.
``sqp-lbfgs`` (piqp) is the same SQP with the limited-memory model and sparse lifted QPs:
3.8x and 5.3x faster than the dense model from the first two starts at 20 x 20
(``bench/results/basins_lbfgs_20x20/basins.md``).
"""

from __future__ import annotations

import argparse
import math
import statistics
from datetime import UTC, datetime
from pathlib import Path

from ._report import (
    add_report_arguments,
    commit,
    grid_sides,
    invocation,
    machine,
    missing_csv,
    positive_int,
    positive_seconds,
    run_row,
    write_csv,
)
from .design import tolerance
from .isolate import forkserver_context
from .kinds import warm_up

__all__ = ["ert", "run_basins", "summarise"]

# (method, qp_solver, largest grid side it is run at; SLSQP takes 717 s per start at 20 x 20)
PLAN = (("sqp", "daqp", 20), ("sqp-no-backoff", "daqp", 20), ("sqp-lbfgs", "piqp", 20),
        ("slsqp", "", 10), ("ipopt", "", 8), ("sqp-lbfgs@annuli", "piqp", 30),
        ("sqp-lbfgs@folded", "piqp", 30))
# ``method@name``: from the chains of the start library ``name`` (solvers.patterns) instead
# of ``solvers.starting_points``, as many runs as the library has chains (at most --starts)
# ablations: a plan name -> (design_pursuer method, its options)
SIDES = (6, 8, 10)
RTOL = 1e-6
RTOL_LOOSE = 1e-2  # a second, looser target (COCO reports several): within 1 % of F*


def _job(k: int, method: str, qp_solver: str, n_starts: int, index: int,
         time_limit: float) -> dict:
    from meetingtime.solvers import design_pursuer, starting_points
    from meetingtime.solvers.patterns import pattern_starts
    from meetingtime.solvers.problems import build_problem

    from .hopping import VARIANTS, patterns_of

    method, patterns = patterns_of(method)
    method, options = VARIANTS.get(method, (method, {}))
    kw = {"qp_solver": qp_solver, **options} if qp_solver else dict(options)
    warm_up(method, **kw)
    prob = build_problem(f"grid:{k}x{k}", "rw")
    label, x0 = (pattern_starts(prob, patterns) if patterns else
                 starting_points(prob, n_starts, seed=0))[index]
    res = design_pursuer(prob, method=method, x0=x0, starts=1, tol=tolerance(k),
                         time_limit=time_limit, **kw)
    return {"start": label, "objective": res.objective, "solver_status": res.status,
            "kkt": res.kkt_residual, "feasible": res.verification.feasible,
            "seconds": res.wall_seconds, "iterations": res.iterations}


CSV_KEYS = ["grid", "method", "qp_solver", "index", "start", "status", "solver_status",
            "feasible", "objective", "kkt", "seconds", "iterations", "wall_seconds", "error"]


def run_basins(sides=SIDES, n_starts: int = 20, time_limit: float = 120.0,
               progress: bool = True, methods=None, checkpoint: Path | None = None
               ) -> list[dict]:
    """Every method of :data:`PLAN` from each of the same ``n_starts`` starts; one row per
    run (a timeout or crash is a row too, with its wall time).  With ``checkpoint`` the rows
    so far are rewritten to that CSV after every run (nothing is lost if the sweep is
    stopped)."""
    ctx = forkserver_context()
    rows = []
    for k in sides:
        for method, qp, kmax in PLAN:
            if k > kmax or (methods and method not in methods):
                continue
            for i in range(_runs(k, method, n_starts)):
                row = run_row(_job, k, method, qp, n_starts, i, time_limit,
                              key={"grid": f"{k}x{k}", "method": method, "qp_solver": qp,
                                   "index": i},
                              time_limit=time_limit + 30, context=ctx, rows=rows,
                              checkpoint=checkpoint, csv_keys=CSV_KEYS)
                if progress:
                    print(f"{row['grid']:6s} {method:6s} {i:3d} {row.get('start', ''):16s} "
                          f"{row['status']:7s} {row.get('solver_status', ''):12s} "
                          f"{row['seconds']:8.2f} s {row.get('objective', math.nan):.8f}",
                          flush=True)
    return rows


def _runs(k: int, method: str, n_starts: int) -> int:
    """Runs of ``method`` on the ``k x k`` grid: ``n_starts``, at most the size of its start
    library (``method@name``)."""
    from meetingtime.solvers.patterns import pattern_starts
    from meetingtime.solvers.problems import build_problem

    from .hopping import patterns_of

    patterns = patterns_of(method)[1]
    if patterns is None:
        return n_starts
    return min(n_starts, len(pattern_starts(build_problem(f"grid:{k}x{k}", "rw"), patterns)))


def ert(seconds: list[float], success: list[bool]) -> float:
    """Expected running time to the target: total time of all runs / number of successes."""
    hits = sum(success)
    return sum(seconds) / hits if hits else math.inf


def _ok(r: dict) -> bool:
    return r["status"] == "ok" and bool(r.get("feasible")) and \
        math.isfinite(float(r.get("objective", math.inf)))


def summarise(rows: list[dict], best: dict | None = None) -> tuple[dict, list[dict]]:
    """``(best known per grid, one summary per (grid, method))``."""
    fstar = dict(best or {})
    for r in rows:
        if _ok(r):
            fstar[r["grid"]] = min(fstar.get(r["grid"], math.inf), float(r["objective"]))
    out = []
    for key in dict.fromkeys((r["grid"], r["method"], r["qp_solver"]) for r in rows):
        rs = [r for r in rows if (r["grid"], r["method"], r["qp_solver"]) == key]
        f = fstar[key[0]]
        succ = [_ok(r) and float(r["objective"]) <= f * (1 + RTOL) for r in rs]
        near = [_ok(r) and float(r["objective"]) <= f * (1 + RTOL_LOOSE) for r in rs]
        secs = [float(r["seconds"]) for r in rs]
        objs = sorted(float(r["objective"]) for r in rs if _ok(r))
        # "inclusive": the quartiles of the sample, inside [best, worst] (the default
        # "exclusive" method extrapolates past them for a few runs)
        q = (statistics.quantiles(objs, n=4, method="inclusive") if len(objs) >= 2
             else [objs[0]] * 3 if objs else [math.nan] * 3)
        out.append({"grid": key[0], "method": key[1], "qp_solver": key[2], "runs": len(rs),
                    "verified": len(objs), "successes": sum(succ),
                    "success_rate": sum(succ) / len(rs), "mean_seconds": statistics.fmean(secs),
                    "ert_seconds": ert(secs, succ), "successes_loose": sum(near),
                    "ert_loose_seconds": ert(secs, near),
                    "best": objs[0] if objs else math.nan, "q1": q[0], "median": q[1],
                    "q3": q[2], "worst": objs[-1] if objs else math.nan,
                    "distinct_minima": len({round(o, 5) for o in objs})})
    return fstar, out


def write_report(rows: list[dict], out: Path, time_limit: float, n_starts: int,
                 command: str | None = None, best: dict | None = None,
                 merged: bool = False) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "basins.csv", keys=CSV_KEYS)
    fstar, summ = summarise(rows, best)
    L = ["# Local minima and the expected time to the best known value", "",
         f"Generated by `{command or f'meetingtime bench basins --out {out}'}`"
         f"{' (the rows of the --merge file kept where not rerun)' if merged else ''} on "
         f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
         f"Machine: {machine()}. Grid k x k vs the RW evader, pi_p = pi_e. On each grid every "
         "method runs from the same starts, the first `runs` of `solvers.starting_points("
         f"problem, N, seed=0)` (N = {n_starts} in the last run; max-entropy chain, evader "
         "reversal, best reversible pursuer, then seeded random chains; a structured start equal "
         "to an earlier one is left out: for the RW evader the reversal is the max-entropy "
         "chain; `method@annuli`: the chains of the start library `annuli` instead, "
         "`solvers.patterns`, labelled by their band widths), each start in its "
         "own process with an untimed 2 x 2 warm-up; "
         "KKT tolerance 1e-8 (1e-6 from 20 x 20 up, as in design.md); "
         f"limit {time_limit:g} s per run. F* = the best verified "
         "objective of any run" + (" or the given --best value" if best else "") +
         f"; a run succeeds when its verified objective is within {RTOL:g} relative of F* "
         f"(and, the looser target, within {RTOL_LOOSE:g}). "
         "ERT (expected running time, COCO's measure) = total time of all runs / successes: "
         "the expected wall time of independent restarts until one reaches F*. "
         "`sqp-no-backoff`: our SQP with `curvature_backoff=1` (the ablation of the model "
         "backoff after steps that beat the model by 1.5x); `sqp-lbfgs`: our SQP with the "
         "limited-memory model and sparse lifted QPs (`hessian=\"lbfgs\"`).", "",
         "| grid | F* | method | QP backend | runs | verified | successes | mean time (s) | "
         "ERT (s) | within 1 % | ERT to 1 % (s) | best | 25 % | median | 75 % | worst | "
         "distinct minima |",
         "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in summ:
        L.append(f"| {s['grid']} | {fstar[s['grid']]:.6f} | {s['method']} | {s['qp_solver']} "
                 f"| {s['runs']} | {s['verified']} | {s['successes']} | "
                 f"{s['mean_seconds']:.2f} | {s['ert_seconds']:.2f} | {s['successes_loose']} | "
                 f"{s['ert_loose_seconds']:.2f} | {s['best']:.6f} | "
                 f"{s['q1']:.4f} | {s['median']:.4f} | {s['q3']:.4f} | {s['worst']:.4f} | "
                 f"{s['distinct_minima']} |")
    L += ["", "## ERT ratios, peer / SQP (daqp): speed-ups at equal objective", ""]
    for grid in dict.fromkeys(s["grid"] for s in summ):
        ours = next((s for s in summ if s["grid"] == grid and s["method"] == "sqp"), None)
        if ours is None:
            continue
        parts = []
        for s in summ:
            if s["grid"] != grid or s["method"] == "sqp":
                continue
            if math.isinf(s["ert_seconds"]):
                parts.append(f"{s['method']}: no run reached F* "
                             f"({s['runs'] * s['mean_seconds']:.1f} s spent)")
            elif math.isinf(ours["ert_seconds"]):
                parts.append(f"{s['method']} ERT {s['ert_seconds']:.2f} s "
                             f"(success {s['successes']}/{s['runs']})")
            else:
                per = s["mean_seconds"] / ours["mean_seconds"]
                parts.append(f"{s['method']} {s['ert_seconds'] / ours['ert_seconds']:.1f}x "
                             f"(mean time per start {per:.1f}x)")
        head = (f"SQP ERT {ours['ert_seconds']:.2f} s" if math.isfinite(ours["ert_seconds"])
                else "SQP reached F* from no start")
        L.append(f"- {grid}: {head} (success {ours['successes']}/{ours['runs']}); "
                 + "; ".join(parts))
        loose = [f"{s['method']} {s['ert_loose_seconds'] / ours['ert_loose_seconds']:.1f}x"
                 for s in summ if s["grid"] == grid and s["method"] != "sqp"
                 and math.isfinite(s["ert_loose_seconds"])
                 and math.isfinite(ours["ert_loose_seconds"])]
        if loose:
            L.append(f"  - to within 1 % of F*: SQP ERT {ours['ert_loose_seconds']:.2f} s "
                     f"({ours['successes_loose']}/{ours['runs']}); " + "; ".join(loose))
    L += ["", "## Per start (objective reached)", "",
          "| grid | start | " + " | ".join(dict.fromkeys(s["method"] for s in summ)) + " |",
          "|---|---|" + "---:|" * len(dict.fromkeys(s["method"] for s in summ))]
    meths = list(dict.fromkeys(s["method"] for s in summ))
    for grid in dict.fromkeys(r["grid"] for r in rows):
        for i in sorted({r["index"] for r in rows if r["grid"] == grid}):
            cells, labels = [], {}  # (a start library's methods start elsewhere)
            for m in meths:
                r = next((r for r in rows if r["grid"] == grid and r["method"] == m
                          and r["index"] == i), None)
                if r is None:
                    cells.append("")
                    continue
                labels[r.get("start") or ""] = None
                if not _ok(r):
                    cells.append("infeasible" if r["status"] == "ok" and not r.get("feasible")
                                 else r.get("solver_status") or r["status"])
                    continue
                hit = float(r["objective"]) <= fstar[grid] * (1 + RTOL)
                cells.append(("**" if hit else "") + f"{float(r['objective']):.5f}" +
                             ("**" if hit else ""))
            label = " / ".join(lab for lab in labels if lab)
            L.append(f"| {grid} | {label} | " + " | ".join(cells) + " |")
    (out / "basins.md").write_text("\n".join(L) + "\n")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--starts", type=positive_int, default=20)
    p.add_argument("--time-limit", type=positive_seconds, default=120.0)
    p.add_argument("--sides", type=grid_sides, default=SIDES)
    p.add_argument("--methods", default=None, help="comma-separated subset of the plan")
    p.add_argument("--merge", default=None,
                   help="basins.csv of an earlier run: its rows are kept unless rerun here")
    add_report_arguments(p, "basins")


def load_rows(path: Path) -> list[dict]:
    """Rows of a ``basins.csv`` with their types back."""
    import csv

    num = {"objective", "kkt", "seconds", "wall_seconds"}
    rows = []
    with Path(path).open() as fh:
        for r in csv.DictReader(fh):
            out = {k: (float(v) if k in num and v != "" else v) for k, v in r.items()}
            out["index"], out["feasible"] = int(r["index"]), r["feasible"] == "True"
            out["iterations"] = int(r["iterations"]) if r.get("iterations") else None
            rows.append(out)
    return rows


def _run(args) -> int:
    methods = set(args.methods.split(",")) if args.methods else None
    best = args.best
    args.out.mkdir(parents=True, exist_ok=True)
    cmd = invocation("basins")
    if missing_csv("basins", args.from_csv, args.merge):
        return 2
    if args.from_csv:
        rows = load_rows(args.from_csv)
        write_report(rows, args.out, args.time_limit, args.starts, command=cmd, best=best)
        print(f"report: {args.out / 'basins.md'}")
        return 0
    rows = run_basins(args.sides, args.starts,
                      args.time_limit, not args.quiet, methods,
                      checkpoint=args.out / "basins.partial.csv")
    if args.merge:  # (this run's rows are in basins.partial.csv already)
        key = lambda r: (r["grid"], r["method"], r["index"])  # noqa: E731
        new = {key(r) for r in rows}
        old = [r for r in load_rows(args.merge) if key(r) not in new]
        rank = {m: i for i, (m, *_) in enumerate(PLAN)}
        rows = sorted(old + rows, key=lambda r: (int(r["grid"].split("x")[0]),
                                                 rank.get(r["method"], 99), r["index"]))
    write_report(rows, args.out, args.time_limit, args.starts, command=cmd, best=best,
                 merged=bool(args.merge))
    print(f"report: {args.out / 'basins.md'}")
    return 0
