"""Shake-table transfer function iteration (SPEC section 5, after Spencer and Yang 1998).

Goal: the displacement drive ``d(t)`` (x, y) that makes the table's ACHIEVED acceleration ``a(t)``
match a target ``a*(t)`` with the specimen, in its control configuration, standing on the table.
The procedure of SPEC section 5, as implemented here:

1. :func:`estimate_frf`: H1 estimate of the drive-to-acceleration frequency response ``H(f)``
   (2x2 for two axes, Eq. 5.1 in matrix form ``H = S_ad S_dd^-1``), averaged over Hann-windowed
   segments, with the multiple coherence of each output. The reference signal is the drive's
   second difference (the acceleration an ideal table would give), which keeps both spectra flat
   and the low-frequency bins free of window leakage; ``H`` is converted back to drive [m] ->
   acceleration [m/s^2] exactly (``H = Hn * lambda(f)``, ``lambda = -(2 sin(w dt / 2) / dt)^2``).
2. :func:`regularised_inverse` and :meth:`InverseFilter.initial_drive`: ``D_0 = H^-1 W A*``. The
   naive inverse grows like ``1 / w^2`` at low frequency and would need metres of stroke, so the
   target is first weighted by ``W(f)``: a zero-phase Butterworth high-pass (the low-frequency
   roll-off, chosen per axis as the lowest frequency whose drive fits the stroke, +-4 in x,
   +-2 in y) times a cosine taper to zero at the top of the band (where H was not measured or the
   coherence is low). ``H`` is inverted with Tikhonov regularisation where it is ill-conditioned.
   ``W A*`` is the *compensable* target; what ``W`` removes is the error floor.
3. :meth:`InverseFilter.update_drive`: ``D_(i+1) = D_i + gamma H^-1 W (W A* - A_i)`` (the error
   against the compensable target, so the roll-off is never undone by the iteration), optionally
   with ``H`` re-estimated from the run data (:meth:`FrfEstimate.accumulate`).
4. :func:`iterate`: stop when the normalised RMS error ``||a* - a_i|| / ||a*||`` (against the FULL
   target) is at most ``tol`` or after ``max_iter`` runs. The best drive is kept; a run whose
   error rose is retried from the best drive with half the gain. A drive that did not converge is
   returned marked as such (:class:`NotConvergedWarning`).

Every drive starts at rest: an additive blend (zero acceleration at both ends) removes the initial
displacement and velocity that the zero-phase filtering leaves at ``t = 0``.

Conventions: signals are ``(n, 2)`` arrays (columns x, y) sampled at ``dt``; row ``k`` of a drive
is played at step ``k`` and row ``k`` of the achieved acceleration is the table's output at step
``k`` (row 0: the table at rest), exactly as in the lock-step loop (ARCHITECTURE 3).

Pure numpy/scipy (ARCHITECTURE 2): the runs are done by a caller-supplied function, so the same
iteration drives the in-process engine or the ROS graph.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from ..units import IN, G
from .errors import ExcitationError

__all__ = [
    "AXES",
    "FrfEstimate",
    "InverseFilter",
    "IterationError",
    "IterationResult",
    "IterationSettings",
    "IterationStep",
    "NotConvergedWarning",
    "StrokeLimitError",
    "achieved_pga_g",
    "axis_errors",
    "estimate_frf",
    "iterate",
    "nrms_error",
    "regularised_inverse",
    "second_difference",
    "start_at_rest",
]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
RunFn = Callable[[Array, int], Array]
"""``run(drive, i) -> achieved``: play drive (n, 2) as iteration ``i``, return the achieved acceleration (n, 2)."""
AXES: tuple[str, str] = ("x", "y")


class IterationError(ExcitationError):
    """Invalid input to the transfer function iteration (a ``ValueError``)."""


class StrokeLimitError(IterationError):
    """The target cannot be played within the table stroke (record too strong or too long-period)."""


class NotConvergedWarning(UserWarning):
    """A drive that did not reach the error tolerance is being kept or used."""


# --------------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------------
def _signal(name: str, value: ArrayLike, n: int | None = None) -> Array:
    x = np.asarray(value, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise IterationError(f"{name} must have shape (n, 2) (columns x, y), got {x.shape}")
    if n is not None and x.shape[0] != n:
        raise IterationError(f"{name} has {x.shape[0]} samples, expected {n}")
    if x.shape[0] < 16:
        raise IterationError(f"{name} is too short ({x.shape[0]} samples)")
    if not np.all(np.isfinite(x)):
        raise IterationError(f"{name} contains NaN or infinite values")
    return x


def _dt(dt: object) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not math.isfinite(float(dt)) \
            or float(dt) <= 0:
        raise IterationError(f"dt must be a positive number, got {dt!r}")
    return float(dt)


def _axes(axes: Sequence[int | str] | None) -> tuple[int, ...]:
    if axes is None:
        return (0, 1)
    out = []
    for a in axes:
        if a in AXES:
            out.append(AXES.index(str(a)))
        elif a in (0, 1) and not isinstance(a, bool):
            out.append(int(a))
        else:
            raise IterationError(f"axes must be 'x' and/or 'y', got {a!r}")
    if not out or len(set(out)) != len(out):
        raise IterationError(f"axes must name x and/or y once each, got {tuple(axes)!r}")
    return tuple(sorted(out))


def _lambda(f_hz: Array, dt: float) -> Array:
    """Frequency response of the second difference ``(d[k+1] - 2 d[k] + d[k-1]) / dt^2``: real, ``~ -w^2``."""
    return -((2.0 / dt) * np.sin(np.pi * f_hz * dt)) ** 2


def second_difference(drive: ArrayLike, dt: float) -> Array:
    """Acceleration an ideal table would give for ``drive``: ``(d[k+1] - 2 d[k] + d[k-1]) / dt^2``.

    The first and last rows are zero. Used as the reference signal of :func:`estimate_frf`.
    """
    d = np.asarray(drive, dtype=float)
    out = np.zeros_like(d)
    out[1:-1] = (d[2:] - 2.0 * d[1:-1] + d[:-2]) / dt**2
    return out


def nrms_error(target: ArrayLike, achieved: ArrayLike) -> float:
    """Normalised RMS error ``||a* - a|| / ||a*||`` over all samples and both axes (SPEC 5, step 4)."""
    t = np.asarray(target, dtype=float)
    a = np.asarray(achieved, dtype=float)
    if t.shape != a.shape:
        raise IterationError(f"target and achieved differ in shape: {t.shape} vs {a.shape}")
    norm = float(np.linalg.norm(t))
    if norm == 0.0:
        raise IterationError("the target acceleration is identically zero")
    return float(np.linalg.norm(t - a)) / norm


def axis_errors(target: ArrayLike, achieved: ArrayLike) -> dict[str, float]:
    """Per-axis error ``||e_i|| / ||a*_i||``; for an axis with zero target (cross-talk) ``||e_i|| / ||a*||``."""
    t = np.asarray(target, dtype=float)
    e = t - np.asarray(achieved, dtype=float)
    total = float(np.linalg.norm(t))
    out = {}
    for i, name in enumerate(AXES):
        ref = float(np.linalg.norm(t[:, i]))
        out[name] = float(np.linalg.norm(e[:, i])) / (ref if ref > 0 else total)
    return out


def achieved_pga_g(accel: ArrayLike) -> dict[str, float]:
    """Peak absolute acceleration per axis [g]."""
    a = np.asarray(accel, dtype=float)
    return {name: float(np.max(np.abs(a[:, i]))) / G for i, name in enumerate(AXES)}


def start_at_rest(drive: ArrayLike, dt: float, ramp_s: float) -> Array:
    """Remove the drive's initial displacement and velocity by an additive blend over ``ramp_s``.

    ``d <- d - d(0) c0(t) - v(0) c1(t)`` with ``s = t / ramp_s``, ``c0 = (1 - s)^3 (1 + 3 s + 6 s^2)``
    and ``c1 = t (1 - s)^3 (1 + 3 s)`` (zero for ``s >= 1``): both blends have zero acceleration at
    ``t = 0`` and join smoothly at ``ramp_s``, so the table starts from rest without a jump and the
    high-frequency content of the first seconds is untouched (a multiplicative taper would cut it).
    """
    d = np.array(drive, dtype=float)
    n = d.shape[0]
    if ramp_s <= 0 or n < 2:
        return d
    t = np.arange(n) * dt
    s = np.minimum(t / ramp_s, 1.0)
    c0 = (1.0 - s) ** 3 * (1.0 + 3.0 * s + 6.0 * s**2)
    c1 = t * (1.0 - s) ** 3 * (1.0 + 3.0 * s)
    d0 = d[0].copy()
    v0 = (d[1] - d[0]) / dt
    d -= np.outer(c0, d0) + np.outer(c1, v0)
    d[0] = 0.0
    return d


# --------------------------------------------------------------------------------------------------
# 1. frequency response estimate
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FrfEstimate:
    """Averaged spectra of a drive run and the H1 estimate of the drive-to-acceleration FRF (SPEC 5.1).

    The spectra use the drive's second difference ``r`` (:func:`second_difference`) as reference:
    ``S_rr`` (m, k, k), ``S_ar`` (m, 2, k), ``S_aa`` (m, 2), summed over segments (``n_averages``),
    ``k`` = number of driven axes (``inputs``). Keeping the sums lets later runs be added
    (:meth:`accumulate`, the optional re-estimation of SPEC 5 step 3).

    Attributes
    ----------
    f_hz
        Frequencies of the estimate [Hz].
    dt
        Sample period [s].
    inputs
        Indices of the driven axes (0 = x, 1 = y) = columns of :attr:`H`.
    segment_s
        Segment length of the averaging [s].
    """

    f_hz: Array
    dt: float
    inputs: tuple[int, ...]
    segment_s: float
    S_rr: CArray
    S_ar: CArray
    S_aa: Array
    n_averages: int

    @property
    def Hn(self) -> CArray:
        """Normalised FRF ``S_ar S_rr^-1`` (acceleration per ideal drive acceleration; ~ I at low f)."""
        return np.asarray(self.S_ar @ np.linalg.pinv(self.S_rr), dtype=complex)

    @property
    def H(self) -> CArray:
        """Drive [m] -> achieved acceleration [m/s^2], shape (m, 2, k): ``H[:, i, j] = a_i / d_inputs[j]``."""
        return self.Hn * _lambda(self.f_hz, self.dt)[:, None, None]

    @property
    def coherence(self) -> Array:
        """Multiple coherence of each output with all driven inputs, shape (m, 2), in [0, 1]."""
        Hn = self.Hn
        num = np.real(np.einsum("fij,fjk,fik->fi", Hn, self.S_rr, Hn.conj()))
        with np.errstate(divide="ignore", invalid="ignore"):
            coh = np.where(self.S_aa > 0, num / self.S_aa, 0.0)
        return np.clip(coh, 0.0, 1.0)

    @classmethod
    def from_response(cls, f_hz: ArrayLike, H: ArrayLike, dt: float, *, inputs: Sequence[int | str] = (0, 1),
                      segment_s: float = 8.0) -> FrfEstimate:
        """An exact 'estimate' from a known response ``H`` (m, 2, k), e.g. the table model
        (:func:`iso_core.model.table.frequency_response`): coherence 1 everywhere."""
        f = np.asarray(f_hz, dtype=float)
        used = _axes(inputs)
        Hm = np.asarray(H, dtype=complex)
        if Hm.shape != (f.size, 2, len(used)):
            raise IterationError(f"H must have shape ({f.size}, 2, {len(used)}), got {Hm.shape}")
        step = _dt(dt)
        lam = _lambda(f, step)
        with np.errstate(divide="ignore", invalid="ignore"):
            Hn = np.where(lam[:, None, None] != 0, Hm / np.where(lam != 0, lam, 1.0)[:, None, None], 0.0)
        Hn[lam == 0] = Hn[np.argmax(lam != 0)] if np.any(lam != 0) else 0.0
        eye = np.broadcast_to(np.eye(len(used), dtype=complex), (f.size, len(used), len(used))).copy()
        S_aa = np.sum(np.abs(Hn) ** 2, axis=2)
        return cls(f_hz=f, dt=step, inputs=used, segment_s=float(segment_s), S_rr=eye, S_ar=Hn.astype(complex),
                   S_aa=S_aa, n_averages=1)

    def accumulate(self, drive: ArrayLike, accel: ArrayLike, *, weight: float = 1.0) -> FrfEstimate:
        """Add the spectra of another run (same ``dt``, segments, inputs) and return the new estimate."""
        other = estimate_frf(drive, accel, self.dt, segment_s=self.segment_s, inputs=self.inputs)
        if other.f_hz.shape != self.f_hz.shape:
            raise IterationError("cannot combine FRF estimates with different frequency grids")
        w = float(weight)
        return replace(self, S_rr=self.S_rr + w * other.S_rr, S_ar=self.S_ar + w * other.S_ar,
                       S_aa=self.S_aa + w * other.S_aa, n_averages=self.n_averages + other.n_averages)

    def spectra(self) -> dict[str, Any]:
        """Every field as arrays for ``numpy.savez`` (the inverse of :meth:`from_spectra`, exact)."""
        return {"f_hz": self.f_hz, "dt": np.array(self.dt), "inputs": np.array(self.inputs, dtype=np.int64),
                "segment_s": np.array(self.segment_s), "S_rr": self.S_rr, "S_ar": self.S_ar, "S_aa": self.S_aa,
                "n_averages": np.array(self.n_averages, dtype=np.int64)}

    @classmethod
    def from_spectra(cls, arrays: Mapping[str, Any]) -> FrfEstimate:
        """Rebuild an estimate saved with :meth:`spectra`; missing or inconsistent arrays are an
        :class:`IterationError` naming the problem."""
        missing = sorted({"f_hz", "dt", "inputs", "segment_s", "S_rr", "S_ar", "S_aa", "n_averages"} - set(arrays))
        if missing:
            raise IterationError(f"FRF spectra lack {', '.join(missing)}")
        f = np.asarray(arrays["f_hz"], dtype=float)
        inputs = _axes([int(i) for i in np.asarray(arrays["inputs"]).ravel()])
        m, k = f.size, len(inputs)
        S_rr, S_ar = np.asarray(arrays["S_rr"], dtype=complex), np.asarray(arrays["S_ar"], dtype=complex)
        S_aa = np.asarray(arrays["S_aa"], dtype=float)
        if S_rr.shape != (m, k, k) or S_ar.shape != (m, 2, k) or S_aa.shape != (m, 2):
            raise IterationError(f"FRF spectra have inconsistent shapes: f {f.shape}, S_rr {S_rr.shape}, "
                                 f"S_ar {S_ar.shape}, S_aa {S_aa.shape} for inputs {inputs}")
        if not (np.all(np.isfinite(S_rr)) and np.all(np.isfinite(S_ar)) and np.all(np.isfinite(S_aa))):
            raise IterationError("FRF spectra contain NaN or infinite values")
        return cls(f_hz=f, dt=_dt(float(arrays["dt"])), inputs=inputs, segment_s=float(arrays["segment_s"]),
                   S_rr=S_rr, S_ar=S_ar, S_aa=S_aa, n_averages=int(arrays["n_averages"]))

    def as_arrays(self) -> dict[str, Any]:
        """Arrays for ``numpy.savez``: frequencies, H (complex), coherence."""
        return {"f_hz": self.f_hz, "H": self.H, "coherence": self.coherence, "inputs": np.array(self.inputs),
                "dt": np.array(self.dt), "n_averages": np.array(self.n_averages)}


def estimate_frf(drive: ArrayLike, accel: ArrayLike, dt: float, *, segment_s: float = 8.0,
                 overlap: float = 0.5, inputs: Sequence[int | str] | None = None) -> FrfEstimate:
    """H1 estimate of the 2x2 drive-to-achieved-acceleration FRF from a broadband drive run (SPEC 5, step 1).

    ``H = S_ar S_rr^-1 * lambda(f)`` with the drive's second difference ``r`` as reference, Welch
    averaging over Hann-windowed segments (``scipy.signal.csd``, Eq. 5.1 in matrix form).

    Parameters
    ----------
    drive, accel
        Displacement drive [m] and achieved table acceleration [m/s^2], shape (n, 2), rows aligned
        (row k of both = step k). Use a run with the specimen mounted in the configuration to be
        iterated (e.g. the modified BLWN drive of SPEC 4, independent on each driven axis).
    dt
        Sample period [s].
    segment_s
        Segment length [s] (frequency resolution ``1 / segment_s``).
    overlap
        Segment overlap fraction in [0, 1).
    inputs
        Driven axes (``'x'``, ``'y'``); None: every axis whose drive is not identically zero.

    Raises
    ------
    IterationError
        Bad shapes, NaN, too short a run, no driven axis.
    """
    step = _dt(dt)
    d = _signal("drive", drive)
    a = _signal("achieved acceleration", accel, d.shape[0])
    if inputs is None:
        used = tuple(i for i in (0, 1) if np.any(d[:, i] != 0.0))
        if not used:
            raise IterationError("the drive is identically zero: no axis was excited")
    else:
        used = _axes(inputs)
    if not (0.0 <= overlap < 1.0):
        raise IterationError(f"overlap must be in [0, 1), got {overlap!r}")
    nper = int(round(segment_s / step))
    if nper < 16 or nper > d.shape[0]:
        raise IterationError(f"segment of {segment_s} s does not fit a run of {d.shape[0] * step:.3g} s")
    r = second_difference(d, step)
    kw: dict[str, Any] = dict(fs=1.0 / step, window="hann", nperseg=nper, noverlap=int(overlap * nper),
                              detrend="constant")
    f, _ = scipy.signal.welch(a[:, 0], **kw)
    m, k = f.size, len(used)
    S_rr = np.zeros((m, k, k), dtype=complex)
    S_ar = np.zeros((m, 2, k), dtype=complex)
    S_aa = np.zeros((m, 2))
    n_avg = 1 + (d.shape[0] - nper) // (nper - int(overlap * nper))
    # scipy's csd(x, y) = E[conj(X) Y], so csd(r_j, a_i) = S_(a_i r_j)
    for jj, j in enumerate(used):
        for ii, i in enumerate(used):
            S_rr[:, ii, jj] = scipy.signal.csd(r[:, j], r[:, i], **kw)[1]
        for i in (0, 1):
            S_ar[:, i, jj] = scipy.signal.csd(r[:, j], a[:, i], **kw)[1]
    for i in (0, 1):
        S_aa[:, i] = scipy.signal.welch(a[:, i], **kw)[1]
    return FrfEstimate(f_hz=f, dt=step, inputs=used, segment_s=float(segment_s), S_rr=S_rr * n_avg,
                       S_ar=S_ar * n_avg, S_aa=S_aa * n_avg, n_averages=n_avg)


# --------------------------------------------------------------------------------------------------
# 2. settings and the regularised inverse
# --------------------------------------------------------------------------------------------------
def _check_range(name: str, value: object, lo: float, hi: float, *, lo_open: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not math.isfinite(float(value)):
        raise IterationError(f"{name} must be a finite number, got {value!r}")
    v = float(value)
    if (v <= lo if lo_open else v < lo) or v > hi:
        raise IterationError(f"{name} must be in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {value!r}")
    return v


@dataclass(frozen=True)
class IterationSettings:
    """Parameters of the transfer function iteration (SPEC section 5). Defaults are assumptions.

    Parameters
    ----------
    tol
        Stop when the normalised RMS error ``||a* - a|| / ||a*||`` is at most this (default 5 %).
    max_iter
        Maximum number of iteration runs (each run = one iteration; the FRF run is not counted).
    gamma
        Update gain, ``0 < gamma <= 1`` (SPEC 5 step 3).
    reestimate
        Add each run's spectra to the FRF estimate and re-invert (optional re-estimation of H).
    band_hz
        Upper band limit [Hz]: the inverse is tapered to zero from ``0.8 band_hz`` to ``band_hz``
        (the modified BLWN drive excites 0-50 Hz). Lowered automatically to where the coherence
        stays above ``coherence_min``.
    rolloff_hz
        Low-frequency roll-off (zero-phase Butterworth high-pass corner) per axis (x, y) [Hz]; None
        (default): chosen per axis on a geometric grid from ``rolloff_min_hz`` to ``rolloff_max_hz``
        (see ``floor_budget``) so that the initial drive fits within ``stroke_margin`` of the stroke.
    rolloff_order
        Order of the roll-off (the drive then falls like ``f^(order - 2)`` below the corner).
    rolloff_min_hz, rolloff_max_hz
        Search range of the automatic roll-off [Hz].
    stroke_margin
        Fraction of the stroke the initial drive may use (room for the iteration's corrections).
    floor_budget
        The automatic roll-off is the highest corner whose error floor stays within this fraction
        of ``tol`` (split over the iterated axes), but never below the lowest corner that fits the
        stroke: a higher corner means a smaller, safer drive that starts closer to rest.
    max_floor_fraction
        The error floor left by the roll-off and the band limit must not exceed this fraction of
        ``tol`` (otherwise the target cannot be reached within the stroke: :class:`StrokeLimitError`).
    coherence_min
        FRF bins with a lower multiple coherence are not trusted (interpolated over / band cut).
    regularisation
        Tikhonov parameter relative to the largest singular value of the normalised FRF.
    start_ramp_s
        Length of the start-at-rest blend (:func:`start_at_rest`) [s]. Long enough that the blend's
        acceleration (about ``6 d(0) / ramp^2``) stays small next to the target.
    pad_s
        Zero padding of the FFT against circular wrap-around [s].
    """

    tol: float = 0.05
    max_iter: int = 8
    gamma: float = 1.0
    reestimate: bool = False
    band_hz: float = 50.0
    rolloff_hz: tuple[float, float] | None = None
    rolloff_order: int = 4
    rolloff_min_hz: float = 0.05
    rolloff_max_hz: float = 1.0
    stroke_margin: float = 0.9
    floor_budget: float = 0.2
    max_floor_fraction: float = 0.5
    coherence_min: float = 0.8
    regularisation: float = 1e-3
    start_ramp_s: float = 4.0
    pad_s: float = 8.0

    def __post_init__(self) -> None:
        _check_range("tol", self.tol, 0.0, 1.0)
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or not 1 <= self.max_iter <= 100:
            raise IterationError(f"max_iter must be an integer in [1, 100], got {self.max_iter!r}")
        _check_range("gamma", self.gamma, 0.0, 1.0)
        _check_range("band_hz", self.band_hz, 0.0, 1e6)
        if self.rolloff_hz is not None:
            if len(self.rolloff_hz) != 2:
                raise IterationError(f"rolloff_hz must be (x, y), got {self.rolloff_hz!r}")
            object.__setattr__(self, "rolloff_hz", tuple(_check_range("rolloff_hz", v, 0.0, 100.0)
                                                         for v in self.rolloff_hz))
        if isinstance(self.rolloff_order, bool) or self.rolloff_order not in range(2, 13):
            raise IterationError(f"rolloff_order must be an integer in [2, 12], got {self.rolloff_order!r}")
        _check_range("rolloff_min_hz", self.rolloff_min_hz, 0.0, 100.0)
        _check_range("rolloff_max_hz", self.rolloff_max_hz, self.rolloff_min_hz, 100.0, lo_open=False)
        _check_range("stroke_margin", self.stroke_margin, 0.0, 1.0)
        _check_range("floor_budget", self.floor_budget, 0.0, 1.0)
        _check_range("max_floor_fraction", self.max_floor_fraction, 0.0, 1.0)
        _check_range("coherence_min", self.coherence_min, 0.0, 1.0, lo_open=False)
        _check_range("regularisation", self.regularisation, 0.0, 1.0, lo_open=False)
        _check_range("start_ramp_s", self.start_ramp_s, 0.0, 100.0, lo_open=False)
        _check_range("pad_s", self.pad_s, 0.0, 1000.0, lo_open=False)

    def as_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _rolloff(f: Array, fc: float, order: int) -> Array:
    # zero-phase Butterworth high-pass magnitude (f/fc)^N / sqrt(1 + (f/fc)^2N)
    r = f / fc
    return r**order / np.sqrt(1.0 + r ** (2 * order))


def _band_taper(f: Array, f_hi: float) -> Array:
    lo = 0.8 * f_hi
    # cosine from 1 at 0.8 f_hi to 0 at f_hi
    return np.where(f <= lo, 1.0, np.where(f >= f_hi, 0.0, 0.5 * (1.0 + np.cos(np.pi * (f - lo) / (f_hi - lo)))))


@dataclass(frozen=True, eq=False)
class InverseFilter:
    """The regularised inverse ``H^-1 W`` on the FFT grid of one target (SPEC 5, step 2).

    Attributes
    ----------
    n, n_fft, dt
        Signal length, FFT length (zero padded), sample period.
    f_hz
        FFT frequencies [Hz] (``numpy.fft.rfftfreq(n_fft, dt)``).
    axes
        Iterated axes (0 = x, 1 = y); the drive of the other axis stays zero.
    W
        Target weight per axis (roll-off times band taper), shape (F, 2).
    Hinv
        Regularised inverse of the FRF of the iterated axes, drive [m] per acceleration [m/s^2],
        shape (F, 2, 2) (rows/columns of non-iterated axes zero).
    rolloff_hz, band_hz
        Roll-off corner per axis (x, y) [Hz] (NaN for a non-iterated axis) and upper band limit.
    start_ramp_s
        Start-at-rest blend length [s].
    """

    n: int
    n_fft: int
    dt: float
    f_hz: Array
    axes: tuple[int, ...]
    W: Array
    Hinv: CArray
    rolloff_hz: tuple[float, float]
    band_hz: float
    start_ramp_s: float

    def _apply(self, accel: Array, weight_power: int) -> Array:
        A = np.fft.rfft(accel, n=self.n_fft, axis=0) * self.W**weight_power
        # D(f) = H^-1(f) W(f) A(f)
        D = np.einsum("fij,fj->fi", self.Hinv, A)
        return np.fft.irfft(D, n=self.n_fft, axis=0)[: self.n]

    def compensable(self, target: ArrayLike) -> Array:
        """The part ``W a*`` of the target the drive aims at (the rest is the error floor)."""
        t = _signal("target", target, self.n)
        out = np.fft.irfft(np.fft.rfft(t, n=self.n_fft, axis=0) * self.W, n=self.n_fft, axis=0)[: self.n]
        return np.ascontiguousarray(out)

    def error_floor(self, target: ArrayLike) -> float:
        """``||a* - W a*|| / ||a*||``: the error left by the roll-off and the band limit."""
        return nrms_error(target, self.compensable(target))

    def initial_drive(self, target: ArrayLike) -> Array:
        """``D_0 = H^-1 W A*`` (SPEC 5 step 2), starting at rest."""
        t = _signal("target", target, self.n)
        return start_at_rest(self._apply(t, 1), self.dt, self.start_ramp_s)

    def update_drive(self, drive: ArrayLike, target: ArrayLike, achieved: ArrayLike, gamma: float = 1.0) -> Array:
        """``D_(i+1) = D_i + gamma H^-1 W (W A* - A_i)`` (SPEC 5 step 3), starting at rest."""
        d = _signal("drive", drive, self.n)
        t = _signal("target", target, self.n)
        a = _signal("achieved acceleration", achieved, self.n)
        e = self.compensable(t) - a
        mask = np.zeros(2)
        mask[list(self.axes)] = 1.0
        return start_at_rest(d + gamma * self._apply(e * mask, 1), self.dt, self.start_ramp_s)


def _interp_reliable(f_src: Array, values: CArray, good: Array, f_dst: Array) -> CArray:
    """Complex linear interpolation through the reliable bins, held constant beyond them."""
    fs, vs = f_src[good], values[good]
    return np.interp(f_dst, fs, vs.real) + 1j * np.interp(f_dst, fs, vs.imag)


def _inverse_on_grid(frf: FrfEstimate, axes: tuple[int, ...], F: Array, settings: IterationSettings) -> tuple[
        CArray, float]:
    """Tikhonov-regularised inverse of the normalised FRF on grid F, and the usable band top [Hz]."""
    missing = [AXES[a] for a in axes if a not in frf.inputs]
    if missing:
        raise IterationError(f"the FRF was measured without drive on {', '.join(missing)}: cannot iterate that axis")
    cols = [frf.inputs.index(a) for a in axes]
    Hn = frf.Hn[:, axes][:, :, cols]  # (m, k, k) outputs = inputs = iterated axes
    coh = frf.coherence[:, list(axes)].min(axis=1)
    f = frf.f_hz
    good = (coh >= settings.coherence_min) & (f > 0)
    # the first bins next to DC are leakage-dominated: trust from the second bin on
    good &= f >= 1.5 * f[1]
    if good.sum() < 4:
        raise IterationError(f"the FRF estimate has fewer than 4 bins with coherence >= {settings.coherence_min}: "
                             "use a longer or stronger broadband run")
    # band top: the highest frequency below band_hz up to which the coherence stays good
    f_top = min(settings.band_hz, float(f[-1]))
    bad_in_band = np.nonzero(~good & (f > f[good][0]) & (f <= f_top))[0]
    if bad_in_band.size:
        f_top = min(f_top, float(f[bad_in_band[0]]))
    k = len(axes)
    Hg = np.empty((F.size, k, k), dtype=complex)
    for i in range(k):
        for j in range(k):
            Hg[:, i, j] = _interp_reliable(f, Hn[:, i, j], good, F)
    # Hn^-1 regularised: (Hn^H Hn + (eps sigma_max)^2 I)^-1 Hn^H
    HhH = np.conj(np.swapaxes(Hg, 1, 2)) @ Hg
    smax2 = np.linalg.norm(Hg, ord=2, axis=(1, 2)) ** 2
    reg = (settings.regularisation**2) * smax2
    inv = np.linalg.solve(HhH + reg[:, None, None] * np.eye(k), np.conj(np.swapaxes(Hg, 1, 2)))
    lam = _lambda(F, frf.dt)
    with np.errstate(divide="ignore"):
        ilam = np.where(lam != 0.0, 1.0 / np.where(lam != 0.0, lam, 1.0), 0.0)
    full = np.zeros((F.size, 2, 2), dtype=complex)
    for ii, i in enumerate(axes):
        for jj, j in enumerate(axes):
            full[:, i, j] = inv[:, ii, jj] * ilam
    return full, f_top


def _peak_drive_per_axis(Hinv: CArray, W: Array, T: CArray, n: int, n_fft: int) -> Array:
    D = np.einsum("fij,fj->fi", Hinv, T * W)
    return np.max(np.abs(np.fft.irfft(D, n=n_fft, axis=0)[:n]), axis=0)


def regularised_inverse(frf: FrfEstimate, target: ArrayLike, *, strokes: ArrayLike,
                        settings: IterationSettings | None = None, axes: Sequence[int | str] | None = None,
                        description: str = "the target", pga_g: float | None = None) -> InverseFilter:
    """Regularised inverse ``H^-1 W`` for ``target``, with the roll-off chosen to fit the stroke (SPEC 5 step 2).

    Parameters
    ----------
    frf
        Measured FRF (specimen mounted).
    target
        Target acceleration [m/s^2], shape (n, 2).
    strokes
        Table stroke limits (x, y) [m] (``TableParams.strokes``: +-4 in, +-2 in).
    settings
        Iteration settings (roll-off, band, margins).
    axes
        Axes to iterate; None: every axis with a non-zero target.
    description
        Name of the target in error messages (e.g. ``"elcentro at 0.2 g"``).
    pga_g
        The target's PGA [g], to state the largest playable PGA in the error message.

    Raises
    ------
    StrokeLimitError
        If no roll-off up to ``rolloff_max_hz`` fits the stroke, or the one that fits leaves an
        error floor above ``max_floor_fraction * tol``; the message gives the largest PGA factor
        that would fit.
    """
    s = settings or IterationSettings()
    t = _signal("target", target)
    n = t.shape[0]
    stroke = np.asarray(strokes, dtype=float)
    if stroke.shape != (2,) or not np.all(stroke > 0):
        raise IterationError(f"strokes must be two positive lengths (x, y), got {strokes!r}")
    if axes is None:
        used = tuple(i for i in (0, 1) if np.any(t[:, i] != 0.0))
        if not used:
            raise IterationError("the target acceleration is identically zero")
    else:
        used = _axes(axes)
    dt = frf.dt
    n_fft = 1 << int(math.ceil(math.log2(n + max(16, int(round(s.pad_s / dt))))))
    F = np.asarray(np.fft.rfftfreq(n_fft, dt), dtype=np.float64)
    Hinv, f_top = _inverse_on_grid(frf, used, F, s)
    taper = _band_taper(F, f_top)
    T = np.fft.rfft(t, n=n_fft, axis=0)
    limit = s.stroke_margin * stroke
    grid = np.geomspace(s.rolloff_min_hz, s.rolloff_max_hz, 1 + int(np.ceil(np.log(s.rolloff_max_hz
                                                                                  / s.rolloff_min_hz) / np.log(1.08))))
    fc = [math.nan, math.nan]
    if s.rolloff_hz is not None:
        for a in used:
            fc[a] = s.rolloff_hz[a]
    else:
        # per axis (H is nearly diagonal where the roll-off acts): the highest corner whose share of
        # the error floor stays within the budget, but at least the lowest corner that fits the stroke
        norm = float(np.linalg.norm(t))
        budget = s.floor_budget * s.tol / math.sqrt(len(used))
        for a in used:
            feasible = math.nan
            by_floor = math.nan
            for cand in grid:
                W1 = np.zeros((F.size, 2))
                W1[:, a] = _rolloff(F, cand, s.rolloff_order) * taper
                comp = np.fft.irfft(T[:, a] * W1[:, a], n=n_fft)[:n]
                if float(np.linalg.norm(t[:, a] - comp)) / norm <= budget:
                    by_floor = float(cand)
                if math.isnan(feasible) and _peak_drive_per_axis(Hinv, W1, T, n, n_fft)[a] <= limit[a]:
                    feasible = float(cand)
            if math.isnan(feasible):
                fc[a] = float(grid[-1])
            elif math.isnan(by_floor) or by_floor < feasible:
                fc[a] = feasible
            else:
                fc[a] = by_floor
    W = np.zeros((F.size, 2))
    for a in used:
        W[:, a] = _rolloff(F, fc[a], s.rolloff_order) * taper
    inv = InverseFilter(n=n, n_fft=n_fft, dt=dt, f_hz=F, axes=used, W=W, Hinv=Hinv, rolloff_hz=(fc[0], fc[1]),
                        band_hz=f_top, start_ramp_s=s.start_ramp_s)
    peaks = np.max(np.abs(inv.initial_drive(t)), axis=0)
    floor = inv.error_floor(t)
    over = [a for a in used if peaks[a] > stroke[a]]
    floor_max = s.max_floor_fraction * s.tol
    if over or floor > floor_max:
        factor = _largest_factor(Hinv, taper, T, n, n_fft, F, used, limit, grid, s, t)
        what = ", ".join(f"{AXES[a]} needs {peaks[a] / IN:.2f} in of +-{stroke[a] / IN:.2f} in" for a in used)
        why = (f"even with a {s.rolloff_max_hz:g} Hz low-frequency roll-off the drive exceeds the table stroke "
               f"({what})" if over else
               f"within the table stroke ({what}) the low-frequency roll-off "
               f"({', '.join(f'{AXES[a]} {fc[a]:.2f} Hz' for a in used)}) leaves a {100 * floor:.1f} % error, "
               f"above {100 * floor_max:.1f} % ({s.max_floor_fraction:g} x tol)")
        if factor <= 0:
            hint = ("the record cannot be played on this table" if over else
                    "the tolerance is tighter than the low-frequency roll-off allows: raise it")
        elif pga_g is not None:
            hint = f"lower the PGA to at most {math.floor(100 * factor * pga_g) / 100:.2f} g (or raise the tolerance)"
        else:
            hint = f"scale the target by at most {factor:.2f} (or raise the tolerance)"
        raise StrokeLimitError(f"{description} cannot be played within the table stroke: {why}; {hint}")
    return inv


def _largest_factor(Hinv: CArray, taper: Array, T: CArray, n: int, n_fft: int, F: Array, used: tuple[int, ...],
                    limit: Array, grid: Array, s: IterationSettings, t: Array) -> float:
    """Largest amplitude factor of the target that fits the stroke with an acceptable error floor."""
    best = 0.0
    norm = float(np.linalg.norm(t))
    floor_max = s.max_floor_fraction * s.tol
    for cand in grid:
        W = np.zeros((F.size, 2))
        for a in used:
            W[:, a] = _rolloff(F, cand, s.rolloff_order) * taper
        comp = np.fft.irfft(T * W, n=n_fft, axis=0)[:n]
        if float(np.linalg.norm(t - comp)) / norm > floor_max:
            break
        p = _peak_drive_per_axis(Hinv, W, T, n, n_fft)
        best = max(best, min(limit[a] / p[a] for a in used if p[a] > 0))
    return best


# --------------------------------------------------------------------------------------------------
# 3./4. the iteration loop
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class IterationStep:
    """One iteration run: its drive's stroke usage and the achieved motion's error and PGA."""

    index: int
    error: float
    axis_errors: dict[str, float]
    achieved_pga_g: dict[str, float]
    stroke_usage: tuple[float, float]
    gamma: float
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"index": self.index, "error": self.error, "axis_errors": self.axis_errors,
                "achieved_pga_g": self.achieved_pga_g, "stroke_usage": list(self.stroke_usage),
                "gamma": self.gamma, "note": self.note}


@dataclass(frozen=True, eq=False)
class IterationResult:
    """Outcome of :func:`iterate`: the best drive, its achieved motion and the history.

    Attributes
    ----------
    drive
        The best drive found (lowest error), (n, 2) [m].
    achieved
        Achieved acceleration of that drive's run, (n, 2) [m/s^2].
    first_achieved
        Achieved acceleration of the first iteration (for the report).
    target
        Target acceleration (n, 2) [m/s^2].
    steps
        One :class:`IterationStep` per run.
    best_index
        Index of the best run.
    converged
        Whether the best error is at most ``settings.tol``.
    message
        Why the iteration stopped.
    inverse
        The regularised inverse used last.
    """

    drive: Array
    achieved: Array
    first_achieved: Array
    target: Array
    steps: tuple[IterationStep, ...]
    best_index: int
    converged: bool
    message: str
    settings: IterationSettings
    inverse: InverseFilter
    error_floor: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def errors(self) -> list[float]:
        """Normalised RMS error of each run, in order."""
        return [s.error for s in self.steps]

    @property
    def error(self) -> float:
        """Error of the best run."""
        return self.steps[self.best_index].error

    @property
    def iterations(self) -> int:
        """Number of iteration runs."""
        return len(self.steps)


def iterate(target: ArrayLike, frf: FrfEstimate, run: RunFn, *, strokes: ArrayLike,
            settings: IterationSettings | None = None, axes: Sequence[int | str] | None = None,
            description: str = "the target", on_step: Callable[[IterationStep], None] | None = None,
            inverse: InverseFilter | None = None, pga_g: float | None = None) -> IterationResult:
    """Transfer function iteration (SPEC section 5): find the drive that reproduces ``target``.

    Each iteration plays a drive with ``run(drive, i)`` (the specimen on the table, e.g. a recorded
    run of the engine) and compares the achieved TRUE table acceleration with the target. The
    first drive is ``D_0 = H^-1 W A*``; then ``D_(i+1) = D_i + gamma H^-1 W (W A* - A_i)``. If a run's
    error rises above the best so far, the next drive restarts from the best drive with half the
    gain (the table and the specimen are nonlinear). Stops at ``error <= tol``, after ``max_iter``
    runs, or when the gain has been halved three times without progress.

    Parameters
    ----------
    target
        Target acceleration (n, 2) [m/s^2].
    frf
        Measured FRF with the specimen mounted (:func:`estimate_frf`).
    run
        ``run(drive, i) -> achieved`` (n, 2).
    strokes
        Table strokes (x, y) [m]; no drive beyond them is ever played.
    settings
        :class:`IterationSettings`.
    axes
        Iterated axes (default: those with a non-zero target; the other axis' drive stays zero).
    description
        Target name for messages.
    on_step
        Called after each run with its :class:`IterationStep` (progress, logging).
    inverse
        A precomputed :func:`regularised_inverse` for this target (skips that step).
    pga_g
        Target PGA [g] for the stroke-limit message.

    Returns
    -------
    IterationResult
        With ``converged`` False (and a :class:`NotConvergedWarning` issued) if the tolerance was
        not reached; the best drive is returned either way.

    Raises
    ------
    StrokeLimitError
        If the target cannot be played within the stroke (see :func:`regularised_inverse`).
    """
    s = settings or IterationSettings()
    t = _signal("target", target)
    n = t.shape[0]
    stroke = np.asarray(strokes, dtype=float)
    inv = inverse or regularised_inverse(frf, t, strokes=stroke, settings=s, axes=axes, description=description,
                                         pga_g=pga_g)
    floor = inv.error_floor(t)
    drive = inv.initial_drive(t)
    steps: list[IterationStep] = []
    best: tuple[float, Array, Array] | None = None
    first: Array | None = None
    gain = s.gamma
    halvings = 0
    message = ""
    note = "initial drive H^-1 W A*"
    for i in range(s.max_iter):
        usage = np.max(np.abs(drive), axis=0) / stroke
        achieved = _signal(f"achieved acceleration of iteration {i}", run(drive, i), n)
        if first is None:
            first = achieved
        err = nrms_error(t, achieved)
        step = IterationStep(index=i, error=err, axis_errors=axis_errors(t, achieved),
                             achieved_pga_g=achieved_pga_g(achieved),
                             stroke_usage=(float(usage[0]), float(usage[1])), gamma=gain, note=note)
        steps.append(step)
        if on_step is not None:
            on_step(step)
        improved = best is None or err < best[0]
        if improved or best is None:
            best = (err, drive, achieved)
        if err <= s.tol:
            message = f"converged: error {100 * err:.2f} % <= {100 * s.tol:g} % after {i + 1} iteration(s)"
            break
        if i == s.max_iter - 1:
            message = (f"not converged: best error {100 * best[0]:.2f} % > {100 * s.tol:g} % "
                       f"after {s.max_iter} iterations")
            break
        if s.reestimate:
            frf = frf.accumulate(drive, achieved)
            # same roll-off as before (NaN marks a non-iterated axis, whose value is unused)
            rx, ry = (1.0 if math.isnan(v) else v for v in inv.rolloff_hz)
            fixed = (rx, ry)
            inv = regularised_inverse(frf, t, strokes=stroke, settings=replace(s, rolloff_hz=fixed),
                                      axes=inv.axes, description=description, pga_g=pga_g)
        assert best is not None
        if improved:
            gain = s.gamma
            halvings = 0
            base_drive, base_achieved = drive, achieved
            note = f"update gamma = {gain:g}"
        else:
            halvings += 1
            if halvings > 3:
                message = (f"not converged: the error stopped falling (best {100 * best[0]:.2f} % > "
                           f"{100 * s.tol:g} %) after {i + 1} iterations")
                break
            gain = gain / 2.0
            base_drive, base_achieved = best[1], best[2]
            note = f"error rose: restart from the best drive with gamma = {gain:g}"
        new = inv.update_drive(base_drive, t, base_achieved, gain)
        # never play a drive beyond the stroke: shrink the correction (up to 6 times) until it fits
        shrinks = 0
        while not np.all(np.max(np.abs(new), axis=0) <= stroke) and shrinks < 6:
            shrinks += 1
            gain /= 2.0
            new = inv.update_drive(base_drive, t, base_achieved, gain)
            note = f"update shrunk to gamma = {gain:g} to stay within the stroke"
        if not np.all(np.max(np.abs(new), axis=0) <= stroke):
            message = (f"not converged: the drive update would exceed the table stroke "
                       f"(best error {100 * best[0]:.2f} %)")
            break
        drive = new
    assert best is not None and first is not None
    converged = best[0] <= s.tol
    best_index = int(np.argmin([st.error for st in steps]))
    if not converged:
        warnings.warn(f"transfer function iteration of {description}: {message}; the best drive is kept and "
                      "marked not converged", NotConvergedWarning, stacklevel=2)
    return IterationResult(drive=best[1], achieved=best[2], first_achieved=first, target=t, steps=tuple(steps),
                           best_index=best_index, converged=converged, message=message, settings=s, inverse=inv,
                           error_floor=floor)
