"""In-process reference engine: the lock-step loop of ARCHITECTURE.md section 3 in one process.

It chains the same step functions the ROS nodes call (table, plant; estimator and commander where a
controller is used), records every loop topic with one message per step to a rosbag2 bag, and
writes ``run.json``. Everything is validated before the run directory is created.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import iso_core
from iso_core.control.artifact import content_hash, load_artifact
from iso_core.control.h2lqg import H2LQGController
from iso_core.excitation.blwn import blwn, modified_blwn
from iso_core.excitation.drive import drive_acceleration, naive_drive
from iso_core.model.plant import ACTUATORS, CONFIGS
from iso_core.model.specimens import SPECIMENS, specimen
from iso_core.sim.bag_writer import BagWriter
from iso_core.sim.controller_step import ControllerCommand, EstimatorStep
from iso_core.sim.plant_step import PlantStepper
from iso_core.sim.rundir import prepare_run_dir, write_run_json
from iso_core.sim.table_step import TABLE_SENSOR_CHANNELS, TableStep
from iso_core.units import IN, G

__all__ = ["ArraySink", "ExperimentSpec", "PreparedExperiment", "RunResult", "divergence_reason", "prepare",
           "run_experiment", "run_info", "simulate"]

Array = NDArray[np.float64]
ProgressFn = Callable[[int, int], None]
DIAGNOSTICS_PERIOD_S = 1.0
DIVERGENCE_DISP = 10.0 * IN
"""Base displacement beyond which a run is aborted as diverged (bearing travel is 7 in)."""


def divergence_reason(z: NDArray[np.float64], k: int, dt: float) -> str | None:
    """Why step ``k`` ends the run as diverged (truth ``z`` non-finite, or a base displacement beyond
    :data:`DIVERGENCE_DISP`), or None. Used after every step by both engines (same reason text)."""
    if np.all(np.isfinite(z)) and abs(z[0]) < DIVERGENCE_DISP and abs(z[1]) < DIVERGENCE_DISP:
        return None
    return f"response diverged at t = {k * dt:.4f} s (base displacement beyond 10 in or NaN)"


@dataclass(frozen=True)
class ExperimentSpec:
    """What to run. Validated by :func:`prepare` (one clear error per bad field).

    excitation
        'blwn' (modified BLWN table drive, SPEC 4), 'none' (table at rest), a record key of
        :mod:`iso_core.excitation.records` ('elcentro', 'kobe', 'synthetic', ...) or an AT2 path.
    pga_g
        Target peak ground acceleration [g] (records and BLWN; default 0.1 g for records, 0.05 g BLWN).
    direction
        'y' (unidirectional along y, the two-story programme) or 'xy' (bi-directional).
    table_mode
        'drive' (record double-integrated into an uncompensated drive, played by the table model)
        or 'bypass' (achieved = target acceleration, idealised).
    command
        'zero' or 'blwn' (prescribed open-loop actuator BLWN on ``command_actuators``, SPEC 6.1).
    """

    building: str = "two_story"
    config: str = "passive"
    excitation: str = "elcentro"
    pga_g: float | None = None
    duration_s: float | None = None
    seed: int = 0
    dt: float = 0.0005
    direction: str = "y"
    table_mode: str = "drive"
    bearing: str = "nonlinear"
    command: str = "zero"
    command_rms_m: float = 0.5e-3
    command_actuators: tuple[str, ...] = ("y",)
    controllers: tuple[str, ...] = ()
    """Controller artifact files (one, or the x and y controllers of the six-story building)."""
    controller_mode: str = "active"
    """'active' (closed loop) or 'open_loop' (loop-gain test: the BLWN command is applied, the
    controller's u_o = -K xhat is recorded but not applied, SPEC 7)."""
    pre_run_s: float = 0.5
    """Quiet window before the excitation in which the controller measures the DC offsets."""
    drive_file: str | None = None
    """Iterated table drive (``isolab iterate``, SPEC 5) played instead of the uncompensated drive
    (records with table_mode 'drive'); refused if it was found for another run, warned about if it
    did not converge (:mod:`iso_core.excitation.drive_file`)."""


@dataclass
class PreparedExperiment:
    """A validated experiment: step functions built and signals generated, nothing written yet."""

    spec: ExperimentSpec
    n_steps: int
    table: TableStep
    plant: PlantStepper
    commands: Array
    excitation_info: dict[str, Any]
    estimator: EstimatorStep | None = None
    commander: ControllerCommand | None = None
    controller_info: list[dict[str, Any]] | None = None


@dataclass(frozen=True)
class RunResult:
    """Where a run went and how it ended."""

    run_dir: Path
    outcome: str
    reason: str
    steps: int
    wall_s: float


def _check(cond: bool, message: str) -> None:
    if not cond:
        raise ValueError(message)


def prepare(spec: ExperimentSpec) -> PreparedExperiment:
    """Validate ``spec`` and build the step functions and signals (raises ``ValueError``)."""
    _check(spec.building in SPECIMENS, f"unknown building {spec.building!r}; choose one of {', '.join(SPECIMENS)}")
    _check(spec.config in CONFIGS, f"unknown configuration {spec.config!r}; choose one of {', '.join(CONFIGS)}")
    _check(isinstance(spec.dt, float | int) and np.isfinite(spec.dt) and spec.dt > 0,
           f"dt must be positive, got {spec.dt!r}")
    _check(spec.duration_s is None or (np.isfinite(spec.duration_s) and spec.duration_s > 0),
           f"duration must be positive, got {spec.duration_s!r}")
    _check(spec.pga_g is None or (np.isfinite(spec.pga_g) and spec.pga_g > 0),
           f"PGA must be positive, got {spec.pga_g!r}")
    _check(spec.direction in ("y", "xy"), f"direction must be 'y' or 'xy', got {spec.direction!r}")
    _check(spec.command in ("zero", "blwn"), f"command must be 'zero' or 'blwn', got {spec.command!r}")
    _check(spec.config != "passive" or spec.command == "zero", "passive isolation has no actuators to command")
    _check(spec.config == "active" or not spec.controllers,
           f"a controller needs --config active (got {spec.config!r})")
    _check(spec.config != "active" or bool(spec.controllers), "active control needs a controller")
    _check(spec.controller_mode in ("active", "open_loop"),
           f"controller mode must be 'active' or 'open_loop', got {spec.controller_mode!r}")
    _check(spec.controller_mode != "open_loop" or spec.command == "blwn",
           "an open-loop (loop gain) test needs the BLWN test command (--command blwn)")
    _check(np.isfinite(spec.pre_run_s) and spec.pre_run_s >= 0, "pre-run window must be >= 0 s")
    _check(spec.drive_file is None or (spec.excitation not in ("blwn", "none") and spec.table_mode == "drive"),
           "a drive file plays a record with the table model: use a record excitation and table mode 'drive'")
    bad = [a for a in spec.command_actuators if a not in ACTUATORS]
    _check(not bad, f"unknown actuator(s) {bad}; choose from {', '.join(ACTUATORS)}")
    _check(np.isfinite(spec.command_rms_m) and spec.command_rms_m > 0, "command RMS must be positive")
    dt = float(spec.dt)
    sp = specimen(spec.building)

    info: dict[str, Any] = {"excitation": spec.excitation, "direction": spec.direction}
    if spec.excitation in ("blwn", "none"):
        duration = spec.duration_s or 180.0
        n = int(round(duration / dt))
        signal = np.zeros((n, 2))
        mode = "drive"
        if spec.excitation == "blwn":
            pga = spec.pga_g or 0.05
            axes = [1] if spec.direction == "y" else [0, 1]
            for j, ax in enumerate(axes):
                d = modified_blwn(duration, dt, cutoff_hz=5.0, rms=1.0, seed=spec.seed + 101 * (j + 1))[:n]
                peak = float(np.max(np.abs(drive_acceleration(d, dt))))
                signal[:, ax] = d * (pga * G / peak)
            info.update(kind="modified_blwn", cutoff_hz=5.0, drive_peak_acc_g=pga, substitute=None)
        else:
            info.update(kind="none")
    else:
        from iso_core.excitation.records import load_ground_motion

        motion = load_ground_motion(spec.excitation, dt=dt, pga_g=spec.pga_g or 0.1,
                                    duration_s=spec.duration_s, seed=spec.seed,
                                    direction="xy" if spec.direction == "xy" else "y")
        target = np.column_stack([motion.ax, motion.ay])
        n = len(target)
        info.update(kind="record", name=motion.name, source=motion.source, substitute=motion.substitute,
                    pga_g=motion.pga_g, description=motion.description)
        if spec.table_mode == "bypass":
            signal, mode = target, "bypass"
            info["table"] = "bypass: achieved acceleration = target (idealised table)"
        elif spec.table_mode == "drive":
            signal, mode = (naive_drive(target, dt) if spec.drive_file is None else target), "drive"
            info["table"] = "uncompensated drive (double integration, not iterated)"
        else:
            raise ValueError(f"table mode must be 'drive' or 'bypass', got {spec.table_mode!r}")
    _check(n >= 2, "the experiment is shorter than two samples")
    controllers = [_load_controller(path) for path in spec.controllers]
    if spec.drive_file is not None:
        from iso_core.excitation.drive_file import drive_for_spec
        signal, info["drive_file"] = drive_for_spec(spec, target, synthetic=motion.source == "synthetic",
                                                    controllers=[(c.name, i["hash"]) for c, i in controllers])
        info["table"] = info["drive_file"]["table"]
    n_pre = int(round(spec.pre_run_s / dt)) if controllers else 0
    if n_pre:
        # quiet pre-run window (offset measurement) in front of the excitation
        signal = np.vstack([np.zeros((n_pre, 2)), signal])
        n += n_pre
    table = TableStep(signal, dt, mode=mode, sensors=sp.sensors, seed=spec.seed + 7)
    if mode == "drive":
        strokes = table.params.strokes
        over = np.max(np.abs(signal), axis=0) > strokes
        _check(not over.any(), "drive exceeds the table stroke (+-4 in x, +-2 in y): lower the PGA "
               f"(peak drive {np.max(np.abs(signal), axis=0) / IN} in)")
    plant = PlantStepper(sp, spec.config, dt, seed=spec.seed, bearing=spec.bearing)

    commands = np.zeros((n, plant.n_u))
    if spec.command == "blwn":
        n_cmd = n - n_pre
        for j, name in enumerate(spec.command_actuators):
            col = plant.actuator_names.index(name)
            commands[n_pre:, col] = blwn(n_cmd * dt, dt, band_hz=(0.0, 50.0), rms=spec.command_rms_m,
                                         seed=spec.seed + 1000 + j)[:n_cmd]
    estimator = commander = None
    controller_info = None
    if controllers:
        for c, _ in controllers:
            designed_for = c.model_id.split("/")[0]
            _check(designed_for not in SPECIMENS or designed_for == spec.building,
                   f"controller {c.name} was designed for {designed_for}, not {spec.building}")
        try:
            estimator = EstimatorStep([c for c, _ in controllers], plant.sensor_channels, TABLE_SENSOR_CHANNELS,
                                      pre_run_steps=n_pre)
        except ValueError as exc:
            raise ValueError(f"controller does not fit the {spec.building} plant: {exc}") from None
        commander = ControllerCommand([c for c, _ in controllers], mode=spec.controller_mode,
                                      injected=commands if spec.controller_mode == "open_loop" else None,
                                      pre_run_steps=n_pre)
        controller_info = [info for _, info in controllers]
    return PreparedExperiment(spec=spec, n_steps=n, table=table, plant=plant, commands=commands,
                              excitation_info=info, estimator=estimator, commander=commander,
                              controller_info=controller_info)


def _load_controller(path: str) -> tuple[H2LQGController, dict[str, Any]]:
    """Load and describe a controller artifact (clear one-line errors)."""
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"controller artifact {path} not found (design it with: isolab design)")
    controller = load_artifact(file)
    stored = json.loads(file.read_text(encoding="utf-8")).get("sha256")
    info = {"path": str(file.resolve()), "name": controller.name, "model_id": controller.model_id,
            "hash": stored or content_hash(controller), "measurements": list(controller.measurements),
            "commands": list(controller.commands), "feedforward": controller.feedforward}
    return controller, info


class _BagSink:
    """Writes each step's channels to the bag, one message per loop topic."""

    def __init__(self, bag: BagWriter, plant: PlantStepper, estimator: EstimatorStep | None) -> None:
        self.bag = bag
        self.clock = bag.add_clock("/clock")
        self.acc = bag.add_accel("/table/acceleration", "table")
        self.tsens = bag.add_joint_state("/table/sensors", list(TABLE_SENSOR_CHANNELS))
        self.drive = bag.add_vector3("/table/drive", "table")
        self.sens = bag.add_joint_state("/plant/sensors", list(plant.sensor_channels))
        self.truth = bag.add_joint_state("/plant/truth", list(plant.truth_channels))
        self.react = bag.add_wrench("/plant/base_reaction", "table")
        self.cmd = bag.add_joint_state("/actuators/command", list(plant.actuator_names)) if plant.n_u else None
        self.xhat = self.u_comp = None
        if estimator is not None:
            self.xhat = bag.add_joint_state("/estimator/state", list(estimator.state_names))
            self.u_comp = bag.add_joint_state("/controller/command_computed", list(plant.actuator_names))

    def step(self, stamp: int, ag: Array, ag_meas: Array, drive: Array, y: Array, z: Array,
             f_bs: Array, u: Array, xhat: Array | None, u_comp: Array | None) -> None:
        self.clock(stamp)
        self.acc(stamp, (ag[0], ag[1], 0.0), (0.0, 0.0, 0.0))
        self.tsens(stamp, ag_meas)
        self.drive(stamp, (drive[0], drive[1], 0.0))
        self.sens(stamp, y)
        self.truth(stamp, z)
        self.react(stamp, (f_bs[0], f_bs[1], 0.0), (0.0, 0.0, f_bs[2]))
        if self.cmd is not None:
            self.cmd(stamp, u)
        if self.xhat is not None and self.u_comp is not None and xhat is not None and u_comp is not None:
            self.xhat(stamp, xhat)
            self.u_comp(stamp, u_comp)

    def diagnostics(self, stamp: int, statuses: list[dict[str, Any]]) -> None:
        self.bag.write_diagnostics(stamp, statuses)


class ArraySink:
    """Keeps each step's channels in memory (calibration, tests): ``arrays()`` returns them."""

    def __init__(self, n: int, plant: PlantStepper) -> None:
        self._rows: dict[str, list[Array]] = {
            k: [] for k in ("ag", "ag_meas", "drive", "y", "z", "f_bs", "u", "xhat", "u_computed")}
        self.sensor_channels, self.truth_channels = plant.sensor_channels, plant.truth_channels

    def step(self, stamp: int, ag: Array, ag_meas: Array, drive: Array, y: Array, z: Array,
             f_bs: Array, u: Array, xhat: Array | None, u_comp: Array | None) -> None:
        for key, value in (("ag", ag), ("ag_meas", ag_meas), ("drive", drive), ("y", y), ("z", z),
                           ("f_bs", f_bs), ("u", u), ("xhat", xhat), ("u_computed", u_comp)):
            if value is not None:
                self._rows[key].append(np.array(value, dtype=float))

    def diagnostics(self, stamp: int, statuses: list[dict[str, Any]]) -> None:
        pass

    def arrays(self) -> dict[str, Array]:
        return {k: np.array(v) for k, v in self._rows.items()}


def _loop(prep: PreparedExperiment, sink: _BagSink | ArraySink, progress: ProgressFn | None) -> tuple[str, str, int]:
    """The lock-step loop of ARCHITECTURE 3; returns ``(outcome, reason, last step)``."""
    sp, plant, table = prep.spec, prep.plant, prep.table
    estimator, commander = prep.estimator, prep.commander
    dt_ns = int(round(sp.dt * 1e9))
    u_prev = np.zeros(plant.n_u)
    ag_prev = np.zeros(2)
    f_bs_prev = np.zeros(3)
    diag_every = max(1, int(round(DIAGNOSTICS_PERIOD_S / sp.dt)))
    outcome, reason, k_done = "completed", "", 0
    try:
        for k in range(1, prep.n_steps):
            stamp = k * dt_ns
            # 1. table[k]: drive d[k], base reaction f_bs[k-1] held
            ag, ag_meas, drive = table.step(k, f_bs_prev)
            # 2. plant[k]: command u[k-1] and ground acceleration a_g[k-1] held (ZOH)
            plant.step(u_prev, ag_prev)
            y, z, f_bs = plant.measure()
            if estimator is not None and commander is not None:
                # 3. estimator[k]: y[k], table sensors[k] and the APPLIED u[k-1]
                xhat = estimator.step(y, ag_meas, u_prev)
                # 4. commander[k]: u[k] = sat(-K xhat[k]) (or the open-loop test signal)
                u, u_comp = commander.step(k, xhat)
            else:
                # no controller: the prescribed command (zero, or open-loop actuator BLWN)
                u, xhat, u_comp = prep.commands[k], None, None
            sink.step(stamp, ag, ag_meas, drive, y, z, f_bs, u, xhat, u_comp)
            k_done = k
            diverged = divergence_reason(z, k, sp.dt)
            if diverged is not None:
                outcome, reason = "aborted", diverged
                break
            if k % diag_every == 0:
                sink.diagnostics(stamp, _statuses(prep, "running"))
            if progress is not None and k % 2000 == 0:
                progress(k, prep.n_steps - 1)
            u_prev, ag_prev, f_bs_prev = u, ag, f_bs
    except KeyboardInterrupt:
        outcome, reason = "aborted", "interrupted by the user"
    finally:
        sink.diagnostics(k_done * dt_ns, _statuses(prep, outcome, reason))
    if progress is not None:
        progress(prep.n_steps - 1, prep.n_steps - 1)
    return outcome, reason, k_done


def simulate(spec: ExperimentSpec | PreparedExperiment) -> tuple[str, dict[str, Array]]:
    """Run the loop without recording; return the outcome and the channel arrays (one row a step)."""
    prep = spec if isinstance(spec, PreparedExperiment) else prepare(spec)
    sink = ArraySink(prep.n_steps, prep.plant)
    outcome, reason, _ = _loop(prep, sink, None)
    return (outcome if not reason else f"{outcome}: {reason}"), sink.arrays()


def run_experiment(spec: ExperimentSpec | PreparedExperiment, out: Path, *, overwrite: bool = False,
                   progress: ProgressFn | None = None) -> RunResult:
    """Run the lock-step loop (ARCHITECTURE 3) and write the run directory (ARCHITECTURE 5)."""
    prep = spec if isinstance(spec, PreparedExperiment) else prepare(spec)
    run_dir = prepare_run_dir(Path(out), overwrite=overwrite)
    info = run_info(prep, int(round(prep.spec.dt * 1e9)))
    write_run_json(run_dir, info)
    t0 = time.perf_counter()
    with BagWriter(run_dir / "bag") as bag:
        outcome, reason, k_done = _loop(prep, _BagSink(bag, prep.plant, prep.estimator), progress)
    wall = time.perf_counter() - t0
    info.update(outcome=outcome, reason=reason, steps=k_done, wall_s=round(wall, 3),
                counters=dataclasses.asdict(prep.plant.counters), table_counters=_table_counters(prep.table))
    if prep.commander is not None:
        info["saturation"] = {"samples": prep.commander.saturation_counts(),
                              "events": prep.commander.saturation_events()}
    write_run_json(run_dir, info)
    return RunResult(run_dir=run_dir, outcome=outcome, reason=reason, steps=k_done, wall_s=wall)


def _statuses(prep: PreparedExperiment, state: str, reason: str = "") -> list[dict[str, Any]]:
    plant, table = prep.plant, prep.table
    c = plant.counters
    level = 0 if state in ("running", "completed") else 2
    if state != "aborted" and (c.bearing_travel or c.actuator_stroke):
        level = 1
    values = {"bearing_travel_exceeded": str(c.bearing_travel), "actuator_stroke_hits": str(c.actuator_stroke),
              "actuator_force_limited": str(c.actuator_force), "state": state}
    values.update({f"table_{k}": str(v) for k, v in _table_counters(table).items()})
    statuses = [{"level": level, "name": "isolab/plant", "message": reason or state, "hardware_id": "sim",
                 "values": values}]
    if prep.commander is not None and prep.estimator is not None:
        sat = prep.commander.saturation_counts()
        events = prep.commander.saturation_events()
        ctrl = {f"saturated_samples_{a}": str(v) for a, v in sat.items()}
        ctrl.update({f"saturation_events_{a}": str(v) for a, v in events.items()})
        ctrl.update({f"innovation_rms_{i}": f"{v:.6g}" for i, v in enumerate(prep.estimator.innovation_rms())})
        statuses.append({"level": 1 if any(sat.values()) else 0, "name": "isolab/controller",
                         "message": f"mode {prep.commander.mode}", "hardware_id": "sim", "values": ctrl})
    return statuses


def _table_counters(table: TableStep) -> dict[str, Any]:
    t = table.table
    out: dict[str, list[int]] = {}
    for name in ("stroke_hits", "drive_overtravel", "acceleration_exceedances", "velocity_exceedances"):
        out[name] = [int(v) for v in getattr(t, name)]
    return out


def run_info(prep: PreparedExperiment, dt_ns: int) -> dict[str, Any]:
    """The ``run.json`` fields a run directory starts with (specimen, table, excitation, seeds, dt,
    engine settings); the recorder of the ROS graph writes the same."""
    sp = prep.spec
    specimen_params = dataclasses.asdict(prep.plant.model.specimen)
    return {
        "software": {"name": "isolab", "version": iso_core.__version__},
        "engine": "inproc",
        "building": sp.building,
        "config": sp.config,
        "spec": dataclasses.asdict(sp),
        "dt": sp.dt,
        "dt_ns": dt_ns,
        "n_steps_planned": prep.n_steps - 1,
        "seeds": {"plant_sensors": sp.seed, "table_sensors": sp.seed + 7, "excitation": sp.seed},
        "excitation": prep.excitation_info,
        "controller": prep.controller_info,
        "pre_run_steps": prep.estimator.pre_run_steps if prep.estimator is not None else 0,
        "drive_file": prep.excitation_info.get("drive_file"),
        "channels": {"sensors": list(prep.plant.sensor_channels), "truth": list(prep.plant.truth_channels),
                     "commands": list(prep.plant.actuator_names), "table_sensors": list(TABLE_SENSOR_CHANNELS)},
        "specimen": specimen_params,
        "table": dataclasses.asdict(prep.table.params),
        "outcome": "running",
        "reason": "",
        "started_unix": time.time(),
    }
