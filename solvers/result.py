"""``DesignResult``: what every pursuer-design method returns (after SciPy's OptimizeResult)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from meetingtime import PursuerProblem
from meetingtime.problem import balance_flows

__all__ = ["DesignResult", "Timer", "finish", "restore_feasibility"]


@dataclass
class DesignResult:
    """A designed pursuer and an account of how it was found.

    Attributes
    ----------
    P : ndarray
        The pursuer chain (``n x n``).
    objective : float
        Mean meeting time of ``P`` recomputed by the core evaluator (``problem.verify``),
        never the method's own claim (that is ``claimed_objective``).
    status : str
        ``"converged"``, ``"max_iter"``, ``"time_limit"``, ``"qp_failed"``, ...
    success : bool
        The method claims convergence (KKT residual <= tol); see ``verification`` for
        the independent check of feasibility.
    kkt_residual : float
        Scaled first-order residual (:meth:`PursuerProblem.kkt_residual`), recomputed.
    iterations, nfev, ngev, nhev, qp_solves, qp_failures : int
    wall_seconds, eval_seconds, qp_seconds, overhead_seconds : float
        Wall time split into objective/derivative evaluation, QP subproblems and the rest.
    history : list of dict
        One record per iteration (``f``, ``kkt``, ``radius``, ``step``, ``rho``, ...).
    method, qp_solver, start : str
    verification : Verification
    extras : dict
        Method-specific data (e.g. recorded QP subproblems, per-start summaries).
    """

    P: np.ndarray
    objective: float
    claimed_objective: float
    status: str
    success: bool
    kkt_residual: float
    iterations: int
    nfev: int
    ngev: int
    nhev: int
    qp_solves: int
    qp_failures: int
    wall_seconds: float
    eval_seconds: float
    qp_seconds: float
    overhead_seconds: float
    method: str
    qp_solver: str = ""
    start: str = ""
    message: str = ""
    history: list = field(default_factory=list)
    verification: object = None
    extras: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Plain data (no arrays) for JSON and result stores."""
        d = {k: v for k, v in asdict(self).items()
             if k not in ("P", "history", "verification", "extras")}
        if self.verification is not None:
            d["feasible"] = self.verification.feasible
            d["residuals"] = dict(self.verification.residuals)
        # scalar extras (e.g. a verbatim peer's off-graph residual, the multistart total)
        d.update({k: v for k, v in self.extras.items()
                  if isinstance(v, (bool, int, float, str)) and k not in d})
        return d

    def __repr__(self) -> str:
        return (f"DesignResult(method={self.method!r}, qp_solver={self.qp_solver!r}, "
                f"status={self.status!r}, objective={self.objective:.10g}, "
                f"kkt={self.kkt_residual:.1e}, iterations={self.iterations}, "
                f"wall={self.wall_seconds:.3g}s)")


class Timer:
    """Accumulates wall time per category."""

    def __init__(self):
        self.start = time.perf_counter()
        self.qp = 0.0

    def elapsed(self) -> float:
        return time.perf_counter() - self.start


def restore_feasibility(problem: PursuerProblem, x: np.ndarray, iters: int = 200) -> np.ndarray:
    """Clip to the graph's nonnegative orthant, then scale the flows ``F = Π_p P`` to row
    and column sums ``π_p`` (:func:`meetingtime.problem.balance_flows`; ``iters`` bounds
    its Sinkhorn fallback): removes the QP backend's small feasibility errors without
    changing the support (a relative change of the order of those errors)."""
    pi = problem.pi_p
    F = balance_flows(pi[:, None] * np.clip(problem.to_matrix(x), 0.0, None), pi,
                      max_iter=iters)
    P = F / pi[:, None]
    P /= P.sum(1, keepdims=True)
    return problem.from_matrix(P)


def finish(problem: PursuerProblem, x: np.ndarray, *, method: str, status: str,
           claimed: float, tol: float, iterations: int, counters0, timer: Timer,
           qp_solves: int = 0, qp_failures: int = 0, qp_solver: str = "", start: str = "",
           history=None, message: str = "", extras=None, success: bool | None = None,
           multipliers=None) -> DesignResult:
    """Verify ``x`` independently and assemble the result with the timing split."""
    c = problem.counters
    ev_seconds = c.seconds - counters0.seconds
    nfev, ngev, nhev = c.f - counters0.f, c.grad - counters0.grad, c.hvp - counters0.hvp
    P = problem.to_matrix(x)
    ver = problem.verify(P, tol=max(1e-8, 10 * tol))
    # any multipliers bound the residual from above: the LPs only when the cheap
    # candidates (the method's own, least squares) do not already certify ``tol``
    kkt = (problem.kkt_residual(x, multipliers=multipliers, accept_below=tol)
           if np.isfinite(ver.objective) else np.inf)
    wall = timer.elapsed()
    if success is None:
        success = status == "converged"
    return DesignResult(
        P=P, objective=ver.objective, claimed_objective=float(claimed), status=status,
        success=bool(success), kkt_residual=float(kkt), iterations=iterations, nfev=nfev,
        ngev=ngev, nhev=nhev, qp_solves=qp_solves, qp_failures=qp_failures,
        wall_seconds=wall, eval_seconds=ev_seconds, qp_seconds=timer.qp,
        overhead_seconds=max(0.0, wall - ev_seconds - timer.qp), method=method,
        qp_solver=qp_solver, start=start, message=message, history=history or [],
        verification=ver, extras=extras or {},
    )
