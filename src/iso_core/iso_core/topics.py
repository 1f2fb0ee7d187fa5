"""The loop topics of ARCHITECTURE.md section 4: names, message types and what they carry.

This table is the single source for topic names and types; the recorder, the in-process engine,
the nodes and the bag reader all take them from here.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LOOP_TOPICS", "TOPICS", "TopicSpec", "topic"]


@dataclass(frozen=True)
class TopicSpec:
    """One topic: ROS name, ROS 2 message type (``pkg/msg/Type``) and a one-line description."""

    name: str
    msgtype: str
    description: str
    loop: bool = True
    """True for loop topics (exactly one message per step); False for event/periodic topics."""


TOPICS: dict[str, TopicSpec] = {
    spec.name: spec
    for spec in (
        TopicSpec("/clock", "rosgraph_msgs/msg/Clock", "sim time t_k published by the plant"),
        TopicSpec("/table/acceleration", "geometry_msgs/msg/AccelStamped",
                  "achieved ground acceleration x, y [m/s^2] (truth)"),
        TopicSpec("/table/sensors", "sensor_msgs/msg/JointState",
                  "table accelerometer channels (noisy), name = channel ids, position = value"),
        TopicSpec("/table/drive", "geometry_msgs/msg/Vector3Stamped", "displacement drive x, y [m]"),
        TopicSpec("/plant/sensors", "sensor_msgs/msg/JointState",
                  "what the controller can measure (noisy, DC offset), named channels"),
        TopicSpec("/plant/truth", "sensor_msgs/msg/JointState",
                  "noise-free evaluation channels (base displacement, absolute floor accelerations, "
                  "base shear, bearing and actuator forces, strokes)"),
        TopicSpec("/plant/base_reaction", "geometry_msgs/msg/WrenchStamped",
                  "force on the table from the specimen [N, N m]"),
        TopicSpec("/actuators/command", "sensor_msgs/msg/JointState",
                  "joints x1, x2, y: position = applied displacement command [m]"),
        TopicSpec("/controller/command_computed", "sensor_msgs/msg/JointState",
                  "-K xhat before saturation (in open-loop tests the not-applied output)"),
        TopicSpec("/estimator/state", "sensor_msgs/msg/JointState", "xhat, names xhat_0..n"),
        TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                  "faults, saturation counts, innovation statistics", loop=False),
    )
}

LOOP_TOPICS: tuple[str, ...] = tuple(name for name, spec in TOPICS.items() if spec.loop)


def topic(name: str) -> TopicSpec:
    """Return the spec of topic ``name``; raise ``KeyError`` naming the known topics otherwise."""
    try:
        return TOPICS[name]
    except KeyError:
        raise KeyError(f"unknown topic {name!r}; known: {', '.join(TOPICS)}") from None
