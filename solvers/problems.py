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

from meetingtime import InvalidOptionError, PursuerProblem
from meetingtime.graphs import parse_graph
from meetingtime.io import CHAIN_SUFFIXES, load_distribution, read_array

__all__ = ["build_problem"]


def build_problem(graph: str, evader: str, pi: str | None = None) -> PursuerProblem:
    """Problem 1 on the graph spec ``graph`` against the evader model (or chain file)
    ``evader``, with the pursuer's stationary distribution ``pi``: ``None`` or
    ``"evader"`` (the paper's convention π_p = π_e), ``"uniform"``, or a ``.npy``/``.csv``
    vector (:func:`meetingtime.io.load_distribution`; anything else is an error)."""
    from meetingtime.relaxations import make_evader

    A = parse_graph(graph)
    path = Path(evader)
    if path.suffix in CHAIN_SUFFIXES and not path.is_file():
        raise InvalidOptionError(f"evader chain file {evader!r} does not exist")
    if path.suffix in CHAIN_SUFFIXES:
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
    pi_p = pi_e if pi in (None, "evader") else load_distribution(pi, n, evader_pi=pi_e,
                                                                  name="pi_p")
    return PursuerProblem(A, P_e, pi_e, pi_p, name=f"{graph} vs {evader}")
