"""``mutation``: mutation testing of the numerical core, the certificates and the bench
metrics with mutmut (:mod:`bench.mutation`), one instance per group of modules, each run
against the tests that exercise it.  A run succeeds when its score is at least 95 % and
every surviving mutant is explained (``mutation_survivors.yaml`` beside this module).
Needs the source checkout (its ``tests/``) and ``pip install mutmut``."""

from meetingtime.bench.mutation import GROUPS

from . import Instance, Suite

SUITE = Suite(
    name="mutation",
    kind="mutation",
    instances=tuple(Instance(g, g, "", pursuer="") for g in GROUPS),  # in GROUPS' order
    methods=("mutmut",),
    description="mutants of the core, the certificates and the metrics against the tests",
)
