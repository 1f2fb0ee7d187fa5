"""Synthetic run directories for tests of the analysis (private; not used by the lab itself).

:func:`write_run` writes a run directory shaped like the engine's (``bag/`` through
:class:`iso_core.sim.bag_writer.BagWriter`, ``run.json`` through :func:`iso_core.sim.rundir.write_run_json`)
from given arrays, so analysis results can be checked against known answers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from iso_core.sim.bag_writer import BagWriter
from iso_core.sim.rundir import prepare_run_dir, write_run_json

__all__ = ["write_run"]


def write_run(run_dir: Path | str, *, dt: float, truth: Mapping[str, ArrayLike], ground_y: ArrayLike,
              ground_x: ArrayLike | None = None, sensors: Mapping[str, ArrayLike] | None = None,
              commands: Mapping[str, ArrayLike] | None = None, computed: Mapping[str, ArrayLike] | None = None,
              building: str = "two_story", config: str = "zeroed", direction: str = "y",
              excitation: Mapping[str, Any] | None = None, outcome: str = "completed", reason: str = "",
              drop: Mapping[str, Sequence[int]] | None = None) -> Path:
    """Write a run directory holding the given channels, one message per topic per step.

    Parameters
    ----------
    run_dir
        Directory to create (must not hold a run).
    dt
        Sample period [s]; step ``k = 1..n`` is stamped ``k dt``.
    truth, sensors
        Channel name -> ``(n,)`` samples for ``/plant/truth`` and ``/plant/sensors`` (default sensors:
        ``disp_base_y`` = zeros).
    ground_y, ground_x
        Ground acceleration ``linear.y`` (and ``linear.x``, default zeros) on ``/table/acceleration``.
    commands, computed
        Optional joints -> samples for ``/actuators/command`` and ``/controller/command_computed``.
    building, config, direction, excitation, outcome, reason
        ``run.json`` fields (excitation default: ground modified BLWN).
    drop
        Topic -> step indices (0-based) whose message is left out (missing steps).
    """
    ay = np.asarray(ground_y, dtype=float)
    n = ay.shape[0]
    ax = np.zeros(n) if ground_x is None else np.asarray(ground_x, dtype=float)
    sensors = {"disp_base_y": np.zeros(n)} if sensors is None else sensors
    blocks: dict[str, tuple[list[str], np.ndarray]] = {}
    for topic, channels in (("/plant/truth", truth), ("/plant/sensors", sensors),
                            ("/actuators/command", commands), ("/controller/command_computed", computed)):
        if channels:
            names = list(channels)
            values = np.column_stack([np.asarray(channels[k], dtype=float) for k in names])
            if values.shape[0] != n:
                raise ValueError(f"{topic}: {values.shape[0]} samples, ground has {n}")
            blocks[topic] = (names, values)
    skip = {topic: set(steps) for topic, steps in (drop or {}).items()}
    out = prepare_run_dir(Path(run_dir))
    dt_ns = int(round(dt * 1e9))
    with BagWriter(out / "bag") as bag:
        clock = bag.add_clock("/clock")
        accel = bag.add_accel("/table/acceleration", "table")
        writers = {topic: bag.add_joint_state(topic, names) for topic, (names, _) in blocks.items()}
        for k in range(n):
            stamp = (k + 1) * dt_ns
            clock(stamp)
            if k not in skip.get("/table/acceleration", ()):
                accel(stamp, (ax[k], ay[k], 0.0), (0.0, 0.0, 0.0))
            for topic, write in writers.items():
                if k not in skip.get(topic, ()):
                    write(stamp, blocks[topic][1][k])
    info = {
        "software": {"name": "isolab", "version": "test"},
        "engine": "synthetic",
        "building": building,
        "config": config,
        "spec": {"direction": direction, "command": "blwn" if commands else "zero"},
        "dt": dt,
        "dt_ns": dt_ns,
        "excitation": dict(excitation) if excitation is not None else
        {"excitation": "blwn", "direction": direction, "kind": "modified_blwn", "drive_peak_acc_g": 0.05},
        "controller": None,
        "outcome": outcome,
        "reason": reason,
        "steps": n,
    }
    write_run_json(out, info)
    return out
