"""Experimental input loop gain L = G_(u_o u_i) and S = I - L (iso_core.analysis.loop_gain, Eq. 6.20, 6.21)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from iso_core.analysis._testing import write_run
from iso_core.analysis.errors import AnalysisError, RunDataError
from iso_core.analysis.evaluation import evaluate_run
from iso_core.analysis.loop_gain import compare_loop_gain, loop_gain, measured_loop_gain, to_db
from iso_core.analysis.run_data import load_run

DT = 0.002


def controller_filter(f_c: float, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """A stand-in for H_uy H_yu: -gain / (1 + s / w_c), one step delayed (the lock-step loop)."""
    w = 2 * np.pi * f_c
    b, a = scipy.signal.bilinear([-gain * w], [1.0, w], fs=1 / DT)
    return np.concatenate([[0.0], b]), np.concatenate([a, [0.0]])


def exact(filt: tuple[np.ndarray, np.ndarray], f: np.ndarray) -> np.ndarray:
    return scipy.signal.freqz(*filt, worN=f, fs=1 / DT)[1]


def siso_data(n: int = 60_000, seed: int = 0) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    u_i = rng.normal(scale=1e-3, size=n)
    filt = controller_filter(5.0, 10.0)
    u_o = scipy.signal.lfilter(*filt, u_i) + 1e-5 * rng.normal(size=n)
    return u_i, u_o, filt


def test_siso_loop_gain_and_sensitivity_of_a_known_loop() -> None:
    u_i, u_o, filt = siso_data()
    lg = loop_gain(u_i, u_o, DT, actuators=["y"], segment_s=4.0)
    L = exact(filt, lg.f_hz)
    ok = (lg.coherence[:, 0] > 0.9) & (lg.f_hz > 0)
    assert np.all(ok[(lg.f_hz > 0.5) & (lg.f_hz < 100)])
    assert np.max(np.abs(to_db(lg.L[ok, 0, 0]) - to_db(L[ok]))) < 1.0
    assert np.max(np.abs(np.angle(lg.L[ok, 0, 0] / L[ok], deg=True))) < 5.0
    # S = I - L (Eq. 6.21): large (return difference) where the loop gain is large
    assert np.allclose(lg.S[:, 0, 0], 1 - lg.L[:, 0, 0], equal_nan=True)
    assert np.allclose(lg.sigma_loop[ok, 0], np.abs(lg.L[ok, 0, 0]))
    low_L, low_S = lg.at(0.5)
    assert low_L[0] == pytest.approx(20.0, abs=0.5) and low_S[0] == pytest.approx(20 * np.log10(11), abs=0.5)
    summary = lg.summary(f_low_hz=0.5, f_cross_hz=200.0)
    assert summary["actuators"] == ["y"] and summary["sigma_loop_db_at_f_cross"][0] < 0.0


def test_two_actuator_singular_values() -> None:
    rng = np.random.default_rng(1)
    n = 100_000
    u_i = rng.normal(scale=1e-3, size=(n, 2))
    filters = [[controller_filter(5.0, 8.0), controller_filter(3.0, 2.0)],
               [controller_filter(4.0, 1.0), controller_filter(6.0, 6.0)]]
    u_o = np.column_stack([sum(scipy.signal.lfilter(*filters[i][j], u_i[:, j]) for j in range(2)) for i in range(2)])
    lg = loop_gain(u_i, u_o, DT, actuators=["x1", "x2"], segment_s=4.0)
    L = np.stack([np.stack([exact(filters[i][j], lg.f_hz) for j in range(2)], axis=-1) for i in range(2)], axis=1)
    band = (lg.f_hz > 0.5) & (lg.f_hz < 50)
    sigma = np.linalg.svd(L[band], compute_uv=False)
    assert np.max(np.abs(to_db(lg.sigma_loop[band]) - to_db(sigma))) < 1.0
    sigma_sens = np.linalg.svd(np.eye(2) - L[band], compute_uv=False)
    assert np.max(np.abs(to_db(lg.sigma_sens[band]) - to_db(sigma_sens))) < 1.0


def test_compare_with_numerical_loop_gain() -> None:
    u_i, u_o, filt = siso_data(seed=2)
    lg = loop_gain(u_i, u_o, DT, actuators=["y"], segment_s=4.0)
    f_num = np.linspace(0.0, 60.0, 3001)  # a design's grid, finer than the measurement's
    cmp = compare_loop_gain(lg, f_num, exact(filt, f_num), band_hz=(0.5, 30.0))
    assert cmp.max_error_loop_db < 0.5 and cmp.max_error_sens_db < 0.5 and cmp.max_phase_error_deg < 3.0
    assert cmp.f_hz.min() >= 0.5 and cmp.f_hz.max() <= 30.0
    wrong = compare_loop_gain(lg, f_num, 2 * exact(filt, f_num)[:, None, None], band_hz=(0.5, 30.0))
    assert wrong.rms_error_loop_db == pytest.approx(20 * np.log10(2), abs=0.3)
    with pytest.raises(AnalysisError, match=r"\(nf,\) or \(nf, 1, 1\)"):
        compare_loop_gain(lg, f_num, np.ones((3001, 2, 2)))
    with pytest.raises(AnalysisError, match="no measured frequency"):
        compare_loop_gain(lg, f_num, exact(filt, f_num), band_hz=(100.0, 200.0))


def test_open_loop_test_run(tmp_path: Path) -> None:
    """A run with u_i on /actuators/command and u_o on /controller/command_computed."""
    u_i, u_o, filt = siso_data(n=30_000, seed=3)
    n = u_i.size
    zeros = np.zeros(n)
    response = scipy.signal.lfilter(*scipy.signal.butter(2, 20.0, fs=1 / DT), u_i)
    run_dir = write_run(tmp_path / "openloop", dt=DT, ground_y=zeros,
                        truth={"true_disp_base_y": response, "true_acc_base_y": response, "true_acc_1F_y": response},
                        commands={"x1": zeros, "x2": zeros, "y": u_i}, computed={"x1": zeros, "x2": zeros, "y": u_o},
                        excitation={"excitation": "none", "kind": "none", "direction": "y"})
    run = load_run(run_dir)
    lg = measured_loop_gain(run)
    assert lg.actuators == ("y",) and not lg.partial
    ok = (lg.coherence[:, 0] > 0.9) & (lg.f_hz > 0.5) & (lg.f_hz < 100)
    assert np.max(np.abs(to_db(lg.L[ok, 0, 0]) - to_db(exact(filt, lg.f_hz[ok])))) < 1.0
    with pytest.raises(RunDataError, match="x1 not excited"):
        measured_loop_gain(run, actuators=["x1", "y"])
    # the evaluation finds the test input and reports L
    ev = evaluate_run(run)
    assert ev.loop_gain is not None and ev.to_dict()["loop_gain"]["actuators"] == ["y"]
    assert ev.tf is not None and ev.tf.inputs == ("/actuators/command:y",)
    assert not ev.frequency_domain  # no ground BLWN: no first-mode peaks or band RMS
    # a closed-loop run (applied = computed) has no independent test input
    closed = write_run(tmp_path / "closed", dt=DT, ground_y=zeros, truth={"true_disp_base_y": response},
                       commands={"y": u_o}, computed={"y": u_o},
                       excitation={"excitation": "none", "kind": "none", "direction": "y"})
    ev = evaluate_run(load_run(closed))
    assert ev.loop_gain is None and ev.tf is None and any("feedback" in note for note in ev.notes)


def test_loop_gain_bad_input(tmp_path: Path) -> None:
    with pytest.raises(AnalysisError, match="same shape"):
        loop_gain(np.ones((100, 2)), np.ones(100), DT)
    x = np.random.default_rng(4).normal(size=200)
    run_dir = write_run(tmp_path / "nocomputed", dt=DT, ground_y=x, truth={"true_disp_base_y": x}, commands={"y": x})
    with pytest.raises(RunDataError, match="no /controller/command_computed"):
        measured_loop_gain(load_run(run_dir))
