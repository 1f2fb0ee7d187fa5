"""Physics checks of the building, bearing and actuator models (SPEC 3)."""

from __future__ import annotations

import itertools
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from iso_core import units
from iso_core.model.actuators import ActuatorParams, actuator_matrices
from iso_core.model.bearings import BearingForces, BearingParams
from iso_core.model.plant import assemble
from iso_core.model.specimens import six_story, two_story
from iso_core.sim.plant_step import PlantStepper

DT = 0.0005


def test_iso_core_does_not_import_rclpy() -> None:
    code = ("import sys, iso_core.sim.engine, iso_core.analysis.calibration, iso_core.excitation.records; "
            "bad = [m for m in sys.modules if m.startswith(('rclpy', 'sensor_msgs', 'geometry_msgs'))]; "
            "sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


@pytest.mark.parametrize("factory", [two_story, six_story])
@pytest.mark.parametrize("config", ["passive", "zeroed"])
def test_static_equilibrium_at_rest(factory, config) -> None:
    """At rest with no input the truth plant stays exactly at rest (and base reaction is zero)."""
    sp = replace(factory(), sensors=replace(factory().sensors, enabled=False))
    p = PlantStepper(sp, config, DT)
    for _ in range(200):
        p.step(np.zeros(p.n_u), np.zeros(2))
    _, truth, reaction = p.measure()
    assert np.all(p.x == 0.0) and np.all(truth == 0.0) and np.all(reaction == 0.0)


def test_static_command_holds_base_at_command() -> None:
    """A constant actuator command moves the base there statically (servo equilibrium, Eq. 4.14)."""
    sp = two_story()
    m = assemble(sp, "zeroed", "y").ss
    x_ss = np.linalg.solve(m.A, -m.B @ np.array([1e-3]))
    disp = m.C[m.output_index(["disp_base_y"])] @ x_ss
    # servo spring k_s = A kq kv K_P / (2 Ct + kc) (Eq. 4.22 at rest) in series with the bearing K_b
    a = sp.actuator("y")
    k_s = a.area * a.kq1 * a.k_v * a.K_P / (2 * a.Ct + a.kc1)
    k_b = sp.building.total_mass * units.G / (2 * sp.bearing.dish_radius)
    assert disp[0] == pytest.approx(1e-3 * k_s / (k_s + k_b), rel=1e-6)


def test_linear_bearing_force_small_amplitude() -> None:
    """Eq. 4.2 reduces to Eq. 4.3 (K_b = W / 2R) for small displacement and mu = 0."""
    sp = two_story()
    W = sp.building.total_mass * units.G
    p = replace(sp.bearing, friction=0.0)
    f = BearingForces(p, W, np.array(sp.building.columns))
    q = np.array([1e-5, -2e-5, 0.0])
    fx, fy, mz = f(q, np.zeros(3))
    kb = W / (2 * p.dish_radius)
    assert fx == pytest.approx(-kb * q[0], rel=1e-3)
    assert fy == pytest.approx(-kb * q[1], rel=1e-3)
    assert abs(mz) < 1e-9


def test_bearing_softens_in_the_cone() -> None:
    """Beyond the dish the restoring force is nearly constant (N sin theta_c): secant stiffness falls."""
    sp = two_story()
    W = sp.building.total_mass * units.G
    f = BearingForces(replace(sp.bearing, friction=0.0), W, np.array(sp.building.columns))
    small = -f(np.array([0.0, 1e-4, 0.0]), np.zeros(3))[1] / 1e-4
    large = -f(np.array([0.0, 0.05, 0.0]), np.zeros(3))[1] / 0.05
    assert large < 0.2 * small
    cone = -f(np.array([0.0, 0.05, 0.0]), np.zeros(3))[1]
    theta_c = np.arctan(0.1)
    assert cone == pytest.approx(W * np.sin(theta_c) * np.cos(theta_c) / (1 + np.sin(theta_c) ** 2))


def test_small_amplitude_nonlinear_equals_linear() -> None:
    """With mu = 0, tiny ground motion: the nonlinear truth plant follows the linear model."""
    sp = two_story()
    sp = replace(sp, bearing=replace(sp.bearing, friction=0.0), sensors=replace(sp.sensors, enabled=False))
    runs = {}
    for bearing in ("nonlinear", "linear"):
        p = PlantStepper(sp, "passive", DT, bearing=bearing)
        out = []
        for k in range(4000):
            p.step(np.zeros(0), np.array([0.0, 1e-3 * np.sin(2 * np.pi * 3 * k * DT)]))
            out.append(p.measure()[1])
        runs[bearing] = np.array(out)
    i = PlantStepper(sp, "passive", DT).truth_channels.index("true_disp_base_y")
    err = np.max(np.abs(runs["nonlinear"][:, i] - runs["linear"][:, i])) / np.max(np.abs(runs["linear"][:, i]))
    assert err < 1e-3


def _response(dt: float, duration: float, sp) -> np.ndarray:
    p = PlantStepper(sp, "zeroed", dt)
    n = int(round(duration / dt))
    i = p.truth_channels.index("true_disp_base_y")
    j = p.truth_channels.index("true_acc_2F_y")
    out = np.zeros((n, 2))
    for k in range(n):
        t = k * dt
        ag = 2.0 * np.sin(2 * np.pi * 2.2 * t) + 1.5 * np.sin(2 * np.pi * 7.1 * t)
        p.step(np.zeros(p.n_u), np.array([0.3 * ag, ag]))
        z = p.measure()[1]
        out[k] = z[i], z[j]
    return out


def test_dt_convergence() -> None:
    """dt = 0.5 ms agrees with a 20x finer step to < 1 % RMS (justifies ZOH + AB2 scheme)."""
    sp = two_story()
    sp = replace(sp, sensors=replace(sp.sensors, enabled=False))
    coarse = _response(DT, 1.0, sp)
    fine = _response(DT / 20, 1.0, sp)[19::20]
    for c in range(2):
        rel = np.sqrt(np.mean((coarse[:, c] - fine[:, c]) ** 2)) / np.sqrt(np.mean(fine[:, c] ** 2))
        assert rel < 0.01, rel


def test_energy_balance_free_passive() -> None:
    """Free passive vibration, linear bearing: mechanical energy decays exactly by the dissipated power."""
    sp = two_story()
    m = assemble(sp, "passive", "full")
    from iso_core.model.building import structure_matrices
    s = structure_matrices(sp.building)
    A = m.ss.A
    n = m.n_dof
    K = -np.diag(np.diag(s.M)) @ A[n:, :n]
    C = -np.diag(np.diag(s.M)) @ A[n:, n:]
    M = s.M
    p = PlantStepper(replace(sp, sensors=replace(sp.sensors, enabled=False)), "passive", DT, bearing="linear")
    p.x[n + 1] = 0.05  # base velocity y
    p.x[n + 3 * 2 + 1] = 0.03
    energy, dissipated = [], 0.0

    def e(x: np.ndarray) -> float:
        q, v = x[:n], x[n:]
        return 0.5 * v @ M @ v + 0.5 * q @ K @ q

    e0 = e(p.x)
    for _ in range(4000):
        v0 = p.x[n:].copy()
        p.step(np.zeros(0), np.zeros(2))
        v1 = p.x[n:]
        # trapezoidal estimate of the dissipated work over the step
        dissipated += 0.5 * DT * (v0 @ C @ v0 + v1 @ C @ v1)
        energy.append(e(p.x))
    assert energy[-1] < e0
    assert energy[-1] + dissipated == pytest.approx(e0, rel=2e-3)


def test_poles_cross_into_rhp_as_kp_grows() -> None:
    """Too large a servo gain K_P drives the zeroed plant unstable (SPEC 3.3)."""
    def max_real(kp_ma_per_in: float) -> float:
        sp = two_story()
        acts = tuple(replace(a, K_P=kp_ma_per_in * units.MA / units.IN) for a in sp.actuators)
        return float(np.linalg.eigvals(assemble(replace(sp, actuators=acts), "zeroed", "y").ss.A).real.max())
    values = [max_real(k) for k in (0.5, 1.0, 2.0, 4.0)]
    assert values[0] < 0 and values[-1] > 0
    assert all(a < b for a, b in itertools.pairwise(values))


@pytest.mark.parametrize("order", [1, 2, 3])
def test_actuator_orders_static_stiffness_positive(order: int) -> None:
    """Every Table 4.1 model gives a stable servo with a restoring CSI loop."""
    am = actuator_matrices(ActuatorParams.table_4_1(order))
    assert np.all(np.linalg.eigvals(am.A_a).real < 0)
    assert am.B_a[-1] > 0


def test_decoupled_subsystems_match_full_model() -> None:
    """The y subsystem's poles are a subset of the full model's (exact decoupling, SPEC 3.4)."""
    full = np.sort_complex(assemble(six_story(), "zeroed", "full").ss.poles())
    y = assemble(six_story(), "zeroed", "y").ss.poles()
    x = assemble(six_story(), "zeroed", "x").ss.poles()
    assert len(x) + len(y) == len(full)
    both = np.sort_complex(np.concatenate([x, y]))
    assert np.allclose(both, full, rtol=1e-6, atol=1e-6)


def test_model_orders() -> None:
    """Orders of SPEC 3.4: y 2(ns+1) + order states, x 4(ns+1) + 2 order states."""
    assert assemble(two_story(), "zeroed", "y").ss.n_states == 2 * 3 + 2
    assert assemble(six_story(), "zeroed", "x").ss.n_states == 4 * 7 + 6
    assert assemble(two_story(), "passive", "y").ss.n_states == 6


def test_bad_parameters_raise() -> None:
    with pytest.raises(ValueError, match="dish_radius"):
        BearingParams(dish_radius=-1.0)
    with pytest.raises(ValueError, match="order"):
        ActuatorParams.table_4_1(4)
    with pytest.raises(ValueError, match="unknown configuration"):
        assemble(two_story(), "semi")
