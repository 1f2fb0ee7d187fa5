"""Evaluation figures of SPEC section 8 as plain functions of arrays.

Time domain: peak ``max |x|`` and RMS ``sqrt(mean x^2)`` of a response history and their ratios to a
reference configuration (zeroed control for the two-story, passive isolation for the six-story).

Frequency domain (ground BLWN): the transfer-function magnitude at the first natural frequency
(the first-mode peak) and the "RMS response" of the study, the area under the magnitude curve over
a band, ``A = int_band |G(f)| W(f) df``, optionally weighted by the Kanai-Tajimi filter magnitude
``W = |F(j 2 pi f)|`` of Eq. 6.15 (w_g = 10 rad/s, zeta_g = 0.3) so the figure reflects earthquake
frequency content; and their ratios to the references.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iso_core.analysis.errors import AnalysisError
from iso_core.excitation.synthetic import KANAI_TAJIMI_W_G, KANAI_TAJIMI_ZETA_G, kanai_tajimi_psd

__all__ = [
    "EVALUATION_BAND_HZ",
    "band_rms",
    "first_mode_peak",
    "kanai_tajimi_weight",
    "peak",
    "ratio",
    "rms",
]

Array = NDArray[np.float64]

EVALUATION_BAND_HZ: tuple[float, float] = (0.5, 30.0)
"""Band of the frequency-domain "RMS" [Hz]. Assumption: SPEC 8 says "over the band"; 30 Hz is where
the study's identified models and the L/S rules stop trusting the data, 0.5 Hz keeps the
poorly excited, low-coherence bins of the modified BLWN out."""


def _signal(x: ArrayLike, what: str = "signal") -> Array:
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        raise AnalysisError(f"{what} is empty")
    if not np.all(np.isfinite(a)):
        raise AnalysisError(f"{what} contains NaN or infinite samples")
    return a


def peak(x: ArrayLike, *, axis: int | None = 0) -> Array | float:
    """Peak absolute value ``max |x|`` (along ``axis``; a float for 1-D input)."""
    a = _signal(x)
    out = np.max(np.abs(a), axis=axis if a.ndim > 1 else None)
    return float(out) if np.ndim(out) == 0 else np.asarray(out)


def rms(x: ArrayLike, *, axis: int | None = 0) -> Array | float:
    """Root mean square ``sqrt(mean x^2)`` about zero (along ``axis``; a float for 1-D input)."""
    a = _signal(x)
    out = np.sqrt(np.mean(a**2, axis=axis if a.ndim > 1 else None))
    return float(out) if np.ndim(out) == 0 else np.asarray(out)


def ratio(value: float | None, reference: float | None) -> float | None:
    """``value / reference``; None if either is missing, NaN if the reference is zero or not finite."""
    if value is None or reference is None:
        return None
    if not (math.isfinite(reference) and reference != 0.0) or not math.isfinite(value):
        return float("nan")
    return float(value / reference)


def kanai_tajimi_weight(f_hz: ArrayLike, *, w_g: float = KANAI_TAJIMI_W_G,
                        zeta_g: float = KANAI_TAJIMI_ZETA_G) -> Array:
    """Kanai-Tajimi filter magnitude ``|F(j 2 pi f)|`` (Eq. 6.15), 1 at ``f = 0``."""
    return np.sqrt(kanai_tajimi_psd(f_hz, w_g, zeta_g, 1.0))


def _response(f_hz: ArrayLike, G: ArrayLike) -> tuple[Array, Array]:
    f = np.asarray(f_hz, dtype=float)
    mag = np.abs(np.asarray(G))
    if f.ndim != 1 or mag.shape[:1] != f.shape:
        raise AnalysisError(f"frequencies {f.shape} and transfer function {mag.shape} do not match")
    if f.size < 2 or np.any(np.diff(f) <= 0):
        raise AnalysisError("frequencies must be at least two, strictly increasing")
    return f, mag


def first_mode_peak(f_hz: ArrayLike, G: ArrayLike, f1_hz: float) -> Array | float:
    """Magnitude ``|G(f_1)|`` at the first natural frequency (SPEC 8 first-mode peak).

    Parameters
    ----------
    f_hz
        Frequencies [Hz].
    G
        ``(nf,)`` or ``(nf, n)`` transfer functions (complex or magnitudes).
    f1_hz
        First natural frequency [Hz] of the run (peak picking); ``|G|`` is interpolated linearly.
    """
    f, mag = _response(f_hz, G)
    if not (math.isfinite(f1_hz) and f[0] <= f1_hz <= f[-1]):
        raise AnalysisError(f"first natural frequency {f1_hz} Hz outside the data ({f[0]} - {f[-1]} Hz)")
    if mag.ndim == 1:
        return float(np.interp(f1_hz, f, mag))
    return np.array([np.interp(f1_hz, f, mag[:, i]) for i in range(mag.shape[1])])


def band_rms(f_hz: ArrayLike, G: ArrayLike, *, band_hz: tuple[float, float] = EVALUATION_BAND_HZ,
             weighting: str | None = None, w_g: float = KANAI_TAJIMI_W_G,
             zeta_g: float = KANAI_TAJIMI_ZETA_G) -> Array | float:
    """The study's "RMS response": area under the magnitude curve over a band (SPEC 8).

    ``A = int_{f_lo}^{f_hi} |G(f)| W(f) df`` by the trapezoidal rule on the bins inside the band,
    with ``W = 1`` or ``W = |F(j 2 pi f)|`` (Kanai-Tajimi, Eq. 6.15) for ``weighting='kanai_tajimi'``.
    Only ratios of ``A`` between configurations are meaningful (unit: that of ``|G|`` times Hz).

    Parameters
    ----------
    f_hz
        Frequencies [Hz].
    G
        ``(nf,)`` or ``(nf, n)`` transfer functions (complex or magnitudes); NaN bins count as 0.
    band_hz
        ``(f_lo, f_hi)`` [Hz].
    weighting
        None or ``'kanai_tajimi'``.
    w_g, zeta_g
        Kanai-Tajimi parameters [rad/s], [-] (SPEC 8: 10 rad/s, 0.3).
    """
    f, mag = _response(f_hz, G)
    lo, hi = band_hz
    if not (0 <= lo < hi):
        raise AnalysisError(f"band must be (low, high) with 0 <= low < high, got {band_hz}")
    inside = (f >= lo) & (f <= hi)
    if np.count_nonzero(inside) < 2:
        raise AnalysisError(f"fewer than two frequency bins inside the band {lo} - {hi} Hz")
    if weighting is None:
        W = np.ones(f.size)
    elif weighting == "kanai_tajimi":
        W = kanai_tajimi_weight(f, w_g=w_g, zeta_g=zeta_g)
    else:
        raise AnalysisError(f"weighting must be None or 'kanai_tajimi', got {weighting!r}")
    integrand = np.nan_to_num(mag[inside]) * (W[inside] if mag.ndim == 1 else W[inside][:, None])
    # A = int |G| W df
    area = np.trapezoid(integrand, f[inside], axis=0)
    return float(area) if np.ndim(area) == 0 else np.asarray(area)
