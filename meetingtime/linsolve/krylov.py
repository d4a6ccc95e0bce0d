"""``"krylov"``: matrix-free Krylov solves built on the deflated Stein operator.

Never forms an ``n^2 x n^2`` matrix.  ``L(X) = G~(X) - Π(X) + P Diag(diag X) Q^T``,
where ``G~`` is the deflated Stein operator (:mod:`meetingtime.linsolve.stein`) and
``Π(X) = (π_p^T X π_e) 1 1^T`` its deflation, so the solution has the form (NOTES.md,
*exact alternative*)

    X = G~^{-1}(C) + φ 1 1^T - G~^{-1}(P Diag(d) Q^T),     d = diag X,  φ = π_p^T X π_e,

with the ``n + 1`` unknowns fixed by the *capacitance* system

    (I + K) d - φ 1 = diag G~^{-1}(C),      Σ_i π_p[i] π_e[i] d_i = π_p^T C π_e,

``K d = diag G~^{-1}(P Diag(d) Q^T)``.  ``I + K`` is well conditioned (condition number
about 3.5 on the 20 x 20 grid, growing slowly), so GMRES on this small system takes an
almost ``n``-independent number of iterations, each two ``n x n`` products.  The adjoint
has the mirror form ``Λ = G~^{-*}(C) + ψ π_p π_e^T - G~^{-*}(Diag e)``,
``(I + K') e - ψ w = diag(P^T G~^{-*}(C) Q)``, ``1^T e = 1^T C 1``.

The last equation is ``π_p^T L(X) π_e = Σ_i π_p[i] π_e[i] X_ii`` (true of the solution
whatever the deflation), so the form holds for any deflation with ``G~(1 1^T) = 1 1^T``:
also the half-Schur one (:class:`~meetingtime.linsolve.stein.HalfSchurStein`), whose
helpers go through ``G~^{-1}`` itself.  A pursuer with ``k`` closed classes (``k`` unit
products ``λ = μ = 1``) gets ``k`` border rows and columns (``_capk_forward``).

That path needs every pair finite and unit eigenvalue products ``λ = μ = 1`` only;
otherwise (periodic pairs, or the Schur form of both chains) GMRES runs on the full ``n^2``
system ``L_U G~^{-1} y = c``, ``x = G~^{-1} y``, whose residual is the true residual.
"""

from __future__ import annotations

import inspect
import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverError
from .base import MeetingSystem, MethodSpec
from .stein import UNIT_TOL, SteinPreconditioner

NAME = "krylov"
NEAR_STOCHASTIC_DIRECT = 1e-8    # row-sum error up to which the capacitance formulas are used
NEAR_STOCHASTIC_REFINED = 1e-3   # ... and up to which they serve as approximate inverses


def memory_bytes(n: int, nnz_p: int, nnz_e: int, restart: int = 40) -> int:
    return 8 * n**2 * (restart + 16) + 16 * 4 * n**2


def _as_operator(P):
    """CSR for sparse-looking chains (matvec ``O(nnz n)``), dense otherwise."""
    if sp.issparse(P):
        return sp.csr_array(P) if P.nnz < 0.25 * P.shape[0] ** 2 else P.toarray()
    P = np.asarray(P, dtype=float)
    return sp.csr_array(P) if np.count_nonzero(P) < 0.25 * P.size else P


class KrylovSystem(MeetingSystem):
    method = NAME

    def __init__(
        self,
        P_p,
        P_e,
        finite,
        *,
        rtol: float = 1e-12,
        restart: int = 40,
        maxiter: int = 50,
        preconditioner: str = "auto",
        basis_p=None,
        basis_e=None,
        capacitance_preconditioner=None,
        kernel_e=None,
    ):
        super().__init__(_as_operator(P_p), _as_operator(P_e), finite)
        t = time.perf_counter()
        self.rtol, self.restart, self.maxiter = rtol, restart, maxiter
        # LU factors of the bordered capacitance matrix of an earlier chain with the same
        # stationary distributions (PursuerProblem keeps the last Hessian's): a
        # preconditioner for the capacitance GMRES, exact when the chains agree
        self._cap_pre = capacitance_preconditioner
        # nearly stochastic (an optimizer's iterate off by rounding, e.g. SLSQP's rows off by
        # 3e-7 at n = 400): the capacitance form is then an approximate inverse, iterative
        # refinement on the true residual (_refined) finishes, and the unit eigenvalue
        # product, off by as much as the rows, is still deflated
        err = max(_row_sum_error(P_p), _row_sum_error(P_e))
        self._near_stochastic = err > 1e-12
        self._refine_steps = 8 if self._near_stochastic else 2
        self._direct_ok = err <= NEAR_STOCHASTIC_DIRECT
        self.pre = (
            None if preconditioner == "none"
            else SteinPreconditioner(P_p, P_e, preconditioner, basis_p, basis_e,
                                     unit_tol=max(UNIT_TOL, 100 * err))
        )
        self._cap = None
        self._cap_classes = None
        if self.pre is not None:
            self.stats.notes.append(f"stein:{self.pre.kind}, deflated {self.pre.n_deflated}")
            if (self.all_finite and err <= NEAR_STOCHASTIC_REFINED
                    and self.pre.kind in ("symmetric", "eig", "half-schur")
                    and self.pre.n_deflated == 1):
                self._cap = (_left_unit_vector(P_p), _left_unit_vector(P_e))
                self.stats.notes.append("capacitance")
                Kd = None if kernel_e is None else self.pre.capacitance_approximation(kernel_e)
                if Kd is not None:
                    # this chain's capacitance matrix to the kernel's accuracy: its inverse
                    # preconditions the capacitance GMRES (one or two steps instead of
                    # about 17 in an ad hoc 20 x 20 profile), better than an earlier
                    # chain's exact LU.  An explicit inverse by NumPy's LAPACK, not SciPy's
                    # LU: NumPy and SciPy wheels each bundle an OpenBLAS, and with two BLAS
                    # threads on two cores a SciPy factorisation right after NumPy's
                    # products waits for NumPy's spinning threads (a 401 x 401 LU took
                    # 43 ms instead of 2)
                    self._cap_pre = np.linalg.inv(self._bordered_matrix(Kd))
                    self.stats.notes.append(f"kernel rank {kernel_e.rank}")
            elif (self.all_finite and self._direct_ok and self.pre.kind in ("symmetric", "eig")
                  and self.pre.n_deflated > 1):
                self._cap_classes = _unit_eigenvectors(self.pre, P_e)
                if self._cap_classes is not None:
                    self.stats.notes.append(f"capacitance, {self.pre.n_deflated} classes")
        self.stats.setup_seconds += time.perf_counter() - t

    # --- the capacitance path -----------------------------------------------------------
    def _small_gmres(self, matvec, rhs, z0, adjoint: bool = False, rtol: float | None = None):
        m = rhs.size
        pre = None
        cap = self._cap_pre
        if isinstance(cap, np.ndarray) and cap.shape == (m, m):  # an explicit inverse
            if adjoint:
                def pre(v):
                    v = np.array(v, float)
                    v[-1] = -v[-1]
                    out = v @ cap
                    out[-1] = -out[-1]
                    return out
            else:
                def pre(v):
                    return cap @ v
        elif cap is not None and cap[0].shape == (m, m):  # LU factors
            if adjoint:  # the adjoint bordered matrix is D B^T D, D = diag(1, ..., 1, -1)
                def pre(v):
                    v = np.array(v, float)
                    v[-1] = -v[-1]
                    out = sla.lu_solve(cap, v, trans=1, check_finite=False)
                    out[-1] = -out[-1]
                    return out
            else:
                def pre(v):
                    return sla.lu_solve(cap, v, check_finite=False)
        # convergence is judged on the true residual by _refined
        z, its = dense_gmres(matvec, rhs, z0, pre, rtol=self.rtol * 1e-1 if rtol is None else rtol,
                             restart=min(m, 200), cycles=self.maxiter)
        self.stats.iterations += its
        return z

    def _cap_forward(self, C, x0, rtol=None):
        pre, (pi_p, pi_e) = self.pre, self._cap
        n, w = self.n, pi_p * pi_e
        # scaled bordered system: unit column 1/sqrt(n) for φ, unit row w/||w||
        sw, sn = np.linalg.norm(w), np.sqrt(n)
        G0 = pre.inverse(C)
        rhs = np.append(np.diag(G0), (pi_p @ C @ pi_e) / sw)

        def matvec(z):
            d, phi = z[:n], z[n] / sn
            return np.append(d + pre.diag_inverse_of_sandwich_diag(d) - phi, (w @ d) / sw)

        z0 = None if x0 is None else np.append(np.diag(x0), (pi_p @ x0 @ pi_e) * sn)
        z = self._small_gmres(matvec, rhs, z0, rtol=rtol)
        return G0 + z[n] / sn - pre.inverse_of_sandwich_diag(z[:n])

    def _cap_adjoint(self, C, x0, rtol=None):
        pre, (pi_p, pi_e) = self.pre, self._cap
        n, w = self.n, pi_p * pi_e
        sw, sn = np.linalg.norm(w), np.sqrt(n)
        G0 = pre.inverse_adjoint(C)
        rhs = np.append(self._diag_pt_y_q(G0), C.sum() / sn)

        # scaled bordered system: unit column w/||w|| for ψ, unit row 1/sqrt(n)
        def matvec(z):
            e, psi = z[:n], z[n] / sw
            rest = e + pre.diag_sandwich_of_adjoint_inverse_of_diag(e) - psi * w
            return np.append(rest, e.sum() / sn)

        z0 = None if x0 is None else np.append(self._diag_pt_y_q(x0), x0.sum() * sw)
        z = self._small_gmres(matvec, rhs, z0, adjoint=True, rtol=rtol)
        return G0 + (z[n] / sw) * np.outer(pi_p, pi_e) - pre.adjoint_inverse_of_diag(z[:n])

    # --- the capacitance path with k recurrent classes of the pursuer --------------------
    # (NOTES.md's capacitance form with the one unit product replaced by k: the pursuer's
    # right and left unit eigenvectors h_a, l_a (P h_a = h_a, P^T l_a = l_a) and the
    # evader's 1, π_e.  G~ deflates the k products λ_a μ = 1, G~^{-1}(h_a 1^T) = h_a 1^T, and
    #     X = G~^{-1}(C) + Σ_a φ_a h_a 1^T - G~^{-1}(P Diag(d) Q^T),
    #     (I + K) d - H φ = diag G~^{-1}(C),    Σ_i l_a[i] π_e[i] d_i = l_a^T C π_e,
    # the last from l_a^T L(X) π_e = Σ_i l_a[i] π_e[i] X_ii; the adjoint mirrors it with
    # Λ = G~^{-*}(C) + Σ_a ψ_a l_a π_e^T - G~^{-*}(Diag e), Σ_i h_a[i] e_i = h_a^T C 1.
    # Any basis of the two eigenspaces gives the same X: the bordered rows and columns
    # change by invertible k x k maps only.)
    def _capk_forward(self, C, x0, rtol=None):
        pre, (H, L, pi_e) = self.pre, self._cap_classes
        n = self.n
        Wk = (L * pi_e).T  # n x k: rows l_a ⊙ π_e
        G0 = pre.inverse(C)
        rhs = np.concatenate([np.diag(G0), L @ C @ pi_e])

        def matvec(z):
            d, phi = z[:n], z[n:]
            return np.concatenate([d + pre.diag_inverse_of_sandwich_diag(d) - H @ phi,
                                   Wk.T @ d])

        z = self._small_gmres(matvec, rhs, None, rtol=rtol)  # (no warm start: such points are rare)
        return G0 + (H @ z[n:])[:, None] - pre.inverse_of_sandwich_diag(z[:n])

    def _capk_adjoint(self, C, x0, rtol=None):
        pre, (H, L, pi_e) = self.pre, self._cap_classes
        n = self.n
        Wl = (L * pi_e).T  # n x k: columns l_a ⊙ π_e
        G0 = pre.inverse_adjoint(C)
        rhs = np.concatenate([self._diag_pt_y_q(G0), H.T @ C.sum(axis=1)])

        def matvec(z):
            e, psi = z[:n], z[n:]
            rest = e + pre.diag_sandwich_of_adjoint_inverse_of_diag(e) - Wl @ psi
            return np.concatenate([rest, H.T @ e])

        z = self._small_gmres(matvec, rhs, None, adjoint=True, rtol=rtol)
        return G0 + np.outer(L.T @ z[n:], pi_e) - pre.adjoint_inverse_of_diag(z[:n])

    def solve_many(self, Cs):
        """Many right-hand sides: with the capacitance path, form the ``(n+1) x (n+1)``
        bordered capacitance matrix explicitly (``n + 1`` applications, ``O(n^4)``) and
        LU-factor it once; every solve is then direct (seven ``n x n`` products, no GMRES)."""
        if not self.has_rank_one_contractions or len(Cs) < max(4, self.n // 8):
            return super().solve_many(Cs)
        t = time.perf_counter()
        pre, (pi_p, pi_e) = self.pre, self._cap
        n, w = self.n, pi_p * pi_e
        sw, sn = np.linalg.norm(w), np.sqrt(n)
        cap_lu = self._capacitance_lu()
        Cs = np.asarray(Cs, float)
        V, Vinv, W, Winv = pre.V, pre.Vinv, pre.W, pre.Winv
        A1 = _lmul(V, pre.div_R(_rmul(_lmul(Vinv, Cs), Winv.T)))  # V G~-coordinates of C
        g = np.einsum("kib,ib->ki", A1, W)                        # diag G~^{-1}(C_k)
        c0 = np.einsum("kij,j->ki", Cs, pi_e) @ pi_p / sw
        z = sla.lu_solve(cap_lu, np.vstack([g.real.T, c0]))  # (n + 1, k)
        d, phi = z[:n].T, z[n] / sn
        Y2 = pre.mul_Rt(_rmul(Vinv[None, :, :] * d[:, None, :], Winv.T))
        X = _rmul(A1 - _lmul(V, Y2), W.T)
        out = (X.real if np.iscomplexobj(X) else X) + phi[:, None, None]
        self.stats.solves += len(Cs)
        self.stats.solve_seconds += time.perf_counter() - t
        return out

    def _capacitance_lu(self, Kd: np.ndarray | None = None):
        """LU factors of the ``(n+1) x (n+1)`` bordered capacitance matrix (built once from
        ``K``, whose column ``k`` is ``diag G~^{-1}(P Diag(e_k) Q^T)``: ``n`` applications,
        unless ``Kd`` is given)."""
        if getattr(self, "_cap_lu", None) is None:
            n = self.n
            if Kd is None:
                Kd = np.empty((n, n))
                for k in range(n):
                    e = np.zeros(n)
                    e[k] = 1.0
                    Kd[:, k] = self.pre.diag_inverse_of_sandwich_diag(e)
            self._cap_lu = sla.lu_factor(self._bordered_matrix(Kd))
        return self._cap_lu

    def _bordered_matrix(self, Kd: np.ndarray) -> np.ndarray:
        """``[[I + K, -1/sqrt(n)], [w^T/||w||, 0]]``, ``w = π_p ⊙ π_e``: the scaled bordered
        capacitance matrix of :meth:`_cap_forward`."""
        pi_p, pi_e = self._cap
        n, w = self.n, pi_p * pi_e
        Bm = np.zeros((n + 1, n + 1))
        Bm[:n, :n] = np.eye(n) + Kd
        Bm[:n, n] = -1.0 / np.sqrt(n)
        Bm[n, :n] = w / np.linalg.norm(w)
        return Bm

    @property
    def has_rank_one_contractions(self) -> bool:
        """The capacitance path in spectral coordinates (not the half-Schur form) with
        (nearly) stochastic chains: its formulas are then exact to rounding and need no
        refinement."""
        return (self._cap is not None and self._direct_ok
                and self.pre.kind in ("symmetric", "eig"))

    def rank_one_contractions(self, Q, T, rows, cols, batch: int | None = None):
        r"""``H[e, k] = Σ_{h ≠ b_e} T[a_e, h] X_k[b_e, h]`` for ``L(X_k) = e_{r_k} Q[c_k, :]``,
        over the edges ``(a_e, b_e)`` and ``(r_k, c_k)`` given by ``(rows, cols)``.

        The first term of the exact Hessian (:meth:`PursuerProblem.hessian`) without its
        ``m`` solves: in the spectral coordinates of the capacitance form (module
        docstring) ``X_k = V Z_k W^T + φ_k 1 1^T`` with

            Z_k = (a b^T) / R - (V^{-1} Diag(d_k) W^{-T}) ⊙ Rt,
            a = V^{-1} e_{r_k},   b = W^{-1} Q[c_k, :]^T,

        so with ``Ŵ = W^T T^T``, ``Y_c = ((1/R) ⊙ 1 b^T) Ŵ`` (one product per *node* ``c``,
        shared by the edges of column ``c``) and ``J_i = ((Rt ⊙ 1 W^{-1}[:, i]^T) Ŵ)``
        (with a real-form basis each multiplier is two real terms,
        :meth:`PairMultiplier.terms`, and each product two real GEMMs):

            (V Z_k Ŵ)[b, a] = Σ_p V[b, p] a_p Y_c[p, a]
                             - Σ_i d_k[i] Σ_p V[b, p] V^{-1}[p, i] J_i[p, a],

        the capacitance unknowns ``(d_k, φ_k)`` of all ``k`` from one LU solve, and
        ``H[e, k] = (V Z_k Ŵ)[b_e, a_e] + φ_k Σ_h T[a_e, h] - T[a_e, b_e] d_k[b_e]``
        (``X_k[b, b] = d_k[b]``).  Cost ``O(n^4 + m^2 n)`` instead of ``m`` solves of
        ``O(n^3)`` each.  Needs the capacitance path (:attr:`has_rank_one_contractions`).
        """
        if not self.has_rank_one_contractions:
            raise SolverError("rank_one_contractions needs the capacitance path and "
                              "stochastic chains")
        t = time.perf_counter()
        pre, (pi_p, pi_e) = self.pre, self._cap
        n, w = self.n, pi_p * pi_e
        sw, sn = np.linalg.norm(w), np.sqrt(n)
        V, Vinv, W, Winv = pre.V, pre.Vinv, pre.W, pre.Winv
        Q, T = np.asarray(Q, float), np.asarray(T, float)
        rows, cols = np.asarray(rows), np.asarray(cols)
        m = rows.size
        dtype = np.result_type(V, W, float)
        What_W = np.hstack([W.T @ T.T, W.T])          # [Ŵ | W^T]
        B = Winv @ Q.T                                 # column c: W^{-1} Q[c, :]^T
        # F ⊙ (a b^T) = Σ_t F_t ⊙ (a[pa_t] b[pb_t]^T): one term with complex coordinates,
        # two with a real-form basis (PairMultiplier.terms)
        inv_terms, rt_terms = pre.div_R.terms(), pre.mul_Rt.terms()

        def perm(X, p):  # rows of X permuted (None: as they are)
            return X if p is None else X[p]

        VB = V[cols, :]                                # V[b_e, p]
        S = np.zeros((m, m), dtype)
        g = np.zeros((n, m), dtype)
        J = np.zeros((m, n), dtype)
        Kd = np.zeros((n, n)) if getattr(self, "_cap_lu", None) is None else None
        batch = batch or max(1, min(64, int(4e7 // (n * n))))
        by_col = [np.flatnonzero(cols == c) for c in range(n)]
        for s0 in range(0, n, batch):
            cs = np.arange(s0, min(n, s0 + batch))
            # Y_c and U_c = ((F_t ⊙ 1 b_c^T) [Ŵ | W^T] for a batch of c: one GEMM a term
            # (the J_i need only Ŵ unless the capacitance matrix is built here)
            YU = [((F[None] * perm(B, pb)[:, cs].T[:, None, :]).reshape(-1, n)
                   @ What_W).reshape(cs.size, n, 2 * n) for F, _, pb in inv_terms]
            Wj = What_W if Kd is not None else What_W[:, :n]
            JU = [((F[None] * perm(Winv, pb)[:, cs].T[:, None, :]).reshape(-1, n)
                   @ Wj).reshape(cs.size, n, -1) for F, _, pb in rt_terms]
            for j, c in enumerate(cs):
                for (_, pa, _), JUt in zip(rt_terms, JU, strict=True):
                    vc = perm(Vinv, pa)[:, c]
                    J[:, c] += (VB * JUt[j, :, rows]) @ vc
                    if Kd is not None:  # the capacitance matrix's column c, same GEMM
                        Kd[:, c] += ((V * JUt[j, :, n:].T) @ vc).real
                ks = by_col[c]
                if ks.size == 0:
                    continue
                for (_, pa, _), YUt in zip(inv_terms, YU, strict=True):
                    Yc, Uc = YUt[j, :, :n], YUt[j, :, n:]
                    A = perm(Vinv, pa)[:, rows[ks]]
                    S[:, ks] += (VB * Yc[:, rows].T) @ A
                    g[:, ks] += (V * Uc.T) @ A
        c0 = pi_p[rows] * (Q[cols] @ pi_e) / sw
        z = sla.lu_solve(self._capacitance_lu(Kd), np.vstack([g.real, c0]))
        d, phi = z[:n], z[n] / sn                      # (n, m), (m,)
        main = S - J @ d
        H = (main.real if np.iscomplexobj(main) else main)
        H += np.outer(T.sum(1)[rows], phi) - T[rows, cols][:, None] * d[cols, :]
        self.stats.solves += m
        self.stats.solve_seconds += time.perf_counter() - t
        return H

    def _diag_pt_y_q(self, Y):
        """``diag(P_p^T Y P_e)``."""
        PtY = self.P_p.T @ Y
        Qt = self.P_e.T.toarray() if sp.issparse(self.P_e) else self.P_e.T
        return np.einsum("ib,ib->i", PtY, Qt)

    def _refined(self, solve, op, C, x0):
        """``solve`` plus iterative refinement on the true residual (two steps at most,
        eight for chains whose rows are off by more than rounding; each correction solved
        to the relative accuracy ``0.1 rtol / res`` it needs, not to ``rtol``).  Where that does not
        reach ``rtol`` (rows off by more than about ``1e-5``: the capacitance formulas are
        then an approximate inverse ``M`` whose error grows with the row error), GMRES on
        the full system ``L M y = C``, ``X = M y``, finishes (an optimizer's slightly
        infeasible iterate; plain Stein-preconditioned GMRES converges slowly there)."""
        t = time.perf_counter()
        C = np.asarray(C, dtype=float)
        X = solve(C, None if x0 is None else np.asarray(x0, float))
        cnorm = max(np.linalg.norm(C), 1e-300)
        res = np.linalg.norm(op(X) - C) / cnorm
        for _ in range(self._refine_steps):
            if res <= self.rtol:
                break
            # the correction needs relative accuracy rtol / res only (a tenth of it, for
            # safety), not rtol: the first solve's residual is rounding in the G~^{-1}
            # applications (a few 1e-12 of ||C|| for adjoint solves at n = 400, seen while
            # writing this), and a correction to full accuracy cost as many GMRES steps as
            # the solve itself
            X = X + solve(C - op(X), None, rtol=min(0.1, 0.1 * self.rtol / res))
            res = np.linalg.norm(op(X) - C) / cnorm
        self.stats.solve_seconds += time.perf_counter() - t
        if res > self.rtol and self._near_stochastic:
            return self._gmres(C, None, op, lambda Y: solve(Y, None), None)
        if res > 10 * self.rtol:
            raise SolverError(
                f"capacitance solve stopped at relative residual {res:.2e} (rtol {self.rtol:g})"
            )
        return X

    def _gmres(self, C, x0, op, inv, fwd):
        n = self.n
        t = time.perf_counter()
        C = np.asarray(C, dtype=float)
        b = C.ravel()

        def matvec(y):
            Y = y.reshape(n, n)
            return op(inv(Y) if inv else Y).ravel()

        A = spla.LinearOperator((n * n, n * n), matvec=matvec, dtype=float)
        y0 = None
        if x0 is not None:
            y0 = (fwd(np.asarray(x0, float)) if fwd else np.asarray(x0, float)).ravel()
        count = [0]

        def cb(_):
            count[0] += 1

        bnorm = np.linalg.norm(b)
        for _attempt in range(2):
            # the budget spent short of rtol: once more from where it stopped (an SQP
            # iterate at n = 400 stopped at 6.7e-11 after 1,866 iterations, which lost the
            # run; a second budget is the same restarted GMRES, continued)
            y, info = spla.gmres(
                A, b, x0=y0, rtol=self.rtol, atol=0.0, restart=self.restart,
                maxiter=self.maxiter, callback=cb, callback_type="pr_norm",
            )
            X = y.reshape(n, n)
            X = inv(X) if inv else X
            res = np.linalg.norm(op(X) - C) / max(bnorm, 1e-300)
            if info == 0 or res <= 10 * self.rtol:
                break
            y0 = y
        self.stats.iterations += count[0]
        self.stats.solve_seconds += time.perf_counter() - t
        if info != 0 and res > 10 * self.rtol:
            raise SolverError(
                f"GMRES stopped after {count[0]} iterations at relative residual {res:.2e} "
                f"(rtol {self.rtol:g}); try method='sparse' or a larger maxiter/restart"
            )
        return X

    def solve(self, C, x0=None):
        self.stats.solves += 1
        pre = self.pre
        if self._cap is not None:
            return self._refined(self._cap_forward, self.apply, C, x0)
        if self._cap_classes is not None:
            return self._refined(self._capk_forward, self.apply, C, x0)
        return self._gmres(C, x0, self.apply, pre and pre.inverse, pre and pre.forward)

    def solve_adjoint(self, C, x0=None):
        self.stats.adjoint_solves += 1
        pre = self.pre
        if self._cap is not None:
            return self._refined(self._cap_adjoint, self.apply_adjoint, C, x0)
        if self._cap_classes is not None:
            return self._refined(self._capk_adjoint, self.apply_adjoint, C, x0)
        return self._gmres(
            C, x0, self.apply_adjoint, pre and pre.inverse_adjoint, pre and pre.forward_adjoint
        )


def _left_unit_vector(P) -> np.ndarray:
    """``π`` with ``π^T P ≈ π^T``, ``Σ π = 1`` for a (nearly) stochastic ``P`` with one
    recurrent class: the stationary distribution, without the row-sum validation."""
    Pd = P.toarray() if sp.issparse(P) else np.asarray(P)
    n = Pd.shape[0]
    A = np.eye(n) - Pd.T
    A[-1, :] = 1.0
    b = np.zeros(n)
    b[-1] = 1.0
    pi = np.linalg.solve(A, b)
    return pi / pi.sum()


def _unit_eigenvectors(pre, P_e, tol: float = 1e-8):
    """``(H, L, π_e)``: the pursuer's right (``n x k``, columns of unit norm) and left
    (``k x n``, scaled so that ``L H = I``) eigenvectors of its deflated unit eigenvalues,
    when every deflated product is ``λ_a μ_b = 1`` with ``λ_a = μ_b = 1`` and one evader
    index ``b`` (the evader's unit eigenvalue simple); else ``None``."""
    lam, mu = pre.unit_values
    b = pre.unit_pairs[:, 1]
    if (np.abs(lam - 1) > tol).any() or (np.abs(mu - 1) > tol).any() or (b != b[0]).any():
        return None
    a = pre.unit_pairs[:, 0]  # (a real eigenvalue's column is its eigenvector, real form or not)
    H = np.real(pre.V[:, a])
    L = np.real(pre.Vinv[a, :])
    H = H / np.linalg.norm(H, axis=0)
    try:
        L = np.linalg.solve(L @ H, L)  # L H = I (the same two spaces)
    except np.linalg.LinAlgError:
        return None
    return H, L, _left_unit_vector(P_e)


def _row_sum_error(P) -> float:
    return float(np.abs(np.asarray(P.sum(axis=1)).ravel() - 1).max())


def _lmul(A: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``A @ S_k`` for a stack ``S`` of shape ``(k, n, n)`` as one GEMM."""
    k, n, _ = S.shape
    return (A @ S.transpose(1, 0, 2).reshape(n, k * n)).reshape(n, k, n).transpose(1, 0, 2)


def _rmul(S: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``S_k @ B`` for a stack ``S`` as one GEMM."""
    k, n, _ = S.shape
    return (S.reshape(k * n, n) @ B).reshape(k, n, B.shape[1])


def dense_gmres(matvec, b: np.ndarray, x0, precond=None, *, rtol: float,
                restart: int, cycles: int) -> tuple[np.ndarray, int]:
    r"""Right-preconditioned restarted GMRES for a small system (the ``n + 1`` capacitance
    unknowns): ``x = x0 + M Z y`` with the Arnoldi basis ``Q`` of ``A M`` (classical
    Gram–Schmidt, applied twice) and ``y = argmin ||β e_1 - H y||`` (Givens rotations);
    stops when that residual, the true residual of ``A x = b`` in exact arithmetic, is at
    most ``rtol ||b||``.  The iteration of :func:`scipy.sparse.linalg.gmres`, without its
    per-iteration Python work, which costs more than a matvec (two ``n x n`` products)
    at these sizes.  Returns ``(x, iterations)``."""
    n = b.size
    x = np.zeros(n) if x0 is None else np.array(x0, float)
    target = rtol * np.linalg.norm(b)
    its = 0
    for _ in range(cycles):
        r = b - matvec(x) if np.any(x) else b.copy()
        beta = float(np.linalg.norm(r))
        if beta <= target or beta == 0.0:
            break
        k_max = min(restart, n)
        Q = np.zeros((k_max + 1, n))
        Z = np.zeros((k_max, n))
        R = np.zeros((k_max, k_max))  # the Hessenberg matrix, rotated to triangular
        cs, sn = np.zeros(k_max), np.zeros(k_max)
        rhs = np.zeros(k_max + 1)
        rhs[0] = beta
        Q[0] = r / beta
        k = 0
        for k in range(k_max):
            Z[k] = Q[k] if precond is None else precond(Q[k])
            w = matvec(Z[k])
            h = Q[: k + 1] @ w
            w = w - h @ Q[: k + 1]
            h2 = Q[: k + 1] @ w
            w -= h2 @ Q[: k + 1]
            h += h2
            hn = float(np.linalg.norm(w))
            its += 1
            for i in range(k):  # the earlier rotations, then a new one zeroing hn
                h[i], h[i + 1] = cs[i] * h[i] + sn[i] * h[i + 1], -sn[i] * h[i] + cs[i] * h[i + 1]
            rho = float(np.hypot(h[k], hn))
            cs[k], sn[k] = (h[k] / rho, hn / rho) if rho > 0 else (1.0, 0.0)
            h[k] = rho
            R[: k + 1, k] = h
            rhs[k + 1] = -sn[k] * rhs[k]
            rhs[k] *= cs[k]
            if abs(rhs[k + 1]) <= target or hn <= 1e-14 * beta:
                break
            Q[k + 1] = w / hn
        y = sla.solve_triangular(R[: k + 1, : k + 1], rhs[: k + 1], check_finite=False)
        x = x + y @ Z[: k + 1]
        if abs(rhs[k + 1]) <= target:
            break
    return x, its


def factorize(P_p, P_e, finite, **options) -> KrylovSystem:
    return KrylovSystem(P_p, P_e, finite, **options)


SPEC = MethodSpec(
    NAME, factorize, memory_bytes, "matrix-free GMRES with a deflated Stein preconditioner",
    frozenset(k for k, v in inspect.signature(KrylovSystem.__init__).parameters.items()
              if v.kind is v.KEYWORD_ONLY),
)
