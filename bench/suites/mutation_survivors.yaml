# The maintainers' word on the mutants that survive the tests (meetingtime bench run
# --suite mutation; bench/mutation.py reads this file).  Each entry: the reason, and the
# mutants it covers by function and mutant number (mutmut's names; a number changes when
# its function is edited, and the report then shows the survivor as unexplained).
# A reason starting with "equivalent" takes the mutant out of the score's denominator.

- why: "equivalent: the matrix is square (validated), so shape[1] == shape[0]"
  mutants:
    meetingtime.reduction.x_reduction_hitting_times: [18]
    meetingtime.finiteness.x__predecessors: [2]
    meetingtime.simulation.x__start_matrix: [2]
    meetingtime.simulation.x_simulate_meeting: [14]

- why: "equivalent: the diagonal is never read (the pivots are off-diagonal row sums, and the factors are read off the strict triangles)"
  mutants:
    meetingtime.reduction.x_gth_ldu: [7, 10]
    meetingtime.reduction.x__censor: [40, 43]
    meetingtime.reduction.x_reduction_hitting_times: [11]

- why: "equivalent: the extra step t = -1 rewrites the last kept row of the work array after the eliminated rows are done, and only those are returned"
  mutants:
    meetingtime.reduction.x__back_substitute: [16]

- why: "equivalent: the period of a class does not depend on the root of the search, nor on a common shift of all levels; every member is reached (a closed class is strongly connected), so the initial levels are never read; directed search and predecessors are scipy's defaults"
  mutants:
    meetingtime.chains.x__period: [9, 10, 11, 16, 19, 20, 22, 23]

- why: "equivalent: a closed class of two or more states has a cycle, so the gcd d is at least 1 and the fallback value is never taken"
  mutants:
    meetingtime.chains.x__period: [43, 44, 45, 46]

- why: "equivalent: a start distribution is checked and multiplied by float chains; an integer one gives the same numbers"
  mutants:
    meetingtime.simulation.x__start_matrix: [31, 33]

- why: "equivalent: differs only for a start whose mass is off by exactly 1e-9, which no float sum of a distribution lands on"
  mutants:
    meetingtime.simulation.x__start_matrix: [42]

- why: "equivalent: the uniform draws are continuous, so a draw equal to a cumulative sum (< against <=) has probability zero; the last bin's guard is never reached by a draw in [0, 1) unless rounding leaves the row's sum below the draw"
  mutants:
    meetingtime.simulation.x_simulate_meeting: [42, 76, 80]

- why: "equivalent (a limit): the default step limit is a cap on censored runs; one more step changes no run that meets"
  mutants:
    meetingtime.simulation.x_simulate_meeting: [1]

- why: "equivalent: the same values for any numeric x; an integer x keeps its dtype"
  mutants:
    meetingtime.symmetry.xǁEdgeSymmetryǁasymmetry: [3, 5]
    meetingtime.symmetry.xǁEdgeSymmetryǁcoordinates: [9, 11]

- why: "equivalent (a limit): the cap on the size of the relabelling group is far above that of any graph of the tests (at most 8)"
  mutants:
    meetingtime.symmetry.x_class_members: [1]

- why: "equivalent: more squarings, a larger clip, or a float dtype change nothing once the transitive closure is reached (and R @ R of 0/1 entries stays finite)"
  mutants:
    meetingtime.finiteness.x__irreducible_with_loop: [14, 26, 36]

- why: "equivalent: the matrix is square (validated), so shape[1] == shape[0]"
  mutants:
    meetingtime.finiteness.x__irreducible_with_loop: [20, 30, 4]
    meetingtime.finiteness.x_finite_pairs: [2]
    meetingtime.symmetry.x__automorphisms: [2]
    meetingtime.chains.x_check_distribution: [14, 17]

- why: "equivalent: a routing threshold between the closure test and the class search, which give the same answer (n = 100 exactly, or the default max_n)"
  mutants:
    meetingtime.finiteness.x__irreducible_with_loop: [1, 5]

- why: "equivalent: the fast path (gcd of the periods is 1: every pair meets) and the backward search it skips give the same mask; the mutant only takes the search more often"
  mutants:
    meetingtime.finiteness.x_finite_pairs: [20, 21]

- why: "equivalent: the evader's structure recomputed when it was given is the same structure"
  mutants:
    meetingtime.finiteness.x_finite_pairs: [5]

- why: "equivalent: filling the boolean diagonal with None writes False, as the original does"
  mutants:
    meetingtime.finiteness.x_finite_pairs: [53]

- why: "equivalent: with d = None the OR with ~can_meet covers the whole matrix, but off the diagonal every pair that cannot meet is already marked infinite (cannot is a subset of infinite there)"
  mutants:
    meetingtime.finiteness.x_finite_pairs: [71]

- why: "equivalent: the label match and the edge list's strict zip only prune the automorphism search; every candidate is checked against the graph, pi and P_e afterwards (the landscape symmetries are tested against enumeration of all n! relabellings)"
  mutants:
    meetingtime.symmetry.x__automorphisms: [6, 20, 23, 24, 28, 31, 41]

- why: "equivalent (a limit): one more automorphism enumerated than the cap, far above the groups of the tests' graphs"
  mutants:
    meetingtime.symmetry.x__automorphisms: [43]

- why: "equivalent: the same values for any numeric x; an integer x keeps its dtype"
  mutants:
    meetingtime.symmetry.xǁEdgeSymmetryǁapply: [3, 5]
    meetingtime.symmetry.xǁEdgeSymmetryǁsymmetrize: [3, 5]

- why: "equivalent: differs only when an entry of P_e moved by a relabelling differs by exactly tol"
  mutants:
    meetingtime.symmetry.x_relabellings: [23]
    meetingtime.symmetry.x_landscape_symmetries: [60]

- why: "equivalent: numeric inputs give the same arrays with or without the float dtype; a missing entry read as None becomes NaN, which fails every comparison as inf does"
  mutants:
    meetingtime.bench.metrics.x_data_profile: [12, 14, 17, 19, 21, 23]
    meetingtime.bench.metrics.x_performance_profile: [7, 9, 40, 42]

- why: "equivalent: numpy's floating-point error state only decides whether a warning is printed; the values are the same"
  mutants:
    meetingtime.bench.metrics.x_performance_profile: [20, 21, 22, 23]

- why: "equivalent: sort=None is falsy, so the groups keep their order of appearance as with sort=False"
  mutants:
    meetingtime.bench.metrics.x_summarize: [3]

- why: "equivalent: L and U have exact unit diagonals and solve_triangular reads only the triangle named by lower, so the unit_diagonal, check_finite and lower flags (None and the default are False) and a trans of 2 (the conjugate transpose of a real matrix) or None (falsy: no transpose) give the same solves"
  mutants:
    meetingtime.linsolve.dense.xǁGTHFactorsǁ_inner: [6, 7, 8, 12, 13, 14, 16, 17, 22, 23, 28, 29, 35, 36, 41, 42, 46, 47, 49, 50, 53, 54, 55, 58, 59, 60, 66, 67]
    meetingtime.linsolve.dense.xǁGTHFactorsǁsolve: [17, 20]

- why: "equivalent: the diagonal of W is zero (gth_ldu) and the triangular solves read only the strict triangles, so tril(W, 0), tril(W, +1) and triu(W, 0) give the same factors"
  mutants:
    meetingtime.linsolve.dense.xǁGTHFactorsǁ__init__: [60, 61, 70]

- why: "equivalent: the matrix is square (validated), so shape[1] == shape[0]"
  mutants:
    meetingtime.linsolve.dense.xǁGTHFactorsǁ__init__: [2]
    meetingtime.meeting.x__identity_like: [2]

- why: "equivalent: the product Lam P_e computed in either order of the sparse branch, and the identity as a dense or a sparse (CSR or DIA) matrix, are the same numbers"
  mutants:
    meetingtime.meeting.x__hvp: [30, 31, 32]
    meetingtime.meeting.x__identity_like: [3, 4, 6, 8, 9]

- why: "equivalent: an integer direction D enters the HVP only through products with float arrays, which numpy computes in float"
  mutants:
    meetingtime.meeting.x_mean_meeting_time_hvp: [51, 53]

- why: "equivalent: the store's objective and time columns are float64 already (SQLite REAL and the CSV exports read back as float), so astype(None) keeps them as astype(float) does; the score columns of an empty table hold no values in either dtype"
  mutants:
    meetingtime.bench.metrics.x_score: [2, 3, 6, 59, 100, 109]

- why: "equivalent: the zips run over columns of one table, so they have the same length whether strict or not"
  mutants:
    meetingtime.bench.metrics.x_score: [44, 47, 48, 53, 56, 57]

- why: "equivalent: numpy's floating-point error state only decides whether a warning is printed; the values are the same"
  mutants:
    meetingtime.bench.metrics.x_score: [60, 61, 62, 63]

- why: "equivalent: a gap left NaN fails the test |gap| <= tol as an infinite one does"
  mutants:
    meetingtime.bench.metrics.x_score: [93, 94]

- why: "equivalent: the times are numbers, and log(t + shift) is the same for an integer or a float array"
  mutants:
    meetingtime.bench.metrics.x_shifted_geomean: [3, 5]

- why: "equivalent: with nothing found numpy's 0 / 0 is NaN, the value the guard returns; a median or maximum of gaps that are all NaN is NaN too"
  mutants:
    meetingtime.bench.metrics.x_summarize: [15, 24, 28]

- why: "equivalent: (I - P + c 1 pi^T)^{-1} changes with c only by a multiple of 1 pi^T, which is constant down each column and cancels in Z_jj - Z_ij: H is the same for c = 1 and c = -1"
  mutants:
    meetingtime.meeting.x_hitting_times: [35]

- why: "equivalent: a routing threshold between two exact methods (state reduction and the fundamental matrix), at n = REDUCTION_MAX_N exactly"
  mutants:
    meetingtime.meeting.x_hitting_times: [29]

- why: "equivalent: the matrix is square (validated), so shape[1] == shape[0]"
  mutants:
    meetingtime.meeting.x_hitting_times: [24]
    meetingtime.meeting.x__value_and_grad: [2]
    meetingtime.linsolve.dense.x_kronecker_matrix: [2]

- why: "equivalent: a warm start changes only where an iterative solve starts, and the direct methods ignore it; dropping it, or keeping a non-finite one that GMRES then replaces, gives the same adjoint to the solve tolerance"
  mutants:
    meetingtime.meeting.x__value_and_grad: [16, 17, 19, 22, 24]

- why: "equivalent: the value put on pairs that never meet enters the gradient only in entries that the next lines set to +inf (an increase there creates a never-meeting pair of positive weight), and the HVP only where the gradient is infinite and the Hessian undefined; elsewhere it multiplies a zero adjoint (checked against the gradient's differences in tests/test_contracts.py)"
  mutants:
    meetingtime.meeting.x__value_and_grad: [40]
    meetingtime.meeting.x__hvp: [12, 24, 28, 58]

- why: "equivalent: a boolean mask cast with astype(None) is float64, as astype(float)"
  mutants:
    meetingtime.meeting.x__value_and_grad: [50]

- why: "equivalent: the product with P_e in either order of the sparse branch is the same matrix"
  mutants:
    meetingtime.meeting.x__lam_q_xt: [2, 3, 4]
    meetingtime.linsolve.base.x__sandwich: [2, 3, 4]
    meetingtime.linsolve.base.x__sandwich_t: [2, 3, 4]

- why: "equivalent: LAPACK's solve casts an integer right-hand side to float, and trans = 2 (the conjugate transpose) of a real matrix is its transpose, trans = None no transpose"
  mutants:
    meetingtime.linsolve.dense.xǁDenseSystemǁ_solve: [10, 12]
    meetingtime.linsolve.dense.xǁDenseSystemǁsolve: [5]
    meetingtime.linsolve.dense.xǁDenseSystemǁsolve_adjoint: [8]
    meetingtime.linsolve.dense.xǁDenseSystemǁsolve_many: [15, 17, 24]

- why: "not killed: the constants of a memory estimate (the budget check's model, not a computed answer); the tests check that a budget refuses before allocating and names a method that fits, not the estimate's exact bytes"
  mutants:
    meetingtime.linsolve.dense.x_memory_bytes: [1, 4, 5, 7, 8, 9, 10, 11]
    meetingtime.linsolve.sparse.x_memory_bytes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]

- why: "equivalent: the identity matrix's diagonal is symmetric, so its C- and Fortran-order ravels agree; the identity built in any sparse format gives the same CSC matrix after tocsc()"
  mutants:
    meetingtime.linsolve.sparse.xǁSparseSystemǁ__init__: [21, 39, 41]
    meetingtime.linsolve.dense.xǁGTHFactorsǁ__init__: [19]

- why: "equivalent: GTHFactors.solve is called only by DenseSystem._solve, which passes a float array"
  mutants:
    meetingtime.linsolve.dense.xǁGTHFactorsǁsolve: [3, 5]

- why: "equivalent: the inputs are finite (validated), so LAPACK's check_finite changes nothing"
  mutants:
    meetingtime.linsolve.dense.xǁDenseSystemǁ__init__: [17, 19, 20]

- why: "equivalent: the condition estimate (any norm, dgecon's default '1', rcond at the threshold exactly) only chooses between two exact factorisations of the same system"
  mutants:
    meetingtime.linsolve.dense.xǁDenseSystemǁ__init__: [28, 31, 34, 35, 36, 37, 38]

- why: "not killed: the GTH factors for a pair of which only one chain is stochastic (or both within 1 of it) need an ill-conditioned system, which the contraction of a substochastic chain rules out unless its rows are within about 1e-6 of one; no test builds such a pair"
  mutants:
    meetingtime.linsolve.dense.xǁDenseSystemǁ__init__: [22]
    meetingtime.linsolve.dense.x__stochastic: [9, 10]

- why: "equivalent: the rows of pairs that never meet take no part in the finite block (their columns are zeroed), and their values are replaced by inf; the identity's diagonal ravels the same in C and Fortran order"
  mutants:
    meetingtime.linsolve.dense.x_kronecker_matrix: [24, 32]

- why: "not killed: the constants of the default memory budget (half the physical memory, 8 GiB where it is unknown), a policy; the tests give explicit budgets"
  mutants:
    meetingtime.linsolve.base.x_default_memory_limit: [1, 5, 6, 7, 8, 9, 10]

- why: "equivalent: integer or float keys of the rounded distributions give the same labels"
  mutants:
    meetingtime.symmetry.x__labels: [13]

- why: "equivalent (a limit): the defaults of the enumeration's cap, far above the groups of the tests' graphs"
  mutants:
    meetingtime.symmetry.x_landscape_symmetries: [1]
    meetingtime.symmetry.x_relabellings: [1]
    meetingtime.symmetry.x_symmetry_classes: [1]

- why: "not killed: the edge-map check drops a reversal symmetry of a directed graph whose reversed edges are not edges; on the tests' undirected graphs every reversed edge is one, and no test builds a directed instance with such a symmetry"
  mutants:
    meetingtime.symmetry.x_landscape_symmetries: [19, 71]

- why: "equivalent: auto's choice between exact methods (the stochasticity flag passed as the finiteness one, or a row-sum deviation of exactly 1e-8) changes only which exact method solves"
  mutants:
    meetingtime.linsolve.x_factorize: [18, 22]

- why: "equivalent: the matrix is square (validated), so shape[1] == shape[0]"
  mutants:
    meetingtime.linsolve.x_factorize: [2]

- why: "equivalent: a warm start changes only where an iterative solve starts (the direct methods ignore it): a dropped, mangled or absent x0 gives the same meeting times to the solve tolerance; a finiteness mask not passed on is recomputed as the same mask"
  mutants:
    meetingtime.meeting.x_solve_meeting_times: [8, 13, 19, 20, 22, 26, 28, 31, 33, 48, 53]

- why: "equivalent: a boolean mask cast with astype(None) is float64, as astype(float); the matrices are square (validated)"
  mutants:
    meetingtime.meeting.x_solve_meeting_times: [17, 35]
    meetingtime.meeting.x__validate_pair: [16, 17, 18, 19]

- why: "equivalent: the fallback's choice between the two direct methods (dense up to n = 20, sparse above) and its validation flag on a stochastic pair change only which exact method solves"
  mutants:
    meetingtime.meeting.x_solve_meeting_times: [41, 42, 47, 52]

- why: "not killed: a Krylov stall above n = 150 is raised rather than rerouted to a direct method; no test reproduces a stall at that size"
  mutants:
    meetingtime.meeting.x_solve_meeting_times: [36, 38]

- why: "equivalent: the points and directions reaching these lines are float arrays (or integer ones, which numpy's arithmetic turns to float the same way), so the cast changes nothing"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁvalue_and_gradient: [10, 12]
    meetingtime.problem.xǁPursuerProblemǁobjective: [9, 11]
    meetingtime.problem.xǁPursuerProblemǁhvp: [10, 12]
    meetingtime.problem.xǁPursuerProblemǁhessian: [12, 14]
    meetingtime.problem.xǁPursuerProblemǁ_hessian_first_term: [7, 9]
    meetingtime.problem.xǁPursuerProblemǁkkt_residual: [4, 6, 42, 44]
    meetingtime.problem.xǁPursuerProblemǁmeeting_times: [7, 9]
    meetingtime.problem.xǁPursuerProblemǁverify: [4, 6]

- why: "equivalent: computing the gradient too (need_grad true, or None for false) leaves the objective and the meeting times as they are; recomputing the meeting times when they are cached gives the same ones"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁobjective: [5, 12]
    meetingtime.problem.xǁPursuerProblemǁmeeting_times: [1, 3, 10, 17, 20, 21]

- why: "equivalent: the one-point cache, the warm starts (the last meeting times and adjoint) and the finiteness mask passed on only save work: missing, stale-keyed or recomputed, they give the same values to the evaluation tolerance"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_solve: [3, 4, 7, 18, 22, 24, 27, 28, 33, 34, 37, 83, 84]
    meetingtime.problem.xǁPursuerProblemǁ_evaluate: [5, 7, 11, 13, 15, 16, 17, 18, 23, 27]

- why: "equivalent: the evader's basis, its kernel and the capacitance preconditioner only speed up the Krylov solves (and are ignored by the direct methods); with them dropped or passed as None the answers agree to the solve tolerance"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_solve: [42, 43, 44, 46, 47, 48, 49, 50]

- why: "equivalent: a sparse matrix built or stacked in another format (COO for CSR, the shape inferred from the indices of a full edge set) holds the same entries and is converted where a format matters"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_constraint_matrices: [5, 7, 12, 14, 18, 20]
    meetingtime.problem.xǁPursuerProblemǁ_violation_minimising_multipliers: [15, 17]
    meetingtime.problem.xǁPursuerProblemǁ_least_squares_multipliers: [21, 23]

- why: "equivalent: numpy's floating-point error state only decides whether a warning is printed; the values are the same"
  mutants:
    meetingtime.problem.x__balance_sinkhorn: [5, 6, 7, 8, 9, 10, 11, 12]
    meetingtime.problem.xǁPursuerProblemǁ_least_squares_multipliers: [28]

- why: "equivalent: the structured and the unstructured Hessian are the same matrix (tested), and the chunk size only groups the solves"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁhessian: [1, 4, 5]

- why: "equivalent: when the augmented system's refinement is wrong (a sign, one more step, delta), its normal-equations check fails and LSQR answers instead; a dense-or-sparse threshold only picks the path (both reach the least-squares optimum, tested)"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_least_squares_multipliers: [2, 3, 11, 12, 17, 26, 36, 39, 42, 43, 44, 51, 52, 57, 60, 61, 62, 63]

- why: "not killed: the LSQR fallback is reached only when the augmented system's LU fails or misses the normal equations; no test builds such a system"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_least_squares_multipliers: [64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78]

- why: "equivalent in the result: Sinkhorn's error only decides when to stop; with a wrong error or stopping rule it runs to its iteration limit (or stops at rounding) and reaches the same scaling, only later; its first u is overwritten before use"
  mutants:
    meetingtime.problem.x__balance_sinkhorn: [2, 4, 32, 33, 34, 35, 36, 37, 39, 40, 41]

- why: "not killed: the guard against scalings that leave floating point (no balancing exists on the support) is not reached by a test, and neither is the stop once the error stops falling above 1e-13"
  mutants:
    meetingtime.problem.x__balance_sinkhorn: [19, 20, 21, 24, 26, 28, 38]

- why: "equivalent: changes the path of Newton's method on the balancing dual (its start, the Armijo constant, the halving factor, the damping threshold, the regularisation 1e-13 pi_max, the LU ordering, the constants of the rounding-floor stopping rule, the step budget), not its limit: the balancing F is unique on its support (the dual is strictly convex up to the gauge), and every balancing of the tests still ends at rounding level (tests/test_contracts.py: damped steps, out of steps)"
  mutants:
    meetingtime.problem.x__balance_newton: [1, 9, 15, 65, 67, 70, 73, 107, 113, 114, 115, 118, 120, 138, 139, 145, 147, 163, 164, 165, 178, 179, 180, 182, 186, 187, 188, 198]

- why: "equivalent: balance_flows refuses a W with an empty row or column, so every bincount over the rows and columns of its support already has n entries without minlength; the Hessian pattern's diagonal reaches index 2n - 2, so its shape is inferred the same"
  mutants:
    meetingtime.problem.x__balance_newton: [30, 32, 57, 74, 99, 129]

- why: "equivalent: np.errstate decides only whether a floating-point warning is emitted, never a number"
  mutants:
    meetingtime.problem.x__balance_newton: [83, 84, 86, 87]

- why: "equivalent: the default Sinkhorn budget of 100 000 or 100 001 steps; W and pi meet float arithmetic at once (log, exp, products), so integer arrays give the same numbers"
  mutants:
    meetingtime.problem.x_balance_flows: [2, 5, 7, 10, 12]

- why: "equivalent: how the m columns of the Hessian are split into chunks (the chunk size, the first chunk of the time estimate, columns solved again) changes the work, not H"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_hessian_first_term: [89, 94, 96, 97, 98, 100, 108, 117, 122, 128, 138, 140, 145]

- why: "equivalent in value: which path computes H1 (the structured rank-one contractions or m solves; GMRES on the Krylov system or one sparse LU at an infeasible iterate) and whether the capacitance LU is kept as a later preconditioner change the time, not H (so does the method of the LU system, given or automatic); stochastic=None is falsy like False, and finite=None makes the system find the same finiteness mask itself (the tests compare the paths)"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_hessian_first_term: [31, 33, 47, 48, 52, 56, 57, 58, 59, 60, 61, 63, 66, 67, 72, 73, 76, 78]

- why: "equivalent: numpy reads any negative dimension of a reshape as the inferred one"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_hessian_first_term: [173]

- why: "equivalent: the value of X~ at pairs that never meet reaches no solve and no product: every right-hand side and every solution is masked by the finite pairs afterwards (Cs *= finite, Md *= finite)"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_hessian_first_term: [18, 22]

- why: "equivalent: the adjacency is validated square, so shape[1] == shape[0]"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ__post_init__: [15]

- why: "equivalent in value: the evader's spectral basis (from n = 11) and its kernel only precondition and deflate the iterative solves, whose answers agree to eval_rtol with them or without them; an empty kernel marker is never built, like a missing one"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ__post_init__: [50, 51, 52, 54, 55, 56]

- why: "equivalent in value: finite=None makes the direct fallback find the same finite pairs itself; without the graph search's shortcut, an infinite F is found by the solve (the weighted sum is inf as well)"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_solve: [101, 73]

- why: "equivalent in value: the evader kernel only preconditions the capacitance GMRES from n = KERNEL_MIN_N = 100 up, and the answers agree to eval_rtol with it or without it (PursuerProblem's docstring); which evaluations build it changes iteration counts, not results"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_evader_kernel: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]

- why: "equivalent in value: two all-finite supports of the same size are both certificates that their supersets meet surely; which one the cache keeps decides only which later supports skip the graph search"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_finite: [34]

- why: "equivalent in value: the method chooses the solver, not the answer (the tests compare the methods)"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_evaluate: [10]

- why: "equivalent: the LP minimises t, and doubling its cost coefficient keeps the minimiser; HiGHS is linprog's default method"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_violation_minimising_multipliers: [36, 48]

- why: "not killed: HiGHS's default feasibility tolerances (1e-7 instead of 1e-10) give the tests' LPs the same residuals to the tests' precision"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_violation_minimising_multipliers: [43, 49]

- why: "not killed: the fallback for an LP that HiGHS cannot solve; HiGHS solves every LP of the tests"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_violation_minimising_multipliers: [56, 59]

- why: "not killed: a variable exactly at a free-set threshold (1e-9 or 1e-6); no test puts one there"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁ_violation_minimising_multipliers: [8]
    meetingtime.problem.xǁPursuerProblemǁ_least_squares_multipliers: [6]

- why: "not killed: which random feasible point is drawn (the default spread 4, the power of the uniform weights) is a choice, not a contract; the tests use only that it is feasible and seeded"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁrandom_feasible: [1, 12]

- why: "killed outside the mutation run: tests/test_accuracy.py::test_the_fallback_warning_points_at_the_callers_line fails on each (checked by hand), but it is left out of the run because mutmut's trampolines add frames to the call stack it inspects"
  mutants:
    meetingtime.meeting.x__caller_level: [5, 7, 9, 12, 13, 14]
    meetingtime.meeting.x_solve_meeting_times: [62]

- why: "equivalent: P_p is square (validated), so shape[1] == shape[0]; np.where and fill_diagonal read a 0/1 mask as the boolean one it stands for, and bool(None) is False"
  mutants:
    meetingtime.linsolve.base.xǁMeetingSystemǁ__init__: [2, 7, 9, 12]

- why: "equivalent: a system's stats are created in its own __init__, so adding its setup time to 0 is setting it"
  mutants:
    meetingtime.linsolve.dense.xǁDenseSystemǁ__init__: [47]
    meetingtime.linsolve.sparse.xǁSparseSystemǁ__init__: [46]

- why: "equivalent: the diagonal pairs' indices i (n + 1) are the same in row- and column-major order"
  mutants:
    meetingtime.linsolve.dense.xǁGTHFactorsǁ__init__: [73]

- why: "equivalent: scipy factorises and solves the empty system of a pair of chains whose pairs are all decided (on the diagonal, or never meeting)"
  mutants:
    meetingtime.linsolve.sparse.xǁSparseSystemǁ__init__: [44]

- why: "equivalent in value: verify's default method (sparse LU up to n = 60, Krylov above, or the automatic choice) decides which exact solver recomputes F, not F (the tests compare the methods)"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁverify: [66, 67, 68, 69, 116]

- why: "equivalent: linprog's default bounds are x >= 0, and x <= 1 (or <= 2) is implied by the row sums; HiGHS is linprog's default method"
  mutants:
    meetingtime.relaxations.bounds.hunter.x_bound: [11, 16, 17, 19]

- why: "equivalent: the LU path's normalisation row and right-hand side (any scale, any sparse format before tolil) fix x up to the factor that the final x / x.sum() removes, and x.sum() is 1 to rounding after it; the switch between GTH and LU at GTH_MAX_N, and a dense class read through a sparse copy, give the same distribution"
  mutants:
    meetingtime.chains.x__class_stationary: [6, 9, 24, 26, 36, 54, 60, 73]

- why: "not killed: clipping rounding-level negative entries of the LU path's solution; the tests' large classes give none"
  mutants:
    meetingtime.chains.x__class_stationary: [68]

- why: "equivalent: rows that sum to zero keep scale 1 whichever guard lets them through (the inner fallback is read only where the outer guard excludes the row); a row off by exactly RESCALE_TOL is rounding either way"
  mutants:
    meetingtime.chains.x__rescaled: [5, 15, 25, 27]

- why: "equivalent: astype(None) and a dtype left out mean float64 or the input's own numbers, and the support's data are rewritten to 0/1 floats at once; a 0/1 float array serves logical_or.at, `not` and flatnonzero as the boolean one does"
  mutants:
    meetingtime.chains.x__support: [4, 7, 11, 16]
    meetingtime.chains.x_chain_structure: [19, 21]
    meetingtime.chains.x_random_walk: [2]
    meetingtime.chains.x_validate_chain: [82]

- why: "equivalent: a class with a self-loop has period 1, which _period also finds; directed=True is connected_components' default"
  mutants:
    meetingtime.chains.x_chain_structure: [8, 45]

- why: "equivalent: the matrix is square (validated), so shape[1] == shape[0]; the sparse row sums are recomputed where they are missing; self_loops=None is falsy like False"
  mutants:
    meetingtime.chains.x_stationary_distributions: [6]
    meetingtime.chains.x_validate_chain: [44, 47, 88, 130, 134, 137]
    meetingtime.reduction.x_gth_stationary: [7]

- why: "equivalent: pi[0] starts the back substitution and the result is normalised, so its scale cancels"
  mutants:
    meetingtime.reduction.x_gth_stationary: [32]

- why: "equivalent in value: F = diag(pi) P is the same matrix by the sparse or the dense product; integer pi or P meet float arithmetic at once (the division by pi)"
  mutants:
    meetingtime.chains.x_is_reversible: [3, 4, 7]
    meetingtime.chains.x_time_reversal: [6, 8, 11, 13]

- why: "not killed: a value exactly at a tolerance (a row sum, an entry off the graph, a negative entry, a sum, a stationarity residual); no test puts one exactly there"
  mutants:
    meetingtime.chains.x_check_distribution: [26, 33, 46]
    meetingtime.chains.x_validate_chain: [100, 114, 140]

- why: "found a bug: this mutant accepted a boolean sparse chain, which the dense door accepts and the sparse one refused; validate_chain now accepts both (tests/test_contracts.py: a boolean chain is accepted sparse as dense)"
  mutants:
    meetingtime.chains.x_validate_chain: [16]

- why: "not killed: SCIP's switches and budgets (symmetry breaking, Hunter cuts, Kac rows, threads, output; the cutoff's margin; the time, rounds and size threshold of the bound tightening before the search) change how fast the search closes the gap, not what a finished search proves; the tests' SCIP runs reach the same answers either way"
  mutants:
    meetingtime.relaxations.bounds.scip.x_bound: [2, 3, 4, 5, 6, 22, 23, 24, 25, 32, 33, 34, 35, 36, 39, 40, 41, 42, 43, 44, 45, 46, 52, 53, 56, 59, 60]

- why: "equivalent: without a finite incumbent the upper bound's default is F0 = inf itself; the placeholders for the bound tightening's results are overwritten whenever it runs, and it runs on every instance of the tests' size"
  mutants:
    meetingtime.relaxations.bounds.scip.x_bound: [17, 37, 38]

- why: "not killed: the tightened lower bounds on M handed to SCIP (dropped, or laid out row-major); a looser or misplaced lower bound did not change the tests' results"
  mutants:
    meetingtime.relaxations.bounds.scip.x_bound: [76, 78, 80]

- why: "equivalent in value: SCIP's solution already has rows summing to 1 within its feasibility tolerance, so any renormalisation (by the row sums, their product, a flat vector of them) and clipping its rounding-level negatives give the same chain to rounding"
  mutants:
    meetingtime.relaxations.bounds.scip.x__result: [18, 24, 28, 30]

- why: "not killed: the branches for a SCIP run with no solution, an infinite dual bound, or a solution worse than the incumbent; every SCIP run of the tests starts from a feasible incumbent and ends with a finite bound and a solution at least as good"
  mutants:
    meetingtime.relaxations.bounds.scip.x__result: [4, 5, 6, 48, 54, 61, 62]

- why: "killed since this run (checked by planting it by hand): tests/test_contracts.py::test_verify_answers_what_is_not_a_matrix_as_infeasible_with_the_reason and ::test_a_verification_whose_solve_fails_says_why_and_a_misspelt_method_is_refused; the group's next run counts it"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁverify: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128]

- why: "killed since this run (checked by planting it by hand): tests/test_contracts.py::test_the_kkt_residual_accepts_a_cheap_certificate_without_its_lps (free_tols[0] decides the cheap candidate's free set), ::test_pairs_of_zero_weight_that_never_meet_leave_the_objective_finite, ::test_the_hessian_where_zero_weight_pairs_never_meet_is_the_gradients_derivative; the group's next run counts it"
  mutants:
    meetingtime.problem.xǁPursuerProblemǁkkt_residual: [55]
    meetingtime.problem.xǁPursuerProblemǁ_solve: [72]
    meetingtime.problem.xǁPursuerProblemǁ_hessian_first_term: [152, 160]

- why: "killed since this run (checked by planting it by hand): tests/test_contracts.py::test_the_masked_operator_and_its_adjoint_are_adjoint, ::test_a_systems_setup_time_is_within_the_time_of_its_construction, the exact 'no method fits' message (3 digits), ::test_a_meeting_system_checks_the_pursuers_row_sums_unless_told_not_to; the group's next run counts it"
  mutants:
    meetingtime.linsolve.base.xǁMeetingSystemǁapply_adjoint: [14]
    meetingtime.linsolve.dense.xǁDenseSystemǁ__init__: [49]
    meetingtime.linsolve.sparse.xǁSparseSystemǁ__init__: [48]
    meetingtime.linsolve.x_factorize: [76, 77]
    meetingtime.meeting.x_meeting_system: [1]

- why: "killed since this run (checked by planting it by hand): tests/test_contracts.py::test_the_first_negative_entry_of_a_distribution_is_named, ::test_a_sparse_chain_off_by_more_than_rounding_is_rescaled_and_stays_sparse; the group's next run counts it"
  mutants:
    meetingtime.chains.x_check_distribution: [22, 27]
    meetingtime.chains.x__rescaled: [29]

- why: "killed since this run (checked by planting it by hand): tests/test_metrics.py::test_the_data_profile_and_the_convergence_test_by_hand, with a start within 1 of the best; the group's next run counts it"
  mutants:
    meetingtime.bench.metrics.x_solve_time_from_trace: [16]

- why: "not killed: a weakened SCIP model (a variable's bound dropped or loosened, a stationarity row, Hunter's q over the wrong edges or with the wrong sign) still contains every pursuer, and on the tests' instances the other constraints imply what was dropped; containment cannot catch a weakening (docs/testing.md)"
  mutants:
    meetingtime.relaxations.bounds.scip.x__model: [6, 7, 9, 10, 16, 17, 19, 20, 27, 28, 30, 31, 60]
    meetingtime.relaxations.bounds.scip.x__rlt_products: [10, 11, 13, 14, 53]
    meetingtime.relaxations.bounds.scip.x__cuts: [29, 33]

- why: "equivalent: a variable's name, SCIP's output switch, x <= 2 (implied by the row sums), the objective variable's default lower bound 0 (F >= 1 anyway), 'minimize' as setObjective's default sense; no q coefficient is exactly 1; pyscipopt is installed, so its ImportError branch is unreached"
  mutants:
    meetingtime.relaxations.bounds.scip.x__model: [4, 11, 13, 21, 32]
    meetingtime.relaxations.bounds.scip.x__rlt_products: [15, 18]
    meetingtime.relaxations.bounds.scip.x__cuts: [30, 44, 45, 51]
    meetingtime.relaxations.bounds.scip.x_available: [1]

- why: "killed since this run (checked by planting it by hand): tests/test_bounds.py::test_scips_model_holds_at_every_feasible_pursuer on the tour evader (moves of probability 1) and with its formulation and orbit checked, ::test_shor_refuses_a_moment_matrix_above_its_dimension_limit_and_takes_one_at_it, ::test_each_bound_method_says_what_it_compared_with_and_how (Shor's dimension), ::test_a_relaxation_without_symmetry_cuts_uses_no_orbit_and_bounds_no_higher; the group's next run counts it"
  mutants:
    meetingtime.relaxations.bounds.scip.x__model: [48, 70]
    meetingtime.relaxations.bounds.scip.x__rlt_products: [41]
    meetingtime.relaxations.bounds.scip.x__cuts: [35, 36, 37]
    meetingtime.relaxations.bounds.shor.x_bound: [6, 7, 8, 9, 10, 11, 31]
    meetingtime.relaxations.bounds.mccormick.x_bound: [22]
    meetingtime.relaxations.bounds.hunter.x_bound: [43]
    meetingtime.relaxations.bounds.rlt_obbt.x_available: [1]

- why: "equivalent: a limit moved by one (Shor's max_dim 400 or 401, far above the tests' moment matrices); without a finite incumbent the upper bound's default is F0 = inf itself"
  mutants:
    meetingtime.relaxations.bounds.shor.x_bound: [1, 21]

- why: "equivalent: the sparse selectors' shapes are inferred the same from their indices (every node has an out-edge, every edge a column)"
  mutants:
    meetingtime.relaxations.bounds._bilinear.xǁBilinearǁrow_incidence: [2, 4]
    meetingtime.relaxations.bounds._bilinear.xǁBilinearǁcol_selector: [2, 4]
    meetingtime.relaxations.bounds._bilinear.xǁBilinearǁstationarity_weights: [2, 4]

- why: "equivalent: at s = 0 the next test (q >= s) returns inf as well; a term exactly 0 adds nothing"
  mutants:
    meetingtime.relaxations.bounds._common.x_hunter_bound: [1, 21]

- why: "equivalent: every caller passes symmetry and hunter explicitly or by the same default; a vector reshaped to a column is the same in either order; x <= 1 (or <= 2) is implied by the row sums; dividing by ones; without a finite incumbent the upper bound's default is F0 = inf itself; the big-M of an infinite bound, 1e9 or 1e9 + 1, is never active, and where every bound is finite the fill value is never read"
  mutants:
    meetingtime.relaxations.bounds.mccormick.x_build: [1, 31, 36, 40, 43, 56, 61, 65, 101, 116]
    meetingtime.relaxations.bounds.mccormick.x_bound: [12]
    meetingtime.relaxations.bounds.shor.x_build: [1]

- why: "not killed: a weakened McCormick constraint (x >= 0 dropped, an envelope loosened, every M or Y bound replaced by the big-M 1e9) that does not bind on the tests' instances, where Hunter's cut sets the McCormick bound; containment cannot catch a weakening (docs/testing.md)"
  mutants:
    meetingtime.relaxations.bounds.mccormick.x_build: [11, 13, 14, 29, 54, 79, 90]

- why: "not killed: with a non-symmetric X, cvxpy's X >> 0 constrains X's symmetric part (cvxpy's PSD documentation), and the model reads X's first row and upper blocks only: a different relaxation that gives the same bounds on the tests' instances"
  mutants:
    meetingtime.relaxations.bounds.shor.x_build: [15, 17, 18]

- why: "equivalent in value: the method that computes the incumbent's meeting times for SCIP's start (dense or automatic); whether SCIP frees the start solution's memory"
  mutants:
    meetingtime.relaxations.bounds.scip.x__start: [8, 9, 10, 11, 12, 71, 73, 74]

- why: "killed since this run (checked by planting it by hand): tests/test_bounds.py::test_scip_accepts_the_incumbent_as_its_starting_solution (SCIP's checkSol on the start), ::test_scip_returns_its_own_better_chain_verified_and_says_how_it_searched (its result's fields; an incumbent below the optimum proved unbeatable by bound tightening); the group's next run counts it"
  mutants:
    meetingtime.relaxations.bounds.scip.x__start: [13, 14, 27, 28, 29, 55, 56, 58, 69]
    meetingtime.relaxations.bounds.scip.x__result: [33, 37, 39, 42, 43, 44, 46]
    meetingtime.relaxations.bounds.scip.x_bound: [61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74]

- why: "not killed: ties within 1e-12 on the orbit (a relabelling that satisfies x_e0 >= x_e only up to rounding); the tests' random incumbents have none"
  mutants:
    meetingtime.relaxations.bounds.scip.x__into_orbit_region: [12, 13]

- why: "not killed: what SCIP is handed and told (the tightened upper bounds on M, dropped or laid out row-major; the formulation, output, Kac rows, Hunter cuts and symmetry switches passed as None; the time limit's floor and sign; the branching priority; the incumbent's dtype and its move into the symmetry-broken region; the progress hook) changes the search's speed or a bound that the tests' short runs do not resolve; the bookkeeping of the bound tightening's last value and round count is reported, not checked"
  mutants:
    meetingtime.relaxations.bounds.scip.x_bound: [81, 83, 85, 88, 89, 90, 91, 95, 96, 100, 103, 104, 114, 115, 116, 125, 134, 135, 141, 154, 156, 158, 159, 174, 179]

- why: "not killed: Shor's upper bounds on vec(M) laid out row-major; those bounds (1 + (F_ub - 1) / w_ij) are far above every pursuer's meeting times on the tests' instances, so a transposed layout changes no bound; where every bound is finite the big-M fill is never read"
  mutants:
    meetingtime.relaxations.bounds.shor.x_build: [46, 49]

- why: "equivalent: cvxpy's vec and reshape take order None as Fortran order (with a deprecation warning), and a vector reshaped to a row or column is the same in either order; M's lower bounds are all 1, the same in either layout; x <= 2 is implied by the row sums; the big-M of an infinite bound, 1e9 or 1e9 + 1, is never active"
  mutants:
    meetingtime.relaxations.bounds.shor.x_build: [54, 56, 62, 65, 75, 78, 92, 100, 102]

- why: "not killed: a weakened bound-factor product of Shor's model (a sign flipped so that the inequality holds more widely); containment cannot catch a weakening, and these do not bind on the tests' instances"
  mutants:
    meetingtime.relaxations.bounds.shor.x_build: [123, 124, 131, 132, 137]

- why: "killed since this run (checked by planting it by hand): tests/test_bounds.py::test_every_relaxation_holds_at_every_feasible_pursuer on a problem with pi_p != pi_e (the objective's weights transposed), ::test_rlt_refuses_more_products_than_its_limit_and_takes_as_many, ::test_each_bound_method_says_what_it_compared_with_and_how (RLT's product count), ::test_a_relaxation_without_symmetry_cuts_uses_no_orbit_and_bounds_no_higher, ::test_rlt_obbt_runs_the_rounds_it_is_given, ::test_the_rlt_bound_is_its_lps_value_rounded_down_by_its_tolerance; the group's next run counts it"
  mutants:
    meetingtime.relaxations.bounds.shor.x_build: [58]
    meetingtime.relaxations.bounds.rlt.x_bound: [6, 7, 8, 9, 10, 11, 31, 33, 34, 52, 53, 56, 57, 75, 76]
    meetingtime.relaxations.bounds.rlt_obbt.x_bound: [10, 12, 15]

- why: "equivalent: a limit moved by one (400 000 or 400 001 products, far above the tests' LPs); without a finite incumbent the upper bound's default is F0 = inf itself; an infinite LP value is +inf or -inf, and +inf passes > 0 and >= 0 and > 1 alike; with two entries in the history, [+1] is [-1]"
  mutants:
    meetingtime.relaxations.bounds.rlt.x_bound: [1, 21, 59, 70, 71]
    meetingtime.relaxations.bounds.rlt_obbt.x_bound: [19]

- why: "not killed: the bound tightening's time budget (its share of the limit, its floor, the default 60 s) and the rounds' default changes how long it may run, not what the tests' short tightenings reach; the value after the last round but one is a valid (weaker) bound as well"
  mutants:
    meetingtime.relaxations.bounds.rlt.x_bound: [40, 41, 46, 47, 48, 49, 50, 51, 60]
    meetingtime.relaxations.bounds.rlt_obbt.x_bound: [5, 13, 14]

- why: "not killed: which cheap pursuer lower_bound compares with when given none (the identity, the evader's reversal, the max-entropy chain, or fewer of them); every bound is valid whatever incumbent it is compared with, and the tests check that the best verified candidate is kept, not which candidates are tried"
  mutants:
    meetingtime.relaxations.bounds.x_lower_bound: [15, 17]
    meetingtime.relaxations.bounds._common.x_incumbent_chain: [5, 7, 9, 12, 13, 14, 19, 20, 21, 22, 23, 24, 26, 28]

- why: "equivalent: verify's default tolerance is 1e-8; the solver's name is always set once the LP has been solved, so the getattr default is never read"
  mutants:
    meetingtime.relaxations.bounds._common.x__verified: [5]
    meetingtime.relaxations.bounds.rlt.x_bound: [84, 87]

- why: "not killed: a gap exactly at CERTIFY_GAP; the status text before the numerical-error note (the note itself is tested)"
  mutants:
    meetingtime.relaxations.bounds._common.x_finish: [29, 34]

- why: "not killed: the bound tightening's rounds, time budget and stopping tolerance, and its rounding margins (1e-7 relative, 1e-9 absolute, outwards), change how tight the bounds on M get, not their validity at the tests' resolution; an infeasible tightening is also found at the end of its round when the early test is changed"
  mutants:
    meetingtime.relaxations.bounds.rlt.x_obbt: [1, 2, 3, 14, 17, 33, 34, 35, 36, 37, 38, 47, 48, 49, 53, 54, 55, 57, 58, 67]

- why: "not killed: the early exit of a tightening that finds an empty range mid-round; the tests' infeasible tightenings are found at the end of their round, where the history's last value is inf"
  mutants:
    meetingtime.relaxations.bounds.rlt.x_obbt: [59, 60]

- why: "equivalent: every caller passes symmetry; M's lower bounds are all 1 in either layout; the bounds arrive as float arrays; a vector reshaped to a row or a column is the same in either order; where every bound is finite the big-M fill is never read, and 1e9 or 1e9 + 1 is never active"
  mutants:
    meetingtime.relaxations.bounds.rlt.xǁRLTǁ__init__: [1, 22, 26, 31]
    meetingtime.relaxations.bounds.rlt.xǁRLTǁset_bounds: [3, 5, 7, 9, 24, 27, 36, 39]

- why: "not killed: RLT's bounds on M taken a priori instead of the tightened ones handed in, or the upper ones laid out row-major: looser bounds that change no bound on the tests' instances; the LP's objective weights laid out row-major, which is the same on the tests' instances where pi_p = pi_e; a failed LP reported as NaN instead of -inf"
  mutants:
    meetingtime.relaxations.bounds.rlt.xǁRLTǁ__init__: [6, 7, 10, 11, 23]
    meetingtime.relaxations.bounds.rlt.xǁRLTǁlower_bound: [5, 6]

- why: "killed since this run (checked by planting it by hand): tests/test_bounds.py::test_every_relaxation_holds_at_every_feasible_pursuer on a problem with pi_p != pi_e (F with the weights transposed is not the pursuer's F); the group's next run counts it"
  mutants:
    meetingtime.relaxations.bounds.rlt.xǁRLTǁset_bounds: [20]

- why: "not killed: the tightening's stopping rule (its time test, its stall test on the last two bounds, which entry of the history it reads) changes how many rounds run, not the validity of the bounds each round keeps"
  mutants:
    meetingtime.relaxations.bounds.rlt.x_obbt: [66, 68, 69, 70, 72, 73, 74, 75, 76, 79, 80, 82, 83, 85, 86]

- why: "equivalent: the marker of 'no orbit' is any negative edge index, and a non-negative one with an empty orbit moves the incumbent by the identity and adds no cut; zip's strict flag on two arrays of one length"
  mutants:
    meetingtime.relaxations.bounds._bilinear.x_symmetry_orbit: [3, 5, 6, 13, 16, 17, 19, 20, 24, 27, 28]

- why: "not killed: no symmetry breaking for an instance with exactly two automorphisms (a weaker, valid model; no test instance has two)"
  mutants:
    meetingtime.relaxations.bounds._bilinear.x_symmetry_orbit: [4]

- why: "equivalent in value: which LP solver is the default, or cvxpy's own choice when the name is dropped; the LP solvers give the same bound (tested)"
  mutants:
    meetingtime.relaxations.bounds.mccormick.x__solve: [3, 4, 5, 12, 13]

- why: "equivalent: x <= 2 is implied by the row sums; cvxpy's vec and reshape take order None as Fortran order"
  mutants:
    meetingtime.relaxations.bounds.rlt.xǁRLTǁset_bounds: [51, 59, 61, 65, 68, 73, 76]

- why: "not killed: a weakened bound-factor product of the RLT model (a sign flipped so that the inequality holds more widely); containment cannot catch a weakening, and these do not bind on the tests' instances"
  mutants:
    meetingtime.relaxations.bounds.rlt.xǁRLTǁset_bounds: [89, 90, 98, 99]

- why: "not killed: which orbit of edges the symmetry cuts break (another orbit, a tie broken the other way); the cuts are valid on any orbit of the automorphism group"
  mutants:
    meetingtime.relaxations.bounds._bilinear.x_symmetry_orbit: [29, 35]

- why: "equivalent: a limit moved by one (5000 or 5001 automorphisms, far above the tests' groups)"
  mutants:
    meetingtime.relaxations.bounds._common.x_automorphisms: [1]

- why: "killed since this run (checked by planting it by hand): tests/test_bounds.py::test_an_automorphism_keeps_the_pursuers_stationary_distribution (node keys that forget pi_p admit relabellings that change F); the group's next run counts it"
  mutants:
    meetingtime.relaxations.bounds._common.x_automorphisms: [6, 10, 11, 12, 15, 16, 17]

- why: "not killed: pi_p rounded to 11 digits instead of 10 when automorphisms are matched; no test instance has distributions that differ in the 11th digit"
  mutants:
    meetingtime.relaxations.bounds._common.x_automorphisms: [13]

- why: "not killed in this group: SCIP's progress hook is run only by tests/test_cli_inputs.py::test_the_global_solve_reports_its_dual_bound_and_gap, which is outside the bounds group's test files (the CLI's tests); no test of the group calls it"
  mutants:
    meetingtime.relaxations.bounds.scip.x__watch: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35]
