"""Kanai-Tajimi least-squares fit (iso_core.analysis.kanai_tajimi_fit) on motions with known parameters."""

from __future__ import annotations

import numpy as np
import pytest

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.kanai_tajimi_fit import fit_kanai_tajimi
from iso_core.excitation.synthetic import kanai_tajimi_motion

DT = 0.005


@pytest.mark.parametrize("w_g,zeta_g,s0", [(10.0, 0.3, 0.1), (25.0, 0.6, 0.02)])
def test_fit_recovers_the_parameters_of_stationary_motions(w_g: float, zeta_g: float, s0: float) -> None:
    records = [kanai_tajimi_motion(300.0, DT, w_g=w_g, zeta_g=zeta_g, S0=s0, envelope=None, seed=s)
               for s in range(3)]
    fit = fit_kanai_tajimi(records, DT, band_hz=(0.1, 20.0))
    assert fit.w_g == pytest.approx(w_g, rel=0.05)
    assert fit.zeta_g == pytest.approx(zeta_g, rel=0.10)
    s0_fit = fit.S0  # the log fit is a few percent low (mean of the log of a chi^2 estimate)
    assert s0_fit == pytest.approx(s0, rel=0.10)
    assert fit.n_records == 3 and fit.rms_log_error < 0.5
    assert fit.f_g_hz == pytest.approx(fit.w_g / (2 * np.pi))
    assert fit.psd.shape == fit.psd_fit.shape == fit.f_hz.shape


def test_records_as_columns_and_per_record_dt() -> None:
    a = kanai_tajimi_motion(200.0, DT, envelope=None, seed=11)
    b = kanai_tajimi_motion(200.0, 2 * DT, envelope=None, seed=12)
    both = fit_kanai_tajimi([a, b], [DT, 2 * DT])
    assert both.w_g == pytest.approx(10.0, rel=0.08) and both.zeta_g == pytest.approx(0.3, rel=0.15)
    cols = fit_kanai_tajimi(np.column_stack([a, a]), DT)
    single = fit_kanai_tajimi(a, DT)
    assert cols.w_g == pytest.approx(single.w_g) and cols.n_records == 2


@pytest.mark.parametrize("records,dt,needle", [
    ([], 0.01, "no records"),
    ([np.zeros(10)], 0.01, "at least 64 samples"),
    ([np.r_[np.zeros(99), np.nan]], 0.01, "NaN"),
    ([np.ones(100)], -1.0, "positive"),
    ([np.ones(100), np.ones(100)], [0.01], "2 records"),
])
def test_bad_input(records: list[np.ndarray], dt: object, needle: str) -> None:
    with pytest.raises(AnalysisError, match=needle):
        fit_kanai_tajimi(records, dt)  # type: ignore[arg-type]
    with pytest.raises(AnalysisError, match="band"):
        fit_kanai_tajimi(np.ones(1000), 0.01, band_hz=(3.0, 1.0))
