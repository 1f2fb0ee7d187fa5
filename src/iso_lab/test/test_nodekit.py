"""Node plumbing: example params files load, experiment files round-trip, codecs, topology."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, prepare
from iso_lab import nodekit
from iso_lab.testing import design_controllers, overrides, ros_context

SRC = Path(__file__).resolve().parents[2]


def test_example_params_files_load_into_their_nodes(tmp_path):
    from iso_controller.commander_node import CommanderNode
    from iso_estimator.estimator_node import EstimatorNode
    from iso_lab.recorder import RecorderNode
    from iso_plant.plant_node import PlantNode
    from iso_table.table_node import TableNode
    ctrl = design_controllers("two_story", ["F1"], tmp_path)
    cases = [("iso_table/config/table.yaml", TableNode, {}, {"config": "passive"}),
             ("iso_plant/config/plant.yaml", PlantNode, {}, {"config": "zeroed"}),
             ("iso_controller/config/commander.yaml", CommanderNode, {}, {"command": "blwn"}),
             ("iso_estimator/config/estimator.yaml", EstimatorNode, {"controllers": list(ctrl)}, {"config": "active"}),
             ("iso_lab/config/recorder.yaml", RecorderNode, {"output": str(tmp_path / "rec")}, {"compression": "zstd"})]
    for path, cls, extra, expect in cases:
        with ros_context(["--ros-args", "--params-file", str(SRC / path)]) as ctx:
            node = cls(context=ctx, parameter_overrides=overrides(**extra))
            for name, value in expect.items():
                assert node.get_parameter(name).value == value, (path, name)
            getattr(node, "close", lambda: None)()
            node.destroy_node()


def test_spec_file_round_trip_and_errors(tmp_path):
    spec = ExperimentSpec(building="six_story", config="zeroed", direction="xy", command_actuators=("x1", "y"))
    path = nodekit.write_spec(spec, tmp_path / "experiment.json")
    assert nodekit.load_spec(path) == spec
    (tmp_path / "bad.json").write_text('{"building": "two_story", "colour": "red"}')
    with pytest.raises(nodekit.ConfigError, match="unknown keys"):
        nodekit.load_spec(tmp_path / "bad.json")
    with ros_context() as ctx:
        from iso_table.table_node import TableNode
        node = TableNode(context=ctx, parameter_overrides=overrides(experiment=str(path), seed=3))
        assert node.kit.prep.spec.building == "six_story" and node.kit.prep.spec.seed == 3  # -p wins over the file
        node.destroy_node()
        with pytest.raises(nodekit.ConfigError, match="bad experiment"):
            TableNode(context=ctx, parameter_overrides=overrides(excitation="no_such_record"))


def test_joint_state_codec_fast_path_and_foreign_layout():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    codec = nodekit.JointStateCodec(("a", "b", "c"))
    data = codec.encode(123, np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(codec.decode(data), [1.0, 2.0, 3.0])
    assert nodekit.stamp_of(data) == 123
    foreign = JointState(name=["c", "a", "b"], position=[3.0, 1.0, 2.0], velocity=[0.0, 0.0, 0.0])
    np.testing.assert_array_equal(codec.decode(serialize_message(foreign)), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="lacks channels"):
        codec.decode(serialize_message(JointState(name=["a"], position=[1.0])))
    from rclpy.serialization import deserialize_message
    back = deserialize_message(data, JointState)  # rclpy reads our bytes (its own leave padding unset)
    assert list(back.name) == ["a", "b", "c"] and list(back.position) == [1.0, 2.0, 3.0]
    assert back.header.stamp.nanosec == 123 and not back.velocity


def test_topology_of_passive_zeroed_and_active(tmp_path):
    passive = prepare(ExperimentSpec(duration_s=0.01))
    zeroed = prepare(ExperimentSpec(config="zeroed", duration_s=0.01))
    active = prepare(ExperimentSpec(config="active", duration_s=0.01,
                                    controllers=design_controllers("two_story", ["F1"], tmp_path)))
    assert nodekit.loop_nodes(passive) == ("table", "plant")
    assert nodekit.loop_nodes(zeroed) == ("table", "plant", "commander")
    assert nodekit.loop_nodes(active) == ("table", "plant", "commander", "estimator")
    assert nodekit.expected_subscribers("/plant/sensors", zeroed, record=True) == 2  # commander + recorder
    assert nodekit.expected_subscribers("/actuators/command", active, record=True) == 3
    assert nodekit.expected_subscribers("/plant/truth", passive, record=False) == 0
    wrench = cdr.WrenchStampedEncoder("t")(1, (1, 2, 3), (4, 5, 6))
    assert nodekit.decode_doubles(wrench, 6).tolist() == [1, 2, 3, 4, 5, 6]


def _spin_with_callback(action) -> BaseException | None:
    """Spin a node whose subscription callback runs ``action(context, publisher)``; what spin raised."""
    import threading

    from rclpy.node import Node
    with ros_context() as ctx:
        node = Node("spun", context=ctx)
        pub = node.create_publisher(nodekit.msg_class("rosgraph_msgs/msg/Clock"), "/clock", nodekit.LOOP_QOS)
        node.create_subscription(nodekit.msg_class("rosgraph_msgs/msg/Clock"), "/clock",
                                 lambda data: action(ctx, pub), nodekit.LOOP_QOS, raw=True)
        threading.Timer(0.5, lambda: pub.publish(cdr.encode_clock(1))).start()
        try:
            nodekit.spin(node)
        except BaseException as exc:
            return exc
        finally:
            node.destroy_node()
    return None


def test_spin_treats_a_publish_failing_after_sigint_as_a_clean_stop():
    """SIGINT during a callback: rclpy shuts the context down, the callback's publish fails; the node
    must stop as on any SIGINT (ExternalShutdownException -> exit code 0), not crash."""
    from rclpy.executors import ExternalShutdownException

    def shutdown_then_publish(ctx, pub):
        ctx.try_shutdown()
        pub.publish(cdr.encode_clock(2))

    assert isinstance(_spin_with_callback(shutdown_then_publish), ExternalShutdownException)


def test_spin_still_raises_a_callback_error_while_running():
    def fail(ctx, pub):
        raise ValueError("bad step")

    exc = _spin_with_callback(fail)
    assert isinstance(exc, ValueError) and str(exc) == "bad step"
