"""Argument checks shared by the excitation modules (private).

Each helper normalises one argument and raises :class:`ExcitationError` with a one-line message that
names the argument and the offending value.
"""

from __future__ import annotations

import math
import numbers
from typing import cast

import numpy as np
from numpy.typing import NDArray

from .errors import ExcitationError

__all__ = [
    "as_finite_signal",
    "check_band",
    "check_seed",
    "n_samples",
    "non_negative_float",
    "positive_float",
]


def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ExcitationError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ExcitationError(f"{name} must be finite, got {out}")
    return out


def positive_float(name: str, value: object) -> float:
    """Return ``value`` as a float; raise unless it is a finite real number > 0."""
    out = _real(name, value)
    if out <= 0.0:
        raise ExcitationError(f"{name} must be > 0, got {out}")
    return out


def non_negative_float(name: str, value: object) -> float:
    """Return ``value`` as a float; raise unless it is a finite real number >= 0."""
    out = _real(name, value)
    if out < 0.0:
        raise ExcitationError(f"{name} must be >= 0, got {out}")
    return out


def check_seed(seed: object) -> int:
    """Return ``seed`` as an int; raise unless it is a non-negative integer (not a bool)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ExcitationError(f"seed must be a non-negative integer, got {type(seed).__name__} {seed!r}")
    if int(seed) < 0:
        raise ExcitationError(f"seed must be a non-negative integer, got {int(seed)}")
    return int(seed)


def n_samples(duration_s: object, dt: object) -> tuple[int, float, float]:
    """Check ``duration_s`` and ``dt`` and return ``(n, duration_s, dt)`` with ``n = round(duration/dt)``.

    Raises if either is not a positive finite number or if the duration holds fewer than 2 samples.
    """
    duration = positive_float("duration_s", duration_s)
    step = positive_float("dt", dt)
    n = round(duration / step)
    if n < 2:
        raise ExcitationError(f"duration_s = {duration} s holds fewer than 2 samples of dt = {step} s")
    return n, duration, step


def check_band(band_hz: object, dt: float) -> tuple[float, float]:
    """Return ``(f_lo, f_hi)``; raise unless ``0 <= f_lo < f_hi <= 1/(2 dt)`` (Nyquist)."""
    try:
        lo_raw, hi_raw = cast("tuple[object, object]", band_hz)
    except (TypeError, ValueError):
        raise ExcitationError(f"band_hz must be a pair (f_lo, f_hi) in Hz, got {band_hz!r}") from None
    lo = non_negative_float("band_hz[0]", lo_raw)
    hi = positive_float("band_hz[1]", hi_raw)
    nyquist = 0.5 / dt
    if lo >= hi:
        raise ExcitationError(f"band_hz must have f_lo < f_hi, got ({lo}, {hi})")
    if hi > nyquist * (1.0 + 1e-9):
        raise ExcitationError(f"band_hz upper edge {hi} Hz exceeds the Nyquist frequency {nyquist} Hz of dt = {dt} s")
    return lo, hi


def as_finite_signal(name: str, value: object) -> NDArray[np.float64]:
    """Return ``value`` as a 1-D float array (a copy); raise if it is empty, not 1-D or not finite."""
    if isinstance(value, (str, bytes)):
        raise ExcitationError(f"{name} must be a 1-D array of numbers, got {type(value).__name__}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ExcitationError(f"{name} must be a 1-D array of numbers, got {type(value).__name__}") from None
    if arr.ndim != 1:
        raise ExcitationError(f"{name} must be 1-D, got shape {arr.shape}")
    if arr.size == 0:
        raise ExcitationError(f"{name} is empty")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ExcitationError(f"{name} contains NaN or infinite values (first at index {bad})")
    return arr
