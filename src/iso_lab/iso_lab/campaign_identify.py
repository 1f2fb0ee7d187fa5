"""Campaign step (issue 7): identify the control-oriented model from the campaign's own BLWN runs
(SPEC 6.1: actuator BLWN with the table at rest, ground BLWN at 0.2 g with zero commands, zeroed
configuration) and design the campaign's controllers on it (``<name>_id``), next to the physics
designs, so the report shows both."""

from __future__ import annotations

import contextlib
import io
import json
import sys
import warnings
from pathlib import Path
from typing import Any

from iso_core.sim.engine import ExperimentSpec
from iso_lab.campaign import CampaignRun, execute
from iso_lab.campaign_plans import Programme

__all__ = ["identify_and_design"]


def _ident_runs(prog: Programme) -> dict[str, list[CampaignRun]]:
    duration = 60.0 if prog.quick else 180.0
    runs: dict[str, list[CampaignRun]] = {}
    for d in ("y",) if prog.building == "two_story" else ("x", "y"):
        acts = ("y",) if d == "y" else ("x1", "x2")
        runs[d] = [
            CampaignRun(f"ident/{d}_actuator_blwn", "ident", "zeroed",
                        ExperimentSpec(building=prog.building, config="zeroed", excitation="none", command="blwn",
                                       command_actuators=acts, command_rms_m=0.5e-3, duration_s=duration, seed=31)),
            CampaignRun(f"ident/{d}_ground_blwn", "ident", "zeroed",
                        ExperimentSpec(building=prog.building, config="zeroed", excitation="blwn", pga_g=0.2,
                                       duration_s=duration, direction="y" if d == "y" else "xy", seed=37)),
        ]
    return runs


def identify_and_design(prog: Programme, out: Path, *, quiet: bool = False) -> tuple[list[str], list[dict[str, Any]]]:
    """Run the identification runs, identify per direction, design ``<label>_id`` controllers.

    Returns the identified configuration labels and one summary per identified model.
    """
    from iso_core.analysis.model_io import load_model
    from iso_core.control.artifact import save_artifact
    from iso_core.control.catalogue import design_entry, entry, identified_name
    from iso_lab.cli import main

    per_direction = _ident_runs(prog)
    execute([r for rs in per_direction.values() for r in rs], out / "runs", label="identification runs",
            quiet=quiet)
    models: dict[str, Any] = {}
    summaries: list[dict[str, Any]] = []
    for d, rs in per_direction.items():
        model_file = out / "identified" / f"{prog.building}_{d}.json"
        if not model_file.is_file():
            buffer = io.StringIO()
            with contextlib.redirect_stdout(buffer):
                rc = main(["identify", *(str(out / "runs" / r.run_id) for r in rs), "--building", prog.building,
                           "--direction", d, "--out", str(model_file), "--overwrite", "--json"])
            if rc != 0:
                print(f"isolab: identification along {d} failed (exit {rc}); no identified designs", file=sys.stderr)
                return [], summaries
            try:
                summaries.append({"direction": d, **json.loads(buffer.getvalue())})
            except json.JSONDecodeError:
                summaries.append({"direction": d})
        models[d] = load_model(model_file)
    labels = []
    for label in prog.configs:
        if label in ("passive", "zeroed"):
            continue
        names = [f"{label}_x", f"{label}_y"] if prog.building == "six_story" else [label]
        for name in names:
            e = entry(prog.building, name)
            path = out / "controllers" / prog.building / f"{identified_name(name)}.json"
            if not path.is_file():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    outcome = design_entry(e, model=models[e.direction], name=identified_name(name))
                save_artifact(path, outcome.controller, overwrite=True,
                              selection={"status": outcome.status, "chosen": outcome.chosen.as_dict(),
                                         "design_model": models[e.direction].name})
        labels.append(f"{label}_id")
    return labels, summaries
