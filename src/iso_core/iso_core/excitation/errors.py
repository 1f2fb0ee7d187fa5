"""The one exception type of the excitation package.

Every bad input to :mod:`iso_core.excitation` (NaN, wrong type, non-positive time step, duration or
PGA, unknown record name, malformed record file) raises :class:`ExcitationError` with one line that
names the problem and, where a file is involved, its path. It derives from :class:`ValueError`, so
callers that already catch ``ValueError`` keep working.
"""

from __future__ import annotations

__all__ = ["ExcitationError"]


class ExcitationError(ValueError):
    """Invalid excitation input: bad argument, unknown record or malformed record file."""
