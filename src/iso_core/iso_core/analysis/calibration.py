"""Calibration of the two-story model against SPEC Table 7.2 (SPEC section 9).

Natural frequencies are measured as the study measured them: peak picking of transfer functions
from the achieved ground acceleration to the absolute floor accelerations, estimated from simulated
ground-BLWN runs of the nonlinear truth plant; the model's eigenvalues are reported beside them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iso_core.analysis.peaks import pick_peaks
from iso_core.analysis.tf import transfer_function
from iso_core.model import specimens
from iso_core.model.plant import assemble
from iso_core.sim.engine import ExperimentSpec, simulate

__all__ = ["TABLE_7_2", "CalibrationResult", "calibrate", "fit_linear_parameters"]

Array = NDArray[np.float64]
TABLE_7_2: dict[str, tuple[float, float, float]] = {"passive": (2.6, 10.5, 20.5), "zeroed": (6.0, 13.8, 21.3)}
"""Measured natural frequencies [Hz], two-story, y direction (SPEC Table 7.2)."""


@dataclass(frozen=True)
class CalibrationResult:
    """Peak-picked and eigenvalue frequencies [Hz] of the first three y modes per configuration."""

    peak_hz: dict[str, list[float]]
    eig_hz: dict[str, list[float]]
    damping: dict[str, list[float]]

    def errors(self) -> dict[str, list[float]]:
        """Relative error of the peak-picked frequencies against Table 7.2."""
        return {c: [(f - t) / t for f, t in zip(self.peak_hz[c], TABLE_7_2[c], strict=False)]
                for c in TABLE_7_2}

    @property
    def within_10_percent(self) -> bool:
        errs = self.errors()
        return all(len(self.peak_hz[c]) == 3 and all(abs(e) <= 0.10 for e in errs[c]) for c in errs)


def eigen_frequencies(building: str, config: str, n: int = 3) -> list[float]:
    """First ``n`` natural frequencies |lambda| / 2 pi of the linear y subsystem."""
    model = assemble(specimens.specimen(building), config, "y").ss
    return [float(f) for f in model.natural_frequencies_hz()[:n]]


def calibrate(*, building: str = "two_story", duration_s: float = 180.0, pga_g: float = 0.1,
              seed: int = 0, on_config: Callable[[str], None] | None = None) -> CalibrationResult:
    """Simulate ground BLWN for passive and zeroed isolation and peak-pick the first 3 y modes."""
    peak_hz: dict[str, list[float]] = {}
    eig_hz: dict[str, list[float]] = {}
    damping: dict[str, list[float]] = {}
    for config in ("passive", "zeroed"):
        if on_config is not None:
            on_config(config)
        spec = ExperimentSpec(building=building, config=config, excitation="blwn", pga_g=pga_g,
                              duration_s=duration_s, seed=seed)
        _, data = simulate(spec)
        truth = list(data_channels := _truth_names(building, config))
        ag = data["ag"][:, 1]
        mags = []
        for name in data_channels:
            if name.startswith("true_acc_") and name.endswith("_y"):
                fr = transfer_function(ag, data["z"][:, truth.index(name)], spec.dt, segment_s=8.0)
                mags.append(np.abs(fr.H) / np.max(np.abs(fr.H[(fr.f_hz > 0.5) & (fr.f_hz < 40)])))
        f = fr.f_hz
        peaks = pick_peaks(f, np.max(mags, axis=0), n=3, band_hz=(1.0, 35.0), prominence_db=3.0,
                           smooth_bins=5)
        peak_hz[config] = [p.f_hz for p in peaks]
        damping[config] = [p.damping for p in peaks]
        eig_hz[config] = eigen_frequencies(building, config)
    return CalibrationResult(peak_hz=peak_hz, eig_hz=eig_hz, damping=damping)


def _truth_names(building: str, config: str) -> tuple[str, ...]:
    from iso_core.model.plant import assemble as _assemble
    return _assemble(specimens.specimen(building), config, "full").truth_channels


def fit_linear_parameters() -> dict[str, float]:
    """Least-squares fit of dish radius, stiffness factor, base mass and K_P to Table 7.2 using the
    linear model's eigenvalues (the starting point; ``calibrate`` then checks by peak picking)."""
    from scipy.optimize import least_squares

    saved = dict(specimens.CALIBRATED)
    target = np.array(TABLE_7_2["passive"] + TABLE_7_2["zeroed"])

    def residual(p: Array) -> Array:
        specimens.CALIBRATED.update(dish_radius_in=p[0], stiffness_factor=p[1], base_mass_lb=p[2],
                                    K_P_mA_per_in=p[3])
        f = np.array(eigen_frequencies("two_story", "passive") + eigen_frequencies("two_story", "zeroed"))
        return (f - target) / target

    try:
        x0 = [saved["dish_radius_in"], saved["stiffness_factor"], saved["base_mass_lb"], saved["K_P_mA_per_in"]]
        sol = least_squares(residual, x0, bounds=([0.2, 0.2, 100, 0.1], [3.0, 2.0, 2000, 10]))
    finally:
        specimens.CALIBRATED.clear()
        specimens.CALIBRATED.update(saved)
    keys = ("dish_radius_in", "stiffness_factor", "base_mass_lb", "K_P_mA_per_in")
    return {k: float(v) for k, v in zip(keys, sol.x, strict=True)}
