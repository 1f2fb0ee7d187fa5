"""rclpy node: isolated building plant, clock master of the lock-step loop."""

from __future__ import annotations

__all__: list[str] = []
