"""Run directories as aligned arrays (iso_core.analysis.run_data): completeness, bad and foreign input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from iso_core.analysis._testing import write_run
from iso_core.analysis.bag_reader import read_bag
from iso_core.analysis.errors import RunDataError
from iso_core.analysis.run_data import ANALYSIS_TOPICS, COMMAND_TOPIC, REQUIRED_TOPICS, load_run
from iso_core.sim.engine import ExperimentSpec, run_experiment


@pytest.fixture(scope="module")
def engine_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("engine") / "zeroed"
    run_experiment(ExperimentSpec(building="two_story", config="zeroed", excitation="blwn", duration_s=2.0), out)
    return out


def copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def edit_run_json(run_dir: Path, **changes: object) -> None:
    path = run_dir / "run.json"
    info = json.loads(path.read_text())
    info.update(changes)
    path.write_text(json.dumps(info))


def test_engine_run_loads_aligned_with_metadata(engine_run: Path) -> None:
    run = load_run(engine_run)
    info = json.loads((engine_run / "run.json").read_text())
    assert not run.partial and run.notes == ()
    assert run.n == info["steps"] == 3999 and run.dt == 0.0005
    assert np.array_equal(run.stamps_ns, np.arange(1, 4000) * 500_000)
    assert np.allclose(run.t[:2], [0.0005, 0.001])
    assert (run.building, run.config, run.outcome, run.direction) == ("two_story", "zeroed", "completed", "y")
    assert run.ground_blwn and run.ground_axes == ("y",) and run.excitation_label() == "ground BLWN 0.05 g"
    assert run.levels() == ("base", "1F", "2F")
    bag = read_bag(engine_run)
    for topic in ("/plant/truth", "/plant/sensors", "/table/acceleration"):
        assert np.array_equal(run.topics[topic].values, bag.topics[topic].values)
    assert np.array_equal(run.channel("true_disp_base_y"), bag.channel("/plant/truth", "true_disp_base_y"))
    assert np.array_equal(run.ground_acceleration()[:, 0], bag.channel("/table/acceleration", "linear.y"))
    assert run.channels(["acc_1F_y", "true_acc_1F_y"]).shape == (3999, 2)
    # command joint names are not unique across topics: qualify them
    assert np.array_equal(run.channel(f"{COMMAND_TOPIC}:y"), run.channel("y", COMMAND_TOPIC))
    with pytest.raises(RunDataError, match="qualify"):
        run.channel("y")
    with pytest.raises(RunDataError, match="no channel 'nope'"):
        run.channel("nope")
    subset = load_run(engine_run, topics=ANALYSIS_TOPICS)
    assert set(subset.topics) == {*REQUIRED_TOPICS, COMMAND_TOPIC}


def test_missing_run_json_and_directory(engine_run: Path, tmp_path: Path) -> None:
    with pytest.raises(RunDataError, match="no such run directory"):
        load_run(tmp_path / "nothing")
    bare = copy_run(engine_run, tmp_path / "bare")
    (bare / "run.json").unlink()
    with pytest.raises(RunDataError, match=r"not a run directory: no run\.json") as info:
        load_run(bare)
    assert not info.value.recoverable
    (bare / "run.json").write_text("{ not json")
    with pytest.raises(RunDataError, match="not valid JSON"):
        load_run(bare)
    (bare / "run.json").write_text(json.dumps({"dt": 0.001}))
    with pytest.raises(RunDataError, match="no 'building'"):
        load_run(bare)
    nobag = copy_run(engine_run, tmp_path / "nobag")
    shutil.rmtree(nobag / "bag")
    with pytest.raises(RunDataError, match="no bag/ directory"):
        load_run(nobag)


@pytest.mark.parametrize("outcome,needle", [("aborted", "was aborted: response diverged"),
                                            ("running", "did not finish")])
def test_aborted_run_refused_unless_partial_allowed(engine_run: Path, tmp_path: Path, outcome: str,
                                                    needle: str) -> None:
    run_dir = copy_run(engine_run, tmp_path / "run")
    edit_run_json(run_dir, outcome=outcome, reason="response diverged at t = 1.0 s")
    with pytest.raises(RunDataError, match=needle) as info:
        load_run(run_dir)
    assert info.value.recoverable and "allow_partial=True" in str(info.value) and "\n" not in str(info.value)
    run = load_run(run_dir, allow_partial=True)
    assert run.partial and needle in run.notes[0]


def test_truncated_bag_refused_unless_partial_allowed(engine_run: Path, tmp_path: Path) -> None:
    run_dir = copy_run(engine_run, tmp_path / "run")
    (mcap,) = (run_dir / "bag").glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunDataError, match="truncated or corrupt") as info:
        load_run(run_dir)
    assert info.value.recoverable and "\n" not in str(info.value)
    run = load_run(run_dir, allow_partial=True)
    assert run.partial and 0 < run.n < 3999
    assert any("bag incomplete" in note for note in run.notes)
    assert any("of the 3999 steps" in note for note in run.notes)
    full = load_run(engine_run)
    assert np.array_equal(run.channel("true_acc_2F_y"), full.channel("true_acc_2F_y")[: run.n])


def test_foreign_bag_is_not_an_isolab_run(engine_run: Path, tmp_path: Path) -> None:
    run_dir = copy_run(engine_run, tmp_path / "run")
    shutil.rmtree(run_dir / "bag")
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    with Writer(run_dir / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        for k in range(5):
            writer.write(chatter, k, ts.serialize_cdr(T["std_msgs/msg/String"](data=f"hi {k}"), "std_msgs/msg/String"))
    for topics in (None, ANALYSIS_TOPICS):
        with pytest.raises(RunDataError, match=r"not an isolab run bag.*/table/acceleration") as info:
            load_run(run_dir, topics=topics)
        assert not info.value.recoverable and "\n" not in str(info.value)
    # and a file that is not MCAP at all
    (mcap,) = (run_dir / "bag").glob("*.mcap")
    mcap.write_bytes(b"this is not a bag" * 100)
    with pytest.raises(RunDataError) as info:
        load_run(run_dir)
    assert "\n" not in str(info.value) and str(mcap) in str(info.value)


def test_missing_steps_and_gaps(tmp_path: Path) -> None:
    n = 400
    x = np.sin(np.arange(n) * 0.1)
    run_dir = write_run(tmp_path / "gappy", dt=0.01, truth={"true_disp_base_y": x}, ground_y=x,
                        drop={"/plant/truth": [100, 101], "/table/acceleration": [300]})
    with pytest.raises(RunDataError, match="steps missing on some topics") as info:
        load_run(run_dir)
    assert info.value.recoverable
    run = load_run(run_dir, allow_partial=True)
    assert run.partial and run.n == 198  # steps 102..299, the longest stretch without a gap
    assert np.array_equal(run.stamps_ns, (np.arange(102, 300) + 1) * 10_000_000)
    assert np.array_equal(run.channel("true_disp_base_y"), x[102:300])
    assert np.array_equal(run.ground_acceleration()[:, 0], x[102:300])
    assert any("gap" in note for note in run.notes)


def test_stamps_must_match_dt(tmp_path: Path) -> None:
    x = np.zeros(50)
    run_dir = write_run(tmp_path / "run", dt=0.01, truth={"true_disp_base_y": x}, ground_y=x)
    edit_run_json(run_dir, dt_ns=5_000_000, dt=0.005)
    with pytest.raises(RunDataError, match=r"10000000 ns apart but run\.json says dt_ns = 5000000"):
        load_run(run_dir)
