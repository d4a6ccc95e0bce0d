"""Fig. 1 (two-node Kronecker graphs), Figs. 2–4 (3 x 3 grid: evaders and optimal
pursuers), capture-probability curves, and the same designs on a 6 x 6 grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from meetingtime.solvers import build_problem

import meetingtime as mt

from .classify import best_response
from .drawing import draw_chain, grid_positions, paper_style

__all__ = ["GRID_EVADERS", "capture_curves", "fig1", "grid_designs", "grid_figures"]

GRID_EVADERS = (("rw", "RW evader", "fig2_grid_rw"),
                ("entropy", "Unpredictable evader", "fig3_grid_entropy"),
                ("fast", "Fast evader", "fig4_grid_fast"))


def _save(fig, out: Path, stem: str) -> list[str]:
    names = []
    for ext in ("png", "pdf"):
        fig.savefig(out / f"{stem}.{ext}", dpi=200)
        names.append(f"{stem}.{ext}")
    return names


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
    fig.text(0.5, 0.02, "shaded: the diagonal (the agents meet); pair (i, j): pursuer at i, "
             "evader at j", ha="center", fontsize=8)
    files = _save(fig, out, "fig1_two_node")
    plt.close(fig)
    (out / "fig1_two_node.md").write_text("\n".join(text))
    return {"files": [*files, "fig1_two_node.md"], "M": res}


def grid_designs(side: int, starts: int = 4) -> list[dict]:
    """The optimal pursuer against each grid evader (multistart SQP), with the RW pursuer
    for comparison."""
    out = []
    for evader, label, stem in GRID_EVADERS:
        prob = build_problem(f"grid:{side}x{side}", evader)
        br = best_response(prob, starts=starts, flat_samples=5)
        P_rw = mt.random_walk(prob.adjacency)
        pi_rw = mt.stationary_distribution(P_rw)
        out.append({"evader": evader, "label": label, "stem": stem, "problem": prob,
                    "P": br.P, "objective": br.objective, "class": br.label,
                    "optimizer_missed": br.optimizer_missed,
                    "F_stationary": mt.mean_meeting_time(np.eye(prob.n), prob.P_e, prob.pi_p,
                                                         prob.pi_e),
                    "rw_objective": mt.mean_meeting_time(P_rw, prob.P_e, pi_rw, prob.pi_e)})
    return out


def grid_figures(designs: list[dict], out: Path, side: int) -> list[str]:
    """One two-panel figure per evader: (a) the evader chain, (b) the optimal pursuer."""
    import matplotlib.pyplot as plt

    paper_style()
    pos = grid_positions(side, side)
    files = []
    for d in designs:
        prob = d["problem"]
        fig, axes = plt.subplots(1, 2, figsize=(6.4, 3.4) if side <= 3 else (9, 4.8))
        scale = 2500.0 if side <= 3 else 600.0
        draw_chain(axes[0], prob.P_e, prob.pi_e, pos, title=f"(a) {d['label']} chain",
                   color="C3", node_scale=scale)
        draw_chain(axes[1], d["P"], prob.pi_p, pos, color="C0", node_scale=scale,
                   title=f"(b) Optimal pursuer, F = {d['objective']:.4f}")
        stem = d["stem"] if side == 3 else f"grid{side}x{side}_{d['evader']}"
        files += _save(fig, out, stem)
        plt.close(fig)
    return files


def capture_curves(designs: list[dict], out: Path, side: int, horizon: int = 60) -> list[str]:
    """P(T <= t) from pi_p x pi_e for the optimal and the RW pursuer against each evader."""
    import matplotlib.pyplot as plt

    paper_style()
    fig, axes = plt.subplots(1, len(designs), figsize=(3.2 * len(designs), 2.8), sharey=True)
    t = np.arange(1, horizon + 1)
    for ax, d in zip(np.atleast_1d(axes), designs, strict=True):
        prob = d["problem"]
        P_rw = mt.random_walk(prob.adjacency)
        for P, pi_p, lab, style in ((d["P"], prob.pi_p, f"optimal (F = {d['objective']:.2f})",
                                     "-"),
                                    (P_rw, mt.stationary_distribution(P_rw),
                                     f"RW pursuer (F = {d['rw_objective']:.2f})", "--")):
            cdf = mt.capture_probability(P, prob.P_e, horizon=horizon,
                                         start=np.outer(pi_p, prob.pi_e))
            ax.plot(t, cdf, style, label=lab)
        ax.set(xlabel="t", title=d["label"], ylim=(0, 1.02))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    np.atleast_1d(axes)[0].set_ylabel("P(T <= t)")
    stem = f"capture_grid{side}x{side}"
    files = _save(fig, out, stem)
    plt.close(fig)
    return files
