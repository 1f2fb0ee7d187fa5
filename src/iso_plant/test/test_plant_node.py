"""Plant node: lock-step answer to a_g[k-1] and u[k-1], safe state on a missing input, divergence abort."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message

from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, prepare
from iso_lab import nodekit
from iso_lab.testing import Probe, overrides, ros_context, spin_until
from iso_plant.plant_node import PlantNode

SPEC = {"config": "zeroed", "duration_s": 0.01}
OUT = ["/plant/sensors", "/plant/base_reaction", "/plant/truth", "/clock", "/diagnostics"]
DT_NS = 500_000


def _statuses(probe: Probe) -> list[dict[str, str]]:
    out = []
    for data in probe.received["/diagnostics"]:
        for s in deserialize_message(data, DiagnosticArray).status:
            out.append({"level": s.level[0], "message": s.message, **{kv.key: kv.value for kv in s.values}})
    return out


def _start(ctx, **params):
    node = PlantNode(context=ctx, parameter_overrides=overrides(**{**SPEC, **params}))
    probe = Probe(ctx, subscribe=OUT, publish=["/table/acceleration", "/actuators/command"])
    nodes = [node, probe.node]
    assert spin_until(ctx, nodes, lambda: probe.count("/plant/sensors") == 1)  # step 1 needs no input
    probe.wait_matched(ctx, nodes)
    return node, probe, nodes


def _inputs(probe: Probe, ag=None, u=None, k: int = 1) -> None:
    if ag is not None:
        probe.publish("/table/acceleration", cdr.AccelStampedEncoder("table")(k * DT_NS, (ag[0], ag[1], 0.0),
                                                                                   (0.0, 0.0, 0.0)))
    if u is not None:
        probe.publish("/actuators/command", cdr.JointStateEncoder(("x1", "x2", "y"))(k * DT_NS, u))


def test_plant_answers_inputs_of_step_1_with_step_2():
    ref = prepare(ExperimentSpec(**SPEC)).plant
    ag, u = np.array([0.3, -1.2]), np.array([0.0, 0.0, 1e-3])
    with ros_context() as ctx:
        node, probe, nodes = _start(ctx)
        _inputs(probe, ag=ag)
        assert not spin_until(ctx, nodes, lambda: probe.count("/plant/sensors") == 2, 0.3)  # u[1] still missing
        _inputs(probe, u=u)
        assert spin_until(ctx, nodes, lambda: all(probe.count(t) == 2 for t in OUT[:4]))
        for k, (u_prev, ag_prev) in enumerate(((np.zeros(3), np.zeros(2)), (u, ag)), start=1):
            ref.step(u_prev, ag_prev)
            y, z, f = ref.measure()
            stamp = k * DT_NS
            assert probe.received["/plant/sensors"][k - 1] == cdr.JointStateEncoder(ref.sensor_channels)(stamp, y)
            assert probe.received["/plant/truth"][k - 1] == cdr.JointStateEncoder(ref.truth_channels)(stamp, z)
            assert probe.received["/plant/base_reaction"][k - 1] == cdr.WrenchStampedEncoder("table")(
                stamp, (f[0], f[1], 0.0), (0.0, 0.0, f[2]))
            assert probe.received["/clock"][k - 1] == cdr.encode_clock(stamp)
        node.destroy_node()


def test_missing_command_applies_safe_state_and_aborts():
    with ros_context() as ctx:
        node, probe, nodes = _start(ctx, timeout_s=0.2, startup_timeout_s=0.5)
        _inputs(probe, ag=np.array([0.0, 0.5]))
        assert spin_until(ctx, nodes, lambda: any(s["state"] == "aborted" for s in _statuses(probe)), 5.0)
        final = [s for s in _statuses(probe) if s["state"] == "aborted"][-1]
        assert final["level"] == 2 and final["fault_step"] == "2" and final["safe_state"] == "zero command"
        assert "no /actuators/command for step 1" in final["message"]
        assert spin_until(ctx, nodes, lambda: probe.count("/plant/sensors") == 2)  # step 2 under zero command
        assert node.exit_code == 1
        node.destroy_node()


def test_nan_command_is_detected_as_divergence():
    with ros_context() as ctx:
        node, probe, nodes = _start(ctx)
        _inputs(probe, ag=np.zeros(2), u=np.array([np.nan, 0.0, 0.0]))
        assert spin_until(ctx, nodes, lambda: any(s["state"] == "aborted" for s in _statuses(probe)), 5.0)
        final = [s for s in _statuses(probe) if s["state"] == "aborted"][-1]
        assert final["message"].startswith("response diverged at t = 0.0010 s")
        assert nodekit.JointStateCodec(node.plant.truth_channels).decode(probe.received["/plant/truth"][1]).size
        node.destroy_node()
