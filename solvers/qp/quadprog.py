"""QP backend ``quadprog``: Goldfarb-Idnani dual active set, dense, positive definite
Hessian only; exact (no tolerances).

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "quadprog"
SPARSE = False
ACTIVE_SET = True  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = False


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {}


def time_limit_options(seconds: float) -> dict:
    return {}


DEFAULTS: dict = {}
