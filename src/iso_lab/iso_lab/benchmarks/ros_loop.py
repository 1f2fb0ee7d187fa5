"""Benchmark ``ros_loop_steps_per_s``: closed-loop steps per second of the separate-process ROS 2 graph.

Active H2/LQG runs (catalogue F1 for the two-story building, F_x + F_y bi-directional for the
six-story one, quick designs) at dt = 0.5 ms through :func:`iso_lab.harness.run_ros`: recorder,
table, plant, estimator and commander as five processes. Rate = plant steps / plant loop wall
time, both counted from the first step at which every input had arrived (start-up excluded);
real-time factor = rate x dt. Zeroed runs (no estimator: plant ->
commander -> plant) are reported too. Runs use the harness's default scheduling (the critical path
under ``SCHED_FIFO`` when permitted); ``ros_loop_normal_scheduling_steps_per_s`` repeats the active
runs with normal scheduling for comparison.

Where the time goes (``ros_loop_breakdown``), from one traced run per building
(``ISOLAB_TRACE_DIR``: every node timestamps each loop message it sends and receives with
CLOCK_MONOTONIC): the median per-hop latency (publish returned -> subscriber callback), the median
duration of each publish call (synchronous: the delivery to every subscriber, including the time
the woken subscriber takes the CPU), the median time a node takes from its last input to its
first output (publish returned), the core step time of the same node
measured in-process, the CPU time per step of every process (all threads, from the nodes'
final /diagnostics), and the serialisation cost per message (our CDR encoder/decoder vs rclpy's).
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
import warnings
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from iso_core.sim.engine import ExperimentSpec, prepare

DT = 0.0005


def measure(*, quick: bool) -> dict[str, Any]:
    reps = 1 if quick else 3
    duration = 1.0 if quick else 4.0
    out: dict[str, Any] = {"ros_loop_steps_per_s": {}, "ros_real_time_factor": {}, "ros_loop_zeroed_steps_per_s": {},
                           "ros_loop_normal_scheduling_steps_per_s": {}, "ros_loop_breakdown": {}}
    scheduling = ""
    with tempfile.TemporaryDirectory() as tmp:
        specs = _specs(Path(tmp), duration)
        for building, (active, zeroed) in specs.items():
            rates, normal = [], []
            for rep in range(reps):  # default and normal scheduling interleaved (same machine load)
                trace = Path(tmp) / f"trace_{building}" if rep == 0 else None
                info = _run(active, Path(tmp) / f"{building}_{rep}", trace)
                rates.append(info["ros"]["steps_per_s"])
                scheduling = ", ".join(f"{n} {v}" for n, v in sorted(info["ros"].get("scheduling", {}).items()))
                if trace is not None:
                    out["ros_loop_breakdown"][building] = _breakdown(trace, info, active)
                normal.append(_run(active, Path(tmp) / f"{building}_{rep}_normal", None,
                                   rt=False)["ros"]["steps_per_s"])
            out["ros_loop_steps_per_s"][building] = round(statistics.median(rates))
            out["ros_loop_normal_scheduling_steps_per_s"][building] = round(statistics.median(normal))
            out["ros_real_time_factor"][building] = round(statistics.median(rates) * DT, 3)
            out["ros_loop_zeroed_steps_per_s"][building] = round(
                _run(zeroed, Path(tmp) / f"{building}_zeroed", None)["ros"]["steps_per_s"])
    out["ros_loop_serialisation_us"] = _serialisation()
    out["ros_loop_notes"] = (f"active runs, {duration:g} s at dt = 0.5 ms, median of {reps}; 5 processes "
                             f"(recorder included) on {os.cpu_count()} CPUs, load average "
                             f"{os.getloadavg()[0]:.1f} at the end; rmw_fastrtps_cpp, synchronous publishing, isolab "
                             f"Fast DDS profile; scheduling: {scheduling}")
    return out


def _specs(tmp: Path, duration: float) -> dict[str, tuple[ExperimentSpec, ExperimentSpec]]:
    from iso_lab.testing import design_controllers
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        two = design_controllers("two_story", ["F1"], tmp / "controllers")
        six = design_controllers("six_story", ["F_x", "F_y"], tmp / "controllers")
    return {
        "two_story": (ExperimentSpec(config="active", duration_s=duration, pga_g=0.1, controllers=two),
                      ExperimentSpec(config="zeroed", duration_s=duration, pga_g=0.1)),
        "six_story": (ExperimentSpec(building="six_story", config="active", direction="xy", duration_s=duration,
                                     pga_g=0.1, controllers=six),
                      ExperimentSpec(building="six_story", config="zeroed", direction="xy", duration_s=duration,
                                     pga_g=0.1)),
    }


def _run(spec: ExperimentSpec, out: Path, trace: Path | None, rt: bool | None = None) -> dict[str, Any]:
    from iso_lab.harness import run_ros
    old = os.environ.get("ISOLAB_TRACE_DIR")
    if trace is not None:
        os.environ["ISOLAB_TRACE_DIR"] = str(trace)
    try:
        result = run_ros(spec, out, rt=rt)
    finally:
        if trace is not None:
            if old is None:
                os.environ.pop("ISOLAB_TRACE_DIR", None)
            else:
                os.environ["ISOLAB_TRACE_DIR"] = old
    if result.outcome != "completed":
        raise RuntimeError(f"benchmark run {out.name} {result.outcome}: {result.reason}")
    info: dict[str, Any] = json.loads((result.run_dir / "run.json").read_text())
    return info


def _median_us(values: list[int]) -> float:
    return round(statistics.median(values) / 1000.0, 1) if values else float("nan")


def _breakdown(trace: Path, info: dict[str, Any], spec: ExperimentSpec) -> dict[str, Any]:
    """Per-hop latency, node time from last input to output, CPU per step, core step times."""
    tx: dict[tuple[str, int], int] = {}
    tx_start: dict[tuple[str, int], int] = {}
    rx: dict[str, dict[tuple[str, int], int]] = defaultdict(dict)
    for f in trace.glob("*.json"):
        for event, topic, k, t in json.loads(f.read_text()):
            {"tx": tx, "txs": tx_start}.get(event, rx[f.stem])[(topic, k)] = t
    publish = {topic: _median_us([tx[key] - t0 for key, t0 in tx_start.items() if key[0] == topic and key in tx])
               for topic in sorted({t for t, _ in tx_start})}
    hops = {}
    for role, received in rx.items():
        for topic in sorted({t for t, _ in received}):
            lat = [t - tx[(topic, k)] for (tp, k), t in received.items() if tp == topic and (tp, k) in tx]
            hops[f"{topic} -> {role}"] = _median_us(lat)
    # inputs of step k (topic, step offset) and first output, per node
    nodes = {"plant": ([("/table/acceleration", 1), ("/actuators/command", 1)], "/plant/sensors"),
             "estimator": ([("/plant/sensors", 0), ("/table/sensors", 0), ("/actuators/command", 1)],
                           "/estimator/state"),
             "commander": ([("/estimator/state", 0)], "/actuators/command"),
             "table": ([("/plant/base_reaction", 1)], "/table/acceleration")}
    node_us = {}
    for role, (inputs, output) in nodes.items():
        spans = []
        for (topic, k), t_out in tx.items():
            if topic != output or k < 10:
                continue
            t_in = [rx[role].get((i, k - d), -1) for i, d in inputs]
            if min(t_in) >= 0:
                spans.append(t_out - max(t_in))
        node_us[role] = _median_us(spans)
    sensors = sorted(k for topic, k in tx if topic == "/plant/sensors")
    period = [tx[("/plant/sensors", k + 1)] - tx[("/plant/sensors", k)] for k in sensors[10:-10]
              if ("/plant/sensors", k + 1) in tx]
    steps = max(1, int(info["steps"]))
    cpu = {n: round(1e6 * float(v) / steps, 1) for n, v in info["ros"].get("loop_cpu_s", {}).items()}
    return {"step_period_us": _median_us(period), "hop_latency_us": hops, "publish_call_us": publish,
            "node_input_to_output_us": node_us, "core_step_us": _core_steps(spec), "cpu_us_per_step": cpu,
            "cpu_us_per_step_total": round(sum(cpu.values()))}


def _core_steps(spec: ExperimentSpec) -> dict[str, float]:
    """Median in-process time of each node's core call (what the node adds on top is ROS + Python)."""
    prep = prepare(spec)
    n = min(prep.n_steps - 1, 2000)
    times: dict[str, list[float]] = defaultdict(list)
    f_bs, ag_prev, u = np.zeros(3), np.zeros(2), np.zeros(3)
    assert prep.estimator is not None and prep.commander is not None
    for k in range(1, n):
        t0 = time.perf_counter()
        ag, ag_meas, _ = prep.table.step(k, f_bs)
        t1 = time.perf_counter()
        prep.plant.step(u, ag_prev)
        y, _, f_bs = prep.plant.measure()
        t2 = time.perf_counter()
        xhat = prep.estimator.step(y, ag_meas, u)
        t3 = time.perf_counter()
        u, _ = prep.commander.step(k, xhat)
        t4 = time.perf_counter()
        ag_prev = ag
        for name, dt in (("table", t1 - t0), ("plant", t2 - t1), ("estimator", t3 - t2), ("commander", t4 - t3)):
            times[name].append(dt)
    return {name: round(1e6 * statistics.median(v), 1) for name, v in times.items()}


def _serialisation() -> dict[str, float]:
    """us per message: our fixed-layout CDR encode/decode vs rclpy's typed JointState (six-story sensors)."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from iso_core.model.specimens import six_story
    from iso_core.sim.plant_step import PlantStepper
    from iso_lab.nodekit import JointStateCodec
    names = PlantStepper(six_story(), "zeroed", DT).sensor_channels
    codec = JointStateCodec(names)
    values = np.linspace(0.0, 1.0, len(names))
    data = codec.encode(12345, values)
    msg = JointState(name=list(names), position=values.tolist())

    def per_call(fn: Any, n: int = 5000) -> float:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return round(1e6 * (time.perf_counter() - t0) / n, 2)
    return {"channels": len(names), "cdr_encode": per_call(lambda: codec.encode(12345, values)),
            "cdr_decode": per_call(lambda: codec.decode(data)),
            "rclpy_serialize": per_call(lambda: serialize_message(msg)),
            "rclpy_deserialize": per_call(lambda: deserialize_message(data, JointState))}
