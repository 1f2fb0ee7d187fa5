"""Estimator and commander step functions of the digital controller (ARCHITECTURE 3, steps 3-4).

They run one or several designed controllers side by side (the six-story x and y controllers act
together) on the plant's and the table's named sensor channels, and map their command channels
(``u_x1``, ``u_x2``, ``u_y``) onto the three actuators. Per sample (SPEC section 2, digital controller):

1. during the pre-run window the DC offset of every input is averaged (OffsetEstimator) and the
   commands are zero (the zeroed state); at its end the offsets are fixed;
2. Kalman update with the APPLIED (saturated) command u[k-1] (``KalmanStep``);
3. u[k] = sat(-K xhat[k]) per actuator (``CommanderStep``), or zero, or the injected test signal
   in open-loop loop-gain tests (the computed u_o is then published but not applied, SPEC 7).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from iso_core.control.artifact import validate_against_channels
from iso_core.control.commander import CommanderStep
from iso_core.control.h2lqg import H2LQGController
from iso_core.control.kalman import KalmanStep, OffsetEstimator
from iso_core.model.plant import ACTUATORS

__all__ = ["COMMAND_CHANNELS", "ControllerCommand", "EstimatorStep"]

Array = NDArray[np.float64]
COMMAND_CHANNELS: tuple[str, ...] = tuple(f"u_{a}" for a in ACTUATORS)


def _command_index(controller: H2LQGController) -> list[int]:
    return [COMMAND_CHANNELS.index(c) for c in controller.commands]


class EstimatorStep:
    """Kalman estimators of ``controllers`` fed from the named plant and table sensor channels."""

    def __init__(self, controllers: Sequence[H2LQGController], plant_sensor_channels: Sequence[str],
                 table_sensor_channels: Sequence[str], *, pre_run_steps: int = 0) -> None:
        if not controllers:
            raise ValueError("an estimator needs at least one controller")
        available = (*plant_sensor_channels, *table_sensor_channels)
        self.controllers = tuple(controllers)
        self._meas_idx: list[NDArray[np.intp]] = []
        self._cmd_idx: list[list[int]] = []
        for c in self.controllers:
            meas, _ = validate_against_channels(c, available, COMMAND_CHANNELS)
            self._meas_idx.append(np.asarray(meas, dtype=np.intp))
            self._cmd_idx.append(_command_index(c))
        self.kalman = [KalmanStep.from_controller(c) for c in self.controllers]
        self._offsets = [OffsetEstimator(len(c.measurements), max(pre_run_steps, 1)) for c in self.controllers]
        self.pre_run_steps = int(pre_run_steps)
        self.n_states = sum(c.n_states for c in self.controllers)
        self.state_names = tuple(f"xhat_{i}" for i in range(self.n_states))
        self._k = 0
        self._xhat = np.zeros(self.n_states)
        self._n_plant = len(plant_sensor_channels)
        self._y = np.zeros(len(available))

    def step(self, y_plant: Array, y_table: Array, u_applied_prev: Array) -> Array:
        """``xhat[k]`` (all controllers stacked) from ``y[k]`` and the applied ``u[k-1]`` (x1, x2, y)."""
        self._k += 1
        y = self._y
        y[:self._n_plant] = y_plant
        y[self._n_plant:] = y_table
        if self._k <= self.pre_run_steps:
            # pre-run window: measure the DC offsets, no estimate yet
            for est, kal, idx in zip(self._offsets, self.kalman, self._meas_idx, strict=True):
                if est.add(y[idx]):
                    kal.offset = est.offset
            return self._xhat.copy()
        i0 = 0
        for kal, m_idx, c_idx in zip(self.kalman, self._meas_idx, self._cmd_idx, strict=True):
            xhat = kal.update(y[m_idx], u_applied_prev[c_idx])
            self._xhat[i0:i0 + len(xhat)] = xhat
            i0 += len(xhat)
        return self._xhat.copy()

    def innovation_rms(self) -> list[float]:
        """RMS of the last innovation of each estimator (for /diagnostics)."""
        return [float(np.sqrt(np.mean(k.innovation ** 2))) for k in self.kalman]


class ControllerCommand:
    """Commanders of ``controllers``: full command vectors (x1, x2, y) per sample.

    mode
        'active' (u = sat(-K xhat)), 'zeroed' (u = 0) or 'open_loop' (apply ``injected``, report u_o).
    injected
        (n_steps, 3) test signal for open-loop tests, row k used at step k.
    """

    def __init__(self, controllers: Sequence[H2LQGController], *, mode: str = "active",
                 injected: Array | None = None, pre_run_steps: int = 0) -> None:
        if mode == "open_loop" and injected is None:
            raise ValueError("open-loop tests need an injected test signal")
        self.controllers = tuple(controllers)
        self.commanders = [CommanderStep.from_controller(c, mode=mode) for c in self.controllers]  # type: ignore[arg-type]
        self._cmd_idx = [_command_index(c) for c in self.controllers]
        self._x_idx: list[slice] = []
        i0 = 0
        for c in self.controllers:
            self._x_idx.append(slice(i0, i0 + c.n_states))
            i0 += c.n_states
        self.mode = mode
        self.injected = injected
        self.pre_run_steps = int(pre_run_steps)
        self._k = 0

    def step(self, k: int, xhat: Array) -> tuple[Array, Array]:
        """``(u_applied, u_computed)`` for step ``k``, each (3,) in actuator order x1, x2, y."""
        u = np.zeros(len(COMMAND_CHANNELS))
        u_comp = np.zeros(len(COMMAND_CHANNELS))
        if k < self.pre_run_steps:
            # pre-run window (rows 0 .. n_pre-1 of the signals are the quiet window)
            return u, u_comp
        for cmd, c_idx, x_sl in zip(self.commanders, self._cmd_idx, self._x_idx, strict=True):
            inj = None if self.injected is None else self.injected[k, c_idx]
            applied, computed, _ = cmd.command(xhat[x_sl], inj)
            u[c_idx] = applied
            u_comp[c_idx] = computed
        return u, u_comp

    def saturation_counts(self) -> dict[str, int]:
        """Saturated samples per actuator over the run."""
        out = {a: 0 for a in ACTUATORS}
        for cmd, c_idx in zip(self.commanders, self._cmd_idx, strict=True):
            for j, i in enumerate(c_idx):
                out[ACTUATORS[i]] += int(cmd.saturated_samples[j])
        return out

    def saturation_events(self) -> dict[str, int]:
        """Entries into saturation per actuator over the run."""
        out = {a: 0 for a in ACTUATORS}
        for cmd, c_idx in zip(self.commanders, self._cmd_idx, strict=True):
            for j, i in enumerate(c_idx):
                out[ACTUATORS[i]] += int(cmd.saturation_events[j])
        return out
