"""Transfer function iteration math (SPEC 5): FRF estimate, regularised inverse, update, stopping."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from iso_core.excitation.blwn import modified_blwn
from iso_core.excitation.errors import ExcitationError
from iso_core.excitation.iteration import (
    FrfEstimate,
    IterationError,
    IterationSettings,
    NotConvergedWarning,
    StrokeLimitError,
    achieved_pga_g,
    axis_errors,
    estimate_frf,
    iterate,
    nrms_error,
    regularised_inverse,
    second_difference,
    start_at_rest,
)
from iso_core.excitation.records import load_ground_motion
from iso_core.model.table import TableParams, TableStepper, frequency_response
from iso_core.units import IN, G

DT = 0.0005
TABLE = TableParams.default()
STROKES = TABLE.strokes


def _play(drive: np.ndarray, *, nonlinear: bool = False) -> np.ndarray:
    """Bare table (no specimen): row k of the result is the acceleration after step k (row 0 at rest)."""
    table = TableStepper(TABLE, DT, nonlinear=nonlinear)
    out = np.zeros_like(drive)
    for k in range(1, drive.shape[0]):
        out[k] = table.step(drive[k])
    return out


def _model_frf() -> FrfEstimate:
    f = np.linspace(0.0, 0.5 / DT, 4001)
    return FrfEstimate.from_response(f, frequency_response(TABLE, f), DT)


@pytest.fixture(scope="module")
def elcentro_y() -> np.ndarray:
    m = load_ground_motion("elcentro", dt=DT, pga_g=0.1, duration_s=10.0, direction="y")
    return np.column_stack([m.ax, m.ay])


@pytest.fixture(scope="module")
def blwn_run() -> tuple[np.ndarray, np.ndarray]:
    n = int(round(24.0 / DT))
    drive = np.column_stack([modified_blwn(24.0, DT, rms=2e-3, seed=s) for s in (1, 2)])[:n]
    return drive, _play(drive)


def test_h1_estimate_recovers_the_linear_table_model(blwn_run) -> None:
    """H = S_ad S_dd^-1 from independent BLWN on both axes equals the analytic 2x2 response."""
    drive, accel = blwn_run
    frf = estimate_frf(drive, accel, DT, segment_s=4.0)
    assert frf.inputs == (0, 1) and frf.H.shape == (frf.f_hz.size, 2, 2)
    band = (frf.f_hz >= 0.75) & (frf.f_hz <= 45.0)
    # drive row k is held over (t_(k-1), t_k] and the output read at t_k: half a sample of lead
    zoh = np.exp(1j * np.pi * frf.f_hz[band] * DT)[:, None, None]
    H_true = frequency_response(TABLE, frf.f_hz[band]) * zoh
    for i in range(2):
        rel = np.abs(frf.H[band, i, i] - H_true[:, i, i]) / np.abs(H_true[:, i, i])
        assert np.max(rel) < 0.02, f"axis {i}: {np.max(rel):.3f}"
        assert np.min(frf.coherence[band, i]) > 0.99
    # the cross terms (3 % force coupling) are resolved too, to a few per cent of the diagonal
    cross = np.abs(frf.H[band, 0, 1] - H_true[:, 0, 1]) / np.abs(H_true[:, 1, 1])
    assert np.max(cross) < 0.04


def test_single_axis_drive_gives_a_one_column_estimate(blwn_run) -> None:
    drive, _ = blwn_run
    d = drive.copy()
    d[:, 0] = 0.0
    frf = estimate_frf(d, _play(d), DT, segment_s=4.0)
    assert frf.inputs == (1,) and frf.H.shape[2] == 1


def test_accumulate_adds_averages(blwn_run) -> None:
    drive, accel = blwn_run
    frf = estimate_frf(drive, accel, DT, segment_s=4.0)
    both = frf.accumulate(drive, accel)
    assert both.n_averages == 2 * frf.n_averages
    np.testing.assert_allclose(both.H, frf.H, rtol=1e-9, atol=1e-9)


def test_from_response_round_trip() -> None:
    f = np.linspace(0.0, 100.0, 201)
    H = frequency_response(TABLE, f)
    frf = FrfEstimate.from_response(f, H, DT)
    np.testing.assert_allclose(frf.H[1:], H[1:], rtol=1e-9)
    assert np.all(frf.coherence[1:] > 0.999)


def test_regularised_inverse_keeps_the_drive_within_stroke(elcentro_y) -> None:
    """The naive inverse (~1/w^2) needs metres of stroke; the roll-off keeps the drive inside +-2 in."""
    frf = _model_frf()
    naive = regularised_inverse(frf, elcentro_y, strokes=STROKES * 1e6,
                                settings=IterationSettings(rolloff_hz=(0.005, 0.005)))
    naive_peak = np.max(np.abs(naive.initial_drive(elcentro_y)[:, 1]))
    inv = regularised_inverse(frf, elcentro_y, strokes=STROKES)
    d0 = inv.initial_drive(elcentro_y)
    assert naive_peak > STROKES[1]
    assert np.max(np.abs(d0[:, 1])) <= 0.9 * STROKES[1]
    assert np.all(d0[:, 0] == 0.0), "unidirectional record: the x drive stays zero"
    assert inv.axes == (1,) and 0.05 <= inv.rolloff_hz[1] <= 1.0 and np.isnan(inv.rolloff_hz[0])
    assert inv.error_floor(elcentro_y) < 0.025
    # the initial drive reproduces the target on the (linear) table it was computed for
    assert nrms_error(elcentro_y, _play(d0)) < 0.03
    assert d0[0, 1] == 0.0 and abs(d0[1, 1]) < 1e-9


def test_too_strong_record_is_refused_with_the_largest_playable_pga() -> None:
    m = load_ground_motion("elcentro", dt=DT, pga_g=0.4, duration_s=10.0, direction="y")
    target = np.column_stack([m.ax, m.ay])
    with pytest.raises(StrokeLimitError, match=r"cannot be played within the table stroke.*at most 0\.\d\d g") as exc:
        regularised_inverse(_model_frf(), target, strokes=STROKES, description="elcentro at 0.4 g", pga_g=0.4)
    assert "\n" not in str(exc.value) and isinstance(exc.value, ValueError)
    with pytest.raises(StrokeLimitError, match="even with a 1 Hz"):
        regularised_inverse(_model_frf(), 8 * target, strokes=STROKES)


def test_start_at_rest_blend() -> None:
    t = np.arange(4000) * DT
    d = np.column_stack([0.01 + 0.02 * t, np.sin(3 * t)])
    out = start_at_rest(d, DT, 1.0)
    assert np.all(out[0] == 0.0)
    assert np.allclose((out[1] - out[0]) / DT, 0.0, atol=1e-5)
    np.testing.assert_array_equal(out[2000:], d[2000:])
    # the blend has no acceleration jump: it starts from zero and changes smoothly
    acc = second_difference(out, DT)
    assert np.max(np.abs(acc[1])) < 0.05
    assert np.max(np.abs(np.diff(acc[1:2100], axis=0))) < 0.05


def test_iteration_converges_on_the_nonlinear_bare_table(elcentro_y) -> None:
    """Measured FRF (linear estimate) + the nonlinear table: converged in a few runs."""
    n = int(round(24.0 / DT))
    drive = np.column_stack([np.zeros(n), modified_blwn(24.0, DT, rms=5e-3, seed=4)[:n]])
    frf = estimate_frf(drive, _play(drive, nonlinear=True), DT, segment_s=4.0)
    steps = []
    result = iterate(elcentro_y, frf, lambda d, i: _play(d, nonlinear=True), strokes=STROKES,
                     settings=IterationSettings(tol=0.01, max_iter=4), on_step=steps.append)
    assert result.converged and result.error <= 0.01 and result.iterations <= 3
    assert result.errors == [s.error for s in steps]
    assert np.max(np.abs(result.drive), axis=0)[1] <= STROKES[1]
    pga = achieved_pga_g(result.achieved)["y"]
    assert abs(pga - 0.1) / 0.1 < 0.03


def test_reestimation_from_the_runs(elcentro_y) -> None:
    """Optional re-estimation: each run's spectra are added to the FRF; the roll-off stays fixed."""
    n = int(round(12.0 / DT))
    drive = np.column_stack([np.zeros(n), modified_blwn(12.0, DT, rms=5e-3, seed=4)[:n]])
    frf = estimate_frf(drive, _play(drive, nonlinear=True), DT, segment_s=4.0)
    result = iterate(elcentro_y, frf, lambda d, i: _play(d, nonlinear=True), strokes=STROKES,
                     settings=IterationSettings(tol=0.012, max_iter=3, reestimate=True))
    assert result.errors[-1] < result.errors[0]
    assert result.inverse.axes == (1,)


def test_non_converging_iteration_keeps_the_best_drive_and_warns(elcentro_y) -> None:
    rng = np.random.default_rng(0)

    def noisy(d: np.ndarray, i: int) -> np.ndarray:
        # a table that adds 30 % of unrelated motion: the tolerance can never be met
        return _play(d) + 0.3 * np.std(elcentro_y[:, 1]) * rng.standard_normal(d.shape)

    with pytest.warns(NotConvergedWarning, match="not converged"):
        result = iterate(elcentro_y, _model_frf(), noisy, strokes=STROKES,
                         settings=IterationSettings(max_iter=3))
    assert not result.converged and result.iterations >= 2
    assert result.error == min(result.errors)
    assert "not converged" in result.message


def test_updates_never_leave_the_stroke(elcentro_y) -> None:
    """A table that does not move makes every update grow: the drive is capped at the stroke."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotConvergedWarning)
        played = []
        result = iterate(elcentro_y, _model_frf(), lambda d, i: (played.append(d), np.zeros_like(d))[1],
                         strokes=STROKES, settings=IterationSettings(max_iter=8))
    assert not result.converged
    assert all(np.all(np.max(np.abs(d), axis=0) <= STROKES) for d in played)


def test_errors_and_pga_helpers() -> None:
    t = np.column_stack([np.zeros(100), np.ones(100)])
    a = t.copy()
    a[:, 1] *= 0.9
    a[:, 0] = 0.05
    assert nrms_error(t, a) == pytest.approx(np.sqrt(0.01 + 0.0025))
    errs = axis_errors(t, a)
    assert errs["y"] == pytest.approx(0.1) and errs["x"] == pytest.approx(0.05)
    assert achieved_pga_g(t * G)["y"] == pytest.approx(1.0)
    with pytest.raises(IterationError, match="identically zero"):
        nrms_error(np.zeros((20, 2)), np.zeros((20, 2)))


@pytest.mark.parametrize("kwargs,message", [
    (dict(tol=0.0), "tol"), (dict(tol=1.5), "tol"), (dict(gamma=0.0), "gamma"), (dict(gamma=1.2), "gamma"),
    (dict(max_iter=0), "max_iter"), (dict(max_iter=2.5), "max_iter"), (dict(rolloff_hz=(0.1,)), "rolloff_hz"),
    (dict(stroke_margin=1.5), "stroke_margin"), (dict(rolloff_order=1), "rolloff_order"),
])
def test_bad_settings_raise(kwargs: dict, message: str) -> None:
    with pytest.raises(IterationError, match=message):
        IterationSettings(**kwargs)


def test_bad_signals_raise(elcentro_y) -> None:
    with pytest.raises(IterationError, match=r"shape \(n, 2\)"):
        estimate_frf(np.zeros(100), np.zeros(100), DT)
    bad = elcentro_y.copy()
    bad[5, 1] = np.nan
    with pytest.raises(IterationError, match="NaN"):
        regularised_inverse(_model_frf(), bad, strokes=STROKES)
    with pytest.raises(IterationError, match="identically zero"):
        estimate_frf(np.zeros((1000, 2)), np.zeros((1000, 2)), DT, segment_s=0.1)
    with pytest.raises(IterationError, match="dt"):
        estimate_frf(elcentro_y, elcentro_y, -1.0)
    with pytest.raises(IterationError, match="without drive on x"):
        one = estimate_frf(np.column_stack([np.zeros(4000), np.sin(np.arange(4000))]),
                           np.ones((4000, 2)), DT, segment_s=0.5)
        regularised_inverse(one, np.column_stack([elcentro_y[:, 1], elcentro_y[:, 1]]), strokes=STROKES)
    assert issubclass(IterationError, ExcitationError) and issubclass(IterationError, ValueError)
    assert pytest.approx(4 * IN) == STROKES[0]
