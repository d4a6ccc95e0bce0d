"""``meetingtime bench linsolve``: the meeting-time evaluation methods across sizes.

Each (case, method) runs in a fresh process (``spawn``) with a wall-clock limit, so the
peak resident memory (``ru_maxrss`` of that process, minus its footprint before the
solve) belongs to that run alone and a slow method cannot hold up the sweep.  The
relative residual ``||vec(M) - 1 - (P_e ⊗ P_p) E vec(M)|| / ||vec(M)||`` is recomputed
matrix-free from the returned ``M``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ._report import commit, machine, positive_seconds, write_csv
from .isolate import run_isolated

__all__ = ["CASES", "Case", "run_case", "run_linsolve"]


@dataclass(frozen=True)
class Case:
    """One benchmark instance: a name, a builder ``(seed) -> (P_p, P_e)`` key, and ``n``."""

    name: str
    kind: str
    size: int

    @property
    def n(self) -> int:
        return self.size**2 if self.kind == "grid" else self.size


def build(case: Case, seed: int = 0):
    """The chains of a case (sparse CSR for the sparse graphs)."""
    import meetingtime as mt
    from meetingtime import graphs

    if case.kind == "grid":
        P = sp.csr_array(mt.random_walk(graphs.grid(case.size, case.size)))
        return P, P
    if case.kind == "lazy_tour":
        n = case.size
        T = np.zeros((n, n))
        T[np.arange(n), (np.arange(n) + 1) % n] = 1.0
        P_p = sp.csr_array(0.95 * T + 0.05 * np.eye(n))
        return P_p, sp.csr_array(mt.random_walk(graphs.ring(n)))
    if case.kind == "rho_tour":  # a tour of the first half, the second half a path into it
        n, c = case.size, case.size // 2
        T = np.zeros((n, n))
        T[np.arange(c), (np.arange(c) + 1) % c] = 1.0
        T[np.arange(c, n), np.r_[0, np.arange(c, n - 1)]] = 1.0  # c -> 0, j -> j - 1
        # lazy: aperiodic, and the path is a Jordan block (eigenvalue 0.05): no eigenbasis
        P_p = sp.csr_array(0.95 * T + 0.05 * np.eye(n))
        return P_p, sp.csr_array(mt.random_walk(graphs.ring(n)))
    if case.kind == "two_classes":  # the RW with node 0 closed off: it only stays put
        n = case.size
        P = mt.random_walk(graphs.ring(n))
        P[:, 0] = 0.0
        P[0] = 0.0
        P[0, 0] = 1.0
        P /= P.sum(1, keepdims=True)
        return sp.csr_array(P), sp.csr_array(mt.random_walk(graphs.ring(n)))
    if case.kind == "dense_random":
        rng = np.random.default_rng(seed)
        W1, W2 = rng.random((2, case.size, case.size))
        return W1 / W1.sum(1, keepdims=True), W2 / W2.sum(1, keepdims=True)
    raise ValueError(case.kind)


CASES = (
    *(Case(f"grid {k}x{k}", "grid", k) for k in (3, 5, 8, 10, 15, 20, 30, 50)),
    Case("lazy tour vs RW, ring 64", "lazy_tour", 64),
    Case("lazy tour vs RW, ring 400", "lazy_tour", 400),
    Case("lazy rho-shaped tour vs RW, ring 64", "rho_tour", 64),
    Case("lazy rho-shaped tour vs RW, ring 400", "rho_tour", 400),
    Case("RW with a closed-off node vs RW, ring 64", "two_classes", 64),
    Case("RW with a closed-off node vs RW, ring 400", "two_classes", 400),
    Case("dense random 64", "dense_random", 64),
    Case("dense random 200", "dense_random", 200),
)

# Largest n each method is run at: dense needs 2 n^4 doubles (1.6 GB at n = 100) and O(n^6)
# time; sparse LU at n = 225 did not finish in 300 s on the reference machine.
METHOD_MAX_N = {"dense": 64, "sparse": 100, "krylov": 10**9, "auto": 10**9}


def _job(case: Case, method: str) -> dict:
    import meetingtime as mt

    P_p, P_e = build(case)
    t = time.perf_counter()
    res = mt.solve_meeting_times(P_p, P_e, method=method)
    seconds = time.perf_counter() - t
    M = res.M
    X = np.where(res.finite, M, 0.0)
    residual = float(np.linalg.norm(res.system.apply(X) - res.finite) / np.linalg.norm(X))
    return {
        "seconds": seconds, "residual": residual, "chosen": res.method,
        "iterations": res.system.stats.iterations, "notes": "; ".join(res.system.stats.notes),
    }


def run_case(case: Case, method: str, time_limit: float) -> dict:
    """Run one (case, method) in its own process; ``status`` is ok, timeout or crash."""
    row = {"case": case.name, "n": case.n, "unknowns": case.n**2, "method": method}
    out = run_isolated(_job, case, method, time_limit=time_limit)
    if out["status"] == "timeout":
        out["seconds"] = out["wall_seconds"]
    return {**row, **out}


def run_linsolve(methods=("dense", "sparse", "krylov", "auto"), cases=CASES,
                 time_limit: float = 300.0, progress: bool = True) -> list[dict]:
    rows = []
    for case in cases:
        for method in methods:
            if case.n > METHOD_MAX_N.get(method, 10**9):
                rows.append({"case": case.name, "n": case.n, "unknowns": case.n**2,
                             "method": method, "status": "skipped"})
                continue
            row = run_case(case, method, time_limit)
            rows.append(row)
            if progress:
                print(f"{case.name:28s} {method:7s} {row['status']:8s} "
                      f"{row.get('seconds', float('nan')):9.3f} s", flush=True)
    return rows


def _fmt(row: dict, key: str, spec: str) -> str:
    v = row.get(key)
    return "" if v is None else format(v, spec)


def write_report(rows: list[dict], out: Path, time_limit: float) -> None:
    import numpy as _np
    import scipy as _scipy

    out.mkdir(parents=True, exist_ok=True)
    lines = [
        "# Meeting-time evaluation: methods across sizes",
        "",
        f"Generated by `meetingtime bench linsolve --out {out}` on "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
        f"Machine: {machine()}; numpy {_np.__version__}, scipy {_scipy.__version__}.",
        f"Each run in its own process, wall-clock limit {time_limit:g} s. Peak memory is the",
        "growth of the process's maximum resident set during the solve. Residual:",
        "||vec(M) - 1 - (P_e ⊗ P_p) E vec(M)|| / ||vec(M)||, recomputed from M.",
        "",
        "| case | n | unknowns | method | status | time (s) | peak MiB | residual | iters "
        "| notes |",
        "|---|---:|---:|---|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        method = r["method"] + (f" → {r['chosen']}" if r.get("chosen") and r["method"] == "auto"
                                else "")
        lines.append(
            f"| {r['case']} | {r['n']} | {r['unknowns']:,} | {method} | {r['status']} | "
            f"{_fmt(r, 'seconds', '.3f')} | {_fmt(r, 'peak_mib', '.0f')} | "
            f"{_fmt(r, 'residual', '.1e')} | {r.get('iterations', '')} | {r.get('notes', '')} |"
        )
    lines += ["", "## Targets", ""]
    by = {(r["case"], r["method"]): r for r in rows}

    def secs(case, method):
        r = by.get((case, method), {})
        return r.get("seconds") if r.get("status") == "ok" else None

    def check(label, ok):
        lines.append(f"- {label}: **{'met' if ok else 'NOT met'}**")

    def s(v):
        return "n/a" if v is None else f"{v:.3f}"

    t20, t30, t50 = (secs(f"grid {k}x{k}", "auto") for k in (20, 30, 50))
    r20 = by.get(("grid 20x20", "auto"), {}).get("residual", 1.0)
    check(f"auto, 20 x 20 grid <= 1 s and residual <= 1e-10 ({s(t20)} s, {r20:.1e})",
          t20 is not None and t20 <= 1 and r20 <= 1e-10)
    check(f"auto, 30 x 30 grid <= 10 s ({s(t30)} s)", t30 is not None and t30 <= 10)
    check(f"auto, 50 x 50 grid completes ({s(t50)} s)", t50 is not None)
    td, ta = secs("grid 8x8", "dense"), secs("grid 8x8", "auto")
    check(f"n = 64: auto >= 100x faster than dense ({s(td)} s vs {s(ta)} s)",
          td is not None and ta is not None and td >= 100 * ta)
    tr = secs("dense random 200", "auto")
    check(f"dense random chains, n = 200, <= 10 s ({s(tr)} s)", tr is not None and tr <= 10)
    (out / "linsolve.md").write_text("\n".join(lines) + "\n")
    write_csv(rows, out / "linsolve.csv",
              ["case", "n", "unknowns", "method", "status", "chosen", "seconds", "peak_mib",
               "residual", "iterations", "notes"])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="meetingtime bench linsolve")
    add_arguments(p)
    return _run(p.parse_args(argv))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--time-limit", type=positive_seconds, default=300.0)
    p.add_argument("--methods", default="dense,sparse,krylov,auto")
    p.add_argument("--max-n", type=int, default=None, help="skip cases above this n")
    p.add_argument("-q", "--quiet", action="store_true")


def _run(args) -> int:
    cases = [c for c in CASES if args.max_n is None or c.n <= args.max_n]
    rows = run_linsolve(tuple(args.methods.split(",")), cases, args.time_limit, not args.quiet)
    write_report(rows, args.out, args.time_limit)
    print(f"report: {args.out / 'linsolve.md'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
