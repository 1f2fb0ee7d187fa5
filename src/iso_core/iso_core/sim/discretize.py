"""Exact zero-order-hold discretisation (used by every step function)."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

__all__ = ["zoh"]

Array = NDArray[np.float64]


def zoh(A: Array, B: Array, dt: float) -> tuple[Array, Array]:
    """Return ``(Phi, Gamma)`` with ``x[k+1] = Phi x[k] + Gamma u[k]`` for ``u`` held over ``dt``.

    Phi = e^(A dt), Gamma = int_0^dt e^(A s) ds B, both from one exponential of [[A, B], [0, 0]] dt.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive, got {dt!r}")
    n, m = A.shape[0], B.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A
    aug[:n, n:] = B
    e = scipy.linalg.expm(aug * dt)
    return e[:n, :n].copy(), e[:n, n:].copy()
