"""meetingtime: meeting times of random walks for robotic surveillance.

Implements Duan, George, Patel, Bullo, *Robotic Surveillance Based on the Meeting Time
of Random Walks*: exact meeting times (Theorem 1), the mean meeting time (Definition 1),
hitting times and the Kemeny constant (the corollary of §III), adjoint gradients and
Hessian-vector products, and the capture-time distribution.

Conventions: ``M[i, j]`` has the pursuer at ``i`` and the evader at ``j``; ``vec`` is
column-major; graphs carry self-loops; the Kemeny constant counts first passage at
``t >= 1`` with return times included (a Hamiltonian tour gives ``(n + 1)/2``).
"""

from . import chains, graphs, linsolve, reduction
from .chains import (
    ChainStructure,
    StationaryDistributions,
    chain_structure,
    check_distribution,
    is_reversible,
    random_walk,
    stationary_distribution,
    stationary_distributions,
    time_reversal,
    validate_chain,
)
from .errors import (
    DimensionMismatchError,
    GraphError,
    InvalidChainError,
    InvalidDistributionError,
    InvalidOptionError,
    MeetingTimeError,
    MemoryBudgetError,
    MethodFallbackWarning,
    NonUniqueStationaryError,
    SolverError,
    UnknownMethodError,
)
from .finiteness import finite_pairs
from .meeting import (
    MeetingTimes,
    hitting_times,
    kemeny_constant,
    mean_meeting_time,
    mean_meeting_time_grad,
    mean_meeting_time_hvp,
    meeting_system,
    meeting_times,
    solve_meeting_times,
)
from .problem import EvalCounters, PursuerProblem, Verification
from .simulation import SimulationResult, capture_probability, simulate_meeting

__version__ = "0.1.0"

__all__ = [
    "ChainStructure",
    "DimensionMismatchError",
    "EvalCounters",
    "GraphError",
    "InvalidChainError",
    "InvalidDistributionError",
    "InvalidOptionError",
    "MeetingTimeError",
    "MeetingTimes",
    "MemoryBudgetError",
    "MethodFallbackWarning",
    "NonUniqueStationaryError",
    "PursuerProblem",
    "SimulationResult",
    "SolverError",
    "StationaryDistributions",
    "UnknownMethodError",
    "Verification",
    "capture_probability",
    "chain_structure",
    "chains",
    "check_distribution",
    "finite_pairs",
    "graphs",
    "hitting_times",
    "is_reversible",
    "kemeny_constant",
    "linsolve",
    "mean_meeting_time",
    "mean_meeting_time_grad",
    "mean_meeting_time_hvp",
    "meeting_system",
    "meeting_times",
    "random_walk",
    "reduction",
    "simulate_meeting",
    "solve_meeting_times",
    "stationary_distribution",
    "stationary_distributions",
    "time_reversal",
    "validate_chain",
]
