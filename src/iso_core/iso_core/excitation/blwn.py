"""Band-limited white noise (BLWN) and the shake table's "modified BLWN" drive (SPEC section 4).

SPEC section 4: BLWN with a 0-50 Hz band excites the system for transfer function estimates
(actuator BLWN goes straight to the actuator command). The shake table takes displacement commands,
so the study drove it with *modified BLWN*: BLWN low-pass filtered by a Butterworth filter with a
5 Hz cutoff, which follows the table's drive-to-acceleration trend. Three-minute runs are used for
frequency-domain evaluation.

All generators are reproducible: the same ``seed`` gives the same samples
(``numpy.random.default_rng(seed)``), different seeds give independent realisations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from ._validate import check_band, check_seed, n_samples, non_negative_float, positive_float
from .errors import ExcitationError

__all__ = ["blwn", "modified_blwn", "ramp_window"]

Array = NDArray[np.float64]


def ramp_window(n: int, dt: float, ramp_s: float) -> Array:
    """Cosine taper that rises from 0 to 1 over ``ramp_s`` at the start and falls back at the end.

    Parameters
    ----------
    n
        Number of samples of the window.
    dt
        Sample time [s].
    ramp_s
        Length of each ramp [s]; ``m = round(ramp_s / dt)`` samples. ``0`` gives all ones.

    Returns
    -------
    numpy.ndarray
        ``w[k] = (1 - cos(pi k / m)) / 2`` for ``k < m``, ``1`` in the middle and the mirror image at
        the end, so ``w[0] = w[-1] = 0`` whenever ``m > 0``: a drive multiplied by it starts and ends
        at zero.

    Raises
    ------
    ExcitationError
        If ``n < 1``, ``dt <= 0``, ``ramp_s < 0`` or the two ramps do not fit in ``n`` samples.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ExcitationError(f"n must be a positive integer, got {n!r}")
    step = positive_float("dt", dt)
    ramp = non_negative_float("ramp_s", ramp_s)
    m = round(ramp / step)
    window = np.ones(int(n))
    if m == 0:
        return window
    if 2 * m > n:
        raise ExcitationError(f"ramp_s = {ramp} s on both ends does not fit in {n} samples of dt = {step} s")
    # w[k] = (1 - cos(pi k / m)) / 2, k = 0 .. m-1
    rise = 0.5 * (1.0 - np.cos(np.pi * np.arange(m) / m))
    window[:m] = rise
    window[-m:] = rise[::-1]
    return window


def _rescale(x: Array, rms: float) -> Array:
    current = float(np.sqrt(np.mean(x**2)))
    if current == 0.0:
        raise ExcitationError("the generated signal is identically zero (band or duration too small)")
    return x * (rms / current)


def blwn(
    duration_s: float,
    dt: float,
    *,
    band_hz: tuple[float, float] = (0.0, 50.0),
    rms: float = 1.0,
    seed: int,
    taper_s: float = 0.0,
) -> Array:
    """Band-limited white noise: flat spectrum inside ``band_hz``, nothing outside (SPEC section 4).

    Seeded Gaussian white noise is transformed with a real FFT; every bin outside
    ``band_lo <= f <= band_hi`` and the DC bin are set to zero, the result is transformed back and
    rescaled so that its RMS equals ``rms`` exactly.

    Parameters
    ----------
    duration_s
        Length of the signal [s]; the signal has ``n = round(duration_s / dt)`` samples.
    dt
        Sample time [s] (the loop runs at 0.5 ms).
    band_hz
        Pass band ``(f_lo, f_hi)`` [Hz], ``0 <= f_lo < f_hi <= 1 / (2 dt)``. The mean (0 Hz bin) is
        always removed, so a lower edge of 0 means "from the lowest nonzero frequency bin".
    rms
        RMS of the returned signal, in the caller's unit (m for a displacement drive, m/s^2 for an
        acceleration, V or m for an actuator command), measured over the whole signal including
        the tapers.
    seed
        Seed of ``numpy.random.default_rng``.
    taper_s
        Length [s] of the cosine ramps (:func:`ramp_window`) applied at both ends before the RMS is
        set, so the signal starts and ends at zero. ``0`` (default) applies none.

    Returns
    -------
    numpy.ndarray
        ``n`` samples.

    Raises
    ------
    ExcitationError
        On a non-positive or non-finite duration, ``dt`` or ``rms``, a band outside
        ``[0, Nyquist]``, a band with no frequency bin, or a negative or non-integer seed.
    """
    n, _, step = n_samples(duration_s, dt)
    lo, hi = check_band(band_hz, step)
    target = positive_float("rms", rms)
    rng = np.random.default_rng(check_seed(seed))
    spectrum = np.fft.rfft(rng.standard_normal(n))
    freqs = np.fft.rfftfreq(n, d=step)
    # keep lo <= f <= hi, never the mean
    keep = (freqs >= lo) & (freqs <= hi) & (freqs > 0.0)
    if not np.any(keep):
        raise ExcitationError(f"band_hz = ({lo}, {hi}) Hz contains no frequency bin of a {n * step} s signal")
    spectrum[~keep] = 0.0
    x = np.fft.irfft(spectrum, n=n)
    if taper_s:
        x = x * ramp_window(n, step, taper_s)
    return _rescale(x, target)


def modified_blwn(
    duration_s: float,
    dt: float,
    *,
    cutoff_hz: float = 5.0,
    order: int = 2,
    band_hz: tuple[float, float] = (0.0, 50.0),
    rms: float = 1.0,
    seed: int,
    taper_s: float = 0.0,
) -> Array:
    """Modified BLWN: BLWN low-pass filtered by a Butterworth filter (SPEC section 4).

    The shake table's displacement drive in the study: BLWN in ``band_hz`` passed through a causal
    Butterworth low-pass of order ``order`` and cutoff ``cutoff_hz`` (``scipy.signal.butter``,
    second-order sections, ``sosfilt``), so the drive's spectrum follows the table's
    drive-to-acceleration trend (flat to the cutoff, then ``-20 order`` dB/decade).

    Parameters
    ----------
    duration_s, dt, band_hz, seed
        As for :func:`blwn` (the same seed gives the same underlying BLWN).
    cutoff_hz
        Butterworth cutoff (-3 dB) frequency [Hz], below the Nyquist frequency.
    order
        Butterworth order (positive integer).
    rms
        RMS of the returned drive after filtering and tapering (m for a table displacement drive).
    taper_s
        Cosine ramps at both ends (see :func:`ramp_window`), applied after the filter, so the drive
        starts and ends at zero displacement.

    Returns
    -------
    numpy.ndarray
        ``round(duration_s / dt)`` samples.

    Raises
    ------
    ExcitationError
        As :func:`blwn`, or on a cutoff outside ``(0, Nyquist)`` or an order that is not a positive
        integer.
    """
    n, duration, step = n_samples(duration_s, dt)
    fc = positive_float("cutoff_hz", cutoff_hz)
    if fc >= 0.5 / step:
        raise ExcitationError(f"cutoff_hz = {fc} Hz must be below the Nyquist frequency {0.5 / step} Hz")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ExcitationError(f"order must be a positive integer, got {order!r}")
    target = positive_float("rms", rms)
    x = blwn(duration, step, band_hz=band_hz, rms=1.0, seed=seed)
    sos = signal.butter(int(order), fc, btype="lowpass", output="sos", fs=1.0 / step)
    y = np.asarray(signal.sosfilt(sos, x), dtype=float)
    if taper_s:
        y = y * ramp_window(n, step, taper_s)
    return _rescale(y, target)
