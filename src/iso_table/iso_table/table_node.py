"""Shake-table node: ARCHITECTURE 3 step 1 (drive playback, table dynamics, table sensors).

Step k needs the base reaction f_bs[k-1] (f_bs[0] = 0, so step 1 runs as soon as the graph is
connected); it publishes /table/acceleration, /table/sensors and /table/drive stamped t_k. The
math is :meth:`iso_core.sim.table_step.TableStep.step`; the experiment comes from the node's
parameters (``experiment:=spec.json`` or one parameter per ``ExperimentSpec`` field).

    ros2 run iso_table table --ros-args -p experiment:=run/experiment.json -p record:=true
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
from rclpy.node import Node

from iso_core.sim import cdr
from iso_core.sim.table_step import TABLE_SENSOR_CHANNELS
from iso_lab import nodekit

__all__ = ["TableNode", "main"]


class TableNode(Node):
    """Publishes table step k once it holds f_bs[k-1] (lock-step, one core call per step)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("table", **kwargs)  # type: ignore[arg-type]
        self.kit = nodekit.LoopKit(self, "table")
        self.table = self.kit.prep.table
        self.pub_acc = self.kit.publisher("/table/acceleration")
        self.pub_sens = self.kit.publisher("/table/sensors")
        self.pub_drive = self.kit.publisher("/table/drive")
        self.enc_acc = cdr.AccelStampedEncoder("table")
        self.enc_sens = nodekit.JointStateCodec(TABLE_SENSOR_CHANNELS).encode
        self.enc_drive = cdr.Vector3StampedEncoder("table")
        self.kit.subscribe("/plant/base_reaction", self._on_reaction)
        self.f_bs: dict[int, np.ndarray] = {0: np.zeros(3)}
        self.k = 1
        self.done = False
        self.create_timer(0.02, self.poll)

    def _on_reaction(self, data: bytes) -> None:
        # WrenchStamped: force x, y, z, torque x, y, z -> f_bs = [f_x, f_y, m_z]
        w = nodekit.decode_doubles(data, 6)
        self.f_bs[self.kit.step_of(data)] = np.array([w[0], w[1], w[5]])
        self._advance()

    def _advance(self) -> None:
        if not self.kit.connected():
            return
        while self.k <= self.kit.last and (self.k - 1) in self.f_bs:
            k, stamp = self.k, self.k * self.kit.dt_ns
            ag, ag_meas, drive = self.table.step(k, self.f_bs.pop(k - 1))
            self.pub_acc.publish(self.enc_acc(stamp, (ag[0], ag[1], 0.0), (0.0, 0.0, 0.0)))
            self.pub_sens.publish(self.enc_sens(stamp, ag_meas))
            self.pub_drive.publish(self.enc_drive(stamp, (drive[0], drive[1], 0.0)))
            self.k = k + 1
        if self.k > self.kit.last and not self.done:
            self.done = True
            self._report("completed", self.kit.last)

    def _report(self, state: str, step: int) -> None:
        t = self.table.table
        counters = {name: [int(v) for v in getattr(t, name)]
                    for name in ("stroke_hits", "drive_overtravel", "acceleration_exceedances", "velocity_exceedances")}
        self.kit.status(0, state, {"state": state, "step": step, "table_counters": json.dumps(counters)},
                        step * self.kit.dt_ns)

    def poll(self) -> float | None:
        """Start gate: publish step 1 once connected; give up after the startup timeout."""
        if not self.kit.connected():
            if self.kit.startup_expired():
                self.get_logger().error(f"graph not connected: waiting for {self.kit.waiting_for()}")
                self.kit.startup_timeout_s = float("inf")
            return 0.01
        self._advance()
        return None


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``table`` (``ros2 run iso_table table``)."""
    return nodekit.main(TableNode, "table", args)
