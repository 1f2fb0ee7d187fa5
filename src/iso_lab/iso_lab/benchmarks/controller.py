"""Benchmark ``estimator_commander_us_per_step``: estimator + commander step of the largest six-story
controller (F_x: the x/torsion model with 3rd-order actuators, Kanai-Tajimi filter, 10 measurements)."""

from __future__ import annotations

import statistics
import time
import warnings
from typing import Any

import numpy as np

from iso_core.control.catalogue import design_entry, entry
from iso_core.model.specimens import six_story
from iso_core.sim.controller_step import ControllerCommand, EstimatorStep
from iso_core.sim.plant_step import PlantStepper
from iso_core.sim.table_step import TABLE_SENSOR_CHANNELS


def measure(*, quick: bool) -> dict[str, Any]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = design_entry(entry("six_story", "F_x"), r_u_grid=(1e4,), q_w_grid=(1e-6,)).controller
    plant = PlantStepper(six_story(), "active", 0.0005)
    est = EstimatorStep([ctrl], plant.sensor_channels, TABLE_SENSOR_CHANNELS)
    cmd = ControllerCommand([ctrl])
    rng = np.random.default_rng(0)
    n = 2000 if quick else 20000
    y = rng.standard_normal((n, len(plant.sensor_channels))) * 1e-2
    yt = rng.standard_normal((n, 2)) * 1e-2
    u = np.zeros(3)
    samples = []
    for k in range(n):
        t0 = time.perf_counter()
        xhat = est.step(y[k], yt[k], u)
        u, _ = cmd.step(k + 1, xhat)
        samples.append(time.perf_counter() - t0)
    return {"estimator_commander_us_per_step": round(1e6 * statistics.median(samples), 2),
            "estimator_commander_states": ctrl.n_states,
            "estimator_commander_measurements": len(ctrl.measurements)}
