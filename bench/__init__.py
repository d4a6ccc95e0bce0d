"""The benchmark harness: suites, isolated runs, the results store, scoring and reports.

``meetingtime bench run --suite paper`` is the project's main job; the stored runs are a
pandas DataFrame through :func:`load_results`.
"""

from .store import ResultStore, load_results
from .suites import Instance, Suite, SuiteError, load_suite

__all__ = ["Instance", "ResultStore", "Suite", "SuiteError", "load_results", "load_suite"]
