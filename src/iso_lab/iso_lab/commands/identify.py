"""``isolab identify``: a design model from recorded BLWN runs (SPEC 6, issue 7).

Transfer functions from the runs (Eq. 5.1), SIMO fits (Eq. 5.3, 5.4), system combination
(Eq. 5.12 - 5.14); writes the model (JSON, loadable by ``isolab design --model FILE``) and a
report (Markdown + PNG) comparing it with the measurements and with the physical model.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from iso_lab.cli import UsageError

NAME = "identify"
HELP = "identify a design model from BLWN runs (SPEC 6)"
DESCRIPTION = (
    "Estimate the transfer functions of actuator BLWN runs (table at rest) and ground BLWN runs (zero\n"
    "commands) for one direction, fit one SIMO model per input with common poles (Eq. 5.3, 5.4),\n"
    "combine them into one minimal MIMO model (Eq. 5.12 - 5.14) and write it with a report. For x,\n"
    "give actuator runs that excite x1 and x2 at once with independent BLWN (the larger one on the\n"
    "actuator being identified, SPEC 6.1). Orders default to the physical model's (SPEC 6.2).\n\n"
    "example: isolab identify runs/act_y runs/gnd_y --building two_story --direction y --out "
    "models/two_story_y.json"
)

DEFAULT_BANDS = {"two_story": ((0.0, 30.0), (0.0, 30.0)), "six_story": ((0.0, 35.0), (0.0, 25.0))}
"""(actuator band, ground band) per building [Hz], SPEC 6.2."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from iso_core.model.specimens import SPECIMENS
    p.add_argument("runs", nargs="+", help="run directories (run.json + bag/)")
    p.add_argument("--building", required=True, choices=sorted(SPECIMENS))
    p.add_argument("--direction", required=True, choices=("x", "y"))
    p.add_argument("--poles", type=int, default=None,
                   help="poles of each SIMO model (default: the physical model's order for actuator inputs; for "
                        "the ground input minus the actuator states, and along x half of that plus one, as "
                        "ground motion excites no torsional mode)")
    p.add_argument("--ground-poles", type=int, default=None, help="poles of the ground SIMO model (default as above, "
                   "or --poles if given)")
    p.add_argument("--band", type=float, nargs=2, metavar=("F1", "F2"), default=None,
                   help="fitted band of the actuator inputs [Hz] (two_story 0 30, six_story 0 35)")
    p.add_argument("--ground-band", type=float, nargs=2, metavar=("F1", "F2"), default=None,
                   help="fitted band of the ground input [Hz] (two_story 0 30, six_story 0 25; default --band "
                        "if given)")
    p.add_argument("--segment", type=float, default=16.0, help="Welch segment length [s] (default 16)")
    p.add_argument("--ground-weight", type=float, default=0.05,
                   help="weight of the ground input vs the actuators in the combination (default 0.05)")
    p.add_argument("--pole-tol", type=float, default=0.05,
                   help="relative frequency difference under which two poles are one mode (default 0.05)")
    p.add_argument("--out", required=True, help="model file to write (JSON)")
    p.add_argument("--report", default=None, help="report directory (default: <out without .json>_report)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing model file and report")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")


def _defaults(args: argparse.Namespace, config: str) -> tuple[int, int, tuple[float, float], tuple[float, float]]:
    from iso_core.model.plant import assemble
    from iso_core.model.specimens import specimen
    plant = assemble(specimen(args.building), config, args.direction)
    n_act = sum(plant.actuator_slices[a].stop - plant.actuator_slices[a].start for a in plant.actuator_names)
    n_phys = plant.ss.n_states
    poles = args.poles if args.poles is not None else n_phys
    # ground motion does not drive the actuator states directly; along x it excites the translational
    # modes of the symmetric building but not the torsional ones (about half the structural states)
    n_ground = n_phys - n_act if args.direction == "y" else (n_phys - n_act) // 2 + 1
    ground = args.ground_poles if args.ground_poles is not None else (
        args.poles if args.poles is not None else n_ground)
    act_band, gnd_band = DEFAULT_BANDS.get(args.building, ((0.0, 30.0), (0.0, 30.0)))
    band = tuple(args.band) if args.band is not None else act_band
    gband = tuple(args.ground_band) if args.ground_band is not None else (
        tuple(args.band) if args.band is not None else gnd_band)
    return poles, ground, band, gband  # type: ignore[return-value]


def run(args: argparse.Namespace) -> int:
    from iso_core.analysis.bag_reader import BagError
    from iso_core.analysis.identification import IdentificationError, identify, physical_pole_match
    from iso_core.analysis.identification_report import write_identification_report
    from iso_core.analysis.identification_runs import load_identification_runs
    from iso_core.analysis.model_io import save_model
    from iso_core.model.plant import assemble
    from iso_core.model.specimens import specimen

    out = Path(args.out)
    report = Path(args.report) if args.report else out.with_name(out.stem + "_report")
    if out.exists() and not args.overwrite:
        raise UsageError(f"{out} exists; choose another --out or pass --overwrite")
    if (report / "report.md").exists() and not args.overwrite:
        raise UsageError(f"{report} already holds a report; choose another --report or pass --overwrite")
    for label, value in (("--poles", args.poles), ("--ground-poles", args.ground_poles)):
        if value is not None and value < 1:
            raise UsageError(f"{label} must be a positive integer, got {value}")
    if not (args.segment > 0):
        raise UsageError(f"--segment must be positive, got {args.segment}")
    if not (args.ground_weight > 0) or not (args.pole_tol >= 0):
        raise UsageError("--ground-weight must be positive and --pole-tol non-negative")
    try:
        runs = load_identification_runs(args.runs, direction=args.direction, building=args.building,
                                        segment_s=args.segment)
        poles, gpoles, band, gband = _defaults(args, runs.config)
        n_poles = {d.input: (poles if d.kind == "actuator" else gpoles) for d in runs.data}
        bands = {d.input: (band if d.kind == "actuator" else gband) for d in runs.data}
        print(f"isolab: fitting {', '.join(f'{k} ({v} poles)' for k, v in n_poles.items())} ...", file=sys.stderr)
        name = f"{runs.building}/{runs.config}/{runs.direction}/identified"
        result = identify(runs.data, n_poles=n_poles, band_hz=bands, name=name, ground_weight=args.ground_weight,
                          freq_tol=args.pole_tol,
                          meta={"building": runs.building, "config": runs.config, "subsystem": runs.direction,
                                "dt": runs.dt, "runs": [r.to_dict() for r in runs.runs],
                                "segment_s": args.segment})
    except (IdentificationError, BagError, FileNotFoundError) as exc:
        raise UsageError(str(exc).strip().splitlines()[0]) from None
    physical = assemble(specimen(runs.building), runs.config, runs.direction).ss
    physical = physical.select(outputs=[o for o in runs.outputs if o in physical.outputs])
    if args.overwrite and (report / "report.md").exists():
        import shutil
        shutil.rmtree(report)
    notes = [
        "Measured transfer functions: matrix H1 estimate G = S_yu S_uu^-1 (Eq. 5.1) over all inputs a run "
        f"excites, Hann window, {args.segment:g} s segments, 50 % overlap.",
        "The physical model assumes a rigid table; in an actuator run the table moves under the base reaction, "
        "so the measured actuator transfer functions include the table-specimen interaction.",
        "The truth plant is nonlinear (rolling friction of the bearings, valve laws): damping depends on the "
        "excitation level, so actuator and ground models differ in damping; the combination favours the "
        f"actuator inputs (ground weight {args.ground_weight:g}) and the ground column is then refitted with the "
        "combined poles and mode shapes fixed.",
    ]
    save_model(out, result.model, overwrite=args.overwrite)
    path = write_identification_report(report, result, physical=physical, runs=[r.to_dict() for r in runs.runs],
                                       title=f"Identification: {runs.building}, {runs.config}, {runs.direction}",
                                       notes=notes)
    meta: dict[str, Any] = result.model.meta
    orders = meta["orders"]
    rows = physical_pole_match(result.model.poles(), physical.poles())
    figures: dict[str, Any] = {
        "model": str(out), "report": str(path), "building": runs.building, "config": runs.config,
        "direction": runs.direction, "states": result.model.n_states, "orders": orders,
        "fit_worst_db": {q.input: round(q.worst_db, 3) for q in result.quality},
        "natural_frequencies_hz": [round(f, 4) for f in meta["natural_frequencies_hz"]],
        "physical_match": [{k: round(v, 5) for k, v in r.items()} for r in rows],
        "min_pole_separation": round(meta["min_pole_separation"], 4),
    }
    lines = [f"identified {result.model.name}: {result.model.n_states} states "
             f"(SIMO {orders['simo']}, stacked {orders['stacked']})",
             "worst fit error where coherence > 0.9: " +
             ", ".join(f"{q.input} {q.worst_db:.2f} dB" for q in result.quality),
             "natural frequencies vs physical: " +
             ", ".join(f"{r['f_id_hz']:.2f}/{r['f_phys_hz']:.2f} Hz ({100 * r['rel_error']:+.1f}%)" for r in rows),
             f"model -> {out}", f"report -> {path}"]
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print("\n".join(lines))
    return 0
