"""Unit conversions between the study's units (in, lb, psi, g) and SI (REP 103).

The core works in SI internally; SPEC.md quotes the study's units. Multiply a value in the study's
unit by the constant to get SI, divide to go back.
"""

from __future__ import annotations

__all__ = ["GPM", "IN", "IN2", "IN3", "KSI", "LB", "LB_MASS", "MA", "PSI", "G"]

G: float = 9.80665
"""Standard gravity [m/s^2]; record accelerations in g times G give m/s^2."""
IN: float = 0.0254
"""One inch [m]."""
IN2: float = IN**2
IN3: float = IN**3
LB: float = 4.4482216152605
"""One pound-force [N]."""
LB_MASS: float = 0.45359237
"""One pound-mass [kg] (a floor plate of 360 lb weighs 360 lbf and has a mass of 360 LB_MASS)."""
PSI: float = LB / IN2
"""One psi [Pa]."""
KSI: float = 1000.0 * PSI
MA: float = 1e-3
"""One milliampere [A]."""
GPM: float = 3.785411784e-3 / 60.0
"""One US gallon per minute [m^3/s]."""
