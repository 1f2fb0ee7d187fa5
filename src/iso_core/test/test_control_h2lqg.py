"""H2/LQG design: LQR (Eq. 6.5 - 6.7), Kalman (Eq. 6.8 - 6.10), controller (Eq. 6.11), discretisation."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from test_control_models import FEEDBACK_F, design_two_story, shear_building

import iso_core.control.h2lqg as h2lqg
from iso_core.control import (
    ControlDesignError,
    DesignPlant,
    KanaiTajimi,
    StabilityMargins,
    design_h2lqg,
    discrete_kalman_gain,
    discrete_lqr_gain,
    kalman_gain,
    lqr_gain,
    sampled_data_weights,
    weight_matrix,
    zoh,
)
from iso_core.model.statespace import StateSpaceModel


def scalar_model(a: float, b: float) -> StateSpaceModel:
    one = np.ones((1, 1))
    return StateSpaceModel(A=a * one, B=b * one, E=one, C=one, D=0 * one, F=0 * one, states=("x",),
                           inputs=("u",), disturbances=("w",), outputs=("z",), name="scalar")


def random_plant(seed: int, *, n: int = 5, m: int = 2, p: int = 3, q: int = 2, correlated: bool = False,
                 Dz: bool = True) -> DesignPlant:
    rng = np.random.default_rng(seed)
    return DesignPlant(A=rng.standard_normal((n, n)), B=rng.standard_normal((n, m)),
                       E=rng.standard_normal((n, q)), C=rng.standard_normal((p, n)),
                       D=rng.standard_normal((p, m)),
                       F=rng.standard_normal((p, q)) if correlated else np.zeros((p, q)),
                       Cz=rng.standard_normal((4, n)), Dz=rng.standard_normal((4, m)) if Dz else np.zeros((4, m)),
                       states=tuple(f"x{i}" for i in range(n)), inputs=tuple(f"u{i}" for i in range(m)),
                       noises=tuple(f"w{i}" for i in range(q)), measurements=tuple(f"y{i}" for i in range(p)),
                       regulated=tuple(f"z{i}" for i in range(4)), n_model=n)


@pytest.mark.parametrize(("a", "b", "q", "r"), [(-1.0, 1.0, 1.0, 1.0), (2.0, 0.5, 10.0, 0.1), (0.0, 3.0, 4.0, 2.0)])
def test_scalar_lqr_and_kalman_match_closed_form(a: float, b: float, q: float, r: float) -> None:
    qw, rv = 3.0, 0.5
    c = design_h2lqg(scalar_model(a, b), feedback=["z"], regulated=["z"], Q_z=q, R_u=r, Q_w=qw, R_v=rv,
                     report=False, limits_stroke_m=1.0)
    # 2 a P - P^2 b^2 / r + q = 0  ->  K = b P / r = (a + sqrt(a^2 + b^2 q / r)) / b
    assert c.K[0, 0] == pytest.approx((a + math.sqrt(a * a + b * b * q / r)) / b, rel=1e-10)
    # 2 a M - M^2 / rv + qw = 0  ->  L = M / rv = a + sqrt(a^2 + qw / rv)
    assert c.L[0, 0] == pytest.approx(a + math.sqrt(a * a + qw / rv), rel=1e-10)


def test_lqr_with_cross_term_matches_control_lqr_on_random_system() -> None:
    plant = random_plant(1)
    rng = np.random.default_rng(2)
    G = rng.standard_normal((4, 4))
    Q_z, R_u = G @ G.T, np.diag([0.5, 2.0])
    K, P = lqr_gain(plant, Q_z, R_u)
    A, B, Cz, Dz = plant.A, plant.B, plant.Cz, plant.Dz
    Q, R, N = Cz.T @ Q_z @ Cz, R_u + Dz.T @ Q_z @ Dz, Cz.T @ Q_z @ Dz
    K_ref, P_ref, _ = control.lqr(A, B, 0.5 * (Q + Q.T), 0.5 * (R + R.T), N)
    np.testing.assert_allclose(K, K_ref, rtol=1e-10, atol=1e-12)
    # Eq. 6.7: K = (R_u + Dz' Qz Dz)^-1 (B' P + Dz' Qz Cz) with P from scipy's Riccati solver
    P_sp = scipy.linalg.solve_continuous_are(A, B, Q, R, s=N)
    np.testing.assert_allclose(P, P_sp, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ P_sp + Dz.T @ Q_z @ Cz), rtol=1e-8, atol=1e-10)
    assert np.max(np.linalg.eigvals(A - B @ K).real) < 0


def test_kalman_gain_matches_control_lqe() -> None:
    plant = random_plant(3)
    Q_w, R_v = np.diag([1.0, 0.3]), np.diag([0.1, 0.2, 0.5])
    L, M = kalman_gain(plant, Q_w, R_v)
    L_ref, M_ref, _ = control.lqe(plant.A, plant.E, plant.C, Q_w, R_v)
    np.testing.assert_allclose(L, L_ref, rtol=1e-10)
    np.testing.assert_allclose(M, M_ref, rtol=1e-10)
    # Eq. 6.10: L = M C' R_v^-1
    np.testing.assert_allclose(L, M @ plant.C.T @ np.linalg.inv(R_v), rtol=1e-10)


def test_kalman_gain_with_correlated_noise_solves_the_riccati_equation() -> None:
    plant = random_plant(4, correlated=True)
    Q_w, R_v = np.diag([1.0, 0.3]), np.diag([0.1, 0.2, 0.5])
    L, M = kalman_gain(plant, Q_w, R_v)
    A, E, C, F = plant.A, plant.E, plant.C, plant.F
    R, S = R_v + F @ Q_w @ F.T, E @ Q_w @ F.T
    M_ref = scipy.linalg.solve_continuous_are(A.T, C.T, E @ Q_w @ E.T, R, s=S)
    np.testing.assert_allclose(M, M_ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(L, (M_ref @ C.T + S) @ np.linalg.inv(R), rtol=1e-8, atol=1e-10)
    residual = A @ M + M @ A.T - (M @ C.T + S) @ np.linalg.solve(R, C @ M + S.T) + E @ Q_w @ E.T
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(M))


@pytest.mark.parametrize("correlated", [False, True])
def test_discrete_kalman_gain_matches_dlqe_and_dare(correlated: bool) -> None:
    plant = random_plant(5, correlated=correlated)
    plant = dataclasses.replace(plant, A=plant.A - 3.0 * np.eye(5))
    dt = 1e-3
    Q_w, R_v = np.diag([1.0, 0.3]), np.diag([0.1, 0.2, 0.5])
    Ad, BEd = zoh(plant.A, np.hstack([plant.B, plant.E]), dt)
    Ed = BEd[:, 2:]
    Lk, Jk, P = discrete_kalman_gain(Ad, Ed, plant.C, plant.F, Q_w, R_v, dt)
    # documented conversion: Qd = Ed (Q_w/dt) Ed', Rd = (R_v + F Q_w F')/dt, Sd = Ed (Q_w/dt) F'
    Qd, Rd, Sd = Ed @ Q_w @ Ed.T / dt, (R_v + plant.F @ Q_w @ plant.F.T) / dt, Ed @ Q_w @ plant.F.T / dt
    if not correlated:
        L_pred, P_ref, _ = control.dlqe(Ad, Ed, plant.C, Q_w / dt, Rd)
        np.testing.assert_allclose(P, P_ref, rtol=1e-9, atol=1e-14)
        np.testing.assert_allclose(Ad @ Lk, L_pred, rtol=1e-9, atol=1e-12)
        assert not np.any(Jk)
    P_ref = scipy.linalg.solve_discrete_are(Ad.T, plant.C.T, Qd, Rd, s=Sd)
    np.testing.assert_allclose(P, P_ref, rtol=1e-8, atol=1e-14)
    Re = plant.C @ P_ref @ plant.C.T + Rd
    # one-step predictor gain (A P C' + S) Re^-1 = Ad Lk + Jk
    np.testing.assert_allclose(Ad @ Lk + Jk, (Ad @ P_ref @ plant.C.T + Sd) @ np.linalg.inv(Re), rtol=1e-8,
                               atol=1e-12)


def test_sampled_data_weights_equal_quadrature() -> None:
    a, b, dt = -2.0, 3.0, 0.05
    Q, R, N = np.array([[4.0]]), np.array([[0.5]]), np.array([[0.7]])
    Qd, Rd, Nd = sampled_data_weights(np.array([[a]]), np.array([[b]]), Q, R, N, dt)

    def integrand(t: float, i: int, j: int) -> float:
        # [x(t); u] = Phi(t) [x0; u],  Phi = [[e^{at}, b (e^{at} - 1) / a], [0, 1]]
        Phi = np.array([[math.exp(a * t), b * (math.exp(a * t) - 1) / a], [0.0, 1.0]])
        W = np.block([[Q, N], [N.T, R]])
        return float((Phi.T @ W @ Phi)[i, j])

    Wd = np.array([[scipy.integrate.quad(integrand, 0, dt, args=(i, j))[0] for j in range(2)] for i in range(2)])
    np.testing.assert_allclose([Qd[0, 0], Nd[0, 0], Rd[0, 0]], [Wd[0, 0], Wd[0, 1], Wd[1, 1]], rtol=1e-10)


def test_discrete_lqr_gain_converges_to_continuous() -> None:
    plant = random_plant(6, Dz=False)
    Q_z, R_u = np.eye(4), np.eye(2)
    K, _ = lqr_gain(plant, Q_z, R_u)
    errors = [np.max(np.abs(discrete_lqr_gain(plant, Q_z, R_u, dt) - K)) / np.max(np.abs(K))
              for dt in (1e-3, 1e-4)]
    assert errors[1] < 1e-2
    assert errors[0] / errors[1] == pytest.approx(10.0, rel=0.2)  # first order in dt


def test_design_controller_is_eq_6_11_and_feedforward_columns() -> None:
    c = design_two_story(feedforward=True)
    A, B, C, D = c.plant.A, c.plant.B, c.plant.C, c.plant.D
    Ac, Bc, Cc, Dc = c.continuous_matrices()
    np.testing.assert_allclose(Ac, A - B @ c.K - c.L @ C + c.L @ D @ c.K)
    np.testing.assert_array_equal(Bc, c.L)
    np.testing.assert_array_equal(Cc, -c.K)
    assert not np.any(Dc)
    assert c.measurements == (*FEEDBACK_F, "ag_y") and c.ground == ("ag_y",)
    np.testing.assert_array_equal(c.feedforward_gain, c.L[:, [4]])
    assert np.any(c.feedforward_gain)
    c0 = design_two_story(feedforward=False)
    assert c0.measurements == FEEDBACK_F and c0.feedforward_gain.shape == (c0.n_states, 0)
    assert c0.limits_stroke_m.tolist() == [pytest.approx(0.1016)]


@pytest.mark.parametrize(("weight", "value", "match"), [
    ("R_u", 0.0, "R_u must be positive definite"),
    ("R_u", -1.0, "R_u must be positive definite"),
    ("R_v", {"disp_base_y": 1.0}, "R_v must be positive definite"),
    ("Q_z", {"acc_1F_y": -1.0}, "Q_z must be positive semi-definite"),
    ("Q_z", 0.0, "Q_z is all zero"),
    ("Q_w", -2.0, "Q_w must be positive semi-definite"),
    ("Q_z", {"acc_9F_y": 1.0}, r"Q_z names unknown channel\(s\) \['acc_9F_y'\]"),
    ("R_v", [1.0, 2.0], "R_v diagonal has 2 entries, expected 4"),
    ("R_u", [[1.0, 2.0], [3.0, 4.0]], r"R_u has shape \(2, 2\), expected \(1, 1\)"),
])
def test_bad_weights_raise(weight: str, value: object, match: str) -> None:
    options: dict[str, Any] = {weight: value}
    with pytest.raises(ControlDesignError, match=match):
        design_two_story(**options)


def test_weight_matrix_forms() -> None:
    labels = ["a", "b"]
    np.testing.assert_array_equal(weight_matrix("Q", 2.0, labels, definite="psd"), 2 * np.eye(2))
    np.testing.assert_array_equal(weight_matrix("Q", [1.0, 0.0], labels, definite="psd"), np.diag([1.0, 0.0]))
    np.testing.assert_array_equal(weight_matrix("Q", {"b": 3.0}, labels, definite="psd"), np.diag([0.0, 3.0]))
    with pytest.raises(ControlDesignError, match="not symmetric"):
        weight_matrix("Q", [[1.0, 0.5], [0.0, 1.0]], labels, definite="psd")


def test_undetectable_unstable_mode_raises() -> None:
    # x1 unstable and driven by u, but not seen by the feedback channel y = x2
    model = StateSpaceModel(A=np.diag([1.0, -1.0]), B=np.array([[1.0], [0.0]]), E=np.array([[0.0], [1.0]]),
                            C=np.array([[0.0, 1.0], [1.0, 0.0]]), D=np.zeros((2, 1)), F=np.zeros((2, 1)),
                            states=("x1", "x2"), inputs=("u",), disturbances=("w",), outputs=("y", "z"))
    with pytest.raises(ControlDesignError, match="Kalman"):
        design_h2lqg(model, feedback=["y"], regulated=["z"], Q_z=1.0, R_u=1.0, Q_w=1.0, R_v=1.0, report=False)


def test_uncontrollable_unstable_mode_raises() -> None:
    model = StateSpaceModel(A=np.diag([1.0, -1.0]), B=np.array([[0.0], [1.0]]), E=np.array([[1.0], [1.0]]),
                            C=np.eye(2), D=np.zeros((2, 1)), F=np.zeros((2, 1)),
                            states=("x1", "x2"), inputs=("u",), disturbances=("w",), outputs=("y", "z"))
    with pytest.raises(ControlDesignError, match="LQR"):
        design_h2lqg(model, feedback=["y", "z"], regulated=["y"], Q_z=1.0, R_u=1.0, Q_w=1.0, R_v=1.0,
                     report=False)


def test_unstable_closed_loop_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(h2lqg, "stability_margins", lambda *_: StabilityMargins(max_real=0.3, spectral_radius=0.9))
    with pytest.raises(ControlDesignError, match=r"closed loop of 'T1' .* is unstable"):
        design_two_story()
    monkeypatch.setattr(h2lqg, "stability_margins", lambda *_: StabilityMargins(max_real=-1.0, spectral_radius=1.2))
    with pytest.raises(ControlDesignError, match="discrete closed loop"):
        design_two_story()


def test_bad_dt_and_commands() -> None:
    with pytest.raises(ControlDesignError, match="dt must be"):
        design_two_story(dt=0.0)
    with pytest.raises(ControlDesignError, match="u_x1"):
        design_two_story(commands=["u_x1"])


def test_filters_from_mappings_and_bad_filter() -> None:
    model = shear_building()
    options: dict[str, Any] = {"feedback": FEEDBACK_F, "regulated": FEEDBACK_F, "Q_z": {"acc_2F_y": 1.0},
                               "R_u": 1e6, "Q_w": 1.0, "R_v": 1e-3, "report": False}
    a = design_h2lqg(model, input_filter={"f_g_hz": 6.0, "zeta_g": 0.6}, **options)
    b = design_h2lqg(model, input_filter=KanaiTajimi.from_hz(6.0, 0.6), **options)
    np.testing.assert_array_equal(a.Kd, b.Kd)
    assert a.input_filter == b.input_filter
    with pytest.raises(ControlDesignError, match="input filter must be"):
        design_h2lqg(model, input_filter={"w_g": 1.0}, **options)
