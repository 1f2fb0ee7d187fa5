"""Benchmark figures for ``isolab bench`` (medians of repeated measurements; never asserted in tests)."""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["run_benchmarks"]


def _plant_table_steps_per_s(building: str, n_steps: int) -> float:
    from iso_core.model.specimens import specimen
    from iso_core.sim.plant_step import PlantStepper
    from iso_core.sim.table_step import TableStep
    dt = 0.0005
    t = np.arange(n_steps) * dt
    drive = np.column_stack([1e-3 * np.sin(2 * np.pi * 1.3 * t), 2e-3 * np.sin(2 * np.pi * 0.9 * t)])
    table = TableStep(drive, dt)
    plant = PlantStepper(specimen(building), "zeroed", dt)
    u = np.zeros(plant.n_u)
    ag_prev, f_prev = np.zeros(2), np.zeros(3)
    t0 = time.perf_counter()
    for k in range(1, n_steps):
        ag, _, _ = table.step(k, f_prev)
        plant.step(u, ag_prev)
        _, _, f_prev = plant.measure()
        ag_prev = ag
    return (n_steps - 1) / (time.perf_counter() - t0)


def run_benchmarks(*, quick: bool = False) -> dict[str, Any]:
    """Return the figures of issue 2: plant steps/s, recorded-run steps/s, bag bytes per sim second."""
    from iso_core.sim.engine import ExperimentSpec, run_experiment
    reps = 1 if quick else 3
    n = 5000 if quick else 20000
    figures: dict[str, Any] = {"plant_steps_per_s": {}}
    for building in ("two_story", "six_story"):
        rates = [_plant_table_steps_per_s(building, n) for _ in range(reps)]
        figures["plant_steps_per_s"][building] = round(statistics.median(rates))
    duration = 5.0 if quick else 20.0
    rates, sizes = [], []
    for rep in range(reps):
        with tempfile.TemporaryDirectory() as tmp:
            spec = ExperimentSpec(building="six_story", config="zeroed", excitation="elcentro", pga_g=0.1,
                                  duration_s=duration, direction="xy", seed=rep)
            t0 = time.perf_counter()
            res = run_experiment(spec, Path(tmp) / "run")
            wall = time.perf_counter() - t0
            rates.append(res.steps / wall)
            sizes.append(sum(f.stat().st_size for f in (Path(tmp) / "run" / "bag").iterdir()) / duration)
    figures["recorded_run_steps_per_s"] = round(statistics.median(rates))
    figures["bag_bytes_per_sim_s"] = round(statistics.median(sizes))
    figures.update(_module_benchmarks(quick))
    figures["notes"] = ("plant+table, six-story/two-story zeroed nonlinear plant at dt = 0.5 ms; recorded run: "
                        f"six-story zeroed bi-directional El Centro, {duration:.0f} s, MCAP zstd chunks; "
                        f"median of {reps}")
    return figures


def _module_benchmarks(quick: bool) -> dict[str, Any]:
    """Figures of every module in :mod:`iso_lab.benchmarks`."""
    import importlib
    import pkgutil

    from iso_lab import benchmarks
    out: dict[str, Any] = {}
    for info in sorted(pkgutil.iter_modules(benchmarks.__path__), key=lambda m: m.name):
        out.update(importlib.import_module(f"iso_lab.benchmarks.{info.name}").measure(quick=quick))
    return out
