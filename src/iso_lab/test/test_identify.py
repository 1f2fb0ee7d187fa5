"""``isolab identify``: model and report from recorded runs, bad input exits 2 with one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from iso_core.analysis.model_io import load_model
from iso_core.sim.engine import ExperimentSpec, run_experiment
from iso_lab.cli import main


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two-story zeroed runs: 40-s actuator BLWN (table at rest), 40-s ground BLWN (0.2 g), and two
    short runs that do not fit with them (other building, other dt)."""
    root = tmp_path_factory.mktemp("runs")
    specs = {
        "act": ExperimentSpec(building="two_story", config="zeroed", excitation="none", command="blwn",
                              command_actuators=("y",), duration_s=40.0),
        "gnd": ExperimentSpec(building="two_story", config="zeroed", excitation="blwn", pga_g=0.2, duration_s=40.0),
        "six": ExperimentSpec(building="six_story", config="zeroed", excitation="none", command="blwn",
                              command_actuators=("y",), duration_s=1.0),
        "dt": ExperimentSpec(building="two_story", config="zeroed", excitation="none", command="blwn",
                             command_actuators=("y",), duration_s=1.0, dt=0.001),
    }
    out = {}
    for key, spec in specs.items():
        result = run_experiment(spec, root / key)
        assert result.outcome == "completed"
        out[key] = result.run_dir
    return out


def test_identify_help_has_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["identify", "--help"])
    assert exc.value.code == 0
    assert "example: isolab identify" in capsys.readouterr().out


def test_identify_writes_a_loadable_model_and_a_report(runs: dict[str, Path], tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "model.json"
    args = ["identify", str(runs["act"]), str(runs["gnd"]), "--building", "two_story", "--direction", "y",
            "--segment", "8", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    fig = json.loads(capsys.readouterr().out)
    assert fig["states"] < fig["orders"]["stacked"]
    assert fig["fit_worst_db"]["u_y"] < 2.0
    assert all(abs(r["rel_error"]) < 0.05 for r in fig["physical_match"])
    model = load_model(out)
    assert model.inputs == ("u_y",) and model.disturbances == ("ag_y",)
    assert model.outputs == ("acc_base_y", "acc_1F_y", "acc_2F_y", "disp_base_y")
    assert model.meta["orders"]["combined"] == model.n_states
    report = tmp_path / "model_report"
    assert (report / "report.md").is_file()
    for png in ("tf_u_y.png", "tf_ag_y.png", "poles.png"):
        assert (report / png).stat().st_size > 1000
    text = (report / "report.md").read_text()
    assert "Poles vs the physical model" in text and "after the system combination" in text
    # refuses to overwrite, exit 2, one line
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0]
    assert main([*args, "--overwrite"]) == 0


@pytest.mark.parametrize("case,extra,needle", [
    ("building", ["--building", "six_story"], "not 'six_story'"),
    ("mixed", [], "inconsistent runs"),
    ("dt", [], "dt"),
    ("band", ["--band", "0", "5000"], "outside the data"),
    ("poles", ["--poles", "400"], "too few data for 400 poles"),
    ("no_ground", [], "no run excites ag_y"),
    ("missing", [], "not a run directory"),
    ("bad_poles", ["--poles", "0"], "--poles must be a positive integer"),
])
def test_identify_bad_input_exit_2_one_line_nothing_written(runs: dict[str, Path], tmp_path: Path, case: str,
                                                            extra: list[str], needle: str,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    dirs = {"mixed": [runs["act"], runs["gnd"], runs["six"]], "dt": [runs["act"], runs["gnd"], runs["dt"]],
            "no_ground": [runs["act"]], "missing": [runs["act"], tmp_path / "nothing"]}.get(
        case, [runs["act"], runs["gnd"]])
    out = tmp_path / "model.json"
    args = ["identify", *map(str, dirs), "--direction", "y", "--segment", "8", "--out", str(out)]
    if "--building" not in extra:
        args += ["--building", "two_story"]
    rc = main([*args, *extra])
    err = [line for line in capsys.readouterr().err.strip().splitlines() if "error" in line]
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    assert not out.exists() and not (tmp_path / "model_report").exists()
