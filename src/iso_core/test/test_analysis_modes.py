"""Peak picking, half-power damping and mode shapes (iso_core.analysis.peaks / modes) on a known 2-DOF system."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.modes import Mode, mac, modal_analysis, mode_shape
from iso_core.analysis.peaks import half_power_damping, pick_peaks
from iso_core.analysis.spectra import transfer_matrix

ZETA = 0.03


Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def two_dof(f1_hz: float = 2.0, zeta: float = ZETA) -> Matrices:
    """Shear building with two equal floors (M = I m, K = k [[2, -1], [-1, 1]]) and modal damping.

    Returns M, C, K, natural frequencies [Hz] and mass-normalised mode shapes (columns).
    """
    m = 100.0
    k = m * (2 * np.pi * f1_hz) ** 2 / ((3 - np.sqrt(5)) / 2)
    M = m * np.eye(2)
    K = k * np.array([[2.0, -1.0], [-1.0, 1.0]])
    w2, Phi = scipy.linalg.eigh(K, M)
    w = np.sqrt(w2)
    # C = M Phi diag(2 zeta w) Phi' M  (modal damping)
    C = M @ Phi @ np.diag(2 * zeta * w) @ Phi.T @ M
    return M, C, K, w / (2 * np.pi), Phi


def absolute_acceleration_frf(f_hz: np.ndarray, M: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Ground acceleration -> absolute floor accelerations: A = 1 - w^2 (K - w^2 M + j w C)^-1 (-M 1)."""
    ones = np.ones(2)
    out = np.empty((f_hz.size, 2), complex)
    for i, f in enumerate(f_hz):
        w = 2 * np.pi * f
        x = np.linalg.solve(K - w**2 * M + 1j * w * C, -M @ ones)
        out[i] = ones - w**2 * x
    return out


def normalised(phi: np.ndarray) -> np.ndarray:
    return phi / phi[np.argmax(np.abs(phi))]


def test_peak_picking_of_analytic_2dof_frf() -> None:
    M, C, K, f_n, Phi = two_dof()
    f = np.arange(0.0, 20.0, 0.01)
    G = absolute_acceleration_frf(f, M, C, K)
    modes = modal_analysis(f, G, outputs=["1F", "2F"], n_modes=2, band_hz=(0.5, 15.0))
    assert len(modes) == 2
    for mode, fn, phi in zip(modes, f_n, Phi.T, strict=True):
        assert mode.f_hz == pytest.approx(fn, rel=0.02)
        assert mode.damping == pytest.approx(ZETA, rel=0.1)
        assert mac(mode.shape, phi) > 0.999
        assert np.allclose(mode.shape, normalised(phi), atol=0.03)
        assert mode.outputs == ("1F", "2F") and np.max(mode.shape) == 1.0


def test_peak_picking_of_simulated_2dof_response() -> None:
    """White-noise ground acceleration through the exact ZOH discretisation, TF by Eq. 5.1, then peaks."""
    M, C, K, f_n, Phi = two_dof(f1_hz=2.0, zeta=0.05)
    dt = 0.01
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
    B = np.concatenate([np.zeros(2), -np.ones(2)])[:, None]
    # absolute acceleration = x'' + a_g = -M^-1 (K x + C x')
    Cy = np.hstack([-Minv @ K, -Minv @ C])
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, Cy, np.zeros((2, 1))), dt, method="zoh")
    rng = np.random.default_rng(7)
    ag = rng.normal(size=60_000)  # 600 s
    _, y, _ = scipy.signal.dlsim((Ad, Bd, Cd, Dd, dt), ag)
    y = y + 0.01 * np.std(y, axis=0) * rng.normal(size=y.shape)
    tm = transfer_matrix(ag, y, dt, segment_s=40.0, inputs=["ag"], outputs=["1F", "2F"])
    modes = modal_analysis(tm.f_hz, tm.G[:, :, 0], outputs=tm.outputs, n_modes=2, band_hz=(0.5, 15.0),
                           coherence=tm.coherence, coherence_min=0.5)
    assert [m.f_hz for m in modes] == pytest.approx(list(f_n), rel=0.02)
    assert [m.damping for m in modes] == pytest.approx([0.05, 0.05], rel=0.25)
    for mode, phi in zip(modes, Phi.T, strict=True):
        assert mac(mode.shape, phi) > 0.99


def test_half_power_damping_of_sdof_is_interpolated() -> None:
    fn, zeta = 5.0, 0.02
    f = np.arange(0.0, 10.0, 0.05)  # coarse: the half-power band is 0.2 Hz = 4 bins
    r = f / fn
    mag = 1 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)
    i = int(np.argmax(mag))
    assert half_power_damping(f, mag, i) == pytest.approx(zeta, rel=0.05)
    peaks = pick_peaks(f, mag, n=1, band_hz=(1.0, 9.0), smooth_bins=1)
    assert peaks[0].f_hz == pytest.approx(fn, rel=0.01) and peaks[0].damping == pytest.approx(zeta, rel=0.05)
    assert np.isnan(half_power_damping(f[: i + 2], mag[: i + 2], i))  # no upper crossing in the data


def test_pick_peaks_ignores_band_edges_and_stays_within_a_bin() -> None:
    f = np.arange(0.0, 50.0, 0.125)
    rising = 1.0 + f  # no resonance at all: still rising at the band edge
    assert pick_peaks(f, rising, n=3, band_hz=(0.5, 40.0), prominence_db=1.0) == []
    plateau = np.where((f > 10) & (f < 12), 10.0, 1.0)
    plateau[np.argmin(np.abs(f - 11))] += 1e-9  # a numerically flat top
    (peak,) = pick_peaks(f, plateau, n=3, band_hz=(0.5, 40.0), smooth_bins=1)
    assert 10.0 < peak.f_hz < 12.0


def test_mode_shape_and_mac() -> None:
    f = np.array([1.0, 2.0, 3.0])
    G = np.array([[1, 1], [2j, -4j], [1, 1]], complex)
    assert np.allclose(mode_shape(f, G, 2.0), [-0.5, 1.0])
    assert mac([1, 2], [2, 4]) == pytest.approx(1.0) and mac([1, 0], [0, 1]) == pytest.approx(0.0)


@pytest.mark.parametrize("kwargs,needle", [
    ({"n_modes": 0}, "n_modes"),
    ({"n_modes": 1, "band_hz": (5.0, 1.0)}, "band"),
    ({"n_modes": 1, "outputs": ["a", "b", "c"]}, "3 output names"),
])
def test_modal_analysis_bad_input(kwargs: dict[str, object], needle: str) -> None:
    f = np.linspace(0, 10, 50)
    with pytest.raises(AnalysisError, match=needle):
        modal_analysis(f, np.ones((50, 2)), **kwargs)  # type: ignore[arg-type]
    with pytest.raises(AnalysisError, match="do not match"):
        modal_analysis(f, np.ones((49, 2)), n_modes=1)
    with pytest.raises(AnalysisError, match="2 entries for 1 outputs"):
        Mode(f_hz=1.0, damping=0.1, shape=np.ones(2), outputs=("a",))
