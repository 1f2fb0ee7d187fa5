"""PGA scaling and resampling of ground motions (SPEC section 4).

SPEC section 4: records are *linearly* scaled to a target peak ground acceleration (0.05, 0.1, 0.15
and 0.2 g in the study); both horizontal components of a bi-directional test are scaled together.
Records come at 0.005-0.02 s while the loop runs at 0.5 ms (2000 Hz, SPEC section 2), so they are
resampled with a polyphase filter that adds no spurious high-frequency content.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from ..units import G
from ._validate import as_finite_signal, positive_float
from .errors import ExcitationError

__all__ = ["LOOP_DT", "pad_or_trim", "pga_scale_factor", "resample", "scale_to_pga"]

Array = NDArray[np.float64]

LOOP_DT: float = 0.0005
"""Sample time of the lock-step loop [s] (2000 Hz, SPEC section 2)."""


def _peak(name: str, a: Array) -> float:
    peak = float(np.max(np.abs(a)))
    if peak == 0.0:
        raise ExcitationError(f"{name} is identically zero; cannot scale it to a PGA")
    return peak


def scale_to_pga(a: ArrayLike, pga_g: float) -> Array:
    """Scale one component linearly so that ``max |a| = pga_g * G`` (SPEC section 4).

    Parameters
    ----------
    a
        Ground acceleration [m/s^2].
    pga_g
        Target PGA [g], > 0.

    Returns
    -------
    numpy.ndarray
        ``a * pga_g * G / max|a|`` [m/s^2] (a new array).
    """
    arr = as_finite_signal("acceleration", a)
    target = positive_float("pga_g", pga_g)
    return arr * (target * G / _peak("acceleration", arr))


def pga_scale_factor(components: Sequence[ArrayLike] | NDArray[np.floating], pga_g: float) -> float:
    """One linear factor for a set of components so the largest peak equals the target PGA.

    For a bi-directional record the two horizontal components are scaled by the SAME factor
    ``pga_g * G / max_i max_t |a_i(t)|``: the component with the larger peak reaches exactly
    ``pga_g`` and the ratio between the components (and so the record's directional character) is
    preserved. The peak is taken per component, not of the vector resultant ``sqrt(ax^2 + ay^2)``.

    Parameters
    ----------
    components
        One or more ground accelerations [m/s^2] (lengths may differ); a single 1-D array counts as
        one component.
    pga_g
        Target PGA of the stronger component [g], > 0.

    Returns
    -------
    float
        The factor to multiply every component by.
    """
    target = positive_float("pga_g", pga_g)
    # a single 1-D array is one component, not a sequence of scalars
    one = isinstance(components, np.ndarray) and components.ndim == 1
    items: list[ArrayLike] = [np.asarray(components)] if one else list(components)
    if len(items) == 0:
        raise ExcitationError("components is empty")
    peaks = [float(np.max(np.abs(as_finite_signal(f"component {i}", c)))) for i, c in enumerate(items)]
    peak = max(peaks)
    if peak == 0.0:
        raise ExcitationError("all components are identically zero; cannot scale them to a PGA")
    return target * G / peak


def pad_or_trim(a: ArrayLike, n: int) -> Array:
    """Return ``a`` cut to ``n`` samples, or extended with zeros at the end to ``n`` samples."""
    arr = np.asarray(a, dtype=float)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ExcitationError(f"n must be a positive integer, got {n!r}")
    if arr.size >= n:
        return arr[:n].copy()
    return np.concatenate([arr, np.zeros(int(n) - arr.size)])


def resample(a: ArrayLike, dt_in: float, dt_out: float = LOOP_DT, *, max_denominator: int = 1000) -> Array:
    """Resample a signal from ``dt_in`` to ``dt_out`` with a polyphase anti-aliasing filter.

    The rate ratio ``dt_in / dt_out`` is approximated by a fraction ``up / down``
    (``fractions.Fraction.limit_denominator(max_denominator)``) and passed to
    ``scipy.signal.resample_poly`` (Kaiser-windowed FIR, end effects reduced with
    ``padtype='line'``). Upsampling a record therefore adds no content above the record's own
    Nyquist frequency; downsampling removes what the new rate cannot represent.

    Length convention: the output has ``n_out = round(n_in * dt_in / dt_out)`` samples, the same
    record length ``n * dt``; sample ``k`` is at time ``k * dt_out``. The polyphase output (which may
    be one sample longer) is trimmed, or padded with zeros, to that length.

    Parameters
    ----------
    a
        Signal sampled at ``dt_in``.
    dt_in, dt_out
        Input and output sample times [s]; ``dt_out`` defaults to the loop's 0.5 ms.
    max_denominator
        Largest ``up`` or ``down`` factor considered for the rational ratio.

    Raises
    ------
    ExcitationError
        On a non-finite signal, non-positive sample times, or a ratio that no fraction with
        denominator <= ``max_denominator`` matches to 1e-6.
    """
    arr = as_finite_signal("signal", a)
    t_in = positive_float("dt_in", dt_in)
    t_out = positive_float("dt_out", dt_out)
    ratio = t_in / t_out
    frac = Fraction(ratio).limit_denominator(max_denominator)
    if frac == 0 or abs(float(frac) - ratio) > 1e-6 * ratio:
        raise ExcitationError(
            f"dt_in / dt_out = {ratio} has no rational approximation with denominator <= {max_denominator}"
        )
    n_out = max(1, round(arr.size * ratio))
    up, down = frac.numerator, frac.denominator
    if up == down:
        return pad_or_trim(arr, n_out)
    out = np.asarray(signal.resample_poly(arr, up, down, padtype="line"), dtype=float)
    return pad_or_trim(out, n_out)
