"""Accuracy presets (after qpbenchmark's ``default``/``low``/``mid``/``high_accuracy``).

A preset fixes three numbers and maps them onto each method's and each QP backend's own
option names, which every stored run records (``native`` column), so a reader sees what
each solver was actually told:

- ``tol``: the stopping tolerance of the design method (our SQP and mirror descent: the scaled
  KKT residual; SLSQP: ``ftol = tol / 100``; trust-constr: ``gtol``; IPOPT: ``tol``);
- ``qp_eps``: the absolute/relative tolerance of the SQP's QP backend (``eps_abs``,
  ``tol_feas``/``tol_gap_*``, ``primal_tol`` ... as in :mod:`solvers.qp`);
- ``gap`` and ``feas``: the scoring thresholds. A run is a *success* when its chain is
  feasible to ``feas`` (residuals recomputed by the core) and its recomputed objective is
  within ``gap`` (relative) of the best known objective of the instance.

``default`` is what the methods do when called without options (``tol = 1e-8``) scored at
a relative gap of 1e-6, the accuracy issue 4 asks of the SQP.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from .suites import SuiteError

__all__ = ["PRESETS", "Settings", "get_settings", "native_options"]


@dataclass(frozen=True)
class Settings:
    name: str
    tol: float
    qp_eps: float
    gap: float
    feas: float

    def to_dict(self) -> dict:
        return asdict(self)


PRESETS = {
    "default": Settings("default", tol=1e-8, qp_eps=1e-10, gap=1e-6, feas=1e-8),
    "low_accuracy": Settings("low_accuracy", tol=1e-3, qp_eps=1e-5, gap=1e-3, feas=1e-3),
    "mid_accuracy": Settings("mid_accuracy", tol=1e-6, qp_eps=1e-8, gap=1e-6, feas=1e-6),
    "high_accuracy": Settings("high_accuracy", tol=1e-9, qp_eps=1e-11, gap=1e-9, feas=1e-9),
}


def get_settings(name: str) -> Settings:
    if name not in PRESETS:
        raise SuiteError(f"unknown settings preset {name!r}; use one of {sorted(PRESETS)}")
    return PRESETS[name]


def native_options(method: str, qp_solver: str, s: Settings) -> dict:
    """The options each piece of software receives under preset ``s``, in its own names."""
    out: dict = {}
    if method in ("sqp", "sqp-lbfgs", "mirror"):
        out["kkt_tol"] = s.tol
    elif method.startswith("slsqp"):
        out["SLSQP.ftol"] = s.tol * 1e-2
    elif method.startswith("trust-constr"):
        out["trust-constr.gtol"] = s.tol
    elif method.startswith("ipopt"):
        out["ipopt.tol"] = s.tol
    if qp_solver:
        from meetingtime.solvers.qp import get_backend

        opts = get_backend(qp_solver).tolerance_options(s.qp_eps, s.qp_eps)
        out.update({f"{qp_solver}.{k}": v for k, v in opts.items()})
    return out
