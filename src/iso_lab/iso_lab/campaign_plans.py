"""The study's programmes as campaign plans (SPEC 8): which runs, at which PGA, through which engine."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from iso_core.sim.engine import ExperimentSpec
from iso_lab.campaign import CampaignRun

__all__ = ["QUICK_RECORD_S", "Programme", "programme"]

QUICK_RECORD_S = 15.0
"""Record length of the quick programmes: the 2 s build-up and 10 s strong phase of the substitutes
and El Centro's main pulses (PGA at 2.1 s) with a few seconds of free vibration after them."""


@dataclass(frozen=True)
class Programme:
    """What a campaign runs (the quick subset or the full programme)."""

    building: str
    direction: str
    configs: tuple[str, ...]
    """passive, zeroed and controller names (six-story names stand for NAME_x + NAME_y)."""
    records: tuple[str, ...]
    pgas_g: tuple[float, ...]
    record_duration_s: float | None
    blwn_duration_s: float
    blwn_pga_g: float
    loopgain_duration_s: float
    loopgain_rms_m: float
    eval_engine: str
    """Engine of the record (time-domain evaluation) runs: 'ros' or 'inproc'."""
    quick: bool
    long_engine: str = ""
    """Engine of the long BLWN and loop-gain runs ('' = eval_engine). The quick programme runs them
    in-process, which gives channel data identical to the ROS graph (tested), to fit in 15 minutes."""

    @property
    def blwn_engine(self) -> str:
        return self.long_engine or self.eval_engine

    def describe(self) -> list[str]:
        return [f"building: {self.building} ({'bi-directional' if self.direction == 'xy' else 'y only'})",
                f"configurations: {', '.join(self.configs)}",
                f"ground BLWN (modified BLWN table drive, 5 Hz Butterworth): {self.blwn_duration_s:g} s per "
                f"configuration at {self.blwn_pga_g:g} g drive peak",
                f"records: {', '.join(self.records)} at {', '.join(f'{p:g}' for p in self.pgas_g)} g"
                + (f", first {self.record_duration_s:g} s" if self.record_duration_s else ", whole records")
                + ", played through drives found by transfer function iteration (in-process engine; "
                "runs without an iterated drive say so in their notes)",
                f"loop-gain tests: actuator BLWN {1e3 * self.loopgain_rms_m:g} mm RMS, {self.loopgain_duration_s:g} s "
                "per active controller (open-loop mode)",
                "record runs through the " + _engine_text(self.eval_engine) + "; ground-BLWN and loop-gain runs "
                "through the " + _engine_text(self.blwn_engine)]


def _engine_text(engine: str) -> str:
    return "separate-process ROS 2 graph" if engine == "ros" else "in-process reference engine"


def programme(building: str, *, quick: bool, engine: str = "ros") -> Programme:
    """The two-story or six-story programme (SPEC 8); ``quick`` is the representative subset."""
    if building == "two_story":
        configs = ("passive", "zeroed", "F1", "FA4", "B3", "BA2") if quick else (
            "passive", "zeroed", *(f"{g}{i}" for g in ("F", "FA", "B", "BA") for i in range(1, 5)))
        return Programme(building, "y", configs, ("elcentro", "kobe"), (0.1,) if quick else (0.05, 0.1, 0.15, 0.2),
                         QUICK_RECORD_S if quick else None, 60.0 if quick else 180.0, 0.05, 30.0 if quick else 120.0,
                         0.5e-3, engine, quick, "inproc" if quick else "")
    if building == "six_story":
        configs = ("passive", "zeroed", "F", "FA", "BA")
        records = ("elcentro", "kobe") if quick else ("elcentro", "jiji", "kobe", "northridge_newhall",
                                                      "northridge_sylmar")
        return Programme(building, "xy", configs, records, (0.1,) if quick else (0.05, 0.1, 0.15, 0.2),
                         QUICK_RECORD_S if quick else None, 60.0 if quick else 180.0, 0.05, 30.0 if quick else 120.0,
                         0.5e-3, engine, quick, "inproc" if quick else "")
    raise ValueError(f"no campaign programme for building {building!r}; choose two_story or six_story")


def controller_paths(p: Programme, label: str, controllers_dir: Path) -> tuple[str, ...]:
    """Artifact paths of configuration ``label`` (empty for passive / zeroed)."""
    if label in ("passive", "zeroed"):
        return ()
    names = [f"{label}_x", f"{label}_y"] if p.building == "six_story" else [label]
    return tuple(str(controllers_dir / p.building / f"{n}.json") for n in names)


def config_of(label: str) -> str:
    return label if label in ("passive", "zeroed") else "active"


def plan_runs(p: Programme, controllers_dir: Path,
              drive_for: dict[tuple[str, str, float], str | None]) -> list[CampaignRun]:
    """All runs of the programme. ``drive_for[(label, record, pga)]`` is the iterated drive file."""
    runs: list[CampaignRun] = []
    for label in p.configs:
        ctrl = controller_paths(p, label, controllers_dir)
        spec = ExperimentSpec(building=p.building, config=config_of(label), excitation="blwn", pga_g=p.blwn_pga_g,
                              duration_s=p.blwn_duration_s, direction=p.direction, controllers=ctrl, seed=11)
        runs.append(CampaignRun(f"blwn/{label}", "blwn", label, spec, p.blwn_engine))
    for record in p.records:
        for pga in p.pgas_g:
            for label in p.configs:
                ctrl = controller_paths(p, label, controllers_dir)
                drive = drive_for.get((label, record, pga))
                extra = {"drive_file": drive} if drive else {}
                spec = ExperimentSpec(building=p.building, config=config_of(label), excitation=record, pga_g=pga,
                                      duration_s=p.record_duration_s, direction=p.direction, controllers=ctrl,
                                      **extra)  # type: ignore[arg-type]
                notes = () if drive else ("uncompensated drive (no iterated drive available)",)
                runs.append(CampaignRun(f"{record}_{pga:.2f}g/{label}", "record", label, spec, p.eval_engine,
                                        record, pga, notes))
    for label in p.configs:
        if label in ("passive", "zeroed"):
            continue
        ctrl = controller_paths(p, label, controllers_dir)
        actuators = ("x1", "x2", "y") if p.building == "six_story" else ("y",)
        spec = ExperimentSpec(building=p.building, config="active", excitation="none", command="blwn",
                              command_rms_m=p.loopgain_rms_m, command_actuators=actuators,
                              duration_s=p.loopgain_duration_s, controllers=ctrl, controller_mode="open_loop",
                              seed=23)
        runs.append(CampaignRun(f"loopgain/{label}", "loopgain", label, spec, p.blwn_engine))
    return runs
