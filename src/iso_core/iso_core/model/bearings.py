"""Ball-n-cone rolling isolation bearings (SPEC 3.2, Eq. 4.2, 4.3).

Each of the six bearings sits under one column line and carries one sixth of the weight. Its
displacement is the base-plate displacement at its position (translation plus torsion), so torsion
is resisted by the same law. For one bearing with resultant displacement ``r`` (Eq. 4.2):

    theta = min(r / (2 R), atan(slope))
    N     = W_i cos(theta) - f_BS tan(theta) cos(theta),  f_BS = N sin(theta)
          = W_i cos(theta) / (1 + sin(theta)^2)
    f     = N sin(theta) (radial, towards the centre)  +  mu N cos(theta) tanh(|v| / v0) (against v)

The radial part is Eq. 4.2 with the shear on the cone solved in closed form; friction acts against
the velocity vector (for 1-D motion this is exactly Eq. 4.2's ``mu N cos(theta) sgn(xb')``, with
the smooth sign tanh(v / v0)). For small ``r`` and ``mu = 0`` the force is ``W r / (2 R)`` (Eq. 4.3).
Beyond the +-7 in travel a stiff stop acts (the bearing would leave its cone; counted as a fault).
Uplift and rocking (no vertical restraint) are not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iso_core import units

__all__ = ["BearingForces", "BearingParams", "linear_bearing_stiffness"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BearingParams:
    """Bearing parameters (SI).

    dish_radius
        Radius R of the central spherical dish (not given by the study: calibrated so the
        passive first mode matches SPEC Table 7.2, assumption).
    cone_slope
        1:10 cone, theta_c = atan(slope).
    friction
        Rolling friction coefficient mu (SPEC: 0.001-0.01; assumption 0.002).
    friction_velocity
        v0 of the smooth sign tanh(v / v0) (assumption, 0.2 mm/s).
    travel
        Horizontal travel limit (+-7 in).
    stop_stiffness
        Stiffness of the stop beyond the travel limit (assumption; only a fault indicator).
    """

    dish_radius: float = 0.7 * units.IN
    cone_slope: float = 0.1
    friction: float = 0.002
    friction_velocity: float = 2e-4
    travel: float = 7.0 * units.IN
    stop_stiffness: float = 2.0e6

    def __post_init__(self) -> None:
        for name in ("dish_radius", "cone_slope", "friction_velocity", "travel", "stop_stiffness"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"bearing {name} must be positive and finite, got {v!r}")
        if not (np.isfinite(self.friction) and 0.0 <= self.friction < 0.2):
            raise ValueError(f"bearing friction must be in [0, 0.2), got {self.friction!r}")

    @property
    def cone_angle(self) -> float:
        return math.atan(self.cone_slope)


def linear_bearing_stiffness(p: BearingParams, weight: float, positions: Array) -> Array:
    """Linear bearing stiffness ``diag(K_b, K_b, K_b,rz)`` on the base DOFs (Eq. 4.3).

    K_b = W / (2 R) in x and y; torsion sum_i (K_b / n) (x_i^2 + y_i^2).
    """
    kb = weight / (2.0 * p.dish_radius)
    n = len(positions)
    k_rz = sum(kb / n * (x * x + y * y) for x, y in positions)
    return np.diag([kb, kb, k_rz])


@dataclass
class BearingForces:
    """Evaluates the generalised bearing force on the base DOFs ``[x, y, rz]`` (hot path).

    ``__call__(qb, vb)`` returns the force (3,) that the bearings apply to the base plate and
    updates ``travel_exceeded`` (True while a bearing is beyond its travel).
    """

    params: BearingParams
    weight: float
    positions: Array

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float)
        self._px = [float(x) for x, _ in self.positions]
        self._py = [float(y) for _, y in self.positions]
        self._wi = self.weight / len(self.positions)
        self._two_r = 2.0 * self.params.dish_radius
        self._theta_c = self.params.cone_angle
        self.travel_exceeded = False

    def __call__(self, qb: Array, vb: Array) -> tuple[float, float, float]:
        p = self.params
        x0, y0, th = float(qb[0]), float(qb[1]), float(qb[2])
        vx0, vy0, om = float(vb[0]), float(vb[1]), float(vb[2])
        wi, two_r, theta_c, mu, v0 = self._wi, self._two_r, self._theta_c, p.friction, p.friction_velocity
        fx_sum = fy_sum = mz_sum = 0.0
        exceeded = False
        for px, py in zip(self._px, self._py, strict=True):
            # displacement and velocity of the bearing at (px, py): translation + rz x r
            dx, dy = x0 - th * py, y0 + th * px
            vx, vy = vx0 - om * py, vy0 + om * px
            r = math.hypot(dx, dy)
            theta = min(r / two_r, theta_c)
            s, c = math.sin(theta), math.cos(theta)
            # N = W cos(theta) / (1 + sin^2 theta)  (Eq. 4.2 with f_BS = N sin theta)
            N = wi * c / (1.0 + s * s)
            fx = fy = 0.0
            if r > 0.0:
                f_rad = N * s
                if r > p.travel:
                    exceeded = True
                    f_rad += p.stop_stiffness * (r - p.travel)
                fx, fy = -f_rad * dx / r, -f_rad * dy / r
            v = math.hypot(vx, vy)
            if v > 0.0:
                # friction mu N cos(theta) sgn(v), smooth sign tanh(|v| / v0), against the velocity
                f_fr = mu * N * c * math.tanh(v / v0) / v
                fx -= f_fr * vx
                fy -= f_fr * vy
            fx_sum += fx
            fy_sum += fy
            mz_sum += px * fy - py * fx
        self.travel_exceeded = exceeded
        return fx_sum, fy_sum, mz_sum
