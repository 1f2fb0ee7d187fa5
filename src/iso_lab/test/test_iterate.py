"""``isolab iterate``: the whole transfer function iteration loop, its files, bad input, non-convergence."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from iso_core.excitation.drive_file import NotConvergedDriveWarning, drive_key_for_spec, find_drive, load_drive
from iso_core.sim.engine import ExperimentSpec, prepare
from iso_lab.cli import main

QUICK = ["--duration", "6", "--frf-duration", "16", "--frf-segment", "4"]
SPEC = ExperimentSpec(building="two_story", config="zeroed", excitation="elcentro", pga_g=0.1, duration_s=6.0)


def _iterate(tmp: Path, *extra: str) -> list[str]:
    return ["iterate", "--building", "two_story", "--config", "zeroed", "--record", "elcentro", "--pga", "0.1",
            *QUICK, "--drives", str(tmp / "drives"), "--out", str(tmp / "it"), "--json", *extra]


def test_help_has_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["iterate", "--help"])
    assert exc.value.code == 0
    assert "example: isolab iterate" in capsys.readouterr().out


def _run_json(argv: list[str]) -> tuple[int, dict]:
    """Exit code and the --json figures of an ``isolab`` call."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(argv)
    return rc, json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def converged(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("iterate")
    rc, figures = _run_json(_iterate(tmp))
    assert rc == 0
    return tmp, figures


def test_iterate_writes_runs_drive_library_and_report(converged) -> None:
    tmp, fig = converged
    for key in ("iterations", "errors", "converged", "target_pga_g", "achieved_pga_g", "drive_file"):
        assert key in fig
    assert fig["converged"] and fig["iterations"] == len(fig["errors"]) <= 5 and fig["errors"][-1] <= 0.05
    assert isinstance(fig["achieved_pga_g"], float) and abs(fig["achieved_pga_g"] - 0.1) <= 0.003
    out = tmp / "it"
    for name in ("frf_run/run.json", "frf_run/bag", "iter_00/run.json", "iter_00/bag", "drive.npz", "frf.npz",
                 "report.md", "iteration.json", "convergence.csv", "convergence.png", "time_histories.png",
                 "spectra.png", "frf.png", "drives/iter_00.npz"):
        assert (out / name).exists(), name
    report = (out / "report.md").read_text()
    assert "Error per iteration" in report and f"{100 * fig['errors'][0]:.2f} %" in report
    # each iteration run is a recorded run that names the drive file it played
    run = json.loads((out / "iter_00" / "run.json").read_text())
    assert run["drive_file"]["path"].endswith("drives/iter_00.npz")
    # the library holds the drive under the run's key, where a later run finds it
    key = drive_key_for_spec(SPEC)
    path = find_drive(key, tmp / "drives")
    assert path is not None and fig["drive_file"] == str(path.resolve())
    drive = load_drive(path)
    assert drive.converged and list(drive.errors) == pytest.approx(fig["errors"], abs=1e-6)
    prep = prepare(dataclasses.replace(SPEC, drive_file=str(path)))
    assert "iterated drive" in prep.excitation_info["table"]
    np.testing.assert_array_equal(prep.table.signal, drive.drive)


def test_refuses_to_overwrite(converged, capsys: pytest.CaptureFixture[str]) -> None:
    tmp, _ = converged
    assert main(_iterate(tmp)) == 2
    assert "already exists" in capsys.readouterr().err


@pytest.mark.parametrize("args,needle", [
    (["--pga", "0.4"], "cannot be played within the table stroke"),
    (["--tol", "0.002"], "tolerance is tighter than the low-frequency roll-off allows"),
    (["--pga", "-1"], "--pga must be positive"),
    (["--record", "atlantis"], "atlantis"),
    (["--tol", "1.5"], "--tol"),
    (["--max-iter", "0"], "--max-iter"),
    (["--gamma", "2"], "--gamma"),
    (["--engine", "ros"], "run_ros"),
    (["--controller", "F1"], "--controller needs --config active"),
    (["--frf-duration", "5"], "--frf-duration"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path: Path, args: list[str], needle: str,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    argv = _iterate(tmp_path)
    for flag, value in zip(args[::2], args[1::2], strict=True):
        if flag in argv:
            argv[argv.index(flag) + 1] = value
        else:
            argv += [flag, value]
    if args[0] == "--engine":
        pytest.importorskip("iso_lab")
        try:
            from iso_lab.harness import run_ros  # type: ignore[attr-defined]  # noqa: F401
        except (ImportError, AttributeError):
            pass
        else:
            pytest.skip("the ROS harness exists")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "it").exists() and not (tmp_path / "drives").exists()


def test_active_without_a_designed_controller_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = _iterate(tmp_path)
    argv[argv.index("zeroed")] = "active"
    assert main([*argv, "--controller", "F1", "--controllers-dir", str(tmp_path / "none")]) == 2
    assert "isolab design" in capsys.readouterr().err


def test_non_converged_drive_is_kept_marked_and_warned(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = _iterate(tmp_path, "--tol", "0.012", "--max-iter", "1")
    assert main(argv) == 1
    captured = capsys.readouterr()
    fig = json.loads(captured.out)
    assert not fig["converged"] and fig["iterations"] == 1 and fig["errors"][0] > 0.012
    assert "NOT converged" in captured.err or "not converged" in captured.err
    path = Path(fig["drive_file"])
    assert not load_drive(path).converged
    assert "NOT CONVERGED" in (tmp_path / "it" / "report.md").read_text()
    with pytest.warns(NotConvergedDriveWarning):
        prepare(dataclasses.replace(SPEC, drive_file=str(path)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotConvergedDriveWarning)
        assert "NOT CONVERGED" in prepare(dataclasses.replace(SPEC, drive_file=str(path))).excitation_info["table"]


def test_frf_cache_reuses_the_measured_frf_for_another_record(converged, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    fixture_tmp, fixture_fig = converged
    cache = tmp_path / "frf_cache"

    def argv(record: str, out: str) -> list[str]:
        a = _iterate(tmp_path, "--frf-cache", str(cache))
        a[a.index("elcentro")] = record
        a[a.index("--out") + 1] = str(tmp_path / out)
        return a

    rc, first = _run_json(argv("kobe", "first"))
    assert rc == 0 and not first["frf_reused"] and (tmp_path / "first" / "frf_run" / "bag").exists()
    assert len(list(cache.glob("frf_*.npz"))) == 1
    rc, second = _run_json(argv("elcentro", "second"))
    assert rc == 0 and second["frf_reused"] and second["frf_run"] == str((tmp_path / "first" / "frf_run").resolve())
    assert not (tmp_path / "second" / "frf_run").exists()
    assert "reusing" in capsys.readouterr().err
    # the reused FRF is exactly what measuring it again gives, and so is the drive found with it
    with np.load(tmp_path / "second" / "frf.npz") as reused, np.load(fixture_tmp / "it" / "frf.npz") as measured:
        np.testing.assert_array_equal(reused["H"], measured["H"])
    np.testing.assert_array_equal(load_drive(Path(second["iteration_drive_file"])).drive,
                                  load_drive(Path(fixture_fig["drive_file"])).drive)
    # an unusable cache entry is reported and the FRF measured again
    next(cache.glob("frf_*.npz")).write_bytes(b"not an npz")
    rc, third = _run_json(argv("elcentro", "third"))
    assert rc == 0 and not third["frf_reused"] and (tmp_path / "third" / "frf_run" / "bag").exists()
    assert "cannot reuse cached FRF" in capsys.readouterr().err


def test_frf_spectra_round_trip_and_bad_spectra_are_named() -> None:
    from iso_core.excitation.iteration import FrfEstimate, IterationError, estimate_frf
    rng = np.random.default_rng(3)
    drive = rng.standard_normal((8000, 2)) * 1e-3
    frf = estimate_frf(drive, drive * 2.0, 0.0005, segment_s=1.0)
    back = FrfEstimate.from_spectra(frf.spectra())
    np.testing.assert_array_equal(back.H, frf.H)
    assert (back.dt, back.inputs, back.segment_s, back.n_averages) == (frf.dt, frf.inputs, frf.segment_s,
                                                                      frf.n_averages)
    spectra = frf.spectra()
    del spectra["S_aa"]
    with pytest.raises(IterationError, match="lack S_aa"):
        FrfEstimate.from_spectra(spectra)
    spectra = frf.spectra()
    spectra["S_ar"] = spectra["S_ar"][:-1]
    with pytest.raises(IterationError, match="inconsistent shapes"):
        FrfEstimate.from_spectra(spectra)
