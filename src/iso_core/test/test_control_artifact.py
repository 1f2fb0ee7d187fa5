"""Controller artifact I/O (ARCHITECTURE section 5)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_control_models import design_two_story

from iso_core.control import (
    ArtifactError,
    H2LQGController,
    KalmanStep,
    content_hash,
    controller_from_dict,
    controller_to_dict,
    load_artifact,
    save_artifact,
    validate_against_channels,
)
from iso_core.control.artifact import _canonical


@pytest.fixture(scope="module")
def controller() -> H2LQGController:
    return design_two_story(feedforward=True, output_filter=True, report=True)


def rehash(data: dict[str, Any]) -> dict[str, Any]:
    body = {k: v for k, v in data.items() if k != "sha256"}
    try:
        digest = hashlib.sha256(_canonical(body)).hexdigest()
    except ValueError:  # NaN: the loader must reject it whatever the hash
        digest = "0" * 64
    return {**body, "sha256": digest}


def test_round_trip_is_exact(controller: H2LQGController, tmp_path: Path) -> None:
    path = tmp_path / "F3.json"
    digest = save_artifact(path, controller)
    assert digest == content_hash(controller) and len(digest) == 64
    loaded = load_artifact(path)
    for name in ("Ad", "Bd", "Ed", "Cd", "Dd", "Lk", "Jk", "Kd", "K", "L", "limits_stroke_m"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(controller, name))
    for name in ("A", "B", "E", "C", "D", "F", "Cz", "Dz"):
        np.testing.assert_array_equal(getattr(loaded.plant, name), getattr(controller.plant, name))
    np.testing.assert_array_equal(loaded.weights.Q_z, controller.weights.Q_z)
    assert loaded.measurements == controller.measurements and loaded.ground == ("ag_y",)
    assert loaded.commands == ("u_y",) and loaded.plant.regulated == controller.plant.regulated
    assert loaded.dt == controller.dt and loaded.model_id == "test/shear" and loaded.name == "T1"
    assert loaded.input_filter == controller.input_filter and loaded.output_filter == controller.output_filter
    assert loaded.report == controller.report
    assert content_hash(loaded) == digest
    # the estimator built from the file behaves bit for bit like the one built from the design
    a, b = KalmanStep.from_controller(controller), KalmanStep.from_controller(loaded)
    y, u = np.full(5, 0.01), np.zeros(1)
    for _ in range(20):
        np.testing.assert_array_equal(a.update(y, u), b.update(y, u))


def test_refuses_to_overwrite(controller: H2LQGController, tmp_path: Path) -> None:
    path = tmp_path / "c.json"
    save_artifact(path, controller)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        save_artifact(path, controller)
    save_artifact(path, controller, overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]  # no temporary files left


def test_mismatched_matrix_size_names_matrix_and_shapes(controller: H2LQGController) -> None:
    data = controller_to_dict(controller)
    data["discrete"]["Lk"] = [row[:-1] for row in data["discrete"]["Lk"]]
    n = controller.n_states
    with pytest.raises(ArtifactError, match=rf"discrete\.Lk has shape \({n}, 4\) but the channels require "
                                            rf"\({n}, 5\) \({n} states x 5 measurements\)"):
        controller_from_dict(rehash(data))
    data = controller_to_dict(controller)
    data["channels"]["commands"] = ["u_y", "u_x1"]
    with pytest.raises(ArtifactError, match=r"continuous\.B has shape .* require .*2 commands"):
        controller_from_dict(rehash(data))


@pytest.mark.parametrize(("edit", "match"), [
    (lambda d: d.update(extra=1), r"unknown key\(s\) \['extra'\]"),
    (lambda d: d["design"].update(colour="red"), r"design has unknown key"),
    (lambda d: d.pop("dt"), r"missing key\(s\) \['dt'\]"),
    (lambda d: d.update(dt=0.0), "dt must be a finite number > 0"),
    (lambda d: d.update(dt=-5e-4), "dt must be a finite number > 0"),
    (lambda d: d["discrete"]["Kd"][0].__setitem__(0, float("nan")), "NaN or infinite"),
    (lambda d: d["design"].update(R_u=[[-1.0]]), "R_u must be positive definite"),
    (lambda d: d.update(version=99), "version 99 is not supported"),
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d["discrete"].update(Ad=[[1.0, 2.0], [3.0]]), r"discrete\.Ad is not a rectangular"),
    (lambda d: d["limits"].update(stroke_m=[0.1, 0.1]), "stroke_m must hold 1 values"),
])
def test_invalid_content_raises(controller: H2LQGController, edit: Any, match: str) -> None:
    data = json.loads(json.dumps(controller_to_dict(controller)))
    edit(data)
    with pytest.raises(ArtifactError, match=match):
        controller_from_dict(rehash(data))


def test_hash_mismatch_and_bad_files(controller: H2LQGController, tmp_path: Path) -> None:
    path = tmp_path / "c.json"
    save_artifact(path, controller)
    data = json.loads(path.read_text())
    data["dt"] = 1e-3
    path.write_text(json.dumps(data))
    with pytest.raises(ArtifactError, match="hash mismatch"):
        load_artifact(path)
    path.write_text("{not json")
    with pytest.raises(ArtifactError, match="not valid JSON"):
        load_artifact(path)
    with pytest.raises(ArtifactError, match="cannot read"):
        load_artifact(tmp_path / "missing.json")


def test_nonfinite_matrix_without_hash_check(controller: H2LQGController) -> None:
    data = controller_to_dict(controller)
    data["discrete"]["Kd"][0][0] = float("inf")
    with pytest.raises(ArtifactError, match=r"discrete\.Kd contains NaN or infinite"):
        controller_from_dict(data, check_hash=False)


def test_validate_against_channels(controller: H2LQGController) -> None:
    plant_channels = ["acc_2F_y", "acc_1F_y", "acc_base_y", "disp_base_y", "acc_x1", "ag_y"]
    meas_idx, cmd_idx = validate_against_channels(controller, plant_channels, ["u_x1", "u_x2", "u_y"])
    assert [plant_channels[i] for i in meas_idx] == list(controller.measurements)
    assert cmd_idx == [2]
    with pytest.raises(ArtifactError, match=r"measurement channel\(s\) \['ag_y'\] not produced"):
        validate_against_channels(controller, plant_channels[:-1], ["u_y"])
    with pytest.raises(ArtifactError, match=r"command channel\(s\) \['u_y'\] not accepted"):
        validate_against_channels(controller, plant_channels, ["u_x1"])
