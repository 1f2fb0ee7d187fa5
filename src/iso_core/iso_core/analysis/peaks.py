"""Natural frequencies and damping by peak picking (half-power bandwidth), SPEC 8."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

__all__ = ["Peak", "half_power_damping", "pick_peaks"]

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
    maximum, damping by the half-power bandwidth zeta = (f2 - f1) / (2 f_n) with linearly
    interpolated crossings (:func:`half_power_damping`).
    """
    f_hz = np.asarray(f_hz, dtype=float)
    mag = np.abs(np.asarray(magnitude))
    if f_hz.shape != mag.shape:
        raise ValueError("frequency and magnitude arrays differ in shape")
    db = 20 * np.log10(np.maximum(mag, 1e-300))
    if smooth_bins > 1:
        db = np.convolve(db, np.ones(smooth_bins) / smooth_bins, mode="same")
    # peaks of the whole curve, kept if inside the band: masking the outside with -inf would make
    # a magnitude still rising at a band edge look like a peak
    idx, _ = scipy.signal.find_peaks(db, prominence=prominence_db)
    idx = idx[(f_hz[idx] >= band_hz[0]) & (f_hz[idx] <= band_hz[1])]
    peaks: list[Peak] = []
    for i in idx[:n]:
        fi = float(f_hz[i])
        if 0 < i < len(f_hz) - 1:
            y0, y1, y2 = db[i - 1], db[i], db[i + 1]
            denom = y0 - 2 * y1 + y2
            if denom < 0:
                # vertex of the parabola through the three bins, at most half a bin from the maximum
                offset = float(np.clip(0.5 * (y0 - y2) / denom, -0.5, 0.5))
                fi = float(f_hz[i] + offset * (f_hz[i + 1] - f_hz[i - 1]) / 2.0)
        zeta = half_power_damping(f_hz, mag, int(i), f_peak=fi)
        peaks.append(Peak(f_hz=fi, magnitude=float(mag[i]), damping=zeta))
    return peaks


def half_power_damping(f_hz: Array, magnitude: Array, i_peak: int, *, f_peak: float | None = None) -> float:
    """Damping ratio by the half-power bandwidth, ``zeta = (f2 - f1) / (2 f_n)``.

    ``f1 < f_n < f2`` are where ``|H|`` falls to ``|H(f_peak)| / sqrt(2)`` on either side of bin
    ``i_peak``, located between bins by linear interpolation of the magnitude (so the estimate does
    not jump by whole bins). NaN when a side does not fall to the half-power level inside the data.

    Parameters
    ----------
    f_hz, magnitude
        Frequency grid [Hz] and ``|H|`` (linear, not dB).
    i_peak
        Index of the peak bin.
    f_peak
        Refined peak frequency [Hz] used as ``f_n`` (default ``f_hz[i_peak]``).
    """
    f = np.asarray(f_hz, dtype=float)
    mag = np.abs(np.asarray(magnitude))
    i = int(i_peak)
    fn = float(f[i]) if f_peak is None else float(f_peak)
    half = mag[i] / np.sqrt(2.0)
    lo = i
    while lo > 0 and mag[lo] > half:
        lo -= 1
    hi = i
    while hi < len(mag) - 1 and mag[hi] > half:
        hi += 1
    if mag[lo] > half or mag[hi] > half or fn <= 0:
        return float("nan")
    # linear interpolation of |H| between the last bin above and the first bin below half power
    f1 = f[lo] + (half - mag[lo]) * (f[lo + 1] - f[lo]) / (mag[lo + 1] - mag[lo])
    f2 = f[hi - 1] + (half - mag[hi - 1]) * (f[hi] - f[hi - 1]) / (mag[hi] - mag[hi - 1])
    return float((f2 - f1) / (2.0 * fn))
