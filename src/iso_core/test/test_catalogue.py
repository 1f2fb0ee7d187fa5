"""The catalogue (SPEC 7): every controller designed, stable, its L/S verdict reported; closed loops
in the reference engine with the nonlinear truth plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from iso_core.analysis.bag_reader import read_bag
from iso_core.control.artifact import save_artifact
from iso_core.control.catalogue import CATALOGUE, catalogue, design_entry, entry
from iso_core.sim.engine import ExperimentSpec, prepare, run_experiment, simulate

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


@pytest.fixture(scope="module")
def two_story_outcomes():
    return {e.name: design_entry(e) for e in catalogue("two_story")}


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory: pytest.TempPathFactory, two_story_outcomes) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("controllers")
    paths = {}
    for name in ("F1", "FA4", "B3", "BA2"):
        paths[name] = out / f"{name}.json"
        save_artifact(paths[name], two_story_outcomes[name].controller)
    for name in ("F_x", "F_y"):
        paths[name] = out / f"{name}.json"
        save_artifact(paths[name], design_entry(entry("six_story", name)).controller)
    return paths


def test_catalogue_pattern() -> None:
    names = [e.name for e in CATALOGUE["two_story"]]
    assert names == [f"{g}{i}" for g in ("F", "FA", "B", "BA") for i in range(1, 5)]
    f3 = entry("two_story", "F3")
    assert f3.objective == "base" and f3.input_filter is not None and not f3.feedforward
    assert entry("two_story", "BA2").feedback == ("disp_base_y", "acc_2F_y")
    # six-story feed-forward pattern of SPEC 7
    ff = {e.name: e.feedforward for e in CATALOGUE["six_story"]}
    assert ff == {"F_x": False, "FA_x": True, "BA_x": True, "F_y": True, "FA_y": True, "BA_y": False}
    with pytest.raises(ValueError, match="unknown controller"):
        entry("two_story", "Z9")


def test_every_two_story_controller_designed_stable_with_verdict(two_story_outcomes) -> None:
    for name, o in two_story_outcomes.items():
        r = o.controller.report
        assert r.stable and r.max_pole_real < 0 and r.spectral_radius < 1, name
        assert o.status in ("passed", "failed L/S", "not qualified")
        assert (o.status == "passed") == (r.passed and o.chosen.qualified)
        assert len(o.sweep) == 16 and o.chosen in o.sweep
        assert any(line.startswith(("ok:", "FAIL:")) for line in r.reasons)
        if o.chosen.qualified:
            # the qualification rule: floor accelerations down, base displacement not up vs zeroed
            assert o.chosen.acc_ratio < 1.0 and o.chosen.disp_ratio <= 1.0


@pytest.mark.slow
def test_every_six_story_controller_designed_stable() -> None:
    for e in catalogue("six_story"):
        o = design_entry(e, r_u_grid=(1e4, 1e6), q_w_grid=(1e-7, 1e-5))
        assert o.controller.report.stable, e.name
        assert o.controller.feedforward == e.feedforward


def _peaks(run_dir: Path) -> tuple[float, float]:
    bag = read_bag(run_dir)
    return (float(np.max(np.abs(bag.channel("/plant/truth", "true_disp_base_y")))),
            float(np.max(np.abs(bag.channel("/plant/truth", "true_acc_2F_y")))))


def test_closed_loop_el_centro_beats_zeroed(tmp_path: Path, artifacts) -> None:
    """El Centro 0.2 g, nonlinear truth plant: one of F1, FA4, B3, BA2 cuts both peaks vs zeroed."""
    base = dict(building="two_story", excitation="elcentro", pga_g=0.2, duration_s=15.0)
    run_experiment(ExperimentSpec(config="zeroed", **base), tmp_path / "zeroed")
    d0, a0 = _peaks(tmp_path / "zeroed")
    better = []
    for name in ("F1", "FA4", "B3", "BA2"):
        res = run_experiment(ExperimentSpec(config="active", controllers=(str(artifacts[name]),), **base),
                             tmp_path / name)
        assert res.outcome == "completed", (name, res.reason)
        d, a = _peaks(tmp_path / name)
        assert d < 0.05 and a < 3 * a0, name  # nothing went unstable
        if d < d0 and a < a0:
            better.append(name)
    assert better, "no controller reduced both peak base displacement and peak top-floor acceleration"


def test_saturation_is_counted_and_on_diagnostics(tmp_path: Path, artifacts) -> None:
    """A 1 mm stroke limit saturates under El Centro: counted in run.json and /diagnostics."""
    import json

    from iso_core.control.artifact import controller_from_dict, controller_to_dict
    data = controller_to_dict(controller_from_dict(json.loads(artifacts["F1"].read_text())))
    data["limits"]["stroke_m"] = [1e-4]
    tight = controller_from_dict(data, check_hash=False)
    path = tmp_path / "tight.json"
    save_artifact(path, tight)
    spec = ExperimentSpec(config="active", controllers=(str(path),), excitation="elcentro", pga_g=0.2,
                          duration_s=6.0)
    run_experiment(spec, tmp_path / "run")
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["saturation"]["samples"]["y"] > 0 and info["saturation"]["events"]["y"] > 0
    diags = read_bag(tmp_path / "run").diagnostics
    last = diags[-1]
    values = next(dict(st.values) for st in last.statuses if st.name == "isolab/controller")
    assert int(values["saturated_samples_y"]) == info["saturation"]["samples"]["y"]
    u = read_bag(tmp_path / "run").channel("/actuators/command", "y")
    assert np.max(np.abs(u)) <= 1e-4 + 1e-15


def test_recorded_estimator_and_computed_command(tmp_path: Path, artifacts) -> None:
    spec = ExperimentSpec(config="active", controllers=(str(artifacts["BA2"]),), excitation="elcentro",
                          pga_g=0.1, duration_s=2.0)
    run_experiment(spec, tmp_path / "r")
    bag = read_bag(tmp_path / "r")
    n = len(bag.topics["/plant/truth"].values)
    assert len(bag.topics["/estimator/state"].values) == n
    assert len(bag.topics["/controller/command_computed"].values) == n
    assert bag.topics["/estimator/state"].names[0] == "xhat_0"
    # with saturation inactive, applied = computed after the pre-run window
    u = bag.topics["/actuators/command"].values
    uc = bag.topics["/controller/command_computed"].values
    assert np.array_equal(u[2000:], uc[2000:]) and np.any(u[2000:, 2] != 0)


def test_open_loop_test_mode_does_not_apply_u_o(artifacts) -> None:
    spec = ExperimentSpec(config="active", controllers=(str(artifacts["F1"]),), excitation="none", duration_s=2.0,
                          command="blwn", command_rms_m=0.5e-3, controller_mode="open_loop")
    prep = prepare(spec)
    _, data = simulate(prep)
    applied, computed = data["u"], data["u_computed"]
    # the applied command is the injected BLWN u_i, never u_o = -K xhat
    np.testing.assert_array_equal(applied, prep.commands[1:])
    assert np.std(computed[1500:, 2]) > 0 and not np.allclose(applied[1500:, 2], computed[1500:, 2])


def test_six_story_x_and_y_controllers_together(tmp_path: Path, artifacts) -> None:
    spec = ExperimentSpec(building="six_story", config="active", excitation="elcentro", direction="xy",
                          pga_g=0.1, duration_s=4.0, controllers=(str(artifacts["F_x"]), str(artifacts["F_y"])))
    res = run_experiment(spec, tmp_path / "six")
    assert res.outcome == "completed"
    bag = read_bag(tmp_path / "six")
    u = bag.topics["/actuators/command"].values
    assert all(np.std(u[2000:, j]) > 0 for j in range(3))  # x1, x2 (x controller) and y acting


def test_controller_for_another_building_is_refused(artifacts) -> None:
    with pytest.raises(ValueError, match="designed for two_story"):
        prepare(ExperimentSpec(building="six_story", config="active", controllers=(str(artifacts["F1"]),)))
    with pytest.raises(ValueError, match="needs --config active"):
        prepare(ExperimentSpec(config="zeroed", controllers=(str(artifacts["F1"]),)))
    with pytest.raises(ValueError, match="needs a controller"):
        prepare(ExperimentSpec(config="active"))


def test_controller_channels_not_produced_by_the_plant(tmp_path: Path, artifacts) -> None:
    """An artifact whose measurement names the plant does not publish is refused by name."""
    import json
    data = json.loads(artifacts["BA2"].read_text())
    data["channels"]["measurements"] = ["disp_base_y", "acc_9F_y"]
    data["model_id"] = "elsewhere"
    bad = tmp_path / "bad.json"
    from iso_core.control.artifact import controller_from_dict
    save_artifact(bad, controller_from_dict(data, check_hash=False))
    with pytest.raises(ValueError, match="acc_9F_y"):
        prepare(ExperimentSpec(config="active", controllers=(str(bad),)))
