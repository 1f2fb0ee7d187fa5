"""Benchmark ``analysis_3min_blwn_s``: load and fully evaluate a 3-minute 2 kHz ground-BLWN run.

The run (two-story, zeroed control, 180 s modified BLWN at dt = 0.5 ms, 360 000 steps) is generated
with the in-process engine in a temporary directory first; its generation is not timed. Timed:
:func:`iso_core.analysis.run_data.load_run` plus :func:`iso_core.analysis.evaluation.evaluate_run`
(transfer functions, peak picking, mode shapes, band RMS, time-domain peaks and RMS) plus the JSON
figures. Target: under 20 s.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["measure"]


def measure(*, quick: bool) -> dict[str, Any]:
    """``{'analysis_3min_blwn_s': seconds}`` (median of 3 analyses, 1 with ``quick``)."""
    from iso_core.analysis.evaluation import evaluate_run
    from iso_core.analysis.run_data import ANALYSIS_TOPICS, load_run
    from iso_core.sim.engine import ExperimentSpec, run_experiment

    reps = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "blwn_zeroed"
        run_experiment(ExperimentSpec(building="two_story", config="zeroed", excitation="blwn", duration_s=180), out)
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            evaluation = evaluate_run(load_run(out, topics=ANALYSIS_TOPICS))
            evaluation.to_dict()
            times.append(time.perf_counter() - t0)
    return {"analysis_3min_blwn_s": round(statistics.median(times), 2)}
