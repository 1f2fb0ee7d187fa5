"""Run evaluation and ratios (iso_core.analysis.evaluation, SPEC 8): synthetic runs with known answers and
short engine runs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from iso_core.analysis._testing import write_run
from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.evaluation import AnalysisOptions, analyze_runs, compare, evaluate_run
from iso_core.analysis.run_data import load_run
from iso_core.sim.engine import ExperimentSpec, run_experiment

DT = 0.01  # 100 Hz
LEVEL_HZ = {"base": 2.0, "1F": 5.0, "2F": 9.0}
"""Resonance of the synthetic 'transfer function' from ground acceleration to each level."""


def resonance(x: np.ndarray, f_n: float, zeta: float = 0.05, dt: float = DT) -> np.ndarray:
    """w^2 / (s^2 + 2 zeta w s + w^2), bilinear with the resonance pre-warped (digital peak at f_n)."""
    w = 2 / dt * np.tan(np.pi * f_n * dt)
    b, a = scipy.signal.bilinear([w**2], [1.0, 2 * zeta * w, w**2], fs=1 / dt)
    return scipy.signal.lfilter(b, a, x)


def synthetic_truth(ag: np.ndarray, scale: float) -> dict[str, np.ndarray]:
    truth = {"true_disp_base_y": scale * resonance(ag, 2.0) / (2 * np.pi * 2.0) ** 2}
    for level, f_n in LEVEL_HZ.items():
        truth[f"true_acc_{level}_y"] = scale * resonance(ag, f_n)
    truth["shear_base_y"] = 300.0 * truth["true_acc_1F_y"]
    return truth


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Three 'configurations' driven by the same ground motion: responses x0.5 (active), x1, x4."""
    root = tmp_path_factory.mktemp("synthetic")
    ag = np.random.default_rng(0).normal(size=12_000)  # 120 s
    return {name: write_run(root / name, dt=DT, ground_y=ag, truth=synthetic_truth(ag, scale), config=name)
            for name, scale in (("active", 0.5), ("zeroed", 1.0), ("passive", 4.0))}


@pytest.fixture(scope="module")
def engine(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("engine")
    specs = {"zeroed": ExperimentSpec(building="two_story", config="zeroed", excitation="blwn", duration_s=6.0),
             "elcentro": ExperimentSpec(building="two_story", config="zeroed", excitation="elcentro", pga_g=0.1,
                                        duration_s=3.0)}
    for name, spec in specs.items():
        run_experiment(spec, root / name)
    return {name: root / name for name in specs}


def test_natural_frequencies_mode_count_and_figures_of_a_synthetic_run(synthetic: dict[str, Path]) -> None:
    # 30 s segments: the 2 Hz mode's half-power band (0.2 Hz) spans 6 bins, so the window does not widen it
    ev = evaluate_run(load_run(synthetic["zeroed"]), options=AnalysisOptions(segment_s=30.0))
    assert not ev.partial and ev.frequency_domain and not any("biased" in note for note in ev.notes)
    coarse = evaluate_run(load_run(synthetic["zeroed"]))
    assert any("mode 1" in note and "biased high" in note for note in coarse.notes)
    assert ev.natural_frequencies_hz is not None
    assert ev.natural_frequencies_hz["y"] == pytest.approx(list(LEVEL_HZ.values()), rel=0.02)
    assert [m.damping for m in ev.modes["y"]] == pytest.approx([0.05] * 3, rel=0.25)  # type: ignore[index]
    assert list(ev.channels) == ["true_disp_base_y", "true_acc_base_y", "true_acc_1F_y", "true_acc_2F_y",
                                 "shear_base_y"]
    acc = ev.channels["true_acc_1F_y"]
    run = load_run(synthetic["zeroed"])
    x = run.channel("true_acc_1F_y")
    assert acc.peak == pytest.approx(np.max(np.abs(x))) and acc.rms == pytest.approx(np.sqrt(np.mean(x**2)))
    # |G| of the 5 Hz resonance at the first natural frequency (2 Hz): 1 / |1 - (2/5)^2 + j 2 zeta (2/5)|
    r = 2.0 / 5.0
    assert acc.first_mode_peak == pytest.approx(1 / abs(1 - r**2 + 2j * 0.05 * r), rel=0.05)
    assert acc.band_rms is not None and acc.band_rms_kt is not None and acc.band_rms_kt < acc.band_rms
    figures = ev.to_dict()
    json.dumps(figures, allow_nan=False)
    assert figures["mode_shapes"]["y"]["levels"] == ["base", "1F", "2F"]


def test_ratios_to_references_have_the_known_values(synthetic: dict[str, Path]) -> None:
    (result,) = analyze_runs([synthetic["active"]], against={"zeroed": synthetic["zeroed"],
                                                             "passive": synthetic["passive"]})
    assert not result.partial
    for channel, per_key in result.ratios.items():
        for key, expected in (("peak_ratio", 0.5), ("rms_ratio", 0.5), ("first_mode_ratio", 0.5),
                              ("band_rms_ratio", 0.5), ("band_rms_kt_ratio", 0.5)):
            assert per_key[key]["zeroed"] == pytest.approx(expected, rel=1e-9), (channel, key)
            assert per_key[key]["passive"] == pytest.approx(expected / 4, rel=1e-9), (channel, key)
    out = result.to_dict()
    assert out["channels"]["true_disp_base_y"]["peak_ratio"] == pytest.approx({"zeroed": 0.5, "passive": 0.125})
    assert out["references"] == {"zeroed": str(synthetic["zeroed"]), "passive": str(synthetic["passive"])}


def test_bidirectional_ground_transfer_functions(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    ax, ay = rng.normal(size=(2, 12_000))
    truth = {"true_disp_base_x": resonance(ax, 2.5, 0.1), "true_disp_base_y": resonance(ay, 4.0, 0.1),
             "true_acc_base_x": resonance(ax, 2.5, 0.1), "true_acc_base_y": resonance(ay, 4.0, 0.1),
             "true_acc_base_rz": resonance(ax, 2.5, 0.1) * 0.1}
    run_dir = write_run(tmp_path / "xy", dt=DT, ground_x=ax, ground_y=ay, truth=truth, direction="xy",
                        excitation={"excitation": "blwn", "kind": "modified_blwn", "direction": "xy"})
    ev = evaluate_run(load_run(run_dir))
    assert ev.tf is not None and ev.tf.inputs == ("/table/acceleration:linear.x", "/table/acceleration:linear.y")
    freqs = ev.natural_frequencies_hz
    assert freqs is not None
    assert freqs["x"] == pytest.approx([2.5], rel=0.02) and freqs["y"] == pytest.approx([4.0], rel=0.02)
    assert {c.dof for c in ev.channels.values()} == {"x", "y", "rz"}
    # each output's first-mode peak uses its own direction's ground input and first frequency (|G(f_n)| = 1 / 2 zeta)
    assert ev.channels["true_acc_base_x"].first_mode_peak == pytest.approx(5.0, rel=0.1)
    assert ev.channels["true_acc_base_y"].first_mode_peak == pytest.approx(5.0, rel=0.1)


def test_engine_runs_and_earthquake_runs(engine: dict[str, Path]) -> None:
    ev = evaluate_run(load_run(engine["zeroed"]))
    assert ev.frequency_domain and ev.natural_frequencies_hz and ev.natural_frequencies_hz["y"]
    assert set(ev.channels) == {"true_disp_base_y", "true_acc_base_y", "true_acc_1F_y", "true_acc_2F_y",
                                "shear_base_y", "shear_1F_y"}
    assert any("segment" in note for note in ev.notes)  # 6 s run: rough transfer functions, said so
    same = compare(ev, {"zeroed": ev})
    assert all(v["zeroed"] == pytest.approx(1.0) for per in same.ratios.values() for v in per.values())
    eq = evaluate_run(load_run(engine["elcentro"]))
    d = eq.to_dict()
    assert d["natural_frequencies_hz"] is None and d["mode_shapes"] is None and not d["frequency_domain"]
    assert any("need a ground-BLWN run" in note for note in d["notes"])
    assert all(ch["first_mode_peak"] is None and ch["peak"] > 0 for ch in d["channels"].values())
    with pytest.raises(AnalysisError, match="different excitations"):
        compare(eq, {"zeroed": ev})
    eq_self = compare(eq, {"zeroed": eq}).to_dict()
    assert eq_self["channels"]["true_acc_2F_y"]["first_mode_ratio"] == {"zeroed": None}
    assert eq_self["channels"]["true_acc_2F_y"]["peak_ratio"] == {"zeroed": 1.0}
    sensors = evaluate_run(load_run(engine["zeroed"]), options=AnalysisOptions(source="sensors"))
    assert set(sensors.channels) == {"disp_base_y", "acc_base_y", "acc_1F_y", "acc_2F_y"}
    with pytest.raises(AnalysisError, match="different output sources"):
        compare(sensors, {"zeroed": ev})


def test_different_buildings_refused(engine: dict[str, Path], tmp_path: Path) -> None:
    other = tmp_path / "six"
    shutil.copytree(engine["zeroed"], other)
    info = json.loads((other / "run.json").read_text())
    info["building"] = "six_story"
    (other / "run.json").write_text(json.dumps(info))
    with pytest.raises(AnalysisError, match=r"different buildings \(two_story vs six_story\)") as err:
        analyze_runs([engine["zeroed"]], against={"zeroed": other})
    assert "\n" not in str(err.value)


def test_partial_results_are_marked(engine: dict[str, Path], tmp_path: Path) -> None:
    aborted = tmp_path / "aborted"
    shutil.copytree(engine["zeroed"], aborted)
    info = json.loads((aborted / "run.json").read_text())
    info.update(outcome="aborted", reason="interrupted by the user")
    (aborted / "run.json").write_text(json.dumps(info))
    with pytest.raises(AnalysisError, match="aborted"):
        analyze_runs([aborted])
    (result,) = analyze_runs([engine["zeroed"]], against={"zeroed": aborted}, allow_partial=True)
    assert not result.run.partial and result.partial
    d = result.to_dict()
    assert d["partial"] is True and "reference zeroed is partial" in d["notes"]
    (mine,) = analyze_runs([aborted], allow_partial=True)
    assert mine.to_dict()["partial"] is True and "interrupted" in mine.to_dict()["notes"][0]


def test_options_are_checked() -> None:
    with pytest.raises(AnalysisError, match="source"):
        AnalysisOptions(source="lvdt")
    with pytest.raises(AnalysisError, match="band_hz"):
        AnalysisOptions(band_hz=(30.0, 0.5))
    with pytest.raises(AnalysisError, match="segment"):
        AnalysisOptions(segment_s=0.0)
