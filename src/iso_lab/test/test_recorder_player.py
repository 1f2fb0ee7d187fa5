"""Recorder (raw CDR -> bag + run.json, stamp = log time) and player (paced and lock-step replay)."""

from __future__ import annotations

import json

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosbags.rosbag2 import Reader

from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, run_experiment
from iso_lab import nodekit
from iso_lab.player import PlayerNode
from iso_lab.recorder import RecorderNode
from iso_lab.testing import Probe, overrides, ros_context, spin_until


def _raw(bag_dir):
    out: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(bag_dir) as reader:
        for conn, t, data in reader.messages():
            out.setdefault(conn.topic, []).append((t, bytes(data)))
    return out


def test_recorder_keeps_every_message_raw_with_stamp_as_log_time(tmp_path):
    run_dir = tmp_path / "run"
    truth = cdr.JointStateEncoder(("a", "b"))
    sent = [truth(k * 500_000, np.array([k, -k], dtype=float)) for k in range(1, 51)]
    with ros_context() as ctx:
        rec = RecorderNode(context=ctx, parameter_overrides=overrides(output=str(run_dir), quiet_s=0.2))
        probe = Probe(ctx, publish=["/plant/truth", "/clock"])
        diag = probe.node.create_publisher(DiagnosticArray, "/diagnostics", nodekit.DIAG_QOS)
        nodes = [rec, probe.node]
        probe.wait_matched(ctx, nodes)
        spin_until(ctx, nodes, lambda: diag.get_subscription_count() > 0)
        for k, data in enumerate(sent, start=1):
            probe.publish("/plant/truth", data)
            probe.publish("/clock", cdr.encode_clock(k * 500_000))
        end = DiagnosticArray()
        end.header.stamp.nanosec = 50 * 500_000
        end.status = [DiagnosticStatus(level=b"\x00", name="isolab/plant", message="completed",
                                       values=[KeyValue(key="state", value="completed"),
                                               KeyValue(key="step", value="50")])]
        diag.publish(end)
        assert spin_until(ctx, nodes, lambda: rec.complete)
        rec.close()
        rec.destroy_node()
    raw = _raw(run_dir / "bag")
    assert raw["/plant/truth"] == [(k * 500_000, d) for k, d in enumerate(sent, start=1)]
    assert [t for t, _ in raw["/clock"]] == [k * 500_000 for k in range(1, 51)]
    info = json.loads((run_dir / "run.json").read_text())
    assert info["engine"] == "ros" and info["outcome"] == "completed" and info["steps"] == 50
    assert "/estimator/state" not in raw  # only topics with messages are in the bag


def test_player_lock_step_and_paced(tmp_path):
    run = run_experiment(ExperimentSpec(duration_s=0.01), tmp_path / "ref").run_dir
    recorded = _raw(run / "bag")["/table/acceleration"]
    with ros_context() as ctx:
        player = PlayerNode(context=ctx, parameter_overrides=overrides(
            bag=str(run), topics=["/table/acceleration"], trigger="/plant/base_reaction", lead=1))
        probe = Probe(ctx, subscribe=["/table/acceleration"], publish=["/plant/base_reaction"])
        nodes = [player, probe.node]
        assert spin_until(ctx, nodes, lambda: probe.count("/table/acceleration") == 1)
        assert not spin_until(ctx, nodes, lambda: probe.count("/table/acceleration") > 1, 0.3)
        probe.wait_matched(ctx, nodes)
        probe.publish("/plant/base_reaction", cdr.WrenchStampedEncoder("table")(2 * 500_000, (0, 0, 0), (0, 0, 0)))
        assert spin_until(ctx, nodes, lambda: probe.count("/table/acceleration") == 3)  # steps up to 2 + lead
        assert probe.received["/table/acceleration"] == [d for _, d in recorded[:3]]
        player.destroy_node()
        paced = PlayerNode(context=ctx, parameter_overrides=overrides(bag=str(run), topics=["/plant/truth"], rate=0.0,
                                                                    min_subscribers=1))
        probe2 = Probe(ctx, subscribe=["/plant/truth"])
        assert spin_until(ctx, [paced, probe2.node], lambda: probe2.count("/plant/truth") == len(recorded))
        paced.destroy_node()
