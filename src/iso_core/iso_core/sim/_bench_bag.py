"""Benchmark of bag I/O: encode, write (encode + rosbags MCAP write) and read back into arrays.

``bench_bag_io()`` writes a bag shaped like the engine's (every loop topic of
:mod:`iso_core.topics`, one message per topic per step, random channel values, a diagnostics
message every 0.5 s of sim time) and returns the figures as a dict for ``isolab bench``.
Timings are wall-clock and machine dependent; tests only check the keys.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from iso_core.sim import cdr
from iso_core.sim.bag_writer import BagWriter, Compression

__all__ = ["BENCH_CHANNELS", "bench_bag_io"]

BENCH_CHANNELS: dict[str, int] = {
    "/table/sensors": 2,
    "/plant/sensors": 8,
    "/plant/truth": 24,
    "/actuators/command": 3,
    "/controller/command_computed": 3,
    "/estimator/state": 14,
}
"""JointState topics of the benchmark bag and their channel counts (about the engine's)."""

_DT_NS = 500_000
_DIAG_EVERY = 1000


def _step_writer(bag: BagWriter) -> Callable[[int, np.ndarray], None]:
    """Register every loop topic; return ``step(stamp_ns, row)`` writing one message per topic."""
    clock = bag.add_clock("/clock")
    accel = bag.add_accel("/table/acceleration", "table")
    drive = bag.add_vector3("/table/drive", "table")
    wrench = bag.add_wrench("/plant/base_reaction", "table")
    joints = [
        (bag.add_joint_state(name, [f"{name.strip('/').replace('/', '_')}_{i}" for i in range(n)]), n)
        for name, n in BENCH_CHANNELS.items()
    ]
    zero = (0.0, 0.0, 0.0)

    def step(stamp: int, row: np.ndarray) -> None:
        clock(stamp)
        accel(stamp, (row[0], row[1], 0.0), zero)
        drive(stamp, (row[2], row[3], 0.0))
        wrench(stamp, (row[4], row[5], 0.0), (0.0, 0.0, row[6]))
        for write, n in joints:
            write(stamp, row[:n])

    return step


def _encode_only(n_steps: int, values: np.ndarray) -> float:
    """Seconds to encode (no write) the JointState messages of ``n_steps`` steps."""
    encoders = [cdr.JointStateEncoder([f"c{i}" for i in range(n)]) for n in BENCH_CHANNELS.values()]
    widths = list(BENCH_CHANNELS.values())
    start = time.perf_counter()
    for k in range(n_steps):
        row = values[k]
        for encode, n in zip(encoders, widths, strict=True):
            encode(k * _DT_NS, row[:n])
    return time.perf_counter() - start


def bench_bag_io(
    n_steps: int = 20000, *, compression: Compression = "zstd", directory: Path | None = None, seed: int = 0
) -> dict[str, Any]:
    """Write and read a benchmark bag; return the figures.

    Parameters
    ----------
    n_steps
        Loop steps to write (10 messages each).
    compression
        MCAP chunk compression of the bag.
    directory
        Where to create the bag (default: a temporary directory, removed afterwards).
    seed
        Seed of the random channel values.

    Returns
    -------
    dict
        ``messages``, ``steps``, ``write_s``, ``write_us_per_msg`` (encode + write),
        ``encode_us_per_msg`` (JointState encode alone), ``messages_per_s``, ``steps_per_s``,
        ``bytes``, ``bytes_per_msg``, ``read_s``, ``read_us_per_msg``, ``compression``.
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    values = np.random.default_rng(seed).normal(size=(n_steps, max(BENCH_CHANNELS.values())))
    with tempfile.TemporaryDirectory(prefix="isolab-bench-", dir=directory) as tmp:
        bag_dir = Path(tmp) / "bag"
        write_s, messages = _write(bag_dir, n_steps, values, compression)
        size = sum(path.stat().st_size for path in bag_dir.iterdir())
        from iso_core.analysis.bag_reader import read_bag

        start = time.perf_counter()
        data = read_bag(bag_dir)
        read_s = time.perf_counter() - start
        if sum(len(topic) for topic in data.topics.values()) != messages:
            raise RuntimeError("benchmark bag read back with a different message count")
    encode_s = _encode_only(n_steps, values)
    return {
        "compression": compression,
        "steps": n_steps,
        "messages": messages,
        "write_s": write_s,
        "write_us_per_msg": write_s / messages * 1e6,
        "encode_us_per_msg": encode_s / (n_steps * len(BENCH_CHANNELS)) * 1e6,
        "messages_per_s": messages / write_s,
        "steps_per_s": n_steps / write_s,
        "bytes": size,
        "bytes_per_msg": size / messages,
        "read_s": read_s,
        "read_us_per_msg": read_s / messages * 1e6,
    }


def _write(bag_dir: Path, n_steps: int, values: np.ndarray, compression: Compression) -> tuple[float, int]:
    """Write the benchmark bag; return (seconds including close, messages written)."""
    start = time.perf_counter()
    with BagWriter(bag_dir, compression=compression) as bag:
        step = _step_writer(bag)
        for k in range(n_steps):
            stamp = k * _DT_NS
            step(stamp, values[k])
            if k % _DIAG_EVERY == 0:
                bag.write_diagnostics(stamp, [{"level": 0, "name": "bench", "values": {"k": str(k)}}])
        messages = bag.message_count
    return time.perf_counter() - start, messages
