"""Experimental transfer functions (SPEC 6.1, Eq. 5.1): averaged spectra with a Hann window."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

__all__ = ["FrequencyResponse", "transfer_function"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FrequencyResponse:
    """A measured SISO frequency response ``H(f)`` with its coherence."""

    f_hz: Array
    H: NDArray[np.complex128]
    coherence: Array

    @property
    def magnitude_db(self) -> Array:
        return 20.0 * np.log10(np.maximum(np.abs(self.H), 1e-300))


def transfer_function(u: Array, y: Array, dt: float, *, segment_s: float = 8.0,
                      overlap: float = 0.5, detrend: str = "constant") -> FrequencyResponse:
    """H1 estimate ``G_yu = S_yu / S_uu`` (Eq. 5.1) averaged over Hann-windowed segments."""
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.shape != y.shape or u.ndim != 1:
        raise ValueError(f"input and output must be 1-D of equal length, got {u.shape} and {y.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("input or output contains NaN or infinite samples")
    fs = 1.0 / dt
    nperseg = min(len(u), int(round(segment_s * fs)))
    if nperseg < 16:
        raise ValueError(f"too few samples ({len(u)}) for a transfer function estimate")
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=int(overlap * nperseg), detrend=detrend)
    f, S_uu = scipy.signal.welch(u, **kw)  # type: ignore[arg-type]
    _, S_yy = scipy.signal.welch(y, **kw)  # type: ignore[arg-type]
    # scipy's csd(x, y) = conj(X) Y, so csd(u, y) is S_yu
    _, S_yu = scipy.signal.csd(u, y, **kw)  # type: ignore[arg-type]
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(S_uu > 0, S_yu / S_uu, 0.0)
        coh = np.where(S_uu * S_yy > 0, np.abs(S_yu) ** 2 / (S_uu * S_yy), 0.0)
    return FrequencyResponse(f_hz=f, H=H.astype(complex), coherence=coh.real)
