"""Recorder node: every loop topic and /diagnostics, raw CDR, into a run directory (bag/ + run.json).

Subscriptions are raw (``raw=True``) with the loop QoS (RELIABLE, KEEP_ALL), so every message is
kept byte for byte and written with its header stamp as the bag log time, through
:class:`iso_core.sim.bag_writer.BagWriter` (MCAP, metadata version 9, checksummed chunks). With
``experiment:=spec.json`` it writes the same ``run.json`` as the in-process engine (engine
``ros``), and fills in the outcome, counters and saturation from the nodes' final /diagnostics.
Once the plant has ended the run and every topic reached the final step (or went quiet for
``quiet_s``), it publishes ``isolab/recorder: complete``. SIGINT/SIGTERM close the bag cleanly.

    ros2 run iso_lab recorder --ros-args -p output:=runs/by_hand -p experiment:=runs/spec.json
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from iso_core.sim.bag_writer import COMPRESSIONS, DIAGNOSTICS_TOPIC, BagWriter
from iso_core.sim.engine import run_info
from iso_core.sim.rundir import prepare_run_dir, write_run_json
from iso_core.topics import TOPICS
from iso_lab import nodekit

__all__ = ["RecorderNode", "main"]


class RecorderNode(Node):
    """Writes every received message; reports completion once the run has ended and the topics are in."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("recorder", **kwargs)  # type: ignore[arg-type]
        p = nodekit.Params(self)
        out = p.declare("output", "", "run directory to create; '' = runs/record-<time>", read_only=True)
        overwrite = p.declare("overwrite", False, "replace an existing run directory", read_only=True)
        compression = p.declare("compression", "zstd", "MCAP chunk compression", read_only=True,
                                choices=COMPRESSIONS)
        spec = p.declare("experiment", "", "ExperimentSpec JSON: write the full run.json", read_only=True)
        self.batch_s = p.declare("batch_s", 0.002, "pause after each drain so messages are taken in batches [s]",
                                 range=(0.0, 0.1))
        self.quiet_s = p.declare("quiet_s", 3.0, "after the run ended: silence that counts as complete [s]",
                                 range=(0.01, 60.0))
        topics = p.declare("topics", list(TOPICS), "topics to record", read_only=True, choices=list(TOPICS),
                           size=(1, len(TOPICS)))
        self.run_dir = _run_dir(Path(out or time.strftime("runs/record-%Y%m%d-%H%M%S")), overwrite)
        if spec:
            prep = nodekit.load_prepared(spec)
            self.info = run_info(prep, int(round(prep.spec.dt * 1e9)))
            # final statuses to wait for: every loop node that reports one (DDS may deliver them late)
            self.finals = {f"isolab/{n}" for n in nodekit.loop_nodes(prep)}
        else:
            self.info = {"software": {"name": "isolab"}, "outcome": "running", "reason": "",
                         "started_unix": time.time()}
            self.finals = {"isolab/plant"}
        self.info.update(engine="ros", recorder={"topics": topics})
        write_run_json(self.run_dir, self.info)
        self.bag = BagWriter(self.run_dir / "bag", compression=compression)
        self.bag.open()
        self.counts: dict[str, int] = {}
        self.last_stamp: dict[str, int] = {}
        self.final: dict[str, dict[str, str]] = {}
        self.t_last = time.monotonic()
        self.complete = False
        self.end_stamp = 0
        self.cpu_start = time.process_time()
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, nodekit.DIAG_QOS)
        for name in topics:
            qos = nodekit.DIAG_QOS if name == DIAGNOSTICS_TOPIC else nodekit.LOOP_QOS
            self.create_subscription(nodekit.msg_class(TOPICS[name].msgtype), name, self._writer(name), qos, raw=True)
        self.create_timer(0.1, self.poll)
        self.get_logger().info(f"recording {len(topics)} topics to {self.run_dir}")

    def _writer(self, name: str) -> Callable[[bytes], None]:
        writers: list[Callable[[int, bytes], None]] = []

        def on_message(data: bytes) -> None:
            stamp = nodekit.stamp_of(data)
            if not writers:  # register the topic with its first message (no empty topics in the bag)
                writers.append(self.bag.raw_writer(name))
                if not self.counts:
                    self.cpu_start = time.process_time()
            writers[0](stamp, data)
            self.counts[name] = self.counts.get(name, 0) + 1
            self.last_stamp[name] = stamp
            self.t_last = time.monotonic()
            if name == DIAGNOSTICS_TOPIC:
                self._on_diagnostics(data)
        return on_message

    def _on_diagnostics(self, data: bytes) -> None:
        msg = deserialize_message(data, DiagnosticArray)
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if values.get("state") in ("completed", "aborted"):
                self.final[status.name] = {"message": status.message, **values}
                if status.name == "isolab/plant":
                    self.end_stamp = nodekit.stamp_of(data)

    def poll(self) -> None:
        """Publish ``complete`` once the plant ended and every topic reached its last step (or went quiet)."""
        if self.complete or not ({"isolab/plant", "isolab/harness"} & set(self.final)):
            return
        caught_up = all(s >= self.end_stamp for t, s in self.last_stamp.items() if t != DIAGNOSTICS_TOPIC)
        if self.final.get("isolab/plant", {}).get("state") == "completed":
            caught_up &= self.finals <= set(self.final)
        if caught_up or time.monotonic() - self.t_last > self.quiet_s:
            self.complete = True
            self._update_info()
            self.info["recorder"]["complete"] = True
            write_run_json(self.run_dir, self.info)  # also tells the harness without DDS
            msg = DiagnosticArray()
            msg.status = [DiagnosticStatus(level=b"\x00", name="isolab/recorder", message="complete",
                                           values=[KeyValue(key="state", value="complete"),
                                                   KeyValue(key="messages", value=json.dumps(self.counts))])]
            self.pub_diag.publish(msg)
            self.get_logger().info(f"complete: {sum(self.counts.values())} messages")

    def _update_info(self) -> None:
        info = self.info
        plant = self.final.get("isolab/plant", {})
        if plant:
            info.update(outcome=plant["state"], reason="" if plant["state"] == "completed" else plant["message"],
                        steps=int(plant.get("step", 0)), counters=json.loads(plant.get("counters", "{}")))
            types: dict[str, Callable[[str], object]] = {
                "fault_step": int, "safe_state": str, "missed_deadlines": int, "realtime": lambda v: v == "True",
                "loop_s": float, "loop_steps": int}
            for key, cast in types.items():
                if key in plant:
                    info.setdefault("ros", {})[key] = cast(plant[key])
        harness = self.final.get("isolab/harness")
        if harness:
            info.update(outcome="aborted", reason=harness["message"])
        table = self.final.get("isolab/table", {})
        if "table_counters" in table:
            info["table_counters"] = json.loads(table["table_counters"])
        commander = self.final.get("isolab/commander", {})
        if "saturation" in commander:
            info["saturation"] = json.loads(commander["saturation"])
        info["recorded_messages"] = dict(self.counts)
        cpu = {name.split("/")[1]: float(v["loop_cpu_s"]) for name, v in self.final.items() if "loop_cpu_s" in v}
        cpu["recorder"] = round(time.process_time() - self.cpu_start, 4)
        info.setdefault("ros", {})["loop_cpu_s"] = cpu
        info["ros"]["scheduling"] = {name.split("/")[1]: v["scheduling"] for name, v in self.final.items()
                                     if "scheduling" in v}

    def close(self) -> None:
        """Finalise the bag and run.json (also on SIGINT/SIGTERM)."""
        if self.bag.is_open:
            self.bag.close()
            if not self.complete:
                self._update_info()
                if "isolab/plant" not in self.final:
                    self.info.update(outcome="aborted", reason="recording stopped before the run ended")
            self.info["recorded_messages"] = dict(self.counts)
            write_run_json(self.run_dir, self.info)


def _run_dir(out: Path, overwrite: bool) -> Path:
    """Use ``out`` unless it holds a run already (run.json or bag/); other files (logs) are kept."""
    if (out / "run.json").exists() or (out / "bag").exists():
        if not overwrite:
            raise FileExistsError(f"{out} already holds a run; choose another output or pass overwrite:=true")
        return prepare_run_dir(out, overwrite=True)
    out.mkdir(parents=True, exist_ok=True)
    return out


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``recorder`` (``ros2 run iso_lab recorder``)."""
    return nodekit.main(RecorderNode, "recorder", args)
