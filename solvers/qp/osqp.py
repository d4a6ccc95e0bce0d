"""QP backend ``osqp``: ADMM, sparse; warm-started from the previous step (initvals).

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "osqp"
SPARSE = True
ACTIVE_SET = False  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = True


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"eps_abs": eps_abs, "eps_rel": eps_rel}


def time_limit_options(seconds: float) -> dict:
    return {"time_limit": seconds}


DEFAULTS: dict = {"polishing": True, "max_iter": 100_000, "raise_error": False}
