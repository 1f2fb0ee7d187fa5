"""Evaluation figures of SPEC 8 (iso_core.analysis.metrics) against closed-form answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.metrics import band_rms, first_mode_peak, kanai_tajimi_weight, peak, ratio, rms


def test_peak_and_rms_of_a_sine() -> None:
    t = np.arange(0, 10, 0.001)
    x = 3.0 * np.sin(2 * np.pi * 2.0 * t)
    assert peak(x) == pytest.approx(3.0, rel=1e-6)
    assert rms(x) == pytest.approx(3.0 / math.sqrt(2), rel=1e-3)
    both = np.column_stack([x, -2 * x])
    assert np.allclose(peak(both), [3.0, 6.0], rtol=1e-6)
    assert np.allclose(rms(both), [3 / 2**0.5, 6 / 2**0.5], rtol=1e-3)


def test_ratios() -> None:
    assert ratio(1.0, 4.0) == 0.25
    assert ratio(None, 1.0) is None and ratio(1.0, None) is None
    assert math.isnan(ratio(1.0, 0.0)) and math.isnan(ratio(float("nan"), 1.0))  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    x = rng.normal(size=1000)
    assert ratio(peak(x * 0.1), peak(x)) == pytest.approx(0.1)  # type: ignore[arg-type]
    assert ratio(rms(x * 0.1), rms(x)) == pytest.approx(0.1)  # type: ignore[arg-type]


def test_band_rms_is_the_area_under_the_magnitude() -> None:
    f = np.arange(0.0, 50.0, 0.125)
    assert band_rms(f, 2.0 * np.ones_like(f), band_hz=(1.0, 11.0)) == pytest.approx(20.0)
    G = np.exp(1j * f) * f  # phase does not matter; |G| = f integrates to (b^2 - a^2) / 2
    assert band_rms(f, G, band_hz=(0.0, 30.0)) == pytest.approx(450.0, rel=1e-9)
    cols = band_rms(f, np.column_stack([np.ones_like(f), 3 * np.ones_like(f)]), band_hz=(1.0, 11.0))
    assert np.allclose(cols, [10.0, 30.0])


def test_kanai_tajimi_weighting() -> None:
    w_g, zeta_g = 10.0, 0.3
    assert kanai_tajimi_weight([0.0])[0] == pytest.approx(1.0)
    # |F(j w_g)|^2 = (1 + 4 zeta^2) / (4 zeta^2)
    assert kanai_tajimi_weight([w_g / (2 * np.pi)])[0] ** 2 == pytest.approx((1 + 4 * zeta_g**2) / (4 * zeta_g**2))
    f = np.linspace(0.0, 40.0, 20001)

    def weight(x: float) -> float:
        return float(kanai_tajimi_weight([x])[0])

    exact, _ = scipy.integrate.quad(weight, 0.5, 30.0, limit=200)
    assert band_rms(f, np.ones_like(f), band_hz=(0.5, 30.0), weighting="kanai_tajimi") == pytest.approx(exact, rel=1e-4)
    # the weighting favours low frequencies: a response at 20 Hz counts far less than at 1.6 Hz
    low = np.where(np.abs(f - 1.6) < 0.5, 1.0, 0.0)
    high = np.where(np.abs(f - 20.0) < 0.5, 1.0, 0.0)
    kw = {"band_hz": (0.5, 30.0), "weighting": "kanai_tajimi"}
    assert band_rms(f, high, **kw) < 0.1 * band_rms(f, low, **kw)  # type: ignore[arg-type, operator]


def test_first_mode_peak_interpolates() -> None:
    f = np.array([0.0, 1.0, 2.0, 3.0])
    G = np.array([1.0, 3.0, 5.0, 1.0])
    assert first_mode_peak(f, G, 1.5) == pytest.approx(4.0)
    assert np.allclose(first_mode_peak(f, np.column_stack([G, 2 * G]), 2.0), [5.0, 10.0])


@pytest.mark.parametrize("call,needle", [
    (lambda: peak([]), "empty"),
    (lambda: rms([1.0, np.nan]), "NaN"),
    (lambda: band_rms([0, 1, 2], [1, 1, 1], band_hz=(2.0, 1.0)), "band"),
    (lambda: band_rms([0, 1, 2], [1, 1, 1], band_hz=(5.0, 6.0)), "fewer than two"),
    (lambda: band_rms([0, 1, 2], [1, 1, 1], band_hz=(0.0, 2.0), weighting="a"), "weighting"),
    (lambda: band_rms([0, 2, 1], [1, 1, 1]), "increasing"),
    (lambda: first_mode_peak([0, 1, 2], [1, 1, 1], 5.0), "outside"),
])
def test_bad_input(call: object, needle: str) -> None:
    with pytest.raises(AnalysisError, match=needle):
        call()  # type: ignore[operator]
