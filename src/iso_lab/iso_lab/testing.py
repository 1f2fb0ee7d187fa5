"""Helpers for node tests: one rclpy Context per test in a private domain, a probe node, spin to a deadline.

>>> with ros_context() as ctx:                                     # doctest: +SKIP
...     node = TableNode(context=ctx, parameter_overrides=overrides(duration_s=0.01))
...     probe = Probe(ctx, subscribe=["/table/acceleration"], publish=["/plant/base_reaction"])
...     spin_until(ctx, [node, probe.node], lambda: probe.count("/table/acceleration") >= 1)
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from iso_core.topics import TOPICS
from iso_lab import nodekit
from iso_lab.harness import reserve_domain

__all__ = ["Probe", "design_controllers", "overrides", "ros_context", "spin_until"]


@contextlib.contextmanager
def ros_context(args: Sequence[str] | None = None) -> Iterator[Context]:
    """A fresh, initialised rclpy Context on a reserved private ROS_DOMAIN_ID (localhost discovery)."""
    import os
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with reserve_domain() as domain:
        ctx = Context()
        rclpy.init(args=list(args) if args is not None else None, context=ctx, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            yield ctx
        finally:
            ctx.try_shutdown()


def overrides(**values: Any) -> list[Parameter]:
    """Parameter overrides for a node constructor (tuples become lists)."""
    return [Parameter(k, value=list(v) if isinstance(v, tuple) else v) for k, v in values.items()]


class Probe:
    """A test node: raw subscriptions that keep every message, raw publishers for loop topics."""

    def __init__(self, context: Context, *, subscribe: Sequence[str] = (), publish: Sequence[str] = ()) -> None:
        self.node = rclpy.create_node("probe", context=context)
        self.received: dict[str, list[bytes]] = {t: [] for t in subscribe}
        for name in subscribe:
            qos = nodekit.DIAG_QOS if name == "/diagnostics" else nodekit.LOOP_QOS
            self.node.create_subscription(nodekit.msg_class(TOPICS[name].msgtype), name,
                                          self.received[name].append, qos, raw=True)
        self.pubs = {t: self.node.create_publisher(nodekit.msg_class(TOPICS[t].msgtype), t, nodekit.LOOP_QOS)
                     for t in publish}

    def count(self, name: str) -> int:
        return len(self.received[name])

    def publish(self, name: str, data: bytes) -> None:
        self.pubs[name].publish(data)

    def wait_matched(self, context: Context, nodes: Sequence[Node], timeout_s: float = 10.0) -> None:
        """Spin until every probe publisher has a matched subscriber."""
        spin_until(context, nodes, lambda: all(p.get_subscription_count() for p in self.pubs.values()), timeout_s)


def spin_until(context: Context, nodes: Sequence[Node], condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    """Spin ``nodes`` with one executor until ``condition()`` or the deadline; return the condition."""
    executor = SingleThreadedExecutor(context=context)
    for n in nodes:
        executor.add_node(n)
    deadline = time.monotonic() + timeout_s
    try:
        while not condition() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        return condition()
    finally:
        for n in nodes:
            executor.remove_node(n)
        executor.shutdown(timeout_sec=0)


def design_controllers(building: str, names: Sequence[str], directory: Any, *, quick: bool = True) -> tuple[str, ...]:
    """Design catalogue controllers (``quick``: one point of the R_u x Q_w sweep) into ``directory``."""
    from pathlib import Path

    from iso_core.control.artifact import save_artifact
    from iso_core.control.catalogue import design_entry, entry
    paths = []
    for name in names:
        grid = {"r_u_grid": (1e5,), "q_w_grid": (1e-7,)} if quick else {}
        outcome = design_entry(entry(building, name), **grid)
        path = Path(directory) / building / f"{name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        save_artifact(path, outcome.controller, overwrite=True)
        paths.append(str(path))
    return tuple(paths)
