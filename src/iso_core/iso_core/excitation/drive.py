"""Uncompensated table drives: the displacement that a perfect table would need (SPEC section 5).

Until a drive has been found by transfer function iteration, a record is played by double
integration of its acceleration in the frequency domain, D(f) = -A(f) / (2 pi f)^2, with a
high-pass below ``highpass_hz`` so that the drive has no drift and fits the table stroke, and a
low-pass above ``lowpass_hz`` so that it does not ring the table's oil column. Runs with
such a drive are marked 'uncompensated' in run.json: the achieved motion differs from the target.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["drive_acceleration", "naive_drive"]

Array = NDArray[np.float64]


def naive_drive(accel: Array, dt: float, *, highpass_hz: float = 0.4, lowpass_hz: float = 25.0,
                order: int = 4) -> Array:
    """Displacement drive whose second derivative is ``accel`` between ``highpass_hz`` and ``lowpass_hz``
    (the low-pass keeps the drive away from the table's oil-column resonance, 40-50 Hz).

    ``accel`` has shape (n,) or (n, axes); the result has the same shape [m].
    """
    a = np.asarray(accel, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError("target acceleration contains NaN or infinite samples")
    if dt <= 0:
        raise ValueError(f"dt must be positive, got {dt!r}")
    n = a.shape[0]
    n_fft = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfftfreq(n_fft, dt)
    w = 2 * np.pi * f
    # Butterworth high-pass magnitude |H| = (f/fc)^N / sqrt(1 + (f/fc)^2N), zero-phase
    ratio = np.where(f > 0, f / highpass_hz, 0.0)
    hp = ratio**order / np.sqrt(1.0 + ratio ** (2 * order))
    # Butterworth low-pass magnitude 1 / sqrt(1 + (f/fc)^2N), zero-phase
    hp = hp / np.sqrt(1.0 + (f / lowpass_hz) ** (2 * order))
    with np.errstate(divide="ignore", invalid="ignore"):
        integ = np.where(w > 0, -hp / w**2, 0.0)
    A = np.fft.rfft(a, n=n_fft, axis=0)
    shape = (-1,) + (1,) * (a.ndim - 1)
    d = np.fft.irfft(A * integ.reshape(shape), n=n_fft, axis=0)[:n]
    # start and end at rest: cosine ramps of 1 s (a drive that starts off zero is a step for the table)
    ramp = min(int(round(1.0 / dt)), n // 4)
    if ramp > 1:
        w = 0.5 - 0.5 * np.cos(np.pi * np.arange(ramp) / ramp)
        d[:ramp] *= w.reshape(shape)
        d[n - ramp:] *= w[::-1].reshape(shape)
    return np.ascontiguousarray(d)


def drive_acceleration(drive: Array, dt: float) -> Array:
    """Second derivative of a drive by central differences (the ideal table's acceleration)."""
    d = np.asarray(drive, dtype=float)
    return np.gradient(np.gradient(d, dt, axis=0), dt, axis=0)
