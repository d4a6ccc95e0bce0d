"""Regenerate the paper's tables and figures from the public API (``meetingtime figures``).

See ``paper_figures/README.md`` for the index of outputs; :func:`make_all` writes them all.
"""

from .classify import BestResponse, best_response, classify_chain, is_tour
from .make import make_all

__all__ = ["BestResponse", "best_response", "classify_chain", "is_tour", "make_all"]
