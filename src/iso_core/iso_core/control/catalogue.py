"""The controller catalogue of SPEC section 7 and the study's weight-selection procedure.

Two-story (y actuator only): F1..F4, FA1..FA4, B1..B4, BA1..BA4 (Table 7.1 pattern: objective
base responses / floor accelerations x input shaping no / yes, for each feedback set). Six-story:
F, FA, BA, each as an x and a y controller (``F_x``, ``F_y`` ...), with the feed-forward pattern
and input filters of SPEC section 7. Design model: the physical model of the zeroed configuration
(the actuators attached), its direction's subsystem.

Selection (SPEC 7): sweep R_u (LQR) and Q_w (estimator); keep the designs that reduce the RMS floor
accelerations without increasing the RMS base displacement relative to zeroed control (two-story),
or that reduce the base displacement with moderate floor accelerations relative to passive isolation
(six-story); among those prefer designs passing the loop-gain rules, then the best objective.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from iso_core.control.analysis import (
    SIX_STORY_EVALUATION,
    TWO_STORY_EVALUATION,
    analyze_controller,
    rms_responses,
    uncontrolled_loop,
)
from iso_core.control.errors import ControlDesignError
from iso_core.control.h2lqg import H2LQGController, design_h2lqg
from iso_core.control.shaping import KanaiTajimi
from iso_core.model.plant import assemble
from iso_core.model.specimens import specimen
from iso_core.model.statespace import StateSpaceModel
from iso_core.units import G

__all__ = ["CATALOGUE", "CatalogueEntry", "DesignOutcome", "SweepPoint", "catalogue", "design_entry",
           "design_model", "entry", "identified_name"]

DT = 0.0005
R_U_GRID: tuple[float, ...] = (1e4, 1e5, 1e6, 1e7)
"""R_u sweep [1/m^2]: the command weight relative to Q_z (displacements weighted per mm^2)."""
Q_W_GRID: tuple[float, ...] = (1e-8, 1e-7, 1e-6, 1e-5)
"""Q_w sweep [(m/s^2)^2 s]: assumed ground-noise intensity of the estimator (smaller = slower)."""
MODERATE_ACC_RATIO = 1.5
"""Six-story qualification: floor accelerations at most 1.5 x passive (assumption: 'moderate')."""
_NOISE = {"acc": 0.002 * G, "disp": 20e-6}
"""Per-sample sensor noise std used for R_v = sigma^2 dt (the sensor model's figures)."""


@dataclass(frozen=True)
class CatalogueEntry:
    """One catalogue controller: what it feeds back, what it weights, which filter it uses."""

    name: str
    building: str
    direction: str
    feedback: tuple[str, ...]
    objective: str
    """'base' (base responses) or 'floor' (floor accelerations)."""
    input_filter: KanaiTajimi | None
    feedforward: bool
    ground_channel: str

    @property
    def group(self) -> str:
        return self.name.rstrip("0123456789").split("_")[0]


def _two_story() -> list[CatalogueEntry]:
    sets = {"F": ("disp_base_y", "acc_base_y", "acc_1F_y", "acc_2F_y"),
            "FA": ("acc_base_y", "acc_1F_y", "acc_2F_y"),
            "B": ("disp_base_y", "acc_base_y"),
            "BA": ("disp_base_y", "acc_2F_y")}
    kt = KanaiTajimi.from_hz(6.0, 0.6)  # design group B: Kanai-Tajimi 6 Hz, 60 %, no feed-forward
    out = []
    for group, fb in sets.items():
        for i, (objective, filt) in enumerate((("base", None), ("floor", None), ("base", kt), ("floor", kt)), 1):
            out.append(CatalogueEntry(f"{group}{i}", "two_story", "y", fb, objective, filt, False, "acc_table_y"))
    return out


def _six_story() -> list[CatalogueEntry]:
    levels = ("base", "2F", "4F", "6F")
    out = []
    for d, f_hz in (("x", 1.5), ("y", 2.6)):
        lines = ("x1", "x2") if d == "x" else ("y",)
        disp = tuple(f"disp_base_{ln}" for ln in lines)
        accs = tuple(f"acc_{lv}_{ln}" for lv in levels for ln in lines)
        top = tuple(f"acc_6F_{ln}" for ln in lines)
        kt = KanaiTajimi.from_hz(f_hz, 0.6)
        # feed-forward (SPEC 7): F y only, FA both, BA x only
        for group, fb, ff in (("F", disp + accs, d == "y"), ("FA", accs, True), ("BA", disp + top, d == "x")):
            out.append(CatalogueEntry(f"{group}_{d}", "six_story", d, fb, "base", kt, ff, f"acc_table_{d}"))
    return out


CATALOGUE: dict[str, tuple[CatalogueEntry, ...]] = {"two_story": tuple(_two_story()),
                                                   "six_story": tuple(_six_story())}


def catalogue(building: str) -> tuple[CatalogueEntry, ...]:
    """The catalogue of ``building`` (raises naming the known buildings)."""
    if building not in CATALOGUE:
        raise ValueError(f"no controller catalogue for building {building!r}; known: {', '.join(CATALOGUE)}")
    return CATALOGUE[building]


def entry(building: str, name: str) -> CatalogueEntry:
    """Catalogue entry ``name`` of ``building``."""
    for e in catalogue(building):
        if e.name == name:
            return e
    names = ", ".join(e.name for e in catalogue(building))
    raise ValueError(f"unknown controller {name!r} for {building}; choose from {names} or 'all'")


def identified_name(name: str) -> str:
    """Name of a catalogue controller designed on an identified model: F1 -> F1_id, F_x -> F_id_x."""
    group, sep, direction = name.rpartition("_")
    return f"{group}_id_{direction}" if sep and direction in ("x", "y") else f"{name}_id"


def design_model(building: str, direction: str) -> StateSpaceModel:
    """Physical design model: zeroed configuration (actuators attached), one direction."""
    return assemble(specimen(building), "zeroed", direction).ss


def reference_model(building: str, direction: str) -> StateSpaceModel:
    """Reference of the selection: zeroed control (two-story) or passive isolation (six-story)."""
    return assemble(specimen(building), "zeroed" if building == "two_story" else "passive", direction).ss


@dataclass(frozen=True)
class SweepPoint:
    """One design of the sweep and its figures (RMS ratios vs the reference, loop gain rules)."""

    R_u: float
    Q_w: float
    disp_ratio: float
    acc_ratio: float
    """Largest RMS ratio over the floor accelerations (including the base)."""
    qualified: bool
    passed: bool
    error: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class DesignOutcome:
    """The chosen design of one catalogue entry, its sweep and the reason for the choice."""

    entry: CatalogueEntry
    controller: H2LQGController
    sweep: tuple[SweepPoint, ...]
    chosen: SweepPoint
    status: str
    """'passed' (qualified and L/S rules ok), 'failed L/S' (qualified, rules not met), or
    'not qualified' (no design met the performance requirement; the best one is kept)."""
    rms_ratio: dict[str, float] = field(default_factory=dict)


def _weights(e: CatalogueEntry, model: StateSpaceModel) -> tuple[dict[str, float], dict[str, float], list[str]]:
    regulated = [c for c in model.outputs if c.startswith(("acc_", "disp_"))]
    scale = {c: (1e6 if c.startswith("disp_") else 1.0) for c in regulated}  # per mm^2, per (m/s^2)^2
    if e.objective == "base":
        main = [c for c in regulated if c.startswith("disp_") or c.startswith("acc_base_")]
    else:
        main = [c for c in regulated if c.startswith("acc_") and not c.startswith("acc_base_")]
        main += [c for c in regulated if c.startswith("disp_")]
    Q_z = {c: scale[c] * (1.0 if c in main else 1e-2) for c in regulated}
    measured = (*e.feedback, e.ground_channel) if e.feedforward else e.feedback
    R_v = {c: _NOISE["disp" if c.startswith("disp_") else "acc"] ** 2 * DT for c in measured}
    return Q_z, R_v, regulated


def _ratios(e: CatalogueEntry, rms: dict[str, float], ref: dict[str, float]) -> tuple[float, float, dict[str, float]]:
    d = e.direction
    disp = [c for c in rms if c.startswith("true_disp_base_") and c.endswith(("_x", "_y")) and c in ref]
    acc = [c for c in rms if c.startswith("true_acc_") and c.endswith(f"_{d}") and c in ref]
    ratio = {c: rms[c] / ref[c] for c in (*disp, *acc) if ref[c] > 0}
    return max(ratio[c] for c in disp), max(ratio[c] for c in acc), ratio


def design_entry(e: CatalogueEntry, *, r_u_grid: Sequence[float] = R_U_GRID, q_w_grid: Sequence[float] = Q_W_GRID,
                 on_point: Callable[[SweepPoint], None] | None = None, model: StateSpaceModel | None = None,
                 name: str | None = None) -> DesignOutcome:
    """Sweep R_u x Q_w for ``e``, choose by the study's procedure, return the chosen controller.

    ``model`` replaces the physical design model (e.g. an identified model, SPEC 6); the RMS
    ratios and loop-gain rules are then evaluated on the physical model of the same direction
    (the "real" plant the controller will meet), as the study evaluated its designs experimentally.
    ``name`` overrides the controller name stored in the artifact (e.g. ``F1_id``).
    """
    physical = design_model(e.building, e.direction)
    if model is None:
        model = physical
    else:
        missing = [c for c in e.feedback if c not in model.outputs]
        if missing:
            raise ControlDesignError(f"model {model.name!r} lacks the feedback channel(s) {missing} of {e.name}")
    evaluation = TWO_STORY_EVALUATION if e.building == "two_story" else SIX_STORY_EVALUATION
    ref_loop = uncontrolled_loop(reference_model(e.building, e.direction))
    ref = rms_responses(ref_loop, evaluation=evaluation)
    Q_z, R_v, regulated = _weights(e, model)
    points: list[tuple[SweepPoint, H2LQGController | None, dict[str, float]]] = []
    for R_u, Q_w in itertools.product(r_u_grid, q_w_grid):
        try:
            c = design_h2lqg(model, feedback=e.feedback, regulated=regulated, Q_z=Q_z, R_u=R_u, Q_w=Q_w, R_v=R_v,
                             input_filter=e.input_filter, feedforward=e.feedforward,
                             ground_channels=[e.ground_channel] if e.feedforward else None, dt=DT,
                             name=name or e.name, report=False)
            rep = analyze_controller(c, physical, evaluation=evaluation)
            c = c.with_report(rep)
            dr, ar, ratio = _ratios(e, rep.rms, ref)
            # two-story: floor accelerations down, base displacement not up (vs zeroed);
            # six-story: base displacement down with moderate floor accelerations (vs passive)
            two = e.building == "two_story"
            qualified = (dr <= 1.0 and ar < 1.0) if two else (dr < 1.0 and ar <= MODERATE_ACC_RATIO)
            pt = SweepPoint(R_u, Q_w, dr, ar, qualified, rep.passed)
            points.append((pt, c, ratio))
        except (ControlDesignError, np.linalg.LinAlgError, ValueError) as exc:
            pt = SweepPoint(R_u, Q_w, math.nan, math.nan, False, False, str(exc).splitlines()[0])
            points.append((pt, None, {}))
        if on_point is not None:
            on_point(pt)
    usable = [p for p in points if p[1] is not None]
    if not usable:
        raise ControlDesignError(f"no stable design for {e.name} in the sweep")

    def score(p: SweepPoint) -> float:
        # floor objective: lowest acceleration ratio; base objective: lowest displacement ratio
        return p.acc_ratio if e.objective == "floor" else p.disp_ratio

    passing = [p for p in usable if p[0].qualified and p[0].passed]
    qualifying = [p for p in usable if p[0].qualified]
    if passing:
        best, status = min(passing, key=lambda p: score(p[0])), "passed"
    elif qualifying:
        best, status = min(qualifying, key=lambda p: score(p[0])), "failed L/S"
    else:
        best, status = min(usable, key=lambda p: p[0].disp_ratio + p[0].acc_ratio), "not qualified"
    chosen, controller, ratio = best
    assert controller is not None
    return DesignOutcome(entry=e, controller=controller, sweep=tuple(p[0] for p in points), chosen=chosen,
                         status=status, rms_ratio=ratio)
