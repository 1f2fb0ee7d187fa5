"""Shaping filters (Eq. 6.2, 6.3, 6.15)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from iso_core.control import ButterworthFilter, KanaiTajimi, OutputFilter


def test_kanai_tajimi_state_space_matches_eq_6_15() -> None:
    kt = KanaiTajimi(w_g=25.0, zeta_g=0.3)
    A, B, C = kt.matrices()
    f = np.geomspace(0.01, 200.0, 50)
    s = 2j * np.pi * f
    H = np.array([(C @ np.linalg.solve(si * np.eye(2) - A, B))[0, 0] for si in s])
    w, z = 25.0, 0.3
    expected = (2 * z * w * s + w**2) / (s**2 + 2 * z * w * s + w**2)
    np.testing.assert_allclose(H, expected, rtol=1e-12)
    np.testing.assert_allclose(kt.frequency_response(f), expected, rtol=1e-12)
    # unit gain at DC, and |F| = sqrt(1 + 4 zeta^2) / (2 zeta) at w = w_g
    assert abs(kt.frequency_response(0.0)) == pytest.approx(1.0)
    assert abs(kt.frequency_response(w / (2 * np.pi))) == pytest.approx(np.sqrt(1 + 4 * z**2) / (2 * z))


def test_kanai_tajimi_from_hz_and_channels() -> None:
    kt = KanaiTajimi.from_hz(6.0, 0.6)
    assert kt.w_g == pytest.approx(2 * np.pi * 6.0)
    assert kt.f_g_hz == pytest.approx(6.0)
    A, B, C = kt.matrices(2)
    assert A.shape == (4, 4) and B.shape == (4, 2) and C.shape == (2, 4)
    G = control.ss(A, B, C, 0)
    H = G(2j * np.pi * 3.0)
    assert abs(H[0, 1]) == 0.0 and abs(H[1, 0]) == 0.0
    assert H[0, 0] == pytest.approx(kt.frequency_response(3.0))


@pytest.mark.parametrize(("w_g", "zeta_g"), [(0.0, 0.3), (-1.0, 0.3), (10.0, 0.0), (float("nan"), 0.3)])
def test_kanai_tajimi_rejects_bad_parameters(w_g: float, zeta_g: float) -> None:
    with pytest.raises(ValueError, match="Kanai-Tajimi"):
        KanaiTajimi(w_g=w_g, zeta_g=zeta_g)


def test_butterworth_minus_3_db_at_cutoff_and_rolloff() -> None:
    bw = ButterworthFilter(cutoff_hz=30.0, order=3)
    A, B, C, D = bw.matrices()
    assert A.shape == (3, 3)
    assert abs(bw.frequency_response(0.0)[0]) == pytest.approx(1.0, abs=1e-12)
    assert 20 * np.log10(abs(bw.frequency_response(30.0)[0])) == pytest.approx(-3.0103, abs=1e-3)
    # 3rd order: -60 dB per decade well above the cut-off
    h1, h2 = np.abs(bw.frequency_response([300.0, 3000.0]))
    assert 20 * np.log10(h1 / h2) == pytest.approx(60.0, abs=0.1)
    # maximally flat: |H|^2 = 1 / (1 + (f/fc)^6)
    f = np.geomspace(1.0, 300.0, 20)
    np.testing.assert_allclose(np.abs(bw.frequency_response(f)) ** 2, 1 / (1 + (f / 30.0) ** 6), rtol=1e-9)


def test_butterworth_multi_channel_and_errors() -> None:
    A, B, C, D = ButterworthFilter(10.0).matrices(2)
    assert A.shape == (6, 6) and B.shape == (6, 2) and C.shape == (2, 6) and D.shape == (2, 2)
    with pytest.raises(ValueError, match="cut-off"):
        ButterworthFilter(0.0)
    with pytest.raises(ValueError, match="order"):
        ButterworthFilter(10.0, order=0)


def test_output_filter_coerce_and_names() -> None:
    of = OutputFilter.coerce((["disp_base_y"], 30.0))
    assert of.channels == ("disp_base_y",) and of.cutoff_hz == 30.0 and of.order == 3
    assert of.filtered_names == ("disp_base_y_lp",)
    assert OutputFilter.coerce(of) is of
    with pytest.raises(ValueError, match="sequence of channel names"):
        OutputFilter(channels="disp_base_y")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="output_filter"):
        OutputFilter.coerce(30.0)  # type: ignore[arg-type]


def test_coerce_from_config_mappings() -> None:
    assert KanaiTajimi.coerce({"f_g_hz": 6.0, "zeta_g": 0.6}) == KanaiTajimi.from_hz(6.0, 0.6)
    assert KanaiTajimi.coerce({"w_g": 10.0, "zeta_g": 0.3}) == KanaiTajimi(10.0, 0.3)
    with pytest.raises(ValueError, match="input filter must be"):
        KanaiTajimi.coerce({"w_g": 10.0})
    of = OutputFilter.coerce({"channels": ["disp_base_y"], "cutoff_hz": 20.0})
    assert of == OutputFilter(("disp_base_y",), 20.0)
