"""relaxations: the paper's evader models and the convex special cases.

- :func:`max_entropy_chain` — the unpredictable evader (Sinkhorn balancing or cvxpy).
- :func:`min_kemeny_reversible` — minimal (weighted) Kemeny constant over reversible chains (SDP).
- :func:`best_reversible_pursuer` — the exact convex case: reversible pursuer vs reversible evader.
- :func:`fastest_mixing_chain` — the Boyd–Diaconis–Xiao SDP baseline.
- :func:`make_evader` — the evader registry (rw, entropy, fast/kemeny, stationary, tour).
- :func:`lower_bound` — lower bounds and global certificates for Problem 1
  (:mod:`relaxations.bounds`: union, Hunter, McCormick, RLT, Shor SDP, SCIP).
"""

from ._common import ChainResult
from .bounds import BOUND_METHODS, BoundResult, available_bound_methods, lower_bound
from .entropy import InfeasibleError, entropy_rate, max_entropy_chain
from .evaders import EVADERS, Evader, hamiltonian_tour, make_evader
from .kemeny import SDP_SOLVERS, fastest_mixing_chain, min_kemeny_reversible, slem
from .reversible import best_reversible_pursuer, reversible_objective

__all__ = [
    "BOUND_METHODS",
    "EVADERS",
    "SDP_SOLVERS",
    "BoundResult",
    "ChainResult",
    "Evader",
    "InfeasibleError",
    "available_bound_methods",
    "best_reversible_pursuer",
    "entropy_rate",
    "fastest_mixing_chain",
    "hamiltonian_tour",
    "lower_bound",
    "make_evader",
    "max_entropy_chain",
    "min_kemeny_reversible",
    "reversible_objective",
    "slem",
]
