"""Measured transfer functions for identification from recorded BLWN runs (SPEC 6.1, Eq. 5.1).

A run directory (``run.json`` + ``bag/``) is classified by what it excited:

* actuator BLWN with the table at rest (``excitation`` 'none', BLWN commands): the actuator inputs
  whose recorded command ``/actuators/command`` varies;
* ground BLWN with zero commands: the ground acceleration ``/table/acceleration`` along the axes
  the table was driven.

Each run gives the matrix H1 estimate over all the inputs it excited (several actuators at once
with independent BLWN, SPEC 6.1); for every input of the identified direction the column is taken
from the run in which that input was excited most strongly relative to the other inputs of its kind
(the "larger BLWN on the one being identified" of SPEC 6.1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iso_core.analysis.bag_reader import BagError, read_bag
from iso_core.analysis.identification import IdentificationError, SimoData, estimate_frf
from iso_core.model.plant import ACTUATORS, assemble
from iso_core.model.specimens import SPECIMENS, specimen
from iso_core.sim.rundir import read_run_json

__all__ = ["DIRECTIONS", "IdentificationRuns", "RunSummary", "direction_inputs", "load_identification_runs"]

Array = NDArray[np.float64]
DIRECTIONS = ("x", "y")
SENSORS = "/plant/sensors"
COMMANDS = "/actuators/command"
TABLE = "/table/acceleration"


@dataclass(frozen=True)
class RunSummary:
    """One run as used: what it excited and which model inputs were taken from it."""

    path: str
    duration_s: float
    excited: tuple[str, ...]
    rms: dict[str, float]
    used_for: tuple[str, ...]
    n_averages: int

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "duration_s": round(self.duration_s, 3), "excited": list(self.excited),
                "rms": {k: float(v) for k, v in self.rms.items()}, "used_for": list(self.used_for),
                "n_averages": self.n_averages}


@dataclass(frozen=True)
class IdentificationRuns:
    """Measured transfer functions of one direction from a set of consistent runs."""

    building: str
    config: str
    direction: str
    dt: float
    outputs: tuple[str, ...]
    data: tuple[SimoData, ...]
    runs: tuple[RunSummary, ...]


def direction_inputs(config: str, direction: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Model inputs of a direction: ``(actuator commands, ground accelerations)``."""
    if direction not in DIRECTIONS:
        raise IdentificationError(f"direction must be 'x' or 'y', got {direction!r}")
    acts: tuple[str, ...] = () if config == "passive" else (("u_y",) if direction == "y" else ("u_x1", "u_x2"))
    return acts, (f"ag_{direction}",)


@dataclass
class _Run:
    path: Path
    info: dict[str, Any]
    signals: dict[str, Array]
    y: Array
    dt: float
    excited: list[str]


def _read_run(path: Path, outputs: Sequence[str], *, config: str) -> _Run:
    info = read_run_json(path)
    dt = float(info.get("dt", 0.0))
    topics = [SENSORS, TABLE] + ([COMMANDS] if config != "passive" else [])
    bag = read_bag(path, topics=topics)
    n = min(len(bag.topic(t)) for t in topics)
    stamps = bag.topic(SENSORS).stamps_ns[:n]
    for t in topics[1:]:
        if not np.array_equal(bag.topic(t).stamps_ns[:n], stamps):
            raise IdentificationError(f"{path}: topics {SENSORS} and {t} are not sampled at the same stamps")
    if n > 1:
        # the recorded sample period must be the run.json one
        dt_bag = float(np.median(np.diff(stamps))) * 1e-9
        if not np.isclose(dt_bag, dt, rtol=1e-6):
            raise IdentificationError(f"{path}: bag sample period {dt_bag:g} s differs from run.json dt {dt:g} s")
    y = np.column_stack([bag.channel(SENSORS, o)[:n] for o in outputs])
    signals: dict[str, Array] = {}
    if config != "passive":
        names = bag.topic(COMMANDS).names
        for a in ACTUATORS:
            if a in names:
                signals[f"u_{a}"] = np.asarray(bag.channel(COMMANDS, a)[:n], dtype=float)
    for ax in ("x", "y"):
        signals[f"ag_{ax}"] = np.asarray(bag.channel(TABLE, f"linear.{ax}")[:n], dtype=float)
    spec = info.get("spec") if isinstance(info.get("spec"), dict) else None
    excited = [k for k, v in signals.items() if k.startswith("u_") and np.std(v) > 0]
    if spec is not None and "excitation" in spec:
        if spec.get("excitation") != "none":
            axes = ("y",) if spec.get("direction", "y") == "y" else ("x", "y")
            excited += [f"ag_{ax}" for ax in axes]
    elif not excited:
        # no spec recorded: a run with zero commands is taken as a ground-excitation run
        excited += [k for k in ("ag_x", "ag_y") if np.std(signals[k]) > 0]
    return _Run(path=path, info=info, signals=signals, y=y, dt=dt, excited=excited)


def load_identification_runs(run_dirs: Sequence[str | Path], *, direction: str, building: str | None = None,
                             segment_s: float = 16.0, overlap: float = 0.5) -> IdentificationRuns:
    """Read BLWN runs and estimate the transfer functions of ``direction`` (Eq. 5.1).

    Parameters
    ----------
    run_dirs
        Run directories (``run.json`` + ``bag/``) of the same building, configuration and ``dt``.
    direction
        ``'y'`` (inputs ``u_y``, ``ag_y``) or ``'x'`` (``u_x1``, ``u_x2``, ``ag_x``).
    building
        If given, the runs must be of this building.
    segment_s, overlap
        Welch segment length [s] and overlap of the spectral estimates.

    Raises
    ------
    IdentificationError
        Inconsistent runs (buildings, configurations, dt, channels), aborted runs, an input of the
        direction that no run excites, or data too short for the segments.
    """
    if not run_dirs:
        raise IdentificationError("no run directories given")
    if direction not in DIRECTIONS:
        raise IdentificationError(f"direction must be 'x' or 'y', got {direction!r}")
    infos: list[tuple[Path, dict[str, Any]]] = []
    for r in run_dirs:
        path = Path(r)
        try:
            infos.append((path, read_run_json(path)))
        except (FileNotFoundError, ValueError) as exc:
            raise IdentificationError(str(exc)) from None
    first_path, first = infos[0]
    for key in ("building", "config"):
        for path, info in infos:
            if info.get(key) != first.get(key):
                raise IdentificationError(f"inconsistent runs: {path} is {key} {info.get(key)!r} but {first_path} "
                                          f"is {first.get(key)!r}")
    for path, info in infos:
        if not np.isclose(float(info.get("dt", np.nan)), float(first.get("dt", np.nan)), rtol=1e-9):
            raise IdentificationError(f"inconsistent runs: {path} has dt {info.get('dt')} s but {first_path} has "
                                      f"dt {first.get('dt')} s")
        if info.get("outcome") not in ("completed", None):
            raise IdentificationError(f"{path} did not complete ({info.get('outcome')}: {info.get('reason', '')})")
    bname, config = str(first.get("building")), str(first.get("config"))
    if building is not None and bname != building:
        raise IdentificationError(f"the runs are of building {bname!r}, not {building!r}")
    if bname not in SPECIMENS:
        raise IdentificationError(f"unknown building {bname!r} in {first_path}/run.json")
    outputs = assemble(specimen(bname), config, direction).sensor_channels
    actuators, ground = direction_inputs(config, direction)
    needed = (*actuators, *ground)
    runs: list[_Run] = []
    for path, _ in infos:
        try:
            run = _read_run(path, outputs, config=config)
        except (BagError, KeyError) as exc:
            raise IdentificationError(str(exc).strip("'\"")) from None
        if not run.excited:
            raise IdentificationError(f"{path} excites nothing (zero commands and the table at rest)")
        runs.append(run)

    def share(run: _Run, name: str) -> float:
        if name not in run.excited:
            return -1.0
        kind = name.split("_")[0]
        rms = {k: float(np.std(run.signals[k])) for k in run.excited if k.split("_")[0] == kind}
        return rms[name] / max(rms.values())

    chosen: dict[str, int] = {}
    for name in needed:
        shares = [share(run, name) for run in runs]
        best = int(np.argmax(shares))
        if shares[best] <= 0:
            what = "a ground BLWN run (commands zero)" if name.startswith("ag_") else \
                f"an actuator BLWN run on {name[2:]} (table at rest)"
            raise IdentificationError(f"no run excites {name}: add {what}")
        chosen[name] = best
    data: list[SimoData] = []
    summaries: list[RunSummary] = []
    for i, run in enumerate(runs):
        used = [name for name in needed if chosen[name] == i]
        n_avg = 0
        if used:
            u = np.column_stack([run.signals[k] for k in run.excited])
            kinds = ["actuator" if k.startswith("u_") else "ground" for k in run.excited]
            est = estimate_frf(u, run.y, run.dt, inputs=run.excited, outputs=outputs, kinds=kinds,
                               segment_s=segment_s, overlap=overlap, source=str(run.path))
            data += [d for d in est if d.input in used]
            n_avg = est[0].n_averages
        summaries.append(RunSummary(path=str(run.path), duration_s=run.y.shape[0] * run.dt,
                                    excited=tuple(run.excited),
                                    rms={k: float(np.std(run.signals[k])) for k in run.excited},
                                    used_for=tuple(used), n_averages=n_avg))
    data.sort(key=lambda d: needed.index(d.input))
    return IdentificationRuns(building=bname, config=config, direction=direction, dt=runs[0].dt,
                              outputs=tuple(outputs), data=tuple(data), runs=tuple(summaries))
