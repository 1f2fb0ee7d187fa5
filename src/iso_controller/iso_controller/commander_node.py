"""Commander node: ARCHITECTURE 3 step 4, the actuator command u[k].

Without a controller in the experiment the commander plays the prepared command
(``PreparedExperiment.commands[k]``: zero, or the open-loop actuator BLWN) and acts on step k
when it holds /plant/sensors[k]. With a controller it acts on /estimator/state[k] and publishes
the applied command (saturated -K xhat, zero, or an injected signal by mode) and the computed one.

    ros2 run iso_controller commander --ros-args -p experiment:=run/experiment.json -p record:=true
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
from rclpy.node import Node

from iso_lab import nodekit

__all__ = ["CommanderNode", "main"]


class CommanderNode(Node):
    """Publishes u[k] on /actuators/command once it holds its input of step k."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("commander", **kwargs)  # type: ignore[arg-type]
        kit = self.kit = nodekit.LoopKit(self, "commander")
        prep = kit.prep
        self.pending: dict[int, bytes] = {}
        if not prep.plant.n_u:
            self.get_logger().warning(f"configuration {prep.spec.config!r} has no actuators: nothing to command "
                                      "(pass an experiment with -p config:=zeroed or active)")
            return
        names = prep.plant.actuator_names
        self.pub_u = kit.publisher("/actuators/command")
        self.enc_u = nodekit.JointStateCodec(names).encode
        self.controller = prep.commander if nodekit.has_controller(prep) else None
        if self.controller is None:
            kit.subscribe("/plant/sensors", self._on_input)
        else:
            self.pub_c = kit.publisher("/controller/command_computed")
            self.enc_c = nodekit.JointStateCodec(names).encode
            self.dec_x = nodekit.JointStateCodec(prep.estimator.state_names).decode  # type: ignore[union-attr]
            kit.subscribe("/estimator/state", self._on_input)
        self.create_timer(0.02, self.poll)

    def _on_input(self, data: bytes) -> None:
        self.pending[self.kit.step_of(data)] = data
        self._advance()

    def _advance(self) -> None:
        if not self.kit.connected():
            return
        for k in sorted(self.pending):
            data = self.pending.pop(k)
            stamp = k * self.kit.dt_ns
            if self.controller is None:
                self.pub_u.publish(self.enc_u(stamp, self.kit.prep.commands[k]))
            else:
                u_applied, u_computed = self.controller.step(k, self.dec_x(data))
                self.pub_u.publish(self.enc_u(stamp, np.asarray(u_applied)))
                self.pub_c.publish(self.enc_c(stamp, np.asarray(u_computed)))
            if k == self.kit.last:
                self._report(k)

    def _report(self, k: int) -> None:
        """Final status: saturated samples and saturation events per actuator (for run.json)."""
        if self.controller is None:
            self.kit.status(0, "prescribed command", {"state": "completed", "step": k}, k * self.kit.dt_ns)
            return
        sat = {"samples": self.controller.saturation_counts(), "events": self.controller.saturation_events()}
        self.kit.status(1 if any(sat["samples"].values()) else 0, f"mode {self.controller.mode}",
                        {"state": "completed", "step": k, "saturation": json.dumps(sat)}, k * self.kit.dt_ns)

    def poll(self) -> float | None:
        """Start gate: hold inputs until every command subscriber is matched."""
        if self.pending:
            self._advance()
        return None if self.kit.connected() else 0.01


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``commander`` (``ros2 run iso_controller commander``)."""
    return nodekit.main(CommanderNode, "commander", args)
