"""solvers: the nonconvex pursuer-design problem (Problem 1 of the paper).

- :func:`design_pursuer` — one entry point; ``method="sqp"`` is ours (SQP over a QP
  backend chosen by name), ``"sqp-lbfgs"`` the same with a limited-memory model and sparse
  lifted QPs for graphs with many edges (:mod:`solvers.lbfgs`), ``"mirror"`` our entropic
  mirror descent; the peers are SciPy's
  ``slsqp``/``trust-constr`` (with ``-fd`` finite-difference variants of the paper-literal
  objective) and IPOPT through CasADi (``ipopt``: our gradient; ``ipopt-casadi``: the
  paper-literal symbolic model); ``slsqp-fd-matrix`` and ``ipopt-casadi-matrix`` take
  Problem 1 verbatim, over all ``n²`` entries of ``P_p``.
- :func:`basin_hopping` — monotonic basin hopping around any of those methods
  (``design_pursuer(..., hops=K, hop_alpha=α, time_limit=T)``).
- :func:`relink` — the best of several local minima combined patch by patch
  (:mod:`solvers.relink`; ``design_pursuer(..., starts=W, hop_relink=f)`` for the ends
  of W runs).
- :func:`build_problem` — an instance from a graph spec and an evader name (the paper's
  convention ``pi_p = pi_e``).
- :func:`fast_evader` — the paper's fast evader (minimum Kemeny constant over all chains).
- :class:`PursuerProblem` (from the core) and :class:`DesignResult`.
"""

from meetingtime import PursuerProblem

from .api import METHODS, available_methods, design_pursuer, starting_points
from .evaders import fast_evader
from .hopping import basin_hopping
from .problems import build_problem
from .qp import available_backends
from .relink import relink
from .result import DesignResult

__all__ = [
    "METHODS",
    "DesignResult",
    "PursuerProblem",
    "available_backends",
    "available_methods",
    "basin_hopping",
    "build_problem",
    "design_pursuer",
    "fast_evader",
    "relink",
    "starting_points",
]
