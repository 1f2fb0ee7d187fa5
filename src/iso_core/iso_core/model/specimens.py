"""Default specimens of SPEC section 2: the two-story and the six-story building.

Calibrated parameters (SPEC section 9, see docs/ASSUMPTIONS.md): bearing dish radius, story
stiffness factors, base mass and servo gain, fitted with ``isolab calibrate --fit`` so that peak
picking of simulated BLWN transfer functions reproduces Table 7.2 for the two-story building.
The six-story building uses the same columns for stories 1-2, the same bearings and actuators
(3rd-order model, x valves a few ms faster: SPEC 3.3).
"""

from __future__ import annotations

from dataclasses import replace

from iso_core import units
from iso_core.model.actuators import ActuatorParams
from iso_core.model.bearings import BearingParams
from iso_core.model.building import BuildingParams, StoryParams
from iso_core.model.plant import SpecimenParams

__all__ = ["CALIBRATED", "SPECIMENS", "six_story", "specimen", "two_story"]

_STORIES = (
    StoryParams.from_inches(10.25, 0.55, 0.3125),
    StoryParams.from_inches(12.5, 0.55, 0.3125),
    StoryParams.from_inches(10.25, 0.50, 0.3125),
    StoryParams.from_inches(10.25, 0.50, 0.3125),
    StoryParams.from_inches(10.25, 0.40, 0.3125),
    StoryParams.from_inches(12.5, 0.40, 0.3125),
)

CALIBRATED: dict[str, float] = {
    "dish_radius_in": 0.669,
    "stiffness_factor": 0.818,
    "base_mass_lb": 484.0,
    "K_P_mA_per_in": 0.77,
}
"""The calibrated values (study units), written by ``isolab calibrate --fit``."""

_LEVER_ARM = (14.0 - 6.5) * units.IN
# actuators differ slightly in reality (what excites torsion): +-2 % flow gain (assumption)
_SPREAD = {"x1": 1.02, "x2": 0.98, "y": 1.0}


def _building(name: str, n: int, **changes: object) -> BuildingParams:
    f = CALIBRATED["stiffness_factor"]
    b = BuildingParams(name=name, stories=_STORIES[:n], base_mass=CALIBRATED["base_mass_lb"] * units.LB_MASS,
                       stiffness_factor=(f, f, f))
    return replace(b, **changes) if changes else b  # type: ignore[arg-type]


def _actuators(order: int, x_tau_v_delta: float) -> tuple[ActuatorParams, ActuatorParams, ActuatorParams]:
    # servo gain K_P calibrated on the zeroed y modes (Table 7.2) under the constraint that every
    # zeroed configuration stays stable with margin (too large a K_P destabilises, SPEC 3.3)
    base = ActuatorParams.table_4_1(order, K_P=CALIBRATED["K_P_mA_per_in"] * units.MA / units.IN)
    x = replace(base, tau_v=base.tau_v - x_tau_v_delta) if order >= 2 else base
    return (x.scaled(_SPREAD["x1"]), x.scaled(_SPREAD["x2"]), base.scaled(_SPREAD["y"]))


def two_story(*, actuator_order: int = 2) -> SpecimenParams:
    """Two-story building (studied along y; 2nd-order actuator model suffices, SPEC 3.3)."""
    return SpecimenParams(
        name="two_story", building=_building("two_story", 2),
        bearing=BearingParams(dish_radius=CALIBRATED["dish_radius_in"] * units.IN),
        actuators=_actuators(actuator_order, 0.0), lever_arm=_LEVER_ARM, sensor_levels=(0, 1, 2))


def six_story(*, actuator_order: int = 3) -> SpecimenParams:
    """Six-story building (x, y, torsion; 3rd-order actuators, x valves 2 ms faster)."""
    return SpecimenParams(
        name="six_story", building=_building("six_story", 6),
        bearing=BearingParams(dish_radius=CALIBRATED["dish_radius_in"] * units.IN),
        actuators=_actuators(actuator_order, 2e-3), lever_arm=_LEVER_ARM, sensor_levels=(0, 2, 4, 5, 6))


SPECIMENS = {"two_story": two_story, "six_story": six_story}


def specimen(name: str, **options: int) -> SpecimenParams:
    """Default specimen by name; unknown names raise naming the known ones."""
    try:
        factory = SPECIMENS[name]
    except KeyError:
        raise ValueError(f"unknown building {name!r}; choose one of {', '.join(SPECIMENS)}") from None
    return factory(**options)
