"""Isolated-building plant node: ARCHITECTURE 3 step 2 and the clock master of the loop.

Step k integrates the building to t_k with u[k-1] and a_g[k-1] held (both zero at k = 1) and
publishes /plant/sensors, /plant/truth, /plant/base_reaction and /clock stamped t_k. Lock-step
(default): step k runs when both inputs of step k are held. A missing input past ``timeout_s``
(wall clock) is a fault: step k is taken with zero command (the safe state), the run ends aborted
and the reason goes to /diagnostics. A diverging response (beyond 10 in or NaN) aborts the same way.
``realtime:=true`` paces step k to wall time k dt instead, holds the latest inputs and counts
missed deadlines. The math is :class:`iso_core.sim.plant_step.PlantStepper`.

    ros2 run iso_plant plant --ros-args -p experiment:=run/experiment.json -p record:=true
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence

import numpy as np
from rclpy.node import Node

from iso_core.sim import cdr
from iso_core.sim.engine import DIAGNOSTICS_PERIOD_S, divergence_reason
from iso_lab import nodekit

__all__ = ["PlantNode", "main"]


class PlantNode(Node):
    """Steps the truth plant when it holds a_g[k-1] and u[k-1]; ends the run (completed or aborted)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("plant", **kwargs)  # type: ignore[arg-type]
        kit = self.kit = nodekit.LoopKit(self, "plant")
        self.realtime = kit.params.declare("realtime", False, "pace steps to wall-clock time, hold late inputs "
                                           "and count missed deadlines (not deterministic)", read_only=True)
        self.plant = kit.prep.plant
        self.n_u = self.plant.n_u
        # critical path first: sensors (estimator/commander), base reaction (table), then truth and clock
        self.pubs = [kit.publisher(t) for t in ("/plant/sensors", "/plant/base_reaction", "/plant/truth", "/clock")]
        self.enc_y = nodekit.JointStateCodec(self.plant.sensor_channels).encode
        self.enc_z = nodekit.JointStateCodec(self.plant.truth_channels).encode
        self.enc_f = cdr.WrenchStampedEncoder("table")
        self.ag: dict[int, np.ndarray] = {0: np.zeros(2)}
        self.u: dict[int, np.ndarray] = {0: np.zeros(self.n_u)}
        self.held = [np.zeros(2), np.zeros(self.n_u)]
        self.warm = [False, not self.n_u]  # first a_g / u received: the loop timeout applies from then on
        kit.subscribe("/table/acceleration", self._on_ag)
        if self.n_u:
            self.dec_u = nodekit.JointStateCodec(self.plant.actuator_names).decode
            kit.subscribe("/actuators/command", self._on_u)
        self.k, self.state, self.exit_code = 1, "waiting", 0
        self.missed = 0
        self.diag_every = max(1, int(round(DIAGNOSTICS_PERIOD_S / kit.prep.spec.dt)))
        self.t_progress = self.t0 = self.t_warm = 0.0
        self.k_warm = 0
        self.create_timer(0.05, self.poll)

    def _on_ag(self, data: bytes) -> None:
        self.ag[self.kit.step_of(data)] = nodekit.decode_doubles(data, 6)[:2]
        self.warm[0] = True
        self._warm()
        self._advance()

    def _on_u(self, data: bytes) -> None:
        self.u[self.kit.step_of(data)] = self.dec_u(data)
        self.warm[1] = True
        self._warm()
        self._advance()

    def _warm(self) -> None:
        """Every input source has delivered: the loop (and its timing for the benchmark) runs from now."""
        if all(self.warm) and not self.t_warm:
            self.t_warm, self.k_warm = time.monotonic(), self.k - 1

    def _advance(self) -> None:
        while self.state == "running" and not self.realtime and self._ready(self.k - 1):
            self._step(self.ag.pop(self.k - 1), self.u.pop(self.k - 1) if self.n_u else self.held[1])

    def _ready(self, j: int) -> bool:
        """True if a_g[j] and (with actuators) u[j] are held."""
        return j in self.ag and (j in self.u or not self.n_u)

    def _step(self, ag: np.ndarray, u: np.ndarray, *, check: bool = True) -> None:
        k, stamp = self.k, self.k * self.kit.dt_ns
        self.held = [ag, u]
        self.plant.step(u, ag)
        y, z, f = self.plant.measure()
        sens, react, truth, clock = self.pubs
        sens.publish(self.enc_y(stamp, y))
        react.publish(self.enc_f(stamp, (f[0], f[1], 0.0), (0.0, 0.0, f[2])))
        truth.publish(self.enc_z(stamp, z))
        clock.publish(cdr.encode_clock(stamp))
        self.k, self.t_progress = k + 1, time.monotonic()
        if not check:
            return
        diverged = divergence_reason(z, k, self.kit.prep.spec.dt)
        if diverged is not None:
            self._end("aborted", diverged)
        elif k == self.kit.last:
            self._end("completed", "")
        elif k % self.diag_every == 0:
            self._report(0, "running", k)

    def _fault(self) -> None:
        """Inputs of step k missing past the timeout: take step k with zero command, end aborted."""
        k = self.k
        missing = [t for t, d in (("/table/acceleration", self.ag), ("/actuators/command", self.u))
                   if k - 1 not in d and (d is self.ag or self.n_u)]
        limit = self._limit()
        self._step(self.ag.get(k - 1, self.held[0]), np.zeros(self.n_u), check=False)
        self._end("aborted", f"no {' and '.join(missing)} for step {k - 1} within {limit:g} s: safe state "
                  f"(zero command) applied at step {k}, t = {k * self.kit.prep.spec.dt:.4f} s", fault_step=k)

    def _end(self, outcome: str, reason: str, *, fault_step: int | None = None) -> None:
        self.state, self.exit_code = outcome, 0 if outcome == "completed" else 1
        # lock-step: timed from the first step with every input in (start-up excluded); paced: from
        # the start of the wall clock the steps are paced to
        t_start, k_start = (self.t0, 0) if self.realtime or not self.t_warm else (self.t_warm, self.k_warm)
        extra: dict[str, object] = {"loop_s": round(time.monotonic() - t_start, 4) if t_start else 0.0,
                                    "loop_steps": self.k - 1 - k_start}
        if fault_step is not None:
            extra.update(fault_step=fault_step, safe_state="zero command")
        self._report(0 if outcome == "completed" else 2, reason or outcome, self.k - 1, **extra)
        (self.get_logger().info if outcome == "completed" else self.get_logger().error)(
            f"run {outcome}{': ' + reason if reason else ''}")

    def _report(self, level: int, message: str, step: int, **extra: object) -> None:
        c = self.plant.counters
        values = {"state": self.state, "step": step, "bearing_travel_exceeded": c.bearing_travel,
                  "actuator_stroke_hits": c.actuator_stroke, "actuator_force_limited": c.actuator_force,
                  "counters": json.dumps(dataclasses.asdict(c)), "realtime": self.realtime,
                  "missed_deadlines": self.missed, **extra}
        self.kit.status(level, message, values, step * self.kit.dt_ns)

    def _limit(self) -> float:
        return self.kit.timeout_s if all(self.warm) else self.kit.startup_timeout_s

    def _realtime_step(self, now: float) -> float:
        """Wall-clock paced step k at t0 + (k-1) dt: hold the newest inputs up to k-1, count missed deadlines."""
        dt = self.kit.prep.spec.dt
        deadline = self.t0 + (self.k - 1) * dt
        if now < deadline:
            return deadline - now
        late = now > deadline + dt
        for i, inbox in enumerate((self.ag, self.u)[:1 + bool(self.n_u)]):
            late |= (self.k - 1) not in inbox
            due = sorted(j for j in inbox if j <= self.k - 1)
            for j in due:
                self.held[i] = inbox.pop(j)
        self.missed += late
        self._step(self.held[0], self.held[1])
        return 0.0

    def poll(self) -> float | None:
        """Start gate, realtime pacing and input timeouts (called by the spin and a 20 Hz timer)."""
        now = time.monotonic()
        if self.state == "waiting":
            if self.kit.connected():
                self.state, self.t0 = "running", now
                self.get_logger().info(f"graph connected, running {self.kit.last} steps")
                self._report(0, "running", 0)
                self._advance()
            elif self.kit.startup_expired():
                self._end("aborted", f"graph not connected within {self.kit.startup_timeout_s:g} s: waiting for "
                          f"{self.kit.waiting_for()}")
            return 0.01
        if self.state != "running":
            return None
        if self.realtime:
            return self._realtime_step(now)
        if now - (self.t_progress or self.t0) > self._limit():
            self._fault()
        return None


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``plant`` (``ros2 run iso_plant plant``)."""
    return nodekit.main(PlantNode, "plant", args)
