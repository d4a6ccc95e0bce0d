"""Fig. 1 (two-node Kronecker graphs), Figs. 2–4 (3 x 3 grid: evaders and designed
pursuers), capture-probability curves, and the same designs on a 6 x 6 grid.

Every design is labelled with what is known of it: *certified optimal* when a lower bound
(:func:`meetingtime.relaxations.lower_bound`) is within ``1e-4`` of its verified objective,
else *best found* with the number of starts, the best lower bound, the method that gave
it and the gap.  The budget (:data:`BUDGETS`) sets the starts and the bound methods."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from meetingtime.solvers import build_problem

import meetingtime as mt

from .classify import best_response
from .drawing import (
    EVADER_COLOR,
    PURSUER_COLOR,
    chain_key,
    draw_chain,
    grid_positions,
    paper_style,
)

__all__ = ["BUDGETS", "GRID_EVADERS", "best_known_panel", "capture_curves", "certificate",
           "certificates_figure", "design_label", "fig1", "grid_designs", "grid_figures"]

BUDGETS = {
    "quick": {"starts": 6, "large_starts": 8, "bounds": ("union", "hunter")},
    "full": {"starts": 16, "large_starts": 32, "bounds": ("union", "hunter", "rlt")},
}
"""What ``meetingtime figures --budget`` spends: multistart SQP starts on the 3 x 3 grid and
the tables (``starts``) and on the larger grid (``large_starts``; the 6 x 6 RW design's best
known value needs more than two), and the bound methods tried on every design (RLT's LP
takes minutes at 3 x 3; the union and Hunter bounds are closed forms)."""


GRID_EVADERS = (("rw", "RW evader", "fig2_grid_rw"),
                ("entropy", "Unpredictable evader", "fig3_grid_entropy"),
                ("fast", "Fast evader", "fig4_grid_fast"))


def _save(fig, out: Path, stem: str) -> list[str]:
    names = []
    for ext in ("png", "pdf"):
        fig.savefig(out / f"{stem}.{ext}", dpi=200)
        names.append(f"{stem}.{ext}")
    return names


def _matrix_tex(title: str, M) -> str:
    """A two-node meeting-time matrix as a booktabs LaTeX table."""
    cell = [["$\\infty$" if not np.isfinite(v) else f"{v:g}" for v in row] for row in M]
    return "\n".join([r"\begin{table}", r"\centering", rf"\caption{{{title}}}",
                      r"\begin{tabular}{lrr}", r"\toprule",
                      r" & evader at 1 & evader at 2 \\", r"\midrule",
                      *(f"pursuer at {i + 1} & {cell[i][0]} & {cell[i][1]} \\\\"
                        for i in range(2)),
                      r"\bottomrule", r"\end{tabular}", r"\end{table}", ""])


def _matrix_md(M) -> str:
    rows = ["| | evader at 1 | evader at 2 |", "|---|---:|---:|"]
    for i in range(2):
        rows.append(f"| pursuer at {i + 1} | " + " | ".join(
            "inf" if not np.isfinite(v) else f"{v:g}" for v in M[i]) + " |")
    return "\n".join(rows)


def fig1(out: Path) -> dict:
    """The two-node example: (i) a swapping pursuer against a lazy evader meets from every
    pair; (ii) two swapping agents started apart never meet (no walk to the diagonal)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch

    swap = np.array([[0.0, 1.0], [1.0, 0.0]])
    lazy = np.full((2, 2), 0.5)
    cases = (("(i) pursuer swaps, evader lazy", swap, lazy),
             ("(ii) both swap", swap, swap))
    paper_style()
    fig, axes = plt.subplots(1, 2, figsize=(7, 3.2))
    text = ["# Fig. 1: the two-node example", ""]
    tex = ["% Fig. 1's meeting-time matrices (\\usepackage{booktabs})", ""]
    res = {}
    # Kronecker graph on pairs (i, j): pursuer at i, evader at j; edge (i,j)->(k,h) with
    # probability P_p[i, k] P_e[j, h]
    pairs = [(0, 0), (0, 1), (1, 0), (1, 1)]
    pos = {(0, 0): (0, 1), (1, 1): (1, 0), (0, 1): (1, 1), (1, 0): (0, 0)}
    for ax, (title, P_p, P_e) in zip(axes, cases, strict=True):
        M = mt.meeting_times(P_p, P_e)
        res[title] = M
        for a in pairs:
            for b in pairs:
                p = P_p[a[0], b[0]] * P_e[a[1], b[1]]
                if p <= 0:
                    continue
                if a == b:
                    ax.add_patch(plt.Circle((pos[a][0], pos[a][1] + 0.2), 0.1, fill=False,
                                            lw=1.2))
                    continue
                ax.add_patch(FancyArrowPatch(pos[a], pos[b], connectionstyle="arc3,rad=0.15",
                                             arrowstyle="-|>", mutation_scale=12, lw=1.2,
                                             shrinkA=14, shrinkB=14))
        for a in pairs:
            diag = a[0] == a[1]
            ax.scatter(*pos[a], s=900, c="#f4c7c3" if diag else "white", edgecolors="black",
                       zorder=3)
            ax.annotate(f"({a[0] + 1},{a[1] + 1})", pos[a], ha="center", va="center",
                        fontsize=9, zorder=4)
        ax.set(xlim=(-0.5, 1.5), ylim=(-0.5, 1.6), aspect="equal", title=title)
        ax.axis("off")
        text += [f"## {title}", "", "P_p = " + str(P_p.tolist()) + ", P_e = " +
                 str(P_e.tolist()), "", _matrix_md(M), ""]
        tex.append(_matrix_tex(f"Fig. 1 {title}: meeting times", M))
    fig.text(0.5, 0.02, "shaded: the diagonal (the agents meet); pair (i, j): pursuer at i, "
             "evader at j", ha="center", fontsize=8)
    files = _save(fig, out, "fig1_two_node")
    plt.close(fig)
    (out / "fig1_two_node.md").write_text("\n".join(text))
    (out / "fig1_two_node.tex").write_text("\n".join(tex))
    return {"files": [*files, "fig1_two_node.md", "fig1_two_node.tex"], "M": res}


def certificate(problem, P, methods=("union", "hunter"), time_limit: float = 600.0) -> dict:
    """What is proved of pursuer ``P``: its verified objective, the best lower bound of
    ``methods`` (:func:`meetingtime.relaxations.lower_bound`, ``P`` as the incumbent), the
    method that gave it, the relative gap and whether it certifies ``P`` (gap <= 1e-4)."""
    from meetingtime.relaxations import lower_bound

    F = float(problem.verify(P).objective)
    best, by, certified = -np.inf, "", False
    for m in methods:
        r = lower_bound(problem, m, incumbent=P, time_limit=time_limit)
        if np.isfinite(r.lower_bound) and r.lower_bound > best:
            best, by, certified = float(r.lower_bound), m, r.certified
    gap = max(0.0, (F - best) / F) if np.isfinite(best) else np.inf
    return {"objective": F, "lower_bound": best, "bound_method": by, "gap": gap,
            "certified": bool(certified)}


def design_label(cert: dict, found_by: str) -> str:
    """``certified optimal (gap <= 1e-4, METHOD)`` or ``best found (HOW); lower bound L
    (METHOD), gap G %``."""
    if cert["certified"]:
        return f"certified optimal (gap $\\leq$ 1e-4, {cert['bound_method']})"
    if not np.isfinite(cert["lower_bound"]):
        return f"best found ({found_by}); no finite lower bound"
    return (f"best found ({found_by}); lower bound {cert['lower_bound']:.4g} "
            f"({cert['bound_method']}), gap {100 * cert['gap']:.1f} %")


def grid_designs(side: int, starts: int = 6, bounds=("union", "hunter")) -> list[dict]:
    """The best pursuer found against each grid evader (multistart SQP from ``starts``
    starts) with its certificate (:func:`certificate` over ``bounds``), and the RW and
    stationary pursuers for comparison."""
    out = []
    for evader, label, stem in GRID_EVADERS:
        prob = build_problem(f"grid:{side}x{side}", evader)
        br = best_response(prob, starts=starts, flat_samples=5)
        P_rw = mt.random_walk(prob.adjacency)
        pi_rw = mt.stationary_distribution(P_rw)
        cert = certificate(prob, br.P, bounds)
        found_by = f"multistart SQP, {starts} starts"
        out.append({"evader": evader, "label": label, "stem": stem, "problem": prob,
                    "P": br.P, "objective": br.objective, "class": br.label,
                    "optimizer_missed": br.optimizer_missed, "found_by": found_by,
                    "certificate": cert, "design_label": design_label(cert, found_by),
                    "F_stationary": mt.mean_meeting_time(np.eye(prob.n), prob.P_e, prob.pi_p,
                                                         prob.pi_e),
                    "rw_objective": mt.mean_meeting_time(P_rw, prob.P_e, pi_rw, prob.pi_e)})
    return out


def grid_figures(designs: list[dict], out: Path, side: int) -> list[str]:
    """One two-panel figure per evader: (a) the evader chain, (b) the designed pursuer,
    titled with what is known of it (:func:`design_label`), and a key to the encoding."""
    import matplotlib.pyplot as plt

    paper_style()
    pos = grid_positions(side, side)
    files = []
    for d in designs:
        prob = d["problem"]
        fig, axes = plt.subplots(1, 2, figsize=(6.8, 4.0) if side <= 3 else (9, 5.4))
        scale = 2500.0 if side <= 3 else 600.0
        draw_chain(axes[0], prob.P_e, prob.pi_e, pos, title=f"(a) {d['label']} chain",
                   color=EVADER_COLOR, node_scale=scale)
        draw_chain(axes[1], d["P"], prob.pi_p, pos, color=PURSUER_COLOR, node_scale=scale,
                   title=f"(b) Pursuer, $F$ = {d['objective']:.4f}")
        axes[1].text(0.5, 0.0, d["design_label"].replace("; ", "\n"), ha="center", va="top",
                     fontsize=7, transform=axes[1].transAxes)
        chain_key(fig, prob.n, scale)
        stem = d["stem"] if side == 3 else f"grid{side}x{side}_{d['evader']}"
        files += _save(fig, out, stem)
        plt.close(fig)
    return files


def _best_reversible(prob, method: str):
    """The best ``π_p``-reversible pursuer (the exact convex case), or ``None`` where the
    evader is not reversible."""
    from meetingtime.relaxations import best_reversible_pursuer

    if not mt.is_reversible(prob.P_e, prob.pi_e):
        return None
    return best_reversible_pursuer(prob.adjacency, prob.P_e, prob.pi_e, prob.pi_p,
                                   method=method).P


def capture_curves(designs: list[dict], out: Path, side: int, horizon: int = 60,
                   reversible: str | None = "sdp") -> list[str]:
    """``P(T <= t)`` from ``pi_p x pi_e`` for the designed pursuer, the RW pursuer and
    (``reversible``: the method of :func:`meetingtime.relaxations.best_reversible_pursuer`,
    ``None`` for none) the best reversible pursuer, against each evader."""
    import matplotlib.pyplot as plt

    paper_style()
    fig, axes = plt.subplots(1, len(designs), figsize=(3.2 * len(designs), 2.8), sharey=True)
    t = np.arange(1, horizon + 1)
    for ax, d in zip(np.atleast_1d(axes), designs, strict=True):
        prob = d["problem"]
        P_rw = mt.random_walk(prob.adjacency)
        which = "certified optimal" if d["certificate"]["certified"] else "best found"
        curves = [(d["P"], prob.pi_p, f"{which} ($F$ = {d['objective']:.2f})", "-",
                   PURSUER_COLOR),
                  (P_rw, mt.stationary_distribution(P_rw),
                   f"RW pursuer ($F$ = {d['rw_objective']:.2f})", "--", EVADER_COLOR)]
        R = _best_reversible(prob, reversible) if reversible else None
        if R is not None:
            f = mt.mean_meeting_time(R, prob.P_e, prob.pi_p, prob.pi_e)
            curves.append((R, prob.pi_p, f"best reversible ($F$ = {f:.2f})", ":", "#009E73"))
            d["reversible_objective"] = f
        for P, pi_p, lab, style, color in curves:
            cdf = mt.capture_probability(P, prob.P_e, horizon=horizon,
                                         start=np.outer(pi_p, prob.pi_e))
            ax.plot(t, cdf, style, label=lab, color=color)
        ax.set(xlabel="$t$", title=d["label"], ylim=(0, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    np.atleast_1d(axes)[0].set_ylabel(r"$P(T \leq t)$")
    stem = f"capture_grid{side}x{side}"
    files = _save(fig, out, stem)
    plt.close(fig)
    return files


BOUND_METHODS_SHOWN = ("union", "hunter", "mccormick", "rlt", "rlt-obbt", "scip")


def certificates_figure(results: Path, out: Path) -> list[str]:
    """Per instance of the paper suite: every bound method's lower bound as a fraction of
    the best known objective (read from the suite's exports in ``results``: ``bounds.csv``
    and ``known.csv``); a filled star where the instance is certified (gap <= 1e-4)."""
    import matplotlib.pyplot as plt
    from meetingtime.bench import load_results

    bounds = load_results(results, suite="paper", bounds=True)
    known = load_results(results, suite="paper", known=True).set_index("instance")
    insts = list(known.index)
    paper_style()
    fig, ax = plt.subplots(figsize=(7.2, 3.2))
    x = np.arange(len(insts))
    markers = ("o", "s", "^", "D", "v", "P")
    for k, m in enumerate(BOUND_METHODS_SHOWN):
        rows = bounds[bounds["method"] == m].set_index("instance")
        y = [float(rows.loc[i, "lower_bound"]) / float(known.loc[i, "upper_bound"])
             if i in rows.index and np.isfinite(float(rows.loc[i, "lower_bound"])) else np.nan
             for i in insts]
        ax.plot(x + (k - 2.5) * 0.08, y, ls="", marker=markers[k], ms=4, label=m)
    cert = [i for i in insts if bool(known.loc[i, "certified"])]
    ax.plot([insts.index(i) for i in cert], [1.04] * len(cert), ls="", marker="*", ms=9,
            color="black", label="certified (gap $\\leq$ 1e-4)")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_xticks(x, insts, rotation=60, ha="right", fontsize=7)
    ax.set(ylabel="lower bound / best known $F$", ylim=(0, 1.1))
    ax.legend(fontsize=7, ncol=4, loc="lower left")
    ax.grid(axis="y", alpha=0.3)
    files = _save(fig, out, "certificates_paper")
    plt.close(fig)
    return files


def best_known_panel(problem, P, cert: dict, out: Path, stem: str, found_by: str) -> list[str]:
    """One panel: a large design (e.g. the 20 x 20 grid's best-known pursuer), labelled."""
    import matplotlib.pyplot as plt

    paper_style()
    side = math.isqrt(problem.n)
    fig, ax = plt.subplots(figsize=(7.5, 8.0))
    draw_chain(ax, P, problem.pi_p, grid_positions(side, side), node_scale=150.0,
               title=f"Pursuer on the {side} x {side} grid vs the RW evader, "
                     f"$F$ = {cert['objective']:.4f}")
    ax.text(0.5, 0.0, design_label(cert, found_by), ha="center", va="top", fontsize=8,
            transform=ax.transAxes)
    chain_key(fig, problem.n, 150.0)
    files = _save(fig, out, stem)
    plt.close(fig)
    return files
