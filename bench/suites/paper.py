"""``paper``: the paper's 15 instances (§IV, Tables I–II and Figs. 2–4).

Ring n = 5, 6, complete graph n = 5, 6 and the 3 x 3 grid, each against the random-walk,
the maximum-entropy (unpredictable) and the minimum-Kemeny (fast) evader; ``pi_p = pi_e``:
uniform, except for the RW evader on the grid (its own, degree-proportional, ``pi``).
"""

from . import Instance, Suite

GRAPHS = (("ring5", "ring:5"), ("ring6", "ring:6"), ("complete5", "complete:5"),
          ("complete6", "complete:6"), ("grid3x3", "grid:3x3"))
EVADERS = ("rw", "entropy", "fast")

DESIGN_METHODS = ("sqp/daqp", "sqp/osqp", "sqp/clarabel", "sqp/proxqp", "sqp/piqp",
                  "sqp/quadprog", "sqp/highs", "sqp/cvxopt", "sqp/scs", "sqp/qpalm",
                  "sqp/ecos", "mirror", "slsqp", "slsqp-fd", "trust-constr", "trust-constr-fd",
                  "ipopt", "ipopt-casadi", "slsqp-fd-matrix", "ipopt-casadi-matrix")

SUITE = Suite(
    name="paper",
    kind="design",
    instances=tuple(Instance(f"{g}-{e}", spec, e) for g, spec in GRAPHS for e in EVADERS),
    methods=DESIGN_METHODS,
    description=__doc__.strip().splitlines()[0],
)
