"""Natural frequencies and damping by peak picking (half-power bandwidth), SPEC 8."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

__all__ = ["Peak", "pick_peaks"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Peak:
    """A resonance peak: frequency [Hz], magnitude, and half-power damping ratio (NaN if unresolved)."""

    f_hz: float
    magnitude: float
    damping: float


def pick_peaks(f_hz: Array, magnitude: Array, *, n: int, band_hz: tuple[float, float] = (0.5, 40.0),
               prominence_db: float = 1.0, smooth_bins: int = 3) -> list[Peak]:
    """The ``n`` lowest resonance peaks of ``|H|`` inside ``band_hz``.

    Peaks are local maxima of the (lightly smoothed) dB magnitude with a prominence of at least
    ``prominence_db``; the frequency is refined by a parabola through the three bins around the
    maximum, damping by the half-power bandwidth zeta = (f2 - f1) / (2 f_n).
    """
    f_hz = np.asarray(f_hz, dtype=float)
    mag = np.abs(np.asarray(magnitude))
    if f_hz.shape != mag.shape:
        raise ValueError("frequency and magnitude arrays differ in shape")
    db = 20 * np.log10(np.maximum(mag, 1e-300))
    if smooth_bins > 1:
        db = np.convolve(db, np.ones(smooth_bins) / smooth_bins, mode="same")
    inside = (f_hz >= band_hz[0]) & (f_hz <= band_hz[1])
    idx, _ = scipy.signal.find_peaks(np.where(inside, db, -np.inf), prominence=prominence_db)
    peaks: list[Peak] = []
    for i in idx[:n]:
        fi = float(f_hz[i])
        if 0 < i < len(f_hz) - 1:
            y0, y1, y2 = db[i - 1], db[i], db[i + 1]
            denom = y0 - 2 * y1 + y2
            if denom < 0:
                fi = float(f_hz[i] + 0.5 * (y0 - y2) / denom * (f_hz[1] - f_hz[0]))
        half = mag[i] / np.sqrt(2.0)
        lo = i
        while lo > 0 and mag[lo] > half:
            lo -= 1
        hi = i
        while hi < len(mag) - 1 and mag[hi] > half:
            hi += 1
        zeta = float((f_hz[hi] - f_hz[lo]) / (2 * fi)) if lo > 0 and hi < len(mag) - 1 else float("nan")
        peaks.append(Peak(f_hz=fi, magnitude=float(mag[i]), damping=zeta))
    return peaks
