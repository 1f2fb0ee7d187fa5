"""Per-sample Kalman estimator step (predict / update with the applied command)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from test_control_models import design_two_story

from iso_core.control import KalmanStep, OffsetEstimator, zoh


def filterpy_style_run(F: np.ndarray, Bu: np.ndarray, H: np.ndarray, Du: np.ndarray, Q: np.ndarray,
                       R: np.ndarray, S: np.ndarray, P0: np.ndarray, ys: np.ndarray,
                       us: np.ndarray) -> np.ndarray:
    """Textbook time-varying Kalman filter (filterpy's predict / update), correlated noise S."""
    x, P = np.zeros(F.shape[0]), P0.copy()
    u_prev, e_prev, SR = np.zeros(Bu.shape[1]), np.zeros(H.shape[0]), np.zeros((F.shape[0], H.shape[0]))
    out = []
    for y, u in zip(ys, us, strict=True):
        # predict (with the correlation term S Re^-1 e of the previous step)
        x = F @ x + Bu @ u_prev + SR @ e_prev
        # update
        Re = H @ P @ H.T + R
        Kg = P @ H.T @ np.linalg.inv(Re)
        e = y - H @ x - Du @ u_prev
        x = x + Kg @ e
        P_post = (np.eye(len(x)) - Kg @ H) @ P
        # covariance prediction for the next step: P = F P F' + Q - ... (correlated form)
        SR = S @ np.linalg.inv(Re)
        P = F @ P_post @ F.T + Q - SR @ Re @ SR.T - F @ Kg @ S.T - S @ Kg.T @ F.T
        out.append(x.copy())
        u_prev, e_prev = u, e
    return np.array(out)


@pytest.mark.parametrize("feedforward", [False, True])
def test_kalman_step_equals_textbook_filter_started_at_steady_state(feedforward: bool) -> None:
    # plain design with feed-forward has correlated noise (Jk != 0); with the KT filter it has none
    c = design_two_story(input_filter=not feedforward, feedforward=feedforward)
    dt, W, V = c.dt, c.weights.Q_w, c.weights.R_v
    Q = c.Ed @ (W / dt) @ c.Ed.T
    R = (V + c.plant.F @ W @ c.plant.F.T) / dt
    S = c.Ed @ (W / dt) @ c.plant.F.T
    P0 = scipy.linalg.solve_discrete_are(c.Ad.T, c.Cd.T, Q, R, s=S)
    assert bool(np.any(c.Jk)) == feedforward
    rng = np.random.default_rng(7)
    N = 300
    ys = rng.standard_normal((N, len(c.measurements))) * 0.1
    us = rng.standard_normal((N, len(c.commands))) * 1e-3
    ref = filterpy_style_run(c.Ad, c.Bd, c.Cd, c.Dd, Q, R, S, P0, ys, us)
    step = KalmanStep.from_controller(c)
    got = np.empty_like(ref)
    u_prev = np.zeros(len(c.commands))
    for k in range(N):
        got[k] = step.update(ys[k], u_prev)
        u_prev = us[k]
    scale = np.max(np.abs(ref), axis=0)
    # 1e-12 with E[w v'] = 0; the correlated case inherits the Riccati solver's ~1e-11 accuracy
    tol = 1e-9 if feedforward else 1e-12
    assert np.max(np.abs(got - ref) / np.maximum(scale, 1e-300)) < tol


def test_kalman_step_explicit_small_system_exact() -> None:
    A, B = np.array([[0.0, 1.0], [-4.0, -0.4]]), np.array([[0.0], [1.0]])
    Ad, Bd = zoh(A, B, 0.01)
    Cd, Dd, Lk = np.array([[1.0, 0.0]]), np.array([[0.5]]), np.array([[0.3], [0.1]])
    step = KalmanStep(Ad, Bd, Cd, Dd, Lk)
    x, u_prev = np.zeros(2), np.zeros(1)
    rng = np.random.default_rng(0)
    for _ in range(200):
        y, u = rng.standard_normal(1), rng.standard_normal(1)
        # xp = Ad x + Bd u[k-1];  x = xp + Lk (y - Cd xp - Dd u[k-1])
        xp = np.hstack([Ad, Bd]) @ np.concatenate([x, u_prev])
        x = xp + Lk @ (y - np.hstack([Cd, Dd]) @ np.concatenate([xp, u_prev]))
        got = step.update(y, u_prev)
        np.testing.assert_array_equal(got, x)  # same operation order: bit for bit
        np.testing.assert_array_equal(step.xhat_prior, xp)
        u_prev = u


def test_offset_is_removed() -> None:
    c = design_two_story()
    rng = np.random.default_rng(1)
    offset = np.array([1e-3, 0.2, -0.1, 0.05])
    pre = offset + 1e-4 * rng.standard_normal((2000, 4))
    a, b = KalmanStep.from_controller(c), KalmanStep.from_controller(c)
    measured = a.measure_offset(pre)
    np.testing.assert_allclose(measured, offset, atol=1e-5)
    est = OffsetEstimator(4, 2000)
    for row in pre:
        est.add(row)
    assert est.done and est.count == 2000
    np.testing.assert_allclose(est.offset, measured, rtol=1e-12)
    est.add(pre[0] + 100.0)  # ignored after the window
    np.testing.assert_allclose(est.offset, measured, rtol=1e-12)
    b.offset = est.offset
    u = np.zeros(1)
    ys = rng.standard_normal((50, 4)) * 0.01
    for y in ys:
        xa = a.update(y + measured, u)
        xb = b.update(y + measured, u)
    np.testing.assert_allclose(xa, xb, rtol=1e-12)
    fresh = KalmanStep.from_controller(c)
    for y in ys:
        xf = fresh.update(y, u)
    np.testing.assert_allclose(xa, xf, rtol=1e-9, atol=1e-15)


def test_reset_and_errors() -> None:
    c = design_two_story()
    step = KalmanStep.from_controller(c)
    first = step.update(np.ones(4), np.zeros(1)).copy()
    step.update(np.ones(4), np.ones(1))
    step.reset()
    np.testing.assert_array_equal(step.update(np.ones(4), np.zeros(1)), first)
    with pytest.raises(ValueError, match="Lk must have shape"):
        KalmanStep(c.Ad, c.Bd, c.Cd, c.Dd, c.Lk[:, :2])
    with pytest.raises(ValueError, match="samples must have shape"):
        step.measure_offset(np.zeros((10, 3)))
    with pytest.raises(ValueError, match="offset"):
        OffsetEstimator(2, 5).offset  # noqa: B018
