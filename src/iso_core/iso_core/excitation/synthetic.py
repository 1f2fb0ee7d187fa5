"""Synthetic ground motion from the Kanai-Tajimi model (SPEC section 4, Eq. 6.15).

Eq. 6.15, the Kanai-Tajimi filter applied to white noise::

    F(s) = (2 zeta_g w_g s + w_g^2) / (s^2 + 2 zeta_g w_g s + w_g^2)

A least-squares fit of the PSDs of the study's five records gave ``w_g = 10 rad/s``,
``zeta_g = 0.3`` (the defaults here). The stationary filtered noise is multiplied by a
trapezoid-exponential time envelope (:class:`Envelope`) to give a record-like build-up, strong phase
and decay, and optionally scaled to a target PGA. These motions stand in for records that are not
available on a machine (see :mod:`iso_core.excitation.records`) and are always marked as synthetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from ..units import G
from ._validate import check_seed, n_samples, non_negative_float, positive_float
from .errors import ExcitationError

__all__ = [
    "DEFAULT_ENVELOPE",
    "KANAI_TAJIMI_W_G",
    "KANAI_TAJIMI_ZETA_G",
    "Envelope",
    "kanai_tajimi_filter",
    "kanai_tajimi_motion",
    "kanai_tajimi_psd",
]

Array = NDArray[np.float64]

KANAI_TAJIMI_W_G: float = 10.0
"""Ground frequency w_g [rad/s] fitted to the study's records (SPEC section 4)."""
KANAI_TAJIMI_ZETA_G: float = 0.3
"""Ground damping ratio zeta_g fitted to the study's records (SPEC section 4)."""


@dataclass(frozen=True)
class Envelope:
    """Trapezoid-exponential time envelope of a synthetic motion (Amin-Ang / Jennings type).

    ``e(t) = (t / t_rise)^2`` for ``t < t_rise``; ``1`` up to ``t_rise + t_strong``; then
    ``exp(-decay (t - t_rise - t_strong))``.

    Parameters
    ----------
    t_rise_s
        Build-up time [s], >= 0 (0: the motion starts at full intensity).
    t_strong_s
        Duration of the strong (stationary) phase [s], >= 0.
    decay_per_s
        Exponential decay rate of the coda [1/s], > 0.

    Notes
    -----
    The defaults (2 s rise, 10 s strong phase, 0.25 1/s decay) are an assumption giving a record of
    moderate magnitude; over a 30 s motion the coda has decayed to about 1% at the end.
    """

    t_rise_s: float = 2.0
    t_strong_s: float = 10.0
    decay_per_s: float = 0.25

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_rise_s", non_negative_float("t_rise_s", self.t_rise_s))
        object.__setattr__(self, "t_strong_s", non_negative_float("t_strong_s", self.t_strong_s))
        object.__setattr__(self, "decay_per_s", positive_float("decay_per_s", self.decay_per_s))

    def __call__(self, t: ArrayLike) -> Array:
        """Envelope values at times ``t`` [s] (``t >= 0``)."""
        times = np.asarray(t, dtype=float)
        t1 = self.t_rise_s
        t2 = self.t_rise_s + self.t_strong_s
        out = np.ones_like(times)
        if t1 > 0.0:
            rising = times < t1
            out[rising] = (times[rising] / t1) ** 2
        coda = times > t2
        out[coda] = np.exp(-self.decay_per_s * (times[coda] - t2))
        return out


DEFAULT_ENVELOPE: Envelope = Envelope()
"""Default envelope of :func:`kanai_tajimi_motion` (2 s rise, 10 s strong phase, 0.25 1/s decay)."""


def _as_envelope(envelope: object) -> Envelope | None:
    if envelope is None or isinstance(envelope, Envelope):
        return envelope
    try:
        t_rise, t_strong, decay = cast("tuple[float, float, float]", envelope)
    except (TypeError, ValueError):
        raise ExcitationError(
            f"envelope must be an Envelope, a (t_rise_s, t_strong_s, decay_per_s) triple or None, got {envelope!r}"
        ) from None
    return Envelope(t_rise, t_strong, decay)


def _check_kt(w_g: object, zeta_g: object) -> tuple[float, float]:
    return positive_float("w_g", w_g), positive_float("zeta_g", zeta_g)


def kanai_tajimi_filter(w_g: float = KANAI_TAJIMI_W_G, zeta_g: float = KANAI_TAJIMI_ZETA_G) -> tuple[Array, Array]:
    """Numerator and denominator of the Kanai-Tajimi filter F(s) (Eq. 6.15).

    Returns
    -------
    num, den
        Polynomial coefficients in descending powers of ``s``:
        ``num = [2 zeta_g w_g, w_g^2]``, ``den = [1, 2 zeta_g w_g, w_g^2]``.
    """
    w, z = _check_kt(w_g, zeta_g)
    # F(s) = (2 zeta_g w_g s + w_g^2) / (s^2 + 2 zeta_g w_g s + w_g^2)
    return np.array([2.0 * z * w, w**2]), np.array([1.0, 2.0 * z * w, w**2])


def kanai_tajimi_psd(
    f_hz: ArrayLike,
    w_g: float = KANAI_TAJIMI_W_G,
    zeta_g: float = KANAI_TAJIMI_ZETA_G,
    S0: float = 1.0,
) -> Array:
    """Kanai-Tajimi power spectral density ``S0 |F(j 2 pi f)|^2`` (Eq. 6.15).

    ``|F(jw)|^2 = (w_g^4 + 4 zeta_g^2 w_g^2 w^2) / ((w_g^2 - w^2)^2 + 4 zeta_g^2 w_g^2 w^2)``.

    Parameters
    ----------
    f_hz
        Frequencies [Hz], >= 0.
    w_g, zeta_g
        Ground frequency [rad/s] and damping ratio.
    S0
        One-sided PSD of the driving white noise [(m/s^2)^2/Hz]; the result is then the one-sided PSD
        of the ground acceleration in the same unit, comparable with ``scipy.signal.welch`` (default
        ``scaling='density'``). Fitting code may pass ``S0 = 1`` and scale afterwards.

    Returns
    -------
    numpy.ndarray
        The PSD at ``f_hz``.
    """
    w, z = _check_kt(w_g, zeta_g)
    s0 = positive_float("S0", S0)
    f = np.asarray(f_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0.0):
        raise ExcitationError("f_hz must contain finite frequencies >= 0")
    omega2 = (2.0 * np.pi * f) ** 2
    damping = 4.0 * z**2 * w**2 * omega2
    return s0 * (w**4 + damping) / ((w**2 - omega2) ** 2 + damping)


def kanai_tajimi_motion(
    duration_s: float,
    dt: float,
    *,
    w_g: float = KANAI_TAJIMI_W_G,
    zeta_g: float = KANAI_TAJIMI_ZETA_G,
    pga_g: float | None = None,
    envelope: Envelope | tuple[float, float, float] | None = DEFAULT_ENVELOPE,
    S0: float = 0.1,
    highpass_hz: float | None = None,
    lowpass_hz: float | None = None,
    seed: int,
) -> Array:
    """Synthetic ground acceleration [m/s^2]: Kanai-Tajimi-filtered white noise times an envelope.

    White noise of one-sided PSD ``S0`` (variance ``S0 / (2 dt)`` per sample) is passed through
    F(s) of Eq. 6.15, discretised with the bilinear (Tustin) transform
    (``scipy.signal.cont2discrete``), multiplied by ``envelope(t)`` and, if ``pga_g`` is given,
    scaled so that ``max |a| = pga_g * G``.

    Parameters
    ----------
    duration_s, dt
        Length [s] and sample time [s]; ``round(duration_s / dt)`` samples.
    w_g, zeta_g
        Kanai-Tajimi ground frequency [rad/s] and damping ratio (SPEC section 4: 10 rad/s, 0.3).
    pga_g
        Target peak ground acceleration [g]; ``None`` keeps the amplitude given by ``S0``.
    envelope
        :class:`Envelope`, a ``(t_rise_s, t_strong_s, decay_per_s)`` triple, or ``None`` for a
        stationary motion (what PSD fitting and tests want).
    S0
        One-sided white-noise PSD [(m/s^2)^2/Hz] used when ``pga_g`` is ``None``. The default 0.1 is
        an assumption: a strong-phase RMS of about 0.08 g, peaks of roughly 0.2-0.3 g.
    highpass_hz
        Optional zero-phase 4th-order Butterworth high-pass [Hz], the baseline correction every
        processed record has (the Kanai-Tajimi filter alone passes DC, so the motion's displacement
        grows without bound); applied after the envelope. None: no correction.
    lowpass_hz
        Optional zero-phase 4th-order Butterworth low-pass [Hz], the anti-alias / noise filter of
        processed records (PEER low-pass corners are typically 20-30 Hz). None: no filter.
    seed
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    numpy.ndarray
        Ground acceleration [m/s^2].
    """
    n, _, step = n_samples(duration_s, dt)
    w, z = _check_kt(w_g, zeta_g)
    s0 = positive_float("S0", S0)
    target = None if pga_g is None else positive_float("pga_g", pga_g)
    env = _as_envelope(envelope)
    if 0.5 / step <= w / (2.0 * np.pi):
        raise ExcitationError(f"dt = {step} s is too coarse for w_g = {w} rad/s (Nyquist below w_g)")
    rng = np.random.default_rng(check_seed(seed))
    # discrete white noise with one-sided PSD S0: variance S0 / (2 dt)
    noise = rng.standard_normal(n) * np.sqrt(s0 / (2.0 * step))
    num, den = kanai_tajimi_filter(w, z)
    num_d, den_d, _ = signal.cont2discrete((num, den), step, method="bilinear")
    a = np.asarray(signal.lfilter(np.ravel(num_d), den_d, noise), dtype=float)
    if env is not None:
        a = a * env(np.arange(n) * step)
    if highpass_hz is not None:
        fc = positive_float("highpass_hz", highpass_hz)
        if fc >= 0.5 / step:
            raise ExcitationError(f"highpass_hz = {fc} Hz is above the Nyquist frequency")
        sos = signal.butter(4, fc, btype="highpass", fs=1.0 / step, output="sos")
        a = np.asarray(signal.sosfiltfilt(sos, a), dtype=float)
    if lowpass_hz is not None:
        fl = positive_float("lowpass_hz", lowpass_hz)
        if fl >= 0.5 / step:
            raise ExcitationError(f"lowpass_hz = {fl} Hz is above the Nyquist frequency")
        sos = signal.butter(4, fl, btype="lowpass", fs=1.0 / step, output="sos")
        a = np.asarray(signal.sosfiltfilt(sos, a), dtype=float)
    if target is not None:
        peak = float(np.max(np.abs(a)))
        if peak == 0.0:
            raise ExcitationError("the synthetic motion is identically zero; cannot scale it to a PGA")
        a = a * (target * G / peak)
    return a
