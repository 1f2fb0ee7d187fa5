"""Truth-plant step function: the nonlinear isolated building with actuators (ARCHITECTURE 3, step 2).

Integration scheme: exact ZOH discretisation of the linear model (Eq. 4.16 with the linear bearing
of Eq. 4.3), with the nonlinear remainder (bearing law Eq. 4.2 minus its linearisation, travel and
stroke stops, optionally the square-root valve flow Eq. 4.8) applied as a generalised force held
over the step and extrapolated to the mid-step (Adams-Bashforth 2). The linear part, which holds
the stiff hydraulic and structural dynamics, is thus integrated exactly and the smooth nonlinear
remainder to second order; ``test_plant_step`` checks convergence against a 20x finer step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iso_core.model.actuators import actuator_matrices, valve_flow_correction
from iso_core.model.bearings import BearingForces, linear_bearing_stiffness
from iso_core.model.plant import ACTUATORS, PlantModel, SpecimenParams, assemble
from iso_core.model.sensors import SensorModel, sensor_kind
from iso_core.sim.discretize import zoh
from iso_core.units import G

__all__ = ["PlantCounters", "PlantStepper"]

Array = NDArray[np.float64]


@dataclass
class PlantCounters:
    """Limit events counted over a run (reported on /diagnostics and in run.json)."""

    bearing_travel: int = 0
    actuator_stroke: int = 0
    actuator_force: int = 0


class PlantStepper:
    """Advance the full 3-D truth plant one sample and produce its channels.

    Parameters
    ----------
    specimen, config
        What stands on the table and how it is configured (passive | zeroed | active).
    dt
        Sample period [s].
    seed
        Seed of the sensor noise.
    bearing
        'nonlinear' (Eq. 4.2, default) or 'linear' (Eq. 4.3 only).
    """

    def __init__(self, specimen: SpecimenParams, config: str, dt: float, *, seed: int = 0,
                 bearing: str = "nonlinear", stop_stiffness: float = 2.0e6) -> None:
        if bearing not in ("nonlinear", "linear"):
            raise ValueError(f"bearing must be 'nonlinear' or 'linear', got {bearing!r}")
        self.model: PlantModel = assemble(specimen, config, "full")
        m, ss = self.model, self.model.ss
        self.dt = float(dt)
        self.nonlinear = bearing == "nonlinear"
        self._stop_k = float(stop_stiffness)
        n_u, n_w = ss.B.shape[1], ss.E.shape[1]
        self._acts = [(name, specimen.actuator(name), m.actuator_slices[name]) for name in m.actuator_names]
        self._flow = [a for a in self._acts if a[1].nonlinear_flow]
        n_flow = sum(p.n_states for _, p, _ in self._flow)
        B_flow = np.zeros((ss.n_states, n_flow))
        col = 0
        for _, p, sl in self._flow:
            B_flow[sl, col:col + p.n_states] = np.eye(p.n_states)
            col += p.n_states
        Phi, Gam = zoh(ss.A, np.hstack([ss.B, ss.E, m.B_nl, B_flow]), self.dt)
        self._Phi = Phi
        self._G_u, self._G_w = Gam[:, :n_u], Gam[:, n_u:n_u + n_w]
        self._G_f = Gam[:, n_u + n_w:n_u + n_w + 3]
        self._G_flow = Gam[:, n_u + n_w + 3:]
        self.n_u = n_u
        b = specimen.building
        weight = b.total_mass * G
        self._bearing = BearingForces(specimen.bearing, weight, np.array(b.columns))
        self._kb = linear_bearing_stiffness(specimen.bearing, weight, np.array(b.columns))
        self._n = m.n_dof
        # actuator attachment rows on the base DOFs, limits and force rows
        self._attach = []
        for name, p, sl in self._acts:
            t, _ = specimen.attachment(name)
            self._attach.append((t, p.stroke, sl, actuator_matrices(p).C_a, p.force_limit))
        sens = [ss.outputs.index(c) for c in m.sensor_channels]
        truth = [ss.outputs.index(c) for c in m.truth_channels]
        self._C_y = ss.C[sens]
        self._D_y = m.D_nl[sens]
        self._C_z = ss.C[truth]
        self._D_z = m.D_nl[truth]
        self._R = m.reaction_rows
        kinds = [sensor_kind(c, passive=config == "passive") for c in m.sensor_channels]
        self.sensors = SensorModel(m.sensor_channels, kinds, specimen.sensors, seed)
        self.sensor_channels = m.sensor_channels
        self.truth_channels = m.truth_channels
        self.command_channels = tuple(f"u_{a}" for a in m.actuator_names)
        self.counters = PlantCounters()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Start from rest at zero displacement (static equilibrium)."""
        n_states = self._Phi.shape[0]
        self.x = np.zeros(n_states)
        self._f_now = np.zeros(3)
        self._f_prev = np.zeros(3)
        self._flow_now = np.zeros(self._G_flow.shape[1])
        self._flow_prev = self._flow_now.copy()
        self._u = np.zeros(self.n_u)

    def _nonlinear_force(self, x: Array) -> Array:
        """Generalised base force beyond the linear model: bearing remainder and stroke stops."""
        n = self._n
        qb, vb = x[0:3], x[n:n + 3]
        f = np.zeros(3)
        if self.nonlinear:
            fx, fy, mz = self._bearing(qb, vb)
            # remainder = nonlinear bearing force - linear bearing force (-K_b q_b) already in A
            f[0], f[1], f[2] = fx, fy, mz
            f += self._kb @ qb
            if self._bearing.travel_exceeded:
                self.counters.bearing_travel += 1
        for t, stroke, _, _, _ in self._attach:
            pos = float(t @ qb)
            if abs(pos) > stroke:
                self.counters.actuator_stroke += 1
                f -= t * (self._stop_k * (pos - np.sign(pos) * stroke))
        return f

    def _flow_correction(self, x: Array, u: Array) -> Array:
        out = self._flow_now.copy()
        col = 0
        n = self._n
        for (name, p, sl) in self._flow:
            t, _ = self.model.specimen.attachment(name)
            j = self.model.actuator_names.index(name)
            pos, vel = float(t @ x[0:3]), float(t @ x[n:n + 3])
            valve_flow_correction(p, x[sl], pos, vel, float(u[j]), out[col:col + p.n_states])
            col += p.n_states
        return out

    # ------------------------------------------------------------------ step
    def step(self, u: Array, ag: Array) -> None:
        """Integrate from t_(k-1) to t_k with command ``u`` (n_u) and ground acc. ``ag`` (x, y) held."""
        # f(t_(k-1/2)) ~ 1.5 f(t_(k-1)) - 0.5 f(t_(k-2))   (Adams-Bashforth 2)
        f_mid = 1.5 * self._f_now - 0.5 * self._f_prev
        # x[k] = Phi x[k-1] + Gamma_u u + Gamma_w ag + Gamma_f f_mid
        x = self._Phi @ self.x + self._G_u @ u + self._G_w @ ag + self._G_f @ f_mid
        if self._flow:
            x += self._G_flow @ (1.5 * self._flow_now - 0.5 * self._flow_prev)
        for _, _, sl, C_a, f_max in self._attach:
            # force limit (500 lb): project the pressure state back onto |C_a xa| <= f_max
            f_a = float(C_a @ x[sl])
            if abs(f_a) > f_max:
                self.counters.actuator_force += 1
                x[sl] -= C_a * ((f_a - np.sign(f_a) * f_max) / float(C_a @ C_a))
        self.x = x
        self._f_prev = self._f_now
        self._f_now = self._nonlinear_force(x)
        if self._flow:
            self._flow_prev = self._flow_now
            self._flow_now = self._flow_correction(x, u)

    def measure(self) -> tuple[Array, Array, Array]:
        """Channels at t_k: ``(sensors (noisy), truth, base reaction [f_x, f_y, m_z])``."""
        x, f = self.x, self._f_now
        clean = self._C_y @ x + self._D_y @ f
        truth = self._C_z @ x + self._D_z @ f
        reaction = self._R[:, :len(x)] @ x + self._R[:, len(x):] @ f
        return self.sensors.apply(clean), truth, reaction

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return self.model.actuator_names

    @staticmethod
    def full_command(u_named: dict[str, float]) -> Array:
        """Command vector in ``ACTUATORS`` order from a name -> value mapping (missing = 0)."""
        return np.array([float(u_named.get(a, 0.0)) for a in ACTUATORS])
