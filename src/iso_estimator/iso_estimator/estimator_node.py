"""Estimator node: ARCHITECTURE 3 step 3, the Kalman estimate xhat[k].

Step k needs /plant/sensors[k], /table/sensors[k] and the APPLIED command /actuators/command[k-1]
(zero at k = 1); it publishes /estimator/state (``xhat_0..n``) stamped t_k. The math is
:class:`iso_core.sim.controller_step.EstimatorStep` (DC-offset removal in the pre-run window, then
the Kalman update of every controller of the experiment).

    ros2 run iso_estimator estimator --ros-args -p experiment:=run/experiment.json -p record:=true
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence

import numpy as np
from rclpy.node import Node

from iso_core.sim.table_step import TABLE_SENSOR_CHANNELS
from iso_lab import nodekit

__all__ = ["EstimatorNode", "main"]


class EstimatorNode(Node):
    """Publishes xhat[k] once it holds y[k], the table sensors[k] and u[k-1]."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("estimator", **kwargs)  # type: ignore[arg-type]
        kit = self.kit = nodekit.LoopKit(self, "estimator")
        self.inbox: tuple[dict[int, np.ndarray], ...] = ({}, {}, {})
        self.k = 1
        if kit.prep.estimator is None:
            self.get_logger().warning("the experiment has no controller: nothing to estimate (pass an experiment "
                                      "with -p config:=active -p controllers:=\"['F1.json']\")")
            return
        self.estimator = kit.prep.estimator
        plant = kit.prep.plant
        self.pub_x = kit.publisher("/estimator/state")
        self.enc_x = nodekit.JointStateCodec(self.estimator.state_names).encode
        decoders = (nodekit.JointStateCodec(plant.sensor_channels).decode,
                    nodekit.JointStateCodec(TABLE_SENSOR_CHANNELS).decode,
                    nodekit.JointStateCodec(plant.actuator_names).decode)
        self.inbox[2][0] = np.zeros(plant.n_u)
        for topic, decode, inbox in zip(("/plant/sensors", "/table/sensors", "/actuators/command"), decoders,
                                        self.inbox, strict=True):
            kit.subscribe(topic, self._receiver(decode, inbox))
        self.create_timer(0.02, self.poll)

    def _receiver(self, decode: Callable[[bytes], np.ndarray],
                  inbox: dict[int, np.ndarray]) -> Callable[[bytes], None]:
        def receive(data: bytes) -> None:
            inbox[self.kit.step_of(data)] = decode(data)
            self._advance()
        return receive

    def _advance(self) -> None:
        y, y_table, u = self.inbox
        while self.k in y and self.k in y_table and (self.k - 1) in u and self.kit.connected():
            k = self.k
            xhat = self.estimator.step(y.pop(k), y_table.pop(k), u.pop(k - 1))
            self.pub_x.publish(self.enc_x(k * self.kit.dt_ns, xhat))
            self.k = k + 1
            if k == self.kit.last:
                rms = {f"innovation_rms_{i}": f"{v:.6g}" for i, v in enumerate(self.estimator.innovation_rms())}
                self.kit.status(0, "completed", {"state": "completed", "step": k, "innovation": json.dumps(rms)},
                                k * self.kit.dt_ns)

    def poll(self) -> float | None:
        """Start gate: hold inputs until every state subscriber is matched."""
        self._advance()
        return None if self.kit.connected() else 0.01


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``estimator`` (``ros2 run iso_estimator estimator``)."""
    return nodekit.main(EstimatorNode, "estimator", args)
