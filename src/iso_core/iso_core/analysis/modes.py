"""Natural frequencies, damping and mode shapes from measured transfer functions (SPEC 8).

Peak picking: the magnitudes of several transfer functions (e.g. ground acceleration to every
absolute floor acceleration, one direction) are normalised by their maxima in the band and
combined by their envelope, so a mode shows up even where one output sits near a node of it.
Peaks of the envelope give the natural frequencies (:func:`iso_core.analysis.peaks.pick_peaks`);
the damping of each mode comes from the half-power bandwidth of the output that responds most
at that frequency; the mode shape from the complex transfer-function values of all outputs at the
peak, rotated by the phase of the largest one, real part, normalised to a largest entry of +1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.peaks import half_power_damping, pick_peaks

__all__ = ["Mode", "mac", "modal_analysis", "mode_shape"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Mode:
    """One identified mode.

    Attributes
    ----------
    f_hz
        Natural frequency [Hz] (peak of the transfer-function envelope).
    damping
        Half-power damping ratio [-] (NaN if the peak is not resolved).
    shape
        Real mode shape over ``outputs``, largest entry +1.
    outputs
        Output channel names, in the order of ``shape``.
    """

    f_hz: float
    damping: float
    shape: Array
    outputs: tuple[str, ...]

    def __post_init__(self) -> None:
        shape = np.asarray(self.shape, dtype=float)
        if shape.shape != (len(self.outputs),):
            raise AnalysisError(f"mode shape has {shape.size} entries for {len(self.outputs)} outputs")
        object.__setattr__(self, "shape", shape)


def _as_matrix(f_hz: ArrayLike, G: ArrayLike) -> tuple[Array, NDArray[np.complex128]]:
    f = np.asarray(f_hz, dtype=float)
    H = np.asarray(G, dtype=complex)
    if H.ndim == 1:
        H = H[:, None]
    if f.ndim != 1 or H.ndim != 2 or H.shape[0] != f.shape[0]:
        raise AnalysisError(f"frequencies {f.shape} and transfer functions {H.shape} do not match (nf, n_outputs)")
    if f.size < 3 or np.any(np.diff(f) <= 0):
        raise AnalysisError("frequencies must be at least three, strictly increasing")
    return f, H


def mode_shape(f_hz: ArrayLike, G: ArrayLike, f_mode: float) -> Array:
    """Real mode shape from ``G(f)`` of several outputs at the natural frequency ``f_mode``.

    Near an isolated, lightly damped mode ``G_i(f_n) ~ c phi_i`` with one complex ``c`` for all
    outputs, so ``Re(G_i / G_ref)`` with the largest ``|G_ref|`` is ``phi_i / phi_ref``.

    Parameters
    ----------
    f_hz
        Frequencies [Hz], ``(nf,)``.
    G
        ``(nf, n_outputs)`` complex transfer functions from one input.
    f_mode
        Natural frequency [Hz]; the values are interpolated linearly between bins.

    Returns
    -------
    numpy.ndarray
        ``(n_outputs,)``, largest entry +1.
    """
    f, H = _as_matrix(f_hz, G)
    if not (f[0] <= f_mode <= f[-1]):
        raise AnalysisError(f"mode frequency {f_mode} Hz outside the data ({f[0]} - {f[-1]} Hz)")
    values = np.array([np.interp(f_mode, f, H[:, i].real) + 1j * np.interp(f_mode, f, H[:, i].imag)
                       for i in range(H.shape[1])])
    ref = int(np.argmax(np.abs(values)))
    if not np.abs(values[ref]) > 0:
        return np.full(H.shape[1], np.nan)
    # phi_i / phi_ref = Re(G_i / G_ref)
    shape = (values / values[ref]).real
    return shape / shape[int(np.argmax(np.abs(shape)))]


def mac(phi_a: ArrayLike, phi_b: ArrayLike) -> float:
    """Modal assurance criterion ``|phi_a' phi_b|^2 / ((phi_a' phi_a) (phi_b' phi_b))`` in [0, 1]."""
    a = np.asarray(phi_a, dtype=float)
    b = np.asarray(phi_b, dtype=float)
    return float(np.dot(a, b) ** 2 / (np.dot(a, a) * np.dot(b, b)))


def modal_analysis(f_hz: ArrayLike, G: ArrayLike, *, outputs: Sequence[str] | None = None, n_modes: int,
                   band_hz: tuple[float, float] = (0.5, 40.0), prominence_db: float = 3.0,
                   smooth_bins: int = 5, coherence: ArrayLike | None = None,
                   coherence_min: float = 0.0) -> tuple[Mode, ...]:
    """Natural frequencies, damping and mode shapes by peak picking (SPEC 8).

    Parameters
    ----------
    f_hz
        Frequencies [Hz], ``(nf,)``.
    G
        ``(nf,)`` or ``(nf, n_outputs)`` transfer functions from one input (ground acceleration or
        one actuator command) to the outputs whose modes are wanted (absolute floor accelerations).
    outputs
        Output names (default ``y0, y1, ...``).
    n_modes
        Number of modes to return at most (the lowest ``n_modes`` peaks in ``band_hz``).
    band_hz, prominence_db, smooth_bins
        Passed to :func:`~iso_core.analysis.peaks.pick_peaks` (applied to the normalised envelope).
    coherence, coherence_min
        Optional ``(nf, n_outputs)`` coherences: bins of an output below ``coherence_min`` are
        replaced by a linear interpolation between the neighbouring well-estimated bins before the
        envelope is formed (noise peaks); default 0 uses every bin.

    Returns
    -------
    tuple of Mode
        Ascending in frequency; fewer than ``n_modes`` if fewer peaks are found.
    """
    f, H = _as_matrix(f_hz, G)
    if n_modes < 1:
        raise AnalysisError(f"n_modes must be >= 1, got {n_modes}")
    lo, hi = band_hz
    if not (0 <= lo < hi):
        raise AnalysisError(f"band must be (low, high) with 0 <= low < high, got {band_hz}")
    names = tuple(f"y{i}" for i in range(H.shape[1])) if outputs is None else tuple(outputs)
    if len(names) != H.shape[1]:
        raise AnalysisError(f"{len(names)} output names for {H.shape[1]} transfer functions")
    mag = np.nan_to_num(np.abs(H))
    if coherence is not None and coherence_min > 0:
        coh = np.asarray(coherence, dtype=float).reshape(mag.shape)
        for k in range(mag.shape[1]):
            good = coh[:, k] >= coherence_min
            # low-coherence bins are bridged linearly from their neighbours (no artificial dips)
            mag[:, k] = np.interp(f, f[good], mag[good, k]) if np.any(good) else 0.0
    inside = (f >= lo) & (f <= hi)
    scale = np.max(mag[inside], axis=0) if np.any(inside) else np.zeros(mag.shape[1])
    scale = np.where(scale > 0, scale, 1.0)
    normalised = mag / scale
    envelope = np.max(normalised, axis=1)
    peaks = pick_peaks(f, envelope, n=n_modes, band_hz=band_hz, prominence_db=prominence_db,
                       smooth_bins=smooth_bins)
    modes: list[Mode] = []
    for peak in peaks:
        i_peak = int(np.argmin(np.abs(f - peak.f_hz)))
        dominant = int(np.argmax(normalised[i_peak]))
        # the bin of the dominant output's own maximum next to the envelope peak
        window = slice(max(0, i_peak - 2), min(f.size, i_peak + 3))
        i_dom = window.start + int(np.argmax(mag[window, dominant]))
        zeta = half_power_damping(f, mag[:, dominant], i_dom, f_peak=peak.f_hz)
        modes.append(Mode(f_hz=peak.f_hz, damping=zeta, shape=mode_shape(f, H, peak.f_hz), outputs=names))
    return tuple(modes)
