"""Exceptions of :mod:`iso_core.analysis` (one-line messages naming the problem)."""

from __future__ import annotations

__all__ = ["AnalysisError", "RunDataError"]


class AnalysisError(ValueError):
    """Bad input to an analysis function; the message names the argument or run and the problem."""


class RunDataError(AnalysisError):
    """A run directory cannot be analysed as asked.

    ``recoverable`` is True when the run or its bag is incomplete (aborted run, truncated bag,
    missing steps) and ``allow_partial=True`` would analyse the recorded part; ``message`` is the
    problem alone, ``str(err)`` adds that hint.
    """

    def __init__(self, message: str, *, recoverable: bool = False) -> None:
        self.message = message
        self.recoverable = recoverable
        hint = "; allow_partial=True analyses the recorded part (marked partial)" if recoverable else ""
        super().__init__(message + hint)
