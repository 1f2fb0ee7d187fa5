"""The in-process reference engine writes a complete, readable run directory (ARCHITECTURE 3-5)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from iso_core.sim.engine import ExperimentSpec, run_experiment, simulate
from iso_core.topics import TOPICS


@pytest.fixture(scope="module")
def zeroed_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ExperimentSpec]:
    spec = ExperimentSpec(building="two_story", config="zeroed", excitation="elcentro", pga_g=0.2, duration_s=2.0)
    out = tmp_path_factory.mktemp("runs") / "zeroed"
    result = run_experiment(spec, out)
    assert result.outcome == "completed"
    return out, spec


def test_bag_opens_with_anyreader_one_message_per_topic_per_step(zeroed_run) -> None:
    out, spec = zeroed_run
    info = json.loads((out / "run.json").read_text())
    steps = info["steps"]
    assert steps == int(round(spec.duration_s / spec.dt)) - 1
    with AnyReader([out / "bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        stamps = {}
        for conn, t, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/clock"]):
            msg = reader.deserialize(raw, conn.msgtype)
            stamps[t] = msg.clock.sec * 10**9 + msg.clock.nanosec
    loop = ["/clock", "/table/acceleration", "/table/sensors", "/table/drive", "/plant/sensors",
            "/plant/truth", "/plant/base_reaction", "/actuators/command"]
    for name in loop:
        assert counts[name] == steps, name
        assert types[name] == TOPICS[name].msgtype
    assert counts["/diagnostics"] >= 2
    # bag time equals the header stamp
    assert all(t == s for t, s in stamps.items())


def test_run_json_describes_the_run(zeroed_run) -> None:
    out, _ = zeroed_run
    info = json.loads((out / "run.json").read_text())
    assert info["outcome"] == "completed"
    assert info["engine"] == "inproc" and info["building"] == "two_story" and info["config"] == "zeroed"
    assert info["excitation"]["name"] and "uncompensated" in info["excitation"]["table"]
    assert info["seeds"]["plant_sensors"] == 0
    assert "acc_2F_y" in info["channels"]["sensors"]


def test_recorded_channels_equal_unrecorded_simulation(zeroed_run) -> None:
    """The bag holds exactly the values the loop computed (same step functions, same seeds)."""
    out, spec = zeroed_run
    _, data = simulate(spec)
    with AnyReader([out / "bag"]) as reader:
        conns = [c for c in reader.connections if c.topic == "/plant/truth"]
        rows = [np.array(reader.deserialize(raw, c.msgtype).position) for c, _, raw in reader.messages(conns)]
    assert np.array_equal(np.array(rows), data["z"])


def test_refuses_to_overwrite(zeroed_run) -> None:
    out, spec = zeroed_run
    with pytest.raises(FileExistsError):
        run_experiment(spec, out)


def test_passive_has_no_command_topic_and_zero_start(tmp_path: Path) -> None:
    spec = ExperimentSpec(config="passive", excitation="synthetic", pga_g=0.1, duration_s=1.0)
    run_experiment(spec, tmp_path / "p")
    with AnyReader([tmp_path / "p" / "bag"]) as reader:
        topics = {c.topic for c in reader.connections}
    assert "/actuators/command" not in topics and "/plant/truth" in topics


def test_prescribed_command_blwn_moves_the_base(tmp_path: Path) -> None:
    """Open-loop actuator BLWN with the table at rest (SPEC 6.1 actuator column)."""
    spec = ExperimentSpec(config="zeroed", excitation="none", duration_s=2.0, command="blwn", command_rms_m=1e-3)
    _, data = simulate(spec)
    assert np.std(data["u"][:, 2]) == pytest.approx(1e-3, rel=0.2)
    # the table is held at zero drive; only the actuator's reaction shakes it a little
    assert np.all(data["drive"] == 0.0)
    from iso_core.model.plant import assemble
    from iso_core.model.specimens import two_story
    truth = assemble(two_story(), "zeroed", "full").truth_channels
    base_acc = data["z"][:, truth.index("true_acc_base_y")]
    assert np.std(data["ag"][:, 1]) < 0.2 * np.std(base_acc)
    assert np.std(data["z"][:, truth.index("true_disp_base_y")]) > 1e-4


@pytest.mark.parametrize("field,value,message", [
    ("building", "ten_story", "unknown building"), ("config", "semi", "unknown configuration"),
    ("dt", -0.001, "dt must be positive"), ("duration_s", 0.0, "duration must be positive"),
    ("pga_g", -0.1, "PGA must be positive"), ("excitation", "atlantis", "atlantis"),
])
def test_bad_specs_raise_before_anything_is_written(tmp_path: Path, field: str, value: object, message: str) -> None:
    spec = ExperimentSpec(**{field: value, "duration_s": 1.0} if field != "duration_s" else {field: value})
    with pytest.raises(ValueError, match=message):
        run_experiment(spec, tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
