"""Pursuer problems from specifications: a graph spec, an evader model, a pursuer's
stationary distribution.

The paper's convention (§IV): ``π_p = π_e``, the evader's stationary distribution
(uniform for every evader model but the random walk, whose ``π`` is proportional to the
degrees); ``pi="uniform"`` makes the pursuer's uniform instead.  The fast evader is the
best chain over *all* chains (:func:`meetingtime.solvers.evaders.fast_evader`), not only
reversible ones.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from meetingtime import PursuerProblem
from meetingtime.graphs import parse_graph
from meetingtime.io import CHAIN_SUFFIXES, read_array

__all__ = ["build_problem"]


def build_problem(graph: str, evader: str, pi: str | None = None) -> PursuerProblem:
    """The paper's convention: π_p = π_e, uniform except for the RW evader (its own π);
    ``pi="uniform"`` forces uniform for the pursuer."""
    from meetingtime.relaxations import make_evader

    A = parse_graph(graph)
    path = Path(evader)
    if path.suffix in CHAIN_SUFFIXES and path.exists():
        from meetingtime import stationary_distribution

        P_e = read_array(path)
        pi_e = stationary_distribution(P_e)
    else:
        if evader in ("fast", "kemeny"):  # over all chains, not only reversible ones
            from .evaders import fast_evader

            ev = fast_evader(A)
        else:
            ev = make_evader(evader, A)
        P_e, pi_e = ev.P, ev.pi
    n = A.shape[0]
    pi_p = np.full(n, 1.0 / n) if pi == "uniform" else pi_e
    return PursuerProblem(A, P_e, pi_e, pi_p, name=f"{graph} vs {evader}")
