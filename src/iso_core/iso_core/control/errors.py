"""Exceptions of the control design toolkit (SPEC section 7, ARCHITECTURE section 5)."""

from __future__ import annotations

__all__ = ["ArtifactError", "ControlDesignError"]


class ControlDesignError(ValueError):
    """A controller cannot be designed: bad weights, channels, filters or an unstable result."""


class ArtifactError(ValueError):
    """A controller artifact file is malformed, inconsistent, or does not fit the plant's channels."""
