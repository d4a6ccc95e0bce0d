"""QP backend ``proxqp``: proximal augmented Lagrangian (ProxSuite), dense or sparse backend.

Called through :func:`qpsolvers.solve_problem`; tolerance names follow qpbenchmark's
solver settings.
"""

NAME = "proxqp"
SPARSE = True
ACTIVE_SET = False  # active set with exact zeros: sqp's reduced QPs by default
WARM_START = True


def tolerance_options(eps_abs: float, eps_rel: float) -> dict:
    return {"eps_abs": eps_abs, "eps_rel": eps_rel,
            "eps_duality_gap_abs": eps_abs, "eps_duality_gap_rel": eps_rel}


def time_limit_options(seconds: float) -> dict:
    return {}


DEFAULTS: dict = {}
