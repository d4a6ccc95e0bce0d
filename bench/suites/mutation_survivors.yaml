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
