"""Player node: publish a recorded bag's topics again, byte for byte.

Two modes:

* paced (``trigger:=''``, default): every message at its recorded stamp, divided by ``rate``
  (``rate:=0.0`` = as fast as possible);
* lock-step source (``trigger:=TOPIC``): the player stands in for a loop node and publishes the
  messages of step k+``lead`` once it holds ``TOPIC`` of step k (nothing of the trigger at the start
  counts as step 0). Examples: replay the ground motion into a live plant
  (``topics:=['/table/acceleration','/table/sensors','/table/drive'] trigger:=/plant/base_reaction``)
  or re-run an estimator offline on recorded data
  (``topics:=['/plant/sensors','/table/sensors','/actuators/command'] trigger:=/estimator/state``).

Publishing starts when every publisher has ``min_subscribers`` matched subscriptions (default: 1 in
lock-step mode, so nothing is lost; 0 when paced, like ``ros2 bag play``).

    ros2 run iso_lab player --ros-args -p bag:=runs/elc_passive -p rate:=1.0
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence

from rclpy.node import Node

from iso_core.analysis.bag_reader import resolve_bag_dir
from iso_core.sim.rundir import read_run_json
from iso_core.topics import LOOP_TOPICS, TOPICS
from iso_lab import nodekit

__all__ = ["PlayerNode", "main"]


class PlayerNode(Node):
    """Publishes the recorded messages of ``topics``, paced by their stamps or by a trigger topic."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("player", **kwargs)  # type: ignore[arg-type]
        p = nodekit.Params(self)
        bag = p.declare("bag", "", "bag directory or run directory to play", read_only=True)
        topics = p.declare("topics", list(LOOP_TOPICS), "topics to publish", read_only=True, choices=list(TOPICS),
                           size=(1, len(TOPICS)))
        self.trigger = p.declare("trigger", "", "lock-step: publish step k+lead when this topic's step k arrived; "
                                 "'' = paced by the recorded stamps", read_only=True, choices=["", *LOOP_TOPICS])
        self.lead = p.declare("lead", 1, "lock-step: steps published ahead of the trigger", range=(0, 1000),
                              read_only=True)
        self.rate = p.declare("rate", 1.0, "paced: speed factor (0 = as fast as possible)", range=(0.0, 1000.0))
        self.min_subscribers = p.declare("min_subscribers", -1, "matched subscribers per topic before playing; "
                                         "-1 = 1 in lock-step, 0 when paced", range=(-1, 64), read_only=True)
        if self.min_subscribers < 0:
            self.min_subscribers = 1 if self.trigger else 0
        if not bag:
            raise nodekit.ConfigError("no bag to play: pass -p bag:=RUN_DIR (a run directory or its bag/)")
        self.messages, self.dt_ns = _load(bag, topics)
        self.pubs = {t: self.create_publisher(nodekit.msg_class(TOPICS[t].msgtype), t, nodekit.LOOP_QOS)
                     for t in topics}
        self.allowed = self.lead * self.dt_ns
        if self.trigger:
            self.create_subscription(nodekit.msg_class(TOPICS[self.trigger].msgtype), self.trigger, self._on_trigger,
                                     nodekit.LOOP_QOS, raw=True)
        self.i, self.t0, self.started, self.done = 0, 0.0, False, False
        self.create_timer(0.05, self.poll)
        self.get_logger().info(f"{len(self.messages)} messages of {len(topics)} topics from {bag}")

    def _on_trigger(self, data: bytes) -> None:
        self.allowed = max(self.allowed, nodekit.stamp_of(data) + self.lead * self.dt_ns)
        if self.started:
            self._publish(float("inf"))

    def _publish(self, now_stamp: float) -> None:
        """Publish every pending message with stamp <= min(now_stamp, allowed)."""
        limit = min(now_stamp, self.allowed) if self.trigger else now_stamp
        while self.i < len(self.messages) and self.messages[self.i][0] <= limit:
            stamp, name, data = self.messages[self.i]
            self.pubs[name].publish(data)
            self.i += 1
        if self.i == len(self.messages) and not self.done:
            self.done = True
            self.get_logger().info("played every message")

    def poll(self) -> float | None:
        """Start gate and pacing (called by the spin and a 20 Hz timer)."""
        if not self.started:
            if any(pub.get_subscription_count() < self.min_subscribers for pub in self.pubs.values()):
                return 0.01
            self.started, self.t0 = True, time.monotonic()
        if self.done:
            return None
        if self.trigger or self.rate == 0.0:
            self._publish(float("inf"))
            return None
        now_stamp = (time.monotonic() - self.t0) * self.rate * 1e9
        self._publish(now_stamp)
        if self.i < len(self.messages):
            return max(0.0, (self.messages[self.i][0] - now_stamp) / (self.rate * 1e9))
        return None


def _load(path: str, topics: Sequence[str]) -> tuple[list[tuple[int, str, bytes]], int]:
    """Raw messages of ``topics`` sorted by (stamp, topic order) and the loop period [ns]."""
    from rosbags.rosbag2 import Reader
    bag_dir = resolve_bag_dir(path)
    order = {t: i for i, t in enumerate(topics)}
    out: list[tuple[int, int, str, bytes]] = []
    with Reader(bag_dir) as reader:
        conns = [c for c in reader.connections if c.topic in order]
        for conn, _, raw in reader.messages(connections=conns):
            data = bytes(raw)
            out.append((nodekit.stamp_of(data), order[conn.topic], conn.topic, data))
    out.sort(key=lambda m: (m[0], m[1]))
    try:
        dt_ns = int(read_run_json(bag_dir.parent)["dt_ns"])
    except (FileNotFoundError, ValueError, KeyError):
        stamps = sorted({m[0] for m in out})
        dt_ns = min((b - a for a, b in itertools.pairwise(stamps)), default=1)
    return [(s, t, d) for s, _, t, d in out], dt_ns


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``player`` (``ros2 run iso_lab player``)."""
    return nodekit.main(PlayerNode, "player", args)
