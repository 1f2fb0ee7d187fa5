"""Campaign: planning, resumable execution, report regenerated from the bags."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from iso_core.analysis.report import ReportRun, write_campaign_report
from iso_lab.campaign import execute, is_done
from iso_lab.campaign_plans import plan_runs, programme
from iso_lab.commands.campaign import _ensure_controllers

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


def test_quick_programme_is_the_stated_subset() -> None:
    p = programme("two_story", quick=True, engine="inproc")
    assert p.configs == ("passive", "zeroed", "F1", "FA4", "B3", "BA2")
    assert p.records == ("elcentro", "kobe")
    runs = plan_runs(p, Path("c"), {})
    groups = [r.group for r in runs]
    assert groups.count("blwn") == 6 and groups.count("record") == 12 and groups.count("loopgain") == 4
    assert all(r.notes for r in runs if r.group == "record")  # no iterated drive given: said so
    six = programme("six_story", quick=False, engine="inproc")
    assert len(six.records) == 5 and six.pgas_g == (0.05, 0.1, 0.15, 0.2) and six.direction == "xy"
    with pytest.raises(ValueError, match="no campaign programme"):
        programme("ten_story", quick=True)


def test_tiny_campaign_runs_resumes_and_reports(tmp_path: Path) -> None:
    p = dataclasses.replace(programme("two_story", quick=True, engine="inproc"), configs=("passive", "zeroed", "BA2"),
                            records=("elcentro",), record_duration_s=6.0, blwn_duration_s=20.0,
                            loopgain_duration_s=10.0)
    artifacts = _ensure_controllers("two_story", list(p.configs), tmp_path / "controllers", quiet=True)
    runs = plan_runs(p, tmp_path / "controllers", {})
    results = execute(runs, tmp_path / "runs", quiet=True)
    assert [r["outcome"] for r in results] == ["completed"] * len(runs)
    assert all(is_done(r, tmp_path / "runs" / r.run_id) for r in runs)
    stamp = (tmp_path / "runs" / "blwn" / "BA2" / "run.json").stat().st_mtime_ns
    again = execute(runs, tmp_path / "runs", quiet=True)
    assert all(r["reason"] == "kept (already done)" for r in again)
    assert (tmp_path / "runs" / "blwn" / "BA2" / "run.json").stat().st_mtime_ns == stamp
    report_runs = [ReportRun(r.run_id, r.group, r.label, tmp_path / "runs" / r.run_id, "completed", r.record,
                             r.pga_g, r.engine, r.notes) for r in runs]
    report = write_campaign_report(tmp_path / "report", title="tiny", building="two_story", runs=report_runs,
                                   header=p.describe(), assumptions=["test"], artifacts=artifacts)
    text = report.read_text()
    assert "Verdict per controller" in text and "| BA2 |" in text
    for name in ("bode.png", "time_elcentro_0.10g.png", "loopgain_BA2.png", "verdict.csv", "report.html"):
        assert (tmp_path / "report" / name).stat().st_size > 0, name
    rows = (tmp_path / "report" / "verdict.csv").read_text().splitlines()
    assert rows[0].startswith("controller,") and rows[1].startswith("BA2,")


def test_failed_or_missing_runs_are_reported_as_partial(tmp_path: Path) -> None:
    p = dataclasses.replace(programme("two_story", quick=True, engine="inproc"), configs=("passive", "zeroed"),
                            records=("elcentro",), record_duration_s=4.0, blwn_duration_s=10.0)
    runs = plan_runs(p, tmp_path / "controllers", {})
    execute(runs[:1], tmp_path / "runs", quiet=True)
    report_runs = []
    for r in runs:
        info = tmp_path / "runs" / r.run_id / "run.json"
        state = json.loads(info.read_text())["outcome"] if info.is_file() else "missing"
        report_runs.append(ReportRun(r.run_id, r.group, r.label, tmp_path / "runs" / r.run_id, state))
    text = write_campaign_report(tmp_path / "rep", title="t", building="two_story", runs=report_runs,
                                 header=[], assumptions=[]).read_text()
    assert "Runs left out (partial results)" in text and "blwn/zeroed: missing" in text


@pytest.mark.slow
def test_campaign_identification_step(tmp_path: Path) -> None:
    """Issue 7 step: BLWN runs -> identified model -> <name>_id controllers designed on it."""
    from iso_lab.campaign_identify import identify_and_design
    p = dataclasses.replace(programme("two_story", quick=True, engine="inproc"), configs=("passive", "zeroed", "BA2"))
    _ensure_controllers("two_story", list(p.configs), tmp_path / "controllers", quiet=True)
    labels, summaries = identify_and_design(p, tmp_path, quiet=True)
    assert labels == ["BA2_id"]
    assert summaries[0]["states"] < 6 + 8  # fewer states than the stacked SIMO models (6 + 8)
    artifact = json.loads((tmp_path / "controllers" / "two_story" / "BA2_id.json").read_text())
    assert artifact["name"] == "BA2_id" and artifact["model_id"].endswith("identified")
    runs = plan_runs(dataclasses.replace(p, configs=("zeroed", "BA2_id"), records=("elcentro",),
                                         record_duration_s=4.0, blwn_duration_s=8.0, loopgain_duration_s=8.0),
                     tmp_path / "controllers", {})
    results = execute([r for r in runs if r.group == "record"], tmp_path / "runs", quiet=True)
    assert all(r["outcome"] == "completed" for r in results)


@pytest.mark.slow
def test_tiny_six_story_campaign_reports_both_directions_and_responses_vs_pga(tmp_path: Path) -> None:
    """Bi-directional programme: x and y sections, and peak responses against PGA (SPEC 8)."""
    p = dataclasses.replace(programme("six_story", quick=True, engine="inproc"), configs=("passive", "zeroed", "F"),
                            records=("elcentro",), pgas_g=(0.05, 0.1), record_duration_s=4.0, blwn_duration_s=20.0,
                            loopgain_duration_s=6.0)
    artifacts = _ensure_controllers("six_story", list(p.configs), tmp_path / "controllers", quiet=True)
    runs = plan_runs(p, tmp_path / "controllers", {})
    results = execute(runs, tmp_path / "runs", quiet=True)
    assert [r["outcome"] for r in results] == ["completed"] * len(runs)
    report_runs = [ReportRun(r.run_id, r.group, r.label, tmp_path / "runs" / r.run_id, "completed", r.record,
                             r.pga_g, r.engine, r.notes) for r in runs]
    text = write_campaign_report(tmp_path / "report", title="six", building="six_story", runs=report_runs,
                                 header=p.describe(), assumptions=["test"], artifacts=artifacts).read_text()
    assert "Responses vs PGA" in text and "Ratio tables (active / passive; study layout) (x direction)" in text
    for name in ("verdict_x.csv", "verdict_y.csv", "bode_x.png", "bode_y.png", "responses_vs_pga.png",
                 "time_elcentro_0.10g_x.png", "peaks_elcentro_0.05g_y.csv"):
        assert (tmp_path / "report" / name).stat().st_size > 0, name
    verdict = (tmp_path / "report" / "verdict_x.csv").read_text().splitlines()
    assert verdict[0].startswith("controller,direction,") and verdict[1].startswith("F,x,")
    rows = (tmp_path / "report" / "responses_vs_pga.csv").read_text().splitlines()[1:]
    passive_x = [r.split(",") for r in rows if r.startswith("elcentro,passive,x,")]
    assert [float(r[3]) for r in passive_x] == [0.05, 0.1]
    # a stronger record moves the base further: the table holds real, increasing peaks
    assert 0 < float(passive_x[0][4]) < float(passive_x[1][4])
