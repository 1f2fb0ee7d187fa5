"""System tests: the separate-process ROS 2 graph (launch-free harness) against the in-process engine.

Every run goes through :func:`iso_lab.harness.run_ros`: recorder, table, plant, commander and
estimator as separate processes (console scripts, as ``ros2 run`` starts them) in private domains.
The bags must equal the in-process reference bit for bit on every loop topic (raw CDR bytes and
log times); faults must end the run aborted with the safe state applied and the bag readable.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader

from iso_core.analysis.bag_reader import read_bag
from iso_core.sim.engine import ExperimentSpec, run_experiment
from iso_core.topics import LOOP_TOPICS
from iso_lab.harness import CRITICAL_PATH_PRIORITIES, GraphProcess, executable, fifo_permitted, ros_env, run_ros
from iso_lab.testing import Probe, design_controllers, ros_context, spin_until

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    out = tmp_path_factory.mktemp("controllers")
    return {"two_story": design_controllers("two_story", ["F1"], out),
            "six_story": design_controllers("six_story", ["F_x", "F_y"], out)}


def _raw(run_dir: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(run_dir / "bag") as reader:
        for conn, t, data in reader.messages():
            out.setdefault(conn.topic, []).append((t, bytes(data)))
    return out


def _assert_identical(ros_dir: Path, ref_dir: Path) -> None:
    ros, ref = _raw(ros_dir), _raw(ref_dir)
    loop = sorted(t for t in set(ros) | set(ref) if t in LOOP_TOPICS)
    assert loop and loop == sorted(t for t in ref if t in LOOP_TOPICS)
    for name in loop:
        assert len(ros.get(name, [])) == len(ref[name]), name
        assert ros[name] == ref[name], f"{name} differs from the in-process run"


def _run_both(spec: ExperimentSpec, tmp: Path, name: str) -> tuple[Path, dict]:
    result = run_ros(spec, tmp / f"{name}_ros")
    assert result.outcome == "completed", result.reason
    ref = run_experiment(spec, tmp / f"{name}_inproc")
    _assert_identical(result.run_dir, ref.run_dir)
    info = json.loads((result.run_dir / "run.json").read_text())
    assert info["engine"] == "ros" and info["bag_check"]["ok"] and info["steps"] == ref.steps
    assert info["counters"] == json.loads((ref.run_dir / "run.json").read_text())["counters"]
    return result.run_dir, info


def test_passive_and_zeroed_runs_in_parallel_equal_the_inproc_runs(tmp_path):
    specs = {"passive": ExperimentSpec(config="passive", duration_s=2.0, pga_g=0.2),
             "zeroed": ExperimentSpec(config="zeroed", duration_s=2.0, pga_g=0.2)}
    with ThreadPoolExecutor(2) as pool:  # two graphs at once: private domains, no crosstalk
        futures = {n: pool.submit(run_ros, s, tmp_path / f"{n}_ros") for n, s in specs.items()}
        results = {n: f.result() for n, f in futures.items()}
    domains = set()
    for name, spec in specs.items():
        assert results[name].outcome == "completed", results[name].reason
        ref = run_experiment(spec, tmp_path / f"{name}_inproc")
        _assert_identical(results[name].run_dir, ref.run_dir)
        info = json.loads((results[name].run_dir / "run.json").read_text())
        nodes = {"recorder", "table", "plant"} | ({"commander"} if name == "zeroed" else set())
        assert set(info["ros"]["nodes"]) == nodes
        assert all(n["exit_code"] == 0 for n in info["ros"]["nodes"].values())
        domains.add(info["ros"]["domain_id"])
    assert len(domains) == 2


def test_active_two_story_run_equals_the_inproc_run_and_replays_offline(tmp_path, controllers):
    spec = ExperimentSpec(config="active", duration_s=2.0, pga_g=0.2, controllers=controllers["two_story"])
    run_dir, info = _run_both(spec, tmp_path, "active")
    assert set(info["ros"]["nodes"]) == {"recorder", "table", "plant", "commander", "estimator"}
    # default scheduling: the critical path under SCHED_FIFO when permitted (the data above are unchanged)
    fifo = {n: f"SCHED_FIFO {p}" for n, p in CRITICAL_PATH_PRIORITIES.items()}
    assert info["ros"]["scheduling"] == {**(fifo if fifo_permitted() else dict.fromkeys(fifo, "normal")),
                                         "table": "normal"}
    assert "samples" in info["saturation"]
    recorded = [d for _, d in _raw(run_dir)["/estimator/state"]]
    assert len(recorded) == info["steps"]
    # re-run the estimator offline: the player feeds it the recorded inputs in lock-step
    with ros_context() as ctx:
        probe = Probe(ctx, subscribe=["/estimator/state"])
        env = ros_env(ctx.get_domain_id())
        procs = [GraphProcess("estimator", [str(executable("iso_estimator", "estimator")), "--ros-args", "-p",
                                            f"experiment:={run_dir / 'experiment.json'}", "-p", "min_subscribers:=2"],
                              tmp_path / "est.log"),  # the player's trigger and the probe
                 GraphProcess("player", [str(executable("iso_lab", "player")), "--ros-args", "-p", f"bag:={run_dir}",
                                         "-p", "topics:=['/plant/sensors','/table/sensors','/actuators/command']",
                                         "-p", "trigger:=/estimator/state"], tmp_path / "player.log")]
        try:
            for p in procs:
                p.start(env)
            done = spin_until(ctx, [probe.node], lambda: probe.count("/estimator/state") >= len(recorded), 120.0)
        finally:
            for p in procs:
                p.stop()
        assert done, (procs[0].last_line(), procs[1].last_line())
    assert probe.received["/estimator/state"][:len(recorded)] == recorded  # bit for bit, offline


def test_six_story_bidirectional_active_run_equals_the_inproc_run(tmp_path, controllers):
    spec = ExperimentSpec(building="six_story", config="active", direction="xy", duration_s=2.0, pga_g=0.1,
                          controllers=controllers["six_story"])
    run_dir, _ = _run_both(spec, tmp_path, "six")
    bag = read_bag(run_dir)
    assert set(bag.topic("/actuators/command").names) == {"x1", "x2", "y"}
    assert abs(bag.channel("/table/acceleration", "linear.x")).max() > 0  # bi-directional


def test_sched_fifo_on_the_critical_path_reaches_every_thread_and_never_changes_the_data(tmp_path):
    spec = ExperimentSpec(config="zeroed", duration_s=1.0, pga_g=0.2)
    policies: dict[str, set[int]] = {}

    def look(procs: dict[str, GraphProcess]) -> None:
        for name, p in procs.items():
            assert p.proc is not None
            policies[name] = {os.sched_getscheduler(int(t)) for t in os.listdir(f"/proc/{p.proc.pid}/task")}

    fifo = run_ros(spec, tmp_path / "fifo", rt=True, on_started=look)
    normal = run_ros(spec, tmp_path / "normal", rt=False)
    assert fifo.outcome == normal.outcome == "completed", (fifo.reason, normal.reason)
    _assert_identical(fifo.run_dir, normal.run_dir)
    got = {n: json.loads((r.run_dir / "run.json").read_text())["ros"]["scheduling"]
           for n, r in (("fifo", fifo), ("normal", normal))}
    assert got["normal"] == {"plant": "normal", "commander": "normal", "table": "normal"}
    if fifo_permitted():
        assert got["fifo"] == {"plant": "SCHED_FIFO 30", "commander": "SCHED_FIFO 25", "table": "normal"}
        assert policies["plant"] == policies["commander"] == {os.SCHED_FIFO}
        assert policies["table"] == policies["recorder"] == {os.SCHED_OTHER}
    else:  # refused: the run still completes, and run.json says why
        assert got["fifo"]["plant"].startswith("normal (SCHED_FIFO 30 refused: ")


def test_a_fast_15_s_passive_run_never_fills_a_writers_history(tmp_path):
    """About 30,000 steps at 2,000-3,500 steps/s, faster than the recorder writes: backpressure, no failure.

    With Fast DDS's defaults for the profile's deep shared-memory segment, the writers' KEEP_ALL
    histories reached 5,000 unacknowledged samples (3 s heartbeat, then the recorder lagging) and a
    publish failed after the default 100 ms max_blocking_time; the profile's 100 ms heartbeat and
    10 s max_blocking_time make the loop wait for the recorder instead.
    """
    result = run_ros(ExperimentSpec(config="passive", duration_s=15.0, pga_g=0.1), tmp_path / "long")
    assert result.outcome == "completed", result.reason
    info = json.loads((result.run_dir / "run.json").read_text())
    assert info["bag_check"]["ok"] and info["steps"] == 29_999  # k = 1 .. 15 s / 0.5 ms - 1


def test_killing_the_commander_aborts_with_safe_state_and_a_readable_bag(tmp_path):
    spec = ExperimentSpec(config="zeroed", duration_s=5.0)

    def kill_commander(procs):
        threading.Timer(0.5, lambda: procs["commander"].proc.send_signal(signal.SIGKILL)).start()

    result = run_ros(spec, tmp_path / "fault", timeout_s=2.0, on_started=kill_commander)
    assert result.outcome == "aborted"
    assert "no /actuators/command for step" in result.reason and "commander process died (signal 9)" in result.reason
    assert "\n" not in result.reason
    info = json.loads((result.run_dir / "run.json").read_text())
    assert info["outcome"] == "aborted" and info["reason"] == result.reason
    assert info["ros"]["safe_state"] == "zero command" and info["ros"]["fault_step"] == result.steps
    assert info["bag_check"]["ok"], info["bag_check"]
    bag = read_bag(result.run_dir)  # finalised: readable without allow_truncated
    assert len(bag.topic("/plant/truth")) == result.steps < 10_000
    assert len(bag.topic("/actuators/command")) >= result.steps - 3
    aborted = [s for d in bag.diagnostics for s in d.statuses if s.name == "isolab/plant" and s.level == 2]
    assert aborted and "safe state" in aborted[-1].message


def test_sigint_mid_run_stops_every_node_with_exit_code_0():
    """SIGINT lands while the nodes are inside their callbacks (publishing): each one must stop as
    cleanly as when idle (rclpy invalidates the context under the publish: not a crash)."""
    nodes = {"table": ("iso_table", "table"), "plant": ("iso_plant", "plant"),
             "commander": ("iso_controller", "commander")}
    args = ["--ros-args", "-p", "config:=zeroed", "-p", "duration_s:=120.0"]
    for attempt in range(3):
        with ros_context() as ctx:
            env = ros_env(ctx.get_domain_id())
            procs = {n: subprocess.Popen([str(executable(*pkg)), *args], env=env, stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT) for n, pkg in nodes.items()}
            probe = Probe(ctx, subscribe=["/clock"])
            try:
                running = spin_until(ctx, [probe.node], lambda p=probe: p.count("/clock") > 200, 120.0)
            finally:
                probe.node.destroy_node()
                time.sleep(0.2 * attempt)
                for proc in procs.values():
                    proc.send_signal(signal.SIGINT)
                codes = {n: proc.wait(30) for n, proc in procs.items()}
            logs = {n: proc.stdout.read().decode(errors="replace")[-800:] for n, proc in procs.items()}
        assert running, logs
        assert codes == dict.fromkeys(nodes, 0), (attempt, codes, logs)


def test_cli_ros_engine_realtime_reports_deadlines(tmp_path, capsys):
    from iso_lab.cli import main
    out = tmp_path / "rt"
    rc = main(["run", "--engine", "ros", "--realtime", "--config", "passive", "--duration", "0.5", "--table", "drive",
               "--out", str(out), "--json"])
    assert rc == 0, capsys.readouterr()
    figures = json.loads(capsys.readouterr().out)
    assert figures["engine"] == "ros" and figures["outcome"] == "completed"
    info = json.loads((out / "run.json").read_text())
    assert info["ros"]["realtime"] is True and info["ros"]["missed_deadlines"] >= 0
    assert info["ros"]["loop_s"] >= 0.45  # paced to wall-clock time
    assert main(["run", "--engine", "ros", "--out", str(out), "--duration", "0.5"]) == 2  # refuses to overwrite
