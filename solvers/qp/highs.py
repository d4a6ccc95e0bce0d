"""QP backend ``highs``: active set (HiGHS QP), sparse.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "highs"
SPARSE = True
ACTIVE_SET = False  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = False


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"dual_feasibility_tolerance": eps_abs, "primal_feasibility_tolerance": eps_abs}


def time_limit_options(seconds: float) -> dict:
    return {"time_limit": seconds}


DEFAULTS: dict = {"output_flag": False}
