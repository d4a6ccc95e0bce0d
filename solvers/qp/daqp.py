"""QP backend ``daqp``: dual active set, dense.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "daqp"
SPARSE = False
ACTIVE_SET = True  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = False
# set-up (Cholesky of H, constraint products) cubic in the variables, dominant in sqp's QPs:
# sqp eliminates the row sums for it by default (solvers.rowsum)
ELIMINATE_ROW_SUMS = True


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"primal_tol": eps_abs, "dual_tol": eps_abs}


def time_limit_options(seconds: float) -> dict:
    return {}


DEFAULTS: dict = {}
