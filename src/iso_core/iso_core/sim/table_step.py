"""Shake-table step function (ARCHITECTURE 3, step 1): drive playback, table dynamics, table sensors.

Modes: ``drive`` plays a displacement drive (n x 2) through the table model loaded by the
specimen's base reaction; ``bypass`` makes the achieved acceleration equal a target acceleration
(an idealised table, marked as such in run.json).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from iso_core.model.sensors import SensorModel, SensorParams
from iso_core.model.table import TableParams, TableStepper

__all__ = ["TABLE_MODES", "TABLE_SENSOR_CHANNELS", "TableStep"]

Array = NDArray[np.float64]
TABLE_MODES = ("drive", "bypass")
TABLE_SENSOR_CHANNELS = ("acc_table_x", "acc_table_y")


class TableStep:
    """One table sample per call to :meth:`step` (k = 1, 2, ... uses row k of the signal)."""

    def __init__(self, signal: Array, dt: float, *, mode: str = "drive", params: TableParams | None = None,
                 sensors: SensorParams | None = None, seed: int = 0) -> None:
        if mode not in TABLE_MODES:
            raise ValueError(f"table mode must be one of {', '.join(TABLE_MODES)}, got {mode!r}")
        sig = np.asarray(signal, dtype=float)
        if sig.ndim != 2 or sig.shape[1] != 2:
            raise ValueError(f"table signal must have shape (n, 2), got {sig.shape}")
        if not np.all(np.isfinite(sig)):
            raise ValueError("table signal contains NaN or infinite samples")
        self.mode = mode
        self.signal = sig
        self.params = params or TableParams.default()
        self.table = TableStepper(self.params, dt)
        self.sensors = SensorModel(TABLE_SENSOR_CHANNELS, ("accel", "accel"), sensors or SensorParams(), seed)
        self._zero = np.zeros(2)

    @property
    def n_steps(self) -> int:
        return len(self.signal)

    def step(self, k: int, f_bs_prev: Array) -> tuple[Array, Array, Array]:
        """Advance to t_k: ``(achieved acceleration (x, y), sensed acceleration, drive (x, y))``.

        The drive/target of step ``k`` is row ``k`` of the signal (zero past its end);
        ``f_bs_prev`` is the specimen's base reaction f_bs[k-1] [N], held over the step.
        """
        row = self.signal[k] if k < len(self.signal) else self._zero
        if self.mode == "bypass":
            ag = row.copy()
            drive = self._zero
        else:
            drive = row
            ag = self.table.step(drive, f_bs_prev[:2])
        return ag, self.sensors.apply(ag), drive
