"""Per-sample LQR commander with saturation (SPEC section 7, Eq. 6.12; ARCHITECTURE section 3).

``u[k] = sat(-K xhat[k])`` per actuator, symmetric stroke limits. Modes:

* ``active``: apply ``sat(-K xhat + u_i)`` (``u_i`` an optional injected dither, default none);
* ``zeroed``: always apply 0 (zeroed control: the actuators' servo loops hold the base);
* ``open_loop``: loop-gain measurement (SPEC section 7): apply the injected test signal ``sat(u_i)``
  and only report ``u_o = -K xhat`` as computed-but-not-applied.

Used by the in-process engine and the ``iso_controller`` node alike. The hot path allocates nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from iso_core.control.h2lqg import H2LQGController

__all__ = ["MODES", "CommanderStep", "Mode"]

Array = NDArray[np.float64]
Mode = Literal["active", "zeroed", "open_loop"]
MODES: tuple[str, ...] = ("active", "zeroed", "open_loop")


class CommanderStep:
    """LQR state feedback with per-actuator saturation, one call per sample.

    Parameters
    ----------
    K
        Gain ``(m, n)``; the computed command is ``-K xhat``.
    limits_stroke_m
        Symmetric command limit per actuator [m] (scalar or ``m`` values, > 0).
    mode
        ``'active'``, ``'zeroed'`` or ``'open_loop'``.

    Attributes
    ----------
    saturated_samples : (m,) int
        Number of samples each actuator's applied command was clipped.
    saturation_events : (m,) int
        Number of times each actuator entered saturation (rising edges).
    nonfinite_samples : (m,) int
        Samples where the command was NaN or infinite; 0 was applied instead (safe state) and the
        sample also counts as saturated.

    Notes
    -----
    :meth:`command` returns internal buffers that the next call overwrites: copy them to keep them.
    """

    def __init__(self, K: ArrayLike, limits_stroke_m: float | ArrayLike, *, mode: Mode = "active") -> None:
        K_ = np.array(K, dtype=float, ndmin=2, copy=True)
        if K_.ndim != 2 or not np.all(np.isfinite(K_)):
            raise ValueError(f"K must be a finite (m, n) matrix, got shape {K_.shape}")
        self.n_inputs, self.n_states = K_.shape
        # precomposed -K so that u = (-K) xhat is one product
        self._negK = np.ascontiguousarray(-K_)
        self._negK.setflags(write=False)
        K_.setflags(write=False)
        self.K = K_
        lim = np.asarray(limits_stroke_m, dtype=float)
        lim = np.full(self.n_inputs, float(lim)) if lim.ndim == 0 else lim.copy()
        if lim.shape != (self.n_inputs,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0.0):
            raise ValueError(f"limits_stroke_m must be {self.n_inputs} finite positive values [m], got "
                             f"{np.asarray(limits_stroke_m).tolist()}")
        lim.setflags(write=False)
        self.limits = lim
        self._neg_lim = -lim
        m = self.n_inputs
        self._u_applied = np.zeros(m)
        self._u_computed = np.zeros(m)
        self._raw = np.zeros(m)
        self._mask = np.zeros(m, dtype=bool)
        self._prev_mask = np.zeros(m, dtype=bool)
        self._prev_any = False
        self._rising = np.zeros(m, dtype=bool)
        self.saturated_samples = np.zeros(m, dtype=np.int64)
        self.saturation_events = np.zeros(m, dtype=np.int64)
        self.nonfinite_samples = np.zeros(m, dtype=np.int64)
        self._mode: str = "active"
        self.mode = mode

    @classmethod
    def from_controller(cls, controller: H2LQGController, *, mode: Mode = "active",
                        limits_stroke_m: float | ArrayLike | None = None) -> CommanderStep:
        """Commander of a designed or loaded controller (its ``Kd`` and stroke limits)."""
        limits = controller.limits_stroke_m if limits_stroke_m is None else limits_stroke_m
        return cls(controller.Kd, limits, mode=mode)

    @property
    def mode(self) -> str:
        return self._mode

    @mode.setter
    def mode(self, value: str) -> None:
        if value not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {value!r}")
        self._mode = value

    def reset_counters(self) -> None:
        self.saturated_samples[:] = 0
        self.saturation_events[:] = 0
        self.nonfinite_samples[:] = 0
        self._prev_mask[:] = False
        self._prev_any = False

    def command(self, xhat: Array, injected: Array | None = None) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Commands for one sample.

        Parameters
        ----------
        xhat
            State estimate ``xhat[k]``.
        injected
            Test signal ``u_i`` (required in ``open_loop`` mode; added as dither in ``active`` mode;
            ignored in ``zeroed`` mode).

        Returns
        -------
        u_applied : (m,)
            Command to send to the actuators (and to feed back to the estimator as ``u[k-1]``).
        u_computed : (m,)
            ``-K xhat`` before saturation (``u_o`` in open-loop tests).
        saturated : (m,) bool
            Which actuators were clipped this sample.
        """
        # u_o = -K xhat
        np.dot(self._negK, xhat, out=self._u_computed)
        mode = self._mode
        if mode == "zeroed":
            self._u_applied.fill(0.0)
            self._mask.fill(False)
        else:
            if mode == "open_loop":
                if injected is None:
                    raise ValueError("open_loop mode needs the injected test signal u_i")
                np.copyto(self._raw, injected)
                raw = self._raw
            elif injected is None:
                raw = self._u_computed
            else:
                # u = -K xhat + u_i
                raw = np.add(self._u_computed, injected, out=self._raw)
            # u = sat(u_raw) = min(max(u_raw, -limit), limit) per actuator
            np.clip(raw, self._neg_lim, self.limits, out=self._u_applied)
            np.not_equal(raw, self._u_applied, out=self._mask)
            total = float(self._u_applied.sum())
            if total - total != 0.0:
                # non-finite command (diverged estimate or bad test signal): apply 0 on those actuators
                bad = ~np.isfinite(self._u_applied)
                self._u_applied[bad] = 0.0
                self.nonfinite_samples += bad
        # count samples and rising edges of saturation (skipped while nothing saturates)
        any_now = bool(self._mask.any())
        if any_now or self._prev_any:
            np.add(self.saturated_samples, self._mask, out=self.saturated_samples, casting="unsafe")
            np.greater(self._mask, self._prev_mask, out=self._rising)
            np.add(self.saturation_events, self._rising, out=self.saturation_events, casting="unsafe")
            np.copyto(self._prev_mask, self._mask)
            self._prev_any = any_now
        return self._u_applied, self._u_computed, self._mask
