"""LQR commander step: modes, saturation, counters."""

from __future__ import annotations

import numpy as np
import pytest
from test_control_models import design_two_story

from iso_core.control import CommanderStep

K = np.array([[1.0, 0.0, 2.0], [0.0, -1.0, 0.5]])


def test_active_mode_applies_minus_k_xhat() -> None:
    cmd = CommanderStep(K, [1.0, 1.0])
    x = np.array([0.1, 0.2, -0.05])
    ua, uc, sat = cmd.command(x)
    np.testing.assert_allclose(uc, -K @ x)
    np.testing.assert_array_equal(ua, uc)
    assert not sat.any()
    # dither in active mode is added before saturation
    ua, uc, _ = cmd.command(x, np.array([0.01, -0.02]))
    np.testing.assert_allclose(ua, -K @ x + [0.01, -0.02])


def test_saturation_clips_per_actuator_and_counts_events() -> None:
    cmd = CommanderStep(K, [0.5, 0.1])
    xs = [np.array([-1.0, 0.0, 0.0]),   # u = [1, 0]     -> actuator 0 clipped to 0.5
          np.array([-1.0, 0.3, 0.0]),   # u = [1, 0.3]   -> both clipped
          np.array([0.0, 0.0, 0.0]),    # u = 0          -> none
          np.array([0.0, -0.2, 0.0])]   # u = [0, -0.2]  -> actuator 1 clipped to -0.1
    expected_applied = [[0.5, 0.0], [0.5, 0.1], [0.0, 0.0], [0.0, -0.1]]
    expected_mask = [[True, False], [True, True], [False, False], [False, True]]
    for x, ua_ref, mask_ref in zip(xs, expected_applied, expected_mask, strict=True):
        ua, uc, sat = cmd.command(x)
        np.testing.assert_allclose(ua, ua_ref)
        np.testing.assert_allclose(uc, -K @ x)
        assert sat.tolist() == mask_ref
    assert cmd.saturated_samples.tolist() == [2, 2]
    assert cmd.saturation_events.tolist() == [1, 2]  # actuator 1 entered saturation twice
    cmd.reset_counters()
    assert cmd.saturated_samples.tolist() == [0, 0] and cmd.saturation_events.tolist() == [0, 0]


def test_zeroed_mode_always_applies_zero() -> None:
    cmd = CommanderStep(K, 0.1, mode="zeroed")
    x = np.array([-5.0, 1.0, 2.0])
    ua, uc, sat = cmd.command(x, np.array([0.05, 0.05]))
    assert ua.tolist() == [0.0, 0.0] and not sat.any()
    np.testing.assert_allclose(uc, -K @ x)
    assert cmd.saturated_samples.tolist() == [0, 0]


def test_open_loop_mode_applies_injection_not_uo() -> None:
    cmd = CommanderStep(K, [0.2, 0.2], mode="open_loop")
    x = np.array([0.3, -0.1, 0.02])
    u_i = np.array([0.05, -0.3])
    ua, uo, sat = cmd.command(x, u_i)
    # u_o = -K xhat is reported but not applied; u_i is applied (saturated to the stroke limit)
    np.testing.assert_allclose(uo, -K @ x)
    np.testing.assert_allclose(ua, [0.05, -0.2])
    assert sat.tolist() == [False, True]
    assert not np.allclose(ua, uo)
    with pytest.raises(ValueError, match="injected test signal"):
        cmd.command(x)


def test_mode_switch_and_nonfinite_command() -> None:
    cmd = CommanderStep(K, 1.0)
    cmd.mode = "zeroed"
    assert cmd.mode == "zeroed"
    with pytest.raises(ValueError, match="mode must be one of"):
        cmd.mode = "passive"
    cmd.mode = "active"
    x = np.array([0.1, 0.1, 0.0])
    ua, _, sat = cmd.command(x, np.array([np.nan, 0.0]))
    # NaN on actuator 0 -> 0 applied (safe state), actuator 1 unaffected
    assert ua.tolist() == [0.0, pytest.approx(0.1)]
    assert cmd.nonfinite_samples.tolist() == [1, 0] and sat.tolist() == [True, False]
    ua, _, _ = cmd.command(np.array([np.nan, 0.0, 0.0]))
    assert ua.tolist() == [0.0, 0.0] and cmd.nonfinite_samples.tolist() == [2, 1]


def test_bad_limits_and_from_controller() -> None:
    with pytest.raises(ValueError, match="limits_stroke_m"):
        CommanderStep(K, [0.1])
    with pytest.raises(ValueError, match="limits_stroke_m"):
        CommanderStep(K, [0.1, -0.1])
    c = design_two_story()
    cmd = CommanderStep.from_controller(c, mode="open_loop")
    np.testing.assert_array_equal(cmd.K, c.Kd)
    np.testing.assert_array_equal(cmd.limits, c.limits_stroke_m)
