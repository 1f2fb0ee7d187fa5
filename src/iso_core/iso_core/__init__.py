"""Pure-Python core of the active base isolation lab (SPEC.md): models, excitations, control,
simulation and analysis. Never imports rclpy or ROS message modules (ARCHITECTURE.md section 2)."""

from __future__ import annotations

__all__ = ["__version__"]

__version__ = "0.1.0"
