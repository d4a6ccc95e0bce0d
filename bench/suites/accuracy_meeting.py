"""``accuracy-meeting``: meeting times of pairs of chains, entrywise, against a 50-digit
solve of the Kronecker system (:func:`bench.accuracy.referee_meeting_times`), for each
evaluation method of the core; nearly decomposable pairs (``1e-8``) beside well
conditioned ones.  A run succeeds when its largest entrywise relative error is at most
``1e-10``."""

from . import Instance, Suite

_PAIRS = (("decomposable:4:0:1e-8", "decomposable:4:10:1e-8"),
          ("decomposable:6:1:1e-8", "decomposable:6:11:1e-8"),
          ("decomposable:8:2:1e-8", "decomposable:8:12:1e-8"),
          ("dense:6:0", "dense:6:1"), ("periodic:6:0", "reversible:6:0"))

SUITE = Suite(
    name="accuracy-meeting",
    kind="accuracy",
    instances=tuple(Instance(f"{p.split(':')[0]}{p.split(':')[1]}-{i}", e, "", pursuer=p)
                    for i, (p, e) in enumerate(_PAIRS)),
    methods=("dense", "sparse", "krylov", "auto"),
    description="entrywise accuracy of the meeting-time methods",
)
