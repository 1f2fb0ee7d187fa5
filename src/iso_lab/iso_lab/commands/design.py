"""``isolab design``: design catalogue controllers (SPEC 7), write artifacts and a design report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

NAME = "design"
HELP = "design H2/LQG catalogue controllers and write artifacts + a design report"
DESCRIPTION = (
    "Design catalogue controllers on the physical model of the zeroed configuration by the study's\n"
    "procedure (sweep R_u and Q_w, keep the qualified designs, require the loop-gain rules), write one\n"
    "artifact per controller to OUT/<building>/<name>.json and a report (RMS table, L and S plots,\n"
    "pass/fail with reasons) to OUT/<building>/design_report.md.\n\n"
    "example: isolab design --building two_story --controller all --json")

DEFAULT_DIR = "controllers"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--building", default="two_story", choices=("two_story", "six_story"))
    p.add_argument("--controller", default="all", help="catalogue name (F1, BA2, F_x ...) or 'all' (default)")
    p.add_argument("--model", default=None,
                   help="design on this model file (isolab identify) instead of the physical model; artifacts are "
                   "named <NAME>_id and evaluated on the physical model")
    p.add_argument("--out", default=DEFAULT_DIR, help=f"artifact directory (default {DEFAULT_DIR}/)")
    p.add_argument("--overwrite", action="store_true", help="replace existing artifacts")
    p.add_argument("--json", action="store_true")


def _figures(outcome: Any) -> dict[str, Any]:
    r = outcome.controller.report
    e = outcome.entry
    disp = {k: v for k, v in outcome.rms_ratio.items() if k.startswith("true_disp_")}
    acc = {k: v for k, v in outcome.rms_ratio.items() if k.startswith("true_acc_")}
    return {"status": outcome.status, "passed": outcome.status == "passed",
            "reference": "zeroed" if e.building == "two_story" else "passive",
            "rms_base_disp_ratio": disp, "rms_floor_acc_ratio": acc,
            "L_1hz_db": round(r.l_low_db, 2), "L_30hz_db": round(r.l_cross_db, 2),
            "L_band_max_db": round(r.l_band_max_db, 2), "S_max_above_30hz_db": round(r.s_max_above_db, 2),
            "S_min_above_30hz_db": round(r.s_min_above_db, 2),
            "feedforward_max_above_30hz_db": None if r.ff_max_above_db is None else round(r.ff_max_above_db, 2),
            "R_u": outcome.chosen.R_u, "Q_w": outcome.chosen.Q_w, "reasons": list(r.reasons)}


def run(args: argparse.Namespace) -> int:
    from iso_core.analysis.design_report import write_design_report
    from iso_core.control.artifact import save_artifact
    from iso_core.control.catalogue import catalogue, design_entry, entry, identified_name
    from iso_lab.cli import UsageError
    try:
        entries = (list(catalogue(args.building)) if args.controller == "all"
                   else [entry(args.building, args.controller)])
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    model = None
    if args.model:
        from iso_core.analysis.model_io import load_model
        try:
            model = load_model(args.model)
        except ValueError as exc:
            raise UsageError(str(exc).splitlines()[0]) from None
        directions = {"y" if any(i == "u_y" for i in model.inputs) else "x"}
        entries = [e for e in entries if e.direction in directions]
        if not entries:
            raise UsageError(f"model {args.model} has inputs {list(model.inputs)}: no catalogue controller of "
                             f"{args.building} uses them")
    out = Path(args.out) / args.building

    def stored(e: Any) -> str:
        return identified_name(e.name) if model is not None else e.name

    existing = [stored(e) for e in entries if (out / f"{stored(e)}.json").exists()]
    if existing and not args.overwrite:
        raise UsageError(f"artifacts exist in {out} for {', '.join(existing)}; pass --overwrite to redesign")
    outcomes = []
    progress = None
    if sys.stderr.isatty() and not args.json:
        from tqdm import tqdm
        progress = tqdm(total=len(entries), desc="design", unit="controller", file=sys.stderr)
    for e in entries:
        try:
            outcome = design_entry(e, model=model, name=stored(e) if model is not None else None)
        except ValueError as exc:
            raise UsageError(str(exc).splitlines()[0]) from None
        selection = {"procedure": "sweep R_u x Q_w; qualified = " + (
            "RMS floor accelerations reduced, base displacement not increased vs zeroed control"
            if e.building == "two_story" else "base displacement reduced, floor accelerations <= 1.5 x passive"),
            "status": outcome.status, "chosen": outcome.chosen.as_dict(),
            "sweep": [p.as_dict() for p in outcome.sweep], "rms_ratio": outcome.rms_ratio}
        if model is not None:
            selection["design_model"] = {"file": str(args.model), "name": model.name, "states": model.n_states}
        save_artifact(out / f"{stored(e)}.json", outcome.controller, overwrite=True, selection=selection)
        outcomes.append(outcome)
        if progress is not None:
            progress.update(1)
    if progress is not None:
        progress.close()
    report = write_design_report(out / ("identified" if model is not None else ""), outcomes)
    figures = {"building": args.building, "artifacts": str(out), "report": str(report),
               "design_model": args.model or "physical",
               "controllers": {stored(o.entry): _figures(o) for o in outcomes}}
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for o in outcomes:
            f = figures["controllers"][stored(o.entry)]
            disp = max(f["rms_base_disp_ratio"].values())
            acc = max(f["rms_floor_acc_ratio"].values())
            print(f"{o.entry.name:6} {o.status:14} RMS disp x{disp:.2f} acc x{acc:.2f} vs {f['reference']}; "
                  f"L(1 Hz) {f['L_1hz_db']:.1f} dB, L(30 Hz) {f['L_30hz_db']:.1f} dB, "
                  f"max|S|>30 Hz {f['S_max_above_30hz_db']:.1f} dB")
        print(f"artifacts in {out}; report {report}")
    return 0
