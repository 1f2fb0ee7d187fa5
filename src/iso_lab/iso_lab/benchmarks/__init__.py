"""Benchmark modules of ``isolab bench``, discovered automatically.

Each module here defines ``measure(*, quick: bool) -> dict[str, Any]`` returning its JSON keys
(figures are medians of repeated measurements; tests never assert timings).
"""
