"""IPOPT through CasADi (``pip install casadi`` ships IPOPT 3.14 with MUMPS), twice:

* ``ipopt-casadi``: the paper-literal symbolic model — the dense Kronecker system
  ``(I - (P_e ⊗ P_p) E) v = 1`` inside CasADi's graph, exact automatic differentiation
  (exact Hessian) — what a user would write;
* ``ipopt``: IPOPT fed our adjoint gradient and our exact Hessian (assembled from ``m``
  forward solves, :meth:`PursuerProblem.hessian`) through CasADi ``Callback`` objects —
  the fair peer; ``hessian="limited-memory"`` uses IPOPT's L-BFGS instead;
* ``ipopt-casadi-matrix``: the symbolic model of Problem 1 verbatim, over all ``n²``
  entries of ``P_p`` with ``p_ij = 0`` off the graph as equality rows
  (:func:`solvers._literal.matrix_formulation`).

Both use the same ``2n - 1`` independent linear equalities and ``0 <= x <= 1``.
"""

from __future__ import annotations

import numpy as np

from meetingtime import EvalCounters, PursuerProblem

from ._literal import matrix_formulation
from .result import DesignResult, Timer, finish, restore_feasibility

NAMES = ("ipopt", "ipopt-casadi", "ipopt-casadi-matrix")


def available() -> bool:
    try:
        import casadi

        return casadi.has_nlpsol("ipopt")
    except Exception:
        return False


def _callbacks(problem: PursuerProblem):
    import casadi as ca

    m = problem.m

    def value(x):
        f = problem.objective(np.clip(x, 0, None))
        return f if np.isfinite(f) else 1e12

    class Hess(ca.Callback):
        def __init__(self, name, opts=None):
            ca.Callback.__init__(self)
            self.construct(name, opts or {})

        # inputs (x, F(x), ∇F(x)); outputs d∇F/dx (the Hessian) and d∇F/dF (zero)
        def get_n_in(self):
            return 3

        def get_n_out(self):
            return 2

        def get_sparsity_in(self, i):
            return [ca.Sparsity.dense(m, 1), ca.Sparsity.dense(1, 1),
                    ca.Sparsity.dense(1, m)][i]

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(m, m) if i == 0 else ca.Sparsity(m, 1)

        def eval(self, arg):
            x = np.clip(np.asarray(arg[0]).ravel(), 0, None)
            try:
                H = problem.hessian(x)
            except Exception:  # infinite objective: no curvature information
                H = np.zeros((m, m))
            return [ca.DM(H), ca.DM(ca.Sparsity(m, 1), 0)]

    class Grad(ca.Callback):
        def __init__(self, name, opts=None):
            ca.Callback.__init__(self)
            self.construct(name, opts or {})

        def get_n_in(self):
            return 2

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(m, 1) if i == 0 else ca.Sparsity.dense(1, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(1, m)

        def eval(self, arg):
            x = np.asarray(arg[0]).ravel()
            f, g = problem.value_and_gradient(np.clip(x, 0, None))
            return [ca.DM(g if np.isfinite(f) else np.zeros(m)).T]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self._hess = Hess(name, opts)
            return self._hess

    class Obj(ca.Callback):
        def __init__(self, name, opts=None):
            ca.Callback.__init__(self)
            self.construct(name, opts or {})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(m, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(1, 1)

        def eval(self, arg):
            return [value(np.asarray(arg[0]).ravel())]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self._grad = Grad(name, opts)  # keep a reference: CasADi does not own it
            return self._grad

    return Obj("F")


def _literal_expression(problem: PursuerProblem, x, matrix: bool = False):
    import casadi as ca

    n = problem.n
    if matrix:  # x = vec(P_p), column-major like CasADi's reshape
        P = ca.reshape(x, n, n)
    else:
        P = ca.MX(ca.Sparsity.triplet(n, n, problem.rows.tolist(), problem.cols.tolist()), x)
    K = ca.kron(ca.DM(problem.P_e), ca.densify(P))
    keep = 1.0 - np.eye(n).ravel(order="F")
    A = ca.MX.eye(n * n) - K @ ca.diag(ca.DM(keep))
    v = ca.solve(A, ca.DM.ones(n * n))
    return ca.dot(ca.DM(np.kron(problem.pi_e, problem.pi_p)), v)


def solve(problem: PursuerProblem, x0: np.ndarray, *, variant: str = "ipopt",
          tol: float = 1e-8, time_limit: float | None = None, max_iter: int = 3000,
          hessian: str = "exact", start: str = "", **_) -> DesignResult:
    import casadi as ca

    timer = Timer()
    problem.reset_warm_starts()  # (a solve depends on its start, not on earlier ones)
    c0 = EvalCounters(**vars(problem.counters))
    matrix = variant == "ipopt-casadi-matrix"
    if matrix:
        form = matrix_formulation(problem)
        A, b = form.A, form.b
        x0 = form.lift(np.asarray(x0, float))
    else:
        A, b = problem.constraints()
        A = A.toarray()
    x = ca.MX.sym("x", A.shape[1])
    opts = {"ipopt.tol": tol, "ipopt.max_iter": max_iter, "ipopt.print_level": 0,
            "print_time": False, "ipopt.sb": "yes"}
    if time_limit is not None:
        opts["ipopt.max_wall_time"] = float(time_limit)
    if variant == "ipopt":
        F = _callbacks(problem)
        f = F(x)
        if hessian == "limited-memory":
            opts["ipopt.hessian_approximation"] = "limited-memory"
    else:
        f = _literal_expression(problem, x, matrix=matrix)
    g = ca.DM(A) @ x
    solver = ca.nlpsol("pursuer", "ipopt", {"x": x, "f": f, "g": g}, opts)
    with problem.allowing_infeasible():
        sol = solver(x0=x0, lbx=0, ubx=1, lbg=b, ubg=b)
    stats = solver.stats()
    xs, extras = np.asarray(sol["x"]).ravel(), {}
    if matrix:  # back to the edges; what the solver left off the graph is reported
        extras["off_graph"] = form.off_graph(xs)
        xs = form.drop(xs)
    xs = restore_feasibility(problem, xs)
    ret = stats.get("return_status", "")
    status = "converged" if stats.get("success") else {
        "Maximum_WallTime_Exceeded": "time_limit", "Maximum_Iterations_Exceeded": "max_iter",
    }.get(ret, f"failed: {ret}")
    out = finish(problem, xs, method=variant, status=status, claimed=float(sol["f"]),
                 tol=tol, iterations=int(stats.get("iter_count", 0)), counters0=c0,
                 timer=timer, start=start, message=ret, extras=extras)
    if variant.startswith("ipopt-casadi"):  # evaluation happens inside CasADi's graph
        t_eval = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
        out.eval_seconds += t_eval
        out.nfev += int(stats.get("n_call_nlp_f", 0))
        out.overhead_seconds = max(0.0, out.wall_seconds - out.eval_seconds)
    return out
