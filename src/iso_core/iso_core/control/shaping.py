"""Shaping filters of the H2/LQG design (SPEC section 7, Eq. 6.2, 6.3, 6.15).

Input filter (Eq. 6.2, Kanai-Tajimi Eq. 6.15)::

    x_in' = A_in x_in + B_in w,   xg'' = C_in x_in
    F(s) = (2 zeta_g w_g s + w_g^2) / (s^2 + 2 zeta_g w_g s + w_g^2)

Output filter (Eq. 6.3, Butterworth low-pass)::

    x_out' = A_out x_out + B_out z,   z_m = C_out x_out + D_out z
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from iso_core.lazy import lazy_module

if TYPE_CHECKING:
    import scipy.signal as _signal
else:
    _signal = lazy_module("scipy.signal")

__all__ = ["ButterworthFilter", "KanaiTajimi", "OutputFilter", "block_diag_repeat"]

Array = NDArray[np.float64]


def block_diag_repeat(matrix: Array, count: int) -> Array:
    """Block-diagonal matrix holding ``count`` copies of ``matrix`` (one filter per channel)."""
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    if count == 0:
        return np.zeros((0, 0))
    return np.asarray(scipy.linalg.block_diag(*([matrix] * count)), dtype=float)


@dataclass(frozen=True)
class KanaiTajimi:
    """Kanai-Tajimi ground-acceleration filter (Eq. 6.15) driven by white noise.

    Parameters
    ----------
    w_g
        Ground (filter) natural frequency [rad/s]; the study's record fit gave 10 rad/s.
    zeta_g
        Ground damping ratio [-]; the study's record fit gave 0.3.
    """

    w_g: float
    zeta_g: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "w_g", float(self.w_g))
        object.__setattr__(self, "zeta_g", float(self.zeta_g))
        if not (math.isfinite(self.w_g) and self.w_g > 0.0):
            raise ValueError(f"Kanai-Tajimi w_g must be a finite positive frequency in rad/s, got {self.w_g}")
        if not (math.isfinite(self.zeta_g) and self.zeta_g > 0.0):
            raise ValueError(f"Kanai-Tajimi zeta_g must be finite and > 0, got {self.zeta_g}")

    @classmethod
    def from_hz(cls, f_g_hz: float, zeta_g: float) -> KanaiTajimi:
        """Filter with natural frequency ``f_g_hz`` [Hz] (design group B: 6 Hz, 0.6)."""
        return cls(w_g=2.0 * math.pi * float(f_g_hz), zeta_g=zeta_g)

    @classmethod
    def coerce(cls, value: KanaiTajimi | Mapping[str, float]) -> KanaiTajimi:
        """Accept a ``KanaiTajimi`` or a mapping ``{w_g, zeta_g}`` / ``{f_g_hz, zeta_g}`` (config files)."""
        if isinstance(value, KanaiTajimi):
            return value
        if isinstance(value, Mapping):
            keys = set(value)
            if keys == {"w_g", "zeta_g"}:
                return cls(w_g=value["w_g"], zeta_g=value["zeta_g"])
            if keys == {"f_g_hz", "zeta_g"}:
                return cls.from_hz(value["f_g_hz"], value["zeta_g"])
        raise ValueError(f"input filter must be KanaiTajimi or a mapping with w_g (or f_g_hz) and zeta_g, "
                         f"got {value!r}")

    @property
    def f_g_hz(self) -> float:
        """Natural frequency [Hz]."""
        return self.w_g / (2.0 * math.pi)

    def matrices(self, n_channels: int = 1) -> tuple[Array, Array, Array]:
        """State-space ``(A_in, B_in, C_in)`` of Eq. 6.2 for ``n_channels`` independent channels.

        Controllable canonical form per channel, state ``[x1, x2]``::

            x1' = x2,  x2' = -w_g^2 x1 - 2 zeta_g w_g x2 + w,  xg'' = w_g^2 x1 + 2 zeta_g w_g x2

        Returns
        -------
        A_in : (2 n, 2 n), B_in : (2 n, n), C_in : (n, 2 n)
        """
        w, z = self.w_g, self.zeta_g
        # denominator s^2 + 2 zeta w s + w^2, numerator 2 zeta w s + w^2 (Eq. 6.15)
        A1 = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        B1 = np.array([[0.0], [1.0]])
        C1 = np.array([[w * w, 2.0 * z * w]])
        return (block_diag_repeat(A1, n_channels), block_diag_repeat(B1, n_channels),
                block_diag_repeat(C1, n_channels))

    def frequency_response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """Closed-form F(j 2 pi f) of Eq. 6.15."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        w, z = self.w_g, self.zeta_g
        return np.asarray((2 * z * w * s + w * w) / (s * s + 2 * z * w * s + w * w))

    def to_dict(self) -> dict[str, float]:
        return {"w_g": self.w_g, "zeta_g": self.zeta_g}


@dataclass(frozen=True)
class ButterworthFilter:
    """Analog Butterworth low-pass (Eq. 6.3), ``order`` poles, -3 dB at ``cutoff_hz``.

    Realised from ``scipy.signal.butter(..., analog=True, output='zpk')`` and ``zpk2ss``.
    """

    cutoff_hz: float
    order: int = 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "cutoff_hz", float(self.cutoff_hz))
        if not (math.isfinite(self.cutoff_hz) and self.cutoff_hz > 0.0):
            raise ValueError(f"Butterworth cut-off must be a finite positive frequency in Hz, got "
                             f"{self.cutoff_hz}")
        if int(self.order) != self.order or self.order < 1:
            raise ValueError(f"Butterworth order must be a positive integer, got {self.order}")
        object.__setattr__(self, "order", int(self.order))

    def matrices(self, n_channels: int = 1) -> tuple[Array, Array, Array, Array]:
        """State-space ``(A_out, B_out, C_out, D_out)`` of Eq. 6.3 for ``n_channels`` channels."""
        z, p, k = _signal.butter(self.order, 2.0 * math.pi * self.cutoff_hz, btype="low",
                                      analog=True, output="zpk")
        A1, B1, C1, D1 = (np.real(np.asarray(m, dtype=complex)) for m in _signal.zpk2ss(z, p, k))
        return (block_diag_repeat(A1, n_channels), block_diag_repeat(B1, n_channels),
                block_diag_repeat(C1, n_channels), block_diag_repeat(D1, n_channels))

    def frequency_response(self, f_hz: ArrayLike) -> NDArray[np.complex128]:
        """H(j 2 pi f) of one channel, from the state-space matrices."""
        A, B, C, D = self.matrices(1)
        s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
        n = A.shape[0]
        # H(s) = C (s I - A)^-1 B + D
        h = [(C @ np.linalg.solve(si * np.eye(n) - A, B) + D)[0, 0] for si in s]
        return np.asarray(h, dtype=complex)


@dataclass(frozen=True)
class OutputFilter:
    """Butterworth output shaping filter applied to some regulated channels (Eq. 6.3).

    The filtered channels appear in the regulated vector ``zbar = [z; z_m]`` under the names
    ``<channel>_lp`` (e.g. ``disp_base_y_lp``), so ``Q_z`` can weight them by name.
    """

    channels: tuple[str, ...]
    cutoff_hz: float = 30.0
    order: int = 3

    def __post_init__(self) -> None:
        if isinstance(self.channels, str):
            raise ValueError("OutputFilter.channels must be a sequence of channel names, not one string")
        channels = tuple(str(c) for c in self.channels)
        if not channels:
            raise ValueError("OutputFilter needs at least one channel")
        if len(set(channels)) != len(channels):
            raise ValueError(f"OutputFilter channels are not unique: {channels}")
        object.__setattr__(self, "channels", channels)
        ButterworthFilter(self.cutoff_hz, self.order)  # validates cut-off and order
        object.__setattr__(self, "cutoff_hz", float(self.cutoff_hz))
        object.__setattr__(self, "order", int(self.order))

    @classmethod
    def coerce(cls, value: OutputFilter | tuple[Sequence[str], float] | Mapping[str, Any]) -> OutputFilter:
        """Accept an ``OutputFilter``, a ``(channels, cutoff_hz)`` tuple or a mapping of its fields."""
        if isinstance(value, OutputFilter):
            return value
        if isinstance(value, Mapping):
            return cls(**value)
        try:
            channels, cutoff = value
        except (TypeError, ValueError):
            raise ValueError(f"output_filter must be OutputFilter or (channels, cutoff_hz), got {value!r}"
                             ) from None
        return cls(channels=tuple(channels), cutoff_hz=float(cutoff))

    @property
    def butterworth(self) -> ButterworthFilter:
        return ButterworthFilter(self.cutoff_hz, self.order)

    @property
    def filtered_names(self) -> tuple[str, ...]:
        """Names of the filtered regulated channels ``z_m``."""
        return tuple(f"{c}_lp" for c in self.channels)

    def to_dict(self) -> dict[str, object]:
        return {"channels": list(self.channels), "cutoff_hz": self.cutoff_hz, "order": self.order}
