r"""QP presolve for SQP: eliminate the row-sum equalities, one pivot entry per row of ``P``.

The trust-region QP of :mod:`solvers.sqp` on edge steps ``d`` (each in one row ``a_e`` of
``P_p``) has the row sums ``Σ_{e: a_e = r} d_e = 0`` as its first equality block.  With one
*pivot* entry ``p_r`` per row, ``d = Z u`` over the other entries ``u``,

    d_j = u_j  (j not a pivot),     d_{p_r} = - Σ_{j ≠ p_r, a_j = r} u_j,

satisfies every row sum, and the QP becomes

    min_u  (Z^T g)^T u + ½ u^T (Z^T B Z) u
    s.t.   (A_st Z) u = 0,   lb_u <= u <= ub_u,   lb_{p_r} <= (Z u)_{p_r} <= ub_{p_r},

(``A_st`` the stationarity rows) with one variable fewer per row of ``P`` and the pivots'
bounds as two-sided inequality rows (each row ``-1`` on the entries of its row of ``P``).
A dense backend's set-up is cubic in the number of variables and quadratic times the
equality count, so every backend is faster in this form (``meetingtime bench qp``, the
``direct`` and ``rowsum`` forms side by side); the ``QPResult.seconds`` returned here is the
backend's solve, the gathers below count as overhead.
``Z^T B Z`` is gathers, no products:

    Z^T B Z = (B_k· - B_ρ·)_{·k} - (B_k· - B_ρ·)_{·ρ},    ρ_j = the pivot of j's row.

Multipliers of the original QP (our sign, ``g + B d = A^T y + w`` with ``w`` the bound
multipliers): the stationarity duals are the reduced QP's; the pivot's bound multiplier
``w_p`` is that of its inequality row, and then every entry of row ``r`` has the same
``v_j = g_j + (B d)_j - (A_st^T y_st)_j - w_j`` (the reduced stationarity
``v_keep + M^T v_piv = 0``), which is the row-sum dual ``y_r``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .qp import QPResult, solve_qp

__all__ = ["solve_qp_eliminating_row_sums"]


def solve_qp_eliminating_row_sums(B: np.ndarray, g: np.ndarray, A, lb: np.ndarray,
                                  ub: np.ndarray, var_row: np.ndarray, is_row_sum: np.ndarray,
                                  x: np.ndarray, backend: str, B_index=None, **kw) -> QPResult:
    r"""``min g^T d + ½ d^T B d  s.t.  A d = 0,  lb <= d <= ub`` through the eliminated QP.

    Parameters
    ----------
    B, g, lb, ub : the QP on ``k`` variables (``B`` dense, positive definite).
    A : (r, k) matrix whose rows flagged by ``is_row_sum`` are row sums (entries 1 on
        the variables of one row of ``P``), the others general equalities.
    var_row : (k,) int
        The row of ``P`` of each variable (the row sum it belongs to).
    is_row_sum : (r,) bool
    x : (k,) current values; the pivot of each row is its largest entry (farthest from
        its bound at zero).
    B_index : (k,) int, optional
        ``B`` is a larger matrix of which ``B[np.ix_(B_index, B_index)]`` is the QP's
        (saves the gather of a reduced QP's matrix: only ``Z^T B Z`` is formed).

    Returns
    -------
    QPResult on the ``k`` original variables, with ``y`` the multipliers of every row of
    ``A`` (in :class:`solvers.qp.QPResult`'s sign convention).
    """
    A = A.toarray() if sp.issparse(A) else np.asarray(A)  # (2n - 1) x k: small, dense
    k = g.size
    var_row = np.asarray(var_row)
    is_row_sum = np.asarray(is_row_sum, bool)
    # one pivot per row of P: the variable with the largest x (ties: the first)
    order = np.lexsort((-x, var_row))
    first = np.ones(k, bool)
    first[1:] = var_row[order[1:]] != var_row[order[:-1]]
    piv = order[first]
    keep = np.flatnonzero(~np.isin(np.arange(k), piv))
    bi = np.arange(k) if B_index is None else np.asarray(B_index)
    if keep.size == 0:
        return solve_qp(B[np.ix_(bi, bi)], g, A, np.zeros(A.shape[0]), lb, ub, backend, **kw)
    slot = np.full(var_row.max() + 1, -1)
    slot[var_row[piv]] = np.arange(piv.size)
    rho = slot[var_row[keep]]                        # pivot slot of each kept variable
    bk, bp = bi[keep], bi[piv[rho]]
    Bz = B[bk]                                       # row gathers, then column gathers
    Bz -= B[bp]
    Bz = Bz[:, bk] - Bz[:, bp]
    gz = g[keep] - g[piv[rho]]
    st = np.flatnonzero(~is_row_sum)
    A_st = A[st]
    Az = A_st[:, keep] - A_st[:, piv[rho]]
    eq = np.flatnonzero(np.any(Az != 0, axis=1))
    # the pivots' bounds: lb_p <= -Σ_{j in row} u_j <= ub_p (rows of one variable: none)
    prow = np.flatnonzero(np.bincount(rho, minlength=piv.size) > 0)
    G1 = -(np.searchsorted(prow, rho)[None, :] == np.arange(prow.size)[:, None]).astype(float)
    x0 = kw.pop("initvals", None)
    res = solve_qp(Bz, gz, Az[eq], np.zeros(eq.size), lb[keep], ub[keep], backend,
                   initvals=None if x0 is None else x0[keep],
                   G=np.vstack([G1, -G1]), h=np.concatenate([ub[piv[prow]], -lb[piv[prow]]]),
                   **kw)
    if not res.found:
        return res
    d = np.zeros(k)
    d[keep] = res.x
    d[piv] = -np.bincount(rho, weights=res.x, minlength=piv.size)
    y = np.zeros(A.shape[0])
    if res.y is not None:
        y[st[eq]] = res.y
        w_piv = np.zeros(piv.size)
        if res.z is not None:
            # qpsolvers' Lagrangian has G^T z, G = [G1; -G1], (G1 u)_r = d_{p_r}: in our
            # sign (g + B d = A^T y + w) the pivot's bound multiplier is -(z_up - z_low)
            w_piv[prow] = -(res.z[:prow.size] - res.z[prow.size:])
        v = g[piv] + B[bi[piv]][:, bi] @ d - A_st[:, piv].T @ y[st] - w_piv
        # each row-sum row holds the variables of one P-row: its dual is that row's v
        rs = np.flatnonzero(is_row_sum & np.any(A != 0, axis=1))
        y[rs] = v[slot[var_row[np.argmax(A[rs] != 0, axis=1)]]]
    res.x, res.y = d, (y if res.y is not None else None)
    return res
