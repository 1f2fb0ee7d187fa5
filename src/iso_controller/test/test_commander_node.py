"""Commander node: prescribed command on /plant/sensors[k], sat(-K xhat) on /estimator/state[k]."""

from __future__ import annotations

import numpy as np
import pytest

from iso_controller.commander_node import CommanderNode
from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, prepare
from iso_lab import nodekit
from iso_lab.testing import Probe, design_controllers, overrides, ros_context, spin_until

DT_NS = 500_000


def test_prescribed_command_answers_plant_sensors():
    spec = {"config": "zeroed", "excitation": "none", "duration_s": 0.1, "command": "blwn",
            "command_actuators": ["x1", "y"]}
    prep = prepare(ExperimentSpec(**{**spec, "command_actuators": ("x1", "y")}))
    with ros_context() as ctx:
        node = CommanderNode(context=ctx, parameter_overrides=overrides(**spec))
        probe = Probe(ctx, subscribe=["/actuators/command"], publish=["/plant/sensors"])
        nodes = [node, probe.node]
        probe.wait_matched(ctx, nodes)
        for k in (1, 2, 3):
            probe.publish("/plant/sensors", cdr.JointStateEncoder(prep.plant.sensor_channels)(
                k * DT_NS, np.zeros(len(prep.plant.sensor_channels))))
        assert spin_until(ctx, nodes, lambda: probe.count("/actuators/command") == 3)
        codec = nodekit.JointStateCodec(("x1", "x2", "y"))
        for k in (1, 2, 3):
            np.testing.assert_array_equal(codec.decode(probe.received["/actuators/command"][k - 1]), prep.commands[k])
        assert np.any(prep.commands[1:4, 0] != 0) and np.all(prep.commands[:, 1] == 0)
        node.destroy_node()


def test_active_command_from_state_estimate(tmp_path):
    paths = design_controllers("two_story", ["F1"], tmp_path)
    spec = {"config": "active", "duration_s": 0.01, "controllers": list(paths), "pre_run_s": 0.0}
    prep = prepare(ExperimentSpec(**{**spec, "controllers": paths}))
    names = prep.estimator.state_names
    xhat = np.linspace(-1e-3, 1e-3, len(names))
    with ros_context() as ctx:
        node = CommanderNode(context=ctx, parameter_overrides=overrides(**spec, min_subscribers=1))
        probe = Probe(ctx, subscribe=["/actuators/command", "/controller/command_computed"],
                      publish=["/estimator/state"])
        nodes = [node, probe.node]
        probe.wait_matched(ctx, nodes)
        probe.publish("/estimator/state", cdr.JointStateEncoder(names)(DT_NS, xhat))
        assert spin_until(ctx, nodes, lambda: probe.count("/controller/command_computed") == 1)
        u, u_comp = prep.commander.step(1, xhat)
        codec = nodekit.JointStateCodec(("x1", "x2", "y"))
        np.testing.assert_array_equal(codec.decode(probe.received["/actuators/command"][0]), u)
        np.testing.assert_array_equal(codec.decode(probe.received["/controller/command_computed"][0]), u_comp)
        assert u_comp[2] != 0
        node.destroy_node()


def test_commander_rejects_bad_parameters():
    from rclpy.exceptions import InvalidParameterValueException
    with ros_context() as ctx:
        idle = CommanderNode(context=ctx)  # default experiment (passive): starts, commands nothing
        assert not list(idle.subscriptions)
        idle.destroy_node()
        with pytest.raises(InvalidParameterValueException, match="1 to 3 entries"):
            CommanderNode(context=ctx, parameter_overrides=overrides(config="zeroed",
                                                                     command_actuators=["x1", "x2", "y", "y"]))
        with pytest.raises(InvalidParameterValueException, match="duplicate"):
            CommanderNode(context=ctx, parameter_overrides=overrides(config="zeroed", command_actuators=["y", "y"]))
        with pytest.raises(InvalidParameterValueException, match="not one of"):
            CommanderNode(context=ctx, parameter_overrides=overrides(config="zeroed", command_actuators=["z"]))
