"""QP backend ``daqp``: dual active set, dense.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "daqp"
SPARSE = False
ACTIVE_SET = True  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = False


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"primal_tol": eps_abs, "dual_tol": eps_abs}


def time_limit_options(seconds: float) -> dict:
    return {}


DEFAULTS: dict = {}
