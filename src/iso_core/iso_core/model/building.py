"""Lumped-mass shear building with x, y and torsion DOFs per level (SPEC 3.1, Eq. 4.1, 4.5).

Coordinates: every level (base plate = level 0, floors 1..ns) has three DOFs ``[x, y, rz]``
measured RELATIVE TO THE GROUND (the table platen); the generalised displacement vector is level
major, ``q = [x_0, y_0, rz_0, x_1, y_1, rz_1, ...]``. Story drifts are ``q_s - G q_b`` as in Eq. 4.1,
so the stiffness and damping matrices built here are exactly ``Kbar`` and ``Cbar`` of Eq. 4.5 (the
bearing stiffness ``K_b`` is added by the assembly, the bearings being a separate element).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from iso_core import units

__all__ = ["DOF_NAMES", "BuildingParams", "StoryParams", "StructureMatrices", "structure_matrices"]

Array = NDArray[np.float64]
DOF_NAMES: tuple[str, str, str] = ("x", "y", "rz")


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class StoryParams:
    """One story: column height and cross-section (SPEC section 2 table), SI units.

    ``width_y`` is the column dimension along y (bending for y drift), ``thickness_x`` along x.
    """

    height: float
    width_y: float
    thickness_x: float

    def __post_init__(self) -> None:
        for name in ("height", "width_y", "thickness_x"):
            _positive(f"story {name}", getattr(self, name))

    @classmethod
    def from_inches(cls, height: float, width_y: float, thickness_x: float) -> StoryParams:
        return cls(height * units.IN, width_y * units.IN, thickness_x * units.IN)


def _default_columns() -> tuple[tuple[float, float], ...]:
    # Assumption: six column lines, three along x (edges and middle of the 45 in side) on each
    # 28 in edge; gives the x-actuator lever arm e = 14 - 6.5 = 7.5 in of SPEC section 2.
    xs = (-22.5 * units.IN, 0.0, 22.5 * units.IN)
    ys = (-14.0 * units.IN, 14.0 * units.IN)
    return tuple((x, y) for y in ys for x in xs)


@dataclass(frozen=True)
class BuildingParams:
    """Superstructure of SPEC section 2 and 3.1 (SI units).

    Parameters
    ----------
    stories
        Stories from the first (above the base) up.
    plate_mass
        Mass of one floor plate (360 lb plate).
    base_mass
        Mass of the base plate with bearing top plates and actuator clevises (assumption,
        calibrated: SPEC 9).
    plate_size
        Plate dimensions (a along x, b along y); rotary inertia m (a^2 + b^2) / 12.
    youngs_modulus
        Column steel, 29,000 ksi.
    stiffness_factor
        Factors on the fixed-fixed column stiffness 12 E I / h^3 per direction ``(x, y, rz)``
        (assumption, calibrated against SPEC Table 7.2: connections are not perfectly fixed).
    damping_ratio
        Modal damping of the fixed-base superstructure (1 %).
    columns
        Column line positions (x, y) relative to the centre of gravity (assumption).
    """

    name: str
    stories: tuple[StoryParams, ...]
    plate_mass: float = 360.0 * units.LB_MASS
    base_mass: float = 360.0 * units.LB_MASS
    plate_size: tuple[float, float] = (45.0 * units.IN, 28.0 * units.IN)
    youngs_modulus: float = 29000.0 * units.KSI
    stiffness_factor: tuple[float, float, float] = (1.0, 1.0, 1.0)
    damping_ratio: float = 0.01
    columns: tuple[tuple[float, float], ...] = field(default_factory=_default_columns)

    def __post_init__(self) -> None:
        if not self.stories:
            raise ValueError("a building needs at least one story")
        for name in ("plate_mass", "base_mass", "youngs_modulus"):
            _positive(name, getattr(self, name))
        for i, f in enumerate(self.stiffness_factor):
            _positive(f"stiffness_factor[{DOF_NAMES[i]}]", f)
        for s in self.plate_size:
            _positive("plate_size", s)
        if not 0.0 <= self.damping_ratio < 1.0:
            raise ValueError(f"damping_ratio must be in [0, 1), got {self.damping_ratio!r}")
        if len(self.columns) < 2:
            raise ValueError("at least two column lines are needed for torsional stiffness")

    @property
    def n_stories(self) -> int:
        return len(self.stories)

    @property
    def n_levels(self) -> int:
        """Base plate plus floors."""
        return len(self.stories) + 1

    @property
    def level_names(self) -> tuple[str, ...]:
        return ("base", *(f"{i}F" for i in range(1, self.n_stories + 1)))

    @property
    def masses(self) -> Array:
        """Translational mass of each level, base first."""
        return np.array([self.base_mass] + [self.plate_mass] * self.n_stories)

    @property
    def total_mass(self) -> float:
        """Mass carried by the bearings (m_total of Eq. 4.2)."""
        return float(self.masses.sum())

    def story_stiffness(self, story: int) -> Array:
        """Story stiffness ``[k_x, k_y, k_rz]`` of story ``story`` (1-based), Eq. 4.1 starting point.

        k = factor * n_columns * 12 E I / h^3 per direction; torsion sum_i (k_x,i y_i^2 + k_y,i x_i^2).
        """
        s = self.stories[story - 1]
        E, h = self.youngs_modulus, s.height
        # I_y = t w^3 / 12 bends for y drift, I_x = w t^3 / 12 for x drift
        k_col_y = 12.0 * E * (s.thickness_x * s.width_y**3 / 12.0) / h**3
        k_col_x = 12.0 * E * (s.width_y * s.thickness_x**3 / 12.0) / h**3
        fx, fy, ft = self.stiffness_factor
        n = len(self.columns)
        k_rz = sum(k_col_x * y**2 + k_col_y * x**2 for x, y in self.columns)
        return np.array([fx * n * k_col_x, fy * n * k_col_y, ft * k_rz])


@dataclass(frozen=True)
class StructureMatrices:
    """Mass, damping and stiffness of Eq. 4.5 without the bearings (ground-relative DOFs)."""

    M: Array
    C: Array
    K: Array
    r: Array
    """Influence matrix (n_dof x 3): ground acceleration [x, y, rz] loads ``-M r xg''``."""


def structure_matrices(b: BuildingParams) -> StructureMatrices:
    """Assemble ``Mbar``, ``Cbar``, ``Kbar`` of Eq. 4.5 (bearings excluded).

    The fixed-base superstructure (floors 1..ns relative to the base) gets stiffness K_s and modal
    damping C_s = M_s Phi diag(2 zeta w) Phi' M_s; the transformation T = [-G, I] (drifts from
    ground-relative DOFs) gives Kbar = T' K_s T and Cbar = T' C_s T, the structure of Eq. 4.5.
    """
    nl, ns = b.n_levels, b.n_stories
    a, bb = b.plate_size
    inertia = lambda m: np.array([m, m, m * (a**2 + bb**2) / 12.0])  # noqa: E731
    M = np.diag(np.concatenate([inertia(m) for m in b.masses]))

    # fixed-base superstructure, DOFs of floors 1..ns
    Ks = np.zeros((3 * ns, 3 * ns))
    for story in range(1, ns + 1):
        k = b.story_stiffness(story)
        i = 3 * (story - 1)
        Ks[i:i + 3, i:i + 3] += np.diag(k)
        if story < ns:
            k_up = b.story_stiffness(story + 1)
            Ks[i:i + 3, i:i + 3] += np.diag(k_up)
            Ks[i:i + 3, i + 3:i + 6] -= np.diag(k_up)
            Ks[i + 3:i + 6, i:i + 3] -= np.diag(k_up)
    Ms = M[3:, 3:]
    # modal damping of the fixed-base superstructure: C_s = Ms Phi diag(2 zeta w) Phi' Ms
    w2, Phi = _mass_normalised_modes(Ms, Ks)
    Cs = Ms @ Phi @ np.diag(2.0 * b.damping_ratio * np.sqrt(w2)) @ Phi.T @ Ms

    G = np.tile(np.eye(3), (ns, 1))
    T = np.hstack([-G, np.eye(3 * ns)])
    K = T.T @ Ks @ T
    C = T.T @ Cs @ T
    r = np.tile(np.eye(3), (nl, 1))
    return StructureMatrices(M=M, C=C, K=K, r=r)


def _mass_normalised_modes(M: Array, K: Array) -> tuple[Array, Array]:
    """Eigenpairs of K phi = w^2 M phi with Phi' M Phi = I (M diagonal)."""
    m_half = np.sqrt(np.diag(M))
    Kt = K / np.outer(m_half, m_half)
    w2, V = np.linalg.eigh(Kt)
    return w2, V / m_half[:, None]
