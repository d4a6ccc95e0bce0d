"""Tables I (ring) and II (complete graph): the pursuer's best response, derived.

For n = 5, 6 and the fast and the RW/unpredictable evaders, the optimal set is computed by
multistart SQP and named by :func:`paper_figures.classify.best_response`; the lemmas of §IV
are checked numerically beside it:

- ring lemma (odd n, tour evader): staying stationary and ``P_e^T`` both give ``(n + 1)/2``;
- complete-graph lemma: against ``(1/n) 1 1^T`` every pursuer gives ``n`` (checked on random
  feasible pursuers);
- and the union (Kac) bound ``(n + 1)/2`` — the fast-evader optima attain it, so they are
  global optima, not just the solver's local answers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from meetingtime.solvers import build_problem

import meetingtime as mt

from .classify import best_response
from .figures import certificate

__all__ = ["PAPER", "best_response_table", "write_tables"]

# what the paper's tables say (Table I: ring; Table II: complete graph)
PAPER = {
    ("ring", 5, "fast"): "stationary or P_e^T", ("ring", 6, "fast"): "stationary",
    ("ring", 5, "rw"): "Hamiltonian tour", ("ring", 6, "rw"): "Hamiltonian tour",
    ("ring", 5, "entropy"): "Hamiltonian tour", ("ring", 6, "entropy"): "Hamiltonian tour",
    ("complete", 5, "fast"): "stationary or P_e^T", ("complete", 6, "fast"): "stationary",
    ("complete", 5, "rw"): "arbitrary", ("complete", 6, "rw"): "arbitrary",
    ("complete", 5, "entropy"): "arbitrary", ("complete", 6, "entropy"): "arbitrary",
}


def _lemma_checks(graph: str, n: int, evader: str, problem, br) -> list[str]:
    out = []
    kac = (n + 1) / 2
    if evader == "fast":
        if graph == "ring" and n % 2 == 1:
            f_st = mt.mean_meeting_time(np.eye(n), problem.P_e, problem.pi_p, problem.pi_e)
            f_rev = mt.mean_meeting_time(problem.P_e.T, problem.P_e, problem.pi_p, problem.pi_e)
            holds = np.isclose(f_st, kac) and np.isclose(f_rev, kac)
            out.append(f"ring lemma: F(stationary) = {f_st:.12g}, F(P_e^T) = {f_rev:.12g}, "
                       f"(n+1)/2 = {kac:g}: {'holds' if holds else 'FAILS'}")
        out.append(f"union bound (n+1)/2 = {kac:g} attained: "
                   f"{'yes, a global optimum' if np.isclose(br.objective, kac) else 'no'}")
    if graph == "complete" and evader in ("rw", "entropy"):
        out.append(f"complete-graph lemma: F = n = {n} for every pursuer; max relative "
                   f"deviation over 20 random feasible pursuers {br.flat_spread:.1e}: "
                   f"{'holds' if br.flat and np.isclose(br.objective, n) else 'FAILS'}")
    return out


def best_response_table(graph: str, starts: int = 6, seed: int = 0,
                        bounds=("union", "hunter")) -> list[dict]:
    """Rows (n, evader, derived label, paper's label, objective, checks, and what is proved
    of the optimum: :func:`paper_figures.figures.certificate` over ``bounds``) for one
    graph."""
    rows = []
    for n in (5, 6):
        for evader in ("fast", "rw", "entropy"):
            prob = build_problem(f"{graph}:{n}", evader)
            br = best_response(prob, starts=starts, seed=seed)
            paper = PAPER[(graph, n, evader)]
            agrees = set(paper.split(" or ")) <= set(br.label.split(" or "))
            cert = certificate(prob, br.P, bounds)
            rows.append({"graph": graph, "n": n, "evader": evader, "derived": br.label,
                         "paper": paper, "agrees": agrees, "objective": br.objective,
                         "checks": _lemma_checks(graph, n, evader, prob, br),
                         "equally_good": br.equally_good, "P": br.P,
                         **{k: cert[k] for k in ("lower_bound", "bound_method", "gap",
                                                 "certified")}})
    return rows


def _markdown(title: str, rows: list[dict]) -> str:
    L = [f"## {title}", "",
         "| n | evader | best response (derived) | paper | agrees | mean meeting time | "
         "lower bound (method) | gap |",
         "|---:|---|---|---|---|---:|---:|---:|"]
    for r in rows:
        proof = "certified" if r["certified"] else f"{100 * r['gap']:.1f} %"
        L.append(f"| {r['n']} | {r['evader']} | {r['derived']} | {r['paper']} | "
                 f"{'yes' if r['agrees'] else '**no**'} | {r['objective']:.10g} | "
                 f"{r['lower_bound']:.6g} ({r['bound_method']}) | {proof} |")
    L += ["", "Lower bounds here: the union and Hunter bounds (closed forms) with the optimum "
          "as incumbent; `certified` = within 1e-4. The RLT and SCIP certificates of the "
          "rings and complete graphs are the paper suite's (`meetingtime bench bounds`)."]
    L += ["", "Checks:", ""]
    for r in rows:
        for c in r["checks"]:
            L.append(f"- n = {r['n']}, {r['evader']}: {c}")
    extra = [r for r in rows if r["agrees"] and r["derived"] != r["paper"]
             and r["derived"] != "arbitrary"]
    if extra:
        L += ["", "Beyond the paper: where the derived set is larger than the paper's, the extra "
              "strategies reach the same objective to 1e-6 (e.g. on the complete graph a tour "
              "with a different step than the evader's also attains (n + 1)/2)."]
    return "\n".join(L) + "\n"


def _latex(caption: str, label: str, rows: list[dict]) -> str:
    def cell(graph_rows, n, ev):
        r = next(x for x in graph_rows if x["n"] == n and x["evader"] == ev)
        return (r["derived"].replace("P_e^T", r"$P_e^\top$") +
                f" ({r['objective']:.4g})")

    L = [r"\begin{table}", r"\centering", rf"\caption{{{caption}}}\label{{{label}}}",
         r"\begin{tabular}{cccc}", r"\toprule",
         r"$n$ & Fast & RW & Unpredictable \\", r"\midrule"]
    for n in (5, 6):
        L.append(f"$n={n}$ & {cell(rows, n, 'fast')} & {cell(rows, n, 'rw')} & "
                 f"{cell(rows, n, 'entropy')} \\\\")
    L += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(L) + "\n"


def write_tables(out: Path, starts: int = 6, bounds=("union", "hunter")
                 ) -> dict[str, list[dict]]:
    """``table1_ring.{md,tex}`` and ``table2_complete.{md,tex}`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    res = {}
    for key, graph, title, label in (
            ("table1_ring", "ring", "Table I: best response of the pursuer, ring graphs",
             "tb:ring"),
            ("table2_complete", "complete",
             "Table II: best response of the pursuer, complete graphs", "tb:complete")):
        rows = best_response_table(graph, starts, bounds=bounds)
        (out / f"{key}.md").write_text(_markdown(title, rows))
        (out / f"{key}.tex").write_text(_latex(title.split(": ", 1)[1].capitalize() +
                                               " (mean meeting time)", label, rows))
        res[key] = rows
    return res
