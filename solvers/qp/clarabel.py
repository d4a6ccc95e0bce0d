"""QP backend ``clarabel``: interior point (conic), sparse.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "clarabel"
SPARSE = True
ACTIVE_SET = False  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = False


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"tol_feas": eps_abs, "tol_gap_abs": eps_abs, "tol_gap_rel": eps_rel}


def time_limit_options(seconds: float) -> dict:
    return {"time_limit": seconds}


DEFAULTS: dict = {}
