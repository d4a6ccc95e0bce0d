"""QP backend ``ecos``: interior point on an SOCP reformulation.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "ecos"
SPARSE = False
ACTIVE_SET = False  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = False


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"feastol": eps_abs, "abstol": eps_abs, "reltol": eps_rel}


def time_limit_options(seconds: float) -> dict:
    return {}


DEFAULTS: dict = {}
