"""The ROS nodes' start-up imports (engine, step functions) must not execute python-control, which
pulls in matplotlib and costs about 0.5 s per process; design and analysis still get the real module."""

from __future__ import annotations

import subprocess
import sys

import pytest

from iso_core.lazy import lazy_module

PROBE = """
import sys
import iso_core.sim.engine, iso_core.sim.controller_step, iso_core.sim.table_step, iso_core.control
control = sys.modules.get("control")
print(type(control).__name__ if control is not None else "absent", "matplotlib" in sys.modules)
"""


def test_engine_and_step_imports_leave_python_control_unexecuted() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["_LazyModule", "False"], out


def test_lazy_module_loads_on_first_use_and_reports_missing_modules() -> None:
    control = lazy_module("control")
    assert callable(control.ss)
    assert lazy_module("control") is sys.modules["control"]
    with pytest.raises(ModuleNotFoundError, match="no_such_module_here"):
        lazy_module("no_such_module_here")
