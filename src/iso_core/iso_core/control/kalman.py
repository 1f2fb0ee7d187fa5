"""Per-sample discrete Kalman estimator step (SPEC section 7, Eq. 6.8 - 6.10 in discrete form).

Used by the in-process engine and by the ``iso_estimator`` node alike (ARCHITECTURE sections 2, 3).
At step k, with the measurements ``y[k]`` (offset removed) and the APPLIED command ``u[k-1]``::

    xhat[k|k-1] = Ad xhat[k-1] + Bd u[k-1] + Jk e[k-1]       (predict)
    e[k]        = y[k] - Cd xhat[k|k-1] - Dd u[k-1]         (innovation)
    xhat[k]     = xhat[k|k-1] + Lk e[k]                     (update)

(gains from :func:`iso_core.control.h2lqg.discrete_kalman_gain`; ``Jk = 0`` unless measurement and
process noise are correlated). The hot path allocates nothing: every product is written into
preallocated buffers with ``np.dot(..., out=...)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from iso_core.control.h2lqg import H2LQGController

__all__ = ["KalmanStep", "OffsetEstimator"]

Array = NDArray[np.float64]


def _matrix(name: str, value: ArrayLike, shape: tuple[int | None, int | None]) -> Array:
    M = np.array(value, dtype=float, ndmin=2, order="C", copy=True)
    if M.ndim != 2 or any(s is not None and s != d for s, d in zip(shape, M.shape, strict=True)):
        want = tuple("*" if s is None else s for s in shape)
        raise ValueError(f"{name} must have shape {want}, got {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} contains NaN or infinite entries")
    M.setflags(write=False)
    return M


class OffsetEstimator:
    """Average of the first ``n_samples`` measurement vectors: the DC offset of each input.

    The digital controller removes the offset measured before the run (SPEC section 2).

    Parameters
    ----------
    n_channels
        Number of measurement channels.
    n_samples
        Length of the pre-run averaging window [samples] (e.g. 0.5 s at 2 kHz = 1000).
    """

    def __init__(self, n_channels: int, n_samples: int) -> None:
        if n_channels < 1 or n_samples < 1:
            raise ValueError(f"need n_channels >= 1 and n_samples >= 1, got {n_channels}, {n_samples}")
        self.n_samples = int(n_samples)
        self._sum = np.zeros(int(n_channels))
        self._count = 0

    @property
    def count(self) -> int:
        """Samples accumulated so far (at most ``n_samples``)."""
        return self._count

    @property
    def done(self) -> bool:
        return self._count >= self.n_samples

    def add(self, y: ArrayLike) -> bool:
        """Accumulate one sample (ignored once the window is full); return :attr:`done`."""
        if self._count < self.n_samples:
            # sum += y
            np.add(self._sum, y, out=self._sum)
            self._count += 1
        return self.done

    @property
    def offset(self) -> Array:
        """Mean of the accumulated samples; raises before the first sample."""
        if self._count == 0:
            raise ValueError("no samples accumulated: the offset is undefined")
        return self._sum / self._count


class KalmanStep:
    """Steady-state discrete Kalman filter, one call per sample (predict / update form).

    Parameters
    ----------
    Ad, Bd, Cd, Dd
        ZOH model: ``x[k+1] = Ad x[k] + Bd u[k]``, ``y[k] = Cd x[k] + Dd u[k-1]``.
    Lk
        Update gain ``(n, p)``.
    Jk
        Correlation gain ``(n, p)`` in the prediction, or None (zero).
    offset
        DC offset subtracted from every measurement vector (default zero); see
        :meth:`measure_offset`.
    x0
        Initial estimate ``xhat[-1]`` (default zero); ``u[-1]`` and ``e[-1]`` start at zero.

    Notes
    -----
    :meth:`update` returns an internal buffer that the next call overwrites: copy it to keep it.
    """

    def __init__(self, Ad: ArrayLike, Bd: ArrayLike, Cd: ArrayLike, Dd: ArrayLike, Lk: ArrayLike, *,
                 Jk: ArrayLike | None = None, offset: ArrayLike | None = None,
                 x0: ArrayLike | None = None) -> None:
        self.Ad = _matrix("Ad", Ad, (None, None))
        n = self.Ad.shape[0]
        if self.Ad.shape != (n, n):
            raise ValueError(f"Ad must be square, got {self.Ad.shape}")
        self.Bd = _matrix("Bd", Bd, (n, None))
        m = self.Bd.shape[1]
        self.Cd = _matrix("Cd", Cd, (None, n))
        p = self.Cd.shape[0]
        self.Dd = _matrix("Dd", Dd, (p, m))
        self.Lk = _matrix("Lk", Lk, (n, p))
        self.Jk = None if Jk is None or not np.any(Jk) else _matrix("Jk", Jk, (n, p))
        self.n_states, self.n_inputs, self.n_outputs = n, m, p
        # predict as one product: [Ad Bd] [xhat; u]
        self._AB = np.ascontiguousarray(np.hstack([self.Ad, self.Bd]))
        # innovation as one product: [Cd Dd] [xp; u]
        self._CD = np.ascontiguousarray(np.hstack([self.Cd, self.Dd]))
        self._xu = np.zeros(n + m)          # [xhat[k-1]; u[k-1]]
        self._pu = np.zeros(n + m)          # [xhat[k|k-1]; u[k-1]]
        self._xhat = self._xu[:n]           # views: the posterior lives inside _xu ...
        self._xp = self._pu[:n]             # ... and the prediction inside _pu
        self._xu_u = self._xu[n:]
        self._pu_u = self._pu[n:]
        self._e = np.zeros(p)
        self._tmp_n = np.zeros(n)
        self._tmp_p = np.zeros(p)
        self._offset = np.zeros(p)
        if offset is not None:
            self.offset = np.asarray(offset, dtype=float)
        self._x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).copy()
        if self._x0.shape != (n,):
            raise ValueError(f"x0 must have shape ({n},), got {self._x0.shape}")
        self.reset()

    @classmethod
    def from_controller(cls, controller: H2LQGController, *, offset: ArrayLike | None = None) -> KalmanStep:
        """Estimator of a designed or loaded controller (measurement order ``controller.measurements``)."""
        return cls(controller.Ad, controller.Bd, controller.Cd, controller.Dd, controller.Lk,
                   Jk=controller.Jk, offset=offset)

    # --- state -----------------------------------------------------------------------------------
    def reset(self, x0: ArrayLike | None = None) -> None:
        """Restart from ``x0`` (or the constructor's), with ``u[-1] = 0`` and ``e[-1] = 0``."""
        if x0 is not None:
            x = np.asarray(x0, dtype=float)
            if x.shape != (self.n_states,):
                raise ValueError(f"x0 must have shape ({self.n_states},), got {x.shape}")
            self._x0 = x.copy()
        self._xu[:] = 0.0
        self._xhat[:] = self._x0
        self._pu[:] = 0.0
        self._e[:] = 0.0

    @property
    def xhat(self) -> Array:
        """Current estimate ``xhat[k|k]`` (internal buffer)."""
        return self._xhat

    @property
    def xhat_prior(self) -> Array:
        """Last prediction ``xhat[k|k-1]`` (internal buffer)."""
        return self._xp

    @property
    def innovation(self) -> Array:
        """Last innovation ``e[k]`` (internal buffer), for diagnostics."""
        return self._e

    @property
    def offset(self) -> Array:
        """DC offset subtracted from each measurement channel."""
        return self._offset.copy()

    @offset.setter
    def offset(self, value: ArrayLike) -> None:
        off = np.asarray(value, dtype=float)
        if off.shape != (self.n_outputs,) or not np.all(np.isfinite(off)):
            raise ValueError(f"offset must be {self.n_outputs} finite values, got shape {off.shape}")
        self._offset[:] = off

    def measure_offset(self, samples: ArrayLike) -> Array:
        """Set the offset to the mean of pre-run ``samples`` with shape ``(N, p)``; return it."""
        Y = np.asarray(samples, dtype=float)
        if Y.ndim != 2 or Y.shape[1] != self.n_outputs or Y.shape[0] < 1:
            raise ValueError(f"samples must have shape (N >= 1, {self.n_outputs}), got {Y.shape}")
        self.offset = Y.mean(axis=0)
        return self.offset

    # --- hot path --------------------------------------------------------------------------------
    def update(self, y: Array, u_applied_prev: Array) -> Array:
        """One sample: predict with the applied ``u[k-1]``, then update with ``y[k]``.

        Parameters
        ----------
        y
            Raw measurement vector ``y[k]`` in the controller's channel order (offset not removed).
        u_applied_prev
            Command actually applied over the last sample (after saturation / test injection).

        Returns
        -------
        xhat[k] : (n,)
            Internal buffer, overwritten by the next call.
        """
        np.copyto(self._xu_u, u_applied_prev)
        np.copyto(self._pu_u, u_applied_prev)
        # xhat[k|k-1] = Ad xhat[k-1] + Bd u[k-1]
        np.dot(self._AB, self._xu, out=self._xp)
        if self.Jk is not None:
            # xhat[k|k-1] += Jk e[k-1]
            np.dot(self.Jk, self._e, out=self._tmp_n)
            self._xp += self._tmp_n
        # e[k] = (y[k] - offset) - Cd xhat[k|k-1] - Dd u[k-1]
        np.dot(self._CD, self._pu, out=self._tmp_p)
        np.subtract(y, self._offset, out=self._e)
        self._e -= self._tmp_p
        # xhat[k] = xhat[k|k-1] + Lk e[k]
        np.dot(self.Lk, self._e, out=self._tmp_n)
        np.add(self._xp, self._tmp_n, out=self._xhat)
        return self._xhat
