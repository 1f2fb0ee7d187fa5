"""Servo-hydraulic base actuators with control-structure interaction (SPEC 3.3, Eq. 4.7 - 4.14,
4.22, 4.23).

Each actuator is a double-rod cylinder with a servo-valve and its own proportional (optionally
derivative) displacement loop, Eq. 4.12 - 4.13: ``i_c = K_P (u - x_a) - K_D x_a'``. Its linear model

    xa' = A_a xa + A_i [x_pos; x_vel] + B_a u,   f_a = C_a xa                          (4.14)

is fed back by the motion of the base at its attachment point (the CSI loop). Orders:
3 -> xa = [P1, P2, xv] (Eq. 4.14), 2 -> [dP, xv] (Eq. 4.22), 1 -> [dP] (Eq. 4.23), coefficients
exactly as printed in SPEC (the fitted parameters of Table 4.1 belong to each printed form).
Pressures are deviations from the null operating point. Nonlinear parts kept out of the linear
matrices and applied by the plant step: valve flow with the square-root law (Eq. 4.8, optional),
the force limit (500 lb) and the stroke end stops (+-4 in).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iso_core import units

__all__ = ["ActuatorMatrices", "ActuatorParams", "actuator_matrices", "valve_flow_correction"]

Array = NDArray[np.float64]

_MA_PER_IN = units.MA / units.IN
_FLOW_GAIN = units.IN3 / units.MA  # in^3/s/mA -> m^3/s/A
_FLOW_PRESS = units.IN3 / units.PSI  # in^3/s/psi -> m^3/s/Pa


@dataclass(frozen=True)
class ActuatorParams:
    """Parameters of one actuator (SI). Defaults: Table 4.1 via :meth:`table_4_1`.

    K_P [A/m], K_D [A s/m], tau_v [s], kq1/kq2 [m^3/s/A], kc1/kc2 [m^3/s/Pa], k_v [-],
    area [m^2], Ct [m^3/s/Pa], V [m^3], beta [Pa]; supply_pressure [Pa] (3000 psi),
    stroke [m] (+-4 in), force_limit [N] (500 lb). For orders 1 and 2 only kq1, kc1 are used
    (``kq*``, ``kc*``).
    """

    order: int
    K_P: float
    tau_v: float
    kq1: float
    kq2: float
    kc1: float
    kc2: float
    k_v: float
    area: float
    Ct: float
    V: float
    beta: float
    K_D: float = 0.0
    supply_pressure: float = 3000.0 * units.PSI
    stroke: float = 4.0 * units.IN
    force_limit: float = 500.0 * units.LB
    nonlinear_flow: bool = False

    def __post_init__(self) -> None:
        if self.order not in (1, 2, 3):
            raise ValueError(f"actuator order must be 1, 2 or 3, got {self.order!r}")
        for name in ("K_P", "kq1", "kq2", "kc1", "kc2", "k_v", "area", "Ct", "V", "beta",
                     "supply_pressure", "stroke", "force_limit"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"actuator {name} must be positive and finite, got {v!r}")
        if self.order >= 2 and not (math.isfinite(self.tau_v) and self.tau_v > 0):
            raise ValueError(f"actuator tau_v must be positive for order {self.order}, got {self.tau_v!r}")
        if not (math.isfinite(self.K_D) and self.K_D >= 0):
            raise ValueError(f"actuator K_D must be >= 0, got {self.K_D!r}")

    @property
    def n_states(self) -> int:
        return self.order

    @property
    def state_names(self) -> tuple[str, ...]:
        return {3: ("P1", "P2", "xv"), 2: ("dP", "xv"), 1: ("dP",)}[self.order]

    @classmethod
    def table_4_1(cls, order: int = 2, **changes: float | bool) -> ActuatorParams:
        """The fitted two-story y actuator of Table 4.1 for model ``order``, converted to SI."""
        common: dict[str, Any] = dict(area=0.25 * units.IN2, V=1.875 * units.IN3, K_P=1.0 * _MA_PER_IN)
        if order == 3:
            p = cls(order=3, tau_v=5e-3, kq1=22 * _FLOW_GAIN, kq2=18 * _FLOW_GAIN,
                    kc1=25e-5 * _FLOW_PRESS, kc2=20e-5 * _FLOW_PRESS, k_v=0.8,
                    Ct=6e-4 * _FLOW_PRESS, beta=76800 * units.PSI, **common)
        elif order == 2:
            p = cls(order=2, tau_v=6e-3, kq1=10 * _FLOW_GAIN, kq2=10 * _FLOW_GAIN,
                    kc1=2e-4 * _FLOW_PRESS, kc2=2e-4 * _FLOW_PRESS, k_v=0.9,
                    Ct=1e-4 * _FLOW_PRESS, beta=115200 * units.PSI, **common)
        elif order == 1:
            p = cls(order=1, tau_v=float("nan"), kq1=10 * _FLOW_GAIN, kq2=10 * _FLOW_GAIN,
                    kc1=2e-4 * _FLOW_PRESS, kc2=2e-4 * _FLOW_PRESS, k_v=0.9,
                    Ct=1e-4 * _FLOW_PRESS, beta=134400 * units.PSI, **common)
        else:
            raise ValueError(f"actuator order must be 1, 2 or 3, got {order!r}")
        return replace(p, **changes) if changes else p  # type: ignore[arg-type]

    def scaled(self, factor: float) -> ActuatorParams:
        """Copy with the flow gains scaled by ``factor`` (actuators differ slightly in reality)."""
        return replace(self, kq1=self.kq1 * factor, kq2=self.kq2 * factor)


@dataclass(frozen=True)
class ActuatorMatrices:
    """Linear actuator model of Eq. 4.14 / 4.22 / 4.23: ``xa' = A_a xa + A_i [pos; vel] + B_a u``."""

    A_a: Array
    A_i: Array
    B_a: Array
    C_a: Array


def actuator_matrices(p: ActuatorParams) -> ActuatorMatrices:
    """Build ``A_a, A_i, B_a, C_a`` (Eq. 4.14, 4.22, 4.23) for one actuator."""
    bV = p.beta / p.V
    A = p.area
    if p.order == 3:
        A_a = np.array([
            [-2 * p.Ct * bV - 2 * p.kc1 * bV, 2 * p.Ct * bV, 2 * p.kq1 * bV],
            [2 * p.Ct * bV, -2 * p.Ct * bV - 2 * p.kc2 * bV, -2 * p.kq2 * bV],
            [0.0, 0.0, -1.0 / p.tau_v]])
        A_i = np.array([[0.0, -2 * A * bV], [0.0, 2 * A * bV],
                        [-p.k_v * p.K_P / p.tau_v, -p.k_v * p.K_D / p.tau_v]])
        B_a = np.array([0.0, 0.0, p.k_v * p.K_P / p.tau_v])
        C_a = np.array([A, -A, 0.0])
    elif p.order == 2:
        A_a = np.array([[-4 * p.Ct * bV - 2 * p.kc1 * bV, 2 * p.kq1 * bV], [0.0, -1.0 / p.tau_v]])
        A_i = np.array([[0.0, -2 * A * bV], [-p.k_v * p.K_P / p.tau_v, -p.k_v * p.K_D / p.tau_v]])
        B_a = np.array([0.0, p.k_v * p.K_P / p.tau_v])
        C_a = np.array([A, 0.0])
    else:
        g = 2 * p.kq1 * bV * p.k_v
        A_a = np.array([[-4 * p.Ct * bV - 2 * p.kc1 * bV]])
        A_i = np.array([[-g * p.K_P, -2 * A * bV - g * p.K_D]])
        B_a = np.array([g * p.K_P])
        C_a = np.array([A])
    return ActuatorMatrices(A_a=A_a, A_i=A_i, B_a=B_a, C_a=C_a)


def valve_flow_correction(p: ActuatorParams, xa: Array, pos: float, vel: float, u: float,
                          out: Array) -> None:
    """Write into ``out`` the change of ``xa'`` from the square-root flow law (Eq. 4.8).

    Linear flow kq* xv (Eq. 4.9) becomes kq* xv sqrt(dP_valve / dP_null): for orders 1-2 the load
    form sqrt(1 - sgn(xv) dP / Ps), for order 3 the chamber forms sqrt(1 -+ sgn(xv) 2 P / Ps).
    """
    bV = p.beta / p.V
    Ps = p.supply_pressure
    if p.order == 3:
        P1, P2, xv = float(xa[0]), float(xa[1]), float(xa[2])
        sg = 1.0 if xv >= 0.0 else -1.0
        f1 = math.sqrt(max(1.0 - sg * 2.0 * P1 / Ps, 0.0))
        f2 = math.sqrt(max(1.0 + sg * 2.0 * P2 / Ps, 0.0))
        out[0] = 2 * p.kq1 * bV * xv * (f1 - 1.0)
        out[1] = -2 * p.kq2 * bV * xv * (f2 - 1.0)
        out[2] = 0.0
        return
    dP = float(xa[0])
    xv = float(xa[1]) if p.order == 2 else p.k_v * (p.K_P * (u - pos) - p.K_D * vel)
    sg = 1.0 if xv >= 0.0 else -1.0
    f = math.sqrt(max(1.0 - sg * dP / Ps, 0.0))
    out[0] = 2 * p.kq1 * bV * xv * (f - 1.0)
    if p.order == 2:
        out[1] = 0.0
