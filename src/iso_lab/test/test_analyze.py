"""isolab analyze: JSON figures keyed by bag channels, readable table, one-line errors, partial results."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from iso_core.sim.engine import ExperimentSpec, run_experiment
from iso_lab.cli import main

OUTPUTS = {"true_disp_base_y", "true_acc_base_y", "true_acc_1F_y", "true_acc_2F_y", "shear_base_y", "shear_1F_y"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("runs")
    specs = {
        "zeroed": ExperimentSpec(building="two_story", config="zeroed", excitation="blwn", duration_s=4.0),
        "passive": ExperimentSpec(building="two_story", config="passive", excitation="blwn", duration_s=4.0),
        "elcentro": ExperimentSpec(building="two_story", config="zeroed", excitation="elcentro", pga_g=0.1,
                                   duration_s=2.0),
    }
    for name, spec in specs.items():
        run_experiment(spec, root / name)
    return {name: root / name for name in specs}


def analyze(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, list[str]]:
    rc = main(["analyze", *args])
    out, err = capsys.readouterr()
    return rc, out, [line for line in err.splitlines() if line.strip()]


def test_help_has_example(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["analyze", "--help"])
    assert exc.value.code == 0 and "example: isolab analyze" in capsys.readouterr().out


def test_json_figures_against_references(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = analyze([str(runs["zeroed"]), "--against", f"passive={runs['passive']}",
                            f"zeroed={runs['zeroed']}", "--json"], capsys)
    assert rc == 0, err
    figures = json.loads(out)
    (run,) = figures["runs"]
    assert figures["partial"] is False and run["partial"] is False
    assert run["natural_frequencies_hz"]["y"] and all(f > 0 for f in run["natural_frequencies_hz"]["y"])
    assert set(run["channels"]) == OUTPUTS
    for name, ch in run["channels"].items():
        assert ch["peak"] > 0 and ch["rms"] > 0, name
        for key in ("peak_ratio", "rms_ratio", "first_mode_ratio", "band_rms_ratio", "band_rms_kt_ratio"):
            assert set(ch[key]) == {"passive", "zeroed"} and ch[key]["zeroed"] == pytest.approx(1.0), (name, key)
            assert ch[key]["passive"] > 0
    assert set(figures["references"]) == {"passive", "zeroed"}
    assert figures["references"]["passive"]["config"] == "passive"


def test_readable_table(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze([str(runs["zeroed"]), str(runs["passive"]), "--against", f"zeroed={runs['zeroed']}"], capsys)
    assert rc == 0
    assert out.count("natural frequencies y (from /table/acceleration:linear.y):") == 2
    assert out.count("ratios to zeroed") == 2
    assert all(name in out for name in OUTPUTS) and "PARTIAL" not in out


def test_earthquake_run_has_null_frequency_domain(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze([str(runs["elcentro"]), "--against", f"zeroed={runs['elcentro']}", "--json"], capsys)
    assert rc == 0
    (run,) = json.loads(out)["runs"]
    assert run["natural_frequencies_hz"] is None and any("ground-BLWN" in note for note in run["notes"])
    ch = run["channels"]["true_acc_2F_y"]
    assert ch["first_mode_ratio"] == {"zeroed": None} and ch["peak_ratio"] == {"zeroed": 1.0}


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _edit(run_dir: Path, **changes: object) -> Path:
    info = json.loads((run_dir / "run.json").read_text())
    info.update(changes)
    (run_dir / "run.json").write_text(json.dumps(info))
    return run_dir


def _truncate(run_dir: Path) -> Path:
    (mcap,) = (run_dir / "bag").glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return run_dir


def _foreign(run_dir: Path) -> Path:
    shutil.rmtree(run_dir / "bag")
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Writer(run_dir / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        writer.write(conn, 1, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="hello"), "std_msgs/msg/String"))
    return run_dir


def _no_run_json(run_dir: Path) -> Path:
    (run_dir / "run.json").unlink()
    return run_dir


@pytest.mark.parametrize("case,needle", [
    ("missing", "no such run directory"),
    ("no_run_json", "no run.json"),
    ("foreign", "not an isolab run bag"),
    ("truncated", "truncated or corrupt"),
    ("aborted", "was aborted: interrupted"),
    ("six_story_reference", "different buildings (two_story vs six_story)"),
    ("earthquake_reference", "different excitations"),
    ("bad_against", "NAME=DIR"),
    ("twice", "given twice"),
])
def test_bad_input_is_one_line_exit_2(runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      case: str, needle: str) -> None:
    run = str(runs["zeroed"])
    target = tmp_path / case
    make = {  # built lazily: each case makes only its own copy
        "missing": lambda: [str(target)],
        "no_run_json": lambda: [str(_no_run_json(_copy(runs["zeroed"], target)))],
        "foreign": lambda: [str(_foreign(_copy(runs["zeroed"], target)))],
        "truncated": lambda: [str(_truncate(_copy(runs["zeroed"], target)))],
        "aborted": lambda: [str(_edit(_copy(runs["zeroed"], target), outcome="aborted",
                                      reason="interrupted by the user"))],
        "six_story_reference": lambda: [run, "--against",
                                        f"zeroed={_edit(_copy(runs['zeroed'], target), building='six_story')}"],
        "earthquake_reference": lambda: [run, "--against", f"zeroed={runs['elcentro']}"],
        "bad_against": lambda: [run, "--against", "zeroed"],
        "twice": lambda: [run, "--against", f"zeroed={run}", f"zeroed={run}"],
    }
    args = make[case]()
    rc, out, err = analyze(args, capsys)
    assert rc == 2 and out == ""
    assert len(err) == 1 and needle in err[0], err
    if case in ("truncated", "aborted"):
        assert "--partial" in err[0]


def test_partial_results_are_never_presented_as_complete(runs: dict[str, Path], tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    cut = _truncate(_copy(runs["zeroed"], tmp_path / "cut"))
    rc, out, _ = analyze([str(cut), "--partial", "--json"], capsys)
    assert rc == 0
    figures = json.loads(out)
    assert figures["partial"] is True and figures["runs"][0]["partial"] is True
    assert any("bag incomplete" in note for note in figures["runs"][0]["notes"])
    rc, out, _ = analyze([str(runs["zeroed"]), "--against", f"zeroed={cut}", "--partial"], capsys)
    assert rc == 0 and "PARTIAL RESULTS" in out and "reference zeroed is partial" in out
