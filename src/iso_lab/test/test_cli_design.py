"""isolab design / controllers / run --controller."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from iso_lab.cli import main

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")
KEYS = {"rms_base_disp_ratio", "rms_floor_acc_ratio", "L_1hz_db", "L_30hz_db", "S_max_above_30hz_db", "passed",
        "status", "reasons"}


def test_design_one_controller_then_run_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ctrl"
    assert main(["design", "--building", "two_story", "--controller", "BA2", "--out", str(out), "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)
    ba2 = fig["controllers"]["BA2"]
    assert set(ba2) >= KEYS and set(ba2["rms_floor_acc_ratio"]) == {"true_acc_base_y", "true_acc_1F_y", "true_acc_2F_y"}
    assert (out / "two_story" / "BA2.json").is_file() and (out / "two_story" / "design_report.md").is_file()
    assert (out / "two_story" / "loop_gain.png").stat().st_size > 10_000
    # refuses to overwrite
    assert main(["design", "--controller", "BA2", "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    # listed as designed
    assert main(["controllers", "--building", "two_story", "--dir", str(out), "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["controllers"]}
    assert rows["BA2"]["status"] == ba2["status"] and rows["F1"]["status"] == "not designed"
    # closed-loop run by catalogue name
    run = tmp_path / "run"
    assert main(["run", "--config", "active", "--controller", "BA2", "--controllers-dir", str(out),
                 "--excitation", "elcentro", "--table", "drive", "--pga", "0.1", "--duration", "1", "--out", str(run),
                 "--json"]) == 0
    info = json.loads((run / "run.json").read_text())
    assert info["controller"][0]["name"] == "BA2" and len(info["controller"][0]["hash"]) == 64


def test_controller_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--controller", "Z9", "--out", str(tmp_path)]) == 2
    assert "unknown controller" in capsys.readouterr().err
    assert main(["run", "--config", "active", "--out", str(tmp_path / "r")]) == 2
    assert "needs a controller" in capsys.readouterr().err
    assert main(["run", "--config", "active", "--controller", "F1", "--controllers-dir", str(tmp_path),
                 "--out", str(tmp_path / "r")]) == 2
    assert "isolab design --building two_story --controller F1" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_design_all_two_story_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--building", "two_story", "--controller", "all", "--out", str(tmp_path), "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)["controllers"]
    assert len(fig) == 16
    for name, f in fig.items():
        assert set(f) >= KEYS, name
        assert f["status"] in ("passed", "failed L/S", "not qualified")
    report = (tmp_path / "two_story" / "design_report.md").read_text()
    assert all(f"| {name} |" in report for name in fig)


def test_design_on_a_model_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--model designs on a model file (what isolab identify writes); here the physical model's
    measured channels saved as a model file, so the figures must match the physics design."""
    from iso_core.analysis.model_io import save_model
    from iso_core.control.catalogue import design_model
    physical = design_model("two_story", "y")
    measured = physical.select(outputs=["acc_base_y", "acc_1F_y", "acc_2F_y", "disp_base_y"], name="saved")
    model_file = tmp_path / "model.json"
    save_model(model_file, measured)
    out = tmp_path / "ctrl"
    assert main(["design", "--controller", "BA2", "--model", str(model_file), "--out", str(out), "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)
    assert fig["design_model"] == str(model_file) and (out / "two_story" / "BA2_id.json").is_file()
    assert main(["design", "--controller", "BA2", "--out", str(out), "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)["controllers"]["BA2"]
    got = fig["controllers"]["BA2_id"]
    key = "true_disp_base_y"
    assert got["rms_base_disp_ratio"][key] == pytest.approx(ref["rms_base_disp_ratio"][key], rel=1e-6)
    assert got["status"] == ref["status"]
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["design", "--controller", "BA2", "--model", str(bad), "--out", str(out)]) == 2
