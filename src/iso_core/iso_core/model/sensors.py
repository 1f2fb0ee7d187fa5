"""Sensor model: noise, DC offset and optional quantisation of named channels (SPEC section 2).

Accelerometers (+-3 g, 16-bit acquisition), LVDTs in the actuators (+-4 in) and, for passive
isolation (no actuators), an optical tracker for base displacement. Noise is Gaussian, drawn from
a seeded generator in blocks so that every engine calling :meth:`SensorModel.apply` once per step
gets the same numbers. All numbers are assumptions (the study gives ranges, not noise figures).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iso_core import units

__all__ = ["SensorModel", "SensorParams", "sensor_kind"]

Array = NDArray[np.float64]
_BLOCK = 1024


@dataclass(frozen=True)
class SensorParams:
    """Noise figures per sensor kind (SI). Set ``enabled=False`` for noise-free measurements.

    accel_noise
        RMS noise of an accelerometer channel (assumption: 2 mV on 1000 mV/g ~ 2 mg).
    accel_offset
        RMS of the DC offset drawn once per accelerometer channel (assumption ~ 5 mg).
    lvdt_noise, lvdt_offset
        LVDT noise and offset (assumption 20 um, 0.2 mm).
    optical_noise
        Optical tracker noise for passive runs (assumption 50 um; 0.5 % error in SPEC 2).
    quantise
        Round to 16-bit steps over the channel's range (+-3 g, +-4 in).
    """

    accel_noise: float = 0.002 * units.G
    accel_offset: float = 0.005 * units.G
    lvdt_noise: float = 20e-6
    lvdt_offset: float = 0.2e-3
    optical_noise: float = 50e-6
    quantise: bool = True
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("accel_noise", "accel_offset", "lvdt_noise", "lvdt_offset", "optical_noise"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"sensor {name} must be >= 0 and finite, got {v!r}")


_RANGES = {"accel": 3.0 * units.G, "lvdt": 4.0 * units.IN, "optical": 7.0 * units.IN}


def sensor_kind(channel: str, *, passive: bool) -> str:
    """Kind of a measured channel from its name: ``accel``, ``lvdt`` or ``optical``."""
    if channel.startswith("acc_"):
        return "accel"
    if channel.startswith("disp_"):
        return "optical" if passive else "lvdt"
    raise ValueError(f"no sensor kind for channel {channel!r}")


class SensorModel:
    """Adds offset, noise and quantisation to clean channel values, one call per step."""

    def __init__(self, channels: Sequence[str], kinds: Sequence[str], params: SensorParams,
                 seed: int) -> None:
        if len(channels) != len(kinds):
            raise ValueError("channels and kinds differ in length")
        self.channels = tuple(channels)
        self.params = params
        n = len(channels)
        noise = {"accel": params.accel_noise, "lvdt": params.lvdt_noise, "optical": params.optical_noise}
        offset = {"accel": params.accel_offset, "lvdt": params.lvdt_offset, "optical": 0.0}
        self._rng = np.random.default_rng(seed)
        on = 1.0 if params.enabled else 0.0
        self._sigma = on * np.array([noise[k] for k in kinds])
        self.offset = on * self._rng.standard_normal(n) * np.array([offset[k] for k in kinds])
        self._lsb = np.array([2 * _RANGES[k] / 2**16 for k in kinds])
        self._quantise = params.quantise and params.enabled
        self._block = np.empty((0, n))
        self._i = 0
        self._out = np.empty(n)

    def apply(self, clean: Array) -> Array:
        """Return the measured values for this step (a fresh array)."""
        if self._i >= len(self._block):
            self._block = self._rng.standard_normal((_BLOCK, len(self.channels))) * self._sigma
            self._i = 0
        out = clean + self.offset + self._block[self._i]
        self._i += 1
        if self._quantise:
            out = np.round(out / self._lsb) * self._lsb
        return out
