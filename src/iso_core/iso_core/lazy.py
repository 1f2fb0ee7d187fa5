"""Deferred imports of heavy modules (python-control pulls in matplotlib and scipy.signal: about
1 s per process). The ROS nodes import ``iso_core`` at start-up but only the design and analysis
code calls python-control, so those modules bind it with :func:`lazy_module` and a node never
pays for it. Type checkers see the real module (``if TYPE_CHECKING: import control``)."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

__all__ = ["lazy_module"]


def lazy_module(name: str) -> ModuleType:
    """``name`` as a module object that is executed on first attribute access
    (:class:`importlib.util.LazyLoader`); the module itself if it is already imported."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
