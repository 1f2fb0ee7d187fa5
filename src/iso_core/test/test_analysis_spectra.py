"""Experimental transfer functions (iso_core.analysis.spectra, Eq. 5.1) on filters with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.spectra import power_spectra, transfer_matrix
from iso_core.analysis.tf import transfer_function

DT = 0.002  # 500 Hz


def resonant_filter(f_n: float, zeta: float, gain: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Discrete (bilinear) 2nd-order resonance  gain w^2 / (s^2 + 2 zeta w s + w^2)."""
    w = 2 * np.pi * f_n
    b, a = scipy.signal.bilinear([gain * w**2], [1.0, 2 * zeta * w, w**2], fs=1 / DT)
    return b, a


def exact(b: np.ndarray, a: np.ndarray, f: np.ndarray) -> np.ndarray:
    return scipy.signal.freqz(b, a, worN=f, fs=1 / DT)[1]


def db(x: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.abs(x))


def assert_close_where_coherent(G: np.ndarray, H: np.ndarray, coh: np.ndarray, f: np.ndarray,
                                must_cover: tuple[float, float], relevant: np.ndarray | None = None) -> int:
    """|G| within 1 dB and phase within 5 degrees of H wherever coherence > 0.9 (which must include the
    band ``must_cover``, resonance and all); returns the number of bins checked."""
    ok = (coh > 0.9) & (f > 0)
    assert np.all(ok[(f >= must_cover[0]) & (f <= must_cover[1])])
    if relevant is not None:  # MIMO: the element must carry a visible part of the output
        ok &= relevant
        assert np.count_nonzero(ok) >= 20
    assert np.max(np.abs(db(G[ok]) - db(H[ok]))) < 1.0
    assert np.max(np.abs(np.angle(G[ok] / H[ok], deg=True))) < 5.0
    return int(np.count_nonzero(ok))


def test_siso_known_filter_within_1_db_and_5_degrees() -> None:
    rng = np.random.default_rng(1)
    u = rng.normal(size=100_000)  # 200 s
    b, a = resonant_filter(12.0, 0.05)
    y = scipy.signal.lfilter(b, a, u) + 0.05 * rng.normal(size=u.size)
    tm = transfer_matrix(u, y, DT, segment_s=8.0, inputs=["u"], outputs=["y"])
    assert tm.G.shape == (tm.f_hz.size, 1, 1)
    checked = assert_close_where_coherent(tm.G[:, 0, 0], exact(b, a, tm.f_hz), tm.coherence[:, 0], tm.f_hz,
                                          (0.5, 30.0))
    assert checked > 200
    # the SISO element equals the existing H1 estimator (tf.py)
    fr = transfer_function(u, y, DT, segment_s=8.0)
    assert np.allclose(fr.H, tm.response("y").H) and np.allclose(fr.coherence, tm.response("y").coherence)


def test_mimo_separates_two_independent_inputs() -> None:
    rng = np.random.default_rng(2)
    n = 150_000
    u = rng.normal(size=(n, 2))
    filters = [[resonant_filter(6.0, 0.05), resonant_filter(15.0, 0.03, 0.5)],
               [resonant_filter(20.0, 0.04, 2.0), resonant_filter(3.0, 0.1)]]
    y = np.column_stack([sum(scipy.signal.lfilter(*filters[i][j], u[:, j]) for j in range(2)) for i in range(2)])
    y += 0.02 * rng.normal(size=y.shape)
    tm = transfer_matrix(u, y, DT, segment_s=8.0, inputs=["u1", "u2"], outputs=["y1", "y2"])
    assert tm.G.shape == (tm.f_hz.size, 2, 2)
    for i in range(2):
        H = [exact(*filters[i][j], tm.f_hz) for j in range(2)]
        for j in range(2):
            # coherence > 0.9 and the element within 6 dB of the output's larger one (a weaker element
            # carries little of the output, so the multiple coherence overstates its accuracy)
            relevant = np.abs(H[j]) >= 0.5 * np.maximum(np.abs(H[0]), np.abs(H[1]))
            assert_close_where_coherent(tm.G[:, i, j], H[j], tm.coherence[:, i], tm.f_hz, (0.5, 10.0), relevant)
    # the SISO estimate that ignores the second input explains only part of the output
    siso = transfer_matrix(u[:, 0], y[:, 0], DT, segment_s=8.0)
    band = (tm.f_hz > 0.5) & (tm.f_hz < 30)
    assert np.median(siso.coherence[band, 0]) < np.median(tm.coherence[band, 0]) - 0.2
    G, coh = tm.select(["y2", "y1"], "u2")
    assert np.allclose(G[:, 0], tm.G[:, 1, 1]) and coh.shape == (tm.f_hz.size, 2)


def test_dependent_inputs_give_nan_not_garbage() -> None:
    rng = np.random.default_rng(3)
    u = rng.normal(size=20_000)
    tm = transfer_matrix(np.column_stack([u, 2 * u]), u, DT, segment_s=4.0)
    assert np.all(np.isnan(tm.G)) and np.all(tm.coherence == 0) and np.all(tm.S_uu_cond > 1e10)


def test_power_spectra_of_white_noise() -> None:
    rng = np.random.default_rng(4)
    sigma = 0.3
    ps = power_spectra(sigma * rng.normal(size=(200_000, 2)), DT, segment_s=4.0, names=["a", "b"])
    inner = (ps.f_hz > 1) & (ps.f_hz < 240)
    # one-sided PSD of white noise = 2 sigma^2 dt
    assert np.allclose(np.mean(ps.P[inner], axis=0), 2 * sigma**2 * DT, rtol=0.02)
    assert ps.names == ("a", "b")


@pytest.mark.parametrize("u,y,needle", [
    (np.ones(1000), np.zeros(1000), "constant"),
    (np.zeros(10), np.zeros(10), "constant"),
    (np.arange(10.0), np.arange(10.0), "too few samples"),
    (np.arange(100.0), np.arange(99.0), "samples"),
    (np.r_[np.arange(99.0), np.nan], np.arange(100.0), "NaN"),
    (np.zeros((2, 2, 2)), np.zeros(2), "1-D"),
])
def test_bad_input_is_one_clear_error(u: np.ndarray, y: np.ndarray, needle: str) -> None:
    with pytest.raises(AnalysisError, match=needle) as info:
        transfer_matrix(u, y, DT)
    assert "\n" not in str(info.value)


def test_unknown_channel_names() -> None:
    rng = np.random.default_rng(5)
    tm = transfer_matrix(rng.normal(size=1000), rng.normal(size=1000), DT, segment_s=0.5, inputs=["g"],
                         outputs=["acc"])
    with pytest.raises(AnalysisError, match="no output 'nope'; outputs: acc"):
        tm.response("nope")
    with pytest.raises(AnalysisError, match="no input 'x'"):
        tm.response("acc", "x")
