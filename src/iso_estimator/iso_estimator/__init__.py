"""rclpy node: steady-state Kalman estimator."""

from __future__ import annotations

__all__: list[str] = []
