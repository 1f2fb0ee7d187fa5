"""Table node: step 1 once connected, step k+1 answering the base reaction of step k; parameters."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, prepare
from iso_lab import nodekit
from iso_lab.testing import Probe, overrides, ros_context, spin_until
from iso_table.table_node import TableNode

SPEC = {"duration_s": 0.01, "excitation": "elcentro", "pga_g": 0.2}


def test_table_answers_base_reaction_with_next_step():
    ref = prepare(ExperimentSpec(**SPEC)).table
    with ros_context() as ctx:
        node = TableNode(context=ctx, parameter_overrides=overrides(**SPEC))
        probe = Probe(ctx, subscribe=["/table/acceleration", "/table/sensors", "/table/drive"],
                      publish=["/plant/base_reaction"])
        nodes = [node, probe.node]
        assert spin_until(ctx, nodes, lambda: probe.count("/table/acceleration") == 1)
        f_bs = np.array([123.0, -456.0, 7.5])
        probe.wait_matched(ctx, nodes)
        probe.publish("/plant/base_reaction", cdr.WrenchStampedEncoder("table")(
            500_000, (f_bs[0], f_bs[1], 0.0), (0.0, 0.0, f_bs[2])))
        assert spin_until(ctx, nodes, lambda: all(probe.count(t) == 2 for t in probe.received))
        for k, f_prev in ((1, np.zeros(3)), (2, f_bs)):
            ag, ag_meas, drive = ref.step(k, f_prev)
            acc = probe.received["/table/acceleration"][k - 1]
            assert nodekit.stamp_of(acc) == k * 500_000
            assert acc == cdr.AccelStampedEncoder("table")(k * 500_000, (ag[0], ag[1], 0.0), (0.0, 0.0, 0.0))
            codec = nodekit.JointStateCodec(("acc_table_x", "acc_table_y"))
            sens = codec.decode(probe.received["/table/sensors"][k - 1])
            np.testing.assert_array_equal(sens, ag_meas)
            np.testing.assert_array_equal(nodekit.decode_doubles(probe.received["/table/drive"][k - 1], 3)[:2], drive)
        node.destroy_node()


def test_table_rejects_bad_parameters():
    with ros_context() as ctx:
        with pytest.raises(InvalidParameterTypeException):
            TableNode(context=ctx, parameter_overrides=overrides(timeout_s=5))  # int for a double
        with pytest.raises(InvalidParameterValueException, match="out of range"):
            TableNode(context=ctx, parameter_overrides=overrides(dt=5.0))
        with pytest.raises(InvalidParameterValueException, match="not one of"):
            TableNode(context=ctx, parameter_overrides=overrides(building="three_story"))


def test_table_starts_with_no_arguments_and_guards_runtime_changes():
    with ros_context() as ctx:
        node = TableNode(context=ctx)
        assert node.kit.prep.spec == nodekit.default_spec()
        from rclpy.parameter import Parameter
        ok, read_only, bad = node.set_parameters([Parameter("timeout_s", value=2.0),
                                                  Parameter("building", value="six_story"),
                                                  Parameter("timeout_s", value=-1.0)])
        assert ok.successful and not read_only.successful and not bad.successful
        assert "read-only" in read_only.reason and "range" in bad.reason
        node.destroy_node()
