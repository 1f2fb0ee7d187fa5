"""The isolab command (placeholder until the subcommands land)."""

from __future__ import annotations


def main(argv: list[str] | None = None) -> int:
    print("isolab: under construction")
    return 0
