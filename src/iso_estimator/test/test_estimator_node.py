"""Estimator node: xhat[k] once y[k], the table sensors[k] and u[k-1] are held; parameters."""

from __future__ import annotations

import numpy as np
import pytest

from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, prepare
from iso_core.sim.table_step import TABLE_SENSOR_CHANNELS
from iso_estimator.estimator_node import EstimatorNode
from iso_lab import nodekit
from iso_lab.testing import Probe, design_controllers, overrides, ros_context, spin_until

DT_NS = 500_000


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    paths = design_controllers("two_story", ["F1"], tmp_path_factory.mktemp("controllers"))
    return {"config": "active", "duration_s": 0.01, "controllers": paths, "pre_run_s": 0.0}


def test_estimator_answers_with_kalman_update(spec):
    prep = prepare(ExperimentSpec(**{**spec, "controllers": tuple(spec["controllers"])}))
    ref, plant = prep.estimator, prep.plant
    rng = np.random.default_rng(1)
    y = rng.normal(size=(3, len(plant.sensor_channels))) * 0.01
    yt = rng.normal(size=(3, 2)) * 0.01
    u = np.array([0.0, 0.0, 2e-4])
    with ros_context() as ctx:
        node = EstimatorNode(context=ctx, parameter_overrides=overrides(**spec))
        probe = Probe(ctx, subscribe=["/estimator/state"],
                      publish=["/plant/sensors", "/table/sensors", "/actuators/command"])
        nodes = [node, probe.node]
        probe.wait_matched(ctx, nodes)
        enc_y, enc_t = cdr.JointStateEncoder(plant.sensor_channels), cdr.JointStateEncoder(TABLE_SENSOR_CHANNELS)
        probe.publish("/plant/sensors", enc_y(DT_NS, y[1]))
        assert not spin_until(ctx, nodes, lambda: probe.count("/estimator/state") == 1, 0.3)  # table sensors missing
        probe.publish("/table/sensors", enc_t(DT_NS, yt[1]))
        assert spin_until(ctx, nodes, lambda: probe.count("/estimator/state") == 1)
        probe.publish("/plant/sensors", enc_y(2 * DT_NS, y[2]))
        probe.publish("/table/sensors", enc_t(2 * DT_NS, yt[2]))
        probe.publish("/actuators/command", cdr.JointStateEncoder(plant.actuator_names)(DT_NS, u))
        assert spin_until(ctx, nodes, lambda: probe.count("/estimator/state") == 2)
        codec = nodekit.JointStateCodec(ref.state_names)
        for k, u_prev in ((1, np.zeros(3)), (2, u)):
            xhat = ref.step(y[k], yt[k], u_prev)
            msg = probe.received["/estimator/state"][k - 1]
            assert nodekit.stamp_of(msg) == k * DT_NS
            np.testing.assert_array_equal(codec.decode(msg), xhat)
        node.destroy_node()


def test_estimator_starts_idle_without_controller_and_checks_sizes(spec):
    with ros_context() as ctx:
        idle = EstimatorNode(context=ctx)  # default experiment (passive): starts, estimates nothing
        assert not list(idle.subscriptions)
        idle.destroy_node()
        from rclpy.exceptions import InvalidParameterValueException
        with pytest.raises(InvalidParameterValueException, match="0 to 2 entries"):
            EstimatorNode(context=ctx, parameter_overrides=overrides(**{**spec, "controllers": ["a", "b", "c"]}))
