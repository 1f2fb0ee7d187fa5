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


_SCHEDULING_PROBE = r"""
import os, sys, threading
from iso_lab.nodekit import set_fifo_priority
if sys.argv[1] == "drop":  # lose root's CAP_SYS_NICE: the request must be refused
    os.setgid(65534); os.setuid(65534)
stop = threading.Event()
worker = threading.Thread(target=stop.wait); worker.start()
print(set_fifo_priority(int(sys.argv[2])))
print(sorted({(os.sched_getscheduler(int(t)), os.sched_getparam(int(t)).sched_priority)
              for t in os.listdir("/proc/self/task")}))
later = threading.Thread(target=lambda: print(os.sched_getscheduler(0))); later.start(); later.join()
stop.set(); worker.join()
"""


def _probe_scheduling(mode: str, priority: int) -> list[str]:
    import os
    import subprocess
    import sys
    if mode == "drop" and os.geteuid() != 0:
        mode = "keep"  # an unprivileged user is refused anyway (unless it has an rtprio limit)
    out = subprocess.run([sys.executable, "-c", _SCHEDULING_PROBE, mode, str(priority)], capture_output=True,
                         text=True, timeout=60, check=True)
    return out.stdout.splitlines()


def test_set_fifo_priority_covers_every_thread_or_reports_the_refusal():
    """In a child process (never the test process): all threads, and threads created later, get SCHED_FIFO."""
    import os

    from iso_lab.harness import fifo_permitted
    if fifo_permitted(40):
        result, policies, later = _probe_scheduling("keep", 40)
        assert result == "SCHED_FIFO 40"
        assert policies == f"[({os.SCHED_FIFO}, 40)]" and later == str(os.SCHED_FIFO)
    refused, policies, later = _probe_scheduling("drop", 40)
    if refused.startswith("normal (SCHED_FIFO 40 refused: "):
        assert policies == f"[({os.SCHED_OTHER}, 0)]" and later == str(os.SCHED_OTHER)
    else:  # an unprivileged user with an rtprio limit of 40 or more
        assert refused == "SCHED_FIFO 40" and fifo_permitted(40)
    assert _probe_scheduling("keep", 0)[:2] == ["normal", f"[({os.SCHED_OTHER}, 0)]"]
    with pytest.raises(ValueError, match="0 to 98"):
        nodekit.set_fifo_priority(99)


def test_rt_priority_parameter_is_range_checked_and_read_only():
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.parameter import Parameter

    from iso_table.table_node import TableNode
    with ros_context() as ctx:
        with pytest.raises(InvalidParameterValueException, match="out of range"):
            TableNode(context=ctx, parameter_overrides=overrides(rt_priority=99))
        node = TableNode(context=ctx)  # 0: the test process keeps its scheduling
        assert node.kit.scheduling == "normal"
        result = node.set_parameters([Parameter("rt_priority", value=10)])[0]
        assert not result.successful and "read-only" in result.reason
        node.destroy_node()


def test_nodes_load_the_isolab_fastdds_profile_unless_another_is_chosen():
    import xml.etree.ElementTree as ET
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(nodekit.FASTDDS_PROFILE).getroot()
    writer = root.find("f:profiles/f:data_writer", ns)
    assert writer is not None and writer.get("is_default_profile") == "true"
    assert writer.findtext("f:times/f:nackSupressionDuration/f:nanosec", namespaces=ns) == "10000000"
    assert writer.findtext("f:times/f:heartbeatPeriod/f:nanosec", namespaces=ns) == "100000000"
    assert writer.findtext("f:qos/f:reliability/f:max_blocking_time/f:sec", namespaces=ns) == "10"
    shm = [t for t in root.iterfind("f:profiles/f:transport_descriptors/f:transport_descriptor", ns)
           if t.findtext("f:type", namespaces=ns) == "SHM"]
    assert len(shm) == 1 and int(shm[0].findtext("f:port_queue_capacity", namespaces=ns) or 0) > 512
    participant = root.find("f:profiles/f:participant", ns)
    assert participant is not None and participant.get("is_default_profile") == "true"
    used = {t.text for t in participant.iterfind("f:rtps/f:userTransports/f:transport_id", ns)}
    assert used == {t.findtext("f:transport_id", namespaces=ns)
                    for t in root.iterfind("f:profiles/f:transport_descriptors/f:transport_descriptor", ns)}
    env: dict[str, str] = {}
    assert nodekit.use_fastdds_profile(env) == str(nodekit.FASTDDS_PROFILE) == env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    mine = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/my/profile.xml"}
    assert nodekit.use_fastdds_profile(mine) == "/my/profile.xml"
    assert "fastdds_profile.xml" in (SRC / "iso_lab" / "setup.py").read_text()  # installed with the package
