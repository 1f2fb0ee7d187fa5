"""Tests of iso_core.excitation.blwn: BLWN, modified BLWN, ramp window (SPEC section 4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from iso_core.excitation import ExcitationError, blwn, modified_blwn, ramp_window

DT = 0.001
FS = 1.0 / DT


def _welch(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return signal.welch(x, fs=FS, nperseg=2048)


def _band_mean(f: np.ndarray, p: np.ndarray, lo: float, hi: float) -> float:
    sel = (f >= lo) & (f <= hi)
    return float(np.mean(p[sel]))


def test_blwn_length_and_exact_rms() -> None:
    x = blwn(10.0, DT, rms=0.3, seed=1)
    assert x.shape == (10000,)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(0.3, rel=1e-12)
    assert abs(np.mean(x)) < 1e-12  # the DC bin is removed


def test_blwn_is_reproducible_per_seed_and_differs_between_seeds() -> None:
    a = blwn(5.0, DT, seed=7)
    b = blwn(5.0, DT, seed=7)
    c = blwn(5.0, DT, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # independent realisations: small correlation
    assert abs(np.corrcoef(a, c)[0, 1]) < 0.1


def test_blwn_spectrum_flat_in_band_and_empty_outside() -> None:
    rms = 2.0
    x = blwn(120.0, DT, band_hz=(0.0, 50.0), rms=rms, seed=3)
    f, p = _welch(x)
    level = _band_mean(f, p, 1.0, 49.0)
    # one-sided PSD of BLWN of width B: rms^2 / B
    assert level == pytest.approx(rms**2 / 50.0, rel=0.05)
    for lo in np.arange(1.0, 49.0, 6.0):
        assert _band_mean(f, p, lo, lo + 6.0) == pytest.approx(level, rel=0.12)
    outside = p[f >= 60.0]
    assert outside.max() < 1e-3 * level
    power_out = np.trapezoid(p[f >= 55.0], f[f >= 55.0])
    assert power_out < 1e-4 * rms**2


def test_blwn_lower_band_edge_removes_low_frequencies() -> None:
    x = blwn(120.0, DT, band_hz=(10.0, 30.0), seed=4)
    f, p = _welch(x)
    level = _band_mean(f, p, 12.0, 28.0)
    assert _band_mean(f, p, 0.5, 7.0) < 1e-3 * level
    assert _band_mean(f, p, 33.0, 100.0) < 1e-3 * level


def test_modified_blwn_rolls_off_above_cutoff_like_butterworth() -> None:
    x = modified_blwn(120.0, DT, cutoff_hz=5.0, order=2, rms=0.01, seed=5)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(0.01, rel=1e-12)
    f, p = _welch(x)
    low = _band_mean(f, p, 0.5, 2.0)
    # second-order Butterworth |H|^2 = 1 / (1 + (f / fc)^4)
    for f0 in (10.0, 20.0, 40.0):
        measured = _band_mean(f, p, f0 - 1.0, f0 + 1.0) / low
        expected = (1.0 / (1.0 + (f0 / 5.0) ** 4)) / (1.0 / (1.0 + (1.25 / 5.0) ** 4))
        assert measured == pytest.approx(expected, rel=0.35)
    assert _band_mean(f, p, 15.0, 25.0) < 0.01 * low
    # same seed: same underlying BLWN, so the filter is the only difference
    base = blwn(120.0, DT, seed=5)
    sos = signal.butter(2, 5.0, output="sos", fs=FS)
    ref = signal.sosfilt(sos, base)
    np.testing.assert_allclose(x, ref * 0.01 / np.sqrt(np.mean(ref**2)), rtol=1e-10, atol=1e-15)


def test_higher_order_rolls_off_faster() -> None:
    x2 = modified_blwn(60.0, DT, order=2, seed=6)
    x4 = modified_blwn(60.0, DT, order=4, seed=6)
    f, p2 = _welch(x2)
    _, p4 = _welch(x4)
    r2 = _band_mean(f, p2, 18.0, 22.0) / _band_mean(f, p2, 0.5, 2.0)
    r4 = _band_mean(f, p4, 18.0, 22.0) / _band_mean(f, p4, 0.5, 2.0)
    assert r4 < 0.05 * r2


def test_ramp_window_shape() -> None:
    w = ramp_window(1000, 0.01, 1.0)
    assert w[0] == 0.0 and w[-1] == 0.0
    np.testing.assert_array_equal(w[100:900], 1.0)
    assert np.all(np.diff(w[:100]) > 0.0)
    np.testing.assert_allclose(w, w[::-1])
    np.testing.assert_array_equal(ramp_window(10, 0.01, 0.0), np.ones(10))


def test_taper_makes_drive_start_and_end_at_zero() -> None:
    x = modified_blwn(20.0, DT, rms=0.02, seed=9, taper_s=2.0)
    assert x[0] == 0.0 and x[-1] == 0.0
    assert np.sqrt(np.mean(x**2)) == pytest.approx(0.02, rel=1e-12)
    assert np.max(np.abs(x[:20])) < 0.01 * np.max(np.abs(x))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"duration_s": 1.0, "dt": 0.0}, "dt must be > 0"),
        ({"duration_s": 1.0, "dt": -0.001}, "dt must be > 0"),
        ({"duration_s": float("nan"), "dt": 0.001}, "duration_s must be finite"),
        ({"duration_s": 0.0, "dt": 0.001}, "duration_s must be > 0"),
        ({"duration_s": 1.0, "dt": 0.001, "rms": 0.0}, "rms must be > 0"),
        ({"duration_s": 1.0, "dt": 0.001, "band_hz": (0.0, 600.0)}, "Nyquist"),
        ({"duration_s": 1.0, "dt": 0.001, "band_hz": (30.0, 10.0)}, "f_lo < f_hi"),
        ({"duration_s": 1.0, "dt": 0.001, "band_hz": 50.0}, "band_hz must be a pair"),
        ({"duration_s": 1.0, "dt": 0.001, "seed": -1}, "seed"),
        ({"duration_s": 1.0, "dt": 0.001, "seed": 1.5}, "seed"),
        ({"duration_s": 1.0, "dt": 0.001, "seed": True}, "seed"),
        ({"duration_s": "1", "dt": 0.001}, "duration_s must be a real number"),
    ],
)
def test_blwn_bad_input_raises_excitation_error(kwargs: dict, fragment: str) -> None:
    kwargs = {"seed": 0, **kwargs}
    duration, dt = kwargs.pop("duration_s"), kwargs.pop("dt")
    with pytest.raises(ExcitationError, match=fragment) as info:
        blwn(duration, dt, **kwargs)
    assert "\n" not in str(info.value)


def test_modified_blwn_bad_filter_raises() -> None:
    with pytest.raises(ExcitationError, match="cutoff_hz"):
        modified_blwn(1.0, 0.001, cutoff_hz=600.0, seed=0)
    with pytest.raises(ExcitationError, match="order"):
        modified_blwn(1.0, 0.001, order=0, seed=0)
    with pytest.raises(ExcitationError, match="does not fit"):
        blwn(1.0, 0.001, seed=0, taper_s=0.6)
