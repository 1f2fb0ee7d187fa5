"""``isolab campaign``: the study's two-story or six-story programme, resumable, with a report."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
import warnings
from pathlib import Path
from typing import Any

NAME = "campaign"
HELP = "run the study's programme (two-story or six-story) and write the report"
DESCRIPTION = (
    "Run the study's programme: controllers designed on demand, shake-table drives found by transfer\n"
    "function iteration, ground-BLWN runs (frequency domain), records at set PGAs (time domain) and\n"
    "open-loop loop-gain tests for every configuration; then the report (Markdown + HTML, PNG, CSV),\n"
    "regenerated from the bags. Finished runs are kept and not redone (resumable).\n\n"
    "example: isolab campaign two-story --quick")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("building", choices=("two-story", "six-story", "two_story", "six_story"))
    p.add_argument("--quick", action="store_true", help="a representative subset (stated at the top of the report)")
    p.add_argument("--engine", choices=("ros", "inproc"), default=None,
                   help="engine of the evaluation runs (default: ros where the ROS graph is installed)")
    p.add_argument("--jobs", type=int, default=1, help="parallel runs (each ROS run in its own domain)")
    p.add_argument("--out", default=None, help="campaign directory (default campaigns/<building>[-quick])")
    p.add_argument("--report-only", action="store_true", help="regenerate the report from existing runs")
    p.add_argument("--identify", action="store_true",
                   help="also identify the model from BLWN runs (SPEC 6) and run the controllers designed on it "
                   "(<name>_id) beside the physics designs")
    p.add_argument("--json", action="store_true")


def _log(msg: str) -> None:
    print(f"isolab: {msg}", file=sys.stderr, flush=True)


def _ensure_controllers(building: str, labels: list[str], directory: Path, quiet: bool) -> dict[str, list[str]]:
    from iso_core.control.artifact import save_artifact
    from iso_core.control.catalogue import design_entry, entry
    paths: dict[str, list[str]] = {}
    for label in labels:
        if label in ("passive", "zeroed"):
            continue
        names = [f"{label}_x", f"{label}_y"] if building == "six_story" else [label]
        paths[label] = []
        for name in names:
            path = directory / building / f"{name}.json"
            if not path.is_file():
                if not quiet:
                    _log(f"designing {name} ...")
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    outcome = design_entry(entry(building, name))
                save_artifact(path, outcome.controller, overwrite=True,
                              selection={"status": outcome.status, "chosen": outcome.chosen.as_dict(),
                                         "sweep": [s.as_dict() for s in outcome.sweep]})
            paths[label].append(str(path))
    return paths


def run(args: argparse.Namespace) -> int:
    from iso_core.analysis.report import ReportRun, write_campaign_report
    from iso_core.excitation.records import list_records
    from iso_lab.campaign import execute, plan_summary
    from iso_lab.campaign_plans import plan_runs as plan
    from iso_lab.campaign_plans import programme
    from iso_lab.cli import UsageError

    building = args.building.replace("-", "_")
    ros_available = importlib.util.find_spec("iso_lab.harness") is not None
    engine = args.engine or ("ros" if ros_available else "inproc")
    if engine == "ros" and not ros_available:
        raise UsageError("--engine ros needs the ROS graph harness (iso_lab.harness), not installed here")
    if args.jobs < 1:
        raise UsageError("--jobs must be >= 1")
    out = Path(args.out or f"campaigns/{building}{'-quick' if args.quick else ''}")
    prog = programme(building, quick=args.quick, engine=engine)
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    artifacts = _ensure_controllers(building, list(prog.configs), out / "controllers", args.json)
    identified: list[dict[str, Any]] = []
    if args.identify:
        import dataclasses

        from iso_lab.campaign_identify import identify_and_design
        id_labels, identified = identify_and_design(prog, out, quiet=args.json)
        prog = dataclasses.replace(prog, configs=(*prog.configs, *id_labels))
        for label in id_labels:
            names = [f"{label[:-3]}_id_x", f"{label[:-3]}_id_y"] if building == "six_story" else [label]
            artifacts[label] = [str(out / "controllers" / building / f"{n}.json") for n in names]
    iterations: list[dict[str, Any]] = []
    drives: dict[tuple[str, str, float], str | None] = {}
    try:
        from iso_lab.campaign_drives import ensure_drives
    except ImportError:
        ensure_drives = None
    if ensure_drives is not None and not args.report_only:
        drives, iterations = ensure_drives(prog, out, quiet=args.json)
    runs = plan(prog, out / "controllers", drives)
    if not args.report_only:
        _log(f"{len(runs)} runs planned in {out / 'runs'} ({engine} engine for evaluation runs)")
        results = execute(runs, out / "runs", jobs=args.jobs, label=f"campaign {building}", quiet=args.json)
    else:
        results = [{"run_id": r.run_id, "outcome": "completed" if (out / "runs" / r.run_id / "run.json").is_file()
                    else "missing", "reason": ""} for r in runs]
    outcome = {r["run_id"]: r for r in results}
    report_runs = []
    for r in runs:
        info_path = out / "runs" / r.run_id / "run.json"
        state = json.loads(info_path.read_text()).get("outcome", "missing") if info_path.is_file() else "missing"
        report_runs.append(ReportRun(r.run_id, r.group, r.label, out / "runs" / r.run_id, state, r.record, r.pga_g,
                                     r.engine, tuple(r.notes) + ((outcome[r.run_id]["reason"],)
                                                                 if outcome[r.run_id].get("reason") else ())))
    substitutes = [f"{rec['key']}: {rec['substitute']}" for rec in list_records()
                   if rec["key"] in prog.records and rec.get("substitute")]
    header = [*prog.describe(), f"subset: {'quick (representative)' if prog.quick else 'full programme'}",
              "run counts: " + json.dumps(plan_summary(runs)),
              "units: SI (mm, m/s^2, N), with in and g columns where the study used them"]
    if args.identify:
        header.append("identified models (SPEC 6) from the campaign's zeroed BLWN runs: " + ", ".join(
            f"{m.get('direction')}: {m.get('states', '?')} states" for m in identified)
            + "; controllers <name>_id are designed on them and evaluated beside the physics designs")
    assumptions = [*substitutes, "model assumptions and calibration: docs/ASSUMPTIONS.md",
                   "outputs are the noise-free /plant/truth channels (evaluation channels)"]
    report = write_campaign_report(out / "report", title=f"Active base isolation campaign: {building}"
                                   f"{' (quick)' if prog.quick else ''}", building=building, runs=report_runs,
                                   header=header, assumptions=assumptions, iterations=iterations,
                                   artifacts=artifacts)
    failed = [r for r in results if r["outcome"] != "completed"]
    figures: dict[str, Any] = {
        "campaign_dir": str(out), "report": str(report), "report_html": str(report.with_suffix(".html")),
        "runs": len(runs), "failed": [f"{r['run_id']}: {r['reason']}" for r in failed],
               "wall_s": round(time.perf_counter() - t0, 1)}
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for f in figures["failed"]:
            print(f"  failed: {f}")
        print(f"campaign finished in {figures['wall_s']:.0f} s: {len(runs) - len(failed)}/{len(runs)} runs completed")
        print(f"report: {report.resolve()}")
        print(f"        {report.with_suffix('.html').resolve()}")
    return 0 if not failed else 1
