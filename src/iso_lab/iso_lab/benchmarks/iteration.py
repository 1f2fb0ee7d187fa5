"""Benchmark ``iteration_run_s``: wall time of one transfer-function iteration run (SPEC 5).

One iteration run = write the candidate drive file, play it in a recorded run (bag + run.json) of a
40 s record at 2 kHz (El Centro, two-story zeroed, 0.1 g), read the achieved table acceleration back
from the bag, compute the error and the drive update. Measured for the in-process engine and, when
``iso_lab.harness.run_ros`` exists, for the ROS graph.
"""

from __future__ import annotations

import statistics
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["measure"]

DURATION_S = 40.0
DT = 0.0005


def _one_run(engine: Any, tmp: Path, rep: int) -> float:
    import dataclasses

    from iso_core.excitation.drive_file import DriveFile, NotConvergedDriveWarning, drive_key_for_spec, save_drive
    from iso_core.excitation.iteration import FrfEstimate, nrms_error, regularised_inverse
    from iso_core.model.table import TableParams, frequency_response
    from iso_core.sim.engine import ExperimentSpec, prepare
    from iso_lab.commands.iterate import _read_run

    spec = ExperimentSpec(building="two_story", config="zeroed", excitation="elcentro", pga_g=0.1,
                          duration_s=DURATION_S, dt=DT)
    target = np.array(prepare(dataclasses.replace(spec, table_mode="bypass")).table.signal)
    table = TableParams.default()
    f = np.linspace(0.0, 0.5 / DT, 4001)
    inv = regularised_inverse(FrfEstimate.from_response(f, frequency_response(table, f), DT), target,
                              strokes=table.strokes)
    drive = inv.initial_drive(target)
    key = drive_key_for_spec(spec)
    t0 = time.perf_counter()
    path = save_drive(tmp / f"drive_{rep}.npz", DriveFile(key=key, drive=drive, target=target, status="candidate"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotConvergedDriveWarning)
        result = engine(dataclasses.replace(spec, drive_file=str(path)), tmp / f"run_{rep}")
    _, achieved = _read_run(tmp / f"run_{rep}", target.shape[0])
    nrms_error(target, achieved)
    inv.update_drive(drive, target, achieved)
    wall = time.perf_counter() - t0
    if result.outcome != "completed":
        raise RuntimeError(f"benchmark iteration run {result.outcome}: {result.reason}")
    return wall


def measure(*, quick: bool = False) -> dict[str, Any]:
    """``{'iteration_run_s': {'inproc': s, 'ros': s or None, 'note': ...}}`` (median of 1 or 3 runs)."""
    from iso_core.sim.engine import run_experiment
    reps = 1 if quick else 3
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        out["inproc"] = round(statistics.median(_one_run(run_experiment, Path(tmp), r) for r in range(reps)), 2)
        try:
            from iso_lab.harness import run_ros  # type: ignore[attr-defined]
        except (ImportError, AttributeError):
            out["ros"] = None
            note = "ros: null because iso_lab.harness.run_ros does not exist yet"
        else:
            out["ros"] = round(statistics.median(_one_run(run_ros, Path(tmp), 100 + r) for r in range(reps)), 2)
            note = "ros: the same run through the ROS node graph"
    out["note"] = (f"one iteration run: drive file + recorded {DURATION_S:.0f} s El Centro run at {1 / DT:.0f} Hz "
                   f"(two-story zeroed) + bag read + error + drive update; median of {reps}; {note}")
    return {"iteration_run_s": out}
