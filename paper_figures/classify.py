"""Name a designed pursuer the way Tables I–II of the paper do.

``classify_chain`` names one chain by its structure: ``stationary`` (the identity),
``P_e^T`` (the evader's chain reversed; for uniform ``pi`` the time reversal), ``Hamiltonian
tour`` (a permutation matrix that is one ``n``-cycle) or ``other``.
``best_response`` names the *optimal set*: the classes of every optimum the optimizer
reached from several starts, plus every canonical strategy (stationary, ``P_e^T``, the two
tours) whose objective equals the optimum within ``rtol`` — or ``arbitrary`` when the
objective is flat over random feasible pursuers (the paper's complete-graph lemma). A
canonical strategy better than every optimizer run becomes the answer, and
``optimizer_missed`` says so (the SQP is a local method).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from meetingtime.solvers import PursuerProblem, design_pursuer, starting_points

import meetingtime as mt

__all__ = ["BestResponse", "best_response", "classify_chain", "is_tour"]


def is_tour(P, atol: float = 1e-6) -> bool:
    """``P`` is (within ``atol``) a permutation matrix whose permutation is one cycle."""
    P = np.asarray(P, float)
    n = P.shape[0]
    R = np.round(P)
    if not np.allclose(P, R, atol=atol) or not np.allclose(R.sum(0), 1) \
            or not np.allclose(R.sum(1), 1):
        return False
    succ = R.argmax(1)
    seen, v = set(), 0
    for _ in range(n):
        seen.add(v)
        v = succ[v]
    return len(seen) == n and v == 0


def classify_chain(P, P_e, atol: float = 1e-5) -> str:
    """Structural name of one pursuer chain (see the module docstring)."""
    P = np.asarray(P, float)
    if np.allclose(P, np.eye(P.shape[0]), atol=atol):
        return "stationary"
    if np.allclose(P, np.asarray(P_e, float).T, atol=atol):
        return "P_e^T"
    if is_tour(P, atol):
        return "Hamiltonian tour"
    return "other"


@dataclass
class BestResponse:
    """The optimal set of one instance, named."""

    label: str
    objective: float
    classes: list[str]
    equally_good: dict[str, float]
    flat: bool
    flat_spread: float
    P: np.ndarray
    runs: list[dict] = field(default_factory=list)
    optimizer_missed: bool = False


def _objective(problem: PursuerProblem, P) -> float:
    ver = problem.verify(P, tol=1e-8)
    return float(ver.objective) if ver.feasible else np.nan


def _candidates(problem: PursuerProblem) -> dict[str, np.ndarray]:
    n, A = problem.n, problem.adjacency
    out = {"stationary": np.eye(n)}
    R = problem.P_e.T
    if np.all(R[~A] == 0) and np.allclose(R.sum(1), 1):
        out["P_e^T"] = R
    if np.allclose(problem.pi_p, 1.0 / n):
        ring = np.roll(np.eye(n), 1, axis=1)  # i -> i + 1: a tour when the ring is a subgraph
        for name, T in (("Hamiltonian tour", ring), ("Hamiltonian tour (reversed)", ring.T)):
            if np.all(T[~A] == 0) and classify_chain(T, problem.P_e) == "Hamiltonian tour":
                out[name] = T
    return out


def best_response(problem: PursuerProblem, *, starts: int = 6, seed: int = 0,
                  flat_samples: int = 20, rtol: float = 1e-6, method: str = "sqp",
                  qp_solver: str = "daqp") -> BestResponse:
    """Design from ``starts`` starting points and name the optimal set."""
    runs = []
    for label, x0 in starting_points(problem, starts, seed):
        res = design_pursuer(problem, method=method, qp_solver=qp_solver, x0=x0, tol=1e-9)
        if res.verification.feasible and np.isfinite(res.objective):
            runs.append({"start": label, "objective": res.objective, "P": res.P,
                         "class": classify_chain(res.P, problem.P_e), "kkt": res.kkt_residual})
    if not runs:
        raise mt.MeetingTimeError(f"{problem.name}: no start gave a verified feasible pursuer")
    cands = {}
    for name, C in _candidates(problem).items():
        f = _objective(problem, C)
        if np.isfinite(f):
            cands[name.replace(" (reversed)", "")] = (f, C)
    best = min(runs, key=lambda r: r["objective"])
    F, P = best["objective"], best["P"]
    for _name, (f, C) in cands.items():  # a canonical strategy the optimizer missed
        if f < F:
            F, P = f, C
    good = [r for r in runs if r["objective"] <= F * (1 + rtol)]
    vals = [_objective(problem, problem.to_matrix(problem.random_feasible(seed + 100 + k)))
            for k in range(flat_samples)]
    spread = float(np.nanmax(np.abs(np.array(vals) - F)) / F)
    flat = spread <= rtol
    equal = {name: f for name, (f, _) in cands.items() if f <= F * (1 + rtol)}
    classes = sorted({r["class"] for r in good} | set(equal), key=_order)
    classes = [c for c in classes if c != "other"] or ["other"]
    label = "arbitrary" if flat else " or ".join(classes)
    return BestResponse(label, F, classes, equal, flat, spread, P, runs,
                        optimizer_missed=F < best["objective"] * (1 - rtol))


def _order(c: str) -> int:
    return {"stationary": 0, "P_e^T": 1, "Hamiltonian tour": 2}.get(c, 3)
