"""Tests of iso_core.excitation.scaling: PGA scaling and resampling (SPEC section 4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from iso_core.excitation import (
    LOOP_DT,
    ExcitationError,
    blwn,
    pad_or_trim,
    pga_scale_factor,
    resample,
    scale_to_pga,
)
from iso_core.units import G


def test_scale_to_pga_is_exact_and_linear() -> None:
    rng = np.random.default_rng(0)
    a = rng.standard_normal(500)
    out = scale_to_pga(a, 0.15)
    assert np.max(np.abs(out)) == pytest.approx(0.15 * G, rel=1e-14)
    ratio = out / a
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)
    assert a is not out


def test_pair_factor_scales_stronger_component_and_keeps_ratio() -> None:
    ay = np.array([0.0, 2.0, -3.0, 1.0])
    ax = np.array([0.5, -1.5, 1.0])
    k = pga_scale_factor([ay, ax], 0.2)
    assert k == pytest.approx(0.2 * G / 3.0)
    assert np.max(np.abs(k * ay)) == pytest.approx(0.2 * G)
    assert np.max(np.abs(k * ax)) / np.max(np.abs(k * ay)) == pytest.approx(1.5 / 3.0)
    # the stronger component may be either one
    assert pga_scale_factor([ax * 10, ay], 0.2) == pytest.approx(0.2 * G / 15.0)
    # a single 1-D array is one component
    assert pga_scale_factor(ay, 0.1) == pytest.approx(0.1 * G / 3.0)


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: scale_to_pga(np.zeros(5), 0.1), "identically zero"),
        (lambda: scale_to_pga(np.array([1.0, np.nan]), 0.1), "NaN"),
        (lambda: scale_to_pga(np.ones(5), 0.0), "pga_g must be > 0"),
        (lambda: scale_to_pga(np.ones(5), -0.1), "pga_g must be > 0"),
        (lambda: scale_to_pga("abc", 0.1), "1-D array"),
        (lambda: pga_scale_factor([np.zeros(3), np.zeros(4)], 0.1), "identically zero"),
        (lambda: pga_scale_factor([], 0.1), "empty"),
        (lambda: resample(np.ones(10), 0.0, 0.001), "dt_in must be > 0"),
        (lambda: resample(np.ones(10), 0.01, -1.0), "dt_out must be > 0"),
        (lambda: resample(np.ones(10), 0.01, 0.01 / np.sqrt(2.0), max_denominator=50), "rational"),
        (lambda: pad_or_trim(np.ones(3), 0), "positive integer"),
    ],
)
def test_bad_input_raises(call, fragment: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ExcitationError, match=fragment):
        call()


@pytest.mark.parametrize(("dt_in", "dt_out"), [(0.01, LOOP_DT), (0.02, LOOP_DT), (0.0024, LOOP_DT), (LOOP_DT, 0.005)])
def test_resample_preserves_low_frequency_sine(dt_in: float, dt_out: float) -> None:
    duration, f0, amp = 20.0, 1.3, 2.5
    n_in = round(duration / dt_in)
    x = amp * np.sin(2 * np.pi * f0 * np.arange(n_in) * dt_in)
    y = resample(x, dt_in, dt_out)
    n_out = round(n_in * dt_in / dt_out)
    assert y.shape == (n_out,)
    t = np.arange(n_out) * dt_out
    inner = (t > 1.0) & (t < duration - 1.0)
    np.testing.assert_allclose(y[inner], amp * np.sin(2 * np.pi * f0 * t[inner]), atol=2e-3 * amp)
    # frequency: FFT peak at f0
    spectrum = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    f = np.fft.rfftfreq(y.size, d=dt_out)
    assert f[np.argmax(spectrum)] == pytest.approx(f0, abs=1.0 / duration)


def test_upsampling_adds_no_content_above_the_record_nyquist() -> None:
    dt_in = 0.01  # Nyquist 50 Hz
    x = blwn(200.0, dt_in, band_hz=(0.0, 45.0), seed=1)
    y = resample(x, dt_in, LOOP_DT)
    f, p = signal.welch(y, fs=1.0 / LOOP_DT, nperseg=4096)
    level = np.mean(p[(f > 1.0) & (f < 40.0)])
    assert np.max(p[f > 60.0]) < 1e-5 * level
    # a zero-order hold (np.repeat) would put images above 50 Hz: the check is meaningful
    f_h, p_h = signal.welch(np.repeat(x, 20), fs=1.0 / LOOP_DT, nperseg=4096)
    assert np.max(p_h[f_h > 60.0]) > 1e-3 * level


def test_resample_same_dt_is_a_copy() -> None:
    x = np.arange(5.0)
    y = resample(x, 0.01, 0.01)
    np.testing.assert_array_equal(x, y)
    assert y is not x


def test_pad_or_trim() -> None:
    np.testing.assert_array_equal(pad_or_trim([1.0, 2.0, 3.0], 2), [1.0, 2.0])
    np.testing.assert_array_equal(pad_or_trim([1.0, 2.0], 4), [1.0, 2.0, 0.0, 0.0])
