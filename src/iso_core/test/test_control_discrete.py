"""Discrete implementation vs continuous design (saturation inactive)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from test_control_models import design_two_story, shear_building

from iso_core.control import CommanderStep, KalmanStep, loop_response, stability_margins
from iso_core.control.analysis import _freqresp

F_CHECK = np.geomspace(0.1, 100.0, 120)
DESIGNS = {
    "kt": {"input_filter": True},
    "kt_ff": {"input_filter": True, "feedforward": True},
    "kt_lp": {"input_filter": True, "output_filter": True},
    "plain": {"input_filter": False},
    "plain_ff": {"input_filter": False, "feedforward": True},
}


@pytest.mark.parametrize("name", ["kt_ff", "plain_ff"])
def test_step_objects_equal_discrete_lti_controller(name: str) -> None:
    c = design_two_story(**DESIGNS[name])  # type: ignore[arg-type]
    Ak, Bk, Ck, Dk = c.discrete_matrices()
    rng = np.random.default_rng(3)
    N = 400
    ys = rng.standard_normal((N, len(c.measurements))) * 1e-3
    T = np.arange(N) * c.dt
    u_lti = control.forced_response(control.ss(Ak, Bk, Ck, Dk, c.dt), T, ys.T).outputs
    est, cmd = KalmanStep.from_controller(c), CommanderStep.from_controller(c)
    u = np.zeros(len(c.commands))
    got = np.empty((N, len(c.commands)))
    for k in range(N):
        u, _, sat = cmd.command(est.update(ys[k], u))
        assert not sat.any()
        got[k] = u
    np.testing.assert_allclose(got.T, np.atleast_2d(u_lti), rtol=1e-9, atol=1e-12 * np.max(np.abs(got)))


@pytest.mark.parametrize("name", list(DESIGNS))
def test_discrete_loop_gain_matches_continuous_below_100_hz(name: str) -> None:
    c = design_two_story(**DESIGNS[name])  # type: ignore[arg-type]
    model = shear_building()
    lc = loop_response(c, model, F_CHECK)
    ld = loop_response(c, model, F_CHECK, discrete=True)
    # L = H_uy H_yu of the sampled loop (ZOH plant, discrete controller) vs Eq. 6.20 in continuous time
    err = np.abs(ld.L - lc.L)[:, 0, 0] / np.maximum(np.abs(lc.L[:, 0, 0]), 1.0)
    assert np.max(err) < 0.02
    assert np.max(np.abs(ld.S - lc.S)) < 0.02


@pytest.mark.parametrize("name", list(DESIGNS))
def test_discrete_controller_matches_continuous_eq_6_11_below_100_hz(name: str) -> None:
    c = design_two_story(**DESIGNS[name])  # type: ignore[arg-type]
    Hc = _freqresp(*c.continuous_matrices(), 2j * np.pi * F_CHECK)
    z = np.exp(2j * np.pi * F_CHECK * c.dt)
    # the discrete design compensates the half-sample lag of the ZOH: compare Hd(z) e^{-j w dt / 2} with Hc
    Hd = _freqresp(*c.discrete_matrices(), z, c.dt) * np.exp(-1j * np.pi * F_CHECK * c.dt)[:, None, None]
    columns = c.plant.feedback_index if name == "plain_ff" else range(len(c.measurements))
    for j in columns:
        err = np.max(np.abs(Hd[:, :, j] - Hc[:, :, j])) / np.max(np.abs(Hc[:, :, j]))
        assert err < 0.03, f"{c.measurements[j]}: {err:.4f}"


def test_discrete_and_continuous_closed_loops_are_stable() -> None:
    for options in DESIGNS.values():
        m = stability_margins(design_two_story(**options), shear_building())  # type: ignore[arg-type]
        assert m.stable and m.max_real < 0 and m.spectral_radius < 1
