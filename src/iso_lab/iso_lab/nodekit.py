"""What every isolab node shares: QoS, parameters, the experiment, message <-> array codecs, the spin.

The nodes (``iso_table``, ``iso_plant``, ``iso_estimator``, ``iso_controller``, and the recorder and
player of ``iso_lab``) stay thin by leaving everything that is not their own step to this module:

* :data:`LOOP_QOS` (RELIABLE, KEEP_ALL, VOLATILE) for the loop topics, :data:`DIAG_QOS` for
  ``/diagnostics``;
* :class:`Params`: parameters declared with descriptors (type, range, read-only) plus an on-set
  callback that rejects bad choices and sizes with a reason;
* :func:`declare_experiment`: the experiment as node parameters, defaulted from a spec JSON file
  (``experiment:=run_dir/experiment.json``, written by the harness from
  ``dataclasses.asdict(ExperimentSpec)``) and prepared with :func:`iso_core.sim.engine.prepare`, so
  every process builds bit-identical step objects and signals from the same seeds;
* the topology of the loop (who publishes and who subscribes what) and :class:`LoopKit`, which
  gates a node's first loop message until all expected subscribers are matched;
* :class:`JointStateCodec` and the ``decode_*`` helpers: raw CDR bytes <-> numpy arrays, using the
  byte-exact encoders of :mod:`iso_core.sim.cdr` (so ROS and in-process bags hold the same bytes);
* :func:`spin`: a lock-step spin that drains ready subscriptions straight from one wait set (5x
  less overhead per message than ``rclpy.spin``); timers and services still go through a
  ``SingleThreadedExecutor`` every :data:`SLOW_PERIOD_S`;
* speed settings: :data:`FASTDDS_PROFILE` (loaded by :func:`main` unless the user chose a Fast DDS
  profile) and :func:`set_fifo_priority` (the ``rt_priority`` parameter of the loop nodes).
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import importlib
import json
import os
import struct
import sys
import time
from collections.abc import Callable, MutableMapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerGuardCondition

from iso_core.sim import cdr
from iso_core.sim.engine import ExperimentSpec, PreparedExperiment, prepare
from iso_core.topics import TOPICS

__all__ = [
    "DIAG_QOS",
    "FASTDDS_PROFILE",
    "LOOP_QOS",
    "SLOW_PERIOD_S",
    "ConfigError",
    "JointStateCodec",
    "LoopKit",
    "Params",
    "declare_experiment",
    "decode_doubles",
    "default_spec",
    "expected_subscribers",
    "has_controller",
    "load_prepared",
    "load_spec",
    "loop_nodes",
    "main",
    "msg_class",
    "publications",
    "set_fifo_priority",
    "spin",
    "stamp_of",
    "subscriptions",
    "use_fastdds_profile",
    "write_spec",
]

LOOP_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
"""Loop topics: every message is delivered; a lagging subscriber slows the publisher down (backpressure)."""
DIAG_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
"""``/diagnostics``: reliable, deep history (a few messages per simulated second)."""
SLOW_PERIOD_S = 0.05
"""How often :func:`spin` serves timers, services and parameter requests while messages flow."""
DIAGNOSTICS = "/diagnostics"
FASTDDS_PROFILE = Path(__file__).with_name("fastdds_profile.xml")
"""isolab's Fast DDS profile: writer NACK suppression, heartbeat and blocking time, deep shared-memory
queues (the file says why for each)."""
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
RT_PRIORITY_MAX = 98
_STAMP = struct.Struct("<iI")


class ConfigError(ValueError):
    """A node cannot start with the given parameters or experiment (one line, exit code 2)."""


# -------------------------------------------------------------------------------------- experiment
def default_spec() -> ExperimentSpec:
    """The experiment of a node started without arguments: 5 s of passive El Centro, two-story."""
    return ExperimentSpec(duration_s=5.0)


def write_spec(spec: ExperimentSpec, path: Path | str) -> Path:
    """Write ``dataclasses.asdict(spec)`` as JSON (what the nodes read with ``experiment:=PATH``)."""
    path = Path(path)
    path.write_text(json.dumps(dataclasses.asdict(spec), indent=2) + "\n")
    return path


def load_spec(path: Path | str) -> ExperimentSpec:
    """Read an :class:`ExperimentSpec` JSON file (unknown keys and bad JSON are a :class:`ConfigError`)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"cannot read experiment file {path}: {exc}") from None
    names = {f.name: f for f in dataclasses.fields(ExperimentSpec)}
    if not isinstance(data, dict) or set(data) - set(names):
        extra = sorted(set(data) - set(names)) if isinstance(data, dict) else "not an object"
        raise ConfigError(f"{path} is not an ExperimentSpec: unknown keys {extra}")
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    return ExperimentSpec(**values)


def load_prepared(path: Path | str) -> PreparedExperiment:
    """:func:`load_spec` then :func:`iso_core.sim.engine.prepare` (errors as :class:`ConfigError`)."""
    try:
        return prepare(load_spec(path))
    except (ValueError, FileNotFoundError, KeyError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"bad experiment {path}: {str(exc).splitlines()[0]}") from None


_SPEC_RANGES: dict[str, tuple[float, float]] = {
    "pga_g": (0.0, 3.0), "duration_s": (0.0, 3600.0), "seed": (0, 2**31 - 1), "dt": (1e-5, 0.1),
    "command_rms_m": (1e-9, 0.1), "pre_run_s": (0.0, 60.0),
}
_SPEC_SIZES = {"command_actuators": (1, 3), "controllers": (0, 2)}
_SPEC_HELP = {
    "pga_g": "target PGA [g]; 0 = the excitation's default", "duration_s": "seconds; 0 = whole record",
    "dt": "loop period [s]", "seed": "seed of sensor noise and generated signals",
}


def _spec_choices() -> dict[str, Sequence[str]]:
    from iso_core.model.plant import ACTUATORS, CONFIGS
    from iso_core.model.specimens import SPECIMENS
    return {"building": tuple(SPECIMENS), "config": CONFIGS, "direction": ("y", "xy"),
            "table_mode": ("drive", "bypass"), "bearing": ("nonlinear", "linear"), "command": ("zero", "blwn"),
            "command_actuators": ACTUATORS, "controller_mode": ("active", "open_loop")}


def declare_experiment(node: Node, params: Params) -> PreparedExperiment:
    """Declare ``experiment`` and one read-only parameter per :class:`ExperimentSpec` field; prepare it.

    The file named by ``experiment`` (if any) gives the defaults, ``-p field:=value`` overrides win.
    Optional fields use 0 / "" for "not set".
    """
    path = params.declare("experiment", "", "ExperimentSpec JSON (dataclasses.asdict); '' = built-in default "
                          "(5 s passive El Centro)", read_only=True)
    base = load_spec(path) if path else default_spec()
    choices = _spec_choices()
    values: dict[str, Any] = {}
    for f in dataclasses.fields(ExperimentSpec):
        value = getattr(base, f.name)
        optional = "None" in str(f.type)
        if isinstance(value, tuple) or "tuple" in str(f.type):
            default: Any = [str(v) for v in value or ()]
        elif "float" in str(f.type):
            default = float(value or 0.0)
        elif "int" in str(f.type):
            default = int(value or 0)
        else:
            default = "" if value is None else str(value)
        got = params.declare(f.name, default, _SPEC_HELP.get(f.name, f"ExperimentSpec.{f.name}"), read_only=True,
                             range=_SPEC_RANGES.get(f.name), choices=choices.get(f.name),
                             size=_SPEC_SIZES.get(f.name))
        if isinstance(got, list):
            got = tuple(got)
        values[f.name] = None if optional and got in (0, 0.0, "") else got
    try:
        return prepare(ExperimentSpec(**values))
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise ConfigError(f"bad experiment: {str(exc).splitlines()[0]}") from None


def has_controller(prep: PreparedExperiment) -> bool:
    """True if the experiment runs an estimator and a controller commander (controller artifacts)."""
    return prep.estimator is not None and prep.commander is not None


# -------------------------------------------------------------------------------------- parameters
class Params:
    """Parameters of one node: descriptors for type, range and read-only; a callback for choices and sizes."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self._checks: dict[str, Callable[[Any], str]] = {}
        node.add_on_set_parameters_callback(self._on_set)

    def declare(self, name: str, default: Any, description: str, *, read_only: bool = False,
                range: tuple[float, float] | None = None, choices: Sequence[str] | None = None,
                size: tuple[int, int] | None = None) -> Any:
        """Declare ``name`` (type from ``default``) and return its effective value (overrides applied)."""
        desc = ParameterDescriptor(description=description, read_only=read_only)
        if range is not None and isinstance(default, bool):
            raise TypeError("a bool parameter has no range")
        if range is not None and isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(range[0]), to_value=int(range[1]), step=0)]
        elif range is not None:
            desc.floating_point_range = [FloatingPointRange(from_value=float(range[0]), to_value=float(range[1]),
                                                            step=0.0)]
        if choices is not None:
            desc.additional_constraints = f"one of {', '.join(choices)}"
        yaml_y = choices is not None and "y" in choices
        if yaml_y:
            # YAML 1.1 reads a bare y as true (-p direction:=y): accept it as the string 'y'
            desc.dynamic_typing = True
        self._checks[name] = _checker(name, choices, size)
        if isinstance(default, list) and not default:
            # an empty default cannot carry its type: declare a statically typed string array
            value = self.node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc).value
            return [] if value is None else list(value)
        value = self.node.declare_parameter(name, default, desc).value
        return _yaml_y(value) if yaml_y else value

    def _on_set(self, parameters: list[Any]) -> SetParametersResult:
        for p in parameters:
            check = self._checks.get(p.name)
            reason = check(p.value) if check is not None else ""
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)


def _yaml_y(value: Any) -> Any:
    """``True`` -> ``'y'`` (also inside lists): the YAML 1.1 reading of a bare ``y``."""
    if isinstance(value, list | tuple):
        return [_yaml_y(v) for v in value]
    return "y" if value is True else value


def _checker(name: str, choices: Sequence[str] | None, size: tuple[int, int] | None) -> Callable[[Any], str]:
    def check(value: Any) -> str:
        if value is None:
            return ""
        if choices is not None and "y" in choices:
            value = _yaml_y(value)
        items = list(value) if isinstance(value, list | tuple) else [value]
        if size is not None and not size[0] <= len(items) <= size[1]:
            return f"{name} must have {size[0]} to {size[1]} entries, got {len(items)}"
        if isinstance(value, list | tuple) and len(set(items)) != len(items):
            return f"{name} has duplicate entries {items}"
        bad = [v for v in items if choices is not None and v not in choices]
        if bad:
            return f"{name}: {', '.join(map(repr, bad))} is not one of {', '.join(choices or ())}"
        if isinstance(value, float) and not np.isfinite(value):
            return f"{name} must be finite, got {value}"
        return ""
    return check


# ------------------------------------------------------------------------------------------- speed
def use_fastdds_profile(environ: MutableMapping[str, str] | None = None) -> str:
    """Point ``FASTRTPS_DEFAULT_PROFILES_FILE`` at :data:`FASTDDS_PROFILE` unless it is set; return its value."""
    env = os.environ if environ is None else environ
    if not env.get(PROFILE_VARIABLE) and FASTDDS_PROFILE.is_file():
        env[PROFILE_VARIABLE] = str(FASTDDS_PROFILE)
    return env.get(PROFILE_VARIABLE, "")


def set_fifo_priority(priority: int) -> str:
    """Put every thread of this process under ``SCHED_FIFO`` ``priority`` (0: leave it); say what happened.

    Threads created later inherit their creator's policy. Needs root, ``CAP_SYS_NICE`` or an
    ``RLIMIT_RTPRIO`` of at least ``priority``; when refused the process keeps normal scheduling
    and the result says why ("normal (SCHED_FIFO 30 refused: Operation not permitted)").
    """
    if priority <= 0:
        return "normal"
    if priority > RT_PRIORITY_MAX:
        raise ValueError(f"rt_priority must be 0 to {RT_PRIORITY_MAX}, got {priority}")
    tids = [int(t) for t in os.listdir("/proc/self/task")]
    try:
        for tid in tids:
            with contextlib.suppress(ProcessLookupError):  # a thread that has just ended
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        with contextlib.suppress(OSError):
            for task in tids:
                os.sched_setscheduler(task, os.SCHED_OTHER, os.sched_param(0))
        return f"normal (SCHED_FIFO {priority} refused: {exc.strerror or exc})"
    return f"SCHED_FIFO {priority}"


# ---------------------------------------------------------------------------------------- topology
def loop_nodes(prep: PreparedExperiment) -> tuple[str, ...]:
    """Nodes of the loop for this experiment (passive runs have no commander or estimator)."""
    nodes = ["table", "plant"]
    if prep.plant.n_u:
        nodes.append("commander")
    if has_controller(prep):
        nodes.append("estimator")
    return tuple(nodes)


def subscriptions(node: str, prep: PreparedExperiment) -> tuple[str, ...]:
    """Loop topics node ``node`` subscribes to."""
    ctrl = has_controller(prep)
    table = {"table": ("/plant/base_reaction",),
             "plant": ("/table/acceleration",) + (("/actuators/command",) if prep.plant.n_u else ()),
             "estimator": ("/plant/sensors", "/table/sensors", "/actuators/command"),
             "commander": ("/estimator/state",) if ctrl else ("/plant/sensors",),
             "recorder": tuple(t for t, s in TOPICS.items() if s.loop)}
    return table.get(node, ())


def publications(node: str, prep: PreparedExperiment) -> tuple[str, ...]:
    """Loop topics node ``node`` publishes (one message per step each)."""
    table = {"table": ("/table/acceleration", "/table/sensors", "/table/drive"),
             "plant": ("/clock", "/plant/sensors", "/plant/truth", "/plant/base_reaction"),
             "estimator": ("/estimator/state",),
             "commander": ("/actuators/command",) + (("/controller/command_computed",) if has_controller(prep)
                                                     else ())}
    return table.get(node, ())


def expected_subscribers(topic: str, prep: PreparedExperiment, *, record: bool) -> int:
    """How many loop nodes (and the recorder if ``record``) subscribe ``topic`` in this experiment."""
    nodes = loop_nodes(prep) + (("recorder",) if record else ())
    return sum(topic in subscriptions(n, prep) for n in nodes)


# ---------------------------------------------------------------------------------------- messages
def msg_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Type``."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def stamp_of(data: bytes) -> int:
    """Header stamp [ns] of a raw stamped message (or the clock of a ``rosgraph_msgs/Clock``)."""
    if data[1] != 1:
        raise ValueError("not a little-endian CDR message")
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * cdr.NS_PER_S + nanosec


def decode_doubles(data: bytes, count: int) -> np.ndarray:
    """The trailing ``count`` float64 of a raw AccelStamped (6), WrenchStamped (6) or Vector3Stamped (3)."""
    return np.frombuffer(data, "<f8", count, len(data) - 8 * count).astype(float)


class JointStateCodec:
    """``sensor_msgs/JointState`` with fixed channel names <-> float64 arrays (``position``).

    Encoding uses :class:`iso_core.sim.cdr.JointStateEncoder` (byte-identical to rclpy). Decoding
    reads the doubles at a fixed offset when the message has exactly our layout; anything else
    (other channel order, velocity or effort filled, big-endian) is deserialised by rclpy and
    mapped by channel name, and a missing channel is a ``ValueError``.
    """

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = tuple(names)
        self.encode = cdr.JointStateEncoder(self.names, frame_id)
        template = self.encode(0, np.zeros(len(self.names)))
        self._size = len(template)
        self._const = template[12:self._size - 8 - 8 * len(self.names)]
        self._offset = self._size - 8 - 8 * len(self.names)

    def decode(self, data: bytes) -> np.ndarray:
        """Positions in :attr:`names` order."""
        n = len(self.names)
        if len(data) == self._size and data[1] == 1 and data[12:self._offset] == self._const:
            return np.frombuffer(data, "<f8", n, self._offset).astype(float)
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState
        msg = deserialize_message(data, JointState)
        index = {name: i for i, name in enumerate(msg.name)}
        missing = [c for c in self.names if c not in index]
        if missing or len(msg.position) != len(msg.name):
            raise ValueError(f"JointState lacks channels {missing} or has {len(msg.position)} positions "
                             f"for {len(msg.name)} names")
        return np.array([msg.position[index[c]] for c in self.names], dtype=float)


# ------------------------------------------------------------------------------------------ loop kit
class LoopKit:
    """Common parameters, loop publishers and the start gate of one loop node.

    A node publishes its first loop message only when :meth:`connected`: every loop publisher has
    at least the expected number of matched subscriptions (from the topology, plus the recorder
    when ``record`` is true, or ``min_subscribers`` if set) and no known subscriber is unmatched.
    """

    def __init__(self, node: Node, role: str) -> None:
        self.node, self.role = node, role
        self.params = Params(node)
        self.prep = declare_experiment(node, self.params)
        p = self.params
        self.record = p.declare("record", False, "also wait for the recorder before the first loop message",
                                read_only=True)
        self.min_subscribers = p.declare("min_subscribers", -1, "matched subscribers each loop publisher waits "
                                         "for; -1 = from the loop topology", range=(-1, 64), read_only=True)
        self.timeout_s = p.declare("timeout_s", 5.0, "wall-clock timeout on loop inputs [s]", range=(0.001, 3600.0))
        self.startup_timeout_s = p.declare("startup_timeout_s", 60.0, "wall-clock timeout for the graph to "
                                           "connect and the first inputs to arrive [s]", range=(0.1, 3600.0))
        self.diag_subscribers = p.declare("diag_subscribers", -1, "matched /diagnostics subscribers to wait for; "
                                          "-1 = the recorder if record", range=(-1, 64), read_only=True)
        self.rt_priority = p.declare("rt_priority", 0, "SCHED_FIFO priority of every thread of this process; 0 = "
                                     "normal scheduling (needs root, CAP_SYS_NICE or an rtprio limit)",
                                     range=(0, RT_PRIORITY_MAX), read_only=True)
        self.scheduling = set_fifo_priority(self.rt_priority)
        if self.scheduling.startswith("normal ("):
            node.get_logger().warning(f"rt_priority {self.rt_priority}: {self.scheduling}")
        self.dt_ns = int(round(self.prep.spec.dt * 1e9))
        self.last = self.prep.n_steps - 1
        self.diag = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAG_QOS)
        # /diagnostics is gated too, so the recorder (and the harness) see the first status
        self._pubs: list[tuple[str, Any]] = [(DIAGNOSTICS, self.diag)]
        self._connected = False
        self.created = time.monotonic()
        self.cpu_start = 0.0
        trace_dir = os.environ.get("ISOLAB_TRACE_DIR")
        self.tracer = Tracer(Path(trace_dir), self.dt_ns) if trace_dir else None

    def publisher(self, topic: str) -> Any:
        """A loop publisher (message class from :data:`iso_core.topics.TOPICS`, :data:`LOOP_QOS`)."""
        pub = self.node.create_publisher(msg_class(TOPICS[topic].msgtype), topic, LOOP_QOS)
        self._pubs.append((topic, pub))
        return pub if self.tracer is None else self.tracer.publisher(topic, pub)

    def subscribe(self, topic: str, callback: Callable[[bytes], None]) -> Any:
        """A raw loop subscription: ``callback(cdr_bytes)``."""
        if self.tracer is not None:
            callback = self.tracer.callback(topic, callback)
        return self.node.create_subscription(msg_class(TOPICS[topic].msgtype), topic, callback, LOOP_QOS,
                                             raw=True)

    def close(self) -> None:
        """Write the trace (if ``ISOLAB_TRACE_DIR`` is set)."""
        if self.tracer is not None:
            self.tracer.dump(self.role)

    def step_of(self, data: bytes) -> int:
        """Step index k of a raw loop message (stamp = k dt)."""
        k, rest = divmod(stamp_of(data), self.dt_ns)
        if rest:
            raise ValueError(f"stamp {stamp_of(data)} ns is not a multiple of dt = {self.dt_ns} ns")
        return int(k)

    def _need(self, topic: str) -> int:
        if topic == DIAGNOSTICS:
            return int(self.record) if self.diag_subscribers < 0 else int(self.diag_subscribers)
        if self.min_subscribers >= 0:
            return int(self.min_subscribers)
        return expected_subscribers(topic, self.prep, record=self.record)

    def waiting_for(self) -> str:
        """What the start gate still waits for ('' when connected)."""
        missing = []
        for topic, pub in self._pubs:
            have, need = pub.get_subscription_count(), max(self._need(topic), self.node.count_subscribers(topic))
            if have < need:
                missing.append(f"{topic} ({have}/{need} subscribers)")
        return ", ".join(missing)

    def connected(self) -> bool:
        """True once all loop publishers are matched (then stays true)."""
        if not self._connected:
            self._connected = not self.waiting_for()
            self.cpu_start = time.process_time()
        return self._connected

    def startup_expired(self) -> bool:
        return time.monotonic() - self.created > self.startup_timeout_s

    def status(self, level: int, message: str, values: dict[str, Any], stamp_ns: int = 0) -> None:
        """Publish one ``isolab/<role>`` status on ``/diagnostics`` (level 0 OK, 1 WARN, 2 ERROR)."""
        msg = DiagnosticArray()
        sec, nsec = divmod(int(stamp_ns), cdr.NS_PER_S)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        if values.get("state") in ("completed", "aborted"):
            # CPU of this process (all threads) since the graph connected: the benchmark's breakdown
            values = {**values, "loop_cpu_s": round(time.process_time() - self.cpu_start, 4),
                      "scheduling": self.scheduling}
        msg.status = [DiagnosticStatus(level=bytes([level]), name=f"isolab/{self.role}", message=message,
                                       hardware_id="sim",
                                       values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])]
        self.diag.publish(msg)


class Tracer:
    """Timestamps (CLOCK_MONOTONIC, ns, comparable across processes) of every loop message sent and received.

    Enabled by the environment variable ``ISOLAB_TRACE_DIR`` (the benchmark uses it for the per-hop
    latency breakdown); :meth:`dump` writes ``<dir>/<role>.json``: ``[[event, topic, step, t_ns], ...]``
    with events ``rx`` (callback entered), ``txs`` (publish called) and ``tx`` (publish returned).
    """

    def __init__(self, directory: Path, dt_ns: int) -> None:
        self.directory, self.dt_ns = directory, dt_ns
        self.events: list[tuple[str, str, int, int]] = []

    def publisher(self, topic: str, pub: Any) -> Any:
        tracer = self

        class _Traced:
            def publish(self, data: bytes) -> None:
                t0 = time.monotonic_ns()
                pub.publish(data)
                tracer.events.append(("tx", topic, stamp_of(data) // tracer.dt_ns, time.monotonic_ns()))
                tracer.events.append(("txs", topic, stamp_of(data) // tracer.dt_ns, t0))

            def __getattr__(self, name: str) -> Any:
                return getattr(pub, name)
        return _Traced()

    def callback(self, topic: str, callback: Callable[[bytes], None]) -> Callable[[bytes], None]:
        def traced(data: bytes) -> None:
            self.events.append(("rx", topic, stamp_of(data) // self.dt_ns, time.monotonic_ns()))
            callback(data)
        return traced

    def dump(self, role: str) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        (self.directory / f"{role}.json").write_text(json.dumps(self.events))


# ---------------------------------------------------------------------------------------------- spin
def spin(node: Node) -> None:
    """Spin ``node`` until shutdown, draining ready subscriptions straight from one wait set.

    ``rclpy.spin`` rebuilds its wait set and task list for every callback (a few hundred us per
    message in rclpy 7); here the loop subscriptions are waited on together and every pending
    message is taken in a row. Timers, services and parameter requests are served by a
    ``SingleThreadedExecutor`` every :data:`SLOW_PERIOD_S`. A node may define ``poll() -> float |
    None``: called after every wake-up, it returns the seconds until it wants to be called again
    (wall-clock pacing, timeouts); and ``batch_s``: a pause after each drain that lets messages
    pile up (fewer wake-ups for a node off the critical path, the recorder). Raises
    ``ExternalShutdownException`` on SIGINT/SIGTERM.
    """
    context = node.context
    slow = SingleThreadedExecutor(context=context)
    slow.add_node(node)
    sigint = SignalHandlerGuardCondition(context=context)
    poll: Callable[[], float | None] | None = getattr(node, "poll", None)
    batch_s = float(getattr(node, "batch_s", 0.0))
    monotonic = time.monotonic
    next_slow = 0.0
    subs: list[Any] = []
    entries: list[tuple[Any, int, Callable[..., Any], Any, bool]] = []
    ws: Any = None
    gc_handle = sigint.handle
    with contextlib.ExitStack() as in_use:
        in_use.callback(sigint.destroy)  # runs last
        # like rclpy's executors: hold the handles, so a SIGINT shutdown never frees them under us
        in_use.enter_context(context.handle)  # type: ignore[arg-type]
        in_use.enter_context(gc_handle)
        try:
            while context.ok():
                now = monotonic()
                if now >= next_slow:
                    slow.spin_once(timeout_sec=0)
                    next_slow = monotonic() + SLOW_PERIOD_S
                    current = list(node.subscriptions)
                    if ws is None or current != subs:
                        for sub in current:
                            if sub not in subs:
                                in_use.enter_context(sub.handle)
                        subs = current
                        ws = _rclpy.WaitSet(len(subs), 1, 0, 0, 0, 0, context.handle)
                        entries = [(s.handle, s.handle.pointer, s.callback, s.msg_type, s.raw) for s in subs]
                wait = next_slow - now
                if poll is not None:
                    asked = poll()
                    if asked is not None and asked < wait:
                        wait = asked
                ws.clear_entities()
                for handle, *_ in entries:
                    ws.add_subscription(handle)
                ws.add_guard_condition(gc_handle)
                try:
                    ws.wait(int(max(wait, 0.0) * 1e9))
                    ready = ws.get_ready_entities("subscription")
                    for handle, pointer, callback, msg_type, raw in entries:
                        if pointer in ready:
                            while (taken := handle.take_message(msg_type, raw)) is not None:
                                callback(taken[0])
                except Exception:
                    # SIGINT/SIGTERM shut the context down while waiting or inside a callback (its
                    # publish, or the next take, fails with "context is invalid"): a normal stop.
                    if not context.ok():
                        break
                    raise
                if not ready:
                    continue
                if batch_s:
                    # not latency critical (recorder): let messages pile up, take them in one go
                    time.sleep(batch_s)
            raise ExternalShutdownException()
        finally:
            # drop the wait set (it points at the subscriptions) before the node and context go away
            ws = entries = None  # type: ignore[assignment]
            slow.remove_node(node)
            slow.shutdown(timeout_sec=0)


def main(factory: Callable[[], Node], prog: str, args: Sequence[str] | None = None) -> int:
    """The ros2/demos ``main`` shape for ``factory`` with a one-line error and exit 2 on bad parameters.

    Loads :data:`FASTDDS_PROFILE` unless ``FASTRTPS_DEFAULT_PROFILES_FILE`` names another profile.
    """
    use_fastdds_profile()
    try:
        rclpy.init(args=None if args is None else list(args))
    except Exception as exc:  # rcl's argument parser (RCLError): e.g. a mixed-type array
        print(f"{prog}: error: bad --ros-args ({str(exc).strip().splitlines()[0]}); quote strings, e.g. "
              "-p \"command_actuators:=['x1','y']\"", file=sys.stderr)
        return 2
    try:
        node = factory()
    except (ConfigError, ParameterException, FileExistsError, OSError) as exc:
        print(f"{prog}: error: {str(exc).strip().splitlines()[0]}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    # everything built so far (modules, the prepared experiment) is permanent: keep it out of the
    # cyclic GC, whose full collections otherwise stall the loop for tens of ms
    gc.collect()
    gc.freeze()
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for owner in (node, getattr(node, "kit", None)):
            close = getattr(owner, "close", None)
            if close is not None:
                close()
        node.destroy_node()
        rclpy.try_shutdown()
    return int(getattr(node, "exit_code", 0))
