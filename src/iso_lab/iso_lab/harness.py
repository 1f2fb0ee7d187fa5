"""Launch-free harness: run one experiment through the separate-process ROS 2 graph.

:func:`run_ros` starts the recorder, table, plant, commander and estimator (those the experiment
needs) as separate processes, each exactly as ``ros2 run <pkg> <exe> --ros-args ...`` would start
it, in a private ``ROS_DOMAIN_ID`` (reserved machine-wide with a lock file) with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so several runs on one machine never cross-talk. It
waits until the graph is connected, follows the run on ``/diagnostics``, stops every node with
SIGINT, checks the bag (every step of every loop topic present) and writes the same run
directory as :func:`iso_core.sim.engine.run_experiment` (``bag/`` + ``run.json``, engine ``ros``),
plus ``experiment.json`` (what the nodes read) and ``logs/<node>.log``.

Speed: the nodes load isolab's Fast DDS profile (:data:`iso_lab.nodekit.FASTDDS_PROFILE`), and
when this process may use real-time scheduling (root, or an ``RLIMIT_RTPRIO`` high enough) the
critical path plant -> estimator -> commander runs under ``SCHED_FIFO``
(:data:`CRITICAL_PATH_PRIORITIES`); the table and the recorder keep normal scheduling (the
profile's deep shared-memory queues let the recorder lag without losing samples). What every node
got is in ``run.json`` (``ros.scheduling``); it never changes the data.

How the nodes learn the experiment: the harness writes ``dataclasses.asdict(ExperimentSpec)`` to
``experiment.json`` and passes ``experiment:=<path>``; every node calls
:func:`iso_core.sim.engine.prepare` on it and uses its part (table, plant, commands, estimator,
commander), which gives bit-identical signals, seeds and step objects in every process.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from iso_core.sim.engine import ExperimentSpec, PreparedExperiment, RunResult, prepare
from iso_core.sim.rundir import prepare_run_dir, read_run_json, write_run_json
from iso_lab import nodekit

__all__ = ["CRITICAL_PATH_PRIORITIES", "NODE_PACKAGES", "GraphProcess", "check_bag", "executable", "fifo_permitted",
           "reserve_domain", "ros_env", "run_ros"]

NODE_PACKAGES = {"table": ("iso_table", "table"), "plant": ("iso_plant", "plant"),
                 "estimator": ("iso_estimator", "estimator"), "commander": ("iso_controller", "commander"),
                 "recorder": ("iso_lab", "recorder"), "player": ("iso_lab", "player")}
"""Node name -> (ament package, executable), as ``ros2 run PACKAGE EXECUTABLE``."""
DOMAIN_RANGE = range(1, 102)
CRITICAL_PATH_PRIORITIES = {"plant": 30, "commander": 25, "estimator": 20}
"""``SCHED_FIFO`` priorities with real-time scheduling: the plant first, then the commander, the
estimator (which also wakes for the table's sensors and the applied command) last; the best of
the orders measured (docs/ROS.md, "Speed"). Table and recorder: normal scheduling."""
ProgressFn = Callable[[int, int], None]


def executable(package: str, name: str) -> Path:
    """Path of executable ``name`` of ``package``, found as ``ros2 run`` finds it.

    First the ament index (``get_package_prefix(package)/lib/package/name``, a colcon install
    space on ``AMENT_PREFIX_PATH``), then the console script next to this Python (the venv).
    """
    try:
        from ament_index_python.packages import get_package_prefix
        path = Path(get_package_prefix(package)) / "lib" / package / name
        if path.is_file() and os.access(path, os.X_OK):
            return path
    except (LookupError, OSError, ValueError):
        pass
    for candidate in (Path(sys.executable).parent / name, shutil.which(name)):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return Path(candidate)
    raise FileNotFoundError(f"executable {name} of package {package} not found: install the packages "
                            "(./lab setup) or source a colcon install space")


@contextlib.contextmanager
def reserve_domain(domain_id: int | None = None) -> Iterator[int]:
    """Hold a machine-wide lock on a ROS_DOMAIN_ID (first free one from a pid-derived start)."""
    lock_dir = Path(tempfile.gettempdir()) / "isolab-ros-domains"
    lock_dir.mkdir(exist_ok=True)
    n = len(DOMAIN_RANGE)
    start = (os.getpid() * 7) % n
    candidates = [domain_id] if domain_id is not None else [DOMAIN_RANGE[(start + i) % n] for i in range(n)]
    for d in candidates:
        handle = open(lock_dir / f"{d}.lock", "w")  # noqa: SIM115 - held for the whole run
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        try:
            yield int(d)
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    why = f"domain {domain_id} is in use" if domain_id is not None else "all busy"
    raise RuntimeError(f"no free ROS_DOMAIN_ID ({why})")


def ros_env(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment of the graph's processes: private domain, localhost discovery, synchronous publishing."""
    env = dict(os.environ if base is None else base)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1",
               RCUTILS_COLORIZED_OUTPUT="0")
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    # publish from the calling thread: about 3x less latency per hop than the asynchronous default
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    nodekit.use_fastdds_profile(env)
    for key in ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER"):
        env.pop(key, None)
    return env


def fifo_permitted(priority: int = max(CRITICAL_PATH_PRIORITIES.values())) -> bool:
    """True if processes started from here may ask for ``SCHED_FIFO`` ``priority`` (root or RLIMIT_RTPRIO)."""
    soft = resource.getrlimit(resource.RLIMIT_RTPRIO)[0]
    return os.geteuid() == 0 or soft == resource.RLIM_INFINITY or soft >= priority


@dataclass
class GraphProcess:
    """One node process of the graph."""

    name: str
    argv: list[str]
    log: Path
    proc: subprocess.Popen[bytes] | None = None
    _log: IO[bytes] | None = field(default=None, repr=False)

    def start(self, env: dict[str, str]) -> None:
        self._log = open(self.log, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.argv, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def returncode(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def cpu_s(self) -> float | None:
        """CPU time (user + system) used so far, from /proc (None once the process is gone)."""
        try:
            fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()  # type: ignore[union-attr]
            return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, AttributeError, IndexError, ValueError):
            return None

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL; return the exit code."""
        if self.proc is not None:
            for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
                if self.proc.poll() is not None:
                    break
                with contextlib.suppress(ProcessLookupError):
                    self.proc.send_signal(sig)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.proc.wait(wait)
        if self._log is not None:
            self._log.close()
            self._log = None
        return self.returncode

    def last_line(self) -> str:
        try:
            lines = [ln for ln in self.log.read_text(errors="replace").splitlines() if ln.strip()]
        except OSError:
            return ""
        return lines[-1].strip() if lines else ""

    def describe_exit(self) -> str:
        code = self.returncode
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        last = self.last_line()
        return f"{self.name} process died ({how})" + (f": {last}" if last else "")


def check_bag(run_dir: Path, topics: tuple[str, ...], dt_ns: int, steps: int, *, complete: bool) -> list[str]:
    """Problems of the bag: every topic must hold steps 1..``steps`` (a prefix if not ``complete``)."""
    import numpy as np

    from iso_core.analysis.bag_reader import BagError, read_bag
    try:
        bag = read_bag(run_dir, allow_truncated=not complete)
    except BagError as exc:
        return [str(exc)]
    problems = [] if bag.complete else [f"bag is truncated: {bag.problem}"]
    for name in topics:
        if name not in bag.topics:
            if complete or steps > 1:
                problems.append(f"{name}: no messages")
            continue
        stamps = bag.topics[name].stamps_ns
        want = np.arange(1, len(stamps) + 1, dtype=np.int64) * dt_ns
        if not np.array_equal(stamps, want):
            problems.append(f"{name}: steps not contiguous from 1 (first gap near step "
                            f"{int(np.argmax(stamps != want)) + 1})")
        elif complete and len(stamps) != steps:
            problems.append(f"{name}: {len(stamps)} of {steps} steps")
    return problems


class _Watcher:
    """The harness's own node: follows /diagnostics (plant progress and verdict, recorder completion)."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.context = Context()
        from rclpy.signals import SignalHandlerOptions
        # the harness handles SIGINT/SIGTERM itself (stops the graph cleanly)
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("harness", context=self.context)
        self.statuses: dict[str, dict[str, str]] = {}
        self.t_loop = 0.0
        self.changed = time.monotonic()
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, nodekit.DIAG_QOS)
        self.pub = self.node.create_publisher(DiagnosticArray, "/diagnostics", nodekit.DIAG_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_diag(self, msg: Any) -> None:
        for s in msg.status:
            self.statuses[s.name] = {"message": s.message, **{kv.key: kv.value for kv in s.values}}
            self.changed = time.monotonic()

    def spin(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def state(self, name: str) -> str:
        return self.statuses.get(f"isolab/{name}", {}).get("state", "")

    def connected(self, nodes: list[str]) -> bool:
        names = set(self.node.get_node_names())
        return all(n in names for n in nodes)

    def fault(self, reason: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        msg = DiagnosticArray()
        msg.status = [DiagnosticStatus(level=b"\x02", name="isolab/harness", message=reason,
                                       values=[KeyValue(key="state", value="aborted")])]
        self.pub.publish(msg)
        self.spin(0.1)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=0)
        self.node.destroy_node()
        self.context.try_shutdown()


def run_ros(spec: ExperimentSpec | PreparedExperiment, out: Path | str, *, overwrite: bool = False,
            realtime: bool = False, timeout_s: float = 5.0, startup_timeout_s: float = 60.0,
            domain_id: int | None = None, progress: ProgressFn | None = None,
            on_started: Callable[[dict[str, GraphProcess]], None] | None = None,
            rt: bool | None = None) -> RunResult:
    """Run ``spec`` through the separate-process graph and write the run directory (see module doc).

    ``timeout_s`` is the plant's wall-clock timeout on its inputs (fault -> safe state, aborted);
    ``rt``: real-time scheduling of the critical path (:data:`CRITICAL_PATH_PRIORITIES`); ``None``
    = when :func:`fifo_permitted`; a node refused it runs normally and says so in ``run.json``.
    ``on_started`` is called with the node processes once the run is under way (tests use it to
    inject faults). The outcome is ``completed`` only if the plant completed and the bag check passed.
    """
    prep = spec if isinstance(spec, PreparedExperiment) else prepare(spec)
    run_dir = prepare_run_dir(Path(out), overwrite=overwrite)
    (run_dir / "logs").mkdir()
    spec_path = nodekit.write_spec(prep.spec, run_dir / "experiment.json")
    loop = list(nodekit.loop_nodes(prep))
    topics = tuple(t for n in loop for t in nodekit.publications(n, prep))
    t_start = time.monotonic()
    with reserve_domain(domain_id) as domain:
        env = ros_env(domain)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        use_rt = fifo_permitted() if rt is None else rt
        procs = {"recorder": _process("recorder", run_dir, [f"output:={run_dir}", f"experiment:={spec_path}"])}
        common = [f"experiment:={spec_path}", "record:=true", f"timeout_s:={float(timeout_s)}",
                  f"startup_timeout_s:={float(startup_timeout_s)}"]
        for name in loop:
            # the plant starts only when the recorder and this harness hear its /diagnostics
            extra = [f"realtime:={'true' if realtime else 'false'}", "diag_subscribers:=2"] if name == "plant" else []
            if use_rt and name in CRITICAL_PATH_PRIORITIES:
                extra.append(f"rt_priority:={CRITICAL_PATH_PRIORITIES[name]}")
            procs[name] = _process(name, run_dir, common + extra)
        watcher = _Watcher(domain)
        outcome, reason = "", ""
        t_loop = t_end = 0.0
        died: list[str] = []
        try:
            with _sigterm_as_interrupt():
                for p in procs.values():
                    p.start(env)
                try:
                    outcome, reason, t_loop, t_end = _follow(watcher, procs, prep, run_dir, timeout_s,
                                                             startup_timeout_s, progress, on_started)
                except KeyboardInterrupt:
                    outcome, reason = "aborted", "interrupted by the user"
                    t_loop, t_end = watcher.t_loop, time.monotonic()
            died = [p.describe_exit() for n, p in procs.items() if p.returncode is not None]
            if outcome:
                watcher.fault(reason)
            deadline = time.monotonic() + 10.0 + 2 * timeout_s
            while (watcher.state("recorder") != "complete" and not _recorder_complete(run_dir)
                   and procs["recorder"].returncode is None and time.monotonic() < deadline):
                watcher.spin(0.05)
        finally:
            cpu = {n: p.cpu_s() for n, p in procs.items()}  # startup included
            exits = {n: p.stop() for n, p in procs.items() if n != "recorder"}
            exits["recorder"] = procs["recorder"].stop(timeout_s=30.0)
            watcher.close()
    info = read_run_json(run_dir)
    plant_outcome = info.get("outcome", "aborted")
    steps = int(info.get("steps", 0)) or _recorded_steps(run_dir)
    if not outcome:
        outcome = "completed" if plant_outcome == "completed" else "aborted"
        reason = info.get("reason", "") if outcome == "aborted" else ""
        if outcome == "aborted" and died:
            reason = f"{reason}; {died[0]}"
    problems = check_bag(run_dir, topics, int(round(prep.spec.dt * 1e9)),
                         prep.n_steps - 1 if outcome == "completed" else steps, complete=outcome == "completed")
    if problems and outcome == "completed":
        outcome, reason = "aborted", f"bag check failed: {problems[0]}"
    loop_s = float(info.get("ros", {}).get("loop_s") or max(0.0, (t_end or time.monotonic()) - (t_loop or t_start)))
    info.update(outcome=outcome, reason=reason, steps=steps, wall_s=round(loop_s, 3),
                bag_check={"ok": not problems, "problems": problems})
    info["ros"] = {**info.get("ros", {}), "domain_id": domain, "realtime": realtime, "timeout_s": timeout_s,
                   "rmw": env["RMW_IMPLEMENTATION"], "publication_mode": env["RMW_FASTRTPS_PUBLICATION_MODE"],
                   "fastdds_profile": env.get(nodekit.PROFILE_VARIABLE, ""),
                   "rt_requested": use_rt,
                   "startup_s": round((t_loop or t_start) - t_start, 3),
                   "total_s": round(time.monotonic() - t_start, 3),
                   "steps_per_s": (round(int(info.get("ros", {}).get("loop_steps", steps)) / loop_s, 1)
                                   if loop_s > 0 else None),
                   "nodes": {n: {"argv": p.argv, "exit_code": exits[n], "log": str(p.log.relative_to(run_dir)),
                                 "cpu_s": cpu[n]} for n, p in procs.items()}}
    write_run_json(run_dir, info)
    return RunResult(run_dir=run_dir, outcome=outcome, reason=reason, steps=steps, wall_s=loop_s)


def _recorder_complete(run_dir: Path) -> bool:
    try:
        return bool(read_run_json(run_dir).get("recorder", {}).get("complete"))
    except (FileNotFoundError, ValueError):
        return False


def _recorded_steps(run_dir: Path) -> int:
    """Steps of /plant/truth in the bag (when the plant could not report its last step)."""
    from iso_core.analysis.bag_reader import BagError, read_bag
    try:
        bag = read_bag(run_dir, topics=["/plant/truth"], allow_truncated=True)
    except BagError:
        return 0
    return len(bag.topics["/plant/truth"])


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """In the main thread, turn SIGTERM into KeyboardInterrupt so the graph is always stopped cleanly."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _process(name: str, run_dir: Path, params: list[str]) -> GraphProcess:
    package, exe = NODE_PACKAGES[name]
    argv = [str(executable(package, exe)), "--ros-args"]
    for p in params:
        argv += ["-p", p]
    return GraphProcess(name, argv, run_dir / "logs" / f"{name}.log")


def _follow(watcher: _Watcher, procs: dict[str, GraphProcess], prep: PreparedExperiment, run_dir: Path,
            timeout_s: float, startup_timeout_s: float, progress: ProgressFn | None,
            on_started: Callable[[dict[str, GraphProcess]], None] | None) -> tuple[str, str, float, float]:
    """Wait for the plant's verdict; return a harness-level ``(outcome, reason)`` ('' if none) and times."""
    total = prep.n_steps - 1
    t0 = time.monotonic()
    t_loop = 0.0
    stall_s = max(30.0, 3 * timeout_s)
    dead: dict[str, float] = {}
    last_file_check = t0
    while True:
        watcher.spin(0.05)
        now = time.monotonic()
        plant = watcher.statuses.get("isolab/plant", {})
        state = plant.get("state", "")
        if state in ("completed", "aborted"):
            return "", "", t_loop or now, now
        if now - last_file_check > 0.5:  # the recorder's run.json: in case a status got lost
            last_file_check = now
            if _recorder_complete(run_dir):
                return "", "", t_loop or now, now
        if state == "running" and not t_loop:
            t_loop = watcher.t_loop = now
            if on_started is not None:
                on_started(procs)
        if progress is not None and state == "running":
            progress(int(plant.get("step", 0)), total)
        for name, p in procs.items():
            if p.returncode is not None and name not in dead:
                dead[name] = now
        if "plant" in dead or "recorder" in dead:
            name = "plant" if "plant" in dead else "recorder"
            if now - dead[name] > 0.5:  # a final status may still be on its way
                return "aborted", procs[name].describe_exit(), t_loop or now, now
        elif dead and now - min(dead.values()) > timeout_s + 10.0:
            return "aborted", procs[min(dead, key=dead.get)].describe_exit(), t_loop or now, now  # type: ignore[arg-type]
        if not t_loop and now - t0 > startup_timeout_s + 10.0:
            return "aborted", f"graph did not start within {startup_timeout_s:g} s", now, now
        if t_loop and now - watcher.changed > stall_s:
            return "aborted", f"plant stopped answering (no status for {stall_s:g} s)", t_loop, now
