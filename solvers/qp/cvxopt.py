"""QP backend ``cvxopt``: interior point, dense or sparse.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "cvxopt"
SPARSE = True
ACTIVE_SET = False  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = True


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"feastol": eps_abs, "abstol": eps_abs, "reltol": eps_rel}


def time_limit_options(seconds: float) -> dict:
    return {}


DEFAULTS: dict = {}
