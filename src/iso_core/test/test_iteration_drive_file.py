"""Drive files (SPEC 5 step 4): format, keys, checks, and the engine's drive-file mode."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from iso_core.excitation.drive_file import (
    DRIVE_FORMAT,
    DriveFile,
    DriveFileError,
    DriveKey,
    DriveMismatchError,
    NotConvergedDriveWarning,
    check_drive,
    drive_key_for_spec,
    find_drive,
    load_drive,
    missing_drive_message,
    model_sha256,
    params_sha256,
    save_drive,
)
from iso_core.excitation.iteration import FrfEstimate, IterationSettings, regularised_inverse
from iso_core.model.specimens import specimen
from iso_core.model.table import TableParams, frequency_response
from iso_core.sim.engine import ExperimentSpec, prepare, run_experiment, simulate

DT = 0.0005
SPEC = ExperimentSpec(building="two_story", config="zeroed", excitation="elcentro", pga_g=0.1, duration_s=3.0)


@pytest.fixture(scope="module")
def target() -> np.ndarray:
    return np.array(prepare(dataclasses.replace(SPEC, table_mode="bypass")).table.signal)


@pytest.fixture(scope="module")
def drive(target: np.ndarray) -> np.ndarray:
    f = np.linspace(0.0, 0.5 / DT, 2001)
    table = TableParams.default()
    # a 3 s cut is no real experiment: a loose tolerance accepts its large low-frequency error floor
    inv = regularised_inverse(FrfEstimate.from_response(f, frequency_response(table, f), DT), target,
                              strokes=table.strokes, settings=IterationSettings(tol=0.2))
    return inv.initial_drive(target)


def _file(target: np.ndarray, drive: np.ndarray, status: str = "converged", **changes: object) -> DriveFile:
    key = dataclasses.replace(drive_key_for_spec(SPEC), **changes) if changes else drive_key_for_spec(SPEC)
    return DriveFile(key=key, drive=drive, target=target, status=status, errors=(0.04, 0.02), iteration=1,
                     specimen_sha256=model_sha256(specimen("two_story")),
                     table_sha256=params_sha256(TableParams.default()))


def test_round_trip_and_refuse_overwrite(tmp_path: Path, target, drive) -> None:
    df = _file(target, drive)
    path = save_drive(tmp_path / "d.npz", df)
    back = load_drive(path)
    np.testing.assert_array_equal(back.drive, df.drive)
    np.testing.assert_array_equal(back.target, df.target)
    assert back.key == df.key and back.status == "converged" and back.errors == (0.04, 0.02) and back.error == 0.02
    with np.load(path, allow_pickle=False) as z:
        assert json.loads(str(z["meta"]))["format"] == DRIVE_FORMAT
    with pytest.raises(FileExistsError):
        save_drive(path, df)
    save_drive(path, df, overwrite=True)


def test_unreadable_files_raise_one_line(tmp_path: Path, target, drive) -> None:
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(DriveFileError, match="is not a drive file"):
        load_drive(tmp_path / "junk.npz")
    with pytest.raises(DriveFileError, match="does not exist"):
        load_drive(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", drive=drive, target=target, meta=np.array(json.dumps({"format": "x"})))
    with pytest.raises(DriveFileError, match="format"):
        load_drive(tmp_path / "other.npz")
    with pytest.raises(DriveFileError, match="status"):
        _file(target, drive, status="done")


def test_key_names_the_run() -> None:
    key = drive_key_for_spec(SPEC)
    assert key == DriveKey(building="two_story", config="zeroed", record="elcentro", pga_g=0.1, dt=DT,
                           direction="y", duration_s=3.0)
    assert key.filename() == "two_story__zeroed__elcentro-y__pga0.1g__dt500us__3s.npz"
    cmd = key.iterate_command()
    assert cmd.startswith("isolab iterate --building two_story --config zeroed --record elcentro --pga 0.1")
    assert "--duration 3" in cmd
    syn = drive_key_for_spec(dataclasses.replace(SPEC, excitation="kobe", seed=3))
    assert syn.seed == 3 and "seed3" in syn.filename()
    active = drive_key_for_spec(SPEC, controller_names=["F1"])
    assert active.controller == "F1" and "zeroed-F1" in active.filename()
    six = drive_key_for_spec(ExperimentSpec(building="six_story", config="passive", direction="xy", pga_g=0.15))
    assert six.filename() == "six_story__passive__elcentro-xy__pga0.15g__dt500us.npz"
    assert "--direction" not in six.iterate_command()


@pytest.mark.parametrize("change,message", [
    (dict(building="six_story"), "six_story specimen"), (dict(config="passive"), "passive configuration"),
    (dict(dt=0.001), "dt = 1 ms"), (dict(pga_g=0.2), "PGA 0.2 g"), (dict(duration_s=None), "whole record"),
    (dict(record="kobe"), "record kobe"), (dict(controller="F1"), r"zeroed \(F1\) configuration"),
])
def test_check_refuses_a_drive_for_another_run(target, drive, change: dict, message: str) -> None:
    df = _file(target, drive, **change)
    with pytest.raises(DriveMismatchError, match=message) as exc:
        check_drive(df, drive_key_for_spec(SPEC), path="x.npz")
    assert "isolab iterate --building two_story --config zeroed" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_check_refuses_a_changed_model_or_target(target, drive) -> None:
    df = _file(target, drive)
    key = drive_key_for_spec(SPEC)
    check_drive(df, key, n=target.shape[0], target=target, specimen_sha256=df.specimen_sha256)
    with pytest.raises(DriveMismatchError, match="model parameters"):
        check_drive(df, key, specimen_sha256=model_sha256(specimen("two_story"), "linear"))
    with pytest.raises(DriveMismatchError, match="table parameters"):
        check_drive(df, key, table_sha256=params_sha256(TableParams(cross_coupling=0.0)))
    with pytest.raises(DriveMismatchError, match="target acceleration"):
        check_drive(df, key, target=target * 1.01)


def test_engine_plays_the_drive_file_and_records_it(tmp_path: Path, target, drive) -> None:
    path = save_drive(tmp_path / "lib" / drive_key_for_spec(SPEC).filename(), _file(target, drive))
    assert find_drive(drive_key_for_spec(SPEC), tmp_path / "lib") == path
    spec = dataclasses.replace(SPEC, drive_file=str(path))
    result = run_experiment(spec, tmp_path / "run")
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert result.outcome == "completed"
    assert info["drive_file"]["path"] == str(path.resolve()) and info["drive_file"]["status"] == "converged"
    assert info["drive_file"]["errors"] == [0.04, 0.02]
    assert "iterated drive" in info["excitation"]["table"] and "converged" in info["excitation"]["table"]
    _, arrays = simulate(spec)
    np.testing.assert_array_equal(arrays["drive"], drive[1:])


def test_engine_refuses_a_mismatched_drive_before_writing(tmp_path: Path, target, drive) -> None:
    path = save_drive(tmp_path / "d.npz", _file(target, drive))
    for change, message in ((dict(config="passive"), "zeroed configuration, not passive"),
                            (dict(dt=0.001), "dt = 0.5 ms, not 1 ms"),
                            (dict(building="six_story", direction="xy"), "two_story specimen, not six_story"),
                            (dict(pga_g=0.15), "PGA 0.1 g, not 0.15 g")):
        with pytest.raises(DriveMismatchError, match=message):
            run_experiment(dataclasses.replace(SPEC, drive_file=str(path), **change), tmp_path / "bad")
        assert not (tmp_path / "bad").exists()
    with pytest.raises(ValueError, match="table mode 'drive'"):
        prepare(dataclasses.replace(SPEC, drive_file=str(path), table_mode="bypass"))
    with pytest.raises(ValueError, match="record excitation"):
        prepare(dataclasses.replace(SPEC, drive_file=str(path), excitation="blwn"))


def test_a_non_converged_drive_is_kept_but_warned_about_whenever_used(tmp_path: Path, target, drive) -> None:
    path = save_drive(tmp_path / "d.npz", _file(target, drive, status="not_converged"))
    with pytest.warns(NotConvergedDriveWarning, match="did not converge"):
        prep = prepare(dataclasses.replace(SPEC, drive_file=str(path)))
    assert "NOT CONVERGED" in prep.excitation_info["table"]
    assert prep.excitation_info["drive_file"]["status"] == "not_converged"
    with warnings.catch_warnings():
        warnings.simplefilter("error", NotConvergedDriveWarning)
        prepare(dataclasses.replace(SPEC, drive_file=str(save_drive(tmp_path / "ok.npz", _file(target, drive)))))


def test_missing_drive_message_tells_the_iterate_command(tmp_path: Path) -> None:
    key = drive_key_for_spec(SPEC)
    assert find_drive(key, tmp_path) is None
    msg = missing_drive_message(key, tmp_path)
    assert "isolab iterate --building two_story --config zeroed --record elcentro --pga 0.1" in msg
    assert "--table drive" in msg and "--table bypass" in msg and "\n" not in msg
