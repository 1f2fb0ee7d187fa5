"""rclpy node: LQR commander with saturation (zeroed and open-loop test modes)."""

from __future__ import annotations

__all__: list[str] = []
