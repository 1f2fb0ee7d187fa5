"""rclpy node: shake table (drive playback, table dynamics)."""

from __future__ import annotations

__all__: list[str] = []
