"""Exception types of meetingtime.

Every error raised for bad input subclasses :class:`MeetingTimeError`, which is a
:class:`ValueError`, so ``except ValueError`` still catches them.  Infinite meeting
times are *not* errors: they are returned as ``inf``.
"""

from __future__ import annotations

__all__ = [
    "DimensionMismatchError",
    "GraphError",
    "InvalidChainError",
    "InvalidDistributionError",
    "MeetingTimeError",
    "MemoryBudgetError",
    "MethodFallbackWarning",
    "NonUniqueStationaryError",
    "SolverError",
    "UnknownMethodError",
]


class MeetingTimeError(ValueError):
    """Base class of all input errors raised by meetingtime."""


class InvalidChainError(MeetingTimeError):
    """A matrix is not a valid transition matrix (on the given graph)."""


class GraphError(MeetingTimeError):
    """A graph (adjacency matrix or specification) is malformed."""


class DimensionMismatchError(MeetingTimeError):
    """Two objects that must live on the same node set have different sizes."""


class InvalidDistributionError(MeetingTimeError):
    """A vector is not a probability distribution, or not stationary for its chain."""


class NonUniqueStationaryError(InvalidDistributionError):
    """The chain has several recurrent classes; a stationary distribution must be given."""


class UnknownMethodError(MeetingTimeError):
    """A method, backend or model name is not registered."""


class InvalidOptionError(MeetingTimeError):
    """An option's value is out of its range (e.g. a negative number of hops)."""


class MemoryBudgetError(MeetingTimeError):
    """A method would need more memory than allowed; the message names one that fits."""


class SolverError(MeetingTimeError):
    """An iterative solve did not reach its tolerance."""


class MethodFallbackWarning(UserWarning):
    """An explicitly requested method could not answer and another one did; the message
    names both (the answer is that of the method named)."""
