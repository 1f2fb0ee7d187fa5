"""Lab tools: recorder and player nodes, launch-free harness, the isolab command."""

from __future__ import annotations

__all__: list[str] = []
