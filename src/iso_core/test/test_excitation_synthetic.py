"""Tests of iso_core.excitation.synthetic: Kanai-Tajimi motion and PSD (SPEC section 4, Eq. 6.15)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from iso_core.excitation import (
    Envelope,
    ExcitationError,
    kanai_tajimi_filter,
    kanai_tajimi_motion,
    kanai_tajimi_psd,
)
from iso_core.units import G


def test_psd_closed_form_values() -> None:
    w_g, zeta_g, S0 = 10.0, 0.3, 0.5
    # |F(0)| = 1
    assert kanai_tajimi_psd(0.0, w_g, zeta_g, S0) == pytest.approx(S0)
    # at w = w_g: |F|^2 = (1 + 4 zeta^2) / (4 zeta^2)
    at_wg = kanai_tajimi_psd(w_g / (2 * np.pi), w_g, zeta_g, S0)
    assert at_wg == pytest.approx(S0 * (1 + 4 * zeta_g**2) / (4 * zeta_g**2))
    # high-frequency asymptote 4 zeta^2 w_g^2 / w^2
    f = 500.0
    assert kanai_tajimi_psd(f, w_g, zeta_g, S0) == pytest.approx(
        S0 * 4 * zeta_g**2 * w_g**2 / (2 * np.pi * f) ** 2, rel=1e-3
    )


def test_psd_matches_filter_frequency_response() -> None:
    num, den = kanai_tajimi_filter(12.0, 0.25)
    f = np.linspace(0.0, 20.0, 101)
    _, h = signal.freqs(num, den, worN=2 * np.pi * f)
    np.testing.assert_allclose(kanai_tajimi_psd(f, 12.0, 0.25), np.abs(h) ** 2, rtol=1e-10)


@pytest.mark.parametrize(("w_g", "zeta_g"), [(10.0, 0.3), (20.0, 0.1)])
def test_stationary_motion_psd_follows_kanai_tajimi_and_peaks_near_w_g(w_g: float, zeta_g: float) -> None:
    dt, S0 = 0.01, 0.1
    a = kanai_tajimi_motion(1200.0, dt, w_g=w_g, zeta_g=zeta_g, envelope=None, S0=S0, seed=11)
    f, p = signal.welch(a, fs=1.0 / dt, nperseg=1024)
    model = kanai_tajimi_psd(f, w_g, zeta_g, S0)
    # absolute level and shape, in 0.5 Hz chunks from 0.3 to 10 Hz
    for lo in np.arange(0.3, 10.0, 0.5):
        sel = (f >= lo) & (f < lo + 0.5)
        assert np.mean(p[sel]) == pytest.approx(np.mean(model[sel]), rel=0.2), lo
    # the estimated spectrum peaks where the model does, near w_g / 2 pi
    smooth = np.convolve(p, np.ones(5) / 5, mode="same")
    band = (f > 0.2) & (f < 10.0)
    f_peak_est = f[band][np.argmax(smooth[band])]
    f_peak_model = f[band][np.argmax(model[band])]
    assert f_peak_est == pytest.approx(f_peak_model, rel=0.25)
    assert f_peak_model == pytest.approx(w_g / (2 * np.pi), rel=0.25)


def test_motion_is_seeded_enveloped_and_scaled_to_pga() -> None:
    dt = 0.005
    a = kanai_tajimi_motion(30.0, dt, pga_g=0.15, seed=2)
    b = kanai_tajimi_motion(30.0, dt, pga_g=0.15, seed=2)
    c = kanai_tajimi_motion(30.0, dt, pga_g=0.15, seed=3)
    assert a.shape == (6000,)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.max(np.abs(a)) == pytest.approx(0.15 * G, rel=1e-12)
    t = np.arange(a.size) * dt
    # default envelope: build-up to 2 s, strong phase to 12 s, decay after
    rms_strong = np.sqrt(np.mean(a[(t > 3) & (t < 11)] ** 2))
    assert np.max(np.abs(a[t < 0.3])) < 0.05 * rms_strong * 3
    assert np.sqrt(np.mean(a[t > 26] ** 2)) < 0.1 * rms_strong
    assert 2.0 <= t[np.argmax(np.abs(a))] <= 14.0


def test_envelope_values_and_tuple_form() -> None:
    env = Envelope(2.0, 3.0, 0.5)
    np.testing.assert_allclose(env([0.0, 1.0, 2.0, 4.0, 5.0, 7.0]), [0.0, 0.25, 1.0, 1.0, 1.0, np.exp(-1.0)])
    a = kanai_tajimi_motion(10.0, 0.01, envelope=(2.0, 3.0, 0.5), seed=1)
    b = kanai_tajimi_motion(10.0, 0.01, envelope=env, seed=1)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ExcitationError, match="decay_per_s"):
        Envelope(1.0, 1.0, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"w_g": 0.0}, "w_g must be > 0"),
        ({"zeta_g": -0.1}, "zeta_g must be > 0"),
        ({"pga_g": 0.0}, "pga_g must be > 0"),
        ({"pga_g": float("nan")}, "pga_g must be finite"),
        ({"envelope": "strong"}, "envelope must be"),
        ({"S0": -1.0}, "S0 must be > 0"),
        ({"w_g": 500.0}, "too coarse"),
    ],
)
def test_bad_input_raises(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ExcitationError, match=fragment):
        kanai_tajimi_motion(5.0, 0.01, seed=0, **kwargs)


def test_psd_rejects_negative_frequency() -> None:
    with pytest.raises(ExcitationError, match="f_hz"):
        kanai_tajimi_psd([-1.0, 1.0])


def test_substitute_processing_band_removes_low_and_high_frequencies() -> None:
    """The baseline-correction / anti-alias band of substitutes (0.3-20 Hz) leaves no content outside."""
    import numpy as np
    from scipy.signal import welch

    from iso_core.excitation.synthetic import kanai_tajimi_motion

    dt = 0.005
    raw = kanai_tajimi_motion(200.0, dt, envelope=None, seed=3)
    band = kanai_tajimi_motion(200.0, dt, envelope=None, seed=3, highpass_hz=0.3, lowpass_hz=20.0)
    f, p_raw = welch(raw, fs=1 / dt, nperseg=8192)
    _, p_band = welch(band, fs=1 / dt, nperseg=8192)
    low, mid, high = (f > 0) & (f < 0.08), (f > 2) & (f < 8), f > 40
    assert np.mean(p_band[low]) < 1e-3 * np.mean(p_raw[low])
    assert np.mean(p_band[high]) < 1e-3 * np.mean(p_raw[high])
    assert np.mean(p_band[mid]) == pytest.approx(np.mean(p_raw[mid]), rel=0.05)
