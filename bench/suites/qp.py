"""``qp``: sequences of QP subproblems recorded from deterministic SQP runs (backend
``daqp``, the same start) on grids against the RW evader, each sequence replayed by every
QP backend warm-started from its own previous solution — the warm-start setting of a real
SQP, which qpbenchmark's independent problems do not cover."""

from . import Instance, Suite

BACKENDS = ("osqp", "clarabel", "proxqp", "piqp", "daqp", "quadprog", "highs", "cvxopt",
            "scs", "qpalm", "ecos")

SUITE = Suite(
    name="qp",
    kind="qp",
    instances=tuple(Instance(f"grid{k}x{k}-rw", f"grid:{k}x{k}") for k in (3, 4, 6, 8)),
    methods=BACKENDS,
    description="SQP subproblem sequences replayed across QP backends",
)
