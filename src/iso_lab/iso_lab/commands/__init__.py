"""Subcommand modules of ``isolab``, discovered automatically.

Each module here defines ``NAME`` (the subcommand), ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Raise :class:`iso_lab.cli.UsageError` for bad input (one line, exit 2).
The parser's description should end with an ``example: isolab ...`` line.
"""
