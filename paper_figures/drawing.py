"""Drawing chains on graphs the way the paper's Figs. 2–4 do: node area proportional to the
stationary distribution, edge opacity to the transition probability, self-loops visible,
with a key to both (:func:`chain_key`)."""

from __future__ import annotations

import numpy as np

__all__ = ["EVADER_COLOR", "OKABE_ITO", "PURSUER_COLOR", "chain_key", "draw_chain",
           "draw_map", "grid_positions", "paper_style"]

OKABE_ITO = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
             "#000000")
"""Okabe & Ito's palette, distinguishable by colour-blind readers (the bench's profiles use
it too)."""
PURSUER_COLOR, EVADER_COLOR = OKABE_ITO[0], OKABE_ITO[1]
LABEL_MAX_N = 100  # nodes are numbered up to this size


def paper_style():
    """Matplotlib settings for paper-ready output, the same in every figure: serif fonts
    with math text in Computer Modern, TrueType in PDF, the Okabe–Ito colour cycle."""
    import matplotlib
    from cycler import cycler

    matplotlib.use("Agg")
    matplotlib.rcParams.update({"font.family": "serif", "font.size": 10, "pdf.fonttype": 42,
                                "ps.fonttype": 42, "savefig.bbox": "tight",
                                "savefig.pad_inches": 0.05, "axes.titlesize": 10,
                                "mathtext.fontset": "cm",
                                "axes.prop_cycle": cycler(color=OKABE_ITO)})


def _node_size(pi, n: int, node_scale: float) -> np.ndarray:
    return node_scale * np.asarray(pi, float) * n / 4  # uniform pi -> node_scale / 4


def chain_key(fig, n: int, node_scale: float, color: str = "0.3") -> None:
    """A key to :func:`draw_chain`'s encoding below the figure: node area for three values
    of ``π_i`` (``1/(2n)``, ``1/n``, ``2/n``), edge opacity for three values of ``p_ij``."""
    from matplotlib.lines import Line2D

    sizes = [(v, lab, float(np.sqrt(_node_size(v, n, node_scale))))  # diameter, points
             for v, lab in ((0.5 / n, "1/(2n)"), (1.0 / n, "1/n"), (2.0 / n, "2/n"))]
    handles = [Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=ms,
                      label=f"$\\pi_i = {lab}$") for _, lab, ms in sizes]
    handles += [Line2D([], [], color=color, lw=1.8, alpha=a, label=f"$p_{{ij}} = {a:g}$")
                for a in (0.25, 0.5, 1.0)]
    fontsize = 7
    width = max(ms for _, _, ms in sizes) / fontsize  # the handle box fits the largest node
    fig.legend(handles=handles, loc="upper center", ncol=6, fontsize=fontsize,
               frameon=False, bbox_to_anchor=(0.5, 0.0), handlelength=width,
               handleheight=width, handletextpad=0.3, columnspacing=1.0)


def grid_positions(rows: int, cols: int) -> np.ndarray:
    """Node ``r * cols + c`` at ``(c, -r)`` (row-major, as :func:`meetingtime.graphs.grid`)."""
    return np.array([(c, -r) for r in range(rows) for c in range(cols)], float)


def draw_chain(ax, P, pi, pos, *, title: str = "", color: str = PURSUER_COLOR,
               min_alpha: float = 0.02, node_scale: float = 2500.0) -> None:
    """Draw chain ``P`` with node areas ``∝ pi`` and edge opacity ``∝ P[i, j]``.

    Directed edges are curved arcs (both directions of an undirected edge stay visible); a
    self-loop is a small circle above its node with opacity ``P[i, i]``. Transitions below
    ``min_alpha`` are not drawn.
    """
    from matplotlib.patches import Circle, FancyArrowPatch

    P = np.asarray(P, float)
    n = P.shape[0]
    size = _node_size(pi, n, node_scale)
    thin = 1.0 if n <= LABEL_MAX_N else 0.4  # large graphs: thinner arrows, no labels
    radius = np.sqrt(size / np.pi) / 72 * 0.55  # points -> data units (approx., 1 unit ~ 1 in)
    for i in range(n):
        for j in range(n):
            p = P[i, j]
            if p < min_alpha:
                continue
            if i == j:
                c = Circle(pos[i] + (0, radius[i] + 0.12), 0.12, fill=False, lw=1.6,
                           ec=color, alpha=float(min(1, p)), zorder=1)
                ax.add_patch(c)
                continue
            ax.add_patch(FancyArrowPatch(pos[i], pos[j], connectionstyle="arc3,rad=0.18",
                                         arrowstyle="-|>", mutation_scale=12 * thin,
                                         lw=1.8 * thin, color=color, alpha=float(min(1, p)),
                                         shrinkA=8 * thin, shrinkB=10 * thin, zorder=1))
    ax.scatter(pos[:, 0], pos[:, 1], s=size, c="white", edgecolors="black", zorder=3,
               linewidths=1.0 * thin)
    if n <= LABEL_MAX_N:
        for i in range(n):
            ax.annotate(str(i + 1), pos[i], ha="center", va="center", fontsize=7, zorder=4)
    pad = 0.6
    ax.set_xlim(pos[:, 0].min() - pad, pos[:, 0].max() + pad)
    ax.set_ylim(pos[:, 1].min() - pad, pos[:, 1].max() + pad + 0.2)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        ax.set_title(title)


def draw_map(ax, office, P, pi, *, title: str = "", node_scale: float = 300.0) -> None:
    """Draw chain ``P`` (node areas ``∝ pi``, edge opacity ``∝ P[i, j]``) over the
    occupancy grid of a :class:`meetingtime.graphs.MapGraph`, obstacles in black."""
    rows, cols = office.free.shape
    ax.imshow(~office.free, cmap="Greys", extent=(-0.5, cols - 0.5, -rows + 0.5, 0.5),
              zorder=0)
    draw_chain(ax, P, pi, office.positions, title=title, node_scale=node_scale)
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(-rows + 0.5, 0.5)
